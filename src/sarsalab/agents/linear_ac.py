"""Chapter 5's real-valued learners over linear features (issue 26 §2): AHC with a Gaussian
ASLA or an SRV actor, and Q-AHC, over tile coding, an RBF lattice or a table, one trace per
weight, for any bounded Gymnasium ``Box`` action space; one compiled call per ``begin`` /
``step``.

>>> agent = LinearACAgent([-1.0], [1.0], Tiles(16, (8, 8), lo, hi), learner="ahc")
>>> a = agent.begin(obs)            # a float64 array of the Box's shape
>>> a = agent.step(reward, obs, terminated, truncated)

The networks are chapter 5's with the MLP replaced by the features (a network without a
hidden layer): over the features ``phi(x)`` of the observation, for option ``o`` of K
(AHC and SRV: K = 1) and action component ``c`` of C::

    Q_o(x)         = w_{Q,o} . phi(x)              a linear unit: any return, any sign
    mu_{o,c}(x)    = s(w_{mu,o,c} . phi(x))        the thesis's sigmoid output: a fraction
                                                   of the component's range
    sigma_{o,c}(x) = sigma_min + (sigma_max - sigma_min) s(w_{sig,o,c} . phi(x))     ASLA
                   = sigma_min + (sigma_max - sigma_min) (1 - clip(V', 0, 1))         SRV,
                     V' = (Q_0(x) - value_low) / (value_high - value_low)

(``s`` the logistic function).  The critic (Q-AHC: each option's Q) is linear, so it
needs no map of the rewards into (0, 1), which the sigmoid networks of
:class:`~sarsalab.agents.ac_agent.ACAgent` do; SRV's sigma reads the critic through the
value range ``[value_low, value_high]`` (the thesis's payoffs lie in [0, 1]).

Per step, as :mod:`sarsalab.learners.actor_critic`'s networks (its module docstring)::

    at x_t: o_t epsilon-greedy over Q(x_t, .) (ties at random); per component
            z = mu + sigma n, u = bound(z) in [0, 1]; action = low + (high - low) u;
            the gradients with the weights of that moment (eqs. 5.3, 5.4-5.5, 5.7):
                g_Q   = eta phi(x_t)                                (option o_t's Q)
                g_mu  = eta_actor c_mu s'(.) phi(x_t)               (o_t's elements)
                g_sig = eta_actor c_sig (sigma_max - sigma_min) s'(.) phi(x_t)   (ASLA)
            (c_mu, c_sig the log-likelihood coefficients, boosted unless boosted=False)
    at x_{t+1} (not terminated): the same, giving o_{t+1}
    delta = r + gamma Q_{o_{t+1}}(x_{t+1}) - Q_{o_t}(x_t)    (no bootstrap if terminated)
    every network j:  w_j += delta (g_j + e_j);  e_j = gamma lambda (e_j + g_j)
    terminated or truncated: e = 0 (a truncated step still bootstraps)

One trace per weight, as chapter 5's networks have; the traces are kept on a live list of
the features touched this episode, so a step costs the active features × the networks
plus the live traces × the networks, not the table (issue 26 §5).  The initial critic
value ``initial_value`` is spread over the active features of a binary featuriser (as
:class:`~sarsalab.agents.agent.Agent`'s); the actors start at 0: mu at the middle of the
range, ASLA's sigma at the middle of its range.  ``tests/test_linear_ac.py`` checks the
kernels against a plain-Python twin of these equations, step by step.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from sarsalab import _rng
from sarsalab import policy as pol
from sarsalab.agents import linear as L
from sarsalab.agents.agent import Direct, StepIO
from sarsalab.agents.features import start_weight
from sarsalab.agents.featurize import FAMILY, FEATURES, RBF_LATTICE, TILE_CODING, featurize
from sarsalab.approx import gaussian as G
from sarsalab.learners.ac_records import STEERING_LEARNERS, ACParams
from sarsalab.params import check_fields, default_of, param, specs
from sarsalab.validation import ConfigError, check_int

__all__ = ["LinearACAgent", "LinearACParams"]

#: the random stream of the greedy action's ties (as ACAgent's): training draws never move
EVAL_AGENT = 3
# state.ints
S_SLOT, S_STEPS, S_NLIVE, S_DIVERGED, S_EPISODES = range(5)
# rows of state.unit: the sample, the mean, sigma and the two sigmoid outputs, per component
U_Z, U_MU, U_SIG, U_FMU, U_FSIG = range(5)


@dataclass(frozen=True)
class LinearACParams:
    """Every option of :class:`LinearACAgent` with its default, range and help (the one
    home of each; chapter 5's actor options default to :class:`ACParams`'s)."""

    learner: str = param("ahc", "chapter 5's learner", choices=STEERING_LEARNERS)
    elements: int = param(default_of(ACParams, "elements"), "q-ahc: options K", lo=1, hi=20)
    eta: float = param(0.1, "the critic's (Q's) step size per feature", lo=0.0, lo_open=True)
    eta_actor: float = param(0.1, "the actors' step size per feature", lo=0.0, lo_open=True)
    lam: float = param(0.9, "lambda", lo=0.0, hi=1.0)
    gamma: float = param(1.0, "discount", lo=0.0, hi=1.0)
    epsilon: float = param(0.0, "q-ahc: epsilon-greedy over the options", lo=0.0, hi=1.0)
    sigma_min: float = param(default_of(ACParams, "sigma_min"), "sigma at f_s = 0, a "
                             "fraction of the range", lo=0.0, hi=1.0, lo_open=True)  # fmt: skip
    sigma_max: float = param(default_of(ACParams, "sigma_max"), "sigma at f_s = 1, a "
                             "fraction of the range (>= sigma_min)", hi=1.0)  # fmt: skip
    bound: str = param(default_of(ACParams, "bound"), "how a sample is kept in its range",
                       choices=G.BOUNDS, plural="bounds")  # fmt: skip
    boosted: bool = param(default_of(ACParams, "boosted"), "boosted log-likelihood "
                          "coefficients (section 5.1.1)")  # fmt: skip
    initial_value: float = param(0.0, "the critic's (each Q's) start")
    value_low: float = param(0.0, "srv: the critic value read as no success (sigma_max)")
    value_high: float = param(1.0, "srv: the critic value read as success (sigma_min)")

    def __post_init__(self) -> None:
        check_fields(self)
        if self.sigma_max < self.sigma_min:
            raise ConfigError(f"sigma_max = {self.sigma_max} is below sigma_min = "
                              f"{self.sigma_min}: allowed [{self.sigma_min}, 1]")  # fmt: skip
        if not self.value_high > self.value_low:
            raise ConfigError(f"value_high = {self.value_high} must be above value_low = "
                              f"{self.value_low}")  # fmt: skip

    @property
    def n_options(self) -> int:
        return self.elements if self.learner == "q-ahc" else 1


class Hyper(NamedTuple):
    """The compiled constants (:class:`LinearACParams` as numbers; floats first, then ints,
    the order of :func:`sarsalab.agents.linear.pack`)."""

    eta: float
    eta_actor: float
    gamma: float
    lam: float
    epsilon: float
    sigma_min: float
    sigma_max: float
    value_low: float
    value_high: float
    n_opt: int
    n_comp: int
    n_features: int
    n_nets: int
    asla: int
    boosted: int
    bound: int
    kind: int


@njit(cache=True, inline="always", error_model="numpy")
def named(pk):
    """The :class:`Hyper` of a :class:`~sarsalab.agents.linear.Packed`."""
    f, i = pk.f, pk.i
    return Hyper(f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8],
                 i[0], i[1], i[2], i[3], i[4], i[5], i[6], i[7])  # fmt: skip


class Net(NamedTuple):
    """Weights ``w`` and traces ``e`` (network ``j`` at ``[j n_features, (j + 1)
    n_features)``: the K Q networks, then the K × C means, then ASLA's K × C sigmas), the
    live list of features ``live`` with each feature's place ``pos`` (-1: not live), and the
    action box ``box`` (row 0 the lows, row 1 the highs)."""

    w: np.ndarray
    e: np.ndarray
    live: np.ndarray
    pos: np.ndarray
    box: np.ndarray


class State(NamedTuple):
    """Per-step state: the active features of ``x_t`` and ``x_{t+1}`` (``idx``, ``val``
    shaped ``(2, max_active)``, counts ``kk``), the option values ``q`` ``(2, K)`` and a
    scratch ``p`` ``(K,)``, the options ``opt`` ``(2,)``, the units ``unit`` ``(2, 5, C)``
    (rows U_Z ...), ``ints`` (S_SLOT ...) and the stream ``rng``."""

    idx: np.ndarray
    val: np.ndarray
    kk: np.ndarray
    q: np.ndarray
    p: np.ndarray
    opt: np.ndarray
    unit: np.ndarray
    ints: np.ndarray
    rng: np.ndarray


@njit(cache=True, inline="always", error_model="numpy")
def _logistic(x):
    return 1.0 / (1.0 + math.exp(-x))


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def _dot(w, base, idx, val, k):
    s = 0.0
    for j in range(k):
        s += val[j] * w[base + idx[j]]
    return s


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def act(hy, net, st, slot, explore, action):
    """The option and the actions at the features of ``slot`` (sampled if ``explore``,
    else the greedy option's means), into ``st`` and ``action``."""
    k, idx, val, nf = st.kk[slot], st.idx[slot], st.val[slot], hy.n_features
    q = st.q[slot]
    for o in range(hy.n_opt):
        q[o] = _dot(net.w, o * nf, idx, val, k)
    if explore:
        o = pol.epsilon_greedy(q, hy.epsilon, st.rng, st.p, hy.n_opt)
    else:
        o = pol.greedy(q, st.rng, st.p, hy.n_opt)
    st.opt[slot] = o
    u = st.unit[slot]
    n_el = hy.n_opt * hy.n_comp
    for c in range(hy.n_comp):
        net_mu = hy.n_opt + o * hy.n_comp + c
        fmu = _logistic(_dot(net.w, net_mu * nf, idx, val, k))
        if hy.asla:
            fs = _logistic(_dot(net.w, (net_mu + n_el) * nf, idx, val, k))
            sigma = G.sigma_of(fs, hy.sigma_min, hy.sigma_max)
        else:
            fs = (q[0] - hy.value_low) / (hy.value_high - hy.value_low)
            sigma = G.srv_sigma(fs, hy.sigma_min, hy.sigma_max)
        z = fmu + sigma * G.normal(st.rng) if explore else fmu
        u[U_Z, c] = z
        u[U_MU, c] = fmu
        u[U_SIG, c] = sigma
        u[U_FMU, c] = fmu
        u[U_FSIG, c] = fs
        lo, hi = net.box[0, c], net.box[1, c]
        action[c] = lo + (hi - lo) * G.bound(z, 0.0, 1.0, hy.bound)
    return o


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def clear_traces(hy, net, st):
    """Every live trace to 0 and the live list emptied (an episode's end)."""
    nf = hy.n_features
    for m in range(st.ints[S_NLIVE]):
        i = net.live[m]
        net.pos[i] = -1
        for j in range(hy.n_nets):
            net.e[j * nf + i] = 0.0
    st.ints[S_NLIVE] = 0


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def _add_gradient(net, base, idx, val, k, coef, delta, decay):
    """``w += delta g``, ``e += decay g`` for the gradient ``g = coef phi`` of one network."""
    for j in range(k):
        g = coef * val[j]
        t = base + idx[j]
        net.w[t] += delta * g
        net.e[t] += decay * g


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def td_update(hy, net, st, cur, r, q_next):
    """The update of the module docstring for the step from ``x_t`` (slot ``cur``); 0, or
    -2 if the TD error is not finite."""
    o = st.opt[cur]
    delta = r + hy.gamma * q_next - st.q[cur, o]
    if not math.isfinite(delta):
        return -2
    k, idx, val, nf = st.kk[cur], st.idx[cur], st.val[cur], hy.n_features
    for j in range(k):  # x_t's features join the live list
        i = idx[j]
        if net.pos[i] < 0:
            n = st.ints[S_NLIVE]
            net.live[n] = i
            net.pos[i] = n
            st.ints[S_NLIVE] = n + 1
    decay = hy.gamma * hy.lam
    for m in range(st.ints[S_NLIVE]):  # w += delta e;  e = decay e  (every network)
        i = net.live[m]
        for jn in range(hy.n_nets):
            t = jn * nf + i
            net.w[t] += delta * net.e[t]
            net.e[t] *= decay
    # the new gradients of the networks selected at x_t: w += delta g;  e += decay g
    _add_gradient(net, o * nf, idx, val, k, hy.eta, delta, decay)
    u = st.unit[cur]
    n_el = hy.n_opt * hy.n_comp
    for c in range(hy.n_comp):
        c_mu, c_sig = G.ll_coefficients(u[U_Z, c], u[U_MU, c], u[U_SIG, c], hy.boosted != 0)
        net_mu = hy.n_opt + o * hy.n_comp + c
        fmu = u[U_FMU, c]
        coef = hy.eta_actor * c_mu * fmu * (1.0 - fmu)
        _add_gradient(net, net_mu * nf, idx, val, k, coef, delta, decay)
        if hy.asla:
            fs = u[U_FSIG, c]
            coef = hy.eta_actor * c_sig * (hy.sigma_max - hy.sigma_min) * fs * (1.0 - fs)
            _add_gradient(net, (net_mu + n_el) * nf, idx, val, k, coef, delta, decay)
    return 0


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def begin_episode(family, feat, net, hy, st, obs, action):
    """The first action of an episode into ``action``; 0, or -3 for a non-finite
    observation."""
    if not L.finite(obs):
        st.ints[S_DIVERGED] = st.ints[S_STEPS]
        return -3
    clear_traces(hy, net, st)
    st.ints[S_SLOT] = 0
    st.kk[0] = featurize(family, hy.kind, obs, feat, st.idx[0], st.val[0])
    act(hy, net, st, 0, True, action)
    st.ints[S_EPISODES] += 1
    return 0


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def learn_step(family, feat, net, hy, st, obs, r, terminated, truncated, action):
    """Learn from the step to ``obs`` and put the next action in ``action``; 0, -1 after a
    terminal step, -2 (diverged) or -3 (a non-finite observation)."""
    if not L.finite(obs):
        st.ints[S_DIVERGED] = st.ints[S_STEPS]
        return -3
    cur = st.ints[S_SLOT]
    nxt = 1 - cur
    q_next = 0.0
    if not terminated:  # act at x_{t+1} with the weights before the update
        st.kk[nxt] = featurize(family, hy.kind, obs, feat, st.idx[nxt], st.val[nxt])
        q_next = st.q[nxt, act(hy, net, st, nxt, True, action)]
    if td_update(hy, net, st, cur, r, q_next) != 0:
        st.ints[S_DIVERGED] = st.ints[S_STEPS]
        return -2
    st.ints[S_STEPS] += 1
    st.ints[S_SLOT] = nxt
    if terminated or truncated:
        clear_traces(hy, net, st)
    return -1 if terminated else 0


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def greedy_of(family, feat, net, hy, st, obs, action, q_out):
    """The greedy option's means at ``obs`` into ``action`` and the option values into
    ``q_out``, through the scratch state ``st`` (slot 0)."""
    st.kk[0] = featurize(family, hy.kind, obs, feat, st.idx[0], st.val[0])
    act(hy, net, st, 0, False, action)
    for o in range(hy.n_opt):
        q_out[o] = st.q[0, o]


# one compiled begin / step / greedy per featuriser family, at module level (cached on disk)
@njit(cache=True, error_model="numpy", _nrt=False)
def _begin_features(feat, net, pk, st, obs, action):
    return begin_episode(FEATURES, feat, net, named(pk), st, obs, action)


@njit(cache=True, error_model="numpy", _nrt=False)
def _begin_tiles(feat, net, pk, st, obs, action):
    return begin_episode(TILE_CODING, feat, net, named(pk), st, obs, action)


@njit(cache=True, error_model="numpy", _nrt=False)
def _begin_rbf(feat, net, pk, st, obs, action):
    return begin_episode(RBF_LATTICE, feat, net, named(pk), st, obs, action)


@njit(cache=True, error_model="numpy", _nrt=False)
def _step_features(feat, net, pk, st, obs, r, terminated, truncated, action):
    return learn_step(FEATURES, feat, net, named(pk), st, obs, r, terminated, truncated, action)


@njit(cache=True, error_model="numpy", _nrt=False)
def _step_tiles(feat, net, pk, st, obs, r, terminated, truncated, action):
    return learn_step(TILE_CODING, feat, net, named(pk), st, obs, r, terminated, truncated,
                      action)  # fmt: skip


@njit(cache=True, error_model="numpy", _nrt=False)
def _step_rbf(feat, net, pk, st, obs, r, terminated, truncated, action):
    return learn_step(RBF_LATTICE, feat, net, named(pk), st, obs, r, terminated, truncated,
                      action)  # fmt: skip


@njit(cache=True, error_model="numpy", _nrt=False)
def _greedy_features(feat, net, pk, st, obs, action, q_out):
    greedy_of(FEATURES, feat, net, named(pk), st, obs, action, q_out)


@njit(cache=True, error_model="numpy", _nrt=False)
def _greedy_tiles(feat, net, pk, st, obs, action, q_out):
    greedy_of(TILE_CODING, feat, net, named(pk), st, obs, action, q_out)


@njit(cache=True, error_model="numpy", _nrt=False)
def _greedy_rbf(feat, net, pk, st, obs, action, q_out):
    greedy_of(RBF_LATTICE, feat, net, named(pk), st, obs, action, q_out)


_KERNELS = {
    FEATURES: (_begin_features, _step_features, _greedy_features),
    TILE_CODING: (_begin_tiles, _step_tiles, _greedy_tiles),
    RBF_LATTICE: (_begin_rbf, _step_rbf, _greedy_rbf),
}


def _state(k: int, n_opt: int, n_comp: int, rng: np.ndarray) -> State:
    ints = np.zeros(5, dtype=np.int64)
    ints[S_DIVERGED] = -1
    return State(np.zeros((2, k), dtype=np.int64), np.zeros((2, k)), np.zeros(2, dtype=np.int64),
                 np.zeros((2, n_opt)), np.zeros(n_opt), np.zeros(2, dtype=np.int64),
                 np.zeros((2, 5, n_comp)), ints, rng)  # fmt: skip


class LinearACAgent(StepIO):
    """Chapter 5's ``learner`` (``"ahc"``, ``"srv"`` or ``"q-ahc"``) over the Box action
    space ``[low, high]`` (finite bounds, one pair per component), its networks linear in
    the features of ``features`` (:mod:`sarsalab.agents.features`: ``Tiles``, ``RBF``,
    ``GridTable``, ``DiscreteTable``); the options are :class:`LinearACParams`'s, ``seed``
    the agent's stream (the AGENT stream; the greedy ties the EVAL_AGENT one).

    ``begin`` and ``step`` return the agent's own float64 action buffer, overwritten by
    the next call: copy it to keep it."""

    @staticmethod
    def options() -> tuple[str, ...]:
        """The keyword options: ``seed`` and every field of :class:`LinearACParams`."""
        return ("seed", *specs(LinearACParams))

    def __init__(self, low: ArrayLike, high: ArrayLike, features, *, seed: int = 0,
                 **options) -> None:  # fmt: skip
        unknown = sorted(set(options) - set(specs(LinearACParams)))
        if unknown:
            raise ConfigError(
                f"unknown option {unknown[0]!r} of LinearACAgent; its options are: "
                + ", ".join(specs(LinearACParams))
            )
        params = LinearACParams(**options)
        seed = check_int("seed", seed, 0)
        lo = np.asarray(low, dtype=np.float64).reshape(-1)
        hi = np.asarray(high, dtype=np.float64).reshape(-1)
        if lo.shape != hi.shape or lo.size < 1:
            raise ConfigError("low and high need one value each per action component")
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi > lo)):
            raise ConfigError(f"the action box must be finite with high > low, got {lo}, {hi}")
        for name in ("size", "max_active", "record", "kind"):
            if not hasattr(features, name):
                raise ConfigError(f"features must be a featuriser of sarsalab.agents.features, "
                                  f"got {type(features).__name__}")  # fmt: skip
        self.params, self.features = params, features
        self.low, self.high, self.action_dim = lo, hi, int(lo.size)
        n_opt, n_comp, nf, k = params.n_options, lo.size, features.size, features.max_active
        asla = params.learner != "srv"
        n_nets = n_opt + n_opt * n_comp * (2 if asla else 1)
        self.n_nets = n_nets
        self.config = {**asdict(params), "seed": seed}
        self._hy = L.pack(Hyper(
            eta=params.eta, eta_actor=params.eta_actor, gamma=params.gamma, lam=params.lam,
            epsilon=params.epsilon, sigma_min=params.sigma_min, sigma_max=params.sigma_max,
            value_low=params.value_low, value_high=params.value_high, n_opt=n_opt,
            n_comp=n_comp, n_features=nf, n_nets=n_nets, asla=int(asla),
            boosted=int(params.boosted), bound=G.BOUNDS.index(params.bound),
            kind=int(features.kind),
        ))  # fmt: skip
        self._feat = features.record()
        w = np.zeros(n_nets * nf)
        w[: n_opt * nf] = start_weight(features, params.initial_value)  # the critic's start
        self._net = Net(w, np.zeros(n_nets * nf), np.zeros(nf, dtype=np.int64),
                        np.full(nf, -1, dtype=np.int64), np.array([lo, hi]))  # fmt: skip
        self._st = _state(k, n_opt, n_comp, _rng.make_stream(seed, _rng.AGENT))
        self._gst = _state(k, n_opt, n_comp, _rng.make_stream(seed, EVAL_AGENT))
        begin, step, greedy = _KERNELS[FAMILY[features.kind]]
        self._begin, self._step, self._greedy = Direct(begin), Direct(step), Direct(greedy)
        self._obs = np.zeros(features.n_obs)
        self._action = np.zeros(n_comp)
        self._greedy_out = np.zeros(n_comp)
        self._q_out = np.zeros(n_opt)

    def begin(self, obs: ArrayLike) -> np.ndarray:
        """The first action of an episode from its first observation (the agent's buffer)."""
        self._check(self._begin(self._feat, self._net, self._hy, self._st, self._as_obs(obs),
                                self._action))  # fmt: skip
        return self._action

    def step(self, reward: float, obs: ArrayLike, terminated: bool,
             truncated: bool = False) -> np.ndarray:  # fmt: skip
        """Learn from the last action's ``reward`` and next observation and return the next
        action (the agent's buffer; after a terminal step it holds the last action).
        Raises FloatingPointError naming the step when a TD error or an observation stops
        being finite (the run diverged)."""
        self._check(self._step(self._feat, self._net, self._hy, self._st, self._as_obs(obs),
                               float(reward), bool(terminated), bool(truncated),
                               self._action))  # fmt: skip
        return self._action

    def end(self) -> None:
        """End an episode early (the traces are cleared; the next call is ``begin``)."""
        nf = self.features.size
        live = self._net.live[: self._st.ints[S_NLIVE]]
        for j in range(self.n_nets):
            self._net.e[j * nf + live] = 0.0
        self._net.pos[live] = -1
        self._st.ints[S_NLIVE] = 0

    def greedy_action(self, obs: ArrayLike) -> np.ndarray:
        """The greedy option's mean actions at ``obs`` (no noise, no learning; a new array;
        ties between options at random from the EVAL_AGENT stream)."""
        self._greedy(self._feat, self._net, self._hy, self._gst, self._as_obs(obs),
                     self._greedy_out, self._q_out)  # fmt: skip
        return self._greedy_out.copy()

    def values(self, obs: ArrayLike) -> np.ndarray:
        """The option values ``Q(obs, o)`` (ahc and srv: the critic's ``V(obs)``)."""
        self.greedy_action(obs)
        return self._q_out.copy()

    @property
    def steps(self) -> int:
        """Updates made so far."""
        return int(self._st.ints[S_STEPS])

    @property
    def episodes(self) -> int:
        """Episodes begun so far."""
        return int(self._st.ints[S_EPISODES])

    @property
    def weights(self) -> np.ndarray:
        """The weights, shaped ``(networks, features.size)`` (a view)."""
        return self._net.w.reshape(self.n_nets, self.features.size)

    @property
    def traces(self) -> np.ndarray:
        """The traces, one per weight, shaped as :attr:`weights` (a view)."""
        return self._net.e.reshape(self.n_nets, self.features.size)
