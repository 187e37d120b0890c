"""Experiment ``modern`` (issue 14 section 5) without its optional extra: the refusal when
Stable-Baselines3 is missing, the success criteria on hand-made sequences, the
configurations, the batched greedy evaluation on table 4.6's rooms, the pinned rooms of
Robot-v0, and the report from hand-made stored runs.  Nothing here needs torch."""

from __future__ import annotations

import builtins
import json
from fractions import Fraction

import numpy as np
import pytest

from sarsalab.cli import main
from sarsalab.experiments import sb3 as M
from sarsalab.experiments.store import ResultStore, config_key
from sarsalab.validation import ConfigError


def _hide_sb3(monkeypatch):
    real = builtins.__import__

    def fake(name, *args, **kwargs):
        if name.split(".")[0] in ("stable_baselines3", "torch"):
            raise ImportError(f"No module named {name!r}")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", fake)


@pytest.mark.parametrize("eid", ["modern", "modern-search", "sb3"])
def test_run_refuses_in_one_line_without_the_extra(eid, tmp_path, monkeypatch, capsys):
    _hide_sb3(monkeypatch)
    store = tmp_path / "s.db"
    assert main(["run", eid, "--scale", "quick", "--store", str(store), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert err == f"sarsalab: error: {M.EXTRA_MISSING}\n"
    assert "pip install 'sarsalab[modern]'" in err
    assert not store.exists()  # refused before any work


def test_check_extra_raises_extra_missing(monkeypatch):
    _hide_sb3(monkeypatch)
    with pytest.raises(M.ExtraMissing, match=r"sarsalab\[modern\]"):
        M.check_extra()


def test_first_success_on_hand_made_sequences():
    # never a full window: None
    assert M.first_success([1.0] * 4, 5) is None
    # exactly a window of goals: reached at trial 5
    assert M.first_success([1.0] * 5, 5) == 5
    # a crash early: the window must slide past it
    p = [0.3, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    assert M.first_success(p, 5) == 6  # trials 2-6
    # the mean must exceed 0.98: (0.89 + 4) / 5 = 0.978 does not
    assert M.first_success([0.89, 1.0, 1.0, 1.0, 1.0], 5) is None
    assert M.first_success([0.89, 1.0, 1.0, 1.0, 1.0, 1.0], 5) == 6
    assert M.first_success([0.95, 1.0, 1.0, 1.0, 1.0], 5) == 5  # 0.99
    # the first time counts even if it later falls back
    p = [1.0] * 3 + [0.0] * 3
    assert M.first_success(p, 3) == 3
    assert M.first_success([0.0] * 10, 3) is None
    with pytest.raises(ConfigError):
        M.first_success([1.0], 0)


def test_first_success_agrees_with_a_plain_loop():
    rng = np.random.default_rng(0)
    for _ in range(50):
        w = int(rng.integers(1, 20))
        p = np.where(rng.random(int(rng.integers(0, 80))) < 0.97, 1.0, rng.random())
        want = next((k for k in range(w, len(p) + 1)
                     if sum(map(Fraction, p[k - w : k])) > Fraction(49, 50) * w), None)  # fmt: skip
        assert M.first_success(p, w) == want


def test_the_race_track_floor_check():
    floor = 13.32
    assert M.within_floor([13, 13], floor)  # below the floor by chance: within
    assert M.within_floor([14, 15, 15, 15, 14], floor)  # 14.6 <= 14.652
    assert not M.within_floor([15] * 4, floor)
    assert not M.within_floor([20], floor)
    assert M.within_floor([19], floor, margin=0.5)
    assert M.first_within([False, False, True, True]) == 2
    assert M.first_within([False]) is None
    assert M.first_within([]) is None


def test_configurations_are_validated():
    with pytest.raises(ConfigError, match="robot, racetrack"):
        M.run_configuration("cartpole", "dqn", "default", trials=2000, seed=0)
    with pytest.raises(ConfigError, match="modified-q, dqn, ppo"):
        M.run_configuration("robot", "a2c", "default", trials=2000, seed=0)
    with pytest.raises(ConfigError, match="thesis's setting only"):
        M.run_configuration("robot", "modified-q", "default", trials=2000, seed=0)
    with pytest.raises(ConfigError, match="valid settings: default, tuned, a, b"):
        M.run_configuration("robot", "dqn", "fast", trials=2000, seed=0)
    with pytest.raises(ConfigError, match="trials"):
        M.run_configuration("robot", "dqn", "default", trials=10, seed=0)
    with pytest.raises(ConfigError, match="unknown scale"):
        M.resolve_scale("huge")
    with pytest.raises(ConfigError, match="runs"):
        M.resolve_scale("quick", runs=0)
    assert M.resolve_scale("quick") == (5, 2000)
    assert M.resolve_scale("paper") == (5, 30_000)


def test_tuned_needs_a_chosen_setting(monkeypatch):
    monkeypatch.setitem(M.CHOSEN, ("dqn", "robot"), None)
    with pytest.raises(ConfigError, match="modern-search"):
        M.run_configuration("robot", "dqn", "tuned", trials=2000, seed=0)
    monkeypatch.setitem(M.CHOSEN, ("dqn", "robot"), "b")
    cfg = M.run_configuration("robot", "dqn", "tuned", trials=2000, seed=0)
    assert cfg["hyper"] == M.CANDIDATES["dqn"]["b"] and cfg["candidate"] == "b"
    assert M.run_configuration("robot", "dqn", "default", trials=2000, seed=0)["hyper"] == {}


def test_configurations_follow_the_protocol(monkeypatch):
    from sarsalab.experiments import chapter4

    for k in M.CHOSEN:
        monkeypatch.setitem(M.CHOSEN, k, M.CHOSEN[k] or "a")

    seed = M.run_seed(0, 0)
    robot = M.run_configuration("robot", "modified-q", "thesis", trials=30_000, seed=seed)
    table46 = chapter4.run_config_for(chapter4.BEST_NORMAL, trials=30_000, seed=seed)
    # the thesis's learner is table 4.6's run, world and all, at its seed
    assert robot["world"] == table46["world"] and robot["params"] == table46["params"]
    assert robot["params"]["t_trials"] == 20_000
    # ... but it trains until the budget, like the others: its trial count is open
    assert robot["n_trials"] == 150_000 and robot["window"] == 5_000
    assert robot["budget"] == 1_500_000 and robot["n_rooms"] == 1000
    quick = M.run_configuration("robot", "ppo", "default", trials=2000, seed=seed)
    assert quick["window"] == 333 and quick["budget"] == 100_000
    race = M.run_configuration("racetrack", "modified-q", "thesis", trials=2000, seed=seed)
    assert race["budget"] == 50_000 and race["check_every"] == 1000
    assert race["params"]["lam"] == 0.75 and race["track"] == "small"
    # evaluation seeds are chapter 4's; search seeds are others
    ev = M.cell_configs(M.get_experiment("modern"), runs=5, trials=2000)
    seeds = [c["seed"] for c in ev[("robot", "dqn")]["default"]]
    assert seeds == [M.run_seed(0, i) for i in range(5)]
    assert set(ev[("robot", "dqn")]) == {"default", "tuned"}
    assert set(ev[("racetrack", "modified-q")]) == {"thesis"}
    se = M.cell_configs(M.get_experiment("modern-search"), runs=5, trials=2000)
    assert set(se) == {(e, a) for e in M.ENVS for a in M.ALGOS}
    assert not {c["seed"] for per in se.values() for cs in per.values() for c in cs} & set(seeds)


def test_greedy_rooms_draws_table_4_6s_rooms():
    """A controller stepped over all rooms at once meets the same rooms, in the same order,
    as evaluate_robot: with the same (random) MLP its outcomes are the same room by room."""
    from sarsalab import _rng
    from sarsalab.approx.mlp import action_values, init_weights
    from sarsalab.envs.robot import INIT, RobotWorld
    from sarsalab.learners.connectionist import MLPParams, evaluate_robot

    cfg = M.run_configuration("robot", "modified-q", "thesis", trials=2000, seed=7)
    world = RobotWorld.from_dict(cfg["world"])
    params = MLPParams(**cfg["params"])
    lay = params.layout(world.n_actions)
    w = init_weights(lay, _rng.make_stream(3, INIT), 2.0)  # a random controller
    want = evaluate_robot(world, w, params, n_rooms=60, max_steps=50, seed=7)

    def act(inputs):
        return np.array([int(np.argmax(action_values(lay, w, x))) for x in inputs])

    got = M.greedy_rooms(world, act, n_rooms=60, seed=7, max_steps=50)
    assert np.array_equal(got["outcomes"], want["outcomes"])
    assert np.array_equal(got["lengths"], want["lengths"])
    np.testing.assert_allclose(got["payoffs"], want["payoffs"])
    assert got["goal"] + got["crash"] + got["timeout"] == 60


def test_robot_env_use_streams_meets_the_learners_rooms():
    import gymnasium

    import sarsalab.envs  # noqa: F401
    from sarsalab.envs.robot import RobotWorld
    from sarsalab.learners.connectionist import MLPParams, train_robot

    cfg = M.run_configuration("robot", "modified-q", "thesis", trials=2000, seed=11)
    world = RobotWorld.from_dict(cfg["world"])
    res = train_robot(world, MLPParams(**cfg["params"]), n_trials=4, seed=11)
    env = gymnasium.make("sarsalab/Robot-v0", world=world)
    env.unwrapped.use_streams(11)
    for k in range(4):
        # SB3 seeds the first reset: the pinned rooms stay the learner's
        _, info = env.reset(seed=123 if k == 0 else None)
        goal = env.unwrapped._meta[:2]  # noqa: SLF001 (the test reads the room)
        np.testing.assert_allclose(res.rooms[k], [*goal, *info["pose"]])
        done = False
        while not done:
            _, _, term, trunc, _ = env.step(0 if k % 2 else 1)
            done = term or trunc


def _fake_result(cfg: dict, i: int) -> dict:
    """A hand-made result of the shape run_config returns."""
    if cfg["env"] == "robot":
        n = 400
        payoff = np.where(np.arange(n) > 50 + 20 * i, 1.0, 0.4).astype(np.float32)
        length = np.full(n, 25, dtype=np.int32)
        wall = (np.arange(1, n + 1) * 0.01).astype(np.float32)
        k = M.first_success(payoff, cfg["window"])
        ok = k is not None and cfg["learner"] != "ppo"
        return {"payoff": payoff, "length": length, "wall": wall, "trials_done": n,
                "reached": ok, "trials_to_success": k if ok else None,
                "steps_to_success": 25 * k if ok else None,
                "wall_to_success": 0.01 * k if ok else None, "steps_done": 25 * n,
                "train_wall": 4.0, "steps_per_second": 2500.0, "final_payoff": 0.9,
                "final_goal": 900 - i, "final_crash": 80 + i, "final_timeout": 20,
                "final_mean_steps": 30.0}  # fmt: skip
    ok = cfg["learner"] == "dqn"
    return {"floor": 13.32, "check_steps": np.array([1000, 2000, 3000]),
            "check_wall": np.array([1.0, 2.0, 3.0], dtype=np.float32),
            "check_mean": np.array([200.0, 40.0, 14.0 if ok else 30.0], dtype=np.float32),
            "check_capped": np.array([100, 0, 0], dtype=np.int32), "reached": ok,
            "steps_to_success": 3000 if ok else None, "wall_to_success": 3.0 if ok else None,
            "trials_done": 50, "steps_done": 5000, "train_wall": 5.0,
            "steps_per_second": 1000.0, "final_mean_steps": 14.0 if ok else 30.0,
            "final_capped": 0, "final_ratio": (14.0 if ok else 30.0) / 13.32,
            "length": np.full(50, 100, dtype=np.int64)}  # fmt: skip


def test_report_from_hand_made_runs(tmp_path, capsys, monkeypatch):
    for k in M.CHOSEN:
        monkeypatch.setitem(M.CHOSEN, k, "a")
    exp = M.get_experiment("modern")
    cells = M.cell_configs(exp, runs=2, trials=1000)
    store_path = tmp_path / "s.db"
    with ResultStore(store_path) as store:
        for per in cells.values():
            for cfgs in per.values():
                for i, cfg in enumerate(cfgs):
                    store.put(config_key(cfg), cfg, _fake_result(cfg, i), wall_time=6.0,
                              experiment="modern")  # fmt: skip
    out = tmp_path / "rep"
    args = ["report", "modern", "--runs", "2", "--trials", "1000", "--store", str(store_path),
            "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "not reached" in text and "modified-q" in text and "tuned" in text
    assert (out / "modern" / "modern.png").stat().st_size > 10_000
    assert main([*args, "--json"]) == 0
    summ = json.loads(capsys.readouterr().out)
    rows = {(r["env"], r["learner"], r["setting"]): r for r in summ["rows"]}
    assert len(rows) == 10
    r = rows[("robot", "dqn", "default")]
    assert r["reached"] == 2 and r["steps_min"] < r["steps_max"]
    assert rows[("robot", "ppo", "tuned")]["median_steps_to_success"] is None
    assert rows[("racetrack", "dqn", "tuned")]["median_steps_to_success"] == 3000
    assert rows[("robot", "dqn", "default")]["final_goal_mean"] == 899.5
    # a missing run names the command that makes it
    assert main([*args[:-2], "--runs", "3"]) == 2
    want = "sarsalab run modern --scale quick --runs 3 --trials 1000 --store"
    assert want in capsys.readouterr().err
    # the web report takes the same set: its table has a row per (task, learner, setting)
    # with the numbers of the summary (it once fell to the gym-classic table and crashed)
    html_out = tmp_path / "web"
    assert main(["report", "modern", "--html", "--runs", "2", "--trials", "1000", "--store",
                 str(store_path), "--out", str(html_out)]) == 0  # fmt: skip
    page = (html_out / "report-modern.html").read_text(encoding="utf-8")
    assert "Steps and wall time to the thesis&#x27;s criterion, 2 seeds" in page or (
        "Steps and wall time to the thesis's criterion, 2 seeds" in page
    )
    assert page.count("<tr>") >= 11  # the head and ten rows
    assert "899.5 / 80.5 / 20.0 (0.900)" in page  # robot dqn default's greedy final
    assert "30.0 (2.25 × floor)" in page  # a race-track learner that did not reach it
