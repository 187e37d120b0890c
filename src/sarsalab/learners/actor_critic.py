"""Chapter 5's real-valued learners on the robot world: AHC with Gaussian ASLA or SRV
actors (5.1), Q-AHC (5.2) and the vector-action architectures (5.3).

Everything is one family.  A learner is a set of 26-H-1 sigmoid MLPs (the separate
networks of :mod:`sarsalab.approx.mlp`, stacked in one flat weight vector, network ``j``
at ``[j nb, (j + 1) nb)``) arranged as:

*systems* ``s``
    each a Modified-Q selector over its ``K_s`` *options*, one Q network per option
    (options are numbered globally and option ``o`` is network ``o``).  AHC is the case
    ``K = 1``: the single "Q network" is the critic V(x) and nothing is selected, so its
    TD error is eq. 5.1; Q-AHC has ``K > 1`` and the TD error of eq. 5.6 with the option
    selected next (Modified Q).  Options are drawn by Boltzmann with chapter 4's schedule
    (``t_start`` to ``t_end`` over ``t_trials`` trials, constant within a trial).
*elements* ``e`` (the AHC elements)
    each producing one action *component* ``c`` with a mean network mu(x) and a standard
    deviation network sigma(x) (Gaussian ASLA), or sigma from the critic (SRV).  Each
    component is controlled by one system; the option it selects names the element that
    produces the component (``opt_elem[o, c]``).

The learners (``n_nets`` networks)::

    ahc             steering   1 critic + 1 element (mu, sigma)                    3
    srv             steering   1 critic + 1 element (mu; sigma = f(V))              2
    q-ahc           steering   K Q nets + K elements                               3K
    vector-ahc      vector     1 critic + angle and speed elements                  5
    separate-q-ahc  vector     2 systems, each K Q nets + K elements (one component) 6K  (18)
    combined-q-ahc  vector     Ka angle + Ks speed elements, Ka Ks Q nets    Ka Ks + 2(Ka+Ks) (16)
    grouped-q-ahc   vector     K options, each its own angle and speed element     5K  (15)

Per step (on-line, the uncorrected form of :mod:`sarsalab.learners.connectionist`)::

    at x_t: every system forwards its Q nets and selects o_t; each component's element
            forwards mu (and sigma), samples z = mu + sigma n, bounds it to u; the
            gradients are taken at once with the weights of that moment:
                g = eta grad Q(x_t, o_t)                       (each system's selected net)
                g = eta c_mu grad mu,  eta c_sigma grad sigma  (each selected element)
            with c_mu, c_sigma the log-likelihood coefficients of eqs. 5.4-5.5, boosted
            (section 5.1.1: (z - mu) and (z - mu)^2 - sigma^2) unless boosted=False
    move with the world action of u; finished: goal, crash or time-out; r = final payoff
    at x_{t+1} (not finished): the same, giving o_{t+1} and the next gradients
    per system: eps_s = r + gamma Q(x_{t+1}, o_{t+1}) - Q(x_t, o_t)   (no bootstrap at end)
    every network j of system s:  w_j += eps_s (g_j + e_j);  e_j = gamma lambda (e_j + g_j)
            (g_j = 0 unless j was selected at t: eqs. 5.3 and 5.7; traces reset each trial)

so every Q network and every actor of a system moves by that system's one TD error
through its own trace, and only the selected networks' traces get the new gradient.

Actor units and ranges (:mod:`sarsalab.approx.gaussian`): actions are fractions of the
component's range; mu = the sigmoid output (within the range by construction); sigma =
``sigma_min + (sigma_max - sigma_min) f_s`` as a fraction of the range (defaults 0.02 and
0.5: at the initial outputs of about 0.5, sigma is about a quarter of the range, 7.5 deg
of steering); SRV: ``f_s = 1 - clip(V, 0, 1)``.  ``bound`` 'clip' or 'squash' keeps the
sample in range; the log-likelihood gradient uses the unbounded sample (see there).
Turn = ``-15 deg + 30 deg u_0``; speed = ``d`` (steering) or ``d u_1`` (vector).

Remedies of section 5.5.1 (named options): ``spread`` starts the K elements of a component
at means ``(i + 1/2) / K`` of the range (output bias = logit of it); ``partition`` gives
element ``i`` of ``K`` the part ``[i/K, (i+1)/K]`` of the range for its mean, sample and
sigma (sigma then a fraction of the part).

``restart`` (action function restarting; proposed in 5.5.1, never run by the thesis), with
``restart_after`` N (default 5000 agent steps, about 150 trials), ``bonus`` b (0.1) and
``bonus_decay`` beta (0.995 per step), for the learners with a Q selector (q-ahc and the
three vector Q-AHCs).  Each element ``e`` has an idle count and a bonus ``b_e`` (both 0 at
the start of a run, kept across trials):

* at every selection (every step, each system with more than one option) the selector's
  value of option ``o`` is ``Q(x, o) + max_e b_e`` over the elements ``o`` uses; Boltzmann
  (or the given option) draws from these values.  The bonus acts on the selection only:
  the TD errors (eqs. 5.1, 5.6) and the Q networks' gradients use ``Q(x, o)`` alone;
* the *greedy* option is the first largest of these values; every element of the
  system's options has its idle count increased by 1 except those of the greedy option,
  whose counts are set to 0 (the thesis's "not selected as the greedy action for N
  successive time steps"); then every ``b_e`` of the system is multiplied by beta
  (so the first selection after a restart sees the whole b);
* at the start of each trial (traces zero, no gradient pending), every element whose idle
  count is at least N is restarted: its mean network gets fresh weights uniform in
  ``+-init_scale`` and an output bias of ``logit(m)`` with ``m = 0.05 + 0.9 U`` (a new
  random mean, a fraction of the element's range or part), its sigma network fresh
  weights (the initial sigma, about a quarter of the range); its idle count is set to 0
  and ``b_e = b``.  Its Q network is kept (the bonus stands in for its undefined value,
  as the thesis suggests).  Draws in element order (mean network's weights, ``U``, sigma
  network's weights) from the RESTART stream (id 8) of the run's seed, so a run whose
  elements are never restarted is that of ``restart=False`` exactly.  ``restarts[i, e]``
  counts element ``e``'s restarts at the start of trial ``i``.  Evaluation uses no bonus.

Policy analysis: ``selected[i, o]`` counts the steps of trial ``i`` on which option ``o``
was selected; ``start_actions[i, e]`` / ``start_sigmas[i, e]`` are element ``e``'s mean
action (the bounded mean, world units) and sigma (world units) at trial ``i``'s first
state; ``mean_actions[e]`` averages ``start_actions`` over the last 100 trials.

Divergence as in chapter 4: a TD error that is not finite, or a weight beyond 1e15 at
the end of a trial, ends the run with ``status="diverged"``.

Records (module level, so numba caches the kernels that take them): :class:`Tables`
(the architecture's tables), :class:`ACHyper` (the constants), :class:`ACPass` (one pass
over every network at a state, at ``x_t`` and ``x_{t+1}``), :class:`Shared`,
:class:`Draw` (how a pass chooses), :class:`Restart` (the remedy's state),
:class:`PolicyLog` and :class:`ACPolicy` (a controller for evaluation), besides chapter
4's ``Net`` and the core's (:mod:`sarsalab.learners.robot_core`).  The sizes are
compile-time constants of the training kernel (a ``dims`` tuple for the others).
Q-AHC's option selection is :func:`act`; the TD error is Modified Q's,
:func:`sarsalab.rules.modified_q`, through :func:`sarsalab.rules.td_errors`.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit, types
from numba.extending import overload

from sarsalab import _rng
from sarsalab.approx.gaussian import (
    BOUNDS,
    bound,
    ll_coefficients,
    normal,
    sigma_of,
    srv_sigma,
)
from sarsalab.approx.mlp import (
    Layout,
    decay_block,
    forward_one,
    gradient,
    init_weights,
    update_block,
)
from sarsalab.envs.robot import (
    AGENT,
    INIT,
    N_INPUTS,
    RUNNING,
    TIMEOUT,
    W_D,
    RobotWorld,
    action_bounds,
    final_payoff,
    generate_room,
    move_real,
    new_body,
    observe,
)
from sarsalab.learners import robot_core as core
from sarsalab.learners.connectionist import Net, NetParams, RobotTrainResult
from sarsalab.params import check_fields, param
from sarsalab.rules import MODIFIED, td_errors
from sarsalab.validation import ConfigError, check_int, check_range

STEERING_LEARNERS = ("ahc", "srv", "q-ahc")
VECTOR_LEARNERS = ("vector-ahc", "separate-q-ahc", "combined-q-ahc", "grouped-q-ahc")
LEARNERS = STEERING_LEARNERS + VECTOR_LEARNERS
#: start_actions are averaged over this many last trials for mean_actions
RECENT = 100
MAX_NETS = 62  # the active / live masks are int64 bit sets
#: the random stream of the restart remedy's fresh networks (ids as sarsalab.envs.robot's)
RESTART = 8


@dataclass(frozen=True)
class ACParams(NetParams):
    """Everything that defines a chapter-5 run besides the world, trials and seed: the
    networks' :class:`~sarsalab.learners.connectionist.NetParams` (defaults as chapter 4's
    best Q-learner where the thesis says nothing else: eta 2, lambda 0.25, the temperature
    schedule, initial weights +-0.1) and the learner's own.

    ``elements``: K (q-ahc, grouped; per component for separate; the angle elements of
    combined, whose speed elements are ``speed_elements``).  ``restart``,
    ``restart_after`` (agent steps), ``bonus`` and ``bonus_decay`` (per step): the restart
    remedy (module docstring).
    """

    learner: str = param("q-ahc", "chapter 5's learner", choices=LEARNERS)
    elements: int = param(3, "action elements K per component", lo=1, hi=20)
    speed_elements: int = param(2, "combined Q-AHC: speed elements", lo=1, hi=20)
    sigma_min: float = param(0.02, "sigma at f_s = 0, a fraction of the range", lo=0.0, hi=1.0,
                             lo_open=True)  # fmt: skip
    sigma_max: float = param(
        0.5, "sigma at f_s = 1, a fraction of the range (>= sigma_min)", hi=1.0
    )
    bound: str = param("clip", "how a sample is kept in its range", choices=BOUNDS,
                       plural="bounds")  # fmt: skip
    boosted: bool = param(True, "boosted log-likelihood coefficients (section 5.1.1)")
    spread: bool = param(
        False, "remedy (5.5.1): the K elements start at means spread over the range"
    )
    partition: bool = param(False, "remedy (5.5.1): element i of K keeps to part i of the range")
    restart: bool = param(False, "remedy (5.5.1): restart idle elements with a selection bonus")
    restart_after: int = param(5000, "restart: agent steps an element may stay idle",
                               lo=1)  # fmt: skip
    bonus: float = param(0.1, "restart: a restarted element's selection bonus", lo=0.0)
    bonus_decay: float = param(0.995, "restart: the bonus's decay per step", lo=0.0, hi=1.0)

    def __post_init__(self) -> None:
        check_fields(self)
        # sigma_max's lower bound is another field: checked here, as before
        check_range("sigma_max", self.sigma_max, self.sigma_min, 1.0)
        if self.learner in ("ahc", "srv", "vector-ahc") and (self.spread or self.partition):
            raise ConfigError(
                f"spread and partition act on several elements per component; learner "
                f"{self.learner!r} has one"
            )
        if self.learner in ("ahc", "srv", "vector-ahc") and self.restart:
            raise ConfigError(
                f"restart acts on the elements a Q selector chooses between; learner "
                f"{self.learner!r} has none"
            )
        if self.learner == "srv" and self.sigma_max == self.sigma_min:
            pass  # a constant sigma is allowed (f(V) is then flat)
        if self.architecture(self._n_comp()).n_nets > MAX_NETS:
            raise ConfigError(f"elements: at most {MAX_NETS} networks in all")

    def _n_comp(self) -> int:
        return 1 if self.learner in STEERING_LEARNERS else 2

    @property
    def task(self) -> str:
        """The world task this learner needs: 'steering' or 'vector'."""
        return "steering" if self.learner in STEERING_LEARNERS else "vector"

    def architecture(self, n_comp: int | None = None) -> Architecture:
        return build_architecture(self, self._n_comp() if n_comp is None else n_comp)

    def layout(self, n_in: int = N_INPUTS, n_comp: int | None = None) -> Layout:
        """All the networks as one 'separate' layout of ``n_nets`` outputs over ``n_in``
        inputs (the robot's 26 unless given; :class:`sarsalab.agents.ACAgent` gives its
        observation's) and ``n_comp`` action components (the task's unless given)."""
        return Layout(int(n_in), self.hidden, self.architecture(n_comp).n_nets, "separate")

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Architecture:
    """The tables the kernels read (module docstring); arrays are int64 / float64."""

    n_comp: int
    n_nets: int
    sys_lo: np.ndarray  # first option (= Q net) of each system
    sys_n: np.ndarray  # options per system
    comp_sys: np.ndarray  # the system controlling each component
    opt_elem: np.ndarray  # (n_opt, n_comp): the element option o uses for c, or -1
    el_mu: np.ndarray  # mean network of each element
    el_sig: np.ndarray  # sigma network, or -1 (SRV)
    el_comp: np.ndarray
    el_lo: np.ndarray  # the element's part of the range (fractions)
    el_hi: np.ndarray
    net_sys: np.ndarray  # the system whose TD error moves each network
    spread_mu: np.ndarray  # initial mean of each element (fraction) with spread, else nan

    @property
    def n_sys(self) -> int:
        return len(self.sys_lo)

    @property
    def n_opt(self) -> int:
        return int(self.sys_n.sum())

    @property
    def n_el(self) -> int:
        return len(self.el_mu)

    def args(self) -> tuple:
        return (self.sys_lo, self.sys_n, self.comp_sys, self.opt_elem, self.el_mu,
                self.el_sig, self.el_lo, self.el_hi, self.net_sys)  # fmt: skip

    def to_dict(self) -> dict:
        return {
            "networks": self.n_nets,
            "systems": self.n_sys,
            "options": self.sys_n.tolist(),
            "components": self.n_comp,
            "option_elements": self.opt_elem.tolist(),
            "element_component": self.el_comp.tolist(),
            "element_range": np.stack([self.el_lo, self.el_hi], 1).tolist(),
            "srv": bool((self.el_sig < 0).any()),
        }


def build_architecture(params: ACParams, n_comp: int) -> Architecture:
    """The systems, options and elements of ``params.learner`` (module docstring)."""
    learner, k = params.learner, params.elements
    srv = learner == "srv"
    # per system: (component list, options as lists of element-per-component)
    el_comp: list[int] = []

    def new_elements(c: int, n: int) -> list[int]:
        first = len(el_comp)
        el_comp.extend([c] * n)
        return list(range(first, first + n))

    systems: list[list[list[int]]] = []  # systems -> options -> element per component (-1)
    comp_sys = [0] * n_comp
    # the steering learners take any number of components (one on the robot's steering
    # task; ACAgent's Box actions): ahc / srv one element per component, q-ahc K options
    # each with its own element per component (as grouped-q-ahc's two)
    if learner in ("ahc", "srv"):
        systems.append([[new_elements(c, 1)[0] for c in range(n_comp)]])
    elif learner == "q-ahc":
        per = [new_elements(c, k) for c in range(n_comp)]
        systems.append([[per[c][i] for c in range(n_comp)] for i in range(k)])
    elif learner == "vector-ahc":
        systems.append([[new_elements(0, 1)[0], new_elements(1, 1)[0]]])
    elif learner == "separate-q-ahc":
        systems.append([[e, -1] for e in new_elements(0, k)])
        systems.append([[-1, e] for e in new_elements(1, k)])
        comp_sys = [0, 1]
    elif learner == "combined-q-ahc":
        ang = new_elements(0, k)
        spd = new_elements(1, params.speed_elements)
        systems.append([[a, s] for a in ang for s in spd])
    else:  # grouped
        ang = new_elements(0, k)
        spd = new_elements(1, k)
        systems.append([[a, s] for a, s in zip(ang, spd, strict=True)])
    if (n_comp < 1) if learner in STEERING_LEARNERS else (n_comp != 2):
        raise ConfigError(f"learner {learner!r} does not fit a task of {n_comp} components")
    sys_n = np.array([len(s) for s in systems], dtype=np.int64)
    sys_lo = np.concatenate([[0], np.cumsum(sys_n)[:-1]]).astype(np.int64)
    opt_elem = np.array([o for s in systems for o in s], dtype=np.int64).reshape(-1, n_comp)
    n_opt = int(sys_n.sum())
    n_el = len(el_comp)
    el_comp_a = np.array(el_comp, dtype=np.int64)
    el_mu = np.zeros(n_el, dtype=np.int64)
    el_sig = np.full(n_el, -1, dtype=np.int64)
    j = n_opt
    for e in range(n_el):
        el_mu[e] = j
        j += 1
        if not srv:
            el_sig[e] = j
            j += 1
    n_nets = j
    comp_sys_a = np.array(comp_sys, dtype=np.int64)
    net_sys = np.zeros(n_nets, dtype=np.int64)
    for s in range(len(systems)):
        net_sys[sys_lo[s] : sys_lo[s] + sys_n[s]] = s
    for e in range(n_el):
        s = comp_sys_a[el_comp_a[e]]
        net_sys[el_mu[e]] = s
        if el_sig[e] >= 0:
            net_sys[el_sig[e]] = s
    el_lo = np.zeros(n_el)
    el_hi = np.ones(n_el)
    spread_mu = np.full(n_el, np.nan)
    for c in range(n_comp):
        members = np.flatnonzero(el_comp_a == c)
        m = len(members)
        for i, e in enumerate(members):
            if params.partition:
                el_lo[e], el_hi[e] = i / m, (i + 1) / m
            elif params.spread:
                spread_mu[e] = (i + 0.5) / m
    return Architecture(n_comp, n_nets, sys_lo, sys_n, comp_sys_a, opt_elem, el_mu, el_sig,
                        el_comp_a, el_lo, el_hi, net_sys, spread_mu)  # fmt: skip


def initial_weights(params: ACParams, seed: int, n_in: int = N_INPUTS,
                    n_comp: int | None = None) -> np.ndarray:  # fmt: skip
    """Uniform in +-init_scale from the INIT stream of ``seed``; with ``spread`` each mean
    network's output bias is set to the logit of its element's initial mean (``n_in``,
    ``n_comp``: as :meth:`ACParams.layout`)."""
    lay = params.layout(n_in, n_comp)
    arch = params.architecture(n_comp)
    w = init_weights(lay, _rng.make_stream(seed, INIT), params.init_scale)
    nb = lay.hidden_block + lay.output_block
    for e in range(arch.n_el):
        m = arch.spread_mu[e]
        if np.isfinite(m):
            w[arch.el_mu[e] * nb + nb - 1] = math.log(m / (1.0 - m))
    return w


@dataclass
class ACTrainResult(RobotTrainResult):
    """A RobotTrainResult plus the policy-analysis data (module docstring): ``selected``
    (trials x options), ``start_actions`` / ``start_sigmas`` (trials x elements, world
    units), ``mean_actions`` (per element), ``architecture`` (the tables' summary)."""

    selected: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=np.int32))
    start_actions: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    start_sigmas: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    mean_actions: np.ndarray = field(default_factory=lambda: np.zeros(0))
    architecture: dict = field(default_factory=dict)
    restarts: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=np.int32))


