"""Tests for sarsalab.report.policy: the greedy action against the true goal angle psi*.

Hand-made controllers whose greedy action is known in closed form (one network that
always wins; a controller whose action depends only on the goal-angle inputs, by sector
of the reading psi) show that the samples, the bins, the shares and the damaged sensor's
split are right; the greedy runs are evaluate_robot's trials; a short real training run
gives well-formed, JSON-able output.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from matplotlib.figure import Figure

from sarsalab.envs.robot import ANGLE_N, ANGLE_R, RobotWorld
from sarsalab.io import save_figure, write_json
from sarsalab.learners.connectionist import MLPParams, evaluate_robot, train_robot
from sarsalab.learners.controller import load_controller, save_controller
from sarsalab.report.policy import (
    action_names,
    angle_policy,
    angle_samples,
    controller_args,
    policy_angle_figure,
    policy_by_angle,
    true_angle,
)
from sarsalab.validation import ConfigError

PARAMS = MLPParams()
LAYOUT = PARAMS.layout(6)
N_IN, H = LAYOUT.n_in, LAYOUT.n_hid
HB = H * (N_IN + 1)  # one network's hidden block
NB = HB + H + 1  # one network: hidden block, then its output block
LEFT_UNITS = slice(20, 23)  # the goal angle's left half (fed u_left)
RIGHT_UNITS = slice(23, 26)  # its right half (fed u_right)
NORMAL = RobotWorld(crash="rays", angle_coding="branch")
DAMAGED = RobotWorld(crash="rays", angle_coding="branch", damaged=True)


def _out_bias(k: int) -> int:
    return k * NB + HB + H


def _one_action(k: int) -> np.ndarray:
    """Every network outputs sigmoid(bias): network k's bias 5, the others 0."""
    w = np.zeros(LAYOUT.n_weights)
    w[_out_bias(k)] = 5.0
    return w


def _half_sum(u: float) -> float:
    """The sum of one angle half's three units fed ``u`` (eqs. A.4-A.6, on as u gets small)."""
    wn = 4 * ANGLE_N / ANGLE_R
    return sum(1.0 / (1.0 + math.exp(wn * (u - (2 * n - 1) * ANGLE_R / (2 * ANGLE_N))))
               for n in range(1, ANGLE_N + 1))  # fmt: skip


#: a half's units summed at u = pi / 2, i.e. psi = pi / 2 (left) or 3 pi / 2 (right)
C = _half_sum(math.pi / 2)


def _sector_controller() -> np.ndarray:
    """Greedy action by the angle inputs alone: with the branch coding, 0 (left, move) for a
    reading psi in (pi/2, pi), 5 (right, stay) for psi in (pi, 3 pi/2), else 1 (straight,
    move) -- psi < 0 included (its left half is fed u > pi, its right half pi).

    Network 1 outputs sigmoid(0) = 1/2; networks 2-4 sigmoid(-5); network 0's first hidden
    unit is sigmoid(50 (S_L - C)) (S_L: the left half's sum) and its output sigmoid(8 h -
    4), above 1/2 exactly when S_L > C, i.e. u_left < pi/2; network 5 likewise on the right
    half."""
    w = np.zeros(LAYOUT.n_weights)
    for k in (2, 3, 4):
        w[_out_bias(k)] = -5.0
    for k, units in ((0, LEFT_UNITS), (5, RIGHT_UNITS)):
        base = k * NB
        row = np.zeros(N_IN)
        row[units] = 50.0
        w[base : base + N_IN] = row  # hidden unit 0's input weights
        w[base + H * N_IN] = -50.0 * C  # its bias
        w[base + HB] = 8.0  # the output's weight from hidden unit 0
        w[_out_bias(k)] = -4.0
    return w


def _sector_action(psi: np.ndarray) -> np.ndarray:
    psi = np.asarray(psi)
    return np.where((psi > math.pi / 2) & (psi < math.pi), 0,
                    np.where((psi > math.pi) & (psi < 1.5 * math.pi), 5, 1))  # fmt: skip


def _shares_sum_to_one(sub: dict) -> None:
    for b, c in enumerate(sub["count"]):
        turns = [sub[n][b] for n in ("left", "straight", "right")]
        moves = [sub[n][b] for n in ("move", "stay")]
        if c == 0:
            assert turns == [None] * 3 and moves == [None] * 2
            assert sub["trials"][b] == 0
        else:
            assert math.isclose(sum(turns), 1.0) and math.isclose(sum(moves), 1.0)
            assert 1 <= sub["trials"][b] <= c
        assert sum(sub["actions"][b]) == c


