"""Tests for the real-valued robot tasks of chapter 5 (sarsalab.envs.robot.move_real, the
``task`` option, action_bounds and the Gymnasium Box action spaces): the kernel against its
NumPy twin, the discrete move as the real one bit for bit (and unchanged from chapter 4),
the bounds, goal before crash and both crash modes, validation, and the env checker."""

from __future__ import annotations

import hashlib
import math
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sarsalab.envs  # noqa: F401  (registers the environments)
from robot_records import body as _body
from sarsalab import _rng
from sarsalab.envs import robot as R
from sarsalab.envs.robot.gym_env import RobotEnv
from sarsalab.reference.robot import clearance_np, move_real_np, sense_np
from sarsalab.validation import ConfigError

DEG = math.pi / 180

#: sha256 of the discrete ``move``'s outcomes and poses in :func:`_move_fingerprint`,
#: recorded with chapter 4's ``move`` before ``move_real`` existed (commit e46ad2b)
CHAPTER4_MOVE_SHA = "432b8bea2ecdc8e534cef85e148b915baf2b218f567106102fdf66494e96dc47"


def _rooms(kind: str, crash: str, n: int, seed: int = 7, **kw):
    """``n`` generated rooms of one kind: (wp, meta, segs, circs, bounds) each (copies)."""
    world = R.RobotWorld(kind=kind, crash=crash, **{"crash_radius": 1.0, **kw})
    wp = world.params_array()
    meta, segs, circs, bounds = world.new_room()
    pose = np.zeros(3)
    rng = _rng.make_stream(seed, R.ROOMS)
    for _ in range(n):
        R.generate_room(R.World(wp, meta, segs, circs, bounds), rng, _body(pose))
        yield wp, meta.copy(), segs.copy(), circs.copy(), bounds.copy()


def _poses(rs, meta, size, n):
    """Random poses, every third one within 2 of the goal (so that goals happen)."""
    g = np.array([meta[R.M_GOAL_X], meta[R.M_GOAL_Y]])
    for i in range(n):
        xy = g + rs.uniform(-2.0, 2.0, 2) if i % 3 == 0 else rs.uniform(0.5, size - 0.5, 2)
        yield np.array([*xy, rs.uniform(0.0, 2 * math.pi)])


def _move_fingerprint(n_rooms=40, n_poses=60) -> tuple[str, np.ndarray]:
    """sha256 over ``move``'s outcome and pose for all seven actions from many poses in
    training and circle rooms, both crash modes; and the outcome counts."""
    h = hashlib.sha256()
    counts = np.zeros(3, dtype=int)
    rs = np.random.default_rng(12345)
    for crash in ("forward", "proximity"):
        for kind in ("training", "circles"):
            world = R.RobotWorld(kind=kind, crash=crash, jump=True, crash_radius=1.0)
            wp = world.params_array()
            meta, segs, circs, bounds = world.new_room()
            pose = np.zeros(3)
            rng = _rng.make_stream(7, R.ROOMS)
            ev = _rng.make_stream(7, R.EVENTS)
            for _ in range(n_rooms):
                R.generate_room(R.World(wp, meta, segs, circs, bounds), rng, _body(pose))
                for p0 in _poses(rs, meta, world.size, n_poses):
                    for a in range(7):
                        p = p0.copy()
                        out = R.move(R.World(wp, meta, segs, circs, bounds), _body(p), a, ev)
                        counts[out] += 1
                        h.update(np.int64(out).tobytes())
                        h.update(p.tobytes())
    return h.hexdigest(), counts


# --------------------------------------------------------------------------------------------
# the discrete move: unchanged, and the real move with the six actions' values


def test_discrete_move_unchanged_from_chapter4():
    """``move`` gives chapter 4's numbers bit for bit (all seven actions, both crash modes,
    training and circle rooms; goals, crashes and running steps all occur)."""
    sha, counts = _move_fingerprint()
    assert counts.min() > 500, counts
    assert sha == CHAPTER4_MOVE_SHA


