"""Chapter 3's connectionist Q-learners (MLPs, one eligibility per weight; Lin's backward
replay) on chapter 4's robot world.

The rules are those of :mod:`sarsalab.rules`, called unchanged through
:func:`sarsalab.rules.td_errors` with numbers only; the approximator is
:mod:`sarsalab.approx.mlp`; the world is :mod:`sarsalab.envs.robot`.  A run is one
compiled loop over all its trials (room generation included), without Python, allocation
or reference counting per step.

On-line (figs. 3.3-3.4 in the spine's form), per trial::

    generate a room (ROOMS stream); e = 0
    x_0 = observe();  Q(x_0, .) = forward(x_0);  select a_0;  g_0 = eta grad Q(x_0, a_0)
    for t = 0, 1, ...:
        move with a_t (EVENTS stream for the jump)
        finished: the goal, a crash, or t + 1 = max_steps (time-out)
        r_t = the final payoff if finished, else 0
        if not finished:
            x_{t+1} = observe();  Q(x_{t+1}, .) = forward(x_{t+1})   (weights w_t)
            select a_{t+1} from Q(x_{t+1}, .) (Boltzmann at this trial's T; AGENT stream)
            uncorrected: g_{t+1} = eta grad Q(x_{t+1}, a_{t+1}) at w_t (kept activations)
        delta_new, delta_old, gamma_{t+1} = rule(r_t, Q values of x_t and x_{t+1})
                                          (no bootstrap when finished)
        w += delta_new g_t + delta_old e;  e = gamma_{t+1} lambda (e + g_t)    (0 if finished)
        corrected (fig. 3.2 step 5b): Q(x_{t+1}, a_{t+1}) and g_{t+1} recomputed at the new
            weights (all K values for Q(lambda) and Summation Q(lambda), which also read
            max / expectation over x_{t+1}'s values at the next step; the probabilities stay
            those a_{t+1} was drawn from)

With separate networks every network moves by ``delta_old e`` and its trace decays each
step; only the selected network's block gets the new gradient (eq. 3.17).

Backward replay (Lin; eqs. 3.15-3.16), per trial: act with fixed weights, storing
``x_t``, ``a_t`` and whether ``a_t`` was greedy; at the end, for ``t = n-1 .. 0`` with the
current weights::

    Q'_{n-1} = final payoff;   Q'_t = gamma [(1 - lambda_t) max_a Q(x_{t+1}, a) + lambda Q'_{t+1}]
    w += eta (Q'_t - Q(x_t, a_t)) grad Q(x_t, a_t)

Q(lambda) is the recursion as printed; Standard Q uses ``lambda_t = 0`` where ``a_{t+1}``
was not greedy; Modified Q uses ``Q(x_{t+1}, a_{t+1})`` in place of the max.

Choices (NOTES.md readings, named options of :class:`MLPParams`): the temperature falls
linearly from ``t_start`` to ``t_end`` over the first ``t_trials`` trials and is constant
within a trial (``T = 0``: greedy, ties at random); ``corrected=False`` reads the values
and gradients as they were when the action was selected; 'updates' counts applications
of the update rule (one per step on-line, one per replayed transition).  A run whose TD
error stops being finite, or whose weights stop being finite or exceed 1e15 in magnitude
(checked at the end of each trial), ends with ``status="diverged"`` and the trials done:
sigmoid units saturate rather than overflow, so a far too large eta shows as huge weights
(a weight of 1e15 pins every unit it feeds at 0 or 1 for good) before it shows as NaN.

Speed (six 26-3-1 networks, one core): the loop is compiled once per layout and method
with the sizes as constants (fixed-trip loops), without reference counting, and the update
skips the networks whose traces are exactly zero (those not selected since the trial
began), which changes no number; about 1.1 million on-line Modified Q steps per second,
some 200 times the plain-NumPy twin :func:`sarsalab.reference.mlp.numpy_online_train`.

Catcher evaluation (section 4.4.4, ``target_speed`` S): :mod:`sarsalab.learners.robot_core`.

Records (module level, so numba can cache the kernels that take them): :class:`Hyper`
(the rule and its step sizes), :class:`Net` (weights and traces), :class:`Pass` (one
forward pass: inputs, hidden units, outputs, probabilities, gradient; one for ``x_t``,
one for ``x_{t+1}``), :class:`Replay` (a stored trial) and :class:`Policy` (a trained
controller, for evaluation); the world's ``World`` and ``Body`` and the core's
``Streams``, ``TrialLog``, ``Target`` and ``Recording``.  The layout sizes are
compile-time constants of each kernel, never record fields, so the loops over inputs,
units and actions keep fixed trip counts.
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
from sarsalab.approx.mlp import (
    ARCHITECTURES,
    Layout,
    apply_gradient,
    forward,
    forward_one,
    gradient,
    init_weights,
    update,
)
from sarsalab.envs.robot import (
    INIT,
    N_INPUTS,
    RUNNING,
    TIMEOUT,
    RobotWorld,
    final_payoff,
    generate_room,
    move,
    new_body,
    observe,
)
from sarsalab.learners import robot_core as core
from sarsalab.learners.robot_core import (
    DIVERGED,
    OK,
    STATUS_NAMES,
    check_seed,
    diverged,
    drive_trajectories,
    log_trial_end,
    log_trial_start,
    new_log,
    run_evaluation,
    run_in_chunks,
    select,
    target_step,
    temperature,
    training_streams,
)
from sarsalab.params import check_fields, param
from sarsalab.rules import (
    MODIFIED,
    Q_LAMBDA,
    RULES,
    STANDARD,
    SUMMATION_Q_LAMBDA,
    lambda_return_step,
    row_errors,
    rule_id,
)
from sarsalab.validation import ConfigError, check_int, check_range

METHODS = ("online", "replay")
#: the rules backward replay is defined for (section 3.3.3)
REPLAY_RULES = ("standard", "q-lambda", "modified")
#: when the uncorrected on-line update takes grad Q(x_{t+1}, a_{t+1}) (issue 24): "before"
#: the update, from the forward pass its value was read with (every run before issue 24),
#: or "after" it, at the new weights, as fig. 3.2 orders its steps (5: update, 6: the
#: gradient), the value itself not re-read (that is step 5b, ``corrected``)
GRADIENT_TIMINGS = ("before", "after")
#: the re-reads after an update, as :func:`online_step` takes them (``Hyper.corrected``)
READ_BEFORE, READ_CORRECTED, READ_GRADIENT_AFTER = 0, 1, 2


@dataclass(frozen=True)
class NetParams:
    """What every robot learner over the thesis's networks shares (chapter 4's Q-learner,
    :class:`MLPParams`, and chapter 5's, ``actor_critic.ACParams``): the step size, the
    trace, the discount, the hidden units, the initial weights and the Boltzmann
    temperature's schedule (linear from ``t_start`` to ``t_end`` over ``t_trials`` trials,
    section 4.3).  Defaults are the thesis's best controller (section 4.4: eta = 2.0,
    lambda = 0.25) and set-up (section 4.3)."""

    eta: float = param(2.0, "learning rate eta", lo=0.0, lo_open=True,
                       label="eta (the learning rate)", aliases=("--alpha0",))  # fmt: skip
    lam: float = param(0.25, "lambda", lo=0.0, hi=1.0, label="lam (lambda)",
                       aliases=("--lambda",))  # fmt: skip
    gamma: float = param(0.99, "discount", lo=0.0, hi=1.0)
    hidden: int = param(3, "hidden units per network", lo=1, hi=1000)
    init_scale: float = param(0.1, "initial weights uniform in [-s, s]", lo=0.0)
    t_start: float = param(0.05, "initial Boltzmann temperature", lo=0.0,
                           label="t_start (initial temperature)")  # fmt: skip
    t_end: float = param(0.01, "final Boltzmann temperature", lo=0.0,
                         label="t_end (final temperature)")  # fmt: skip
    t_trials: int = param(20000, "trials over which the temperature falls", lo=0)


@dataclass(frozen=True)
class MLPParams(NetParams):
    """Everything that defines a chapter-4 run besides the world, trials and seed: the
    shared :class:`NetParams` and the Q-learner's rule, method, architecture and update
    readings.  Defaults are the thesis's best controller (on-line Modified Q)."""

    rule: str = param("modified", "update rule", choices=RULES)
    method: str = param("online", "on-line updating or backward replay (section 3.3)",
                        choices=METHODS)  # fmt: skip
    architecture: str = param("separate", "one network per action, or one network",
                              choices=ARCHITECTURES)  # fmt: skip
    corrected: bool = param(False, "corrected outputs (fig. 3.2 step 5b): read Q afresh "
                            "after each update")  # fmt: skip
    gradient: str = param("before", "the uncorrected update's gradient, taken before or "
                          "after the update", choices=GRADIENT_TIMINGS,
                          plural="gradient timings")  # fmt: skip

    def __post_init__(self) -> None:
        check_fields(self)
        if self.method == "replay" and self.rule not in REPLAY_RULES:
            raise ConfigError(
                f"rule {self.rule!r} has no backward replay; method 'replay' takes the rules: "
                + ", ".join(REPLAY_RULES)
            )
        if self.corrected and self.method != "online":
            raise ConfigError("corrected applies to method 'online' only (replay reads afresh)")
        if self.gradient == "after" and (self.corrected or self.method != "online"):
            raise ConfigError(
                "gradient 'after' applies to the uncorrected on-line method only (corrected "
                "takes the gradient after the update anyway; replay reads afresh)"
            )
        if self.rule == "one-step" and self.lam != 0.0:
            # one-step Q has no traces: record lambda as 0 so equal runs hash equally
            object.__setattr__(self, "lam", 0.0)

    def layout(self, n_out: int, n_in: int = N_INPUTS) -> Layout:
        return Layout(n_in, self.hidden, n_out, self.architecture)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class RobotTrainResult:
    """What one robot run returns (arrays of length ``trials_done``).

    ``payoff[i]`` the final payoff of trial ``i``, ``steps[i]`` its length, ``outcome[i]``
    GOAL / CRASH / TIMEOUT (:mod:`sarsalab.envs.robot`), ``updates[i]`` the applications
    of the update rule so far at its end; ``rooms[i]`` the room's goal and the start pose
    ``(goal_x, goal_y, x, y, heading)``, so that comparisons can check they saw the same
    rooms; ``weights`` the final flat weight vector (:mod:`sarsalab.approx.mlp`).
    """

    payoff: np.ndarray
    steps: np.ndarray
    outcome: np.ndarray
    updates: np.ndarray
    weights: np.ndarray
    rooms: np.ndarray
    status: str = "ok"
    params: dict = field(default_factory=dict)
    world: dict = field(default_factory=dict)
    layout: dict = field(default_factory=dict)
    seconds: float = 0.0

    @property
    def trials_done(self) -> int:
        return int(len(self.payoff))