# --------------------------------------------------------------------------------------------
# the angle and the bins


def test_true_angle_is_psi_mod_2pi():
    psi = np.array([0.0, 1.0, math.pi, -0.5 * math.pi, -2.0 * math.pi + 1e-9, -1e-17, -0.0])
    star = true_angle(psi)
    np.testing.assert_allclose(star[:5], [0.0, 1.0, math.pi, 1.5 * math.pi, 1e-9], atol=1e-12)
    assert star[5] == 0.0 and star[6] == 0.0  # -tiny + 2 pi rounds to 2 pi: 0, as the sensor
    assert ((star >= 0.0) & (star < 2.0 * math.pi)).all()


def test_damaged_reading_and_true_angle_against_the_normal_sensor():
    """The same poses (uniform poses do not depend on the controller or the sensor): the
    damaged sensor's psi* is the normal sensor's reading, bit for bit, and its reading is
    that or that - 2 pi; negative readings occur only with the damaged sensor."""
    w = _one_action(1)
    kw = {"source": "uniform", "n_rooms": 10, "poses_per_room": 60, "seed": 4}
    norm = angle_samples(NORMAL, w, PARAMS, **kw)
    dam = angle_samples(DAMAGED, w, PARAMS, **kw)
    np.testing.assert_array_equal(norm["pose"], dam["pose"])
    np.testing.assert_array_equal(norm["psi"], norm["psi_star"])
    np.testing.assert_array_equal(dam["psi_star"], norm["psi"])
    np.testing.assert_array_equal(dam["psi_star"], true_angle(dam["psi"]))
    neg = dam["psi"] < 0
    assert 100 < neg.sum() < 500  # about half of uniform poses read psi < 0
    np.testing.assert_allclose(dam["psi"][neg], norm["psi"][neg] - 2.0 * math.pi, atol=1e-12)
    np.testing.assert_array_equal(dam["psi"][~neg], norm["psi"][~neg])
    assert (norm["psi"] >= 0).all()
    # the reading is phi - theta, phi the goal's direction from the pose
    goal_dir = np.mod(norm["psi"] + norm["pose"][:, 2], 2 * math.pi)
    np.testing.assert_allclose(dam["psi"], goal_dir - dam["pose"][:, 2], atol=1e-9)


@pytest.mark.parametrize("world", [NORMAL, DAMAGED], ids=["normal", "damaged"])
def test_sector_controller_bins_and_shares(world):
    """The sector controller on uniform poses: every sample's action is the known function
    of its reading; the bins (edges at 90, 180, 270 degrees among them) hold one action
    each for readings psi >= 0, and every damaged psi < 0 reading goes straight on."""
    samples = angle_samples(world, _sector_controller(), PARAMS, source="uniform", n_rooms=12,
                            poses_per_room=100, seed=1)  # fmt: skip
    np.testing.assert_array_equal(samples["action"], _sector_action(samples["psi"]))
    np.testing.assert_array_equal(samples["turn"], samples["action"] % 3)
    np.testing.assert_array_equal(samples["stay"], samples["action"] == 5)
    res = policy_by_angle(samples)
    assert res["n_samples"] == 1200 and res["n_bins"] == 24
    np.testing.assert_allclose(res["bin_edges_deg"], np.arange(0, 361, 15), atol=1e-12)
    np.testing.assert_allclose(res["bin_centres_deg"], np.arange(7.5, 360, 15), atol=1e-12)
    edges = np.radians(np.arange(0, 361, 15))
    counts, _ = np.histogram(samples["psi_star"], edges)
    allsub = res["subsets"]["all"]
    assert allsub["count"] == counts.tolist() and min(counts) > 20
    assert allsub["total"]["count"] == 1200 and allsub["total"]["trials"] == 12
    _shares_sum_to_one(allsub)
    if world.damaged:
        nonneg = res["subsets"]["reading_nonneg"]
        neg = res["subsets"]["reading_neg"]
    else:
        assert set(res["subsets"]) == {"all"} and "reading_neg_share" not in res
        nonneg, neg = allsub, None
    # readings psi >= 0: psi* = psi, one action per bin (0-90 straight move, 90-180 left move,
    # 180-270 right stay, 270-360 straight move)
    for b in range(24):
        want = {"straight": 1.0, "move": 1.0} if b < 6 or b >= 18 else (
            {"left": 1.0, "move": 1.0} if b < 12 else {"right": 1.0, "stay": 1.0})  # fmt: skip
        if nonneg["count"][b]:
            for name in ("left", "straight", "right", "move", "stay"):
                assert nonneg[name][b] == want.get(name, 0.0), (b, name)
    if neg is None:
        return
    # readings psi < 0 look like 'facing the goal': straight on whatever psi*
    assert sum(neg["count"]) > 300
    for b in range(24):
        if neg["count"][b]:
            assert neg["straight"][b] == 1.0 and neg["move"][b] == 1.0
            assert neg["actions"][b][1] == neg["count"][b]
    for b in range(24):
        n_all, n_pos, n_neg = allsub["count"][b], nonneg["count"][b], neg["count"][b]
        assert n_all == n_pos + n_neg
        assert res["reading_neg_share"][b] == n_neg / n_all
        np.testing.assert_array_equal(
            np.add(nonneg["actions"][b], neg["actions"][b]), allsub["actions"][b]
        )
        if 6 <= b < 12:  # left-move only from the psi >= 0 readings
            assert allsub["left"][b] == n_pos / n_all
    # P(psi < 0 | psi*) grows with psi*: rare just left of ahead, the rule just right of it
    share = np.array(res["reading_neg_share"])
    assert share[:3].mean() < 0.2 and share[-3:].mean() > 0.8


