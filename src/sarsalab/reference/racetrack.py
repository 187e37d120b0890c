"""Slow, plain-Python reference implementations of the race track and the tabular learners.

Nothing here calls the compiled kernels of :mod:`sarsalab.envs.racetrack`,
:mod:`sarsalab.rules`, :mod:`sarsalab.policy`, :mod:`sarsalab.approx.table` or
:mod:`sarsalab.learners.tabular`.  The dynamics, the path test, the action selectors, the
update rules and the eligibility traces are written again, from the thesis (chapter 2,
appendix A.1) and from the definitions in the race-track module's docstring, so that the
tests compare two implementations of the same equations.  The only things shared with the
fast code are

* the random numbers: :class:`sarsalab._rng.PyStream` is the bit-identical plain-Python
  twin of the compiled xoroshiro128+ stream, seeded with :func:`sarsalab._rng.make_stream`;
* the state *numbering* of a :class:`~sarsalab.envs.racetrack.Track` (``state_index`` and
  ``decode``), so that Q tables of both implementations are indexed alike.  The
  reference's own reachability search can be compared with that numbering, too.

The per-step path uses Python lists, ints and floats only (NumPy appears only when a
result is handed back), so it is slow: it is the benchmark baseline of ``sarsalab bench``
(:func:`py_modified_q_steps`) and the oracle of the tests.

Floating-point operations are written in the same order as the compiled loop (for example
``(delta * eta) * d`` for a buffered trace, left-to-right sums of ``P * Q``), so that
``py_train`` and the compiled ``train`` agree bit for bit and take the same actions.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from math import exp

import numpy as np

from sarsalab._rng import AGENT, WORLD, PyStream, make_stream
from sarsalab.envs.racetrack import Track, load_track

#: the rule names, as the thesis calls them (section 2.3.2) and the command line spells them
RULE_NAMES = (
    "one-step",
    "standard",
    "fixed",
    "modified",
    "summation",
    "fixed-summation",
    "q-lambda",
    "summation-q-lambda",
)

#: the thesis's 9 accelerations, numbered a = 3 (a_x + 1) + (a_y + 1): action 4 is (0, 0)
ACCELERATIONS = tuple((ax, ay) for ax in (-1, 0, 1) for ay in (-1, 0, 1))
NO_ACCELERATION = 4

#: outcome names of one move
MOVE, FINISH, RESTART = "move", "finish", "restart"

_BLOWUP = 1e15  # the compiled loop's divergence guard, mirrored
_NEGLIGIBLE = -37.0  # Boltzmann weights below exp(-37) of the largest are taken as 0


# --------------------------------------------------------------------------------------------
# the race track


def _round_half_away(num: int, den: int) -> int:
    """``round(num / den)`` with halves away from zero, from the integer remainder."""
    q, r = divmod(abs(num), den)
    if 2 * r >= den:
        q += 1
    return q if num >= 0 else -q


class PyRaceTrack:
    """The race-track dynamics of section 2.3.1, from the track's characters alone.

    ``rows`` are the lines of the track file (row 0 the top; ``#`` off, ``.`` track, ``S``
    start, ``F`` finish).  Positions are ``(p_x, p_y)`` with ``p_y`` counted from the
    bottom row.  States are tuples ``(p_x, p_y, v_x, v_y)``.  If a :class:`Track` is
    given, the index-level methods (:meth:`step_index`, :meth:`reset_index`) map tuples to
    its state numbering.
    """

    def __init__(
        self,
        rows: list[str],
        *,
        max_speed: int = 8,
        slip: float = 0.1,
        track: Track | None = None,
    ):
        rows = [r.rstrip("\r") for r in rows]
        while rows and not rows[-1].strip():
            rows.pop()
        self.rows = rows
        self.height = len(rows)
        self.width = len(rows[0])
        self.max_speed = int(max_speed)
        self.slip = float(slip)
        # start cells in file order: top row first, left to right
        self.starts = [
            (x, self.height - 1 - i)
            for i, line in enumerate(rows)
            for x, ch in enumerate(line)
            if ch == "S"
        ]
        self.track = track
        if track is not None:
            self._tuples = [tuple(int(c) for c in row) for row in track.decode_all()]
            self._start_index = [track.state_index(x, y, 0, 0) for (x, y) in self.starts]
            self._memo: list[int | None] = [None] * (track.n_states * 9)

    @classmethod
    def from_text(cls, text: str, **kw) -> PyRaceTrack:
        """Build from a track file's text (``max_speed``, ``slip``, ``track`` as keywords)."""
        return cls(text.splitlines(), **kw)

    @classmethod
    def of(cls, track: Track, text: str | None = None) -> PyRaceTrack:
        """The reference twin of ``track``: same speed limit, slip and state numbering.

        Without ``text`` the characters are rebuilt from ``track.grid`` (codes 0-3 are
        ``#.SF``); pass the file's text to avoid depending on that grid at all.
        """
        rows = (
            text.splitlines()
            if text is not None
            else ["".join("#.SF"[int(c)] for c in row) for row in track.grid]
        )
        return cls(rows, max_speed=track.max_speed, slip=track.slip, track=track)

    # -- the grid ---------------------------------------------------------------------------
    def cell(self, x: int, y: int) -> str | None:
        """The character at ``(x, y)`` (y from the bottom), or None outside the grid."""
        if 0 <= x < self.width and 0 <= y < self.height:
            return self.rows[self.height - 1 - y][x]
        return None

    def path(self, px: int, py: int, vx: int, vy: int) -> str:
        """The path test: ``"finish"``, ``"restart"`` or ``"move"`` for a move by v.

        ``m = max(|vx|, |vy|)`` samples ``p + round(v k / m)``, ``k = 1..m``, rounded half
        away from zero, tested in order; the first finish cell ends the trial, the first
        cell off the track or outside the grid sends the car back to the start line.
        """
        m = max(abs(vx), abs(vy))
        for k in range(1, m + 1):
            ch = self.cell(px + _round_half_away(vx * k, m), py + _round_half_away(vy * k, m))
            if ch is None or ch == "#":
                return RESTART
            if ch == "F":
                return FINISH
        return MOVE

    def move(self, state: tuple[int, int, int, int], a: int):
        """The deterministic part of a step with acceleration ``a`` actually applied.

        Returns ``(kind, next_state)`` with ``next_state`` None unless ``kind == "move"``.
        """
        px, py, vx, vy = state
        ax, ay = ACCELERATIONS[a]
        v = self.max_speed
        nvx = min(v, max(-v, vx + ax))
        nvy = min(v, max(-v, vy + ay))
        kind = self.path(px, py, nvx, nvy)
        if kind == MOVE:
            return MOVE, (px + nvx, py + nvy, nvx, nvy)
        return kind, None

    def reset(self, world: PyStream) -> tuple[int, int, int, int]:
        """A trial's first state: ``randint(n_start)`` from the world stream, zero velocity."""
        x, y = self.starts[world.randint(len(self.starts))]
        return (x, y, 0, 0)

    def step(self, state, a: int, world: PyStream):
        """One step: the slip draw first (every step), then the move, then on leaving the
        track a start cell drawn from the world stream.  Returns ``(kind, next_state)``
        (``next_state`` None on finishing); the payoff is always -1."""
        if world.uniform() < self.slip:
            a = NO_ACCELERATION
        kind, nxt = self.move(state, a)
        if kind == RESTART:
            x, y = self.starts[world.randint(len(self.starts))]
            nxt = (x, y, 0, 0)
        return kind, nxt

    def transitions(self) -> dict[tuple[int, int, int, int], list]:
        """The deterministic model over every state reachable from the start line.

        A breadth-first search from the start cells at zero velocity under all 9
        accelerations; maps each reachable state to its 9 outcomes, each a next state
        tuple or ``"finish"`` / ``"restart"``.
        """
        model: dict[tuple[int, int, int, int], list] = {}
        todo = deque((x, y, 0, 0) for (x, y) in self.starts)
        seen = set(todo)
        while todo:
            s = todo.popleft()
            row = []
            for a in range(9):
                kind, nxt = self.move(s, a)
                if kind == MOVE:
                    row.append(nxt)
                    if nxt not in seen:
                        seen.add(nxt)
                        todo.append(nxt)
                else:
                    row.append(kind)
            model[s] = row
        return model

    def reachable(self) -> set[tuple[int, int, int, int]]:
        """Every state reachable from the start line (zero velocity) under any actions."""
        return set(self.transitions())

    # -- index level (needs the Track's numbering) -------------------------------------------
    def move_index(self, s: int, a: int) -> int:
        """:meth:`move` on state indices: next index, -1 on finishing, -2 on restart."""
        key = s * 9 + a
        out = self._memo[key]
        if out is None:
            kind, nxt = self.move(self._tuples[s], a)
            if kind == FINISH:
                out = -1
            elif kind == RESTART:
                out = -2
            else:
                out = self.track.state_index(*nxt)
            self._memo[key] = out
        return out

    def reset_index(self, world: PyStream) -> int:
        return self._start_index[world.randint(len(self._start_index))]

    def step_index(self, s: int, a: int, world: PyStream) -> tuple[int, str]:
        """:meth:`step` on state indices: ``(next index or -1, kind)``."""
        if world.uniform() < self.slip:
            a = NO_ACCELERATION
        out = self.move_index(s, a)
        if out == -1:
            return -1, FINISH
        if out == -2:
            return self._start_index[world.randint(len(self._start_index))], RESTART
        return out, MOVE


