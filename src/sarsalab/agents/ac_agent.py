"""The step-wise agent with chapter 5's real-valued learners (AHC with Gaussian ASLA or SRV
actors, Q-AHC) over any bounded Gymnasium ``Box`` action space (issue 13 §1), one compiled
call per ``begin`` / ``step``.

>>> agent = ACAgent([-2.0], [2.0], ScaledInputs([-1, -1, -8], [1, 1, 8]), learner="q-ahc")
>>> a = agent.begin(obs)            # a float64 array of the Box's shape
>>> a = agent.step(reward, obs, terminated, truncated)

The learners are those of :mod:`sarsalab.learners.actor_critic` (its module docstring has
the equations) with ``n_comp`` = the Box's dimension: ``ahc`` and ``srv`` a critic and one
element (mu and sigma networks, or mu with sigma from the critic) per component, ``q-ahc``
``elements`` = K options, each a Q network and its own element for every component.  The
actors work in fractions ``u`` of each component's range; the action is ``low + (high -
low) u``, per component, so it always lies within the Box's bounds.

Per call, the robot's training loop (:func:`~sarsalab.learners.actor_critic._make_train_kernel`)
step for step::

    begin(x_0):  e = 0 (and the restart remedy's trial start);  T = the option selector's
                 temperature of this episode (t_start to t_end over t_trials episodes);
                 act at x_0 (options, sampled actions, the gradients g_0)
    step(r_t, x_{t+1}):
        not terminated: act at x_{t+1} (with the weights before the update)
        td_update: each system's TD error (eqs. 5.1, 5.6; no bootstrap if terminated),
                    w += eps (g_t + e);  e = gamma lambda (e + g_t)
        the two passes swap;  terminated or truncated: e = 0 (a truncated step still
        bootstraps from x_{t+1}, as :class:`~sarsalab.agents.mlp_agent.MLPAgent`; the robot
        has no truncation: its time-out is a final payoff)

Both kernels are module-level ``@njit(cache=True)`` functions taking the sizes as a tuple
(one compiled kernel, cached on disk, serves every layout; ``act`` and ``td_update`` they
call through actor_critic's ``act_kernel`` / ``td_update_kernel``, compiled once for them
and the sequence checks), allocate nothing and run
without numba's reference counting; the status codes -2 (a TD error not finite, or a
weight beyond 1e15 at an episode's end: diverged) and -3 (a non-finite observation) become
FloatingPointError (:class:`~sarsalab.agents.agent.StepIO`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from sarsalab import _rng
from sarsalab.agents import linear as L
from sarsalab.agents import mlp as M
from sarsalab.agents.agent import Direct, StepIO
from sarsalab.approx.mlp import all_within, forward_one
from sarsalab.learners import actor_critic as AC
from sarsalab.learners import robot_core as core
from sarsalab.learners.connectionist import Net
from sarsalab.params import default_of, specs
from sarsalab.validation import ConfigError, check_choice, check_int

__all__ = ["ACAgent", "ACSpec", "ACState"]

#: the random stream of the greedy action's ties (the robot's EVAL_AGENT): greedy_action
#: never moves the training draws
EVAL_AGENT = 3
# state.ints
S_SLOT, S_ACTIVE, S_STEPS, S_LIVE, S_DIVERGED, S_EPISODES, S_GIVEN = range(7)
# state.floats
S_TEMP = 0


class ACState(NamedTuple):
    """Per-step state: two passes over every network (rows ``S_SLOT`` for ``x_t`` and
    ``1 - S_SLOT`` for ``x_{t+1}``) of inputs ``x``, hidden units ``hid``, outputs ``out``,
    gradients ``g``, options ``opt`` (int64) and bounded fractions ``u``; ``ints``
    (``S_SLOT``, ``S_ACTIVE`` the bit set of the networks with a gradient at ``x_t``,
    ``S_STEPS``, ``S_LIVE``, ``S_DIVERGED``, ``S_EPISODES``, ``S_GIVEN``), ``floats``
    (``S_TEMP``: this episode's temperature), the agent's stream ``rng``, and
    ``given_opt`` / ``given_z``: with ``ints[S_GIVEN]`` set, the next call takes these
    options and standard normals instead of drawing (a test hook)."""

    x: np.ndarray
    hid: np.ndarray
    out: np.ndarray
    g: np.ndarray
    opt: np.ndarray
    u: np.ndarray
    ints: np.ndarray
    floats: np.ndarray
    rng: np.ndarray
    given_opt: np.ndarray
    given_z: np.ndarray


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def _pass(st, k):
    return AC.ACPass(st.x[k], st.hid[k], st.out[k], st.g[k], st.opt[k], st.u[k])


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def _draw(st):
    return AC.Draw(st.floats[S_TEMP], st.rng, True, st.ints[S_GIVEN] != 0, st.given_opt,
                   st.given_z)  # fmt: skip


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def _to_action(hyper, u, action):
    for c in range(u.shape[0]):
        action[c] = hyper.act_lo[c] + (hyper.act_hi[c] - hyper.act_lo[c]) * u[c]


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def _clear(net, st):
    e = net.e
    for j in range(e.shape[0]):
        e[j] = 0.0
    st.ints[S_LIVE] = 0


class ACSpec(NamedTuple):
    """What a run never changes: the sizes ``dims`` (:func:`~sarsalab.learners.actor_critic.
    dims_of`), the architecture's ``tables``, the constants ``hyper``, and the input
    coding's ``kind`` and arrays ``cod`` (:mod:`sarsalab.agents.mlp`)."""

    dims: tuple
    tables: AC.Tables
    hyper: AC.ACHyper
    kind: int
    cod: M.Coding


@njit(cache=True, error_model="numpy", _nrt=False)
def _begin(spec, net, st, shared, rs_on, restart, obs, action):
    """The first action of an episode into ``action`` (traces cleared, the restart
    remedy's trial start, this episode's temperature); 0, or -3 for a non-finite
    observation."""
    dims, tables, hyper, kind, cod = spec
    if not L.finite(obs):
        st.ints[S_DIVERGED] = st.ints[S_STEPS]
        return -3
    n_in, n_hid, n_el = dims[0], dims[1], dims[5]
    nb = n_hid * (n_in + 1) + n_hid + 1
    _clear(net, st)
    if rs_on:
        _restart_start(net.w, nb, n_el, tables, restart)
    st.floats[S_TEMP] = core.temperature(st.ints[S_EPISODES], hyper.t_start, hyper.t_end,
                                         hyper.t_trials)  # fmt: skip
    st.ints[S_EPISODES] += 1
    ps = _pass(st, st.ints[S_SLOT])
    M.encode_inputs(kind, obs, cod, ps.x)
    st.ints[S_ACTIVE] = AC.act_kernel(dims, tables, hyper, net.w, ps, shared, _draw(st), rs_on,
                                      restart)  # fmt: skip
    st.ints[S_GIVEN] = 0
    _to_action(hyper, ps.u, action)
    return 0


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def _restart_start(w, nb, n_el, tables, restart):
    AC.restart_elements(w, nb, n_el, tables, restart, 0)


@njit(cache=True, error_model="numpy", _nrt=False)
def _step(spec, net, st, shared, rs_on, restart, obs, r, terminated, truncated, action):
    """Learn from ``(x_t, u_t) -> r -> obs`` and write the next action into ``action``:
    0, 1 after a terminal step (``action`` unchanged), -2 when a TD error is not finite
    (nothing changed) or a weight is beyond 1e15 at the episode's end, -3 for a non-finite
    observation."""
    dims, tables, hyper, kind, cod = spec
    if not L.finite(obs):
        st.ints[S_DIVERGED] = st.ints[S_STEPS]
        return -3
    cur = st.ints[S_SLOT]
    nxt = 1 - cur
    pt = _pass(st, cur)
    pn = _pass(st, nxt)
    act_n = 0
    if not terminated:
        M.encode_inputs(kind, obs, cod, pn.x)
        act_n = AC.act_kernel(dims, tables, hyper, net.w, pn, shared, _draw(st), rs_on, restart)
    st.ints[S_GIVEN] = 0
    ok, live = AC.td_update_kernel(dims, tables, hyper, net, pt, pn, shared.d, r, terminated,
                                    st.ints[S_ACTIVE], st.ints[S_LIVE])  # fmt: skip
    if not ok:
        st.ints[S_DIVERGED] = st.ints[S_STEPS]
        return -2
    st.ints[S_STEPS] += 1
    st.ints[S_LIVE] = live
    st.ints[S_SLOT] = nxt
    st.ints[S_ACTIVE] = act_n
    if terminated or truncated:
        _clear(net, st)
        if not all_within(net.w, core.BLOWUP):
            st.ints[S_DIVERGED] = st.ints[S_STEPS]
            return -2
    if terminated:
        return 1
    _to_action(hyper, pn.u, action)
    return 0


@njit(cache=True, error_model="numpy", _nrt=False)
def _greedy(dims, tables, hyper, kind, cod, w, ps, shared, rng, restart, obs, action):
    """The greedy option's mean actions at ``obs`` into ``action`` (no noise, no bonus, no
    learning; ``ps`` is scratch, ties of the greedy option drawn from ``rng``)."""
    M.encode_inputs(kind, obs, cod, ps.x)
    draw = AC.Draw(0.0, rng, False, False, ps.opt, ps.u)
    AC.act_kernel(dims, tables, hyper, w, ps, shared, draw, AC.never_restarts(dims), restart)
    _to_action(hyper, ps.u, action)


@njit(cache=True, error_model="numpy", _nrt=False)
def _values(dims, tables, kind, cod, w, ps, obs, q_out):
    """The first system's option values ``Q(obs, o)`` (AHC: the critic's ``V(obs)``)."""
    n_in, n_hid, n_net = dims[0], dims[1], dims[2]
    M.encode_inputs(kind, obs, cod, ps.x)
    lo = tables.sys_lo[0]
    for i in range(q_out.shape[0]):
        forward_one(w, ps.x, n_in, n_hid, n_net, False, ps.hid, ps.out, lo + i)
        q_out[i] = ps.out[lo + i]


def _action_bounds(low: ArrayLike, high: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    lo = np.atleast_1d(np.asarray(low, dtype=np.float64))
    hi = np.atleast_1d(np.asarray(high, dtype=np.float64))
    if lo.ndim != 1 or lo.shape != hi.shape or lo.shape[0] < 1:
        raise ConfigError(
            f"action bounds: low and high need one value per action component, got shapes "
            f"{lo.shape} and {hi.shape}"
        )
    for c in range(lo.shape[0]):
        if not (math.isfinite(lo[c]) and math.isfinite(hi[c]) and hi[c] > lo[c]):
            raise ConfigError(
                f"action component {c} needs finite bounds with high > low, got "
                f"[{lo[c]}, {hi[c]}]: the chapter-5 learners scale their actions to the bounds"
            )
    return lo, hi


class ACAgent(StepIO):
    """Chapter 5's ``learner`` (``"ahc"``, ``"srv"`` or ``"q-ahc"``) over the Box action
    space ``[low, high]`` (finite bounds, one pair per component), fed by ``inputs``
    (:class:`~sarsalab.agents.mlp.ScaledInputs` or :class:`~sarsalab.agents.mlp.CoarseCoding`).

    The options are :class:`sarsalab.learners.actor_critic.ACParams`'s: ``eta``, ``lam``,
    ``gamma``, ``hidden`` units per network, ``elements`` (K, q-ahc), ``sigma_min`` and
    ``sigma_max`` (fractions of a component's range), ``bound`` (``"clip"`` or
    ``"squash"``), ``boosted``, ``init_scale``, the option selector's Boltzmann schedule
    ``t_start`` to ``t_end`` over ``t_trials`` *episodes* (constant within one), ``spread``
    and ``partition`` (section 5.5.1) and the restart remedy (``restart``,
    ``restart_after`` agent steps, ``bonus``, ``bonus_decay``); the defaults are the
    robot's.  ``seed``: the initial weights (the INIT stream, as the robot's) and the
    draws (the AGENT stream).

    The critic and Q networks are sigmoid units, so their values lie in ``(0, 1)``: scale
    the rewards so that the returns stay there (the thesis's payoffs do), e.g. with
    :class:`gymnasium.wrappers.TransformReward`.

    ``begin`` and ``step`` return the agent's own float64 action buffer (of
    :attr:`action_dim` values), overwritten by the next call: copy it to keep it."""

    @staticmethod
    def options() -> tuple[str, ...]:
        """The keyword options: ``seed`` and every field of ``ACParams``."""
        return ("seed", *specs(AC.ACParams))

    def __init__(
        self,
        low: ArrayLike,
        high: ArrayLike,
        inputs: M.ScaledInputs | M.CoarseCoding,
        *,
        seed: int = 0,
        **options,
    ) -> None:
        # the options are ACParams' fields: their defaults, ranges and names live there alone
        unknown = sorted(set(options) - set(specs(AC.ACParams)))
        if unknown:
            raise ConfigError(
                f"unknown option {unknown[0]!r} of ACAgent; its options are ACParams' fields: "
                + ", ".join(specs(AC.ACParams))
            )
        learner = options.get("learner", default_of(AC.ACParams, "learner"))
        check_choice("learner", learner, AC.STEERING_LEARNERS, "learners for a Box action")
        if not isinstance(inputs, (M.ScaledInputs, M.CoarseCoding)):
            raise ConfigError(
                "inputs must be a ScaledInputs or a CoarseCoding (sarsalab.agents.mlp), got "
                f"{type(inputs).__name__}"
            )
        seed = check_int("seed", seed, 0)
        lo, hi = _action_bounds(low, high)
        params = AC.ACParams(**options)
        n_comp, n_in = lo.shape[0], inputs.n_inputs
        arch = params.architecture(n_comp)
        if arch.n_nets > AC.MAX_NETS:
            raise ConfigError(
                f"elements: {learner} over {n_comp} action components needs {arch.n_nets} "
                f"networks; at most {AC.MAX_NETS}"
            )
        self.params = params
        self.architecture = arch
        self.inputs = inputs
        self.action_dim = n_comp
        self.low, self.high = lo, hi
        self.layout = params.layout(n_in, n_comp)
        self.config = {k: v for k, v in params.to_dict().items() if k != "speed_elements"}
        self.config["seed"] = seed
        lay = self.layout
        n_net, n_w, n_hid = arch.n_nets, lay.n_weights, lay.n_hid
        self._dims = AC.dims_of(params, arch, n_in)
        self._tables = AC.tables_of(arch)
        self._hy = AC.hyper_of(params, 1, lo, hi)
        self._cod = inputs.record()
        self._kind = int(inputs.kind)
        self._net = Net(AC.initial_weights(params, seed, n_in, n_comp), np.zeros(n_w))
        ints = np.zeros(7, dtype=np.int64)
        ints[S_DIVERGED] = -1
        self._st = ACState(
            np.zeros((2, n_in)), np.zeros((2, n_net * n_hid)), np.zeros((2, n_net)),
            np.zeros((2, n_w)), np.zeros((2, arch.n_sys), dtype=np.int64),
            np.zeros((2, n_comp)), ints, np.zeros(1), _rng.make_stream(seed, _rng.AGENT),
            np.zeros(arch.n_sys, dtype=np.int64), np.zeros(n_comp),
        )  # fmt: skip
        self._shared = AC.new_shared(arch)
        self._restart = AC.restart_of(params, arch, seed, 1)
        self._scratch = AC.new_acpass(arch, n_hid, n_w, n_in)
        self._eval_rng = _rng.make_stream(seed, EVAL_AGENT)
        self._obs = np.zeros(inputs.n_obs)
        self._action = np.zeros(n_comp)
        self._greedy_out = np.zeros(n_comp)
        self._begin, self._step = Direct(_begin), Direct(_step)
        self._greedy_k, self._values_k = Direct(_greedy), Direct(_values)

    # the three calls of an episode ----------------------------------------------------------

    def _common(self) -> tuple:
        return (ACSpec(self._dims, self._tables, self._hy, self._kind, self._cod), self._net,
                self._st, self._shared, self.params.restart, self._restart)  # fmt: skip

    def begin(self, obs: ArrayLike) -> np.ndarray:
        """The first action of an episode from its first observation (the agent's buffer,
        overwritten by the next call)."""
        self._check(self._begin(*self._common(), self._as_obs(obs), self._action))
        return self._action

    def step(
        self, reward: float, obs: ArrayLike, terminated: bool, truncated: bool = False
    ) -> np.ndarray:
        """Learn from the last action's ``reward`` and next observation and return the next
        action (the agent's buffer, overwritten by the next call; after a terminal step it
        holds the last action).  Raises FloatingPointError naming the step when a TD error
        or an observation stops being finite (the run diverged)."""
        self._check(self._step(*self._common(), self._as_obs(obs), float(reward),
                               bool(terminated), bool(truncated), self._action))  # fmt: skip
        return self._action

    def end(self) -> None:
        """End an episode early (the traces are cleared; the next call is ``begin``)."""
        self._net.e[:] = 0.0
        self._st.ints[S_LIVE] = 0

    def _give(self, options: ArrayLike, normals: ArrayLike) -> None:
        """Make the next ``begin`` / ``step`` take ``options`` (per system, the index within
        it) and the standard ``normals`` (per component) instead of drawing them (tests)."""
        self._st.given_opt[:] = np.asarray(options, dtype=np.int64).reshape(-1)
        self._st.given_z[:] = np.asarray(normals, dtype=np.float64).reshape(-1)
        self._st.ints[S_GIVEN] = 1

    # inspection -----------------------------------------------------------------------------

    def greedy_action(self, obs: ArrayLike) -> np.ndarray:
        """The greedy option's mean actions at ``obs`` (no noise, no learning; a new array).
        Ties between options are broken at random from the seed's EVAL_AGENT stream, which
        the training draws never read."""
        self._greedy_k(self._dims, self._tables, self._hy, self._kind, self._cod,
                       self._net.w, self._scratch, self._shared, self._eval_rng,
                       self._restart, self._as_obs(obs), self._greedy_out)  # fmt: skip
        return self._greedy_out.copy()

    def values(self, obs: ArrayLike) -> np.ndarray:
        """The option values ``Q(obs, o)`` of q-ahc's selector (ahc and srv: the critic's
        ``V(obs)``, one value)."""
        out = np.zeros(int(self.architecture.sys_n[0]))
        self._values_k(self._dims, self._tables, self._kind, self._cod, self._net.w,
                       self._scratch, self._as_obs(obs), out)  # fmt: skip
        return out

    @property
    def steps(self) -> int:
        """Updates made so far."""
        return int(self._st.ints[S_STEPS])

    @property
    def episodes(self) -> int:
        """Episodes begun so far (the option selector's temperature follows them)."""
        return int(self._st.ints[S_EPISODES])

    @property
    def weights(self) -> np.ndarray:
        """The flat weight vector (every network, :meth:`ACParams.layout`; a view)."""
        return self._net.w

    @property
    def traces(self) -> np.ndarray:
        """The traces, one per weight (step size included; a view)."""
        return self._net.e

    @property
    def td_errors(self) -> np.ndarray:
        """Each system's TD error at the last step (a view)."""
        return self._shared.d