@pytest.mark.parametrize("k", [2, 4])
def test_one_network_always_wins(k):
    """Network k's bias wins every state: its turn and move shares are 1 in every bin that
    has samples, whatever the source.  Action 4 (straight, stay) never moves, so every greedy
    trial times out and keeps all its max_steps states."""
    w = _one_action(k)
    turn, stay = ("left", "straight", "right")[k % 3], ("move", "stay")[k // 3]
    for source in ("uniform", "greedy"):
        res = angle_policy(DAMAGED, w, PARAMS, source=source, n_rooms=30, poses_per_room=20,
                           max_steps=20, seed=2)  # fmt: skip
        for sub in res["subsets"].values():
            _shares_sum_to_one(sub)
            for b, c in enumerate(sub["count"]):
                if c:
                    assert sub[turn][b] == 1.0 and sub[stay][b] == 1.0
                    assert sub["actions"][b][k] == c
            if sub["total"]["count"]:
                assert sub["total"][turn] == 1.0
        if source == "greedy" and k == 4:
            assert res["n_samples"] == 600
            assert res["evaluation"] == {"goal": 0, "crash": 0, "timeout": 30}


# --------------------------------------------------------------------------------------------
# greedy runs are evaluate_robot's trials


def test_greedy_samples_are_the_evaluation_trials():
    w = _sector_controller()
    s = angle_samples(DAMAGED, w, PARAMS, n_rooms=40, max_steps=60, seed=9)
    e = evaluate_robot(DAMAGED, w, PARAMS, n_rooms=40, max_steps=60, seed=9)
    np.testing.assert_array_equal(s["outcomes"], e["outcomes"])
    np.testing.assert_array_equal(s["lengths"], e["lengths"])
    np.testing.assert_array_equal(s["payoffs"], e["payoffs"])
    assert s["evaluation"] == {"goal": e["goal"], "crash": e["crash"], "timeout": e["timeout"]}
    assert len(s["psi"]) == e["lengths"].sum()
    np.testing.assert_array_equal(s["action"], _sector_action(s["psi"]))
    # rows in trial order, steps 0 .. length - 1 within each
    np.testing.assert_array_equal(s["trial"], np.repeat(np.arange(40), e["lengths"]))
    np.testing.assert_array_equal(s["step"], np.concatenate([np.arange(n) for n in e["lengths"]]))
    # consecutive rows of a trial: the pose after the action is the next row's
    a, pose, same = s["action"], s["pose"], s["trial"][1:] == s["trial"][:-1]
    turned = np.mod(pose[1:, 2] - pose[:-1, 2] + math.pi, 2 * math.pi) - math.pi
    np.testing.assert_allclose(turned[same], np.radians(15.0) * (1 - a[:-1][same] % 3),
                               atol=1e-9)  # fmt: skip
    moved = np.hypot(*(pose[1:, :2] - pose[:-1, :2]).T)
    np.testing.assert_allclose(moved[same], np.where(a[:-1][same] < 3, 0.9, 0.0), atol=1e-9)
    other = angle_samples(NORMAL, w, PARAMS, n_rooms=40, max_steps=60, seed=9)
    assert not np.array_equal(other["lengths"], s["lengths"])  # the sensor matters


def test_short_training_run_gives_well_formed_output(tmp_path):
    run = train_robot(DAMAGED, PARAMS, n_trials=300, seed=5)
    assert run.status == "ok"
    res = angle_policy(DAMAGED, run.weights, PARAMS, n_rooms=60, seed=1)
    e = evaluate_robot(DAMAGED, run.weights, PARAMS, n_rooms=60, seed=1)
    assert res["n_samples"] == e["lengths"].sum() > 0
    assert sum(res["evaluation"].values()) == 60
    assert res["action_names"] == action_names(6)
    subs = res["subsets"]
    assert set(subs) == {"all", "reading_nonneg", "reading_neg"}
    for sub in subs.values():
        _shares_sum_to_one(sub)
        assert len(sub["count"]) == 24 and len(sub["actions"]) == 24
    assert sum(subs["all"]["count"]) == res["n_samples"] == subs["all"]["total"]["count"]
    split = [subs[k]["total"]["count"] for k in ("reading_nonneg", "reading_neg")]
    assert sum(split) == res["n_samples"]
    text = json.dumps(res, allow_nan=False)  # plain JSON, no numpy, no NaN
    assert json.loads(text) == res
    path = write_json(tmp_path / "policy.json", res)
    assert json.loads(path.read_text()) == res
    fig = policy_angle_figure({"damaged, 300 trials": res})
    assert save_figure(fig, tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_controller_args_round_trip(tmp_path):
    w = _sector_controller()
    path = save_controller(tmp_path / "c.npz", weights=w, world=DAMAGED.to_dict(),
                           params=PARAMS.to_dict(), n_trials=0, seed=0)  # fmt: skip
    world, weights, params = controller_args(load_controller(path))
    assert world == DAMAGED and params == PARAMS
    np.testing.assert_array_equal(weights, w)
    a = angle_policy(world, weights, params, source="uniform", n_rooms=3, poses_per_room=10)
    b = angle_policy(DAMAGED, w, PARAMS, source="uniform", n_rooms=3, poses_per_room=10)
    assert a == b


def test_bad_arguments_are_refused():
    w = _one_action(0)
    with pytest.raises(ConfigError, match="source"):
        angle_samples(NORMAL, w, PARAMS, source="random")
    with pytest.raises(ConfigError, match="jump"):
        angle_samples(RobotWorld(jump=True), np.zeros(PARAMS.layout(7).n_weights), PARAMS)
    with pytest.raises(ConfigError, match="weights"):
        angle_samples(NORMAL, w[:-1], PARAMS)
    s = angle_samples(NORMAL, w, PARAMS, source="uniform", n_rooms=1, poses_per_room=5)
    with pytest.raises(ConfigError, match="psi < 0"):
        policy_by_angle({**s, "psi": s["psi"] - 7.0})
    with pytest.raises(ConfigError, match="actions"):
        policy_by_angle({**s, "action": s["action"] + 6})


# --------------------------------------------------------------------------------------------
# the figure


def test_figure_panels_and_bars():
    kw = {"source": "uniform", "n_rooms": 6, "poses_per_room": 60, "seed": 3}
    norm = angle_policy(NORMAL, _sector_controller(), PARAMS, **kw)
    dam = angle_policy(DAMAGED, _sector_controller(), PARAMS, **kw)
    fig = policy_angle_figure([("normal", norm), ("damaged", dam)])
    assert isinstance(fig, Figure)
    panels = fig.axes[:4]  # normal all; damaged all, psi >= 0, psi < 0; then the count axes
    assert len(fig.axes) == 8
    titles = [ax.get_title() for ax in panels]
    assert titles[0].startswith("normal, all readings")
    assert titles[1].startswith("damaged, all readings")
    assert "ψ ≥ 0" in titles[2] and "ψ < 0" in titles[3]
    assert sum("ψ < 0" in t for t in titles) == 1
    for ax, sub in zip(panels, [norm["subsets"]["all"], *dam["subsets"].values()], strict=True):
        assert len(ax.containers) == 6
        count = np.array(sub["count"])
        for a, bars in enumerate(ax.containers):
            heights = np.array([r.get_height() for r in bars])
            want = np.where(count > 0, np.array(sub["actions"])[:, a] / np.maximum(count, 1), 0)
            np.testing.assert_allclose(heights, want)
    neg_lines = [ln for ax in panels for ln in ax.lines if ln.get_gid() == "reading_neg_share"]
    assert len(neg_lines) == 1  # on the damaged robot's "all readings" panel only
    np.testing.assert_allclose(neg_lines[0].get_ydata(), dam["reading_neg_share"])
    assert "Greedy action" in fig.get_suptitle() and "uniform" in fig.get_suptitle()
    assert len(policy_angle_figure({"normal": norm}).axes) == 2
    with pytest.raises(ValueError):
        policy_angle_figure({})