# --------------------------------------------------------------------------------------------
# records


class Hyper(NamedTuple):
    """The rule and its constants: ``rule`` (:data:`sarsalab.rules.RULES` id), ``lam``,
    ``gamma``, ``eta``, ``corrected`` (what is read again after an update: READ_BEFORE,
    nothing; READ_CORRECTED, the value and gradient; READ_GRADIENT_AFTER, the gradient),
    the temperature schedule ``t_start``, ``t_end``, ``t_trials`` and the world's
    ``max_steps``."""

    rule: int
    lam: float
    gamma: float
    eta: float
    corrected: int
    t_start: float
    t_end: float
    t_trials: int
    max_steps: int


class Net(NamedTuple):
    """The flat weight vector ``w`` and its eligibility traces ``e`` (one per weight)."""

    w: np.ndarray
    e: np.ndarray


class Pass(NamedTuple):
    """One forward pass: inputs ``x``, hidden units ``hid`` (K H), outputs ``q`` (K),
    selection probabilities ``p`` (K) and the gradient buffer ``g`` (:mod:`approx.mlp`)."""

    x: np.ndarray
    hid: np.ndarray
    q: np.ndarray
    p: np.ndarray
    g: np.ndarray


class Replay(NamedTuple):
    """A stored trial for backward replay: inputs ``X[t]``, actions ``A[t]`` and whether
    each was greedy ``G[t]``."""

    X: np.ndarray
    A: np.ndarray
    G: np.ndarray


