"""Chapter 2's learners on a lookup table: any rule of :mod:`sarsalab.rules`, or RTDP.

The per-step loop (one compiled kernel per run, no Python and no allocation per step)::

    x_0 = start;  select a_0 (Boltzmann at T_0);  eta_0 = alpha(x_0, a_0)
    for each step t:
        x_{t+1} = env(x_t, a_t)                              payoff r_t = -1
        if not finished: select a_{t+1} from Q(x_{t+1}, .)
        delta_new, delta_old, gamma_{t+1} = rule(...)
        Q(x_t, a_t) += delta_new * eta_t;   Q += delta_old * e_old     (buffer)
        e_old = gamma_{t+1} lambda (e_old + eta_t [x_t, a_t])

Choices the thesis leaves open, all named options here (defaults are NOTES.md's readings):

* ``alpha(x, a) = alpha0 tau / (tau + n(x, a))`` (eq. A.3), where ``n`` counts the
  *earlier* visits of the pair (0 on the first), over the whole run.
* The temperature follows eq. A.2 once per action selection, cumulative over trials.
* ``corrected=False``: the TD error uses the action values as they were when the action
  was selected (the on-line algorithm of figs. 3.3-3.4, without step 5b of fig. 3.2).
  ``corrected=True`` reads ``Q(x_t, .)`` afresh from the table at update time.  The two
  differ only when an entry is revisited while it is still in the trace.
* ``max_steps`` caps a trial: a guard against a policy that never finishes, set far above
  what the tracks need (one-step Q's first trial on the large track takes about 2.5
  million steps).  A capped trial is recorded with its length and counted in
  ``TrainResult.truncated``; reports show the count.
* A run whose TD error stops being finite, or exceeds 1e15, stops and is reported as
  ``status="diverged"`` with the trials completed so far.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit

from sarsalab import _rng, criteria
from sarsalab._prefetch import prefetch
from sarsalab.approx.table import apply_traces, buffer_capacity, new_buffer, update_and_decay
from sarsalab.envs.racetrack import (
    FINISHED,
    NO_ACCEL,
    Track,
    load_track,
    reset_kernel,
    step_kernel,
)
from sarsalab.params import check_fields, param
from sarsalab.policy import GREEDY, POLICIES, TABULAR_POLICIES, next_temperature, select
from sarsalab.rules import RULES, row_errors, rule_id
from sarsalab.solvers import q_from_v
from sarsalab.validation import ConfigError, check_int

OK, DIVERGED = 0, 1
#: the race track's 9 accelerations, as a compile-time constant so that every loop over the
#: actions in the step (copies, maxima, Boltzmann weights) unrolls: 10 % faster per step
N_ACTIONS = 9
_BLOWUP = 1e15


@dataclass(frozen=True)
class TableParams:
    """Everything that defines a tabular run besides the track, trial count and seed.

    Defaults are the thesis's (appendix A.1, section 2.3.1); each field's default, help,
    range and message label are its :func:`sarsalab.params.param`, which ``sarsalab train
    [racetrack]`` reads for its options.  The temperature falls from ``t_max`` by the
    factor ``beta`` at each action selection, never below ``t_min`` (eq. A.2).
    """

    rule: str = param("modified", "update rule, or RTDP with the full model",
                      choices=(*RULES, "rtdp"))  # fmt: skip
    lam: float = param(0.75, "lambda", lo=0.0, hi=1.0, label="lam (lambda)",
                       aliases=("--lambda",))  # fmt: skip
    gamma: float = param(1.0, "discount", lo=0.0, hi=1.0)
    alpha0: float = param(0.5, "learning rate: alpha0 of eq. A.3", lo=0.0, lo_open=True,
                          label="alpha0 (eta, the initial learning rate)",
                          aliases=("--eta",))  # fmt: skip
    tau: float = param(300.0, "tau of eq. A.3 (the learning rate halves after tau visits)",
                       lo=0.0, lo_open=True)  # fmt: skip
    t_max: float = param(75.0, "initial Boltzmann temperature T_max (eq. A.2)", lo=0.0,
                         lo_open=True, label="t_max (T_max)")  # fmt: skip
    t_min: float = param(0.5, "final Boltzmann temperature T_min (eq. A.2)", lo=0.0,
                         lo_open=True, label="t_min (T_min)")  # fmt: skip
    beta: float = param(0.992, "temperature factor per action selection (eq. A.2)", lo=0.0,
                        hi=1.0)  # fmt: skip
    threshold: float = param(0.1, "eligibility-buffer threshold", lo=0.0, hi=1.0,
                             hi_open=True, label="threshold (eligibility buffer)")  # fmt: skip
    policy: str = param("boltzmann", "action selection", choices=TABULAR_POLICIES,
                        plural="policies")  # fmt: skip
    corrected: bool = param(False, "corrected outputs (fig. 3.2 step 5b): read Q afresh "
                            "after each update")  # fmt: skip
    max_steps: int = param(100_000_000, "the most steps of one trial (a guard)", lo=1)
    buffer_capacity: int | None = None

    def __post_init__(self) -> None:
        check_fields(self)
        if self.t_min > self.t_max:
            raise ConfigError(f"t_min = {self.t_min} must not exceed t_max = {self.t_max}")
        if self.buffer_capacity is not None:
            check_int("buffer_capacity", self.buffer_capacity, 1, 1 << 30)
        if self.rule == "one-step" and self.lam != 0.0:
            # one-step Q has no traces: record lambda as 0 so equal runs hash equally
            object.__setattr__(self, "lam", 0.0)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class TrainResult:
    """What one run returns.

    ``steps[i]`` is the length of training trial ``i``; ``q`` the final table
    (``n_states x 9``, indexed by :meth:`Track.state_index` and action number; for RTDP
    the one-step look-ahead values of the learnt V), ``v`` RTDP's value table (else None).
    """

    steps: np.ndarray
    q: np.ndarray
    status: str = "ok"
    truncated: int = 0
    v: np.ndarray | None = None
    visits: np.ndarray | None = None
    params: dict = field(default_factory=dict)

    @property
    def trials_done(self) -> int:
        return int(len(self.steps))


# --------------------------------------------------------------------------------------------
# records


class TableHyper(NamedTuple):
    """A run's constants (:class:`TableParams`): ``rule`` (id), ``lam``, ``gamma``, the
    learning rate ``alpha0 tau / (tau + n)``, the temperature ``t_max`` -> ``t_min`` by
    ``beta`` per selection, the buffer ``threshold``, the ``policy`` (id), ``corrected``,
    ``n_trials`` and ``max_steps``."""

    rule: int
    lam: float
    gamma: float
    alpha0: float
    tau: float
    t_max: float
    t_min: float
    beta: float
    threshold: float
    policy: int
    corrected: bool
    n_trials: int
    max_steps: int


class Table(NamedTuple):
    """The action values ``q`` (states x 9) with flat views ``qf`` of them and ``vf`` of
    the visit counts (reshaping inside the loop would make new array objects)."""

    q: np.ndarray
    qf: np.ndarray
    vf: np.ndarray


class Rows(NamedTuple):
    """Scratch rows (9 each): the action values and probabilities at ``x_t`` and
    ``x_{t+1}``."""

    q_t: np.ndarray
    p_t: np.ndarray
    q_n: np.ndarray
    p_n: np.ndarray


class GreedyOut(NamedTuple):
    """A greedy evaluation's outputs: each trial's ``steps`` and ``last`` state (-1 if it
    finished), and the recorded trial's states ``path`` and accelerations ``moves``."""

    steps: np.ndarray
    path: np.ndarray
    moves: np.ndarray
    last: np.ndarray


