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
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np
from numba import njit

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
    _decay_only,
    _with_gradient,
    all_within,
    forward_one,
    gradient,
    init_weights,
)
from sarsalab.envs import robot as env
from sarsalab.envs.robot import (
    CRASH,
    GOAL,
    M_GOAL_X,
    M_GOAL_Y,
    N_INPUTS,
    RUNNING,
    TIMEOUT,
    W_D,
    W_GOAL_R,
    RobotWorld,
    final_payoff,
    generate_room,
    new_goal,
    observe,
)
from sarsalab.learners.connectionist import (
    _BLOWUP,
    DIVERGED,
    OK,
    RobotTrainResult,
    _first_room,
    _place_target,
    _polygons,
    _seed,
    _select,
    _start_pose,
    _target_arrays,
    _temperature,
)
from sarsalab.validation import ConfigError, check_choice, check_int, check_range

STEERING_LEARNERS = ("ahc", "srv", "q-ahc")
VECTOR_LEARNERS = ("vector-ahc", "separate-q-ahc", "combined-q-ahc", "grouped-q-ahc")
LEARNERS = STEERING_LEARNERS + VECTOR_LEARNERS
#: start_actions are averaged over this many last trials for mean_actions
RECENT = 100
_MAX_NETS = 62  # the active / live masks are int64 bit sets
#: the random stream of the restart remedy's fresh networks (ids as sarsalab.envs.robot's)
RESTART = 8


@dataclass(frozen=True)
class ACParams:
    """Everything that defines a chapter-5 run besides the world, trials and seed.

    ``elements``: K (q-ahc, grouped; per component for separate; the angle elements of
    combined, whose speed elements are ``speed_elements``).  Defaults as chapter 4's best
    Q-learner where the thesis says nothing else (eta 2, lambda 0.25, the temperature
    schedule, initial weights +-0.1).  ``restart``, ``restart_after`` (agent steps),
    ``bonus`` and ``bonus_decay`` (per step): the restart remedy (module docstring).
    """

    learner: str = "q-ahc"
    eta: float = 2.0
    lam: float = 0.25
    gamma: float = 0.99
    hidden: int = 3
    elements: int = 3
    speed_elements: int = 2
    sigma_min: float = 0.02
    sigma_max: float = 0.5
    bound: str = "clip"
    boosted: bool = True
    init_scale: float = 0.1
    t_start: float = 0.05
    t_end: float = 0.01
    t_trials: int = 20000
    spread: bool = False
    partition: bool = False
    restart: bool = False
    restart_after: int = 5000
    bonus: float = 0.1
    bonus_decay: float = 0.995

    def __post_init__(self) -> None:
        check_choice("learner", self.learner, LEARNERS)
        check_range("eta (the learning rate)", self.eta, 0.0, None, lo_open=True)
        check_range("lam (lambda)", self.lam, 0.0, 1.0)
        check_range("gamma", self.gamma, 0.0, 1.0)
        check_int("hidden", self.hidden, 1, 1000)
        check_int("elements", self.elements, 1, 20)
        check_int("speed_elements", self.speed_elements, 1, 20)
        check_range("sigma_min", self.sigma_min, 0.0, 1.0, lo_open=True)
        check_range("sigma_max", self.sigma_max, self.sigma_min, 1.0)
        check_choice("bound", self.bound, BOUNDS, "bounds")
        check_range("init_scale", self.init_scale, 0.0, None)
        check_range("t_start (initial temperature)", self.t_start, 0.0, None)
        check_range("t_end (final temperature)", self.t_end, 0.0, None)
        check_int("t_trials", self.t_trials, 0)
        check_int("restart_after", self.restart_after, 1)
        check_range("bonus", self.bonus, 0.0, None)
        check_range("bonus_decay", self.bonus_decay, 0.0, 1.0)
        for name in ("boosted", "spread", "partition", "restart"):
            v = getattr(self, name)
            if not isinstance(v, (bool, np.bool_)):
                raise ConfigError(f"{name} must be true or false, got {v!r}")
            object.__setattr__(self, name, bool(v))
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
        if self.architecture(self._n_comp()).n_nets > _MAX_NETS:
            raise ConfigError(f"elements: at most {_MAX_NETS} networks in all")

    def _n_comp(self) -> int:
        return 1 if self.learner in STEERING_LEARNERS else 2

    @property
    def task(self) -> str:
        """The world task this learner needs: 'steering' or 'vector'."""
        return "steering" if self.learner in STEERING_LEARNERS else "vector"

    def architecture(self, n_comp: int | None = None) -> Architecture:
        return build_architecture(self, self._n_comp() if n_comp is None else n_comp)

    def layout(self) -> Layout:
        """All the networks as one 'separate' layout of ``n_nets`` outputs."""
        return Layout(N_INPUTS, self.hidden, self.architecture().n_nets, "separate")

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
    if learner in ("ahc", "srv"):
        systems.append([new_elements(0, 1)])
    elif learner == "q-ahc":
        systems.append([[e] for e in new_elements(0, k)])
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
    if n_comp != (1 if learner in STEERING_LEARNERS else 2):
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


def initial_weights(params: ACParams, seed: int) -> np.ndarray:
    """Uniform in +-init_scale from the INIT stream of ``seed``; with ``spread`` each mean
    network's output bias is set to the logit of its element's initial mean."""
    lay = params.layout()
    arch = params.architecture()
    w = init_weights(lay, _rng.make_stream(seed, env.INIT), params.init_scale)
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
# compiled pieces