@pytest.mark.parametrize("crash", R.CRASH_MODES)
@pytest.mark.parametrize("kind", ["training", "circles"])
def test_move_is_move_real_for_the_six_actions(kind, crash):
    """move(a) == move_real(TURN * (1 - a % 3), d if a < 3 else 0), outcome and pose bit
    for bit, on many random poses and rooms."""
    rs = np.random.default_rng(5)
    ev = _rng.make_stream(0, R.EVENTS)
    counts = np.zeros(3, dtype=int)
    for wp, meta, segs, circs, bounds in _rooms(kind, crash, 30):
        for p0 in _poses(rs, meta, wp[R.W_SIZE], 50):
            for a in range(R.N_MOVES):
                turn = (15.0, 0.0, -15.0)[a % 3] * DEG
                speed = R.D_MOVE if a < 3 else 0.0
                p1, p2 = p0.copy(), p0.copy()
                o1 = R.move(R.World(wp, meta, segs, circs, bounds), _body(p1), a, ev)
                o2 = R.move_real(R.World(wp, meta, segs, circs, bounds), _body(p2), turn, speed, ev)
                assert o1 == o2
                assert p1.tobytes() == p2.tobytes()
                counts[o1] += 1
    assert counts.min() > 50, counts


# --------------------------------------------------------------------------------------------
# move_real against its twin


@pytest.mark.parametrize("crash", R.CRASH_MODES)
def test_move_real_matches_numpy_twin(crash):
    """Random real actions, some outside the bounds (clipped by both), from random poses in
    training and circle rooms: same outcome, same pose to 1e-9."""
    rs = np.random.default_rng(11)
    counts = np.zeros(3, dtype=int)
    for kind in ("training", "circles"):
        for wp, meta, segs, circs, bounds in _rooms(kind, crash, 15, seed=3):
            for p0 in _poses(rs, meta, wp[R.W_SIZE], 40):
                turn = rs.uniform(-25.0, 25.0) * DEG
                speed = rs.uniform(-0.3, 1.3)
                p1, p2 = p0.copy(), p0.copy()
                o1 = R.move_real(
                    R.World(wp, meta, segs, circs, bounds), _body(p1), turn, speed, None
                )
                o2 = move_real_np(wp, meta, segs, circs, bounds, p2, turn, speed)
                assert o1 == o2
                np.testing.assert_allclose(p1, p2, rtol=0, atol=1e-9)
                counts[o1] += 1
    assert counts.min() > 20, counts


def test_move_real_clips_turn_and_speed():
    """Turns beyond 15 degrees and speeds outside [0, d] act as the limits."""
    wp, meta, segs, circs, bounds = next(_rooms("training", "forward", 1, n_obstacles=0))
    meta[R.M_GOAL_X] = meta[R.M_GOAL_Y] = 39.0
    for turn, speed, want_turn, want_speed in [
        (1.0, 5.0, R.TURN_MAX, R.D_MOVE),
        (-1.0, -2.0, -R.TURN_MAX, 0.0),
        (0.1, 0.4, 0.1, 0.4),
    ]:
        p = np.array([10.0, 10.0, 1.0])
        out = R.move_real(R.World(wp, meta, segs, circs, bounds), _body(p), turn, speed, None)
        assert out == R.RUNNING
        h = 1.0 + want_turn
        np.testing.assert_allclose(
            p, [10 + want_speed * math.cos(h), 10 + want_speed * math.sin(h), h], atol=1e-12
        )
    assert R.TURN_MAX == math.radians(15.0)


# --------------------------------------------------------------------------------------------
# goal before crash, the two crash modes


def _wall_room(crash):
    """An empty 40 x 40 room, goal far away at (35, 35)."""
    wp, meta, segs, circs, bounds = next(_rooms("training", crash, 1, n_obstacles=0))
    meta[R.M_GOAL_X], meta[R.M_GOAL_Y] = 35.0, 35.0
    return wp, meta, segs, circs, bounds


@pytest.mark.parametrize("crash", R.CRASH_MODES)
def test_goal_before_crash(crash):
    """An end position within the goal radius is GOAL even right against a wall."""
    wp, meta, segs, circs, bounds = _wall_room(crash)
    meta[R.M_GOAL_X], meta[R.M_GOAL_Y] = 0.4, 20.0  # the goal almost on the left wall
    p = np.array([1.0, 20.0, math.pi])
    assert sense_np(wp, meta, segs, circs, 1.0, 20.0, math.pi)[2] < 0.5 + wp[R.W_CRASH_R]
    out = R.move_real(R.World(wp, meta, segs, circs, bounds), _body(p), 0.0, 0.5, None)
    assert out == R.GOAL
    np.testing.assert_allclose(p[:2], [0.5, 20.0], atol=1e-12)


