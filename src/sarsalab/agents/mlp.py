"""The step-wise agent's compiled parts for the thesis's MLP action values (issue 13 §1;
thesis chapter 3, section 4.3, appendix B).

``Q(x, .)`` is the MLP of :mod:`sarsalab.approx.mlp` (sigmoid hidden and output units,
``"separate"`` networks ``I-H-1``, one per action, or one ``"multi"`` network ``I-H-K``)
with **one trace per weight**, fed an input vector made from the observation by one of two
codings:

``ScaledInputs(low, high)``
    the raw observation scaled by the given bounds, ``x_i = (obs_i - low_i) / (high_i -
    low_i)`` (``low`` to 0, ``high`` to 1; values outside the bounds are not clipped);
``CoarseCoding(n_units, ranges)``
    the thesis's coarse coding (appendix A.2, eqs. A.4-A.6 as :mod:`sarsalab.envs.robot`
    reads them): each value ``x`` over its range ``[low, high]`` (``r = high - low``) feeds
    ``N`` sigmoid units ``1 / (1 + exp(w (x - low - b_n)))`` with ``w = 4N / r`` and
    thresholds ``b_n = (2n - 1) r / (2N)``, ``n = 1..N``, so ``w b_n = 2 (2n - 1)`` and
    the units come on as ``x`` gets small; one ``exp`` per value, as the robot's ``encode``.

The learning is the on-line loop of :mod:`sarsalab.learners.connectionist` (figs.
3.3-3.4 in the spine's form), one environment step per call::

    begin(x_0):  e = 0;  Q(x_0, .) = forward(x_0);  choose a_0;  g_0 = eta grad Q(x_0, a_0)
    step(r_t, x_{t+1}):
        not terminated: Q(x_{t+1}, .) = forward(x_{t+1}) (weights w_t);  choose a_{t+1}
            uncorrected: g_{t+1} = eta grad Q(x_{t+1}, a_{t+1}) at w_t (kept activations)
        delta_new, delta_old, gamma_{t+1} = rules.row_errors(r_t, the values of x_t read
                                             when a_t was chosen, those of x_{t+1})
                                             (no bootstrap when terminated)
        w += delta_new g_t + delta_old e;  e = gamma_{t+1} lambda (e + g_t)   (0 if terminated)
        corrected (fig. 3.2 step 5b): Q(x_{t+1}, a_{t+1}) and g_{t+1} recomputed at the new
            weights (all K values for Q(lambda) and Summation Q(lambda))
        terminated or truncated: e = 0 (a truncated step still bootstraps from x_{t+1})

So the TD error and the gradient of ``Q_t`` are those read when ``a_t`` was selected
unless ``corrected``; the same sequence of observations, payoffs and actions gives the
weights of connectionist's on-line update (``online_sequence``), and of the plain-NumPy
twin :func:`sarsalab.reference.mlp.online_reference`.  The policies are the linear
agent's (:func:`sarsalab.agents.linear.choose`: Boltzmann with eq. A.2's schedule,
epsilon-greedy, greedy); with separate networks every network moves by ``delta_old e``
and only the selected one gets the new gradient (eq. 3.17), the update skipping the
networks whose traces are exactly 0 (:func:`sarsalab.approx.mlp.update`'s live mask).

Records (module level, so numba caches the kernels that take them): ``Coding`` (the
input coding's arrays), ``Net`` (weights and traces), ``Hyper`` (the constants, by name;
the linear agent's names where its ``choose`` reads them) and ``State`` (the two forward
passes, of ``x_t`` and ``x_{t+1}``, in slots ``S_SLOT`` and ``1 - S_SLOT``, the counters
and the random stream).
:func:`make_kernels` compiles ``begin``, ``step`` and ``values`` per layout and coding,
with the sizes as compile-time constants (as connectionist's loop is made per layout); the
kernels allocate nothing and run without numba's reference counting.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from sarsalab.agents import linear as L
from sarsalab.approx.mlp import Layout, forward, gradient
from sarsalab.learners.connectionist import online_step
from sarsalab.validation import ConfigError, check_int

__all__ = [
    "COARSE",
    "CODINGS",
    "SCALED",
    "CoarseCoding",
    "Coding",
    "Hyper",
    "Net",
    "ScaledInputs",
    "State",
    "clear_traces",
    "encode_inputs",
    "kernels_for",
    "make_kernels",
    "online_update",
]

SCALED, COARSE = 0, 1
CODINGS = {"scaled": SCALED, "coarse": COARSE}

#: the random stream of the initial weights: the robot learners' ``INIT`` (6), so a seed
#: draws the same initial weights for the same layout
INIT = 6
#: the most actions the update's live mask (one bit per output block) can follow
MAX_ACTIONS = 62

# state.ints
S_SLOT, S_ACTION, S_STEPS, S_LIVE, S_DIVERGED = range(5)
# state.floats (choose reads and lowers the Boltzmann temperature there)
S_TEMP = L.S_TEMP

_EXP_MAX = 700.0  # as the robot's coding: exp(700) is finite; beyond it every unit is 0


class Coding(NamedTuple):
    """An input coding's arrays: per observation value ``low`` and ``scale`` (``1 / (high
    - low)`` scaled, ``w = 4N / r`` coarse) and its number of units ``units`` (1 when
    scaled); ``c[n - 1] = exp(-2 (2n - 1))``, the coarse units' thresholds as factors."""

    low: np.ndarray
    scale: np.ndarray
    units: np.ndarray
    c: np.ndarray