@njit(cache=True, inline="always", error_model="numpy")
def _bonus_values(out, lo, k, opt_elem, n_comp, bonus_el, idle, decay, qs):
    """The restart remedy's selector values ``qs[i] = Q_i + max bonus of option i's
    elements``, the idle counts from the greedy option (first largest value) and the
    bonuses' decay, for the system of options ``lo .. lo + k - 1`` (see :func:`_act`)."""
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
                bonus_el[el] *= decay
    for c in range(n_comp):
        el = opt_elem[lo + best, c]
        if el >= 0:
            idle[el] = 0


@njit(cache=True, inline="always", error_model="numpy")
def _act(
    w, x, hid, out, g, opt, u, qs, p, temp, rng, use_given, given_opt, given_noise, noise,
    n_in, n_hid, n_net, n_sys, n_comp, tabs, eta, boosted, smin, smax, mode, rs_on,
    bonus_el, idle, decay,
):  # fmt: skip
    """Select every system's option and every component's action at ``x`` (into ``opt``
    and the bounded fractions ``u``), leaving the networks' outputs in ``out`` and the
    gradients (module docstring) in ``g``; returns the bit set of the networks that got
    a gradient.  ``use_given``: options (index within each system) and standard normals
    come from ``given_opt``, ``given_noise``; ``noise`` False: the action is the mean.
    ``tabs`` is ``(sys_lo, sys_n, comp_sys, opt_elem, el_mu, el_sig, el_lo, el_hi)`` (a
    tuple: CPython passes a call of more than 30 arguments as ``*args``, which numba
    cannot inline).

    ``rs_on`` (the restart remedy, module docstring): the selector's values are ``Q +``
    the option's bonus (the largest ``bonus_el`` of its elements); each element's ``idle``
    count is set to 0 if it is in the greedy option (first largest value) and else
    increased by 1; then every bonus of the system's elements is multiplied by ``decay``.
    The TD error (``out``) never sees a bonus."""
    sys_lo, sys_n, comp_sys, opt_elem, el_mu, el_sig, el_lo, el_hi = tabs
    active = 0
    for s in range(n_sys):
        lo = sys_lo[s]
        k = sys_n[s]
        for i in range(k):
            forward_one(w, x, n_in, n_hid, n_net, False, hid, out, lo + i)
        if rs_on and k > 1:
            _bonus_values(out, lo, k, opt_elem, n_comp, bonus_el, idle, decay, qs)
        else:
            for i in range(k):
                qs[i] = out[lo + i]
        if k == 1:
            o = lo
        elif use_given:
            o = lo + given_opt[s]
        else:
            o = lo + _select(temp, qs, rng, p, k)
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
        if not noise:
            z = mu
        elif use_given:
            z = mu + sigma * given_noise[c]
        else:
            z = mu + sigma * normal(rng)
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
def _restart_elements(
    w, nb, n_el, el_mu, el_sig, idle, bonus_el, restart_after, bonus, scale, rng, count_row,
):  # fmt: skip
    """The restart remedy at the start of a trial (module docstring): every element idle
    for ``restart_after`` steps or more gets fresh networks from ``rng`` (mean network:
    ``nb`` uniforms in +-scale, then its output bias the logit of ``0.05 + 0.9 U``;
    sigma network: ``nb`` uniforms), idle count 0, bonus ``bonus``; counted in
    ``count_row``."""
    for el in range(n_el):
        if idle[el] < restart_after:
            continue
        lo = el_mu[el] * nb
        _fresh_net(w, lo, nb, scale, rng)
        m = 0.05 + 0.9 * _rng.uniform(rng)
        w[lo + nb - 1] = math.log(m / (1.0 - m))
        if el_sig[el] >= 0:
            _fresh_net(w, el_sig[el] * nb, nb, scale, rng)
        idle[el] = 0
        bonus_el[el] = bonus
        count_row[el] += 1


@njit(cache=True, inline="always", error_model="numpy")
def _td_update(
    w, e, g, out_t, out_n, opt_t, opt_n, d, r, gamma, lam, finished, n_sys, n_net, nb,
    net_sys, active, live,
):  # fmt: skip
    """Each system's TD error (eq. 5.1 / 5.6) into ``d``, then every network ``j``:
    ``w += d_s (g + e); e = gamma lambda (e + g)`` (``g`` only on ``active`` networks;
    networks whose traces are exactly 0 and that get no gradient are skipped, which
    changes no number).  Returns ``(ok, live)``; nothing changes if an error is not
    finite."""
    for s in range(n_sys):
        q = out_t[opt_t[s]]
        if finished:
            d[s] = r - q
        else:
            d[s] = r + gamma * out_n[opt_n[s]] - q
        if not math.isfinite(d[s]):
            return False, live
    factor = 0.0 if finished else gamma * lam
    for j in range(n_net):
        lo = j * nb
        dj = d[net_sys[j]]
        if (active >> j) & 1:
            _with_gradient(w, e, g, lo, lo + nb, dj, dj, factor)
        elif (live >> j) & 1:
            _decay_only(w, e, lo, lo + nb, dj, factor)
    if factor == 0.0:
        return True, 0
    return True, live | active