# --------------------------------------------------------------------------------------------
# action selection (eq. 4.1 with the sign erratum; greedy; uniform)


def py_boltzmann(q: list[float], temperature: float, rng: PyStream) -> tuple[int, list[float]]:
    """Sample ``P(a) ∝ exp((Q_a - max Q) / T)``: one uniform, walked along the cumulative
    weights.  Weights below exp(-37) of the largest count as 0.  Returns ``(a, P)``."""
    m = max(q)
    inv_t = 1.0 / temperature
    w = []
    total = 0.0
    for v in q:
        x = (v - m) * inv_t
        wi = exp(x) if x > _NEGLIGIBLE else 0.0
        w.append(wi)
        total += wi
    u = rng.uniform() * total
    a = len(q) - 1
    acc = 0.0
    for i, wi in enumerate(w):
        acc += wi
        if u < acc:
            a = i
            break
    inv = 1.0 / total
    return a, [wi * inv for wi in w]


def py_greedy(q: list[float], rng: PyStream) -> tuple[int, list[float]]:
    """A maximal action; among k > 1 tied maxima one is drawn with ``randint(k)``."""
    m = max(q)
    tied = [i for i, v in enumerate(q) if v == m]
    k = len(tied)
    a = tied[0] if k == 1 else tied[rng.randint(k)]
    return a, [1.0 / k if v == m else 0.0 for v in q]


