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
some 200 times the plain-NumPy twin :func:`sarsalab.reference_mlp.numpy_online_train`.

Catcher evaluation (section 4.4.4, ``target_speed`` S): a target robot, driven by the same
controller, heads for its own goal (the room's goal first, then a new one from the events
stream whenever it arrives); its forward move is ``S d``; a target's crash leaves it where
it was.  Each step the catcher's goal is the target's position; the catcher moves first
(reaching the target is a catch), then the target; a target that moves to within the goal
radius of the catcher is caught too.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np
from numba import njit

from sarsalab import _rng
from sarsalab.approx.mlp import (
    ARCHITECTURES,
    Layout,
    all_within,
    apply_gradient,
    forward,
    forward_one,
    gradient,
    init_weights,
    update,
)
from sarsalab.envs import robot as env
from sarsalab.envs.robot import (
    CRASH,
    FIXED,
    GOAL,
    M_GOAL_X,
    M_GOAL_Y,
    N_INPUTS,
    RUNNING,
    TIMEOUT,
    W_D,
    W_GOAL_R,
    W_KIND,
    RobotWorld,
    final_payoff,
    free_place,
    generate_room,
    move,
    new_goal,
    observe,
)
from sarsalab.policy import boltzmann, greedy
from sarsalab.rules import (
    MODIFIED,
    Q_LAMBDA,
    RULES,
    STANDARD,
    SUMMATION_Q_LAMBDA,
    rule_id,
    td_errors,
)
from sarsalab.validation import ConfigError, check_choice, check_int, check_range

OK, DIVERGED = 0, 1
METHODS = ("online", "replay")
#: the rules backward replay is defined for (section 3.3.3)
REPLAY_RULES = ("standard", "q-lambda", "modified")
_TWO_PI = 2.0 * math.pi
#: a weight beyond this saturates every unit it feeds for good (as the tabular guard)
_BLOWUP = 1e15


@dataclass(frozen=True)
class MLPParams:
    """Everything that defines a connectionist run besides the world, trials and seed.

    Defaults are the thesis's best controller (section 4.4: on-line Modified Q,
    eta = 2.0, lambda = 0.25) and set-up (section 4.3).
    """

    rule: str = "modified"
    method: str = "online"
    eta: float = 2.0
    lam: float = 0.25
    gamma: float = 0.99
    hidden: int = 3
    architecture: str = "separate"
    init_scale: float = 0.1
    t_start: float = 0.05
    t_end: float = 0.01
    t_trials: int = 20000
    corrected: bool = False

    def __post_init__(self) -> None:
        check_choice("rule", self.rule, RULES)
        check_choice("method", self.method, METHODS)
        if self.method == "replay" and self.rule not in REPLAY_RULES:
            raise ConfigError(
                f"rule {self.rule!r} has no backward replay; method 'replay' takes the rules: "
                + ", ".join(REPLAY_RULES)
            )
        check_range("eta (the learning rate)", self.eta, 0.0, None, lo_open=True)
        check_range("lam (lambda)", self.lam, 0.0, 1.0)
        check_range("gamma", self.gamma, 0.0, 1.0)
        check_int("hidden", self.hidden, 1, 1000)
        check_choice("architecture", self.architecture, ARCHITECTURES)
        check_range("init_scale", self.init_scale, 0.0, None)
        check_range("t_start (initial temperature)", self.t_start, 0.0, None)
        check_range("t_end (final temperature)", self.t_end, 0.0, None)
        check_int("t_trials", self.t_trials, 0)
        if not isinstance(self.corrected, (bool, np.bool_)):
            raise ConfigError(f"corrected must be true or false, got {self.corrected!r}")
        object.__setattr__(self, "corrected", bool(self.corrected))
        if self.corrected and self.method != "online":
            raise ConfigError("corrected applies to method 'online' only (replay reads afresh)")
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
# shared compiled pieces


@njit(cache=True, inline="always", error_model="numpy")
def _temperature(trial, t_start, t_end, t_trials):
    """T of trial ``trial`` (0-based): linear from t_start to t_end over t_trials trials."""
    if trial >= t_trials:
        return t_end
    return t_start + (t_end - t_start) * (trial / t_trials)