# --------------------------------------------------------------------------------------------
# records


class Tables(NamedTuple):
    """The architecture's tables (:class:`Architecture`) as the kernels read them (int64,
    ``el_lo``/``el_hi`` float64, ``opt_elem`` 2-d)."""

    sys_lo: np.ndarray
    sys_n: np.ndarray
    comp_sys: np.ndarray
    opt_elem: np.ndarray
    el_mu: np.ndarray
    el_sig: np.ndarray
    el_lo: np.ndarray
    el_hi: np.ndarray
    net_sys: np.ndarray
    el_comp: np.ndarray


class ACHyper(NamedTuple):
    """A chapter-5 learner's constants: ``lam``, ``gamma``, ``eta`` (0 in evaluation:
    nothing learns), the sigma range ``smin``, ``smax`` (fractions of a range), the
    temperature schedule ``t_start``, ``t_end``, ``t_trials``, the world's ``max_steps`` and
    the action's bounds ``act_lo``, ``act_hi`` (world units, one per component)."""

    lam: float
    gamma: float
    eta: float
    smin: float
    smax: float
    t_start: float
    t_end: float
    t_trials: int
    max_steps: int
    act_lo: np.ndarray
    act_hi: np.ndarray


class ACPass(NamedTuple):
    """One pass over every network at a state: inputs ``x``, hidden units ``hid``, the
    networks' outputs ``out``, the gradient buffer ``g``, each system's option ``opt``
    (int64) and each component's bounded action ``u`` (a fraction of its range)."""

    x: np.ndarray
    hid: np.ndarray
    out: np.ndarray
    g: np.ndarray
    opt: np.ndarray
    u: np.ndarray