def py_uniform(q: list[float], rng: PyStream) -> tuple[int, list[float]]:
    """A uniformly random action: ``randint(n)``."""
    n = len(q)
    return rng.randint(n), [1.0 / n] * n


# --------------------------------------------------------------------------------------------
# the update rules, from the thesis's equations


def _expectation(p: list[float], q: list[float]) -> float:
    s = 0.0
    for pi, qi in zip(p, q, strict=True):
        s += pi * qi
    return s


def py_rule(
    rule: str,
    r: float,
    gamma: float,
    terminal: bool,
    q_t: list[float],
    p_t: list[float],
    a_t: int,
    q_next: list[float] | None,
    p_next: list[float] | None,
    a_next: int,
) -> tuple[float, float, float]:
    """``(delta_new, delta_old, gamma_{t+1})`` for one transition, per chapter 2.

    ``delta_new`` multiplies ``eta_t grad Q_t``, ``delta_old`` the older traces (equal for
    the one-error rules), ``gamma_{t+1}`` is the trace decay before the next gradient.
    At the end of a trial the target is the payoff alone (section 2.1, finite trials).
    """
    q_sel = q_t[a_t]
    if rule in ("one-step", "standard", "fixed", "q-lambda"):
        # eqs. 2.21, 2.22: the greedy estimate max_a Q(x_{t+1}, a)
        target = r if terminal else r + gamma * max(q_next)
    elif rule == "modified":
        # eq. 2.25: the value of the action actually selected at t+1
        target = r if terminal else r + gamma * q_next[a_next]
    elif rule in ("summation", "fixed-summation", "summation-q-lambda"):
        # eq. 2.28: the expectation under the behaviour policy at x_{t+1}
        target = r if terminal else r + gamma * _expectation(p_next, q_next)
    else:
        raise ValueError(f"unknown rule {rule!r}; valid rules are: {', '.join(RULE_NAMES)}")
    delta = target - q_sel
    if rule == "one-step":
        return delta, delta, 0.0
    if rule == "standard":
        # eq. 2.24: gamma_{t+1} = 0 after a non-greedy action (ties count as greedy)
        greedy_next = (not terminal) and q_next[a_next] == max(q_next)
        return delta, delta, gamma if greedy_next else 0.0
    if rule == "summation":
        # eqs. 2.27, 2.29: gamma_{t+1} = gamma P(a_{t+1} | x_{t+1})
        return delta, delta, 0.0 if terminal else gamma * p_next[a_next]
    if rule == "q-lambda":
        # eqs. 2.30-2.31: older traces see the difference of successive greedy predictions
        return delta, target - max(q_t), gamma
    if rule == "summation-q-lambda":
        # eq. 2.37: ... of successive probability-weighted predictions
        return delta, target - _expectation(p_t, q_t), gamma
    return delta, delta, gamma  # fixed, modified, fixed-summation: gamma_t = gamma