@njit(cache=True, inline="always", error_model="numpy")
def _select(temp, q, rng, p, n):
    """Boltzmann at ``temp > 0`` (P ∝ exp(+Q/T)), else greedy with ties at random."""
    if temp > 0.0:
        return boltzmann(q, temp, rng, p, n)
    return greedy(q, rng, p, n)


@njit(cache=True, inline="always", error_model="numpy")
def _online_update(
    n_in, n_hid, n_out, multi, rule, lam, gamma, eta, corrected, w, e, g_t, g_n, x_n, hid_n,
    q_t, p_t, a, q_n, p_n, a2, r, finished, live,
):  # fmt: skip
    """One application of the update rule for ``x_t, a_t -> r_t -> x_{t+1}, a_{t+1}``
    (the module docstring's loop body from the TD error on).  ``q_n, p_n, hid_n`` hold
    ``x_{t+1}``'s forward pass and the probabilities ``a2`` was drawn from.  Returns
    ``(delta_new, ok, live)``; ``ok`` is False (and nothing is changed) if an error is not
    finite; ``live`` is the mask of networks with non-zero traces (:func:`update`).
    """
    next_sel = 0.0
    next_max = 0.0
    next_exp = 0.0
    next_p = 0.0
    if not finished:
        next_sel = q_n[a2]
        next_p = p_n[a2]
        next_max = q_n[0]
        for i in range(1, n_out):
            if q_n[i] > next_max:
                next_max = q_n[i]
        for i in range(n_out):
            next_exp += p_n[i] * q_n[i]
        if not corrected:  # grad Q_{t+1} at the weights it was read with
            gradient(w, x_n, n_in, n_hid, n_out, multi, hid_n, q_n, a2, eta, g_n)
    q_sel = q_t[a]
    q_max = q_t[0]
    q_exp = 0.0
    if rule == Q_LAMBDA:
        for i in range(1, n_out):
            if q_t[i] > q_max:
                q_max = q_t[i]
    elif rule == SUMMATION_Q_LAMBDA:
        for i in range(n_out):
            q_exp += p_t[i] * q_t[i]
    d_new, d_old, decay = td_errors(
        rule, r, gamma, finished, q_sel, q_max, q_exp, next_sel, next_max, next_exp, next_p
    )
    if not (math.isfinite(d_new) and math.isfinite(d_old)):
        return d_new, False, live
    factor = 0.0 if finished else decay * lam
    live = update(w, e, g_t, a, n_in, n_hid, n_out, multi, d_new, d_old, factor, live)
    if corrected and not finished:  # fig. 3.2 step 5b
        if rule == Q_LAMBDA or rule == SUMMATION_Q_LAMBDA:
            forward(w, x_n, n_in, n_hid, n_out, multi, hid_n, q_n)
        else:
            forward_one(w, x_n, n_in, n_hid, n_out, multi, hid_n, q_n, a2)
        gradient(w, x_n, n_in, n_hid, n_out, multi, hid_n, q_n, a2, eta, g_n)
    return d_new, True, live