class Shared(NamedTuple):
    """Scratch every pass shares: the selector's values ``qs`` and probabilities ``p``,
    each system's TD error ``d``."""

    qs: np.ndarray
    p: np.ndarray
    d: np.ndarray


class Draw(NamedTuple):
    """How a pass chooses: ``temp`` (0: greedy), the ``rng`` (agent stream), ``noise``
    (False: the action is the mean), and ``given`` with ``opt`` (index within each system)
    and ``normals`` (per component) to take given choices instead (the sequence tests)."""

    temp: float
    rng: np.ndarray
    noise: bool
    given: bool
    opt: np.ndarray
    normals: np.ndarray


class Restart(NamedTuple):
    """The restart remedy (module docstring): ``after`` (N agent steps), ``bonus`` (b),
    ``decay`` (beta), ``scale`` (the fresh weights' +-init_scale), ``rng`` (the RESTART
    stream), each element's ``idle`` count (int64) and ``bonus_el``, and ``counts``
    (trials x elements, int32: the restarts made at the start of each trial)."""

    after: int
    bonus: float
    decay: float
    scale: float
    rng: np.ndarray
    idle: np.ndarray
    bonus_el: np.ndarray
    counts: np.ndarray


class PolicyLog(NamedTuple):
    """Per trial: ``selected`` (steps each option was selected), ``mu0`` / ``sig0`` (each
    element's bounded mean and sigma, world units, at the trial's first state)."""

    selected: np.ndarray
    mu0: np.ndarray
    sig0: np.ndarray


