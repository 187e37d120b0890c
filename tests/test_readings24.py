"""Issue 24's readings of the robot world and learner, each told apart from the others at
hand-placed cases and checked against the plain twins: the crash tests that spare a turn on
the spot (``moving-rays``, ``moving-swept``), the order of turn and move, the range coding's
r, the obstacle centres' range and when the uncorrected update takes its gradient; and
the experiment layer's handling of them (run keys unchanged at the legacy values, the
normal sensor's runs shared between the codings that code it alike)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sarsalab import _rng
from sarsalab.envs import robot as R
from sarsalab.experiments import chapter4 as ch4
from sarsalab.experiments.store import config_key
from sarsalab.learners.connectionist import MLPParams, train_robot
from sarsalab.reference.mlp import numpy_online_train
from sarsalab.reference.robot import encode_np, move_np, move_real_np
from sarsalab.validation import ConfigError

RUNNING, GOAL, CRASH = R.RUNNING, R.GOAL, R.CRASH
FORWARD, LEFT_GO, RIGHT_STAY = 1, 0, 5  # straight on; turn +15 then move; turn -15, stay


def _room(rects=(), goal=(2.0, 38.0), **world):
    """A 40 x 40 room with axis-aligned rectangles ``(x0, y0, x1, y1)`` as obstacles; the
    crash radius A.2's 1 unit unless given (the distances below are placed for it)."""
    w = R.RobotWorld(n_obstacles=0, **{"crash_radius": 1.0, **world}).arrays()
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


# --------------------------------------------------------------------------------------------
# crash tests that spare a turn on the spot


SPOT = [("rays", CRASH), ("moving-rays", RUNNING), ("swept", RUNNING), ("moving-swept", RUNNING)]