def _hyper(p: TableParams, n_trials: int) -> TableHyper:
    return TableHyper(
        rule_id(p.rule), float(p.lam), float(p.gamma), float(p.alpha0), float(p.tau),
        float(p.t_max), float(p.t_min), float(p.beta), float(p.threshold), POLICIES[p.policy],
        bool(p.corrected), int(n_trials), int(p.max_steps),
    )  # fmt: skip


# --------------------------------------------------------------------------------------------
# the compiled loop


# _nrt=False: the loop allocates nothing, so it needs no reference counting; with it, every
# inlined helper that takes an array cost a pair of atomic increments and decrements per
# step, about a quarter of the step's time.  Hence everything the loop uses comes in as an
# argument, grouped in records, including the flat views qf, vf (Table) and the table's
# (TrackArrays.flat) (reshaping inside would make new array objects) and the scratch Rows.
@njit(cache=True, error_model="numpy", _nrt=False)
def _train_td(track, hyper, world, agent, table, buffer, rows, steps_out):
    """Trials of a TD run (module docstring); returns ``(status, trials done, truncated)``."""
    n_a = N_ACTIONS  # a compile-time constant: the 9-action loops unroll
    tab, tf, _starts, _slip = track
    (rule, lam, gamma, alpha0, tau, t_max, t_min, beta, threshold, policy, corrected, n_trials,
     max_steps) = hyper  # fmt: skip
    q, qf, vf = table
    idx, eta, dec = buffer
    q_t, p_t, q_n, p_n = rows
    temp = t_max
    truncated = 0
    for trial in range(n_trials):
        tail = 0
        count = 0
        s = reset_kernel(track, world)
        for i in range(n_a):
            q_t[i] = q[s, i]
        a = select(policy, q_t, temp, agent, p_t, n_a)
        temp = next_temperature(temp, t_min, beta)
        sa = s * n_a + a
        eta_t = alpha0 * tau / (tau + vf[sa])
        vf[sa] += 1
        steps = max_steps
        for t in range(max_steps):
            s2, outcome = step_kernel(track, s, a, world)
            finished = outcome == FINISHED
            a2 = 0
            if not finished:
                base = s2 * n_a
                prefetch(vf, base)  # visits[s2, .] and table[s2, .]: needed once a2 is chosen
                prefetch(vf, base + n_a - 1)
                prefetch(tf, base)
                prefetch(tf, base + n_a - 1)
                for i in range(n_a):
                    q_n[i] = q[s2, i]
                a2 = select(policy, q_n, temp, agent, p_n, n_a)
                # the action values of the two states the next step can reach (slip or not)
                for nxt in (tab[s2, a2], tab[s2, NO_ACCEL]):
                    if nxt >= 0:
                        prefetch(qf, nxt * n_a)
                        prefetch(qf, nxt * n_a + n_a - 1)
                temp = next_temperature(temp, t_min, beta)
            if corrected:
                for i in range(n_a):
                    q_t[i] = q[s, i]
            # the numbers the rule needs of x_t and x_{t+1} (rules take numbers, not arrays)
            d_new, d_old, decay = row_errors(
                rule, -1.0, gamma, finished, q_t, p_t, a, q_n, p_n, a2, n_a
            )
            if not (abs(d_new) < _BLOWUP and abs(d_old) < _BLOWUP):
                steps_out[trial] = t + 1
                return DIVERGED, trial, truncated
            qf[sa] += d_new * eta_t
            if finished:
                apply_traces(qf, idx, eta, dec, tail, count, d_old)
                steps = t + 1
                break
            tail, count = update_and_decay(
                qf, idx, eta, dec, tail, count, d_old, sa, eta_t, decay * lam, threshold
            )
            s = s2
            a = a2
            q_t, q_n = q_n, q_t
            p_t, p_n = p_n, p_t
            sa = s * n_a + a
            eta_t = alpha0 * tau / (tau + vf[sa])
            vf[sa] += 1
        if steps == max_steps:
            truncated += 1
        steps_out[trial] = steps
    return OK, n_trials, truncated