class Policy(NamedTuple):
    """A trained controller for evaluation: weights, layout and temperature (0: greedy)."""

    w: np.ndarray
    n_in: int
    n_hid: int
    n_out: int
    multi: bool
    temp: float


def hyper_of(params: MLPParams, max_steps: int) -> Hyper:
    if params.corrected:
        reread = READ_CORRECTED
    else:
        reread = READ_GRADIENT_AFTER if params.gradient == "after" else READ_BEFORE
    return Hyper(
        rule_id(params.rule), float(params.lam), float(params.gamma), float(params.eta),
        reread, float(params.t_start), float(params.t_end), int(params.t_trials),
        int(max_steps),
    )  # fmt: skip


def new_pass(layout: Layout, n_gradient: int) -> Pass:
    n_out = layout.n_out
    return Pass(np.zeros(layout.n_in), np.zeros(n_out * layout.n_hid), np.zeros(n_out),
                np.zeros(n_out), np.zeros(n_gradient))  # fmt: skip


# --------------------------------------------------------------------------------------------
# the update


@njit(cache=True, inline="always", error_model="numpy")
def online_step(dims, w, e, now, nxt, a, a2, r, finished, live, hyper):
    """The thesis's on-line update of an action-value MLP with one trace per weight, for
    ``x_t, a -> r -> x_{t+1}, a2`` (figs. 3.3-3.4; the module docstring of
    :mod:`sarsalab.learners.connectionist`): the TD error by :func:`sarsalab.rules.row_errors`
    from the values read when each action was selected, then
    :func:`sarsalab.approx.mlp.update`; with ``corrected`` (fig. 3.2 step 5b) the values
    and gradient at ``x_{t+1}`` are read again after the update.

    ``now`` and ``nxt`` are ``(x, hid, q, p, g)`` of ``x_t`` and ``x_{t+1}`` (``p`` the
    probabilities each action was drawn from), ``hyper`` is ``(rule, eta, gamma, lam,
    corrected)`` with ``corrected`` what is read again after the update (READ_BEFORE:
    nothing, the gradient was taken with the value; READ_CORRECTED: value and gradient,
    fig. 3.2 step 5b; READ_GRADIENT_AFTER: the gradient only, at the new weights, the value
    kept as read; a bool is READ_BEFORE or READ_CORRECTED), ``dims`` is ``(n_in, n_hid,
    n_out, multi)`` and ``live`` the mask of networks with non-zero traces.  Returns
    ``(delta_new, ok, live)``; ``ok`` is False (and nothing is changed) if an error is not
    finite.  The robot's loop and the step-wise agent (:mod:`sarsalab.agents.mlp`) both
    call this, so the thesis's update exists once."""
    n_in, n_hid, n_out, multi = dims
    rule, eta, gamma, lam, corrected = hyper
    x_n, hid_n, q_n, p_n, g_n = nxt
    if not finished and corrected == READ_BEFORE:  # grad Q_{t+1} where it was read
        gradient(w, x_n, n_in, n_hid, n_out, multi, hid_n, q_n, a2, eta, g_n)
    d_new, d_old, decay = row_errors(
        rule, r, gamma, finished, now[2], now[3], a, q_n, p_n, a2, n_out
    )
    if not (math.isfinite(d_new) and math.isfinite(d_old)):
        return d_new, False, live
    factor = 0.0 if finished else decay * lam
    live = update(w, e, now[4], a, n_in, n_hid, n_out, multi, d_new, d_old, factor, live)
    if corrected == READ_CORRECTED and not finished:  # fig. 3.2 step 5b
        if rule == Q_LAMBDA or rule == SUMMATION_Q_LAMBDA:
            forward(w, x_n, n_in, n_hid, n_out, multi, hid_n, q_n)
        else:
            forward_one(w, x_n, n_in, n_hid, n_out, multi, hid_n, q_n, a2)
        gradient(w, x_n, n_in, n_hid, n_out, multi, hid_n, q_n, a2, eta, g_n)
    elif corrected == READ_GRADIENT_AFTER and not finished:  # fig. 3.2 step 6 after step 5
        read = q_n[a2]  # the value stays the one the TD error used
        forward_one(w, x_n, n_in, n_hid, n_out, multi, hid_n, q_n, a2)
        gradient(w, x_n, n_in, n_hid, n_out, multi, hid_n, q_n, a2, eta, g_n)
        q_n[a2] = read
    return d_new, True, live


