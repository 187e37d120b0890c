"""The readings of the robot world that the thesis leaves open (issue 12): the crash test
(forward, proximity, obstacles, swept, rays; the radius) and the goal angle's coding
(clamped, branch, unclamped, literal), each checked at hand-placed cases that tell it
apart from the others, and against the NumPy twin over random rooms and moves."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sarsalab import _rng
from sarsalab.envs import robot as R
from sarsalab.reference.robot import (
    angle_halves_py,
    encode_np,
    inside_solid,
    move_np,
    move_real_np,
)
from sarsalab.validation import ConfigError

RUNNING, GOAL, CRASH = R.RUNNING, R.GOAL, R.CRASH
MODES = R.CRASH_MODES


def _room(crash, radius=1.0, rects=(), goal=(2.0, 38.0)):
    """A 40 x 40 room with axis-aligned rectangular obstacles ``(x0, y0, x1, y1)``."""
    world = R.RobotWorld(crash=crash, crash_radius=radius, n_obstacles=0)
    w = world.arrays()
    meta, segs = w.meta, w.segs
    meta[R.M_GOAL_X], meta[R.M_GOAL_Y] = goal
    ns = 0
    for g, (x0, y0, x1, y1) in enumerate(rects):
        poly = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
        for i in range(4):
            segs[ns] = [*poly[i], *poly[(i + 1) % 4]]
            ns += 1
        base = R.M_GROUPS + 4 * g
        meta[base : base + 4] = [(x0 + x1) / 2, (y0 + y1) / 2, math.hypot(x1 - x0, y1 - y0), ns]
    meta[R.M_NSEGS], meta[R.M_NGROUPS] = ns, len(rects)
    return w


def _step(w, x, y, heading, action):
    body = R.Body(np.array([x, y, heading]), np.zeros(R.N_RAW))
    out = R.move(w, body, action, _rng.make_stream(0, R.EVENTS))
    return out, body.pose


FORWARD, LEFT_STAY, RIGHT_STAY = 1, 3, 5  # straight on, turn +15 and stay, turn -15 and stay


# --------------------------------------------------------------------------------------------
# the crash test: hand-placed cases


@pytest.mark.parametrize(
    "mode, want",
    [("forward", RUNNING), ("proximity", CRASH), ("obstacles", RUNNING), ("swept", RUNNING),
     ("rays", RUNNING)],
)  # fmt: skip
def test_wall_beside_the_path(mode, want):
    """Moving east 0.8 above the bottom wall: only proximity counts a wall beside the
    robot; the -30 degree ray reaches it at 0.8 / sin 30 = 1.6, beyond the radius."""
    out, pose = _step(_room(mode), 10.0, 0.8, 0.0, FORWARD)
    assert out == want
    np.testing.assert_allclose(pose[:2], [10.9, 0.8])


@pytest.mark.parametrize(
    "mode, radius, want",
    [("forward", 1.0, RUNNING), ("proximity", 1.0, CRASH), ("obstacles", 1.0, CRASH),
     ("obstacles", 0.75, RUNNING), ("swept", 1.0, CRASH), ("swept", 0.75, RUNNING),
     ("rays", 1.0, RUNNING)],
)  # fmt: skip
def test_obstacle_edge_beside_the_path(mode, radius, want):
    """An obstacle's edge 0.8 below the path: within a radius of 1, not of 0.75; the rays
    and the forward test do not see it."""
    w = _room(mode, radius, rects=[(5.0, 15.0, 15.0, 19.2)])
    out, pose = _step(w, 10.0, 20.0, 0.0, FORWARD)
    assert out == want
    np.testing.assert_allclose(pose[:2], [10.9, 20.0])


@pytest.mark.parametrize(
    "mode, want",
    [("forward", RUNNING), ("proximity", RUNNING), ("obstacles", RUNNING), ("swept", CRASH),
     ("rays", RUNNING)],
)  # fmt: skip
def test_passing_a_corner(mode, want):
    """A post above the middle of the move, 0.45 from the path and 0.60 from both of its
    ends: with a radius of 0.5 only the swept segment comes within it."""
    w = _room(mode, 0.5, rects=[(10.4, 20.45, 10.5, 21.5)])
    out, _ = _step(w, 10.0, 20.0, 0.0, FORWARD)
    assert out == want


@pytest.mark.parametrize(
    "mode, want",
    [("forward", RUNNING), ("proximity", CRASH), ("obstacles", RUNNING), ("swept", RUNNING),
     ("rays", CRASH)],
)  # fmt: skip
def test_turning_on_the_spot_towards_a_wall(mode, want):
    """0.9 from the east wall, turning from 15 degrees to 0 without moving: the ray ahead
    at the new pose reads 0.9 (rays crash: section 4.4.5's "the robot may turn and hit
    it"); obstacles and swept ignore walls inside the room; forward never crashes on a
    turn."""
    out, pose = _step(_room(mode), 39.1, 20.0, math.radians(15.0), RIGHT_STAY)
    assert out == want
    np.testing.assert_allclose(pose, [39.1, 20.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("mode", MODES)
def test_leaving_the_room_is_a_crash_in_every_reading(mode):
    """0.5 from the east wall, moving 0.9 east: every reading crashes; the forward robot
    stays where it was, the others stand where the move ended."""
    out, pose = _step(_room(mode), 39.5, 20.0, 0.0, FORWARD)
    assert out == CRASH
    assert pose[0] == pytest.approx(39.5 if mode == "forward" else 40.4)


@pytest.mark.parametrize("mode", ["obstacles", "swept"])
def test_walls_within_the_radius_count_only_on_leaving(mode):
    w = _room(mode)
    out, pose = _step(w, 39.3, 20.0, math.pi / 2, FORWARD)  # 0.7 from the wall, inside
    assert out == RUNNING and pose[1] == pytest.approx(20.9)


def test_goal_before_crash_in_every_reading():
    for mode in MODES:
        w = _room(mode, rects=[(5.0, 15.0, 15.0, 19.2)], goal=(10.9, 20.0))
        out, _ = _step(w, 10.0, 20.0, 0.0, FORWARD)
        assert out == GOAL, mode


def test_move_real_uses_the_same_readings():
    """A real-valued step is tested the same way (the edge beside the path)."""
    for mode, want in (("proximity", CRASH), ("obstacles", CRASH), ("rays", RUNNING)):
        w = _room(mode, rects=[(5.0, 15.0, 15.0, 19.2)])
        body = R.Body(np.array([10.0, 20.0, 0.0]), np.zeros(R.N_RAW))
        assert R.move_real(w, body, 0.0, 0.5, None) == want, mode


def test_options_are_validated():
    with pytest.raises(ConfigError, match="crash modes"):
        R.RobotWorld(crash="sideways")
    with pytest.raises(ConfigError, match="crash_radius"):
        R.RobotWorld(crash_radius=0.0)
    with pytest.raises(ConfigError, match="angle codings"):
        R.RobotWorld(angle_coding="mod")
    w = R.RobotWorld(crash="swept", crash_radius=0.75, angle_coding="branch")
    assert R.RobotWorld(**w.to_dict()) == w
    wp = w.params_array()
    assert wp[R.W_CRASH] == R.CRASH_SWEPT and wp[R.W_CRASH_R] == 0.75
    assert wp[R.W_CODING] == R.ANGLE_BRANCH


# --------------------------------------------------------------------------------------------
# the crash test against the NumPy twin, over random rooms and moves


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("radius", [0.5, 1.0])
def test_every_reading_matches_the_numpy_twin(mode, radius):
    """500 random steps (discrete and real-valued) from random free places in training
    rooms: the same outcome and the same pose as :func:`move_np` / :func:`move_real_np`."""
    world = R.RobotWorld(crash=mode, crash_radius=radius)
    w = world.arrays()
    wp, meta, segs, circs, bounds = w
    rooms = _rng.make_stream(7, R.ROOMS)
    events = _rng.make_stream(7, R.EVENTS)  # not drawn: the jump is not among the actions
    rs = np.random.default_rng(11)
    body = R.new_body()
    seen = set()
    for k in range(500):
        if k % 25 == 0:
            R.generate_room(w, rooms, body)
        pose = body.pose
        # half the time a spot within 2.5 of an obstacle or wall, where the readings differ
        while k % 2:
            pose[0], pose[1] = rs.uniform(0.3, 39.7, 2)
            c = R.clearance(wp[R.W_SIZE], meta, segs, circs, pose[0], pose[1])
            if 0.05 < c < 2.5 and not inside_solid(wp, meta, segs, circs, pose[:1], pose[1:2])[0]:
                break
        pose[2] = rs.uniform(0, 2 * math.pi)
        ref = pose.copy()
        if k % 3:
            a = int(rs.integers(6))
            out = R.move(w, body, a, events)
            want = move_np(wp, meta, segs, circs, bounds, ref, a, None)
        else:
            turn, speed = rs.uniform(-0.3, 0.3), rs.uniform(0, 0.9)
            out = R.move_real(w, body, turn, speed, None)
            want = move_real_np(wp, meta, segs, circs, bounds, ref, turn, speed)
        assert out == want, (k, mode, ref)
        np.testing.assert_allclose(body.pose, ref, atol=1e-9)
        seen.add(int(out))
    assert CRASH in seen and RUNNING in seen


# --------------------------------------------------------------------------------------------
# the goal angle's coding


def _units(u):
    """Eq. A.4 (NOTES.md's 'on when small' reading) for N = 3, r = pi, by hand."""
    w = 4 * 3 / math.pi
    b = [(2 * n - 1) * math.pi / 6 for n in (1, 2, 3)]
    return [1.0 / (1.0 + math.exp(min(w * (u - b_n), 700.0))) for b_n in b]


PI = math.pi
#: psi -> (u_left, u_right) for each coding, computed from the docstring's table by hand
HAND = {
    "clamped": {0.5: (PI - 0.5, PI), 4.0: (PI, 4.0 - PI), PI: (0.0, 0.0), -0.5: (PI, PI),
                -3.0: (PI, PI), 5.9: (PI, 5.9 - PI)},
    "branch": {0.5: (PI - 0.5, PI), 4.0: (PI, 4.0 - PI), PI: (0.0, 0.0), -0.5: (PI + 0.5, PI),
               -3.0: (PI + 3.0, PI), 5.9: (PI, 5.9 - PI)},
    "unclamped": {0.5: (PI - 0.5, PI), 4.0: (PI, 4.0 - PI), PI: (0.0, 0.0),
                  -0.5: (PI + 0.5, -0.5 - PI), -3.0: (PI + 3.0, -3.0 - PI), 5.9: (PI, 5.9 - PI)},
    "literal": {0.5: (PI - 0.5, 0.5 - PI), 4.0: (PI - 4.0, 4.0 - PI), PI: (0.0, 0.0),
                -0.5: (PI + 0.5, -0.5 - PI), -3.0: (PI + 3.0, -3.0 - PI),
                5.9: (PI - 5.9, 5.9 - PI)},
}  # fmt: skip


@pytest.mark.parametrize("coding", R.ANGLE_CODINGS)
@pytest.mark.parametrize("psi", sorted(HAND["clamped"]))
def test_angle_coding_at_hand_computed_angles(coding, psi):
    u_left, u_right = HAND[coding][psi]
    assert angle_halves_py(psi, coding) == pytest.approx((u_left, u_right), abs=1e-15)
    raw = np.array([5.0, 5.0, 5.0, 5.0, 5.0, 10.0, psi])
    out = np.zeros(R.N_INPUTS)
    R.encode(raw, out, R.ANGLE_CODINGS.index(coding))
    np.testing.assert_allclose(out[20:23], _units(u_left), rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(out[23:26], _units(u_right), rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(out, encode_np(raw, coding), rtol=1e-12, atol=1e-300)


def test_the_readings_differ_where_they_should():
    """For the normal sensor (psi in [0, 2 pi)) clamped, branch and unclamped code every
    angle alike and literal does not; for the damaged sensor's psi < 0 all four differ:
    clamped reads it exactly as facing the goal, branch 'very similar', unclamped and
    literal with the right half on."""
    out = np.zeros((4, R.N_INPUTS))
    raw = np.array([5.0, 5.0, 5.0, 5.0, 5.0, 10.0, 0.0])
    for psi in np.random.default_rng(3).uniform(0.0, 2 * math.pi, 200):
        raw[6] = psi
        for c in range(4):
            R.encode(raw, out[c], c)
        assert np.array_equal(out[0], out[1]) and np.array_equal(out[0], out[2])
    assert not np.array_equal(out[0], out[3])
    facing = np.zeros(R.N_INPUTS)
    raw[6] = 0.0
    R.encode(raw, facing, R.ANGLE_CLAMPED)
    raw[6] = -0.4
    for c in range(4):
        R.encode(raw, out[c], c)
    assert np.array_equal(out[0][20:], facing[20:])  # clamped: exactly facing the goal
    assert not np.array_equal(out[1][20:], facing[20:])
    # branch: very similar (no unit on, each at most what facing the goal gives)
    assert (out[1][20:] <= facing[20:]).all() and np.abs(out[1][20:] - facing[20:]).max() < 0.1
    assert out[2][23:].min() > 0.99 and out[3][23:].min() > 0.99  # right half on


def test_damaged_sensor_with_each_coding_through_observe():
    """observe codes the angle the world's way: a world with angle_coding 'branch' and
    the damaged sensor gives encode(..., ANGLE_BRANCH) of the raw sensors."""
    world = R.RobotWorld(damaged=True, angle_coding="branch")
    w = world.arrays()
    body = R.new_body()
    rooms = _rng.make_stream(2, R.ROOMS)
    x = np.zeros(R.N_INPUTS)
    want = np.zeros(R.N_INPUTS)
    negative = 0
    for _ in range(200):
        R.generate_room(w, rooms, body)
        R.observe(w, body, x)
        R.encode(body.raw, want, R.ANGLE_BRANCH)
        assert np.array_equal(x, want)
        negative += body.raw[R.R_GOAL_ANGLE] < 0
    assert negative > 50


def test_the_default_crash_test_is_named_once_per_layer():
    """The experiment layer's copy of the default crash test (it does not import the
    compiled world) is the world's own, and a world dict without ``crash`` (every run and
    file made before the crash test was an option) loads with the reading it was made
    with, not today's default."""
    from sarsalab.envs.robot.layout import CRASH_DEFAULT, CRASH_LEGACY
    from sarsalab.experiments import chapter4

    assert chapter4.CRASH_DEFAULT == CRASH_DEFAULT == R.RobotWorld().crash
    assert chapter4.READINGS["crash"] == CRASH_DEFAULT
    old = R.RobotWorld(crash="proximity").to_dict()
    del old["crash"]
    assert R.RobotWorld.from_dict(old).crash == CRASH_LEGACY != CRASH_DEFAULT
    assert R.RobotWorld.from_dict({"crash": "swept"}).crash == "swept"
    # the same for the radius and the coding (issue 24's winner is neither legacy value)
    from sarsalab.envs.robot.layout import (
        ANGLE_DEFAULT,
        ANGLE_LEGACY,
        CRASH_RADIUS_DEFAULT,
        CRASH_RADIUS_LEGACY,
    )

    assert chapter4.READINGS["crash_radius"] == CRASH_RADIUS_DEFAULT == R.RobotWorld().crash_radius
    assert chapter4.READINGS["angle_coding"] == ANGLE_DEFAULT == R.RobotWorld().angle_coding
    assert chapter4.LEGACY["crash_radius"] == CRASH_RADIUS_LEGACY != CRASH_RADIUS_DEFAULT
    assert chapter4.LEGACY["angle_coding"] == ANGLE_LEGACY != ANGLE_DEFAULT
    del old["crash_radius"], old["angle_coding"]
    back = R.RobotWorld.from_dict(old)
    assert (back.crash_radius, back.angle_coding) == (CRASH_RADIUS_LEGACY, ANGLE_LEGACY)