@njit(cache=True, inline="always", error_model="numpy")
def _element_means(
    w, x, hid, out, n_in, n_hid, n_net, n_el, el_mu, el_sig, el_lo, el_hi, el_comp,
    comp_sys, sys_lo, smin, smax, mode, act_lo, act_hi, mu_row, sig_row,
):  # fmt: skip
    """Every element's bounded mean action and sigma at ``x``, in world units."""
    for el in range(n_el):
        c = el_comp[el]
        m = el_mu[el]
        forward_one(w, x, n_in, n_hid, n_net, False, hid, out, m)
        lo_e = el_lo[el]
        span = el_hi[el] - lo_e
        scale = act_hi[c] - act_lo[c]
        mu_row[el] = act_lo[c] + scale * bound(lo_e + span * out[m], lo_e, lo_e + span, mode)
        sg = el_sig[el]
        if sg >= 0:
            forward_one(w, x, n_in, n_hid, n_net, False, hid, out, sg)
            sig_row[el] = scale * span * sigma_of(out[sg], smin, smax)
        else:
            v = sys_lo[comp_sys[c]]
            forward_one(w, x, n_in, n_hid, n_net, False, hid, out, v)
            sig_row[el] = scale * span * srv_sigma(out[v], smin, smax)


_TRAIN_KERNELS: dict = {}


def _train_kernel(
    n_hid: int, arch: Architecture, mode: int, boosted: bool, steering: bool, restart: bool
):
    key = (N_INPUTS, n_hid, arch.n_nets, arch.n_sys, arch.n_comp, arch.n_el, mode,
           bool(boosted), bool(steering), bool(restart))  # fmt: skip
    if key not in _TRAIN_KERNELS:
        _TRAIN_KERNELS[key] = _make_train_kernel(*key)
    return _TRAIN_KERNELS[key]


def _make_train_kernel(N_IN, N_HID, N_NET, N_SYS, N_COMP, N_EL, MODE, BOOSTED, STEERING, RESTART):  # noqa: N803, E501
    """The training loop with the sizes, bound, boost, task and restart remedy as
    compile-time constants
    (fixed-trip loops, as connectionist's kernels), no reference counting, no
    allocation: all scratch comes in as arguments."""

    @njit(cache=True, error_model="numpy", _nrt=False)
    def _train(
        wp, meta, segs, circs, bounds, pose, raw, rooms, agent, events, sys_lo, sys_n,
        comp_sys, opt_elem, el_mu, el_sig, el_lo, el_hi, net_sys, el_comp, act_lo, act_hi,
        lam, gamma, eta, smin, smax, t_start, t_end, t_trials, trial0, trial1, max_steps,
        w, e, g_t, g_n, x_t, x_n, hid_t, hid_n, out_t, out_n, opt_t, opt_n, u_t, u_n, qs, p,
        d, gi, gz, payoff_out, steps_out, outcome_out, updates_out, rooms_out, sel_out,
        mu0_out, sig0_out, updates, restart_after, bonus, decay, init_scale, rs_rng, idle,
        bonus_el, restarts_out,
    ):  # fmt: skip
        n_in = N_IN
        n_hid = N_HID
        n_net = N_NET
        n_sys = N_SYS
        n_comp = N_COMP
        n_el = N_EL
        mode = MODE
        boosted = BOOSTED
        nb = n_hid * (n_in + 1) + n_hid + 1
        n_w = w.shape[0]
        tabs = (sys_lo, sys_n, comp_sys, opt_elem, el_mu, el_sig, el_lo, el_hi)
        for trial in range(trial0, trial1):
            temp = _temperature(trial, t_start, t_end, t_trials)
            generate_room(wp, rooms, meta, segs, circs, bounds, pose)
            rooms_out[trial, 0] = meta[M_GOAL_X]
            rooms_out[trial, 1] = meta[M_GOAL_Y]
            rooms_out[trial, 2] = pose[0]
            rooms_out[trial, 3] = pose[1]
            rooms_out[trial, 4] = pose[2]
            for j in range(n_w):
                e[j] = 0.0
            live = 0
            if RESTART:
                _restart_elements(w, nb, n_el, el_mu, el_sig, idle, bonus_el, restart_after,
                                  bonus, init_scale, rs_rng, restarts_out[trial])  # fmt: skip
            steps = max_steps
            outcome = TIMEOUT
            r = 0.0
            ok = True
            observe(wp, meta, segs, circs, pose, raw, x_t)
            _element_means(w, x_t, hid_n, out_n, n_in, n_hid, n_net, n_el, el_mu, el_sig,
                           el_lo, el_hi, el_comp, comp_sys, sys_lo, smin, smax, mode, act_lo,
                           act_hi, mu0_out[trial], sig0_out[trial])  # fmt: skip
            act_t = _act(w, x_t, hid_t, out_t, g_t, opt_t, u_t, qs, p, temp, agent, False, gi,
                         gz, True, n_in, n_hid, n_net, n_sys, n_comp, tabs, eta, boosted, smin,
                         smax, mode, RESTART, bonus_el, idle, decay)  # fmt: skip
            for t in range(max_steps):
                for s in range(n_sys):
                    sel_out[trial, opt_t[s]] += 1
                turn = act_lo[0] + (act_hi[0] - act_lo[0]) * u_t[0]
                if STEERING:
                    speed = wp[W_D]
                else:
                    speed = act_lo[1] + (act_hi[1] - act_lo[1]) * u_t[1]
                out = env.move_real(wp, meta, segs, circs, bounds, pose, turn, speed, events)
                finished = out != RUNNING or t + 1 == max_steps
                act_n = 0
                if finished:
                    if out != RUNNING:
                        outcome = out
                    r = final_payoff(wp, meta, pose, outcome)
                else:
                    observe(wp, meta, segs, circs, pose, raw, x_n)
                    act_n = _act(w, x_n, hid_n, out_n, g_n, opt_n, u_n, qs, p, temp, agent,
                                 False, gi, gz, True, n_in, n_hid, n_net, n_sys, n_comp, tabs,
                                 eta, boosted, smin, smax, mode, RESTART, bonus_el, idle,
                                 decay)  # fmt: skip
                ok, live = _td_update(w, e, g_t, out_t, out_n, opt_t, opt_n, d, r, gamma, lam,
                                      finished, n_sys, n_net, nb, net_sys, act_t, live)  # fmt: skip
                updates += 1
                if finished or not ok:
                    steps = t + 1
                    break
                x_t, x_n = x_n, x_t
                hid_t, hid_n = hid_n, hid_t
                out_t, out_n = out_n, out_t
                g_t, g_n = g_n, g_t
                opt_t, opt_n = opt_n, opt_t
                u_t, u_n = u_n, u_t
                act_t = act_n
            payoff_out[trial] = r
            steps_out[trial] = steps
            outcome_out[trial] = outcome
            updates_out[trial] = updates
            if not ok or not all_within(w, _BLOWUP):
                return DIVERGED, trial + 1, updates
        return OK, trial1, updates

    return _train