# --------------------------------------------------------------------------------------------
# the learner


@dataclass
class PyTrainResult:
    """What :func:`py_train` returns (``q`` and ``visits`` as NumPy arrays at the end)."""

    steps: list[int]
    q: np.ndarray
    status: str = "ok"
    truncated: int = 0
    visits: np.ndarray | None = None
    total_steps: int = 0
    params: dict = field(default_factory=dict)


def _td_loop(
    env: PyRaceTrack,
    rule: str,
    n_trials: int,
    seed: int,
    lam: float,
    gamma: float,
    alpha0: float,
    tau: float,
    t_max: float,
    t_min: float,
    beta: float,
    threshold: float,
    policy: str,
    corrected: bool,
    traces: str,
    q: list[list[float]],
    visits: list[list[int]],
    max_steps: int,
    step_budget: int | None = None,
):
    """The on-line tabular TD loop (figs. 3.3-3.4 on a lookup table), in plain Python.

    Order of operations per step, as in the compiled loop: act (slip draw, move, restart
    draw), select ``a_{t+1}`` at ``x_{t+1}`` (unless finished) with the values as they are
    now, form the TD errors from the values copied when ``a_t`` was selected (or re-read,
    ``corrected``), update ``Q(x_t, a_t)`` and the older traces, decay the traces.
    Returns ``(steps, status, truncated, total_steps)``.
    """
    world = PyStream(make_stream(seed, WORLD))
    agent = PyStream(make_stream(seed, AGENT))
    if policy == "boltzmann":

        def choose(values, temp):
            return py_boltzmann(values, temp, agent)

    elif policy == "greedy":

        def choose(values, temp):
            return py_greedy(values, agent)

    elif policy == "uniform":

        def choose(values, temp):
            return py_uniform(values, agent)

    else:
        raise ValueError(f"unknown policy {policy!r}")
    two_errors = rule in ("q-lambda", "summation-q-lambda")
    temp = t_max
    steps_out: list[int] = []
    truncated = 0
    total = 0
    for _trial in range(n_trials):
        buffer: list[list] = []  # [s, a, eta_k, d]: eligibility eta_k * d (section 2.3.5)
        full: dict[tuple[int, int], float] = {}  # e[s, a] over all pairs (eq. 2.10)
        pending = 0.0  # gamma_t lambda, to decay the full traces before the new gradient
        s = env.reset_index(world)
        q_t = list(q[s])
        a, p_t = choose(q_t, temp)
        temp = t_min + beta * (temp - t_min)
        eta_t = alpha0 * tau / (tau + visits[s][a])  # eq. A.3, n = earlier visits
        visits[s][a] += 1
        steps = max_steps
        for t in range(max_steps):
            if step_budget is not None and total >= step_budget:
                steps_out.append(t)
                return steps_out, "ok", truncated, total
            total += 1
            s2, kind = env.step_index(s, a, world)
            finished = kind == FINISH
            a2, q_n, p_n = 0, None, None
            if not finished:
                q_n = list(q[s2])
                a2, p_n = choose(q_n, temp)
                temp = t_min + beta * (temp - t_min)
            if corrected:
                q_t = list(q[s])
            d_new, d_old, decay = py_rule(rule, -1.0, gamma, finished, q_t, p_t, a, q_n, p_n, a2)
            if not (abs(d_new) < _BLOWUP and abs(d_old) < _BLOWUP):
                steps_out.append(t + 1)
                return steps_out, "diverged", truncated, total
            if traces == "buffer":
                q[s][a] += d_new * eta_t
                factor = decay * lam
                kept = []
                for entry in buffer:
                    es, ea, e_eta, e_d = entry
                    q[es][ea] += d_old * e_eta * e_d
                    if not finished:
                        d = e_d * factor
                        if d > threshold:
                            kept.append([es, ea, e_eta, d])
                if not finished and factor > threshold:
                    kept.append([s, a, eta_t, factor])
                buffer = kept
            elif not two_errors:
                # eq. 2.10 literally: e_t = gamma_t lambda e_{t-1} + eta_t grad Q_t, then
                # eq. 2.9: Delta w_t = delta_t e_t, over every pair, no threshold
                if pending == 0.0:
                    full.clear()
                else:
                    for key in full:
                        full[key] *= pending
                full[(s, a)] = full.get((s, a), 0.0) + eta_t
                for (es, ea), e in full.items():
                    q[es][ea] += d_new * e
                pending = decay * lam
            else:
                # fig. 3.4: Delta w = d_new eta_t grad Q_t + d_old e_{t-1};
                # e_t = gamma lambda (e_{t-1} + eta_t grad Q_t)
                for (es, ea), e in full.items():
                    q[es][ea] += d_old * e
                q[s][a] += d_new * eta_t
                full[(s, a)] = full.get((s, a), 0.0) + eta_t
                factor = decay * lam
                for key in full:
                    full[key] *= factor
            if finished:
                steps = t + 1
                break
            s, a = s2, a2
            q_t, p_t = q_n, p_n
            eta_t = alpha0 * tau / (tau + visits[s][a])
            visits[s][a] += 1
        if steps == max_steps:
            truncated += 1
        steps_out.append(steps)
    return steps_out, "ok", truncated, total