@njit(cache=True, error_model="numpy")
def _train_rtdp(track, gamma, n_trials, max_steps, world, agent, v, steps_out):
    """RTDP (eq. 2.38): back up the visited state with the full model, act greedily.

    The restart term needs the mean of V over the start states; it is kept as a running sum
    updated whenever a start state's value changes, so a backup costs 9 x 2 look-ups.
    """
    table, _flat, start_states, slip = track
    n_start = start_states.shape[0]
    n_states = v.shape[0]
    slot = np.full(n_states, -1, dtype=np.int64)
    for j in range(n_start):
        slot[start_states[j]] = j
    start_sum = 0.0
    for j in range(n_start):
        start_sum += v[start_states[j]]
    vals = np.empty(9)
    p = np.empty(9)
    truncated = 0
    for trial in range(n_trials):
        s = reset_kernel(track, world)
        steps = max_steps
        for t in range(max_steps):
            restart_v = start_sum / n_start
            for a in range(9):
                total = 0.0
                for k in range(2):
                    pr = (1.0 - slip) if k == 0 else slip
                    nxt = table[s, a if k == 0 else 4]
                    if nxt >= 0:
                        val = v[nxt]
                    elif nxt == -1:
                        val = 0.0
                    else:
                        val = restart_v
                    total += pr * (-1.0 + gamma * val)
                vals[a] = total
            best = vals[0]
            for a in range(1, 9):
                if vals[a] > best:
                    best = vals[a]
            if slot[s] >= 0:
                start_sum += best - v[s]
            v[s] = best
            # act greedily on the backed-up values, ties at random (the agent's stream)
            from_policy = select(GREEDY, vals, 1.0, agent, p, N_ACTIONS)
            s2, outcome = step_kernel(track, s, from_policy, world)
            if outcome == FINISHED:
                steps = t + 1
                break
            s = s2
        if steps == max_steps:
            truncated += 1
        steps_out[trial] = steps
    return OK, n_trials, truncated


# --------------------------------------------------------------------------------------------
# the Python API


