"""Tests for the compiled robot world (sarsalab.envs.robot): sensors against brute-force
ray marching and a NumPy twin, the coarse coding at hand-computed points, the room
generator's guarantees, the dynamics (goal before crash, forward and proximity crashes,
the jump), payoffs, streams and option validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot_records import body as _body
from robot_records import world as _world
from sarsalab import _rng
from sarsalab.envs import robot as R
from sarsalab.envs.robot import room_polygons
from sarsalab.reference.robot import (
    clearance_np,
    encode_np,
    final_payoff_py,
    march_ranges,
    move_np,
    place_margin_np,
    sense_np,
)
from sarsalab.validation import ConfigError

DEG = math.pi / 180


def _room(world: R.RobotWorld, seed: int, stream: int = R.ROOMS):
    wp = world.params_array()
    meta, segs, circs, bounds = world.new_room()
    pose = np.zeros(3)
    rng = _rng.make_stream(seed, stream)
    R.generate_room(R.World(wp, meta, segs, circs, bounds), rng, _body(pose))
    return wp, meta, segs, circs, bounds, pose, rng


def _hand_room(size=40.0, goal=(35.0, 35.0), polys=(), circles=(), crash="forward"):
    """Room arrays written directly (not through the file loader); the crash radius A.2's
    1 unit, the distances of the tests being placed for it."""
    world = R.RobotWorld(crash=crash, size=size, n_obstacles=0, crash_radius=1.0)
    wp = world.params_array()
    meta, segs, circs, bounds = R.new_room_arrays()
    meta[R.M_GOAL_X], meta[R.M_GOAL_Y] = goal
    ns = 0
    for g, poly in enumerate(polys):
        poly = np.asarray(poly, dtype=float)
        for i in range(len(poly)):
            segs[ns] = [*poly[i], *poly[(i + 1) % len(poly)]]
            ns += 1
        c = poly.mean(axis=0)
        base = R.M_GROUPS + 4 * g
        meta[base : base + 3] = [c[0], c[1], np.hypot(*(poly - c).T).max() + 1e-9]
        meta[base + 3] = ns
    for i, c in enumerate(circles):
        circs[i] = c
    meta[R.M_NSEGS], meta[R.M_NGROUPS], meta[R.M_NCIRCS] = ns, len(polys), len(circles)
    return wp, meta, segs, circs, bounds


def _rect(x0, y0, x1, y1):
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


# --------------------------------------------------------------------------------------------
# sensors


def _random_poses(wp, meta, bounds, seed, n):
    """Free places (start rule) with uniform headings."""
    rng = _rng.make_stream(seed, 99)
    poses = []
    for _ in range(n):
        pose = np.zeros(3)
        R.free_place(_world(wp, meta, bounds=bounds), rng, pose)
        pose[2] = 2 * math.pi * _rng.uniform(rng)
        poses.append(pose)
    return poses


# The plain-Python twins below are slow: the everyday suite checks a fifth to a third of the
# rooms, the extended one (tests/conftest.py) all of them.
_EVERYDAY, _FULL = "everyday", "full"


@pytest.mark.parametrize("size", [_EVERYDAY, _FULL])
def test_ranges_match_brute_force_ray_marching(size):
    """Each of the five ranges, on 40 random training rooms, 8 circle-world rooms and 8 big
    rooms (5 poses each; everyday: 12, 3 and 3), is the first solid hit along the ray: no
    sample of a 1e-3-step march before it is inside a polygon, circle or outside the room
    (range <= march), the hit point lies on an edge, circle or wall (clearance 0), and the
    march enters a solid within one step of it."""
    step = 1e-3
    late = 0
    n_rays = 0
    full = size == _FULL
    worlds = [
        (R.RobotWorld(), 40 if full else 12),
        (R.RobotWorld(kind="circles"), 8 if full else 3),
        (R.RobotWorld(kind="big"), 8 if full else 3),
    ]
    for world, n_rooms in worlds:
        for seed in range(n_rooms):
            wp, meta, segs, circs, bounds, _, _ = _room(world, seed)
            for pose in _random_poses(wp, meta, bounds, seed, 5):
                raw = np.zeros(7)
                R.sense(_world(wp, meta, segs, circs), pose[0], pose[1], pose[2], raw)
                marched = march_ranges(wp, meta, segs, circs, *pose, step=step)
                angles = pose[2] + np.radians([-30, -15, 0, 15, 30])
                hx = pose[0] + raw[:5] * np.cos(angles)
                hy = pose[1] + raw[:5] * np.sin(angles)
                assert np.all(raw[:5] <= marched + 1e-9), (raw[:5], marched)
                assert np.all(np.abs(clearance_np(wp, meta, segs, circs, hx, hy)) < 1e-7)
                late += int(np.sum(raw[:5] < marched - step - 1e-9))
                n_rays += 5
    # a ray may clip a polygon's corner over less than one step: allowed, but rare
    assert late <= 0.01 * n_rays, (late, n_rays)


def test_sense_matches_numpy_twin():
    """All seven raw values equal the NumPy brute-force intersection (no culling) on many
    rooms and poses of every generated kind."""
    for world in (R.RobotWorld(), R.RobotWorld(kind="circles"), R.RobotWorld(kind="big")):
        for seed in range(30):
            wp, meta, segs, circs, bounds, _, _ = _room(world, seed)
            for pose in _random_poses(wp, meta, bounds, seed, 10):
                raw = np.zeros(7)
                R.sense(_world(wp, meta, segs, circs), pose[0], pose[1], pose[2], raw)
                np.testing.assert_allclose(
                    raw, sense_np(wp, meta, segs, circs, *pose), rtol=1e-10, atol=1e-10
                )


def test_ranges_by_hand():
    """A robot at (10, 20) facing +x in an empty 40 room sees the wall 30 ahead and 30/cos
    30 deg on the outer rays; a box ahead at x = 15 cuts the straight ray to 5."""
    wp, meta, segs, circs, _ = _hand_room()
    raw = np.zeros(7)
    R.sense(_world(wp, meta, segs, circs), 10.0, 20.0, 0.0, raw)
    a, b = 30 / math.cos(30 * DEG), 30 / math.cos(15 * DEG)
    np.testing.assert_allclose(raw[:5], [a, b, 30, b, a], rtol=1e-12)
    R.sense(_world(wp, meta, segs, circs), 10.0, 36.0, 0.0, raw)
    assert raw[4] == pytest.approx(4 / math.sin(30 * DEG))  # the top wall first
    assert raw[0] == pytest.approx(a)
    wp, meta, segs, circs, _ = _hand_room(polys=[_rect(15, 19, 16, 21)], circles=[(10, 25, 1)])
    R.sense(_world(wp, meta, segs, circs), 10.0, 20.0, 0.0, raw)
    assert raw[2] == pytest.approx(5.0)
    R.sense(_world(wp, meta, segs, circs), 10.0, 20.0, math.pi / 2, raw)
    assert raw[2] == pytest.approx(4.0)  # the circle's bottom at y = 24
    # a long bar along the ray, stored after a small box beyond it: its bounding circle
    # reaches past the box's hit, but its near end is hit first
    bar = _rect(12, 19.5, 30, 20.5)
    wp, meta, segs, circs, _ = _hand_room(polys=[_rect(20, 18, 22, 22), bar])
    R.sense(_world(wp, meta, segs, circs), 10.0, 20.0, 0.0, raw)
    assert raw[2] == pytest.approx(2.0)


def test_goal_distance_and_angle_by_hand():
    """psi = mod(phi - theta) counter-clockwise: goal to the left is pi/2, behind is pi,
    to the right 3 pi/2; the damaged sensor drops the mod."""
    wp, meta, segs, circs, _ = _hand_room(goal=(10.0, 20.0))
    raw = np.zeros(7)
    cases = [  # x, y, heading, distance, psi
        (10, 10, 0.0, 10, math.pi / 2),
        (10, 10, math.pi / 2, 10, 0.0),
        (15, 20, 0.0, 5, math.pi),
        (10, 25, 0.0, 5, 3 * math.pi / 2),
        (5, 20, 3 * math.pi / 2, 5, math.pi / 2),  # phi = 0: mod(-3 pi / 2) = pi / 2
    ]
    for x, y, h, dist, psi in cases:
        R.sense(_world(wp, meta, segs, circs), x, y, h, raw)
        assert raw[5] == pytest.approx(dist)
        assert raw[6] == pytest.approx(psi, abs=1e-12)
        assert 0 <= raw[6] < 2 * math.pi
    wp[R.W_DAMAGED] = 1.0
    R.sense(_world(wp, meta, segs, circs), 5, 20, 3 * math.pi / 2, raw)
    assert raw[6] == pytest.approx(-3 * math.pi / 2)
    R.sense(_world(wp, meta, segs, circs), 10, 10, 0.0, raw)
    assert raw[6] == pytest.approx(math.pi / 2)  # positive differences unchanged


# --------------------------------------------------------------------------------------------
# coding


def _sig(z):
    return 1 / (1 + math.exp(z))


def _encode(raw):
    out = np.zeros(26)
    R.encode(np.asarray(raw, dtype=float), out, R.ANGLE_CLAMPED)
    return out


def test_coding_at_hand_computed_points():
    """Ranges: w = 1.5, b = 4/3, 4, 20/3; goal distance: w = 0.8, b = 2.5 .. 22.5; angle
    halves: w = 12/pi, b = pi/6, pi/2, 5pi/6; every unit 1 / (1 + exp(w (x - b)))."""
    far = 1000.0
    inp = _encode([0.0, 8.0, far, 4.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(inp[0:3], [_sig(-2), _sig(-6), _sig(-10)], rtol=1e-12)
    np.testing.assert_allclose(inp[3:6], [_sig(10), _sig(6), _sig(2)], rtol=1e-12)
    assert np.all(inp[6:9] < 1e-250)
    np.testing.assert_allclose(inp[9:12], [_sig(4), 0.5, _sig(-4)], rtol=1e-12)
    np.testing.assert_allclose(inp[12:15], inp[0:3])
    np.testing.assert_allclose(inp[15:20], [_sig(-2), _sig(-6), _sig(-10), _sig(-14), _sig(-18)])
    inp = _encode([0, 0, 0, 0, 0, 25.0, 0])
    np.testing.assert_allclose(inp[15:20], [_sig(18), _sig(14), _sig(10), _sig(6), _sig(2)])
    # facing the goal: the six angle units are all small
    small = [_sig(10), _sig(6), _sig(2)]
    np.testing.assert_allclose(inp[20:23], small, rtol=1e-12)
    np.testing.assert_allclose(inp[23:26], small, rtol=1e-12)
    assert inp[20:26].max() < 0.12
    # goal straight behind: all six large
    inp = _encode([0, 0, 0, 0, 0, 0, math.pi])
    big = [_sig(-2), _sig(-6), _sig(-10)]
    np.testing.assert_allclose(inp[20:23], big, rtol=1e-12)
    np.testing.assert_allclose(inp[23:26], big, rtol=1e-12)
    assert inp[20:26].min() > 0.88
    # goal to the left (psi = pi/2): only the left half comes on
    inp = _encode([0, 0, 0, 0, 0, 0, math.pi / 2])
    np.testing.assert_allclose(inp[20:23], [_sig(4), 0.5, _sig(-4)], rtol=1e-12)
    np.testing.assert_allclose(inp[23:26], small, rtol=1e-12)
    # goal to the right (psi = 3pi/2): only the right half
    inp = _encode([0, 0, 0, 0, 0, 0, 3 * math.pi / 2])
    np.testing.assert_allclose(inp[20:23], small, rtol=1e-12)
    np.testing.assert_allclose(inp[23:26], [_sig(4), 0.5, _sig(-4)], rtol=1e-12)
    # damaged sensor: any psi < 0 reads as facing the goal
    for psi in (-0.1, -math.pi / 2, -math.pi, -6.2):
        np.testing.assert_allclose(_encode([0, 0, 0, 0, 0, 0, psi])[20:26], small * 2)


def test_coding_order_and_twin():
    """Sensor i owns inputs 3i..3i+2 (so changing one range changes only its three
    inputs), and the one-exp kernel equals the unit-by-unit formula on random values."""
    base = np.array([3.0, 3.0, 3.0, 3.0, 3.0, 10.0, 1.0])
    ref = _encode(base)
    for i in range(5):
        raw = base.copy()
        raw[i] = 0.5
        changed = np.nonzero(_encode(raw) != ref)[0]
        assert changed.tolist() == [3 * i, 3 * i + 1, 3 * i + 2]
    raw = base.copy()
    raw[5] = 2.0
    assert np.nonzero(_encode(raw) != ref)[0].tolist() == [15, 16, 17, 18, 19]
    gen = np.random.default_rng(0)
    for _ in range(2000):
        raw = np.concatenate(
            [gen.uniform(0, 60, 5), gen.uniform(0, 150, 1), gen.uniform(-2 * np.pi, 2 * np.pi, 1)]
        )
        out = _encode(raw)
        np.testing.assert_allclose(out, encode_np(raw), rtol=1e-12, atol=1e-15)
        assert np.all((out >= 0) & (out <= 1))


# --------------------------------------------------------------------------------------------
# room generation


def _check_room(wp, meta, segs, circs, bounds, pose, polygons: bool):
    size, gap = wp[R.W_SIZE], wp[R.W_GAP]
    rmax, rmin = wp[R.W_RMAX], wp[R.W_RMIN]
    nb = int(meta[R.M_NBOUNDS])
    assert nb == int(wp[R.W_NOBST]) and meta[R.M_CAPPED] == 0
    b = bounds[:nb]
    g = np.array([meta[R.M_GOAL_X], meta[R.M_GOAL_Y]])
    assert np.all((0 <= g) & (g <= size))
    # centres in [r_max + gap, size - r_max - gap], radii in [r_min, r_max]
    assert np.all((b[:, :2] >= rmax + gap - 1e-12) & (b[:, :2] <= size - rmax - gap + 1e-12))
    assert np.all((b[:, 2] >= rmin) & (b[:, 2] <= rmax))
    # spacing: at least gap between bounding circles, and from the goal
    d = np.hypot(b[:, None, 0] - b[None, :, 0], b[:, None, 1] - b[None, :, 1])
    iu = np.triu_indices(nb, 1)
    assert np.all(d[iu] - b[:, 2][iu[0]] - b[:, 2][iu[1]] >= gap - 1e-9)
    assert np.all(np.hypot(*(b[:, :2] - g).T) - b[:, 2] >= gap - 1e-9)
    assert np.all(b[:, :2] - b[:, 2:3] >= gap - 1e-9)
    assert np.all(b[:, :2] + b[:, 2:3] <= size - gap + 1e-9)
    # the start: more than gap from every circle and the walls; heading in [0, 2 pi)
    assert place_margin_np(wp, meta, bounds, pose[0], pose[1]) > 0
    assert 0 <= pose[2] < 2 * math.pi
    if not polygons:
        np.testing.assert_array_equal(circs[: int(meta[R.M_NCIRCS])], b)
        assert meta[R.M_NSEGS] == 0
        return
    assert meta[R.M_NCIRCS] == 0 and meta[R.M_NGROUPS] == nb
    for k, poly in enumerate(room_polygons(meta, segs)):
        cx, cy, r = b[k]
        assert len(poly) == 4  # steps below 2 pi / 3 never pass theta_0 + 2 pi
        np.testing.assert_allclose(np.hypot(poly[:, 0] - cx, poly[:, 1] - cy), r, rtol=1e-12)
        ang = np.arctan2(poly[:, 1] - cy, poly[:, 0] - cx)
        rel = np.diff(np.unwrap(ang))
        assert np.all((rel > 0) & (rel < 2 * math.pi / 3))  # counter-clockwise steps
        assert np.unwrap(ang)[-1] - np.unwrap(ang)[0] < 2 * math.pi
        theta0 = ang[0] % (2 * math.pi)
        assert theta0 <= math.pi + 1e-12
        e = np.roll(poly, -1, axis=0) - poly
        turns = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
        assert np.all(turns > 0)  # convex, counter-clockwise
        # edges close the polygon
        ends = segs[4 * k : 4 * k + 4]
        np.testing.assert_array_equal(ends[:, 2:], np.roll(ends[:, :2], -1, axis=0))


@pytest.mark.parametrize("size", [_EVERYDAY, _FULL])
def test_room_generator_guarantees(size):
    """3,000 training rooms, 300 circle-world rooms and 200 big rooms (everyday: 600, 60 and
    40) keep every rule of A.2.1: spacing, radii, convex polygons on their circles, an
    uncovered goal, a free start, and no attempts cap hit."""
    k = 1 if size == _FULL else 5
    for world, n, poly in (
        (R.RobotWorld(), 3000 // k, True),
        (R.RobotWorld(kind="circles"), 300 // k, False),
        (R.RobotWorld(kind="big"), 200 // k, True),
    ):
        wp = world.params_array()
        meta, segs, circs, bounds = world.new_room()
        rng = _rng.make_stream(7, R.ROOMS)
        pose = np.zeros(3)
        for _ in range(n):
            R.generate_room(R.World(wp, meta, segs, circs, bounds), rng, _body(pose))
            _check_room(wp, meta, segs, circs, bounds, pose, poly)


def test_room_distributions():
    """Goals spread over the whole room, centres over their allowed square, radii over
    [r_min, r_max], theta_0 over [0, pi] (loose bounds that a wrong range would break)."""
    world = R.RobotWorld()
    wp = world.params_array()
    meta, segs, circs, bounds = world.new_room()
    rng = _rng.make_stream(3, R.ROOMS)
    pose = np.zeros(3)
    goals, centres, radii, th0, starts = [], [], [], [], []
    for _ in range(2000):
        R.generate_room(R.World(wp, meta, segs, circs, bounds), rng, _body(pose))
        goals.append(meta[:2].copy())
        centres.append(bounds[:4, :2].copy())
        radii.append(bounds[:4, 2].copy())
        th0.append(np.arctan2(segs[0, 1] - bounds[0, 1], segs[0, 0] - bounds[0, 0]) % (2 * np.pi))
        starts.append(pose.copy())
    goals, centres, radii = np.array(goals), np.concatenate(centres), np.concatenate(radii)
    assert goals.min() < 0.5 and goals.max() > 39.5
    assert centres.min() < 7.2 and centres.max() > 32.8
    assert radii.min() < 2.6 and radii.max() > 4.9
    assert min(th0) < 0.05 and max(th0) > math.pi - 0.05 and max(th0) <= math.pi
    h = np.array(starts)[:, 2]
    assert h.min() < 0.05 and h.max() > 2 * math.pi - 0.05


def test_same_seed_same_rooms_and_stream_independence():
    """The same (seed, ROOMS) stream gives the same rooms even when trials of different
    lengths (moves and jumps drawing from EVENTS) run in between; other streams give other
    rooms."""
    world = R.RobotWorld(jump=True)
    wp = world.params_array()

    def rooms(seed, stream, play):
        meta, segs, circs, bounds = world.new_room()
        rng = _rng.make_stream(seed, stream)
        events = _rng.make_stream(seed, R.EVENTS)
        agent = _rng.make_stream(seed + 1, R.AGENT)
        pose = np.zeros(3)
        out = []
        for _ in range(30):
            R.generate_room(R.World(wp, meta, segs, circs, bounds), rng, _body(pose))
            out.append((meta[:2].copy(), segs[:16].copy(), pose.copy()))
            for _ in range(_rng.randint(agent, 40) if play else 0):
                if R.move(
                    R.World(wp, meta, segs, circs, bounds),
                    _body(pose),
                    _rng.randint(agent, 7),
                    events,
                ):
                    break
        return out

    a, b = rooms(5, R.ROOMS, False), rooms(5, R.ROOMS, True)
    for (g1, s1, p1), (g2, s2, p2) in zip(a, b, strict=True):
        np.testing.assert_array_equal(g1, g2)
        np.testing.assert_array_equal(s1, s2)
        np.testing.assert_array_equal(p1, p2)
    c = rooms(5, R.EVAL_ROOMS, False)
    assert not np.array_equal(a[0][0], c[0][0])
    d = rooms(6, R.ROOMS, False)
    assert not np.array_equal(a[0][0], d[0][0])


# --------------------------------------------------------------------------------------------
# dynamics


def _move(room, pose, action, rng=None):
    wp, meta, segs, circs, bounds = room
    pose = np.asarray(pose, dtype=float)
    out = R.move(
        R.World(wp, meta, segs, circs, bounds), _body(pose), action, rng or _rng.make_stream(0, 5)
    )
    return out, pose


def test_actions_turn_then_move():
    """a = 3m + k: k = 0 turns +15 deg (left), 2 turns -15 deg; m = 0 moves 0.9 along the
    new heading, m = 1 stays."""
    room = _hand_room()
    for a, dh, moves in [(0, 15, True), (1, 0, True), (2, -15, True), (3, 15, False),
                         (4, 0, False), (5, -15, False)]:  # fmt: skip
        out, pose = _move(room, [20.0, 20.0, math.radians(90)], a)
        h = math.radians(90 + dh)
        assert out == R.RUNNING
        assert pose[2] == pytest.approx(h)
        step = 0.9 if moves else 0.0
        assert pose[0] == pytest.approx(20 + step * math.cos(h))
        assert pose[1] == pytest.approx(20 + step * math.sin(h))
    out, pose = _move(room, [20.0, 20.0, math.radians(5)], 2)
    assert pose[2] == pytest.approx(math.radians(350))  # headings wrap into [0, 2 pi)


def test_goal_is_tested_before_crash():
    """A forward move that ends within 1 of the goal is GOAL even though a wall 1 ahead
    would crash it; without the goal the same move crashes and the robot does not move."""
    wall = [_rect(11, 5, 12, 15)]
    for crash in ("forward", "proximity"):
        room = _hand_room(goal=(11.5, 10.0), polys=wall, crash=crash)
        out, pose = _move(room, [10.0, 10.0, 0.0], 1)
        assert out == R.GOAL
        assert pose[0] == pytest.approx(10.9)
        room = _hand_room(goal=(30.0, 30.0), polys=wall, crash=crash)
        out, pose = _move(room, [10.0, 10.0, 0.0], 1)
        assert out == R.CRASH
        if crash == "forward":
            np.testing.assert_array_equal(pose, [10.0, 10.0, 0.0])
        else:
            assert pose[0] == pytest.approx(10.9)


def test_forward_and_proximity_crashes():
    """A side-swipe (moving parallel to a wall 0.7 beside the path) crashes only in the
    proximity mode; in the forward mode a move crashes exactly when the range ahead is
    below d + 1 = 1.9."""
    side = [_rect(5, 10.7, 25, 12)]
    out, _ = _move(_hand_room(polys=side), [10.0, 10.0, 0.0], 1)
    assert out == R.RUNNING
    out, pose = _move(_hand_room(polys=side, crash="proximity"), [10.0, 10.0, 0.0], 1)
    assert out == R.CRASH and pose[0] == pytest.approx(10.9)
    wall = _rect(20, 5, 22, 15)
    for x, expect in [(18.05, R.RUNNING), (18.15, R.CRASH), (19.5, R.CRASH)]:
        out, pose = _move(_hand_room(polys=[wall]), [x, 10.0, 0.0], 1)
        assert out == expect, x
        assert pose[0] == pytest.approx(x + 0.9 if expect == R.RUNNING else x)
    # the walls of the room count too, in both modes
    out, _ = _move(_hand_room(), [38.5, 20.0, 0.0], 1)
    assert out == R.CRASH
    out, _ = _move(_hand_room(crash="proximity"), [20.0, 0.8, 0.0], 1)
    assert out == R.CRASH  # the floor 0.8 beside the path
    # a circle straight ahead
    out, _ = _move(_hand_room(circles=[(22, 10, 1)]), [19.5, 10.0, 0.0], 1)
    assert out == R.CRASH


def test_turning_on_the_spot_never_crashes_in_forward_mode():
    """Actions 3-5 never crash in the forward mode, even next to walls and obstacles,
    while forward moves there do; in the proximity mode the same spots are crashes."""
    world = R.RobotWorld(crash="forward")
    crashes = 0
    for seed in range(200):
        wp, meta, segs, circs, bounds, pose, _ = _room(world, seed)
        # walk straight until the forward test stops the robot: it stands before a wall
        for _ in range(200):
            out = R.move(
                R.World(wp, meta, segs, circs, bounds), _body(pose), 1, _rng.make_stream(0, 5)
            )
            if out != R.RUNNING:
                break
        if out != R.CRASH:
            continue
        crashes += 1
        for a in (3, 4, 5):
            for _ in range(24):
                assert R.move(
                    R.World(wp, meta, segs, circs, bounds), _body(pose), a, _rng.make_stream(0, 5)
                ) in (
                    R.RUNNING,
                    R.GOAL,
                )
    assert crashes > 100


@pytest.mark.parametrize("size", [_EVERYDAY, _FULL])
def test_move_matches_numpy_twin(size):
    """Random trajectories in 150 rooms (everyday: 50) of each crash mode (every action, the
    jump, both crash modes, damaged sensor) give the same outcomes and poses as the
    plain-NumPy move (same streams)."""
    n_rooms = 150 if size == _FULL else 50
    for crash in ("forward", "proximity"):
        world = R.RobotWorld(crash=crash, jump=True, damaged=crash == "proximity")
        wp = world.params_array()
        meta, segs, circs, bounds = world.new_room()
        rooms = _rng.make_stream(11, R.ROOMS)
        events = _rng.make_stream(11, R.EVENTS)
        py_events = _rng.PyStream(events.copy())
        agent = np.random.default_rng(1)
        pose = np.zeros(3)
        n_out = np.zeros(3, dtype=int)
        for _ in range(n_rooms):
            R.generate_room(R.World(wp, meta, segs, circs, bounds), rooms, _body(pose))
            ref = pose.copy()
            for _t in range(200):
                a = int(agent.integers(7))
                out = R.move(R.World(wp, meta, segs, circs, bounds), _body(pose), a, events)
                ref_out = move_np(wp, meta, segs, circs, bounds, ref, a, py_events)
                assert out == ref_out
                np.testing.assert_allclose(pose, ref, rtol=0, atol=1e-9)
                if out != R.RUNNING:
                    n_out[out] += 1
                    break
        assert n_out[R.CRASH] > n_rooms // 3 and n_out[R.GOAL] > 0


def test_jump_lands_on_a_free_place():
    """The jump action puts the robot more than gap from every bounding circle and wall,
    keeps its heading, never crashes in the forward mode, and draws only from the stream it
    is given."""
    world = R.RobotWorld(jump=True)
    wp, meta, segs, circs, bounds, pose, rooms = _room(world, 2)
    events = _rng.make_stream(2, R.EVENTS)
    rooms_before = rooms.copy()
    spots = set()
    for _ in range(500):
        h = pose[2]
        out = R.move(R.World(wp, meta, segs, circs, bounds), _body(pose), R.JUMP, events)
        assert out in (R.RUNNING, R.GOAL)
        if out == R.GOAL:
            assert math.hypot(pose[0] - meta[0], pose[1] - meta[1]) <= 1
        assert place_margin_np(wp, meta, bounds, pose[0], pose[1]) > 0
        assert clearance_np(wp, meta, segs, circs, pose[0], pose[1])[0] > wp[R.W_GAP]
        assert pose[2] == h
        spots.add((round(pose[0], 6), round(pose[1], 6)))
    assert len(spots) == 500
    np.testing.assert_array_equal(rooms, rooms_before)


def test_attempts_cap():
    """A room too crowded for its obstacles keeps those it could place and says so in
    M_CAPPED; a free place that cannot exist gives the best candidate and counts the cap."""
    world = R.RobotWorld(size=20, r_max=7.9, r_min=7.5, n_obstacles=10, gap=0.1)
    wp = world.params_array()
    wp[R.W_TRIES] = 200
    meta, segs, circs, bounds = world.new_room()
    pose = np.zeros(3)
    R.generate_room(R.World(wp, meta, segs, circs, bounds), _rng.make_stream(0, 0), _body(pose))
    assert meta[R.M_NBOUNDS] < 10 and meta[R.M_CAPPED] == 1
    bounds[0] = (10, 10, 30)  # covers the room
    meta[R.M_NBOUNDS] = 1
    meta[R.M_CAPPED] = 0
    assert not R.free_place(_world(wp, meta, bounds=bounds), _rng.make_stream(0, 0), pose)
    assert meta[R.M_CAPPED] == 1 and 0 <= pose[0] <= 20


def test_final_payoffs():
    """GOAL 1; CRASH 0.5 exp(-2 d_goal / size); TIMEOUT that + 0.3; RUNNING 0."""
    wp, meta, *_ = _hand_room(goal=(10.0, 10.0))
    pose = np.array([13.0, 14.0, 0.0])  # 5 from the goal
    crash = 0.5 * math.exp(-2 * 5 / 40)
    assert R.final_payoff(_world(wp, meta), _body(pose), R.GOAL) == 1.0
    assert R.final_payoff(_world(wp, meta), _body(pose), R.CRASH) == pytest.approx(crash, rel=1e-14)
    assert R.final_payoff(_world(wp, meta), _body(pose), R.TIMEOUT) == pytest.approx(
        crash + 0.3, rel=1e-14
    )
    assert R.final_payoff(_world(wp, meta), _body(pose), R.RUNNING) == 0.0
    for o in (R.GOAL, R.CRASH, R.TIMEOUT, R.RUNNING):
        assert R.final_payoff(_world(wp, meta), _body(pose), o) == pytest.approx(
            final_payoff_py(wp, meta, pose, o)
        )


def test_new_goal_avoids_bounding_circles():
    world = R.RobotWorld()
    wp, meta, segs, circs, bounds, pose, _ = _room(world, 4)
    rng = _rng.make_stream(4, R.EVENTS)
    for _ in range(300):
        assert R.new_goal(_world(wp, meta, bounds=bounds), rng)
        g = meta[:2]
        assert np.all((0 <= g) & (g <= 40))
        assert np.all(np.hypot(*(bounds[:4, :2] - g).T) > bounds[:4, 2])


# --------------------------------------------------------------------------------------------
# options


def test_world_defaults_and_params():
    w = R.RobotWorld()
    assert (w.size, w.gap, w.r_max, w.r_min, w.n_obstacles) == (40, 2, 5, 2.5, 4)
    assert w.n_actions == 6 and R.RobotWorld(jump=True).n_actions == 7
    c = R.RobotWorld(kind="circles")
    assert (c.size, c.r_max, c.n_obstacles) == (100, 10, 29)
    wp = R.RobotWorld(crash="proximity", damaged=True).params_array()
    assert wp.shape == (R.WP_LEN,)
    assert wp[R.W_CRASH] == R.CRASH_PROXIMITY and wp[R.W_DAMAGED] == 1 and wp[R.W_D] == 0.9
    assert wp[R.W_KIND] == R.TRAINING and c.params_array()[R.W_KIND] == R.CIRCLES
    assert R.RobotWorld(**w.to_dict()) == w
    assert R.RobotWorld(**R.RobotWorld(kind="big", size=80).to_dict()).size == 80


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"kind": "maze"}, "kind"),
        ({"crash": "sideways"}, "crash"),
        ({"damaged": "yes"}, "damaged"),
        ({"jump": 1}, "jump"),
        ({"max_steps": 0}, "max_steps"),
        ({"max_steps": 2.5}, "max_steps"),
        ({"size": 2}, "size"),
        ({"gap": 0}, "gap"),
        ({"gap": -1}, "gap"),
        ({"r_max": 20}, "r_max"),
        ({"r_min": 6}, "r_min"),
        ({"r_min": 0}, "r_min"),
        ({"n_obstacles": 101}, "n_obstacles"),
        ({"n_obstacles": -1}, "n_obstacles"),
        ({"room_file": "corridor"}, "room_file"),
        ({"kind": "file"}, "room_file"),
        ({"kind": "file", "room_file": "corridor", "r_max": 3}, "r_max"),
        ({"kind": "file", "room_file": "corridor", "size": 50}, "size"),
    ],
)
def test_bad_world_options_name_the_field(kw, field):
    with pytest.raises(ConfigError, match=field):
        R.RobotWorld(**kw)