@njit(cache=True, inline="always", error_model="numpy")
def _online_update(dims, hyper, net, now, nxt, a, a2, r, finished, live):
    """One application of the update rule for ``x_t, a -> r -> x_{t+1}, a2`` (the module
    docstring's loop body from the TD error on): :func:`online_step`,
    which the step-wise agent calls too; ``now`` and ``nxt`` are the forward passes of
    ``x_t`` and ``x_{t+1}`` (with the probabilities ``a2`` was drawn from).  Returns
    ``(delta_new, ok, live)``."""
    w, e = net
    rates = (hyper.rule, hyper.eta, hyper.gamma, hyper.lam, hyper.corrected)
    return online_step(dims, w, e, now, nxt, a, a2, r, finished, live, rates)


@njit(cache=True, inline="always", error_model="numpy")
def _replay_trial(dims, hyper, w, replay, n, r_final, scratch):
    """Backward replay of a stored trial of ``n`` actions (eqs. 3.15-3.16, module
    docstring) with the current weights ``w``; ``scratch`` a Pass for the forward passes.
    Returns False if an error stops being finite."""
    n_in, n_hid, n_out, multi = dims
    rule = hyper.rule
    lam = hyper.lam
    gamma = hyper.gamma
    X, A, G = replay
    hid = scratch.hid
    q = scratch.q
    g = scratch.g
    q_dash = r_final
    for t in range(n - 1, -1, -1):
        if t < n - 1:
            a1 = A[t + 1]
            if rule == MODIFIED:
                forward_one(w, X[t + 1], n_in, n_hid, n_out, multi, hid, q, a1)
                boot = q[a1]
            else:
                forward(w, X[t + 1], n_in, n_hid, n_out, multi, hid, q)
                boot = q[0]
                for i in range(1, n_out):
                    if q[i] > boot:
                        boot = q[i]
            lam_t = 0.0 if (rule == STANDARD and not G[t + 1]) else lam
            q_dash = lambda_return_step(0.0, gamma, boot, lam_t, q_dash)  # eq. 3.16
        a = A[t]
        forward_one(w, X[t], n_in, n_hid, n_out, multi, hid, q, a)
        gradient(w, X[t], n_in, n_hid, n_out, multi, hid, q, a, hyper.eta, g)
        delta = q_dash - q[a]
        if not math.isfinite(delta):
            return False
        apply_gradient(w, g, a, n_in, n_hid, n_out, multi, delta)
    return True