class Hyper(NamedTuple):
    """The MLP agent's constants, by name: the linear agent's that the shared action
    selection reads (``n_actions``, ``policy``, ``t_min``, ``beta``, ``epsilon``; the names
    of :class:`sarsalab.agents.linear.Hyper`), the update's ``rule``, ``eta``, ``gamma``,
    ``lam`` and ``corrected`` (:func:`~sarsalab.learners.connectionist.online_step`'s
    ``hyper``), the schedule's start ``t_max`` and the layout's sizes ``n_in`` and
    ``n_hid`` (inputs, hidden units per network; the outputs are ``n_actions``)."""

    eta: float
    gamma: float
    lam: float
    t_max: float
    t_min: float
    beta: float
    epsilon: float
    rule: int
    policy: int
    n_actions: int
    corrected: int
    n_in: int
    n_hid: int


#: :class:`Hyper` crosses into the kernels as the linear agent's
#: :class:`~sarsalab.agents.linear.Packed`, for the same reason (``L.pack``)
pack = L.pack


@njit(cache=True, inline="always", error_model="numpy")
def named(pk):
    """The :class:`Hyper` of packed arrays (the order of :func:`pack`)."""
    f, i = pk.f, pk.i
    return Hyper(f[0], f[1], f[2], f[3], f[4], f[5], f[6], i[0], i[1], i[2], i[3], i[4], i[5])


class Net(NamedTuple):
    """The flat weight vector ``w`` (:mod:`sarsalab.approx.mlp`'s layout) and its
    eligibility traces ``e``, one per weight (step size included, as ``g``)."""

    w: np.ndarray
    e: np.ndarray


class State(NamedTuple):
    """Per-step state: two forward passes (rows ``S_SLOT`` for ``x_t`` and ``1 - S_SLOT``
    for ``x_{t+1}``) of inputs ``x`` ``(2, I)``, hidden units ``hid`` ``(2, K H)``, values
    ``q`` and selection probabilities ``p`` ``(2, K)`` and gradient buffers ``g`` ``(2,
    n_weights)``; ``ints`` (``S_SLOT`` ...; ``S_LIVE`` the update's live mask),
    ``floats`` (``S_TEMP``) and the agent's random stream ``rng``."""

    x: np.ndarray
    hid: np.ndarray
    q: np.ndarray
    p: np.ndarray
    g: np.ndarray
    ints: np.ndarray
    floats: np.ndarray
    rng: np.ndarray


# --------------------------------------------------------------------------------------------
# input codings


@njit(cache=True, inline="always", error_model="numpy")
def _scaled(obs, cod, x):
    for i in range(cod.low.shape[0]):
        x[i] = (obs[i] - cod.low[i]) * cod.scale[i]


@njit(cache=True, inline="always", error_model="numpy")
def _coarse(obs, cod, x):
    j = 0
    for d in range(cod.low.shape[0]):
        e = math.exp(min(cod.scale[d] * (obs[d] - cod.low[d]), _EXP_MAX))
        for n in range(cod.units[d]):
            x[j] = 1.0 / (1.0 + e * cod.c[n])
            j += 1


@njit(cache=True, inline="always", error_model="numpy")
def encode_inputs(kind, obs, cod, x):
    """The MLP's inputs ``x`` from the observation ``obs`` by the coding ``kind``
    (``SCALED``, ``COARSE``) with its arrays ``cod`` (module docstring)."""
    if kind == COARSE:
        _coarse(obs, cod, x)
    else:
        _scaled(obs, cod, x)