@njit(cache=True, inline="always", error_model="numpy")
def _replay_trial(
    n_in, n_hid, n_out, multi, rule, lam, gamma, eta, w, X, A, G, n, r_final, hid, q, g
):
    """Backward replay of a stored trial of ``n`` actions (eqs. 3.15-3.16, module
    docstring); ``X[t]``, ``A[t]``, ``G[t]`` the inputs, action and greedy flag at ``t``.
    Returns False if an error stops being finite."""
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
            q_dash = 0.0 + gamma * ((1.0 - lam_t) * boot + lam_t * q_dash)
        a = A[t]
        forward_one(w, X[t], n_in, n_hid, n_out, multi, hid, q, a)
        gradient(w, X[t], n_in, n_hid, n_out, multi, hid, q, a, eta, g)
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
    scratch comes in as arguments.
    """

    @njit(cache=True, error_model="numpy", _nrt=False)
    def _train(
        wp, meta, segs, circs, bounds, pose, raw, rooms, agent, events, rule, lam, gamma, eta,
        corrected, t_start, t_end, t_trials, trial0, trial1, max_steps, w, e, g_t, g_n, x_t,
        x_n, hid_t, hid_n, q_t, q_n, p_t, p_n, X, A, G, payoff_out, steps_out, outcome_out,
        updates_out, rooms_out, updates,
    ):  # fmt: skip
        """Trials ``trial0 .. trial1 - 1`` of a run; returns ``(status, trials_done, updates)``
        (trials_done counts the trial a divergence happened in, whose record is partial)."""
        n_in = N_IN  # compile-time constants: the loops over inputs, units and actions unroll
        n_hid = N_HID
        n_out = N_OUT
        multi = MULTI
        replay = REPLAY
        n_w = w.shape[0]
        for trial in range(trial0, trial1):
            temp = _temperature(trial, t_start, t_end, t_trials)
            generate_room(wp, rooms, meta, segs, circs, bounds, pose)
            rooms_out[trial, 0] = meta[M_GOAL_X]
            rooms_out[trial, 1] = meta[M_GOAL_Y]
            rooms_out[trial, 2] = pose[0]
            rooms_out[trial, 3] = pose[1]
            rooms_out[trial, 4] = pose[2]
            steps = max_steps
            outcome = TIMEOUT
            r = 0.0
            ok = True
            if replay:
                for t in range(max_steps):
                    x = X[t]
                    observe(wp, meta, segs, circs, pose, raw, x)
                    forward(w, x, n_in, n_hid, n_out, multi, hid_t, q_t)
                    a = _select(temp, q_t, agent, p_t, n_out)
                    A[t] = a
                    top = q_t[0]
                    for i in range(1, n_out):
                        if q_t[i] > top:
                            top = q_t[i]
                    G[t] = q_t[a] >= top
                    out = move(wp, meta, segs, circs, bounds, pose, a, events)
                    if out != RUNNING:
                        outcome = out
                        steps = t + 1
                        break
                r = final_payoff(wp, meta, pose, outcome)
                ok = _replay_trial(n_in, n_hid, n_out, multi, rule, lam, gamma, eta, w, X, A, G,
                                   steps, r, hid_t, q_t, g_t)  # fmt: skip
                updates += steps
            else:
                for j in range(n_w):
                    e[j] = 0.0
                live = 0
                observe(wp, meta, segs, circs, pose, raw, x_t)
                forward(w, x_t, n_in, n_hid, n_out, multi, hid_t, q_t)
                a = _select(temp, q_t, agent, p_t, n_out)
                gradient(w, x_t, n_in, n_hid, n_out, multi, hid_t, q_t, a, eta, g_t)
                for t in range(max_steps):
                    out = move(wp, meta, segs, circs, bounds, pose, a, events)
                    finished = out != RUNNING or t + 1 == max_steps
                    a2 = 0
                    if finished:
                        if out != RUNNING:
                            outcome = out
                        steps = t + 1
                        r = final_payoff(wp, meta, pose, outcome)
                    else:
                        observe(wp, meta, segs, circs, pose, raw, x_n)
                        forward(w, x_n, n_in, n_hid, n_out, multi, hid_n, q_n)
                        a2 = _select(temp, q_n, agent, p_n, n_out)
                    _d, ok, live = _online_update(
                        n_in, n_hid, n_out, multi, rule, lam, gamma, eta, corrected, w, e, g_t, g_n,
                        x_n, hid_n, q_t, p_t, a, q_n, p_n, a2, r, finished, live,
                    )  # fmt: skip
                    updates += 1
                    if finished or not ok:
                        steps = t + 1
                        break
                    x_t, x_n = x_n, x_t
                    hid_t, hid_n = hid_n, hid_t
                    q_t, q_n = q_n, q_t
                    p_t, p_n = p_n, p_t
                    g_t, g_n = g_n, g_t
                    a = a2
            payoff_out[trial] = r
            steps_out[trial] = steps
            outcome_out[trial] = outcome
            updates_out[trial] = updates
            if not ok or not all_within(w, _BLOWUP):
                return DIVERGED, trial + 1, updates
        return OK, trial1, updates

    return _train


# --------------------------------------------------------------------------------------------
# compiled kernels over given sequences (the tests compare them with reference_mlp)


@njit(cache=True, error_model="numpy")
def _online_sequence(
    n_in, n_hid, n_out, multi, rule, lam, gamma, eta, corrected, temp, w, X, A, R, TERM,
    W_out, D_out,
):  # fmt: skip
    """The on-line update code of :func:`_train` over a given sequence (rows: ``x_t``,
    ``a_t``, ``r_t``, trial ended); probabilities are the selector's at ``temp`` (its draw
    is ignored, the given action used).  ``W_out[t]`` the weights after row ``t``'s
    update, ``D_out[t]`` its ``delta_new``."""
    n_w = w.shape[0]
    e = np.zeros(n_w)
    g_t = np.zeros(n_w)
    g_n = np.zeros(n_w)
    hid_t = np.zeros(n_out * n_hid)
    hid_n = np.zeros(n_out * n_hid)
    q_t = np.zeros(n_out)
    q_n = np.zeros(n_out)
    p_t = np.zeros(n_out)
    p_n = np.zeros(n_out)
    dummy = np.array([1, 2], dtype=np.uint64)  # the selector's draw is not used
    start = True
    live = 0
    for t in range(A.shape[0]):
        if start:
            e[:] = 0.0
            live = 0
            forward(w, X[t], n_in, n_hid, n_out, multi, hid_t, q_t)
            _select(temp, q_t, dummy, p_t, n_out)
            gradient(w, X[t], n_in, n_hid, n_out, multi, hid_t, q_t, A[t], eta, g_t)
            start = False
        finished = TERM[t]
        a2 = 0
        x_n = X[t]
        if not finished:
            x_n = X[t + 1]
            forward(w, x_n, n_in, n_hid, n_out, multi, hid_n, q_n)
            _select(temp, q_n, dummy, p_n, n_out)
            a2 = A[t + 1]
        d, ok, live = _online_update(
            n_in, n_hid, n_out, multi, rule, lam, gamma, eta, corrected, w, e, g_t, g_n, x_n,
            hid_n, q_t, p_t, A[t], q_n, p_n, a2, R[t], finished, live,
        )  # fmt: skip
        W_out[t] = w
        D_out[t] = d
        if finished:
            start = True
        else:
            hid_t, hid_n = hid_n, hid_t
            q_t, q_n = q_n, q_t
            p_t, p_n = p_n, p_t
            g_t, g_n = g_n, g_t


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
    """Run the compiled on-line update over a sequence (see :mod:`sarsalab.reference_mlp`
    for the format); returns ``(W, D)``: weights after each row's update and its TD error
    (``delta_new``).  ``params`` gives the rule, eta, lambda, gamma and corrected."""
    X, A, R, TERM = _check_sequence(layout, X, A, R, TERM)
    w = layout.check_weights(w0).copy()
    W = np.empty((len(A), len(w)))
    D = np.empty(len(A))
    _online_sequence(*layout.args, rule_id(params.rule), params.lam, params.gamma, params.eta,
                     params.corrected, float(temperature), w, X, A, R, TERM, W, D)  # fmt: skip
    return W, D


@njit(cache=True, error_model="numpy")
def _replay_sequence(n_in, n_hid, n_out, multi, rule, lam, gamma, eta, w, X, A, G, r_final):
    hid = np.zeros(n_out * n_hid)
    q = np.zeros(n_out)
    g = np.zeros(w.shape[0])
    return _replay_trial(n_in, n_hid, n_out, multi, rule, lam, gamma, eta, w, X, A, G,
                         A.shape[0], r_final, hid, q, g)  # fmt: skip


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
    X = np.ascontiguousarray(X, dtype=np.float64)
    A = np.ascontiguousarray(A, dtype=np.int64)
    G = np.ascontiguousarray(greedy_flags, dtype=np.bool_)
    _replay_sequence(*layout.args, rule_id(params.rule), params.lam, params.gamma, params.eta,
                     w, X, A, G, float(final_payoff_))  # fmt: skip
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


def _seed(seed: int) -> int:
    return check_int("seed", seed, 0, 2**63 - 1)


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
    seed = _seed(seed)
    n_out = world.n_actions
    lay = params.layout(n_out)
    if weights is None:
        w = init_weights(lay, _rng.make_stream(seed, env.INIT), params.init_scale)
    else:
        w = lay.check_weights(weights).copy()
    n_w = lay.n_weights
    max_steps = world.max_steps
    wp = world.params_array()
    meta, segs, circs, bounds = world.new_room()
    rooms = _rng.make_stream(seed, env.ROOMS)
    agent = _rng.make_stream(seed, env.AGENT)
    events = _rng.make_stream(seed, env.EVENTS)
    replay = params.method == "replay"
    X = np.zeros((max_steps if replay else 1, lay.n_in))
    A = np.zeros(max_steps if replay else 1, dtype=np.int64)
    G = np.zeros(max_steps if replay else 1, dtype=np.bool_)
    scratch = (
        np.zeros(n_w), np.zeros(n_w), np.zeros(n_w),  # e, g_t, g_n
        np.zeros(lay.n_in), np.zeros(lay.n_in),  # x_t, x_n
        np.zeros(n_out * lay.n_hid), np.zeros(n_out * lay.n_hid),  # hid_t, hid_n
        np.zeros(n_out), np.zeros(n_out), np.zeros(n_out), np.zeros(n_out),  # q_t q_n p_t p_n
    )  # fmt: skip
    payoff = np.zeros(n_trials)
    steps = np.zeros(n_trials, dtype=np.int32)
    outcome = np.zeros(n_trials, dtype=np.uint8)
    updates = np.zeros(n_trials, dtype=np.int64)
    room_log = np.zeros((n_trials, 5))
    pose = np.zeros(3)
    raw = np.zeros(env.N_RAW)
    chunk = n_trials if progress is None else 2000
    status, done, total = OK, 0, 0
    kernel = _train_kernel(lay, replay)

    def run(first: int, stop: int, total: int):
        return kernel(
            wp, meta, segs, circs, bounds, pose, raw, rooms, agent, events,
            rule_id(params.rule), params.lam, params.gamma, params.eta,
            params.corrected, params.t_start, params.t_end, params.t_trials, first, stop,
            max_steps, w, *scratch, X, A, G, payoff, steps, outcome, updates, room_log, total,
        )  # fmt: skip

    run(0, 0, 0)  # no trials: compiles or loads the kernel, so `seconds` is the run alone
    t0 = time.perf_counter()
    while done < n_trials and status == OK:
        before = done
        status, done, total = run(done, min(n_trials, done + chunk), total)
        if progress is not None:
            progress(done - before)
    seconds = time.perf_counter() - t0
    n = done
    return RobotTrainResult(
        payoff=payoff[:n],
        steps=steps[:n],
        outcome=outcome[:n],
        updates=updates[:n],
        weights=w,
        rooms=room_log[:n],
        status="ok" if status == OK else "diverged",
        params=params.to_dict(),
        world=world.to_dict(),
        layout=lay.to_dict(),
        seconds=seconds,
    )


# --------------------------------------------------------------------------------------------
# evaluation and trajectories


@njit(cache=True, inline="always", error_model="numpy")
def _episode(
    wp, meta, segs, circs, bounds, pose, raw, x, hid, q, p, n_in, n_hid, n_out, multi, w,
    temp, max_steps, agent, events, catcher, wp_t, meta_t, pose_t, record, path, path_t, goals,
):  # fmt: skip
    """One trial without learning from ``pose``; returns ``(outcome, steps)``.  With
    ``catcher`` the goal is the target robot's position (module docstring).  With
    ``record`` the poses (and the target's, and the target's goal) go to
    ``path[0 .. steps]`` (``path_t``, ``goals``)."""
    gr = wp[W_GOAL_R]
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
        forward(w, x, n_in, n_hid, n_out, multi, hid, q)
        a = _select(temp, q, agent, p, n_out)
        b = 0
        if catcher:
            observe(wp_t, meta_t, segs, circs, pose_t, raw, x)
            forward(w, x, n_in, n_hid, n_out, multi, hid, q)
            b = _select(temp, q, agent, p, n_out)
        out = move(wp, meta, segs, circs, bounds, pose, a, events)
        if out == RUNNING and catcher:
            sx = pose_t[0]
            sy = pose_t[1]
            ot = move(wp_t, meta_t, segs, circs, bounds, pose_t, b, events)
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
                out = GOAL
        if out != RUNNING:
            if record:
                for i in range(3):
                    path[t + 1, i] = pose[i]
                    path_t[t + 1, i] = pose_t[i]
                goals[t + 1, 0] = meta_t[M_GOAL_X]
                goals[t + 1, 1] = meta_t[M_GOAL_Y]
            return out, t + 1
    if record:
        for i in range(3):
            path[max_steps, i] = pose[i]
            path_t[max_steps, i] = pose_t[i]
        goals[max_steps, 0] = meta_t[M_GOAL_X]
        goals[max_steps, 1] = meta_t[M_GOAL_Y]
    return TIMEOUT, max_steps


@njit(cache=True, inline="always", error_model="numpy")
def _place_target(wp, rng, meta, meta_t, bounds, pose_t):
    """The catcher's target: a copy of the room whose goal is the room's, at a free place
    with a uniform heading (drawn from the rooms stream)."""
    for i in range(meta.shape[0]):
        meta_t[i] = meta[i]
    free_place(wp, rng, meta_t, bounds, pose_t)
    pose_t[2] = _TWO_PI * _rng.uniform(rng)


@njit(cache=True, error_model="numpy")
def _evaluate(
    wp, meta, segs, circs, bounds, pose, raw, x, hid, q, p, n_in, n_hid, n_out, multi, w,
    temp, max_steps, n_rooms, rooms, agent, events, catcher, wp_t, meta_t, pose_t,
    payoff_out, steps_out, outcome_out,
):  # fmt: skip
    path = np.zeros((1, 3))
    for k in range(n_rooms):
        generate_room(wp, rooms, meta, segs, circs, bounds, pose)
        if catcher:
            _place_target(wp, rooms, meta, meta_t, bounds, pose_t)
        out, steps = _episode(
            wp, meta, segs, circs, bounds, pose, raw, x, hid, q, p, n_in, n_hid, n_out, multi,
            w, temp, max_steps, agent, events, catcher, wp_t, meta_t, pose_t, False, path, path,
            path,
        )  # fmt: skip
        payoff_out[k] = final_payoff(wp, meta, pose, out)
        steps_out[k] = steps
        outcome_out[k] = out


@njit(cache=True, error_model="numpy")
def _record(
    wp, meta, segs, circs, bounds, pose, raw, x, hid, q, p, n_in, n_hid, n_out, multi, w,
    temp, max_steps, agent, events, catcher, wp_t, meta_t, pose_t, path, path_t, goals,
):  # fmt: skip
    return _episode(
        wp, meta, segs, circs, bounds, pose, raw, x, hid, q, p, n_in, n_hid, n_out, multi, w,
        temp, max_steps, agent, events, catcher, wp_t, meta_t, pose_t, True, path, path_t,
        goals,
    )  # fmt: skip


@njit(cache=True, error_model="numpy")
def _start_pose(wp, rng, meta, segs, circs, bounds, pose, place_target, meta_t, pose_t):
    """A further start in the same room: a fixed room's start rule (generate_room draws
    only the start there), else a free place with a uniform heading."""
    if wp[W_KIND] == FIXED:
        generate_room(wp, rng, meta, segs, circs, bounds, pose)
    else:
        free_place(wp, rng, meta, bounds, pose)
        pose[2] = _TWO_PI * _rng.uniform(rng)
    if place_target:
        _place_target(wp, rng, meta, meta_t, bounds, pose_t)


@njit(cache=True, error_model="numpy")
def _first_room(wp, rng, meta, segs, circs, bounds, pose, place_target, meta_t, pose_t):
    generate_room(wp, rng, meta, segs, circs, bounds, pose)
    if place_target:
        _place_target(wp, rng, meta, meta_t, bounds, pose_t)


def _target_arrays(world: RobotWorld, wp: np.ndarray, target_speed):
    wp_t = wp.copy()
    if target_speed is not None:
        check_range("target_speed", target_speed, 0.0, 10.0)
        wp_t[W_D] = wp[W_D] * float(target_speed)
    return wp_t, np.zeros(env.META_LEN), np.zeros(3)


def _eval_setup(world, weights, params, temperature, max_steps):
    if not isinstance(world, RobotWorld):
        raise ConfigError("world must be a RobotWorld")
    if not isinstance(params, MLPParams):
        raise ConfigError("params must be an MLPParams")
    lay = params.layout(world.n_actions)
    w = lay.check_weights(weights)
    check_range("temperature", temperature, 0.0, None)
    check_int("max_steps", max_steps, 1, 10_000_000)
    n_out = lay.n_out
    scratch = (
        np.zeros(env.N_RAW), np.zeros(lay.n_in), np.zeros(n_out * lay.n_hid), np.zeros(n_out),
        np.zeros(n_out),
    )  # fmt: skip
    return lay, w, scratch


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
    makes it the catcher task (module docstring; 'goal' then counts catches).  Returns
    ``payoff`` (mean final payoff), ``goal`` (and ``caught`` for the catcher), ``crash``,
    ``timeout`` (counts), ``mean_steps`` (mean trial length; also as ``steps``),
    ``n_rooms`` and the per-room
    arrays ``payoffs``, ``lengths``, ``outcomes``.
    """
    lay, w, (raw, x, hid, q, p) = _eval_setup(world, weights, params, temperature, max_steps)
    n_rooms = check_int("n_rooms", n_rooms, 1)
    seed = _seed(seed)
    wp = world.params_array()
    meta, segs, circs, bounds = world.new_room()
    wp_t, meta_t, pose_t = _target_arrays(world, wp, target_speed)
    payoff = np.zeros(n_rooms)
    steps = np.zeros(n_rooms, dtype=np.int32)
    outcome = np.zeros(n_rooms, dtype=np.uint8)
    _evaluate(
        wp, meta, segs, circs, bounds, np.zeros(3), raw, x, hid, q, p, *lay.args, w,
        float(temperature), int(max_steps), n_rooms, _rng.make_stream(seed, env.EVAL_ROOMS),
        _rng.make_stream(seed, env.EVAL_AGENT), _rng.make_stream(seed, env.EVAL_EVENTS),
        target_speed is not None, wp_t, meta_t, pose_t, payoff, steps, outcome,
    )  # fmt: skip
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


