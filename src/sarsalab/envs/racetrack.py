"""The Race Track of Barto, Bradtke and Singh (1993), as used in thesis section 2.3.1.

Geometry and coordinates
------------------------
A track file has one character a cell: ``#`` off the track, ``.`` track, ``S`` start line,
``F`` finish line; row 0 of the file is the top.  Positions are ``(p_x, p_y)`` with
``p_x`` the column (growing to the right) and ``p_y`` the row counted from the *bottom*
(growing upwards), so a positive ``v_y`` moves the car up the page, as in the thesis's
figures.

State index
-----------
Only cells a car can stand on hold states: track and start cells (finish cells end the
trial).  They are numbered ``c = 0, 1, ...`` in file order (top row first, left to right).
With ``V = max_speed`` and ``n_v = 2V + 1`` velocity values per axis, the *full* index of
a position and velocity is::

    full = (c * n_v + (v_x + V)) * n_v + (v_y + V)

The states of the problem are the ``(p, v)`` reachable from the start line (9,312 on the
small track and 20,758 on the large one with the path test below; Barto et al. report
9,115 and 22,576).  They are numbered ``s = 0, 1, ...`` in increasing order of their full
index, so the tables that learners keep hold only states that can occur (which keeps them
small enough to stay in cache).  :meth:`Track.state_index` and :meth:`Track.decode`
convert both ways; asking for the index of an unreachable combination is an error.

Dynamics (one step), exactly as NOTES.md reads the thesis
--------------------------------------------------------
1. Actions are accelerations ``(a_x, a_y)`` in ``{-1, 0, 1}^2``, numbered
   ``a = 3 (a_x + 1) + (a_y + 1)``; action 4 is ``(0, 0)``.
2. With probability ``slip`` (0.1) the chosen acceleration is ignored and ``(0, 0)`` is used.
3. ``v' = clip(v + a, -V, V)`` per component (V = 8: the thesis sized its table for that).
4. The path from ``p`` to ``p + v'`` is tested cell by cell (see below).  The first finish
   cell on it ends the trial; the first cell off the track (``#`` or outside the grid) puts
   the car on a uniformly random start cell with zero velocity, and the trial goes on.
   Otherwise the car moves to ``p + v'``.
5. Every step pays -1 (the thesis's sign: payoffs are maximised, gamma = 1).

The path test
-------------
With ``m = max(|v'_x|, |v'_y|)``, the path is sampled at the ``m`` points
``p + round(v' k / m)``, ``k = 1 .. m``, each coordinate rounded half away from zero (in
exact integer arithmetic), in order from the car outwards.  The dominant axis advances one
cell per sample, so this is the digital straight line (Bresenham) from ``p`` to ``p + v'``
excluding ``p`` itself; it may pass diagonally between two cells that share only a corner.
A zero velocity tests nothing (the car stays, still on the track).  The order matters only
when a path both crosses the finish and leaves the grid: whichever comes first wins.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numba import njit

from sarsalab import _rng

OFF, TRACK, START, FINISH = 0, 1, 2, 3
_CHARS = {"#": OFF, ".": TRACK, "S": START, "F": FINISH}

#: codes in the transition table besides a next-state index
TERMINAL = -1  # the path reached the finish line: the trial ends
RESTART = -2  # the path left the track: uniformly random start cell, zero velocity

#: outcomes of one step
MOVED, FINISHED, RESTARTED = 0, 1, 2

#: the 9 accelerations, indexed by action number
ACTIONS = np.array([(ax, ay) for ax in (-1, 0, 1) for ay in (-1, 0, 1)], dtype=np.int64)
NO_ACCEL = 4

BUILTIN_TRACKS = ("small", "large")


class TrackError(ValueError):
    """A track file or track parameter that cannot be used."""


# --------------------------------------------------------------------------------------------
# compiled kernels


@njit(cache=True, inline="always", error_model="numpy")
def _round_half_away(num, den):
    """round(num / den) with halves away from zero, in integers (den > 0)."""
    if num >= 0:
        return (2 * num + den) // (2 * den)
    return -((-2 * num + den) // (2 * den))


@njit(cache=True, error_model="numpy")
def _path_end(codes, px, py, vx, vy):
    """Walk the digital straight line from (px, py) by (vx, vy) on ``codes`` (rows from the
    bottom: codes[y, x]).  Return ``(outcome, x, y)``: TERMINAL and the first finish cell,
    RESTART and the first cell off the track (possibly outside the grid), or 0 and
    ``(px + vx, py + vy)`` for a clean move."""
    height, width = codes.shape
    m = max(abs(vx), abs(vy))
    for k in range(1, m + 1):
        x = px + _round_half_away(vx * k, m)
        y = py + _round_half_away(vy * k, m)
        if x < 0 or y < 0 or x >= width or y >= height:
            return RESTART, x, y
        c = codes[y, x]
        if c == FINISH:
            return TERMINAL, x, y
        if c == OFF:
            return RESTART, x, y
    return 0, px + vx, py + vy


@njit(cache=True, error_model="numpy")
def _path_outcome(codes, px, py, vx, vy):
    """TERMINAL, RESTART, or 0 for a clean move: the outcome of :func:`_path_end`."""
    return _path_end(codes, px, py, vx, vy)[0]


@njit(cache=True, error_model="numpy")
def _build_transitions(codes, cell_of, cell_x, cell_y, vmax):
    """next_state[s, a] for the acceleration ``a`` actually applied (no slip here)."""
    n_v = 2 * vmax + 1
    n_cells = cell_x.shape[0]
    n_states = n_cells * n_v * n_v
    table = np.empty((n_states, 9), dtype=np.int32)
    for c in range(n_cells):
        px = cell_x[c]
        py = cell_y[c]
        for ivx in range(n_v):
            for ivy in range(n_v):
                s = (c * n_v + ivx) * n_v + ivy
                for a in range(9):
                    ax = a // 3 - 1
                    ay = a % 3 - 1
                    vx = min(max(ivx - vmax + ax, -vmax), vmax)
                    vy = min(max(ivy - vmax + ay, -vmax), vmax)
                    out = _path_outcome(codes, px, py, vx, vy)
                    if out != 0:
                        table[s, a] = out
                    else:
                        c2 = cell_of[py + vy, px + vx]
                        table[s, a] = (c2 * n_v + (vx + vmax)) * n_v + (vy + vmax)
    return table


@njit(cache=True, error_model="numpy")
def _reachable(full, starts):
    """Full indices reachable from ``starts`` under any actions, sorted."""
    seen = np.zeros(full.shape[0], dtype=np.bool_)
    stack = np.empty(full.shape[0], dtype=np.int64)
    top = 0
    for s in starts:
        if not seen[s]:
            seen[s] = True
            stack[top] = s
            top += 1
    while top > 0:
        top -= 1
        s = stack[top]
        for a in range(9):
            nxt = full[s, a]
            if nxt >= 0 and not seen[nxt]:
                seen[nxt] = True
                stack[top] = nxt
                top += 1
    return np.nonzero(seen)[0]


class TrackArrays(NamedTuple):
    """What the compiled kernels read of a track (:meth:`Track.arrays`): the transition
    ``table`` (states x 9, int32: a next state, TERMINAL or RESTART), the same as one flat
    vector ``flat`` (for prefetch hints), the ``start_states`` and the ``slip``
    probability."""

    table: np.ndarray
    flat: np.ndarray
    start_states: np.ndarray
    slip: float


@njit(cache=True, inline="always", error_model="numpy")
def reset_kernel(track, world):
    """A trial's first state: a uniformly random start cell at zero velocity
    (``track`` a :class:`TrackArrays`)."""
    start_states = track.start_states
    return start_states[_rng.randint(world, start_states.shape[0])]


@njit(cache=True, inline="always", error_model="numpy")
def step_kernel(track, s, a, world):
    """One environment step from state ``s`` with action ``a`` (``track`` a
    :class:`TrackArrays`).

    Returns ``(next_state, outcome)`` with outcome MOVED, FINISHED (the trial ends; the
    next state is -1) or RESTARTED (the car left the track and now stands on a random start
    cell).  The payoff is always -1.  The world stream is drawn once for the slip on every
    step, so that streams stay aligned across learners, and once more on a restart.
    """
    if _rng.uniform(world) < track.slip:
        a = NO_ACCEL
    nxt = track.table[s, a]
    if nxt == TERMINAL:
        return -1, FINISHED
    if nxt == RESTART:
        start_states = track.start_states
        return start_states[_rng.randint(world, start_states.shape[0])], RESTARTED
    return nxt, MOVED


# --------------------------------------------------------------------------------------------
# the track


def _parse(text: str, source: str) -> np.ndarray:
    lines = [ln.rstrip("\r") for ln in text.splitlines()]
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise TrackError(f"{source}: the track is empty")
    width = len(lines[0])
    rows = []
    for i, line in enumerate(lines):
        if len(line) != width:
            raise TrackError(
                f"{source}: line {i + 1} has {len(line)} cells but line 1 has {width}; "
                "every row of a track must have the same width"
            )
        row = []
        for j, ch in enumerate(line):
            if ch not in _CHARS:
                raise TrackError(
                    f"{source}: line {i + 1}, column {j + 1}: unknown cell {ch!r}; "
                    "allowed are '#' (off track), '.' (track), 'S' (start), 'F' (finish)"
                )
            row.append(_CHARS[ch])
        rows.append(row)
    grid = np.array(rows, dtype=np.int8)
    if not (grid == START).any():
        raise TrackError(f"{source}: the track has no start cell 'S'")
    if not (grid == FINISH).any():
        raise TrackError(f"{source}: the track has no finish cell 'F'")
    return grid


@dataclass(frozen=True, eq=False)
class Track:
    """A race track: its grid, its state numbering and its compiled transition table.

    Build one with :func:`load_track` (``"small"``, ``"large"`` or a file) or
    :meth:`Track.from_text`.  ``grid`` is indexed ``grid[row, col]`` with row 0 the top row
    of the file; ``codes`` is the same grid flipped so that ``codes[p_y, p_x]`` holds.
    """

    name: str
    grid: np.ndarray
    max_speed: int = 8
    slip: float = 0.1
    codes: np.ndarray = field(init=False, repr=False)
    cell_x: np.ndarray = field(init=False, repr=False)
    cell_y: np.ndarray = field(init=False, repr=False)
    cell_of: np.ndarray = field(init=False, repr=False)
    full_of: np.ndarray = field(init=False, repr=False)
    index_of_full: np.ndarray = field(init=False, repr=False)
    table: np.ndarray = field(init=False, repr=False)
    start_states: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.max_speed, (int, np.integer)) or not 1 <= self.max_speed <= 32:
            raise TrackError(f"max_speed must be an integer in [1, 32], got {self.max_speed!r}")
        if not 0.0 <= float(self.slip) <= 1.0:
            raise TrackError(f"slip must be in [0, 1], got {self.slip!r}")
        codes = np.ascontiguousarray(self.grid[::-1])
        standable = (codes == TRACK) | (codes == START)
        ys, xs = np.nonzero(standable[::-1])  # file order: top row first
        ys = codes.shape[0] - 1 - ys
        cell_of = np.full(codes.shape, -1, dtype=np.int64)
        cell_of[ys, xs] = np.arange(len(xs))
        set_ = object.__setattr__
        set_(self, "codes", codes)
        set_(self, "cell_x", xs.astype(np.int64))
        set_(self, "cell_y", ys.astype(np.int64))
        set_(self, "cell_of", cell_of)
        full = _build_transitions(codes, cell_of, self.cell_x, self.cell_y, int(self.max_speed))
        n_v = 2 * int(self.max_speed) + 1
        starts_full = np.array(
            [
                (c * n_v + self.max_speed) * n_v + self.max_speed
                for c in range(len(xs))
                if codes[ys[c], xs[c]] == START
            ],
            dtype=np.int64,
        )
        full_of = _reachable(full, starts_full)
        index_of_full = np.full(full.shape[0], -1, dtype=np.int64)
        index_of_full[full_of] = np.arange(len(full_of))
        table = full[full_of]
        moved = table >= 0
        table[moved] = index_of_full[table[moved]]
        set_(self, "full_of", full_of)
        set_(self, "index_of_full", index_of_full)
        set_(self, "table", np.ascontiguousarray(table, dtype=np.int32))
        set_(self, "start_states", index_of_full[starts_full])
        for arr in (
            self.codes,
            self.table,
            self.start_states,
            self.cell_of,
            self.full_of,
            self.index_of_full,
        ):
            arr.setflags(write=False)

    # -- construction ----------------------------------------------------------------------
    def arrays(self) -> TrackArrays:
        """The kernels' record of this track (:class:`TrackArrays`)."""
        return TrackArrays(self.table, self.table.reshape(-1), self.start_states,
                           float(self.slip))  # fmt: skip

    @classmethod
    def from_text(cls, text: str, name: str = "custom", **kw) -> Track:
        """Parse a track from its text (validated: unknown cells, ragged rows, no S or F)."""
        return cls(name=name, grid=_parse(text, name), **kw)

    # -- numbering -------------------------------------------------------------------------
    @property
    def n_velocities(self) -> int:
        return 2 * self.max_speed + 1

    @property
    def n_cells(self) -> int:
        return len(self.cell_x)

    @property
    def n_states(self) -> int:
        """The number of states reachable from the start line."""
        return len(self.full_of)

    @property
    def n_actions(self) -> int:
        return 9

    def state_index(self, px: int, py: int, vx: int, vy: int) -> int:
        """The state index of position ``(px, py)`` (py from the bottom) and velocity."""
        v = self.max_speed
        if not (-v <= vx <= v and -v <= vy <= v):
            raise TrackError(f"velocity ({vx}, {vy}) outside [-{v}, {v}]")
        h, w = self.codes.shape
        c = self.cell_of[py, px] if (0 <= px < w and 0 <= py < h) else -1
        if c < 0:
            raise TrackError(f"({px}, {py}) is not a track or start cell")
        n_v = self.n_velocities
        s = self.index_of_full[(c * n_v + (vx + v)) * n_v + (vy + v)]
        if s < 0:
            raise TrackError(
                f"position ({px}, {py}) with velocity ({vx}, {vy}) cannot be reached from "
                "the start line, so it is not a state"
            )
        return int(s)

    def decode(self, s: int) -> tuple[int, int, int, int]:
        """``(p_x, p_y, v_x, v_y)`` of state index ``s``."""
        if not 0 <= s < self.n_states:
            raise TrackError(f"state index {s} outside [0, {self.n_states})")
        n_v = self.n_velocities
        c, rest = divmod(int(self.full_of[s]), n_v * n_v)
        ivx, ivy = divmod(rest, n_v)
        return (
            int(self.cell_x[c]),
            int(self.cell_y[c]),
            ivx - self.max_speed,
            ivy - self.max_speed,
        )

    def decode_all(self) -> np.ndarray:
        """An ``(n_states, 4)`` array of ``(p_x, p_y, v_x, v_y)`` for every state index."""
        n_v = self.n_velocities
        c, rest = np.divmod(self.full_of, n_v * n_v)
        ivx, ivy = np.divmod(rest, n_v)
        return np.stack(
            [self.cell_x[c], self.cell_y[c], ivx - self.max_speed, ivy - self.max_speed], axis=1
        )

    # -- the model -------------------------------------------------------------------------
    def outcomes(self, s: int, a: int) -> list[tuple[float, int | None, float]]:
        """The model: every outcome of action ``a`` in state ``s`` as
        ``(probability, next state index or None for the end of the trial, payoff)``.

        Outcomes with the same next state are merged; probabilities sum to 1.
        """
        if not 0 <= a < 9:
            raise TrackError(f"action {a} outside [0, 9)")
        self.decode(s)  # range check
        probs: dict[int | None, float] = {}
        n_start = len(self.start_states)
        for p, act in ((1.0 - self.slip, a), (self.slip, NO_ACCEL)):
            if p == 0.0:
                continue
            nxt = int(self.table[s, act])
            if nxt == TERMINAL:
                probs[None] = probs.get(None, 0.0) + p
            elif nxt == RESTART:
                for s0 in self.start_states:
                    probs[int(s0)] = probs.get(int(s0), 0.0) + p / n_start
            else:
                probs[nxt] = probs.get(nxt, 0.0) + p
        return [(p, nxt, -1.0) for nxt, p in probs.items()]

    def path_outcome(self, px: int, py: int, vx: int, vy: int) -> str:
        """``"finish"``, ``"restart"`` or ``"move"`` for the path test of one move."""
        out = _path_outcome(self.codes, px, py, vx, vy)
        return {TERMINAL: "finish", RESTART: "restart", 0: "move"}[int(out)]

    def move_end(self, px: int, py: int, vx: int, vy: int) -> tuple[str, int, int]:
        """Where one move with the new velocity ``(vx, vy)`` ends: ``(kind, x, y)`` with
        kind ``"finish"`` and the first finish cell on the path, ``"restart"`` and the
        first cell off the track (the crash; it may lie outside the grid), or ``"move"``
        and ``(px + vx, py + vy)``.  Coordinates as in :meth:`decode` (``y`` from the
        bottom)."""
        out, x, y = _path_end(self.codes, px, py, vx, vy)
        return {TERMINAL: "finish", RESTART: "restart", 0: "move"}[int(out)], int(x), int(y)

    def __repr__(self) -> str:
        h, w = self.grid.shape
        return (
            f"Track({self.name!r}, {w}x{h} cells, {self.n_cells} standable, "
            f"{len(self.start_states)} start cells, {self.n_states} states, "
            f"max_speed={self.max_speed}, slip={self.slip})"
        )