# --------------------------------------------------------------------------------------------
# the same update over given sequences, and a one-state bandit (tests; reference_ac.py)


@njit(cache=True, error_model="numpy")
def _sequence(
    n_in, n_hid, n_net, n_sys, n_comp, sys_lo, sys_n, comp_sys, opt_elem, el_mu, el_sig,
    el_lo, el_hi, net_sys, lam, gamma, eta, boosted, smin, smax, mode, w, X, O, NZ, R, TERM,
    W_out, D_out, U_out, rs_on, restart_after, bonus, decay, init_scale, rs_rng, idle,
    bonus_el, restarts_out, bonus_out,
):  # fmt: skip
    n_w = w.shape[0]
    n_el = el_mu.shape[0]
    nb = n_hid * (n_in + 1) + n_hid + 1
    e = np.zeros(n_w)
    g_t = np.zeros(n_w)
    g_n = np.zeros(n_w)
    hid_t = np.zeros(n_net * n_hid)
    hid_n = np.zeros(n_net * n_hid)
    out_t = np.zeros(n_net)
    out_n = np.zeros(n_net)
    opt_t = np.zeros(n_sys, dtype=np.int64)
    opt_n = np.zeros(n_sys, dtype=np.int64)
    u_t = np.zeros(n_comp)
    u_n = np.zeros(n_comp)
    d = np.zeros(n_sys)
    qs = np.zeros(n_net)
    p = np.zeros(n_net)
    dummy = np.array([1, 2], dtype=np.uint64)
    tabs = (sys_lo, sys_n, comp_sys, opt_elem, el_mu, el_sig, el_lo, el_hi)
    start = True
    live = 0
    act_t = 0
    for t in range(X.shape[0]):
        if start:
            e[:] = 0.0
            live = 0
            if rs_on:
                _restart_elements(w, nb, n_el, el_mu, el_sig, idle, bonus_el, restart_after,
                                  bonus, init_scale, rs_rng, restarts_out[t])  # fmt: skip
            act_t = _act(w, X[t], hid_t, out_t, g_t, opt_t, u_t, qs, p, 1.0, dummy, True, O[t],
                         NZ[t], True, n_in, n_hid, n_net, n_sys, n_comp, tabs, eta, boosted,
                         smin, smax, mode, rs_on, bonus_el, idle, decay)  # fmt: skip
            start = False
        for c in range(n_comp):
            U_out[t, c] = u_t[c]
        finished = TERM[t]
        act_n = 0
        if not finished:
            act_n = _act(w, X[t + 1], hid_n, out_n, g_n, opt_n, u_n, qs, p, 1.0, dummy, True,
                         O[t + 1], NZ[t + 1], True, n_in, n_hid, n_net, n_sys, n_comp, tabs,
                         eta, boosted, smin, smax, mode, rs_on, bonus_el, idle,
                         decay)  # fmt: skip
        _ok, live = _td_update(w, e, g_t, out_t, out_n, opt_t, opt_n, d, R[t], gamma, lam,
                               finished, n_sys, n_net, nb, net_sys, act_t, live)  # fmt: skip
        W_out[t] = w
        for s in range(n_sys):
            D_out[t, s] = d[s]
        for el in range(n_el):
            bonus_out[t, el] = bonus_el[el]
        if finished:
            start = True
        else:
            hid_t, hid_n = hid_n, hid_t
            out_t, out_n = out_n, out_t
            g_t, g_n = g_n, g_t
            opt_t, opt_n = opt_n, opt_t
            u_t, u_n = u_n, u_t
            act_t = act_n