@njit(cache=True, error_model="numpy", _nrt=False)
def _encode_py(kind, obs, cod, x):
    encode_inputs(kind, obs, cod, x)


def _bounds(
    name: str, low: ArrayLike, high: ArrayLike
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    lo = tuple(float(v) for v in np.atleast_1d(np.asarray(low, dtype=np.float64)))
    hi = tuple(float(v) for v in np.atleast_1d(np.asarray(high, dtype=np.float64)))
    if len(lo) != len(hi) or not lo:
        raise ConfigError(f"{name}: low and high need one entry per observation value")
    for d, (a, b) in enumerate(zip(lo, hi, strict=True)):
        if not (math.isfinite(a) and math.isfinite(b) and b > a):
            raise ConfigError(
                f"{name}: value {d} needs finite bounds with high > low, got [{a}, {b}]"
            )
    return lo, hi


class _Inputs:
    """What both codings share (each has ``kind``, ``n_obs``, ``n_inputs``, ``record()``
    and ``spec()``): the coding of one observation from Python."""

    def encode(self, obs: ArrayLike) -> np.ndarray:
        """The input vector of ``obs`` (compiled, as the agent's steps compute it)."""
        o = np.ascontiguousarray(obs, dtype=np.float64).reshape(-1)
        if o.shape[0] != self.n_obs:
            raise ConfigError(f"observation has {o.shape[0]} values, expected {self.n_obs}")
        x = np.empty(self.n_inputs)
        _encode_py(self.kind, o, self.record(), x)
        return x


@dataclass(frozen=True, init=False)
class ScaledInputs(_Inputs):
    """The raw observation scaled to ``[0, 1]`` by the bounds ``low``, ``high`` (finite,
    one pair per observation value; values outside are not clipped)."""

    low: tuple
    high: tuple
    kind = SCALED

    def __init__(self, low: ArrayLike, high: ArrayLike) -> None:
        lo, hi = _bounds("ScaledInputs", low, high)
        object.__setattr__(self, "low", lo)
        object.__setattr__(self, "high", hi)

    @property
    def n_obs(self) -> int:
        return len(self.low)

    @property
    def n_inputs(self) -> int:
        return len(self.low)

    def record(self) -> Coding:
        lo = np.array(self.low)
        return Coding(lo, 1.0 / (np.array(self.high) - lo), np.ones(len(lo), dtype=np.int64),
                      np.zeros(1))  # fmt: skip

    def spec(self) -> dict:
        return {"kind": "scaled", "low": list(self.low), "high": list(self.high)}


@dataclass(frozen=True, init=False)
class CoarseCoding(_Inputs):
    """The thesis's coarse coding (A.2, eqs. A.4-A.6): observation value ``d`` feeds
    ``n_units[d]`` sigmoid units over ``ranges[d]``, a number ``r`` (the thesis's ``[0,
    r]``) or a pair ``(low, high)``; ``n_units`` may be one integer for every value.  The
    units of value 0 come first, each value's unit ``n = 1`` first."""

    n_units: tuple
    ranges: tuple
    kind = COARSE

    def __init__(self, n_units: int | Sequence[int], ranges: Sequence) -> None:
        if isinstance(ranges, (int, float, np.number)) or not len(ranges):
            raise ConfigError(
                "CoarseCoding: ranges must be a sequence, one range r or (low, high) per "
                f"observation value, got {ranges!r}"
            )
        lows, highs = [], []
        for d, rg in enumerate(ranges):
            pair = np.atleast_1d(np.asarray(rg, dtype=np.float64))
            if pair.shape == (1,):
                pair = np.array([0.0, pair[0]])
            if pair.shape != (2,):
                raise ConfigError(f"CoarseCoding: ranges[{d}] must be r or (low, high), got {rg!r}")
            lows.append(pair[0])
            highs.append(pair[1])
        lo, hi = _bounds("CoarseCoding ranges", lows, highs)
        units = np.atleast_1d(n_units)
        if units.shape == (1,):
            units = np.repeat(units, len(lo))
        if units.shape != (len(lo),):
            raise ConfigError(
                f"CoarseCoding: n_units needs one entry per range ({len(lo)}), got {n_units!r}"
            )
        us = tuple(check_int(f"CoarseCoding n_units[{d}]", u, 1, 1000) for d, u in
                   enumerate(units.tolist()))  # fmt: skip
        object.__setattr__(self, "n_units", us)
        object.__setattr__(self, "ranges", tuple(zip(lo, hi, strict=True)))

    @property
    def n_obs(self) -> int:
        return len(self.n_units)

    @property
    def n_inputs(self) -> int:
        return int(sum(self.n_units))

    def record(self) -> Coding:
        lo = np.array([a for a, _ in self.ranges])
        r = np.array([b for _, b in self.ranges]) - lo
        n = np.array(self.n_units, dtype=np.int64)
        c = np.array([math.exp(-2.0 * (2 * k - 1)) for k in range(1, int(n.max()) + 1)])
        return Coding(lo, 4.0 * n / r, n, c)

    def spec(self) -> dict:
        return {"kind": "coarse", "n_units": list(self.n_units),
                "ranges": [list(p) for p in self.ranges]}  # fmt: skip


# --------------------------------------------------------------------------------------------
# begin / step / values, made per layout and coding


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def clear_traces(net, st):
    """Every trace to 0 (the start or end of an episode)."""
    e = net.e
    for j in range(e.shape[0]):
        e[j] = 0.0
    st.ints[S_LIVE] = 0


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def online_update(dims, net, hy, st, cur, a, a2, r, finished):
    """:func:`online_step` over the agent's records: the passes in slots ``cur`` (``x_t``)
    and ``1 - cur`` (``x_{t+1}``).  False (and nothing changed) if an error is not
    finite."""
    nxt = 1 - cur
    now_pass = (st.x[cur], st.hid[cur], st.q[cur], st.p[cur], st.g[cur])
    nxt_pass = (st.x[nxt], st.hid[nxt], st.q[nxt], st.p[nxt], st.g[nxt])
    hyper = (hy.rule, hy.eta, hy.gamma, hy.lam, hy.corrected != 0)
    _, ok, live = online_step(dims, net.w, net.e, now_pass, nxt_pass, a, a2, r, finished,
                              st.ints[S_LIVE], hyper)  # fmt: skip
    st.ints[S_LIVE] = live
    return ok


def make_kernels(multi: bool, coding: int) -> tuple:
    """``(begin, step, values)`` compiled for one shared hidden layer or separate networks
    (``multi``) and the input coding ``coding`` (``SCALED``, ``COARSE``), both compile-time
    constants, so numba caches four kernels on disk whatever the sizes; the sizes
    ``n_in``, ``n_hid`` and ``n_out`` are read from the constants (``hy.n_in``, ``hy.n_hid``,
    ``hy.n_actions``), the same numbers in the same order of operations as loops with fixed trip
    counts (the robot's training loops keep theirs compile-time: they run millions of steps
    in one call, where a step-wise agent pays a Python call per step anyway)::

        begin(cod, net, pk, st, obs) -> a_0
        step(cod, net, pk, st, obs, r, terminated, truncated) -> a_{t+1}
        values(cod, net, pk, st, obs, q_out)

    ``step`` returns -1 after a terminal step, -2 when a TD error is not finite (nothing
    is changed), -3 for a non-finite observation (both: the run diverged, at the step
    ``st.ints[S_DIVERGED]``)."""
    MULTI, CODING = bool(multi), int(coding)  # noqa: N806 (compile-time constants)

    # Only the input coding depends on CODING: the rest is compiled once per layout kind,
    # in the module-level _begin_rest_* / _step_rest_* (called by name, so that these
    # kernels still hit numba's disk cache: a dispatcher held in the closure would not).
    # Coding the inputs first changes no number: it writes only the slot's inputs.
    @njit(cache=True, error_model="numpy", _nrt=False)
    def begin(cod, net, pk, st, obs):
        """The first action of an episode (traces cleared); -3 for a non-finite
        observation."""
        hy = named(pk)
        if not L.finite(obs):
            return -3
        encode_inputs(CODING, obs, cod, st.x[st.ints[S_SLOT]])
        if MULTI:
            return _begin_rest_multi(net, hy, st)
        return _begin_rest_separate(net, hy, st)

    @njit(cache=True, error_model="numpy", _nrt=False)
    def step(cod, net, pk, st, obs, r, terminated, truncated):
        """Learn from ``(x_t, a_t) -> r -> obs`` and return ``a_{t+1}`` (-1 after a
        terminal step; -2 when a TD error stops being finite, -3 for a non-finite
        observation: the run then diverged)."""
        hy = named(pk)
        if not L.finite(obs):
            st.ints[S_DIVERGED] = st.ints[S_STEPS]
            return -3
        if not terminated:
            encode_inputs(CODING, obs, cod, st.x[1 - st.ints[S_SLOT]])
        if MULTI:
            return _step_rest_multi(net, hy, st, r, terminated, truncated)
        return _step_rest_separate(net, hy, st, r, terminated, truncated)

    @njit(cache=True, error_model="numpy", _nrt=False)
    def values(cod, net, pk, st, obs, q_out):
        """``Q(obs, .)`` into ``q_out`` (uses the free slot's input and hidden buffers)."""
        hy = named(pk)
        n_in, n_hid, n_out = hy.n_in, hy.n_hid, hy.n_actions
        nxt = 1 - st.ints[S_SLOT]
        x = st.x[nxt]
        encode_inputs(CODING, obs, cod, x)
        forward(net.w, x, n_in, n_hid, n_out, MULTI, st.hid[nxt], q_out)

    return begin, step, values


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def _begin_coded(multi, net, hy, st):
    """The rest of ``begin`` once the current slot holds the coded inputs."""
    n_in, n_hid, n_out = hy.n_in, hy.n_hid, hy.n_actions
    clear_traces(net, st)
    cur = st.ints[S_SLOT]
    x = st.x[cur]
    hid = st.hid[cur]
    q = st.q[cur]
    forward(net.w, x, n_in, n_hid, n_out, multi, hid, q)
    a = L.choose(hy, st, q, st.p[cur])
    gradient(net.w, x, n_in, n_hid, n_out, multi, hid, q, a, hy.eta, st.g[cur])
    st.ints[S_ACTION] = a
    return a


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def _step_coded(multi, net, hy, st, r, terminated, truncated):
    """The rest of ``step`` once the next slot holds the coded inputs (unless the step
    was terminal)."""
    n_in, n_hid, n_out = hy.n_in, hy.n_hid, hy.n_actions
    cur = st.ints[S_SLOT]
    nxt = 1 - cur
    a2 = 0
    if not terminated:
        x_n = st.x[nxt]
        q_n = st.q[nxt]
        forward(net.w, x_n, n_in, n_hid, n_out, multi, st.hid[nxt], q_n)
        a2 = L.choose(hy, st, q_n, st.p[nxt])
    dims = (n_in, n_hid, n_out, multi)
    if not online_update(dims, net, hy, st, cur, st.ints[S_ACTION], a2, r, terminated):
        st.ints[S_DIVERGED] = st.ints[S_STEPS]
        return -2
    st.ints[S_STEPS] += 1
    if terminated or truncated:
        clear_traces(net, st)
    if terminated:
        a2 = -1
    st.ints[S_SLOT] = nxt
    st.ints[S_ACTION] = a2
    return a2


@njit(cache=True, error_model="numpy", _nrt=False)
def _begin_rest_separate(net, hy, st):
    return _begin_coded(False, net, hy, st)


@njit(cache=True, error_model="numpy", _nrt=False)
def _begin_rest_multi(net, hy, st):
    return _begin_coded(True, net, hy, st)


@njit(cache=True, error_model="numpy", _nrt=False)
def _step_rest_separate(net, hy, st, r, terminated, truncated):
    return _step_coded(False, net, hy, st, r, terminated, truncated)


@njit(cache=True, error_model="numpy", _nrt=False)
def _step_rest_multi(net, hy, st, r, terminated, truncated):
    return _step_coded(True, net, hy, st, r, terminated, truncated)


_KERNELS: dict = {}


def kernels_for(layout: Layout, coding: int) -> tuple:
    """:func:`make_kernels` for ``layout``'s kind (one network or several) and ``coding``,
    made once per process."""
    key = (bool(layout.args[3]), int(coding))
    if key not in _KERNELS:
        _KERNELS[key] = make_kernels(*key)
    return _KERNELS[key]


def inputs_from_spec(spec: dict) -> ScaledInputs | CoarseCoding:
    """The input coding a ``spec()`` dict describes (a saved agent's), or a ConfigError."""
    kind = spec.get("kind") if isinstance(spec, dict) else None
    args = {k: v for k, v in (spec or {}).items() if k != "kind"}
    try:
        if kind == "scaled":
            return ScaledInputs(**args)
        if kind == "coarse":
            return CoarseCoding(**args)
    except TypeError as e:
        raise ConfigError(f"inputs: {e}") from None
    raise ConfigError(f"inputs: kind must be scaled or coarse, got {spec!r}")