@lru_cache(maxsize=16)
def _builtin(name: str, **kw) -> Track:
    # Tracks are immutable (read-only arrays), so one built-in track per parameter set is
    # shared: building the transition table of the large track takes a fifth of a second.
    text = resources.files("sarsalab").joinpath(f"data/racetracks/{name}.txt").read_text()
    return Track.from_text(text, name=name, **kw)


def load_track(track: str | os.PathLike | Track, **kw) -> Track:
    """Load ``"small"`` or ``"large"`` (shipped with the package) or a track file."""
    if isinstance(track, Track):
        return track
    if isinstance(track, str) and track in BUILTIN_TRACKS:
        return _builtin(track, **kw)
    path = Path(track)
    if not path.is_file():
        raise TrackError(
            f"track {str(track)!r} is neither a built-in track ({', '.join(BUILTIN_TRACKS)}) "
            "nor a file"
        )
    return Track.from_text(path.read_text(), name=str(path), **kw)


# --------------------------------------------------------------------------------------------
# the Gymnasium face

try:  # Gymnasium is a dependency, but keep the core importable without it
    import gymnasium as gym
    from gymnasium import spaces
except ImportError:  # pragma: no cover
    gym = None


if gym is not None:

    class RaceTrack(gym.Env):
        """The race track as a Gymnasium environment over the compiled core.

        Observation: ``np.array([p_x, p_y, v_x, v_y])`` (int64, p_y counted from the bottom);
        ``info["state"]`` carries the state index.  Action: ``Discrete(9)``, acceleration
        ``ACTIONS[a]``.  Reward -1 per step; ``terminated`` when the finish line is
        crossed; ``truncated`` after ``max_episode_steps`` if given; ``info["restarted"]``
        tells that the car left the track and was put back on the start line.
        """

        metadata = {"render_modes": ["ansi"], "render_fps": 10}

        def __init__(
            self,
            track: str | os.PathLike | Track = "small",
            *,
            max_episode_steps: int | None = None,
            render_mode: str | None = None,
            **track_kw,
        ):
            self.track = load_track(track, **track_kw)
            self._arrays = self.track.arrays()
            if render_mode not in (None, "ansi"):
                raise ValueError(f"render_mode must be None or 'ansi', got {render_mode!r}")
            self.render_mode = render_mode
            self.max_episode_steps = max_episode_steps
            h, w = self.track.codes.shape
            v = self.track.max_speed
            self.observation_space = spaces.Box(
                low=np.array([0, 0, -v, -v], dtype=np.int64),
                high=np.array([w - 1, h - 1, v, v], dtype=np.int64),
                dtype=np.int64,
            )
            self.action_space = spaces.Discrete(9)
            self._world = _rng.make_stream(0, _rng.WORLD)
            self._s = -1
            self._seeded = False
            self._t = 0

        def _obs(self) -> np.ndarray:
            return np.array(self.track.decode(self._s), dtype=np.int64)

        def reset(self, *, seed: int | None = None, options: dict | None = None):
            super().reset(seed=seed)
            if seed is not None or not self._seeded:
                # the compiled core draws from its own stream, seeded from Gymnasium's
                self._world = _rng.make_stream(int(self.np_random.integers(2**63)), _rng.WORLD)
                self._seeded = True
            self._s = int(reset_kernel(self._arrays, self._world))
            self._t = 0
            return self._obs(), {"state": self._s}

        def step(self, action):
            if self._s < 0:
                raise RuntimeError("call reset() first: no trial is running")
            if not self.action_space.contains(action):
                raise ValueError(f"action {action!r} is not in Discrete(9)")
            nxt, outcome = step_kernel(self._arrays, self._s, int(action), self._world)
            self._t += 1
            truncated = self.max_episode_steps is not None and self._t >= self.max_episode_steps
            info = {"restarted": outcome == RESTARTED}
            if outcome == FINISHED:
                obs = self._obs()  # the finish line is not a state: report the last one
                self._s = -1
                return obs, -1.0, True, False, {**info, "state": -1}
            self._s = int(nxt)
            return self._obs(), -1.0, False, bool(truncated), {**info, "state": self._s}

        def render(self):
            if self.render_mode != "ansi":
                return None
            rows = [
                list(line) for line in ("".join("#.SF"[c] for c in row) for row in self.track.grid)
            ]
            if self._s >= 0:
                px, py, _, _ = self.track.decode(self._s)
                rows[self.track.grid.shape[0] - 1 - py][px] = "@"
            return "\n".join("".join(r) for r in rows)

else:  # pragma: no cover
    RaceTrack = None