# --------------------------------------------------------------------------------------------
# the training loop


_TRAIN_KERNELS: dict = {}


def _train_kernel(layout: Layout, replay: bool):
    """The training loop compiled for one layout and method (made once per process, and
    cached on disk by numba, which keys closures by the values they capture)."""
    key = (*layout.args, bool(replay))
    if key not in _TRAIN_KERNELS:
        _TRAIN_KERNELS[key] = _make_train_kernel(*key)
    return _TRAIN_KERNELS[key]


def _make_train_kernel(N_IN, N_HID, N_OUT, MULTI, REPLAY):  # noqa: N803 (constants)
    """The loop with the layout as compile-time constants: with the sizes known, the dot
    products, the loops over actions and the update's block bounds have fixed trip counts
    (forward pass 440 -> 310 ns, update 290 -> 120 ns for six 26-3-1 networks).  The
    method is a constant too, so each kernel holds one method's code (half the
    compilation time of a kernel with both).

    ``_nrt=False``: the loop allocates nothing, so it needs no reference counting (every
    inlined helper taking an array would otherwise cost atomic increments per step); all
    scratch comes in as arguments, grouped in records.
    """

    @njit(cache=True, error_model="numpy", _nrt=False)
    def _train(world, body, streams, hyper, net, now, nxt, replay, log, trial0, trial1,
               updates):  # fmt: skip
        """Trials ``trial0 .. trial1 - 1`` of a run; returns ``(status, trials_done, updates)``
        (trials_done counts the trial a divergence happened in, whose record is partial)."""
        n_in = N_IN  # compile-time constants: the loops over inputs, units and actions unroll
        n_hid = N_HID
        n_out = N_OUT
        multi = MULTI
        dims = (n_in, n_hid, n_out, multi)
        rooms, agent, events = streams
        max_steps = hyper.max_steps
        w, e = net
        X, A, G = replay
        for trial in range(trial0, trial1):
            temp = temperature(trial, hyper.t_start, hyper.t_end, hyper.t_trials)
            generate_room(world, rooms, body)
            log_trial_start(log, trial, world, body)
            steps = max_steps
            outcome = TIMEOUT
            r = 0.0
            ok = True
            x_t, hid_t, q_t, p_t, g_t = now
            if REPLAY:
                for t in range(max_steps):
                    x = X[t]
                    observe(world, body, x)
                    forward(w, x, n_in, n_hid, n_out, multi, hid_t, q_t)
                    a = select(temp, q_t, agent, p_t, n_out)
                    A[t] = a
                    top = q_t[0]
                    for i in range(1, n_out):
                        if q_t[i] > top:
                            top = q_t[i]
                    G[t] = q_t[a] >= top
                    out = move(world, body, a, events)
                    if out != RUNNING:
                        outcome = out
                        steps = t + 1
                        break
                r = final_payoff(world, body, outcome)
                ok = _replay_trial(dims, hyper, w, replay, steps, r, now)
                updates += steps
            else:
                for j in range(w.shape[0]):
                    e[j] = 0.0
                live = 0
                pt = now
                pn = nxt
                observe(world, body, x_t)
                forward(w, x_t, n_in, n_hid, n_out, multi, hid_t, q_t)
                a = select(temp, q_t, agent, p_t, n_out)
                gradient(w, x_t, n_in, n_hid, n_out, multi, hid_t, q_t, a, hyper.eta, g_t)
                for t in range(max_steps):
                    out = move(world, body, a, events)
                    finished = out != RUNNING or t + 1 == max_steps
                    a2 = 0
                    if finished:
                        if out != RUNNING:
                            outcome = out
                        steps = t + 1
                        r = final_payoff(world, body, outcome)
                    else:
                        x_n, hid_n, q_n, p_n, _g = pn
                        observe(world, body, x_n)
                        forward(w, x_n, n_in, n_hid, n_out, multi, hid_n, q_n)
                        a2 = select(temp, q_n, agent, p_n, n_out)
                    _d, ok, live = _online_update(dims, hyper, net, pt, pn, a, a2, r, finished,
                                                  live)  # fmt: skip
                    updates += 1
                    if finished or not ok:
                        steps = t + 1
                        break
                    pt, pn = pn, pt
                    a = a2
            log_trial_end(log, trial, r, steps, outcome, updates)
            if diverged(ok, w):
                return DIVERGED, trial + 1, updates
        return OK, trial1, updates

    return _train