class ACPolicy(NamedTuple):
    """A trained controller for evaluation: its layout ``dims`` (:func:`dims_of`), tables,
    constants (eta 0: nothing learns), weights and how it draws (``temp``, ``noise``);
    ``steering``: the speed is the world's ``d``; ``restart``: a remedy state that is
    never read (evaluation uses no bonus)."""

    dims: tuple
    tables: Tables
    hyper: ACHyper
    w: np.ndarray
    temp: float
    noise: bool
    steering: bool
    restart: Restart


def tables_of(arch: Architecture) -> Tables:
    return Tables(arch.sys_lo, arch.sys_n, arch.comp_sys, arch.opt_elem, arch.el_mu,
                  arch.el_sig, arch.el_lo, arch.el_hi, arch.net_sys, arch.el_comp)  # fmt: skip


def hyper_of(params: ACParams, max_steps: int, act_lo: np.ndarray, act_hi: np.ndarray, *,
             eta: float | None = None) -> ACHyper:  # fmt: skip
    """The constants of ``params`` with the action bounds ``act_lo, act_hi`` (world units;
    the bandit's are fractions) and ``eta`` unless given (0 for evaluation)."""
    return ACHyper(
        float(params.lam), float(params.gamma), float(params.eta if eta is None else eta),
        float(params.sigma_min), float(params.sigma_max), float(params.t_start),
        float(params.t_end), int(params.t_trials), int(max_steps),
        np.ascontiguousarray(act_lo, dtype=np.float64),
        np.ascontiguousarray(act_hi, dtype=np.float64),
    )  # fmt: skip


def dims_of(params: ACParams, arch: Architecture, n_in: int = N_INPUTS) -> tuple:
    """``(n_in, n_hid, n_net, n_sys, n_comp, n_el, mode, boosted)``: what the training
    kernel has as compile-time constants, as a tuple for the other kernels (``n_in`` the
    robot's 26 unless given)."""
    return (int(n_in), int(params.hidden), int(arch.n_nets), int(arch.n_sys), int(arch.n_comp),
            int(arch.n_el), BOUNDS.index(params.bound), bool(params.boosted))  # fmt: skip


def new_acpass(arch: Architecture, n_hid: int, n_w: int, n_in: int = N_INPUTS) -> ACPass:
    n_net = arch.n_nets
    return ACPass(np.zeros(n_in), np.zeros(n_net * n_hid), np.zeros(n_net), np.zeros(n_w),
                  np.zeros(arch.n_sys, dtype=np.int64), np.zeros(arch.n_comp))  # fmt: skip


def new_shared(arch: Architecture) -> Shared:
    return Shared(np.zeros(arch.n_nets), np.zeros(arch.n_nets), np.zeros(arch.n_sys))


def no_restart(arch: Architecture, rows: int = 1) -> Restart:
    return Restart(1, 0.0, 1.0, 0.0, np.array([1, 2], dtype=np.uint64),
                   np.zeros(arch.n_el, dtype=np.int64), np.zeros(arch.n_el),
                   np.zeros((rows, arch.n_el), dtype=np.int32))  # fmt: skip


def restart_of(params: ACParams, arch: Architecture, seed: int, rows: int) -> Restart:
    return Restart(int(params.restart_after), float(params.bonus), float(params.bonus_decay),
                   float(params.init_scale), _rng.make_stream(seed, RESTART),
                   np.zeros(arch.n_el, dtype=np.int64), np.zeros(arch.n_el),
                   np.zeros((rows, arch.n_el), dtype=np.int32))  # fmt: skip


def _no_given(arch: Architecture) -> tuple[np.ndarray, np.ndarray]:
    return np.zeros(arch.n_sys, dtype=np.int64), np.zeros(arch.n_comp)


# --------------------------------------------------------------------------------------------
# compiled pieces


@njit(cache=True, inline="always", error_model="numpy")
def _bonus_values(out, lo, k, opt_elem, n_comp, restart, qs):
    """The restart remedy's selector values ``qs[i] = Q_i + max bonus of option i's
    elements``, the idle counts from the greedy option (first largest value) and the
    bonuses' decay, for the system of options ``lo .. lo + k - 1`` (see :func:`act`)."""
    bonus_el = restart.bonus_el
    idle = restart.idle
    best = 0
    for i in range(k):
        b = 0.0
        for c in range(n_comp):
            el = opt_elem[lo + i, c]
            if el >= 0 and bonus_el[el] > b:
                b = bonus_el[el]
        qs[i] = out[lo + i] + b
        if qs[i] > qs[best]:
            best = i
    for i in range(k):  # every element of the system once (combined: options share them)
        for c in range(n_comp):
            el = opt_elem[lo + i, c]
            if el < 0:
                continue
            first = True
            for i2 in range(i):
                if opt_elem[lo + i2, c] == el:
                    first = False
            if first:
                idle[el] += 1
                bonus_el[el] *= restart.decay
    for c in range(n_comp):
        el = opt_elem[lo + best, c]
        if el >= 0:
            idle[el] = 0


@njit(cache=True, inline="always", error_model="numpy")
def act(dims, tables, hyper, w, ps, shared, draw, rs_on, restart):
    """Select every system's option and every component's action at ``ps.x`` (into
    ``ps.opt`` and the bounded fractions ``ps.u``), leaving the networks' outputs in
    ``ps.out`` and the gradients (module docstring) in ``ps.g``; returns the bit set of the
    networks that got a gradient.  ``draw`` says how (:class:`Draw`: Boltzmann at its
    temperature or greedy, or the given options and normals; ``noise`` False: the action
    is the mean).

    ``rs_on`` (the restart remedy, module docstring): the selector's values are ``Q +``
    the option's bonus (the largest ``bonus_el`` of its elements); each element's ``idle``
    count is set to 0 if it is in the greedy option (first largest value) and else
    increased by 1; then every bonus of the system's elements is multiplied by ``decay``.
    The TD error (``out``) never sees a bonus."""
    n_in, n_hid, n_net, n_sys, n_comp, n_el, mode, boosted = dims
    sys_lo, sys_n, comp_sys, opt_elem, el_mu, el_sig, el_lo, el_hi, net_sys, el_comp = tables
    x, hid, out, g, opt, u = ps
    qs = shared.qs
    eta = hyper.eta
    smin = hyper.smin
    smax = hyper.smax
    active = 0
    for s in range(n_sys):
        lo = sys_lo[s]
        k = sys_n[s]
        for i in range(k):
            forward_one(w, x, n_in, n_hid, n_net, False, hid, out, lo + i)
        if rs_on and k > 1:
            _bonus_values(out, lo, k, opt_elem, n_comp, restart, qs)
        else:
            for i in range(k):
                qs[i] = out[lo + i]
        if k == 1:
            o = lo
        elif draw.given:
            o = lo + draw.opt[s]
        else:
            o = lo + core.select(draw.temp, qs, draw.rng, shared.p, k)
        opt[s] = o
        gradient(w, x, n_in, n_hid, n_net, False, hid, out, o, eta, g)
        active |= 1 << o
    for c in range(n_comp):
        s = comp_sys[c]
        el = opt_elem[opt[s], c]
        m = el_mu[el]
        forward_one(w, x, n_in, n_hid, n_net, False, hid, out, m)
        lo_e = el_lo[el]
        span = el_hi[el] - lo_e
        mu = lo_e + span * out[m]
        sg = el_sig[el]
        if sg >= 0:
            forward_one(w, x, n_in, n_hid, n_net, False, hid, out, sg)
            sigma = span * sigma_of(out[sg], smin, smax)
        else:
            sigma = span * srv_sigma(out[opt[s]], smin, smax)
        if not draw.noise:
            z = mu
        elif draw.given:
            z = mu + sigma * draw.normals[c]
        else:
            z = mu + sigma * normal(draw.rng)
        u[c] = bound(z, lo_e, lo_e + span, mode)
        c_mu, c_sig = ll_coefficients(z, mu, sigma, boosted)
        gradient(w, x, n_in, n_hid, n_net, False, hid, out, m, eta * c_mu * span, g)
        active |= 1 << m
        if sg >= 0:
            gradient(w, x, n_in, n_hid, n_net, False, hid, out, sg,
                     eta * c_sig * span * (smax - smin), g)  # fmt: skip
            active |= 1 << sg
    return active