def py_train(
    track: str | Track,
    rule: str,
    n_trials: int,
    seed: int,
    lam: float,
    gamma: float = 1.0,
    alpha0: float = 0.5,
    tau: float = 300.0,
    t_max: float = 75.0,
    t_min: float = 0.5,
    beta: float = 0.992,
    threshold: float = 0.1,
    policy: str = "boltzmann",
    corrected: bool = False,
    traces: str = "buffer",
    q_init: float | np.ndarray | None = None,
    max_steps: int = 1_000_000,
    *,
    text: str | None = None,
) -> PyTrainResult:
    """Train ``rule`` on ``track`` in plain Python: the algorithm of the compiled ``train``.

    ``traces="buffer"`` keeps the eligibility buffer of section 2.3.1 (an entry stays while
    its decay product exceeds ``threshold``; repeated visits are separate entries);
    ``traces="full"`` keeps one eligibility per state-action pair, decayed every step,
    with no threshold (eqs. 2.9-2.10, fig. 3.4 for the two-error rules).  ``text`` is the
    track file's text for the reference dynamics (default: rebuilt from the grid).
    """
    if rule not in RULE_NAMES:
        raise ValueError(f"unknown rule {rule!r}; valid rules are: {', '.join(RULE_NAMES)}")
    if traces not in ("buffer", "full"):
        raise ValueError(f"traces must be 'buffer' or 'full', got {traces!r}")
    tr = load_track(track)
    env = PyRaceTrack.of(tr, text)
    if rule == "one-step":
        lam = 0.0
    n = tr.n_states
    if q_init is None or np.isscalar(q_init):
        v0 = 0.0 if q_init is None else float(q_init)
        q = [[v0] * 9 for _ in range(n)]
    else:
        q = [[float(x) for x in row] for row in np.asarray(q_init, dtype=np.float64)]
    visits = [[0] * 9 for _ in range(n)]
    steps, status, truncated, total = _td_loop(
        env,
        rule,
        n_trials,
        seed,
        lam,
        gamma,
        alpha0,
        tau,
        t_max,
        t_min,
        beta,
        threshold,
        policy,
        corrected,
        traces,
        q,
        visits,
        max_steps,
    )
    params = dict(
        rule=rule,
        lam=lam,
        gamma=gamma,
        alpha0=alpha0,
        tau=tau,
        t_max=t_max,
        t_min=t_min,
        beta=beta,
        threshold=threshold,
        policy=policy,
        corrected=corrected,
        traces=traces,
        max_steps=max_steps,
    )
    return PyTrainResult(
        steps,
        np.array(q, dtype=np.float64),
        status,
        truncated,
        np.array(visits, dtype=np.int64),
        total,
        params,
    )


def py_modified_q_steps(track: str | Track, n_steps: int, seed: int, lam: float = 0.75) -> int:
    """Plain-Python Modified Q (thesis defaults, eligibility buffer) for ``n_steps`` steps.

    The same work per step as the compiled loop, for a steps-per-second benchmark; trials
    run back to back and the last one stops when the budget is spent.  Returns the number
    of steps done.
    """
    tr = load_track(track)
    env = PyRaceTrack.of(tr)
    n = tr.n_states
    q = [[0.0] * 9 for _ in range(n)]
    visits = [[0] * 9 for _ in range(n)]
    _, _, _, done = _td_loop(
        env,
        "modified",
        2**62,
        seed,
        lam,
        1.0,
        0.5,
        300.0,
        75.0,
        0.5,
        0.992,
        0.1,
        "boltzmann",
        False,
        "buffer",
        q,
        visits,
        1_000_000,
        step_budget=n_steps,
    )
    return done