# --------------------------------------------------------------------------------------------
# compiled kernels over given sequences (the tests compare them with reference.mlp)


@njit(cache=True, error_model="numpy")
def _online_sequence(dims, hyper, temp, w, X, A, R, TERM, W_out, D_out):
    """The on-line update code of :func:`_train` over a given sequence (rows: ``x_t``,
    ``a_t``, ``r_t``, trial ended); probabilities are the selector's at ``temp`` (its draw
    is ignored, the given action used).  ``W_out[t]`` the weights after row ``t``'s
    update, ``D_out[t]`` its ``delta_new``."""
    n_in, n_hid, n_out, multi = dims
    n_w = w.shape[0]
    net = Net(w, np.zeros(n_w))
    pt = Pass(X[0], np.zeros(n_out * n_hid), np.zeros(n_out), np.zeros(n_out), np.zeros(n_w))
    pn = Pass(X[0], np.zeros(n_out * n_hid), np.zeros(n_out), np.zeros(n_out), np.zeros(n_w))
    dummy = np.array([1, 2], dtype=np.uint64)  # the selector's draw is not used
    start = True
    live = 0
    for t in range(A.shape[0]):
        if start:
            net.e[:] = 0.0
            live = 0
            pt = Pass(X[t], pt.hid, pt.q, pt.p, pt.g)
            forward(w, X[t], n_in, n_hid, n_out, multi, pt.hid, pt.q)
            select(temp, pt.q, dummy, pt.p, n_out)
            gradient(w, X[t], n_in, n_hid, n_out, multi, pt.hid, pt.q, A[t], hyper.eta, pt.g)
            start = False
        finished = TERM[t]
        a2 = 0
        pn = Pass(X[t], pn.hid, pn.q, pn.p, pn.g)
        if not finished:
            pn = Pass(X[t + 1], pn.hid, pn.q, pn.p, pn.g)
            forward(w, X[t + 1], n_in, n_hid, n_out, multi, pn.hid, pn.q)
            select(temp, pn.q, dummy, pn.p, n_out)
            a2 = A[t + 1]
        d, ok, live = _online_update(dims, hyper, net, pt, pn, A[t], a2, R[t], finished, live)
        W_out[t] = w
        D_out[t] = d
        if finished:
            start = True
        else:
            pt, pn = pn, pt