def test_forward_crash_depends_on_speed():
    """Forward mode, the left wall straight ahead: a move crashes when the range ahead is
    below speed + 1, so from x = 1.8 speed 0.9 (needs 1.9) crashes without moving (the new
    heading kept) while a slow 0.7 (needs 1.7) runs; from x = 1.5, 0.6 crashes and 0.4
    runs; from 2.5 the full speed d runs."""
    wp, meta, segs, circs, bounds = _wall_room("forward")
    for x, speed, want in [(2.5, 0.9, R.RUNNING), (1.8, 0.9, R.CRASH), (1.8, 0.7, R.RUNNING),
                           (1.5, 0.6, R.CRASH), (1.5, 0.4, R.RUNNING)]:  # fmt: skip
        p = np.array([x, 20.0, math.pi + 0.05])
        out = R.move_real(R.World(wp, meta, segs, circs, bounds), _body(p), -0.05, speed, None)
        assert out == want, (x, speed)
        if want == R.CRASH:
            np.testing.assert_allclose(p, [x, 20.0, math.pi], atol=1e-12)
        else:
            np.testing.assert_allclose(p[:2], [x - speed, 20.0], atol=1e-9)


def test_speed_zero_never_crashes_forward():
    """Forward mode: speed 0 (a turn on the spot) never crashes, even touching an
    obstacle; the vector task's slowest speed."""
    rs = np.random.default_rng(2)
    n = 0
    for wp, meta, segs, circs, bounds in _rooms("training", "forward", 20):
        for p0 in _poses(rs, meta, wp[R.W_SIZE], 30):
            p = p0.copy()
            out = R.move_real(
                R.World(wp, meta, segs, circs, bounds), _body(p), rs.uniform(-0.3, 0.3), 0.0, None
            )
            near_goal = math.hypot(p0[0] - meta[R.M_GOAL_X], p0[1] - meta[R.M_GOAL_Y]) <= 1.0
            assert out == (R.GOAL if near_goal else R.RUNNING)
            assert p[0] == p0[0] and p[1] == p0[1]
            n += clearance_np(wp, meta, segs, circs, p0[0], p0[1])[0] < 1.0
    assert n > 20  # many of those poses were too close to something to move at all


def test_proximity_crash_for_real_actions():
    """Proximity mode: the end position's clearance decides, whatever the action: a
    sideways slide along a wall crashes (and moves there), speed 0 next to a wall
    crashes, the same slide one unit further out runs."""
    wp, meta, segs, circs, bounds = _wall_room("proximity")
    p = np.array([1.1, 20.0, math.pi / 2 + 0.1])  # heading up, the left wall 1.1 away
    out = R.move_real(R.World(wp, meta, segs, circs, bounds), _body(p), 0.3, 0.5, None)
    h = math.pi / 2 + 0.1 + R.TURN_MAX
    assert out == R.CRASH
    np.testing.assert_allclose(p, [1.1 + 0.5 * math.cos(h), 20 + 0.5 * math.sin(h), h])
    p = np.array([0.8, 20.0, 0.0])
    assert R.move_real(R.World(wp, meta, segs, circs, bounds), _body(p), 0.0, 0.0, None) == R.CRASH
    p = np.array([2.2, 20.0, math.pi / 2 + 0.1])
    assert (
        R.move_real(R.World(wp, meta, segs, circs, bounds), _body(p), 0.3, 0.5, None) == R.RUNNING
    )


# --------------------------------------------------------------------------------------------
# the task option and the bounds


def test_action_bounds():
    lo, hi = R.action_bounds("steering")
    assert lo.dtype == hi.dtype == np.float64
    np.testing.assert_array_equal(lo, [-R.TURN_MAX])
    np.testing.assert_array_equal(hi, [R.TURN_MAX])
    lo, hi = R.action_bounds("vector")
    np.testing.assert_array_equal(lo, [-R.TURN_MAX, 0.0])
    np.testing.assert_array_equal(hi, [R.TURN_MAX, R.D_MOVE])
    with pytest.raises(ConfigError, match="discrete"):
        R.action_bounds("discrete")
    with pytest.raises(ConfigError, match="task"):
        R.action_bounds("wheels")