def _seed(seed: int) -> int:
    return check_int("seed", seed, 0, 2**63 - 1)


def train(
    track: str | Track = "small",
    rule: str = "modified",
    *,
    n_trials: int = 200,
    seed: int = 0,
    q_init: float | np.ndarray = 0.0,
    **params,
) -> TrainResult:
    """Train one run of ``rule`` on ``track`` for ``n_trials`` trials.

    ``params`` are the fields of :class:`TableParams` (``lam``, ``alpha0``, ``tau``,
    ``threshold``, ``policy``, ...).  ``rule="rtdp"`` runs RTDP with the full model.  The
    world stream (starts, slips, restarts) and the agent stream (action choices) are both
    derived from ``seed``, separately: two rules run with the same seed see the same
    world stream draws for as long as their trajectories coincide.

    >>> res = train("small", "modified", lam=0.75, n_trials=50, seed=1)
    >>> res.steps.shape, res.q.shape
    ((50,), (9312, 9))
    """
    tr = load_track(track)
    p = TableParams(rule=rule, **params)
    n_trials = check_int("n_trials", n_trials, 1)
    seed = _seed(seed)
    world = _rng.make_stream(seed, _rng.WORLD)
    agent = _rng.make_stream(seed, _rng.AGENT)
    steps = np.zeros(n_trials, dtype=np.int64)
    if p.rule == "rtdp":
        v = np.zeros(tr.n_states)
        if not np.isscalar(q_init) or not np.isfinite(q_init):
            raise ConfigError("q_init for RTDP must be one finite number (the initial V)")
        v[:] = float(q_init)
        status, done, truncated = _train_rtdp(
            tr.arrays(), float(p.gamma), n_trials, int(p.max_steps), world, agent, v, steps
        )
        q = np.empty((tr.n_states, 9))
        q_from_v(tr.table, tr.start_states, tr.slip, v, q, p.gamma)
        return TrainResult(steps, q, "ok", int(truncated), v=v, params=p.to_dict())
    q = np.empty((tr.n_states, 9))
    if not np.isfinite(q_init).all():
        raise ConfigError("q_init must be finite (no NaN or infinity)")
    if np.isscalar(q_init):
        q[:] = float(q_init)
    else:
        q_init = np.asarray(q_init, dtype=np.float64)
        if q_init.shape != q.shape:
            raise ConfigError(f"q_init must have shape {q.shape}, got {q_init.shape}")
        q[:] = q_init
    visits = np.zeros((tr.n_states, 9), dtype=np.int32)
    status, done, truncated = _train_td(
        tr.arrays(), _hyper(p, n_trials), world, agent,
        Table(q, q.reshape(-1), visits.reshape(-1)),
        new_buffer(buffer_capacity(p.lam, p.threshold, p.buffer_capacity)),
        Rows(*(np.empty(9) for _ in range(4))), steps,
    )  # fmt: skip
    if status == DIVERGED:
        return TrainResult(
            steps[: done + 1], q, "diverged", int(truncated), visits=visits, params=p.to_dict()
        )
    return TrainResult(steps, q, "ok", int(truncated), visits=visits, params=p.to_dict())


# --------------------------------------------------------------------------------------------
# greedy evaluation


@njit(cache=True, error_model="numpy")
def _run_greedy(track, q, n_trials, max_steps, world, agent, out, record):
    """Greedy trials, ties among maximal actions broken uniformly at random from the
    ``agent`` stream; the states of trial ``record`` go to ``path_out`` (-1 marks the end)
    and the accelerations applied to them (after the slip) to ``moves_out``; each trial's
    last state goes to ``last_out`` (-1 if it finished).  Returns the number of trials that
    hit ``max_steps``.  ``out`` a :class:`GreedyOut`."""
    steps_out, path_out, moves_out, last_out = out
    slip = track.slip
    n_a = q.shape[1]
    q_t = np.empty(n_a)
    p_t = np.empty(n_a)
    peek = np.empty(2, dtype=np.uint64)
    capped = 0
    for trial in range(n_trials):
        s = reset_kernel(track, world)
        steps = max_steps
        for t in range(max_steps):
            for i in range(n_a):
                q_t[i] = q[s, i]
            a = select(GREEDY, q_t, 1.0, agent, p_t, N_ACTIONS)
            if trial == record and t < path_out.shape[0]:
                path_out[t] = s
                # the slip step_kernel is about to draw, read from a copy of the stream
                peek[0] = world[0]
                peek[1] = world[1]
                moves_out[t] = NO_ACCEL if _rng.uniform(peek) < slip else a
            s2, outcome = step_kernel(track, s, a, world)
            if outcome == FINISHED:
                steps = t + 1
                break
            s = s2
        last_out[trial] = s if steps == max_steps else -1
        if trial == record and steps < path_out.shape[0]:
            path_out[steps] = -1
        if steps == max_steps:
            capped += 1
        steps_out[trial] = steps
    return capped