def online_sequence(
    layout: Layout,
    params: MLPParams,
    w0: np.ndarray,
    X: np.ndarray,
    A: np.ndarray,
    R: np.ndarray,
    TERM: np.ndarray,
    temperature: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Run the compiled on-line update over a sequence (see :mod:`sarsalab.reference.mlp`
    for the format); returns ``(W, D)``: weights after each row's update and its TD error
    (``delta_new``).  ``params`` gives the rule, eta, lambda, gamma and corrected."""
    X, A, R, TERM = _check_sequence(layout, X, A, R, TERM)
    w = layout.check_weights(w0).copy()
    W = np.empty((len(A), len(w)))
    D = np.empty(len(A))
    _online_sequence(layout.args, hyper_of(params, 1), float(temperature), w, X, A, R, TERM,
                     W, D)  # fmt: skip
    return W, D


@njit(cache=True, error_model="numpy")
def _replay_sequence(dims, hyper, w, replay, r_final):
    n_in, n_hid, n_out, multi = dims
    scratch = Pass(replay.X[0], np.zeros(n_out * n_hid), np.zeros(n_out), np.zeros(n_out),
                   np.zeros(w.shape[0]))  # fmt: skip
    return _replay_trial(dims, hyper, w, replay, replay.A.shape[0], r_final, scratch)


def replay_sequence(
    layout: Layout,
    params: MLPParams,
    w0: np.ndarray,
    X: np.ndarray,
    A: np.ndarray,
    greedy_flags: np.ndarray,
    final_payoff_: float,
) -> np.ndarray:
    """The compiled backward replay of one stored trial; returns the weights after it."""
    if params.rule not in REPLAY_RULES:
        raise ConfigError(f"no backward replay for rule {params.rule!r}; use {REPLAY_RULES}")
    w = layout.check_weights(w0).copy()
    replay = Replay(
        np.ascontiguousarray(X, dtype=np.float64),
        np.ascontiguousarray(A, dtype=np.int64),
        np.ascontiguousarray(greedy_flags, dtype=np.bool_),
    )
    _replay_sequence(layout.args, hyper_of(params, 1), w, replay, float(final_payoff_))
    return w


def _check_sequence(layout, X, A, R, TERM):
    X = np.ascontiguousarray(X, dtype=np.float64)
    A = np.ascontiguousarray(A, dtype=np.int64)
    R = np.ascontiguousarray(R, dtype=np.float64)
    TERM = np.ascontiguousarray(TERM, dtype=np.bool_)
    n = len(A)
    if X.shape != (n, layout.n_in) or R.shape != (n,) or TERM.shape != (n,) or n == 0:
        raise ConfigError("a sequence needs X (n, inputs), A, R, TERM (n,), n >= 1")
    if not TERM[-1]:
        raise ConfigError("the last row of a sequence must end a trial")
    if (A < 0).any() or (A >= layout.n_out).any():
        raise ConfigError(f"actions must be in [0, {layout.n_out - 1}]")
    return X, A, R, TERM


# --------------------------------------------------------------------------------------------
# the Python API: training


def train_robot(
    world: RobotWorld,
    params: MLPParams,
    *,
    n_trials: int,
    seed: int,
    weights: np.ndarray | None = None,
    progress=None,
) -> RobotTrainResult:
    """Train one robot controller for ``n_trials`` trials of ``world``.

    Streams from ``seed``: ROOMS (room generation only, so every rule sees the same rooms),
    AGENT (action selection), EVENTS (the jump), INIT (initial weights, unless ``weights``
    is given).  ``progress(n)`` is called after each chunk of (at most) 2,000 trials with
    the number of trials that chunk finished, e.g. ``Progress.update`` of
    :mod:`sarsalab.experiments.progress` (without it the run is one compiled call).
    """
    if not isinstance(world, RobotWorld):
        raise ConfigError("world must be a RobotWorld")
    if not isinstance(params, MLPParams):
        raise ConfigError("params must be an MLPParams")
    n_trials = check_int("n_trials", n_trials, 1)
    seed = check_seed(seed)
    lay = params.layout(world.n_actions)
    if weights is None:
        w = init_weights(lay, _rng.make_stream(seed, INIT), params.init_scale)
    else:
        w = lay.check_weights(weights).copy()
    n_w = lay.n_weights
    max_steps = world.max_steps
    replay = params.method == "replay"
    rows = max_steps if replay else 1
    stored = Replay(np.zeros((rows, lay.n_in)), np.zeros(rows, dtype=np.int64),
                    np.zeros(rows, dtype=np.bool_))  # fmt: skip
    log = new_log(n_trials)
    args = (world.arrays(), new_body(), training_streams(seed), hyper_of(params, max_steps),
            Net(w, np.zeros(n_w)), new_pass(lay, n_w), new_pass(lay, n_w), stored, log)  # fmt: skip
    kernel = _train_kernel(lay, replay)
    t0 = time.perf_counter()
    status, n = run_in_chunks(lambda first, stop, total: kernel(*args, first, stop, total),
                              n_trials, progress)  # fmt: skip
    seconds = time.perf_counter() - t0
    return RobotTrainResult(
        payoff=log.payoff[:n],
        steps=log.steps[:n],
        outcome=log.outcome[:n],
        updates=log.updates[:n],
        weights=w,
        rooms=log.rooms[:n],
        status=STATUS_NAMES[status],
        params=params.to_dict(),
        world=world.to_dict(),
        layout=lay.to_dict(),
        seconds=seconds,
    )


# --------------------------------------------------------------------------------------------
# evaluation and trajectories


@njit(cache=True, error_model="numpy", _nrt=False)
def _choose(world, body, policy, scratch, rng):
    """The controller's action at ``body``'s pose (no learning)."""
    w, n_in, n_hid, n_out, multi, temp = policy
    observe(world, body, scratch.x)
    forward(w, scratch.x, n_in, n_hid, n_out, multi, scratch.hid, scratch.q)
    return select(temp, scratch.q, rng, scratch.p, n_out)


@overload(core.controller_step, jit_options={"error_model": "numpy"})
def _controller_step(world, body, target, streams, policy, scratch, catcher):
    """:func:`sarsalab.learners.robot_core.controller_step` for a :class:`Policy`: the
    action of six (fixed actions), then the target's with the same draws' stream, the move,
    the target's move."""
    if not (isinstance(policy, types.BaseNamedTuple) and policy.instance_class is Policy):
        return None

    def step(world, body, target, streams, policy, scratch, catcher):
        a = _choose(world, body, policy, scratch, streams.agent)
        b = _choose(target.world, target.body, policy, scratch, streams.agent) if catcher else 0
        out = move(world, body, a, streams.events)
        if out == RUNNING and catcher:
            out = target_step(world, body, target, b, 0.0, 0.0, streams.events)
        return out

    return step


def _eval_setup(world, weights, params, temperature, max_steps) -> tuple[Policy, Pass]:
    if not isinstance(world, RobotWorld):
        raise ConfigError("world must be a RobotWorld")
    if not isinstance(params, MLPParams):
        raise ConfigError("params must be an MLPParams")
    lay = params.layout(world.n_actions)
    w = lay.check_weights(weights)
    check_range("temperature", temperature, 0.0, None)
    check_int("max_steps", max_steps, 1, 10_000_000)
    policy = Policy(w, int(lay.n_in), int(lay.n_hid), int(lay.n_out), bool(lay.multi),
                    float(temperature))  # fmt: skip
    return policy, new_pass(lay, 1)


def evaluate_robot(
    world: RobotWorld,
    weights: np.ndarray,
    params: MLPParams,
    *,
    n_rooms: int = 1000,
    max_steps: int = 200,
    temperature: float = 0.0,
    seed: int = 0,
    target_speed: float | None = None,
) -> dict:
    """Run a trained controller (no learning) on ``n_rooms`` new rooms (streams
    EVAL_ROOMS, EVAL_AGENT, EVAL_EVENTS of ``seed``: never a training run's rooms).

    ``temperature`` 0 is greedy (ties at random), else Boltzmann.  ``target_speed`` S
    makes it the catcher task (:mod:`sarsalab.learners.robot_core`; 'goal' then counts
    catches).  Returns :func:`~sarsalab.learners.robot_core.evaluation_summary`:
    ``payoff`` (mean final payoff), ``goal`` (and ``caught`` for the catcher), ``crash``,
    ``timeout`` (counts), ``mean_steps``, ``n_rooms`` and the per-room arrays
    ``payoffs``, ``lengths``, ``outcomes``.
    """
    policy, scratch = _eval_setup(world, weights, params, temperature, max_steps)
    return run_evaluation(world, policy, scratch, max_steps=max_steps, n_rooms=n_rooms,
                          seed=seed, target_speed=target_speed)  # fmt: skip


def trajectories(
    world: RobotWorld,
    weights: np.ndarray,
    params: MLPParams,
    *,
    seed: int = 0,
    room: tuple | None = None,
    starts: int = 1,
    max_steps: int = 200,
    temperature: float = 0.0,
    target_speed: float | None = None,
) -> dict:
    """Paths of a trained controller (no learning) from ``starts`` start poses in one room:
    :func:`sarsalab.learners.robot_core.drive_trajectories` (which says what it returns)
    with this controller's episodes.  ``room`` is the arrays ``(meta, segs, circs,
    bounds)``, e.g. from a RobotWorld's ``new_room()`` after ``generate_room``, or None
    for the first room of the EVAL_ROOMS stream of ``seed``."""
    policy, scratch = _eval_setup(world, weights, params, temperature, max_steps)
    return drive_trajectories(world, policy, scratch, seed=seed, room=room, starts=starts,
                              max_steps=max_steps, target_speed=target_speed)  # fmt: skip
