"""Tests for sarsalab.envs.racetrack: parsing, numbering, the dynamics and the model.

The key check is independent: :class:`sarsalab.reference.PyRaceTrack` re-implements the
path test of the module docstring from the track characters alone (its own rounding, its
own order of checks, its own reachability search), and the compiled transition table must
agree with it on every (state, action) of both built-in tracks.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import TINY_TEXT, builtin_text
from sarsalab import _rng
from sarsalab.envs.racetrack import (
    FINISHED,
    MOVED,
    RESTART,
    RESTARTED,
    TERMINAL,
    Track,
    TrackError,
    load_track,
    reset_kernel,
    step_kernel,
)
from sarsalab.reference.racetrack import FINISH, MOVE, NO_ACCELERATION, PyRaceTrack

A_RIGHT = 7  # (a_x, a_y) = (+1, 0): a = 3 (a_x + 1) + (a_y + 1)
A_UP = 5  # (0, +1)


# --------------------------------------------------------------------------------------------
# parsing


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("S.xF\n", "unknown cell 'x'"),
        ("S.F\nS F\n", "unknown cell ' '"),
        ("...F\n...F\n", "no start cell"),
        ("S...\nS...\n", "no finish cell"),
        ("S..F\nS.F\n", "same width"),
        ("S..F\nS..F.\n", "line 2 has 5 cells"),
        ("", "empty"),
        ("\n\n", "empty"),
    ],
)
def test_bad_track_text_raises_track_error(text, problem):
    """Malformed tracks raise TrackError whose message names the problem.

    Fails if a bad file is accepted (e.g. a ragged row silently padded) or the message does
    not say what is wrong.
    """
    with pytest.raises(TrackError, match=problem):
        Track.from_text(text, "bad")


def test_bad_track_file_and_name(tmp_path):
    """load_track reports bad files with the file name, and unknown names/paths clearly."""
    path = tmp_path / "t.txt"
    path.write_text("S..F\nS.?F\n")
    with pytest.raises(TrackError, match=r"t\.txt.*line 2, column 3: unknown cell '\?'"):
        load_track(path)
    with pytest.raises(TrackError, match="neither a built-in track"):
        load_track(tmp_path / "missing.txt")


@pytest.mark.parametrize(
    ("kw", "field"), [({"max_speed": 0}, "max_speed"), ({"slip": 1.5}, "slip")]
)
def test_bad_track_parameters(kw, field):
    """Out-of-range max_speed or slip raise TrackError naming the parameter."""
    with pytest.raises(TrackError, match=field):
        Track.from_text(TINY_TEXT, "tiny", **kw)


# --------------------------------------------------------------------------------------------
# numbering


@pytest.mark.parametrize("name", ["tiny", "small", "large"])
def test_state_index_decode_round_trip(name, request):
    """state_index(decode(s)) == s for every state, and decode_all agrees with decode.

    Fails if the numbering is not a bijection on the reachable states.
    """
    tr = request.getfixturevalue(name)
    coords = tr.decode_all()
    assert coords.shape == (tr.n_states, 4)
    for s in range(tr.n_states):
        t = tr.decode(s)
        assert t == tuple(int(c) for c in coords[s])
        assert tr.state_index(*t) == s
    assert len({tuple(r) for r in coords.tolist()}) == tr.n_states


def test_numbering_rejects_non_states(tiny):
    """Off-track cells, out-of-range velocities, unreachable states and bad indices raise."""
    with pytest.raises(TrackError, match="not a track or start cell"):
        tiny.state_index(5, 0, 0, 0)  # a finish cell
    with pytest.raises(TrackError, match="outside"):
        tiny.state_index(1, 1, 3, 0)
    with pytest.raises(TrackError, match="cannot be reached"):
        tiny.state_index(0, 1, 2, 0)  # moving right on the start column: never reached
    with pytest.raises(TrackError):
        tiny.decode(tiny.n_states)


def test_start_states_are_the_start_cells_in_file_order(small, large, tiny):
    """start_states are the 'S' cells at zero velocity, top row first then left to right
    (the order the world stream's randint(n_start) indexes)."""
    for tr, text in (
        (small, builtin_text("small")),
        (large, builtin_text("large")),
        (tiny, TINY_TEXT),
    ):
        env = PyRaceTrack.from_text(text)
        assert [tr.decode(int(s)) for s in tr.start_states] == [
            (x, y, 0, 0) for (x, y) in env.starts
        ]


# --------------------------------------------------------------------------------------------
# the dynamics against the reference


@pytest.mark.parametrize("name", ["small", "large"])
def test_table_equals_reference_path_test(name, request):
    """The compiled table equals PyRaceTrack's own path test on every (state, action), and
    the reachable states are exactly the reference's breadth-first search.

    The reference reads the track file directly and shares no code with the kernels, so a
    wrong sampling of the segment, rounding, order of checks, clipping or numbering fails.
    """
    tr = request.getfixturevalue(name)
    env = PyRaceTrack.from_text(builtin_text(name), max_speed=tr.max_speed, slip=tr.slip)
    model = env.transitions()
    coords = [tuple(r) for r in tr.decode_all().tolist()]
    print(f"\n{name}: {len(model)} reachable states (reference), {tr.n_states} (Track)")
    assert set(coords) == set(model)
    index = {t: i for i, t in enumerate(coords)}
    table = tr.table.tolist()
    code = {"finish": TERMINAL, "restart": RESTART}
    mismatches = []
    for s, t in enumerate(coords):
        for a, out in enumerate(model[t]):
            expected = code[out] if isinstance(out, str) else index[out]
            if table[s][a] != expected:
                mismatches.append((t, a, table[s][a], out))
    assert not mismatches, mismatches[:10]


def test_reachable_state_counts_are_reported(small, large):
    """Print the reachable-state counts of the built-in tracks (not asserted against the
    thesis: Barto et al. report 9,115 and 22,576 with their own path test)."""
    print(
        f"\nreachable states: small {small.n_states}, large {large.n_states} "
        "(Barto et al. 1993: 9,115 and 22,576)"
    )
    assert small.n_states > 0 and large.n_states > 0


def _reference_distribution(tr: Track, env: PyRaceTrack, s: int, a: int) -> dict:
    """The model of one step, built from the reference's deterministic moves."""
    dist: dict = {}
    t = tr.decode(s)
    starts = [tr.state_index(x, y, 0, 0) for (x, y) in env.starts]
    for p, act in ((1 - tr.slip, a), (tr.slip, NO_ACCELERATION)):
        kind, nxt = env.move(t, act)
        if kind == FINISH:
            dist[None] = dist.get(None, 0.0) + p
        elif kind == MOVE:
            key = tr.state_index(*nxt)
            dist[key] = dist.get(key, 0.0) + p
        else:
            for s0 in starts:
                dist[s0] = dist.get(s0, 0.0) + p / len(starts)
    return dist


def test_outcomes_match_reference_model(tiny, small):
    """Track.outcomes sums to 1, pays -1, and equals the distribution built from the
    reference moves (0.9 the chosen acceleration, 0.1 none; restarts uniform over the start
    cells) on every pair of the tiny track and 300 random pairs of the small one."""
    rng = np.random.default_rng(0)
    cases = [(tiny, s, a) for s in range(tiny.n_states) for a in range(9)]
    picks = zip(rng.integers(small.n_states, size=300), rng.integers(9, size=300), strict=True)
    cases += [(small, int(s), int(a)) for s, a in picks]
    envs = {id(tr): PyRaceTrack.of(tr) for tr in (tiny, small)}
    for tr, s, a in cases:
        out = tr.outcomes(s, a)
        assert math.isclose(sum(p for p, _, _ in out), 1.0, abs_tol=1e-12)
        assert all(r == -1.0 for _, _, r in out)
        got = {nxt: p for p, nxt, _ in out}
        assert len(got) == len(out)  # merged: one entry per next state
        want = _reference_distribution(tr, envs[id(tr)], s, a)
        assert got.keys() == want.keys(), (s, a)
        for k in want:
            assert math.isclose(got[k], want[k], abs_tol=1e-12)


@pytest.mark.parametrize("name", ["tiny", "small"])
def test_step_kernel_matches_reference_stream_for_stream(name, request):
    """reset_kernel/step_kernel and the reference consume the world stream identically:
    5,000 random steps from the same seed give the same states and outcomes.

    Fails if the slip is not drawn on every step before anything else, if a restart cell
    is drawn differently, or if any transition differs.
    """
    tr = request.getfixturevalue(name)
    env = PyRaceTrack.of(tr)
    world = _rng.make_stream(11, _rng.WORLD)
    pworld = _rng.PyStream(_rng.make_stream(11, _rng.WORLD))
    actions = np.random.default_rng(3).integers(9, size=5000)
    kinds = {MOVED: "move", FINISHED: "finish", RESTARTED: "restart"}
    s = int(reset_kernel(tr.arrays(), world))
    ps = env.reset_index(pworld)
    seen = set()
    for a in actions.tolist():
        assert s == ps
        nxt, outcome = step_kernel(tr.arrays(), s, a, world)
        pn, kind = env.step_index(ps, a, pworld)
        assert kinds[int(outcome)] == kind
        seen.add(kind)
        if kind == "finish":
            s = int(reset_kernel(tr.arrays(), world))
            ps = env.reset_index(pworld)
        else:
            assert int(nxt) == pn
            s, ps = int(nxt), pn
    assert seen == {"move", "finish", "restart"}


def test_slip_frequency(small):
    """The acceleration is ignored with probability 0.1: from a start state, (+1, 0) moves
    the car and (0, 0) leaves it in place, so the fraction of 'stayed' outcomes over 200,000
    steps must be within 4 standard deviations of 0.1 (sd = sqrt(0.09 / n) = 0.00067)."""
    s = int(small.start_states[0])
    stay = int(small.table[s, NO_ACCELERATION])
    go = int(small.table[s, A_RIGHT])
    assert stay == s and go >= 0 and go != s
    world = _rng.make_stream(5, _rng.WORLD)
    arrays = small.arrays()
    n = 200_000
    stayed = 0
    for _ in range(n):
        nxt, outcome = step_kernel(arrays, s, A_RIGHT, world)
        assert outcome == MOVED
        stayed += int(nxt) == stay
    sd = math.sqrt(0.1 * 0.9 / n)
    assert abs(stayed / n - 0.1) < 4 * sd, stayed / n


def test_restart_lands_uniformly_on_start_cells(small):
    """Leaving the track puts the car on a start cell with zero velocity, each of the
    n_start cells with probability 1/n_start (every count within 4 binomial sd)."""
    table = small.table
    # a state and action whose path leaves the track with and without the slip
    s, a = next(
        (s, a)
        for s in range(small.n_states)
        for a in range(9)
        if table[s, a] == RESTART and table[s, NO_ACCELERATION] == RESTART
    )
    starts = [int(x) for x in small.start_states]
    env = PyRaceTrack.from_text(builtin_text("small"))
    world = _rng.make_stream(9, _rng.WORLD)
    n = 60_000
    counts = dict.fromkeys(starts, 0)
    arrays = small.arrays()
    for _ in range(n):
        nxt, outcome = step_kernel(arrays, s, a, world)
        assert outcome == RESTARTED
        counts[int(nxt)] += 1
    k = len(starts)
    sd = math.sqrt(n * (1 / k) * (1 - 1 / k))
    for s0, c in counts.items():
        px, py, vx, vy = small.decode(s0)
        assert (vx, vy) == (0, 0) and env.cell(px, py) == "S"
        assert abs(c - n / k) < 4 * sd, counts


# --------------------------------------------------------------------------------------------
# hand-picked paths


def test_finish_detection_on_the_small_track(small):
    """Hand-picked moves near the small track's finish (cells x = 32..34 of the top row,
    p_y = 11; the grid is 35 wide):

    * (33, 9) by (0, 3): samples (33, 10) '.', (33, 11) 'F' -> finish, although the third
      sample (33, 12) is outside the grid: the finish comes first on the path;
    * (33, 10) by (2, 1): (34, 11) 'F' (1/2 rounds up) before (35, 11) outside -> finish;
    * (34, 10) by (1, 1): (35, 11) is outside the grid -> restart, though F is adjacent;
    * (32, 10) by (-1, 1): (31, 11) is '#' -> restart;
    * (33, 8) by (0, 2): (33, 9), (33, 10) -> an ordinary move.
    """
    assert small.path_outcome(33, 9, 0, 3) == "finish"
    assert small.path_outcome(33, 10, 2, 1) == "finish"
    assert small.path_outcome(34, 10, 1, 1) == "restart"
    assert small.path_outcome(32, 10, -1, 1) == "restart"
    assert small.path_outcome(33, 8, 0, 2) == "move"
    # and through the table, for a reachable state whose move crosses the finish
    env = PyRaceTrack.of(small)
    near = [s for s, (x, y, _, _) in enumerate(small.decode_all().tolist()) if x >= 28]
    finishing = [
        (s, a) for s in near for a in range(9) if env.move(small.decode(s), a)[0] == FINISH
    ]
    assert finishing
    for s, a in finishing:
        assert small.table[s, a] == TERMINAL


def test_path_rounds_halves_away_from_zero():
    """On a hand-made track, a move by (+1, 2) and one by (-1, 2) sample the half-way point
    first; rounding half away from zero puts it on the finish cells in the middle row:

        y=2  ....
        y=1  .FF.
        y=0  S..S

    From (0, 0) by (1, 2): k=1 gives (0 + round(0.5), 1) = (1, 1) = 'F' -> finish (half to
    even would give (0, 1) then (1, 2): a move).  From (3, 0) by (-1, 2): (3 + round(-0.5),
    1) = (2, 1) = 'F' -> finish (rounding toward zero would give a move).
    """
    tr = Track.from_text("....\n.FF.\nS..S\n", "round", max_speed=2)
    assert tr.path_outcome(0, 0, 1, 2) == "finish"
    assert tr.path_outcome(3, 0, -1, 2) == "finish"
    assert tr.path_outcome(0, 0, 0, 2) == "move"  # straight up the left column
    assert tr.path_outcome(0, 0, 0, 0) == "move"  # zero velocity tests nothing
    env = PyRaceTrack.from_text("....\n.FF.\nS..S\n", max_speed=2)
    assert env.path(0, 0, 1, 2) == env.path(3, 0, -1, 2) == "finish"


def test_velocity_limits(small, large, tiny):
    """No reachable state has a velocity component beyond +-max_speed; where the limit is
    reached, accelerating past it clips: the action equals the one with that component of
    the acceleration set to 0, and a clean move keeps the component at the limit.

    The built-in tracks never reach 8 (the small one tops out at 7), so clipping is checked
    on them with max_speed 3 and 4.
    """
    for tr in (small, large, tiny):
        assert np.abs(tr.decode_all()[:, 2:]).max() <= tr.max_speed
    for tr in (load_track("small", max_speed=3), load_track("large", max_speed=4)):
        v = tr.max_speed
        checked = 0
        for s, (_, _, vx, vy) in enumerate(tr.decode_all().tolist()):
            for a in range(9):
                ax, ay = a // 3 - 1, a % 3 - 1
                cx = 0 if vx + ax > v or vx + ax < -v else ax
                cy = 0 if vy + ay > v or vy + ay < -v else ay
                if (cx, cy) == (ax, ay):
                    continue
                nxt = int(tr.table[s, a])
                assert nxt == int(tr.table[s, 3 * (cx + 1) + (cy + 1)])
                if nxt >= 0:
                    nvx, nvy = tr.decode(nxt)[2:]
                    assert (nvx, nvy) == (vx + cx, vy + cy) and v in (abs(nvx), abs(nvy))
                    checked += 1
        assert checked > 0