@pytest.mark.parametrize(("crash", "want"), SPOT)
def test_turning_on_the_spot_beside_a_wall(crash, want):
    """0.9 from the east wall, turning to face it without moving: the ray ahead reads 0.9,
    a crash for ``rays``; ``moving-rays`` tests the rays only after a step that moves."""
    out, pose = _step(_room(crash=crash), 39.1, 20.0, math.radians(15.0), RIGHT_STAY)
    assert out == want
    np.testing.assert_allclose(pose, [39.1, 20.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("crash", ["rays", "moving-rays"])
def test_moving_towards_a_wall_crashes_under_both_ray_tests(crash):
    """1.5 from the east wall, moving 0.9 east: the ray ahead then reads 0.6 < 1."""
    out, pose = _step(_room(crash=crash), 38.5, 20.0, 0.0, FORWARD)
    assert out == CRASH and pose[0] == pytest.approx(39.4)


@pytest.mark.parametrize(("crash", "want"), [("swept", CRASH), ("moving-swept", RUNNING)])
def test_turning_on_the_spot_beside_an_obstacle(crash, want):
    """0.3 from an obstacle's edge, turning on the spot: swept tests the end position (a
    turn sweeps nothing) and crashes; moving-swept never crashes on the spot."""
    w = _room(rects=[(10.0, 15.0, 20.0, 19.7)], crash=crash)
    out, _ = _step(w, 15.0, 20.0, 0.0, RIGHT_STAY)
    assert out == want


def test_moving_swept_is_swept_for_a_move():
    """A post 0.45 beside the middle of the move (radius 0.5): swept and moving-swept both
    crash, moving-rays does not (its rays at the end pose miss the post)."""
    for crash, want in (("swept", CRASH), ("moving-swept", CRASH), ("moving-rays", RUNNING)):
        w = _room(rects=[(10.4, 20.45, 10.5, 21.5)], crash=crash, crash_radius=0.5)
        assert _step(w, 10.0, 20.0, 0.0, FORWARD)[0] == want, crash


# --------------------------------------------------------------------------------------------
# the order of turn and move


def test_turn_first_moves_along_the_new_heading_move_first_along_the_old():
    d, t = R.D_MOVE, math.radians(15.0)
    _, p = _step(_room(), 10.0, 20.0, 0.0, LEFT_GO)
    np.testing.assert_allclose(p, [10.0 + d * math.cos(t), 20.0 + d * math.sin(t), t])
    _, p = _step(_room(turn_order="move-first"), 10.0, 20.0, 0.0, LEFT_GO)
    np.testing.assert_allclose(p, [10.0 + d, 20.0, t])


def test_the_order_decides_a_forward_crash():
    """An obstacle 1.5 ahead (east), none along 15 degrees: ``forward`` crashes a robot that
    moves east first (range 1.5 < 0.9 + 1), not one that turns to 15 degrees first."""
    rect = [(11.5, 19.5, 12.5, 20.2)]
    out, _ = _step(_room(rects=rect, crash="forward"), 10.0, 20.0, 0.0, LEFT_GO)
    assert out == RUNNING
    out, pose = _step(_room(rects=rect, crash="forward", turn_order="move-first"), 10.0, 20.0,
                      0.0, LEFT_GO)  # fmt: skip
    assert out == CRASH and pose[0] == 10.0  # forward: the robot stays where it was


@pytest.mark.parametrize("crash", ["forward", "rays", "moving-swept"])
def test_move_first_matches_the_numpy_twin(crash):
    """300 random steps (discrete and real-valued) in training rooms, moving first."""
    w = R.RobotWorld(crash=crash, turn_order="move-first").arrays()
    wp, meta, segs, circs, bounds = w
    rooms, events = _rng.make_stream(5, R.ROOMS), _rng.make_stream(5, R.EVENTS)
    rs = np.random.default_rng(2)
    body = R.new_body()
    seen = set()
    for k in range(300):
        if k % 20 == 0:
            R.generate_room(w, rooms, body)
        body.pose[2] = rs.uniform(0, 2 * math.pi)
        ref = body.pose.copy()
        if k % 3:
            a = int(rs.integers(6))
            out, want = R.move(w, body, a, events), move_np(wp, meta, segs, circs, bounds, ref, a,
                                                            None)  # fmt: skip
        else:
            turn, speed = rs.uniform(-0.3, 0.3), rs.uniform(0, 0.9)
            out = R.move_real(w, body, turn, speed, None)
            want = move_real_np(wp, meta, segs, circs, bounds, ref, turn, speed)
        assert out == want, k
        np.testing.assert_allclose(body.pose, ref, atol=1e-9)
        seen.add(int(out))
        if out != RUNNING:
            R.generate_room(w, rooms, body)
    assert CRASH in seen and RUNNING in seen


# --------------------------------------------------------------------------------------------
# the range coding's r and the obstacle centres


def test_range_r_spreads_the_range_units_over_its_range():
    """r = 20: w = 4 N / r = 0.6, b_n = (2n - 1) r / 6; by hand for a range of 10."""
    raw = np.array([10.0, 3.0, 3.0, 3.0, 3.0, 10.0, 1.0])
    w, b = 12.0 / 20.0, [(2 * n - 1) * 20.0 / 6.0 for n in (1, 2, 3)]
    want = [1.0 / (1.0 + math.exp(w * (10.0 - bn))) for bn in b]
    out = np.zeros(R.N_INPUTS)
    R.encode(raw, out, R.ANGLE_CLAMPED, 12.0 / 20.0)
    np.testing.assert_allclose(out[:3], want, rtol=1e-13)
    np.testing.assert_allclose(out, encode_np(raw, "clamped", 20.0), rtol=1e-13)
    default = np.zeros(R.N_INPUTS)
    R.encode(raw, default, R.ANGLE_CLAMPED)  # A.2's r = 8
    assert out[2] > 0.5 > default[2]  # a range of 10 is "close" on the longer coding only
    np.testing.assert_array_equal(out[15:], default[15:])  # goal distance and angle alike


def test_observe_reads_the_worlds_range_r():
    for r in (8.0, 20.0):
        world = R.RobotWorld(range_r=r)
        w = world.arrays()
        body = R.new_body()
        R.generate_room(w, _rng.make_stream(1, R.ROOMS), body)
        inputs = np.zeros(R.N_INPUTS)
        R.observe(w, body, inputs)
        np.testing.assert_allclose(inputs, encode_np(body.raw, world.angle_coding, r), rtol=1e-13)
    with pytest.raises(ConfigError, match="range_r"):
        R.RobotWorld(range_r=0.5)


@pytest.mark.parametrize(("centres", "lo", "hi"), [("inside", 7.0, 33.0), ("literal", 2.0, 28.0)])
def test_obstacle_centres_lie_in_their_range(centres, lo, hi):
    """400 training rooms: every bounding circle's centre lies in the reading's range on
    both axes, and the centres reach near both of its ends."""
    w = R.RobotWorld(centres=centres).arrays()
    rooms, body = _rng.make_stream(9, R.ROOMS), R.new_body()
    cs = []
    for _ in range(400):
        R.generate_room(w, rooms, body)
        n = int(w.meta[R.M_NBOUNDS])
        cs.append(w.bounds[:n, :2].copy())
        assert w.meta[R.M_CAPPED] == 0
    c = np.concatenate(cs)
    assert c.min() >= lo and c.max() <= hi
    assert c.min() < lo + 0.5 and c.max() > hi - 0.5


# --------------------------------------------------------------------------------------------
# when the uncorrected update takes its gradient


@pytest.mark.parametrize("rule", ["modified", "q-lambda", "standard"])
def test_gradient_after_matches_the_numpy_twin_and_differs_from_before(rule):
    """25 trials of the compiled on-line learner with the gradient taken after the update
    (fig. 3.2's order) equal the plain-NumPy twin doing the same; the weights differ from
    taking it before (the same first trial: the first update is the same)."""
    world = R.RobotWorld()
    after = MLPParams(rule=rule, t_trials=20, gradient="after")
    fast = train_robot(world, after, n_trials=25, seed=3)
    slow = numpy_online_train(world, after, 25, 3)
    np.testing.assert_array_equal(fast.steps, slow["steps"])
    np.testing.assert_allclose(fast.weights, slow["weights"], rtol=0, atol=1e-12)
    before = train_robot(world, MLPParams(rule=rule, t_trials=20), n_trials=25, seed=3)
    assert not np.allclose(fast.weights, before.weights, rtol=0, atol=1e-9)


def test_gradient_after_is_refused_where_it_has_no_meaning():
    with pytest.raises(ConfigError, match="gradient timings"):
        MLPParams(gradient="later")
    with pytest.raises(ConfigError, match="uncorrected on-line"):
        MLPParams(gradient="after", corrected=True)
    with pytest.raises(ConfigError, match="uncorrected on-line"):
        MLPParams(gradient="after", method="replay", rule="modified")


# --------------------------------------------------------------------------------------------
# the experiment layer


def test_legacy_readings_leave_the_run_keys_as_they_were():
    """A run at the legacy values of issue 24's readings has the configuration (and key) it
    had before they existed; each reading, when set, is in the world or the params."""
    spec = ch4.get_experiment("table4.2").run("modified eta=2 lambda=0.25")
    old = ch4.run_config_for(spec, trials=300, seed=0, crash="rays", angle_coding="clamped")
    assert not {"turn_order", "range_r", "centres"} & set(old["world"])
    assert "gradient" not in old["params"]
    cases = (("turn_order", "move-first", "world"), ("range_r", 20.0, "world"),
             ("centres", "literal", "world"), ("gradient", "after", "params"))  # fmt: skip
    for k, v, where in cases:
        new = ch4.run_config_for(spec, trials=300, seed=0, crash="rays", angle_coding="clamped",
                                 **{k: v})  # fmt: skip
        assert new[where][k] == v and config_key(new) != config_key(old)
    with pytest.raises(ConfigError, match="valid readings"):
        ch4.run_config_for(spec, trials=300, seed=0, sideways=True)


def test_normal_sensor_runs_are_shared_by_the_codings_that_code_it_alike():
    exp = ch4.get_experiment("table4.5")
    normal = next(s for s in exp.runs if not s.damaged)
    damaged = next(s for s in exp.runs if s.damaged)
    keys = {c: (config_key(ch4.run_config_for(normal, trials=300, seed=0, angle_coding=c)),
                config_key(ch4.run_config_for(damaged, trials=300, seed=0, angle_coding=c)))
            for c in ch4.ANGLE_CODINGS}  # fmt: skip
    assert keys["clamped"][0] == keys["branch"][0] == keys["unclamped"][0] != keys["literal"][0]
    assert len({k[1] for k in keys.values()}) == 4  # the damaged sensor's differ
    # the gradient reading reaches only the learners that take it
    corrected = ch4.run_config_for(normal, trials=300, seed=0, gradient="after")
    assert normal.corrected and "gradient" not in corrected["params"]


def test_a_normal_world_coded_branch_runs_as_clamped():
    """What makes the sharing safe: the same run, bit for bit, under both codings."""
    p = MLPParams(t_trials=5)
    a = train_robot(R.RobotWorld(angle_coding="clamped"), p, n_trials=8, seed=1)
    b = train_robot(R.RobotWorld(angle_coding="branch"), p, n_trials=8, seed=1)
    assert np.array_equal(a.weights, b.weights) and np.array_equal(a.payoff, b.payoff)