def _kernel_consts(params: ACParams, arch: Architecture) -> tuple:
    return (params.lam, params.gamma, params.eta, params.boosted, params.sigma_min,
            params.sigma_max, BOUNDS.index(params.bound))  # fmt: skip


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
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The compiled on-line update over a given sequence (format of
    :mod:`sarsalab.reference_ac`): ``options[t, s]`` the option system ``s`` takes at row
    ``t`` (index within the system; ignored for one-option systems), ``normals[t, c]`` the
    standard normal of component ``c``.  Returns ``(W, D, U)``: the weights after each
    row's update, each system's TD error, the bounded actions (fractions).

    With ``params.restart`` the remedy runs as in training (the greedy option of the
    selector values counts, the given option is the one taken), its draws from the
    RESTART stream of ``restart_seed``; ``info`` (a dict) then receives ``restarts``
    (rows x elements: the restarts made at the start of the trial beginning at that row)
    and ``bonus`` (each element's bonus after that row)."""
    arch = params.architecture(n_comp)
    lay = params.layout()
    w = lay.check_weights(w0).copy()
    X = np.ascontiguousarray(X, dtype=np.float64)
    n = len(X)
    O = np.ascontiguousarray(options, dtype=np.int64).reshape(n, arch.n_sys)
    NZ = np.ascontiguousarray(normals, dtype=np.float64).reshape(n, arch.n_comp)
    R = np.ascontiguousarray(R, dtype=np.float64)
    TERM = np.ascontiguousarray(TERM, dtype=np.bool_)
    if X.shape != (n, N_INPUTS) or R.shape != (n,) or TERM.shape != (n,) or not TERM[-1]:
        raise ConfigError("a sequence needs X (n, 26), R, TERM (n,), the last row terminal")
    if (O < 0).any() or (O >= arch.sys_n[None, :]).any():
        raise ConfigError("options must index each system's options")
    W = np.empty((n, len(w)))
    D = np.empty((n, arch.n_sys))
    U = np.empty((n, arch.n_comp))
    restarts = np.zeros((n, arch.n_el), dtype=np.int32)
    bonus = np.zeros((n, arch.n_el))
    _sequence(N_INPUTS, params.hidden, arch.n_nets, arch.n_sys, arch.n_comp, *arch.args(),
              *_kernel_consts(params, arch), w, X, O, NZ, R, TERM, W, D, U, params.restart,
              params.restart_after, params.bonus, params.bonus_decay, params.init_scale,
              _rng.make_stream(_seed(restart_seed), RESTART), np.zeros(arch.n_el, np.int64),
              np.zeros(arch.n_el), restarts, bonus)  # fmt: skip
    if info is not None:
        info["restarts"] = restarts
        info["bonus"] = bonus
    return W, D, U


@njit(cache=True, error_model="numpy")
def _bandit(
    n_in, n_hid, n_net, n_sys, n_comp, sys_lo, sys_n, comp_sys, opt_elem, el_mu, el_sig,
    el_lo, el_hi, net_sys, el_comp, lam, gamma, eta, boosted, smin, smax, mode, w, x, a_star,
    width, temp, n_trials, agent, act_lo, act_hi, mu_out, sig_out, pay_out,
):  # fmt: skip
    n_w = w.shape[0]
    nb = n_hid * (n_in + 1) + n_hid + 1
    e = np.zeros(n_w)
    g = np.zeros(n_w)
    hid = np.zeros(n_net * n_hid)
    out = np.zeros(n_net)
    out_n = np.zeros(n_net)
    opt = np.zeros(n_sys, dtype=np.int64)
    u = np.zeros(n_comp)
    d = np.zeros(n_sys)
    qs = np.zeros(n_net)
    p = np.zeros(n_net)
    gi = np.zeros(n_sys, dtype=np.int64)
    gz = np.zeros(n_comp)
    tabs = (sys_lo, sys_n, comp_sys, opt_elem, el_mu, el_sig, el_lo, el_hi)
    for i in range(n_trials):
        _element_means(w, x, hid, out, n_in, n_hid, n_net, el_mu.shape[0], el_mu, el_sig,
                       el_lo, el_hi, el_comp, comp_sys, sys_lo, smin, smax, mode, act_lo,
                       act_hi, mu_out[i], sig_out[i])  # fmt: skip
        act = _act(w, x, hid, out, g, opt, u, qs, p, temp, agent, False, gi, gz, True, n_in,
                   n_hid, n_net, n_sys, n_comp, tabs, eta, boosted, smin, smax, mode, False,
                   gz, gi, 1.0)  # fmt: skip
        r = 1.0
        for c in range(n_comp):
            dz = (u[c] - a_star[c]) / width
            r *= math.exp(-0.5 * dz * dz)
        pay_out[i] = r
        _td_update(w, e, g, out, out_n, opt, opt, d, r, gamma, lam, True, n_sys, n_net, nb,
                   net_sys, act, 0)  # fmt: skip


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
    mu = np.zeros((n_trials, arch.n_el))
    sig = np.zeros((n_trials, arch.n_el))
    pay = np.zeros(n_trials)
    lo, hi = np.zeros(arch.n_comp), np.ones(arch.n_comp)
    _bandit(N_INPUTS, params.hidden, arch.n_nets, arch.n_sys, arch.n_comp, *arch.args(),
            arch.el_comp, *_kernel_consts(params, arch), w, x, a_star, float(width),
            float(params.t_end), int(n_trials), _rng.make_stream(seed, env.AGENT), lo, hi, mu,
            sig, pay)  # fmt: skip
    return {"mu": mu, "sigma": sig, "payoff": pay, "weights": w}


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
    seed = _seed(seed)
    arch = params.architecture()
    lay = params.layout()
    if weights is None:
        w = initial_weights(params, seed)
    else:
        w = lay.check_weights(weights).copy()
    n_w = lay.n_weights
    n_net = arch.n_nets
    max_steps = world.max_steps
    wp = world.params_array()
    meta, segs, circs, bounds = world.new_room()
    rooms = _rng.make_stream(seed, env.ROOMS)
    agent = _rng.make_stream(seed, env.AGENT)
    events = _rng.make_stream(seed, env.EVENTS)
    act_lo, act_hi = env.action_bounds(world.task)
    scratch = (
        np.zeros(n_w), np.zeros(n_w), np.zeros(n_w),  # e, g_t, g_n
        np.zeros(N_INPUTS), np.zeros(N_INPUTS),  # x_t, x_n
        np.zeros(n_net * lay.n_hid), np.zeros(n_net * lay.n_hid),  # hid
        np.zeros(n_net), np.zeros(n_net),  # out
        np.zeros(arch.n_sys, dtype=np.int64), np.zeros(arch.n_sys, dtype=np.int64),  # opt
        np.zeros(arch.n_comp), np.zeros(arch.n_comp),  # u
        np.zeros(n_net), np.zeros(n_net), np.zeros(arch.n_sys),  # qs, p, d
        np.zeros(arch.n_sys, dtype=np.int64), np.zeros(arch.n_comp),  # unused given rows
    )  # fmt: skip
    payoff = np.zeros(n_trials)
    steps = np.zeros(n_trials, dtype=np.int32)
    outcome = np.zeros(n_trials, dtype=np.uint8)
    updates = np.zeros(n_trials, dtype=np.int64)
    room_log = np.zeros((n_trials, 5))
    selected = np.zeros((n_trials, arch.n_opt), dtype=np.int32)
    mu0 = np.zeros((n_trials, arch.n_el))
    sig0 = np.zeros((n_trials, arch.n_el))
    restarts = np.zeros((n_trials, arch.n_el), dtype=np.int32)
    rs_state = (np.zeros(arch.n_el, dtype=np.int64), np.zeros(arch.n_el))  # idle, bonus
    rs_rng = _rng.make_stream(seed, RESTART)
    pose = np.zeros(3)
    raw = np.zeros(env.N_RAW)
    chunk = max(n_trials, 1) if progress is None else 2000
    status, done, total = OK, 0, 0
    kernel = _train_kernel(params.hidden, arch, BOUNDS.index(params.bound), params.boosted,
                           world.task == "steering", params.restart)  # fmt: skip

    def run(first: int, stop: int, total: int):
        return kernel(
            wp, meta, segs, circs, bounds, pose, raw, rooms, agent, events, *arch.args(),
            arch.el_comp, act_lo, act_hi, params.lam, params.gamma, params.eta,
            params.sigma_min, params.sigma_max, params.t_start, params.t_end,
            params.t_trials, first, stop, max_steps, w, *scratch, payoff, steps, outcome,
            updates, room_log, selected, mu0, sig0, total, params.restart_after, params.bonus,
            params.bonus_decay, params.init_scale, rs_rng, *rs_state, restarts,
        )  # fmt: skip

    run(0, 0, 0)  # compiles or loads the kernel: `seconds` is the run alone
    t0 = time.perf_counter()
    while done < n_trials and status == OK:
        before = done
        status, done, total = run(done, min(n_trials, done + chunk), total)
        if progress is not None:
            progress(done - before)
    seconds = time.perf_counter() - t0
    n = done
    return ACTrainResult(
        payoff=payoff[:n],
        steps=steps[:n],
        outcome=outcome[:n],
        updates=updates[:n],
        weights=w,
        rooms=room_log[:n],
        status="ok" if status == OK else "diverged",
        params=params.to_dict(),
        world=world.to_dict(),
        layout={**lay.to_dict(), **arch.to_dict()},
        seconds=seconds,
        selected=selected[:n],
        start_actions=mu0[:n],
        start_sigmas=sig0[:n],
        mean_actions=mu0[max(0, n - RECENT) : n].mean(0) if n else np.full(arch.n_el, np.nan),
        architecture=arch.to_dict(),
        restarts=restarts[:n],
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


def bench_steps_q_ahc(n_trials: int = 2000, seed: int = 0) -> tuple[int, float]:
    """Agent steps and seconds of a steering-task Q-AHC training run of ``n_trials``
    (the kernel loaded first; for ``sarsalab bench robot``)."""
    world = RobotWorld(task="steering")
    params = ACParams(learner="q-ahc")
    train_ac(world, params, n_trials=1, seed=seed)
    res = train_ac(world, params, n_trials=n_trials, seed=seed)
    return int(res.steps.sum()), float(res.seconds)


# --------------------------------------------------------------------------------------------
# evaluation and trajectories


@njit(cache=True, error_model="numpy")
def _episodes(
    wp, meta, segs, circs, bounds, pose, raw, n_in, n_hid, n_net, n_sys, n_comp, sys_lo,
    sys_n, comp_sys, opt_elem, el_mu, el_sig, el_lo, el_hi, smin, smax, mode, act_lo,
    act_hi, steering, w, temp, noise, max_steps, n_rooms, rooms, agent, events, new_rooms,
    record, path, payoff_out, steps_out, outcome_out, catcher, wp_t, meta_t, pose_t, path_t,
    goals,
):  # fmt: skip
    """``n_rooms`` trials without learning (a new room each, or with ``new_rooms`` False
    one trial from the given pose); with ``record`` the poses go to ``path`` (and the
    target's to ``path_t``, its goals to ``goals``).  ``catcher``: the catcher task of
    :mod:`sarsalab.learners.connectionist` (the target ``pose_t`` in the room copy
    ``meta_t``, moving ``wp_t[W_D] / wp[W_D]`` times as far as the controller's action
    says; same order of draws: the catcher's selection and normals, the target's, the
    catcher's move, the target's move and new goal)."""
    x = np.zeros(n_in)
    hid = np.zeros(n_net * n_hid)
    out = np.zeros(n_net)
    g = np.zeros(w.shape[0])
    opt = np.zeros(n_sys, dtype=np.int64)
    u = np.zeros(n_comp)
    qs = np.zeros(n_net)
    p = np.zeros(n_net)
    gi = np.zeros(n_sys, dtype=np.int64)
    gz = np.zeros(n_comp)
    tabs = (sys_lo, sys_n, comp_sys, opt_elem, el_mu, el_sig, el_lo, el_hi)
    gr = wp[W_GOAL_R]
    ratio = wp_t[W_D] / wp[W_D] if wp[W_D] > 0.0 else 1.0
    for k in range(n_rooms):
        if new_rooms:
            generate_room(wp, rooms, meta, segs, circs, bounds, pose)
            if catcher:
                _place_target(wp, rooms, meta, meta_t, bounds, pose_t)
        outcome = TIMEOUT
        steps = max_steps
        for t in range(max_steps):
            if catcher:
                meta[M_GOAL_X] = pose_t[0]
                meta[M_GOAL_Y] = pose_t[1]
            if record:
                for i in range(3):
                    path[t, i] = pose[i]
                    path_t[t, i] = pose_t[i]
                goals[t, 0] = meta_t[M_GOAL_X]
                goals[t, 1] = meta_t[M_GOAL_Y]
            observe(wp, meta, segs, circs, pose, raw, x)
            _act(w, x, hid, out, g, opt, u, qs, p, temp, agent, False, gi, gz, noise, n_in,
                 n_hid, n_net, n_sys, n_comp, tabs, 0.0, True, smin, smax, mode, False, gz,
                 gi, 1.0)  # fmt: skip
            turn = act_lo[0] + (act_hi[0] - act_lo[0]) * u[0]
            if steering:
                speed = wp[W_D]
            else:
                speed = act_lo[1] + (act_hi[1] - act_lo[1]) * u[1]
            turn_t = 0.0
            speed_t = 0.0
            if catcher:
                observe(wp_t, meta_t, segs, circs, pose_t, raw, x)
                _act(w, x, hid, out, g, opt, u, qs, p, temp, agent, False, gi, gz, noise,
                     n_in, n_hid, n_net, n_sys, n_comp, tabs, 0.0, True, smin, smax, mode,
                     False, gz, gi, 1.0)  # fmt: skip
                turn_t = act_lo[0] + (act_hi[0] - act_lo[0]) * u[0]
                if steering:
                    speed_t = wp_t[W_D]
                else:
                    speed_t = ratio * (act_lo[1] + (act_hi[1] - act_lo[1]) * u[1])
            o = env.move_real(wp, meta, segs, circs, bounds, pose, turn, speed, events)
            if o == RUNNING and catcher:
                sx = pose_t[0]
                sy = pose_t[1]
                ot = env.move_real(wp_t, meta_t, segs, circs, bounds, pose_t, turn_t, speed_t,
                                   events)  # fmt: skip
                if ot == GOAL:
                    new_goal(wp_t, events, meta_t, bounds)
                elif ot == CRASH:
                    pose_t[0] = sx
                    pose_t[1] = sy
                meta[M_GOAL_X] = pose_t[0]
                meta[M_GOAL_Y] = pose_t[1]
                vx = pose[0] - pose_t[0]
                vy = pose[1] - pose_t[1]
                if vx * vx + vy * vy <= gr * gr:
                    o = GOAL
            if o != RUNNING:
                outcome = o
                steps = t + 1
                break
        if record:
            for i in range(3):
                path[steps, i] = pose[i]
                path_t[steps, i] = pose_t[i]
            goals[steps, 0] = meta_t[M_GOAL_X]
            goals[steps, 1] = meta_t[M_GOAL_Y]
        payoff_out[k] = final_payoff(wp, meta, pose, outcome)
        steps_out[k] = steps
        outcome_out[k] = outcome


def _eval_args(world, weights, params, temperature, max_steps):
    _check_world(world, params)
    arch = params.architecture()
    w = params.layout().check_weights(weights)
    check_range("temperature", temperature, 0.0, None)
    check_int("max_steps", max_steps, 1, 10_000_000)
    act_lo, act_hi = env.action_bounds(world.task)
    return arch, w, (
        N_INPUTS, params.hidden, arch.n_nets, arch.n_sys, arch.n_comp, *arch.args()[:8],
        params.sigma_min, params.sigma_max, BOUNDS.index(params.bound), act_lo, act_hi,
        world.task == "steering", w, float(temperature),
    )  # fmt: skip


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
    :func:`sarsalab.learners.connectionist.evaluate_robot` (a target robot driven by the
    same controller towards its own goals, a new one from the events stream on each
    arrival, its moves S times the controller's: S d on the steering task, S d u on the
    vector task; the catcher's goal is the target's position; time-out ``max_steps``,
    the caller's: the CLI's 500 of table 4.9).  Returns the dict of
    :func:`sarsalab.learners.connectionist.evaluate_robot` (with ``caught`` for the
    catcher)."""
    arch, w, args = _eval_args(world, weights, params, temperature, max_steps)
    n_rooms = check_int("n_rooms", n_rooms, 1)
    seed = _seed(seed)
    wp = world.params_array()
    meta, segs, circs, bounds = world.new_room()
    wp_t, meta_t, pose_t = _target_arrays(world, wp, target_speed)
    dummy = np.zeros((1, 3))
    payoff = np.zeros(n_rooms)
    steps = np.zeros(n_rooms, dtype=np.int32)
    outcome = np.zeros(n_rooms, dtype=np.uint8)
    _episodes(wp, meta, segs, circs, bounds, np.zeros(3), np.zeros(env.N_RAW), *args,
              bool(stochastic), int(max_steps), n_rooms, _rng.make_stream(seed, env.EVAL_ROOMS),
              _rng.make_stream(seed, env.EVAL_AGENT), _rng.make_stream(seed, env.EVAL_EVENTS),
              True, False, dummy, payoff, steps, outcome, target_speed is not None, wp_t,
              meta_t, pose_t, dummy, np.zeros((1, 2)))  # fmt: skip
    res = {
        "payoff": float(payoff.mean()),
        "goal": int((outcome == GOAL).sum()),
        "crash": int((outcome == CRASH).sum()),
        "timeout": int((outcome == TIMEOUT).sum()),
        "steps": float(steps.mean()),
        "mean_steps": float(steps.mean()),
        "n_rooms": n_rooms,
        "payoffs": payoff,
        "lengths": steps,
        "outcomes": outcome,
    }
    if target_speed is not None:
        res["caught"] = res["goal"]
    return res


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
    """Paths of a trained controller from ``starts`` start poses in one room, as
    :func:`sarsalab.learners.connectionist.trajectories`; ``target_speed`` the catcher
    task (:func:`evaluate_ac`), adding ``targets`` and ``target_goals``."""
    arch, w, args = _eval_args(world, weights, params, temperature, max_steps)
    starts = check_int("starts", starts, 1, 10_000)
    seed = _seed(seed)
    wp = world.params_array()
    wp_t, meta_t, pose_t = _target_arrays(world, wp, target_speed)
    catcher = target_speed is not None
    rng = _rng.make_stream(seed, env.EVAL_ROOMS)
    agent = _rng.make_stream(seed, env.EVAL_AGENT)
    events = _rng.make_stream(seed, env.EVAL_EVENTS)
    pose = np.zeros(3)
    if room is None:
        meta, segs, circs, bounds = world.new_room()
        _first_room(wp, rng, meta, segs, circs, bounds, pose, catcher, meta_t, pose_t)
    else:
        meta, segs, circs, bounds = (np.array(a, dtype=np.float64) for a in room)
        _start_pose(wp, rng, meta, segs, circs, bounds, pose, catcher, meta_t, pose_t)
    goal = (float(meta[M_GOAL_X]), float(meta[M_GOAL_Y]))
    room_arrays = tuple(a.copy() for a in (meta, segs, circs, bounds))
    listed = int(meta[env.M_NSTARTS]) if wp[env.W_KIND] == env.FIXED else 0
    paths, targets, target_goals, outcomes, lengths = [], [], [], [], []
    pay, st, oc = np.zeros(1), np.zeros(1, dtype=np.int32), np.zeros(1, dtype=np.uint8)
    for k in range(starts):
        if k > 0:
            meta[M_GOAL_X], meta[M_GOAL_Y] = goal
            _start_pose(wp, rng, meta, segs, circs, bounds, pose, catcher, meta_t, pose_t)
        if listed:
            i = env.M_STARTS + 3 * (k % listed)
            pose[:] = meta[i : i + 3]
        path = np.zeros((max_steps + 1, 3))
        path_t = np.zeros((max_steps + 1, 3))
        goal_t = np.zeros((max_steps + 1, 2))
        _episodes(wp, meta, segs, circs, bounds, pose, np.zeros(env.N_RAW), *args,
                  bool(stochastic), int(max_steps), 1, rng, agent, events, False, True, path,
                  pay, st, oc, catcher, wp_t, meta_t, pose_t, path_t, goal_t)  # fmt: skip
        n = int(st[0])
        paths.append(path[: n + 1].copy())
        targets.append(path_t[: n + 1].copy())
        gl = goal_t[: n + 1]
        keep = np.ones(len(gl), dtype=bool)
        keep[1:] = (gl[1:] != gl[:-1]).any(axis=1)
        target_goals.append(gl[keep].copy())
        outcomes.append(env.OUTCOME_NAMES[int(oc[0])])
        lengths.append(n)
    meta[M_GOAL_X], meta[M_GOAL_Y] = goal
    res = {
        "paths": paths,
        "outcomes": outcomes,
        "steps": lengths,
        "size": float(wp[env.W_SIZE]),
        "goal": goal,
        "segments": segs[: int(meta[env.M_NSEGS])].copy(),
        "polygons": _polygons(meta, segs),
        "circles": circs[: int(meta[env.M_NCIRCS])].copy(),
        "room": room_arrays,
    }
    if catcher:
        res["targets"] = targets
        res["target_goals"] = target_goals
    return res