@njit(cache=True, inline="always", error_model="numpy")
def _fresh_net(w, lo, nb, scale, rng):
    for j in range(lo, lo + nb):
        w[j] = scale * (2.0 * _rng.uniform(rng) - 1.0)


@njit(cache=True, inline="always", error_model="numpy")
def restart_elements(w, nb, n_el, tables, restart, row):
    """The restart remedy at the start of a trial (module docstring): every element idle
    for ``restart.after`` steps or more gets fresh networks from ``restart.rng`` (mean
    network: ``nb`` uniforms in +-scale, then its output bias the logit of ``0.05 + 0.9 U``;
    sigma network: ``nb`` uniforms), idle count 0, bonus ``restart.bonus``; counted in
    ``restart.counts[row]``."""
    idle = restart.idle
    rng = restart.rng
    for el in range(n_el):
        if idle[el] < restart.after:
            continue
        lo = tables.el_mu[el] * nb
        _fresh_net(w, lo, nb, restart.scale, rng)
        m = 0.05 + 0.9 * _rng.uniform(rng)
        w[lo + nb - 1] = math.log(m / (1.0 - m))
        sg = tables.el_sig[el]
        if sg >= 0:
            _fresh_net(w, sg * nb, nb, restart.scale, rng)
        idle[el] = 0
        restart.bonus_el[el] = restart.bonus
        restart.counts[row, el] += 1


@njit(cache=True, inline="always", error_model="numpy")
def td_update(dims, tables, hyper, net, now, nxt, d, r, finished, active, live):
    """Each system's TD error into ``d`` (eqs. 5.1 and 5.6: Modified Q's, from
    :mod:`sarsalab.rules`, with the option each system selects next), then every network
    ``j``: ``w += d_s (g + e); e = gamma lambda (e + g)`` (``g`` only on ``active``
    networks; networks whose traces are exactly 0 and that get no gradient are skipped,
    which changes no number).  Returns ``(ok, live)``; nothing changes if an error is not
    finite."""
    n_in, n_hid, n_net, n_sys = dims[0], dims[1], dims[2], dims[3]
    nb = n_hid * (n_in + 1) + n_hid + 1
    w, e = net
    out_t = now.out
    out_n = nxt.out
    decay = 0.0
    for s in range(n_sys):
        q_sel = out_t[now.opt[s]]
        next_sel = 0.0 if finished else out_n[nxt.opt[s]]
        # eq. 5.6 (and eq. 5.1 for one option) is Modified Q's error; no other number is read
        d_new, _d_old, decay = td_errors(
            MODIFIED, r, hyper.gamma, finished, q_sel, 0.0, 0.0, next_sel, 0.0, 0.0, 0.0
        )
        d[s] = d_new
        if not math.isfinite(d_new):
            return False, live
    factor = 0.0 if finished else decay * hyper.lam
    g = now.g
    for j in range(n_net):
        lo = j * nb
        dj = d[tables.net_sys[j]]
        if (active >> j) & 1:
            update_block(w, e, g, lo, lo + nb, dj, dj, factor)
        elif (live >> j) & 1:
            decay_block(w, e, lo, lo + nb, dj, factor)
    if factor == 0.0:
        return True, 0
    return True, live | active


# The training kernel inlines act and td_update with its sizes as compile-time constants
# (fixed-trip loops).  The kernels whose sizes are runtime values (the sequence and bandit
# checks, evaluation, the step-wise agent) call them through these two instead: each is then
# compiled once for all of those callers (once more where a caller passes a constant, which
# numba types as a literal), not inlined into every one.  The same numbers either way.
@njit(cache=True, error_model="numpy", _nrt=False)
def act_kernel(dims, tables, hyper, w, ps, shared, draw, rs_on, restart):
    """:func:`act`, compiled once for every caller whose sizes are runtime values."""
    return act(dims, tables, hyper, w, ps, shared, draw, rs_on, restart)


@njit(cache=True, error_model="numpy", _nrt=False)
def td_update_kernel(dims, tables, hyper, net, now, nxt, d, r, finished, active, live):
    """:func:`td_update`, compiled once for every caller whose sizes are runtime values."""
    return td_update(dims, tables, hyper, net, now, nxt, d, r, finished, active, live)


@njit(cache=True, inline="always", error_model="numpy")
def _element_means(dims, tables, hyper, w, x, hid, out, mu_row, sig_row):
    """Every element's bounded mean action and sigma at ``x``, in world units (``hid``
    and ``out`` are scratch)."""
    n_in, n_hid, n_net, n_sys, n_comp, n_el, mode, boosted = dims
    act_lo = hyper.act_lo
    act_hi = hyper.act_hi
    for el in range(n_el):
        c = tables.el_comp[el]
        m = tables.el_mu[el]
        forward_one(w, x, n_in, n_hid, n_net, False, hid, out, m)
        lo_e = tables.el_lo[el]
        span = tables.el_hi[el] - lo_e
        scale = act_hi[c] - act_lo[c]
        mu_row[el] = act_lo[c] + scale * bound(lo_e + span * out[m], lo_e, lo_e + span, mode)
        sg = tables.el_sig[el]
        if sg >= 0:
            forward_one(w, x, n_in, n_hid, n_net, False, hid, out, sg)
            sig_row[el] = scale * span * sigma_of(out[sg], hyper.smin, hyper.smax)
        else:
            v = tables.sys_lo[tables.comp_sys[c]]
            forward_one(w, x, n_in, n_hid, n_net, False, hid, out, v)
            sig_row[el] = scale * span * srv_sigma(out[v], hyper.smin, hyper.smax)


@njit(cache=True, inline="always", error_model="numpy")
def _world_action(world, hyper, u, steering, ratio):
    """``(turn, speed)`` in world units of the bounded fractions ``u``: turn
    ``lo + (hi - lo) u_0``; speed the world's ``d`` (steering) or ``ratio`` times
    ``lo + (hi - lo) u_1`` (vector; ``ratio`` the catcher target's speed factor, else 1)."""
    act_lo = hyper.act_lo
    act_hi = hyper.act_hi
    turn = act_lo[0] + (act_hi[0] - act_lo[0]) * u[0]
    if steering:
        return turn, world.wp[W_D]
    speed = act_lo[1] + (act_hi[1] - act_lo[1]) * u[1]
    if ratio != 1.0:
        speed = ratio * speed
    return turn, speed


_TRAIN_KERNELS: dict = {}