#: how every greedy evaluation chooses among equal action values (printed by reports)
GREEDY_TIES = "ties broken uniformly at random"


@dataclass
class GreedyEvaluation:
    """Greedy-policy trials after training (slip on, random starts, no learning).

    The greedy action is one of maximal value; ties (e.g. among actions never tried in
    training, which keep their initial value) are broken uniformly at random from an
    evaluation-only stream (:data:`GREEDY_TIES`).
    """

    steps: np.ndarray  # (n_trials,) trial lengths; a capped trial counts max_steps
    capped: int  # trials stopped at max_steps
    path: np.ndarray  # (n, 4) rows (p_x, p_y, v_x, v_y): the states of a median-length trial
    #: (n,) the acceleration applied in each state of ``path`` (after the slip): with the
    #: track, it gives where each move ended, including the last one (the finish or a crash)
    moves: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    #: capped trials that ended at rest in a state whose only greedy action is "no
    #: acceleration": the car stays there for good (a slip also means no acceleration)
    stuck_at_rest: int = 0
    max_steps: int = 1_000

    @property
    def mean_steps(self) -> float:
        return criteria.mean(self.steps)

    @property
    def median_steps(self) -> float:
        return float(np.median(self.steps))

    @property
    def finished(self) -> int:
        """Trials that reached the finish line within ``max_steps``."""
        return int(len(self.steps) - self.capped)

    @property
    def finished_fraction(self) -> float:
        return self.finished / len(self.steps)

    @property
    def finished_mean_steps(self) -> float:
        """Mean length of the trials that finished (NaN if none did)."""
        done = self.steps[self.steps < self.max_steps] if self.capped else self.steps
        return float(done.mean()) if len(done) else float("nan")


def evaluate_greedy(
    track: str | Track,
    q: np.ndarray,
    *,
    n_trials: int = 100,
    seed: int = 0,
    max_steps: int = 1_000,
) -> GreedyEvaluation:
    """Run ``n_trials`` trials with the greedy policy of ``q`` (no learning, slip on) and
    record the path of a typical one: the trial of median length.

    The greedy action is one of maximal ``q``; ties are broken uniformly at random, from
    an agent stream of its own.  The world and agent streams are seeded from ``seed`` and
    evaluation-only stream ids, so the evaluation never reuses a training run's draws.  A
    greedy policy can loop forever (e.g. standing still at rest, where "no acceleration"
    keeps the car in the same state and a slip changes nothing), so trials stop at
    ``max_steps``; ``capped`` counts them and ``stuck_at_rest`` those of that kind.
    """
    tr = load_track(track)
    q = np.ascontiguousarray(q, dtype=np.float64)
    if q.shape != (tr.n_states, 9):
        raise ConfigError(f"q must have shape {(tr.n_states, 9)}, got {q.shape}")
    check_int("n_trials", n_trials, 1)
    check_int("max_steps", max_steps, 1)
    steps = np.zeros(n_trials, dtype=np.int64)
    path = np.full(min(max_steps, 100_000) + 1, -1, dtype=np.int64)
    moves = np.full(path.shape[0], -1, dtype=np.int64)
    last = np.full(n_trials, -1, dtype=np.int64)
    median_trial = -1
    for _ in range(2):  # pass 1 finds the median trial, pass 2 replays it to record its path
        world = _rng.make_stream(_seed(seed), 2)
        agent = _rng.make_stream(seed, 3)
        capped = _run_greedy(tr.arrays(), q, n_trials, max_steps, world, agent,
                             GreedyOut(steps, path, moves, last), median_trial)  # fmt: skip
        median_trial = int(np.argsort(steps, kind="stable")[n_trials // 2])
    end = int(np.argmax(path < 0)) if (path < 0).any() else len(path)
    states = path[:end]
    coords = tr.decode_all()[states] if len(states) else np.zeros((0, 4), dtype=np.int64)
    stuck = 0
    dec = tr.decode_all()
    for s in last[last >= 0]:
        row = q[s]
        at_rest = dec[s, 2] == 0 and dec[s, 3] == 0
        stuck += bool(at_rest and row[NO_ACCEL] > np.delete(row, NO_ACCEL).max())
    return GreedyEvaluation(
        steps, int(capped), coords, moves[:end].copy(), stuck_at_rest=stuck, max_steps=max_steps
    )