def _polygons(meta: np.ndarray, segs: np.ndarray) -> list[np.ndarray]:
    """The obstacle polygons as ``(k, 2)`` vertex arrays (edge groups of ``meta``)."""
    polys, first = [], 0
    for g in range(int(meta[env.M_NGROUPS])):
        end = int(meta[env.M_GROUPS + 4 * g + 3])
        polys.append(segs[first:end, :2].copy())
        first = end
    return polys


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
    """Paths of a trained controller (no learning) from ``starts`` start poses in one room.

    The room is ``room`` (the arrays ``(meta, segs, circs, bounds)``, e.g. from a
    RobotWorld's ``new_room()`` after ``generate_room``) or else the first room of the
    EVAL_ROOMS stream of ``seed`` (for kind 'file': the file's room).  The first start is
    the room's own start pose (a given room: drawn like the others), the others are drawn
    by the start rule; a room file's listed start poses are taken in their order instead.
    Returns ``paths`` (one ``(n, 3)``
    array of poses x, y, heading per start, start and end included), ``outcomes``,
    ``steps``, ``size``, ``goal``, ``segments``, ``polygons`` (vertex arrays) and
    ``circles`` of the room, ``room`` (its arrays) and, for the catcher, ``targets`` (the
    target's paths) and ``target_goals`` (per start, the ``(m, 2)`` goals the target
    headed for in turn; the room's goal is the first).
    """
    lay, w, (raw, x, hid, q, p) = _eval_setup(world, weights, params, temperature, max_steps)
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
    # a room file's own start poses are taken in their order (then again from the first),
    # so that `show --starts K` shows each of them, as figs. 4.11-4.12 do
    listed = int(meta[env.M_NSTARTS]) if wp[W_KIND] == FIXED else 0
    paths, targets, target_goals, outcomes, lengths = [], [], [], [], []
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
        out, n = _record(
            wp, meta, segs, circs, bounds, pose, raw, x, hid, q, p, *lay.args, w,
            float(temperature), int(max_steps), agent, events, catcher, wp_t, meta_t, pose_t,
            path, path_t, goal_t,
        )  # fmt: skip
        paths.append(path[: n + 1].copy())
        targets.append(path_t[: n + 1].copy())
        g = goal_t[: n + 1]
        keep = np.ones(len(g), dtype=bool)
        keep[1:] = (g[1:] != g[:-1]).any(axis=1)
        target_goals.append(g[keep].copy())
        outcomes.append(env.OUTCOME_NAMES[out])
        lengths.append(int(n))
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