def _train_kernel(dims: tuple, steering: bool, restart: bool):
    key = (*dims, bool(steering), bool(restart))
    if key not in _TRAIN_KERNELS:
        _TRAIN_KERNELS[key] = _make_train_kernel(*key)
    return _TRAIN_KERNELS[key]


def _make_train_kernel(N_IN, N_HID, N_NET, N_SYS, N_COMP, N_EL, MODE, BOOSTED, STEERING, RESTART):  # noqa: N803, E501
    """The training loop with the sizes, bound, boost, task and restart remedy as
    compile-time constants (fixed-trip loops, as connectionist's kernels), no reference
    counting, no allocation: all scratch comes in as arguments, grouped in records."""

    @njit(cache=True, error_model="numpy", _nrt=False)
    def _train(world, body, streams, tables, hyper, net, now, nxt, shared, logs, restart,
               span):  # fmt: skip
        """Trials ``span = (trial0, trial1, updates so far)`` of a run; returns ``(status,
        trials_done, updates)``.  ``logs = (TrialLog, PolicyLog)``."""
        dims = (N_IN, N_HID, N_NET, N_SYS, N_COMP, N_EL, MODE, BOOSTED)
        n_in = N_IN
        n_hid = N_HID
        n_el = N_EL
        nb = n_hid * (n_in + 1) + n_hid + 1
        trial0, trial1, updates = span
        log, plog = logs
        rooms, agent, events = streams
        max_steps = hyper.max_steps
        w, e = net
        given_opt = now.opt  # not read: training draws its own options and normals
        given_z = now.u
        for trial in range(trial0, trial1):
            temp = core.temperature(trial, hyper.t_start, hyper.t_end, hyper.t_trials)
            draw = Draw(temp, agent, True, False, given_opt, given_z)
            generate_room(world, rooms, body)
            core.log_trial_start(log, trial, world, body)
            for j in range(w.shape[0]):
                e[j] = 0.0
            live = 0
            if RESTART:
                restart_elements(w, nb, n_el, tables, restart, trial)
            steps = max_steps
            outcome = TIMEOUT
            r = 0.0
            ok = True
            pt = now
            pn = nxt
            observe(world, body, pt.x)
            _element_means(dims, tables, hyper, w, pt.x, pn.hid, pn.out, plog.mu0[trial],
                           plog.sig0[trial])  # fmt: skip
            act_t = act(dims, tables, hyper, w, pt, shared, draw, RESTART, restart)
            for t in range(max_steps):
                for s in range(N_SYS):
                    plog.selected[trial, pt.opt[s]] += 1
                turn, speed = _world_action(world, hyper, pt.u, STEERING, 1.0)
                out = move_real(world, body, turn, speed, events)
                finished = out != RUNNING or t + 1 == max_steps
                act_n = 0
                if finished:
                    if out != RUNNING:
                        outcome = out
                    r = final_payoff(world, body, outcome)
                else:
                    observe(world, body, pn.x)
                    act_n = act(dims, tables, hyper, w, pn, shared, draw, RESTART, restart)
                ok, live = td_update(dims, tables, hyper, net, pt, pn, shared.d, r, finished,
                                      act_t, live)  # fmt: skip
                updates += 1
                if finished or not ok:
                    steps = t + 1
                    break
                pt, pn = pn, pt
                act_t = act_n
            core.log_trial_end(log, trial, r, steps, outcome, updates)
            if core.diverged(ok, w):
                return core.DIVERGED, trial + 1, updates
        return core.OK, trial1, updates

    return _train


# --------------------------------------------------------------------------------------------
# the same update over given sequences, and a one-state bandit (tests; reference.actor_critic)


class Sequence(NamedTuple):
    """A given sequence: inputs ``X`` (n, 26), options ``O`` (n, systems), standard
    normals ``NZ`` (n, components), payoffs ``R`` and trial ends ``TERM`` (n,)."""

    X: np.ndarray
    O: np.ndarray  # noqa: E741 (the thesis's o for options)
    NZ: np.ndarray
    R: np.ndarray
    TERM: np.ndarray


class SequenceOut(NamedTuple):
    """Per row: weights after its update ``W``, each system's TD error ``D``, the bounded
    actions ``U`` and each element's bonus ``bonus``."""

    W: np.ndarray
    D: np.ndarray
    U: np.ndarray
    bonus: np.ndarray


@njit(cache=True, inline="always", error_model="numpy")
def _given(ps, x, draw, o, nz):
    """``ps`` at inputs ``x`` and ``draw`` with the given options ``o`` and normals ``nz``."""
    return (ACPass(x, ps.hid, ps.out, ps.g, ps.opt, ps.u),
            Draw(draw.temp, draw.rng, draw.noise, True, o, nz))  # fmt: skip


@njit(cache=True, error_model="numpy")
def _sequence(dims, tables, hyper, w, seq, out, rs_on, restart):
    """The training loop's update over a given sequence (``seq``), results into ``out``."""
    n_in, n_hid, n_net, n_sys, n_comp, n_el, mode, boosted = dims
    n_w = w.shape[0]
    nb = n_hid * (n_in + 1) + n_hid + 1
    net = Net(w, np.zeros(n_w))
    X, O, NZ, R, TERM = seq
    pt = ACPass(X[0], np.zeros(n_net * n_hid), np.zeros(n_net), np.zeros(n_w),
                np.zeros(n_sys, dtype=np.int64), np.zeros(n_comp))  # fmt: skip
    pn = ACPass(X[0], np.zeros(n_net * n_hid), np.zeros(n_net), np.zeros(n_w),
                np.zeros(n_sys, dtype=np.int64), np.zeros(n_comp))  # fmt: skip
    shared = Shared(np.zeros(n_net), np.zeros(n_net), np.zeros(n_sys))
    base = Draw(1.0, np.array([1, 2], dtype=np.uint64), True, True, O[0], NZ[0])
    start = True
    live = 0
    act_t = 0
    for t in range(X.shape[0]):
        if start:
            net.e[:] = 0.0
            live = 0
            if rs_on:
                restart_elements(w, nb, n_el, tables, restart, t)
            pt, draw = _given(pt, X[t], base, O[t], NZ[t])
            act_t = act_kernel(dims, tables, hyper, w, pt, shared, draw, rs_on, restart)
            start = False
        for c in range(n_comp):
            out.U[t, c] = pt.u[c]
        finished = TERM[t]
        act_n = 0
        if not finished:
            pn, draw = _given(pn, X[t + 1], base, O[t + 1], NZ[t + 1])
            act_n = act_kernel(dims, tables, hyper, w, pn, shared, draw, rs_on, restart)
        _ok, live = td_update_kernel(dims, tables, hyper, net, pt, pn, shared.d, R[t], finished,
                                      act_t, live)  # fmt: skip
        out.W[t] = w
        for s in range(n_sys):
            out.D[t, s] = shared.d[s]
        for el in range(n_el):
            out.bonus[t, el] = restart.bonus_el[el]
        if finished:
            start = True
        else:
            pt, pn = pn, pt
            act_t = act_n


