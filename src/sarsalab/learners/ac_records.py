"""Chapter 5's parameter record and architecture: :class:`ACParams` (every default, range
and check of a chapter-5 learner), the systems, options and elements it makes
(:class:`Architecture`, :func:`build_architecture`) and the named records its compiled
kernels take (:class:`Tables`, :class:`ACHyper`, :class:`ACPass`, :class:`Shared`,
:class:`Draw`, :class:`Restart`, :class:`PolicyLog`, :class:`ACPolicy`), with their
constructors.  :mod:`sarsalab.learners.actor_critic` (whose docstring describes them) uses
and re-exports them; nothing here runs a learner."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import NamedTuple

import numpy as np

from sarsalab import _rng
from sarsalab.approx.gaussian import (
    BOUNDS,
)
from sarsalab.approx.mlp import Layout
from sarsalab.envs.robot import (
    N_INPUTS,
)
from sarsalab.learners.connectionist import NetParams
from sarsalab.params import check_fields, param
from sarsalab.validation import ConfigError, check_range

STEERING_LEARNERS = ("ahc", "srv", "q-ahc")
VECTOR_LEARNERS = ("vector-ahc", "separate-q-ahc", "combined-q-ahc", "grouped-q-ahc")
LEARNERS = STEERING_LEARNERS + VECTOR_LEARNERS
#: the random stream of the restart remedy's fresh networks (ids as sarsalab.envs.robot's)
RESTART = 8
MAX_NETS = 62  # the active / live masks are int64 bit sets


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


def no_given(arch: Architecture) -> tuple[np.ndarray, np.ndarray]:
    return np.zeros(arch.n_sys, dtype=np.int64), np.zeros(arch.n_comp)