def test_task_option():
    """Validated, in to_dict() and wp[W_TASK]; the other wp entries keep their indices and
    values; the jump needs the discrete task."""
    w0 = R.RobotWorld()
    assert w0.task == "discrete" and w0.action_dim == 0
    wp0 = w0.params_array()
    assert R.W_TASK == 15 and wp0.shape == (R.WP_LEN,) == (20,) and wp0[R.W_TASK] == 0
    for task, dim in (("steering", 1), ("vector", 2)):
        w = R.RobotWorld(task=task, crash="proximity")
        assert w.to_dict()["task"] == task and R.RobotWorld(**w.to_dict()) == w
        assert w.action_dim == dim
        wp = w.params_array()
        assert wp[R.W_TASK] == R.TASKS.index(task)
        wp1 = R.RobotWorld(crash="proximity").params_array()
        np.testing.assert_array_equal(wp[: R.W_TASK], wp1[: R.W_TASK])
    with pytest.raises(ConfigError, match="task"):
        R.RobotWorld(task="continuous")
    with pytest.raises(ConfigError, match="jump"):
        R.RobotWorld(task="vector", jump=True)
    assert R.RobotWorld(kind="file", room_file="u-trap", task="steering").task == "steering"


def test_chapter4_run_hashes_unchanged():
    """Chapter 4's stored runs are keyed by configurations written out explicitly, not by
    RobotWorld.to_dict(): their keys are the same as before the task option."""
    from sarsalab.experiments import chapter4 as E
    from sarsalab.experiments.store import config_key

    spec = E.get_experiment("table4.2").runs[0]
    assert "task" not in E.run_config_for(spec, trials=30000, seed=0)["world"]
    # the readings of the runs stored before issue 12 (their keys must not move)
    keys = [config_key(E.run_config_for(spec, trials=30000, seed=0, crash=c, crash_radius=1.0,
                                        angle_coding="clamped"))
            for c in ("forward", "proximity")]  # fmt: skip
    assert keys == [
        "ce97b35095cb3088dafb8ae252b4fea9f8a6713e73cb221305b6f695b41c03c5",
        "a4920149439c19cd1201ff512feff18cfdc74cc53274803c99410e6bc94b39df",
    ]


# --------------------------------------------------------------------------------------------
# Gymnasium


@pytest.mark.parametrize("task", ["steering", "vector"])
def test_check_env_real_tasks(task):
    """Gymnasium's checker accepts both Box tasks (no warning but the known render one)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(RobotEnv(task=task, render_mode="rgb_array"), skip_render_check=False)
    assert all("render" in str(w.message) for w in caught), [str(w.message) for w in caught]
    space = RobotEnv(task=task).action_space
    assert isinstance(space, gymnasium.spaces.Box) and space.dtype == np.float64
    assert space.shape == ((1,) if task == "steering" else (2,))
    lo, hi = R.action_bounds(task)
    np.testing.assert_array_equal(space.low, lo)
    np.testing.assert_array_equal(space.high, hi)


def test_make_vector_env_steps_like_the_kernel():
    """gymnasium.make with task="vector": steps are move_real's (clipped actions), the
    steering task moves at d, bad actions are refused, render works."""
    env = gymnasium.make("sarsalab/Robot-v0", task="vector", render_mode="rgb_array")
    _, info = env.reset(seed=4)
    u = env.unwrapped
    pose = info["pose"]
    ref = pose.copy()
    ev = _rng.make_stream(0, R.EVENTS)
    for action in ([0.1, 0.5], [-1.0, 3.0], [0.2, -1.0]):
        _, _, term, trunc, info = env.step(np.array(action))
        a = np.clip(action, *R.action_bounds("vector"))
        out = R.move_real(
            R.World(u._wp, u._meta, u._segs, u._circs, u._bounds), _body(ref), a[0], a[1], ev
        )
        np.testing.assert_array_equal(info["pose"], ref)
        assert info["outcome"] == R.OUTCOME_NAMES[out]
        if term or trunc:
            break
    img = env.render()
    assert img.dtype == np.uint8 and img.shape == (400, 400, 3)
    for bad in (np.array([0.1]), np.array([np.nan, 0.5]), "left"):
        with pytest.raises(ValueError):
            u.step(bad)
    env.close()

    env = RobotEnv(task="steering", n_obstacles=0)
    _, info = env.reset(seed=1)
    p0 = info["pose"]
    _, _, term, _, info = env.step(np.array([0.0]))
    if not term:
        assert math.hypot(*(info["pose"][:2] - p0[:2])) == pytest.approx(R.D_MOVE)