def sequence_updates(
    params: ACParams,
    w0: np.ndarray,
    X: np.ndarray,
    options: np.ndarray,
    normals: np.ndarray,
    R: np.ndarray,
    TERM: np.ndarray,
    n_comp: int | None = None,
    *,
    restart_seed: int = 0,
    info: dict | None = None,
    n_in: int = N_INPUTS,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The compiled on-line update over a given sequence (format of
    :mod:`sarsalab.reference.actor_critic`): ``options[t, s]`` the option system ``s``
    takes at row ``t`` (index within the system; ignored for one-option systems),
    ``normals[t, c]`` the standard normal of component ``c``.  Returns ``(W, D, U)``: the
    weights after each row's update, each system's TD error, the bounded actions
    (fractions).  ``n_in``: the inputs per row (the robot's 26 unless given).

    With ``params.restart`` the remedy runs as in training (the greedy option of the
    selector values counts, the given option is the one taken), its draws from the
    RESTART stream of ``restart_seed``; ``info`` (a dict) then receives ``restarts``
    (rows x elements: the restarts made at the start of the trial beginning at that row)
    and ``bonus`` (each element's bonus after that row)."""
    arch = params.architecture(n_comp)
    lay = params.layout(n_in, n_comp)
    w = lay.check_weights(w0).copy()
    X = np.ascontiguousarray(X, dtype=np.float64)
    n = len(X)
    O = np.ascontiguousarray(options, dtype=np.int64).reshape(n, arch.n_sys)  # noqa: E741
    NZ = np.ascontiguousarray(normals, dtype=np.float64).reshape(n, arch.n_comp)
    R = np.ascontiguousarray(R, dtype=np.float64)
    TERM = np.ascontiguousarray(TERM, dtype=np.bool_)
    if X.shape != (n, n_in) or R.shape != (n,) or TERM.shape != (n,) or not TERM[-1]:
        raise ConfigError(f"a sequence needs X (n, {n_in}), R, TERM (n,), the last row terminal")
    if (O < 0).any() or (O >= arch.sys_n[None, :]).any():
        raise ConfigError("options must index each system's options")
    out = SequenceOut(np.empty((n, len(w))), np.empty((n, arch.n_sys)),
                      np.empty((n, arch.n_comp)), np.zeros((n, arch.n_el)))  # fmt: skip
    restart = restart_of(params, arch, core.check_seed(restart_seed), n)
    ones = np.ones(arch.n_comp)
    hyper = hyper_of(params, 1, 0 * ones, ones)
    _sequence(dims_of(params, arch, n_in), tables_of(arch), hyper, w, Sequence(X, O, NZ, R, TERM),
              out, params.restart, restart)  # fmt: skip
    if info is not None:
        info["restarts"] = restart.counts
        info["bonus"] = out.bonus
    return out.W, out.D, out.U


class BanditOut(NamedTuple):
    """Per bandit trial: each element's mean ``mu`` and ``sigma`` and the ``payoff``."""

    mu: np.ndarray
    sigma: np.ndarray
    payoff: np.ndarray


@njit(cache=True, error_model="numpy")
def _bandit(dims, tables, hyper, w, x, a_star, width, draw, out):
    n_in, n_hid, n_net, n_sys, n_comp, n_el, mode, boosted = dims
    n_w = w.shape[0]
    net = Net(w, np.zeros(n_w))
    ps = ACPass(x, np.zeros(n_net * n_hid), np.zeros(n_net), np.zeros(n_w),
                np.zeros(n_sys, dtype=np.int64), np.zeros(n_comp))  # fmt: skip
    pn = ACPass(x, ps.hid, np.zeros(n_net), ps.g, ps.opt, ps.u)
    shared = Shared(np.zeros(n_net), np.zeros(n_net), np.zeros(n_sys))
    restart = Restart(1, 0.0, 1.0, 0.0, draw.rng, np.zeros(n_el, dtype=np.int64),
                      np.zeros(n_el), np.zeros((1, n_el), dtype=np.int32))  # fmt: skip
    for i in range(out.payoff.shape[0]):
        _element_means(dims, tables, hyper, w, x, ps.hid, ps.out, out.mu[i], out.sigma[i])
        active = act_kernel(dims, tables, hyper, w, ps, shared, draw, False, restart)
        r = 1.0
        for c in range(n_comp):
            dz = (ps.u[c] - a_star[c]) / width
            r *= math.exp(-0.5 * dz * dz)
        out.payoff[i] = r
        td_update_kernel(dims, tables, hyper, net, ps, pn, shared.d, r, True, active, 0)


def bandit_run(
    params: ACParams,
    *,
    a_star,
    width: float = 0.2,
    n_trials: int = 2000,
    seed: int = 0,
    n_comp: int | None = None,
) -> dict:
    """A one-state continuous bandit: each trial is one action ``u`` (fractions of the
    range) from a fixed random state, paid ``exp(-|u - a_star|^2 / (2 width^2))`` and
    ended.  Returns per trial the elements' means ``mu`` and ``sigma`` (fractions, at
    the start of the trial), the payoffs, and the final weights."""
    arch = params.architecture(n_comp)
    a_star = np.atleast_1d(np.asarray(a_star, dtype=np.float64))
    if a_star.shape != (arch.n_comp,):
        raise ConfigError(f"a_star needs {arch.n_comp} numbers")
    w = initial_weights(params, seed)
    x = np.random.default_rng(seed).uniform(0.0, 1.0, N_INPUTS)
    out = BanditOut(np.zeros((n_trials, arch.n_el)), np.zeros((n_trials, arch.n_el)),
                    np.zeros(n_trials))  # fmt: skip
    lo, hi = np.zeros(arch.n_comp), np.ones(arch.n_comp)
    no_opt, no_z = _no_given(arch)
    draw = Draw(float(params.t_end), _rng.make_stream(seed, AGENT), True, False, no_opt, no_z)
    _bandit(dims_of(params, arch), tables_of(arch), hyper_of(params, 1, lo, hi), w, x, a_star,
            float(width), draw, out)  # fmt: skip
    return {"mu": out.mu, "sigma": out.sigma, "payoff": out.payoff, "weights": w}


# --------------------------------------------------------------------------------------------
# the Python API: training


def _check_world(world, params: ACParams) -> None:
    if not isinstance(world, RobotWorld):
        raise ConfigError("world must be a RobotWorld")
    if not isinstance(params, ACParams):
        raise ConfigError("params must be an ACParams")
    if world.task != params.task:
        raise ConfigError(
            f"learner {params.learner!r} needs task {params.task!r}, the world's task is "
            f"{world.task!r}"
        )


def train_ac(
    world: RobotWorld,
    params: ACParams,
    *,
    n_trials: int,
    seed: int,
    weights: np.ndarray | None = None,
    progress=None,
) -> ACTrainResult:
    """Train one chapter-5 controller for ``n_trials`` trials of ``world`` (its task must
    be the learner's: :attr:`ACParams.task`).

    Streams from ``seed`` as :func:`sarsalab.learners.connectionist.train_robot`: ROOMS
    (so every learner sees the same rooms), AGENT (options and the Gaussian draws), INIT
    (initial weights unless ``weights`` is given).  Returns a RobotTrainResult with the
    extra attributes ``selected``, ``start_actions``, ``start_sigmas``, ``mean_actions``,
    ``architecture`` and ``restarts`` (module docstring; RESTART stream for the restart
    remedy)."""
    _check_world(world, params)
    n_trials = check_int("n_trials", n_trials, 0)
    seed = core.check_seed(seed)
    arch = params.architecture()
    lay = params.layout()
    if weights is None:
        w = initial_weights(params, seed)
    else:
        w = lay.check_weights(weights).copy()
    n_w = lay.n_weights
    dims = dims_of(params, arch)
    log = core.new_log(n_trials)
    plog = PolicyLog(np.zeros((n_trials, arch.n_opt), dtype=np.int32),
                     np.zeros((n_trials, arch.n_el)), np.zeros((n_trials, arch.n_el)))  # fmt: skip
    restart = restart_of(params, arch, seed, n_trials)
    args = (
        world.arrays(), new_body(), core.training_streams(seed), tables_of(arch),
        hyper_of(params, world.max_steps, *action_bounds(world.task)), Net(w, np.zeros(n_w)),
        new_acpass(arch, lay.n_hid, n_w), new_acpass(arch, lay.n_hid, n_w), new_shared(arch),
        (log, plog), restart,
    )  # fmt: skip
    kernel = _train_kernel(dims, world.task == "steering", params.restart)
    t0 = time.perf_counter()
    status, n = core.run_in_chunks(lambda first, stop, total: kernel(*args, (first, stop, total)),
                              n_trials, progress)  # fmt: skip
    seconds = time.perf_counter() - t0
    mu0 = plog.mu0
    return ACTrainResult(
        payoff=log.payoff[:n],
        steps=log.steps[:n],
        outcome=log.outcome[:n],
        updates=log.updates[:n],
        weights=w,
        rooms=log.rooms[:n],
        status=core.STATUS_NAMES[status],
        params=params.to_dict(),
        world=world.to_dict(),
        layout={**lay.to_dict(), **arch.to_dict()},
        seconds=seconds,
        selected=plog.selected[:n],
        start_actions=mu0[:n],
        start_sigmas=plog.sig0[:n],
        mean_actions=mu0[max(0, n - RECENT) : n].mean(0) if n else np.full(arch.n_el, np.nan),
        architecture=arch.to_dict(),
        restarts=restart.counts[:n],
    )


def selection_blocks(selected: np.ndarray, block: int = 1000) -> np.ndarray:
    """The fraction of steps on which each option was selected, per block of ``block``
    trials (rows: blocks; the last may be partial)."""
    block = check_int("block", block, 1)
    n = len(selected)
    rows = []
    for i in range(0, n, block):
        s = selected[i : i + block].sum(0).astype(np.float64)
        rows.append(s / max(s.sum(), 1.0))
    return np.array(rows).reshape(-1, selected.shape[1])


def bench_steps_q_ahc(
    n_trials: int = 2000, seed: int = 0, crash: str | None = None
) -> tuple[int, float]:
    """Agent steps and seconds of a steering-task Q-AHC training run of ``n_trials``
    (the kernel loaded first; for ``sarsalab bench robot``), crash test ``crash`` (None:
    the default)."""
    world = RobotWorld(task="steering", **({} if crash is None else {"crash": crash}))
    params = ACParams(learner="q-ahc")
    train_ac(world, params, n_trials=1, seed=seed)
    res = train_ac(world, params, n_trials=n_trials, seed=seed)
    return int(res.steps.sum()), float(res.seconds)


# --------------------------------------------------------------------------------------------
# evaluation and trajectories


@njit(cache=True, error_model="numpy", _nrt=False)
def _choose(world, body, policy, scratch, rng, ratio):
    """The controller's ``(turn, speed)`` at ``body``'s pose (no learning; ``ratio`` the
    speed factor of the catcher's target, else 1)."""
    ps, shared = scratch
    observe(world, body, ps.x)
    draw = Draw(policy.temp, rng, policy.noise, False, ps.opt, ps.u)
    act_kernel(policy.dims, policy.tables, policy.hyper, policy.w, ps, shared, draw, False,
               policy.restart)  # fmt: skip
    return _world_action(world, policy.hyper, ps.u, policy.steering, ratio)


@overload(core.controller_step, jit_options={"error_model": "numpy"})
def _controller_step(world, body, target, streams, policy, scratch, catcher):
    """:func:`sarsalab.learners.robot_core.controller_step` for an :class:`ACPolicy`:
    the controller's real-valued action, then the target's (the same order of draws as
    training: the catcher's selection and normals, the target's), the catcher's move, the
    target's move and new goal.  The target moves ``wp_t[W_D] / wp[W_D]`` times as far as
    the controller's action says."""
    if not (isinstance(policy, types.BaseNamedTuple) and policy.instance_class is ACPolicy):
        return None

    def step(world, body, target, streams, policy, scratch, catcher):
        turn, speed = _choose(world, body, policy, scratch, streams.agent, 1.0)
        turn_t = 0.0
        speed_t = 0.0
        if catcher:
            ratio = target.world.wp[W_D] / world.wp[W_D] if world.wp[W_D] > 0.0 else 1.0
            turn_t, speed_t = _choose(target.world, target.body, policy, scratch, streams.agent,
                                      ratio)  # fmt: skip
        o = move_real(world, body, turn, speed, streams.events)
        if o == RUNNING and catcher:
            o = core.target_step(world, body, target, -1, turn_t, speed_t, streams.events)
        return o

    return step


def _eval_setup(world, weights, params, temperature, max_steps, stochastic):
    _check_world(world, params)
    arch = params.architecture()
    lay = params.layout()
    w = lay.check_weights(weights)
    check_range("temperature", temperature, 0.0, None)
    check_int("max_steps", max_steps, 1, 10_000_000)
    hyper = hyper_of(params, max_steps, *action_bounds(world.task), eta=0.0)
    policy = ACPolicy(dims_of(params, arch), tables_of(arch), hyper, w, float(temperature),
                      bool(stochastic), world.task == "steering", no_restart(arch))  # fmt: skip
    return policy, (new_acpass(arch, lay.n_hid, lay.n_weights), new_shared(arch))


def evaluate_ac(
    world: RobotWorld,
    weights: np.ndarray,
    params: ACParams,
    *,
    n_rooms: int = 1000,
    max_steps: int = 200,
    temperature: float = 0.0,
    stochastic: bool = False,
    seed: int = 0,
    target_speed: float | None = None,
) -> dict:
    """Run a trained controller (no learning) on ``n_rooms`` new rooms (streams
    EVAL_ROOMS, EVAL_AGENT, EVAL_EVENTS of ``seed``).  Options greedy at ``temperature``
    0 (ties at random), else Boltzmann; actions the bounded means, or sampled with
    ``stochastic``.  ``target_speed`` S: the catcher task of
    :mod:`sarsalab.learners.robot_core` (a target robot driven by the same controller
    towards its own goals, a new one from the events stream on each arrival, its moves S
    times the controller's: S d on the steering task, S d u on the vector task; the
    catcher's goal is the target's position; time-out ``max_steps``, the caller's: the
    CLI's 500 of table 4.9).  Returns the dict of
    :func:`sarsalab.learners.robot_core.evaluation_summary` (with ``caught`` for the
    catcher)."""
    policy, scratch = _eval_setup(world, weights, params, temperature, max_steps, stochastic)
    return core.run_evaluation(world, policy, scratch, max_steps=max_steps, n_rooms=n_rooms,
                               seed=seed, target_speed=target_speed)  # fmt: skip


def trajectories_ac(
    world: RobotWorld,
    weights: np.ndarray,
    params: ACParams,
    *,
    seed: int = 0,
    room: tuple | None = None,
    starts: int = 1,
    max_steps: int = 200,
    temperature: float = 0.0,
    stochastic: bool = False,
    target_speed: float | None = None,
) -> dict:
    """Paths of a trained controller from ``starts`` start poses in one room:
    :func:`sarsalab.learners.robot_core.drive_trajectories` with this controller's
    episodes; ``target_speed`` the catcher task (:func:`evaluate_ac`), adding ``targets``
    and ``target_goals``."""
    policy, scratch = _eval_setup(world, weights, params, temperature, max_steps, stochastic)
    return core.drive_trajectories(world, policy, scratch, seed=seed, room=room,
                                   starts=starts, max_steps=max_steps,
                                   target_speed=target_speed)  # fmt: skip
