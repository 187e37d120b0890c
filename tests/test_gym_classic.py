"""Experiment gym-classic (issue 13 section 4): configurations, the pure run, steps to
solved, the MLP's reward map, and the quick scale from `sarsalab run` to `report`."""

from __future__ import annotations

import json

import gymnasium
import numpy as np
import pytest

from sarsalab.cli import main
from sarsalab.experiments import gymclassic as G
from sarsalab.validation import ConfigError

# --------------------------------------------------------------------------------------------
# configurations


def test_unknown_env_and_learner_are_refused_naming_the_valid_ones():
    with pytest.raises(ConfigError, match="CartPole-v1, MountainCar-v0, Acrobot-v1"):
        G.run_configuration("Pendulum-v1", "modified-tiles", 0.5, 0.9, budget=10, seed=0)
    with pytest.raises(ConfigError, match="modified-tiles, watkins-tiles, modified-mlp"):
        G.run_configuration("CartPole-v1", "q-learning", 0.5, 0.9, budget=10, seed=0)
    with pytest.raises(ConfigError, match="gym-classic-search, gym-classic"):
        G.get_experiment("gym-classics")
    with pytest.raises(ConfigError, match="paper, quick"):
        G.resolve_scale("huge")
    with pytest.raises(ConfigError, match="not a gym-classic run"):
        G.run_config({"kind": "sb-mountain-car"})


def test_configurations_follow_the_protocol():
    c = G.run_configuration("MountainCar-v0", "watkins-tiles", 0.5, 0.9, budget=1000, seed=3)
    assert c["rule"] == "standard" and c["trace"] == "replacing" and c["eta"] == 0.5 / 8
    assert c["threshold"] == -110.0 and c["reward"] == "env" and c["gamma"] == 1.0
    m = G.run_configuration("Acrobot-v1", "modified-mlp", 1.0, 0.7, budget=1000, seed=3)
    assert m["rule"] == "modified" and m["reward"] == "goal" and m["gamma"] == 0.99
    search = G.get_experiment("gym-classic-search")
    cfgs = G.experiment_configs(search, runs=10, trials=300_000)
    assert len(cfgs) == 3 * (6 + 6 + 12)  # tiles 3 x 2 settings each, the MLP 4 x 3
    seeds = {c["seed"] for cs in cfgs.values() for c in cs}
    assert seeds == {1000, 1001, 1002}
    budgets = {(c["env"], c["budget"]) for cs in cfgs.values() for c in cs}
    assert budgets == set(G.SEARCH_BUDGET.items())
    quick = G.experiment_configs(search, runs=2, trials=2000)
    assert {c["budget"] for cs in quick.values() for c in cs} == {2000}
    assert {c["eval_episodes"] for cs in quick.values() for c in cs} == {5}


def test_evaluation_configs_use_the_chosen_settings_on_seeds_0_to_9():
    exp = G.get_experiment("gym-classic")
    cfgs = G.experiment_configs(exp, runs=10, trials=300_000)
    assert len(cfgs) == 9
    for cs in cfgs.values():
        assert [c["seed"] for c in cs] == list(range(10))
        c = cs[0]
        assert (c["alpha"], c["lam"]) == G.CHOSEN[(c["env"], c["learner"])]
        assert c["budget"] == G.BUDGET[c["env"]] and c["eval_episodes"] == 100


# --------------------------------------------------------------------------------------------
# one run


def _strip(out: dict) -> dict:
    r = out["result"]
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in r.items()}


@pytest.mark.parametrize("learner", list(G.LEARNERS))
def test_run_config_is_a_pure_function_of_its_config(learner):
    c = G.run_configuration("CartPole-v1", learner, 0.5, 0.9, budget=400, seed=7, episodes=2)
    a, b = G.run_config(c), G.run_config(dict(c))
    assert a["status"] == b["status"] == "ok"
    assert _strip(a) == _strip(b)
    assert int(a["result"]["lengths"].sum()) <= 400
    other = G.run_config({**c, "seed": 8})
    assert _strip(other) != _strip(a)


def test_steps_to_solved_on_a_hand_made_sequence():
    returns = [1.0, 2.0, 9.0, 9.0, 9.0, 1.0]
    lengths = [10, 20, 30, 40, 50, 60]
    # means of 3: 4, 6.67, 9, 6.33 -> first >= 5 after episode 4: 10 + 20 + 30 + 40 steps
    assert G.steps_to_solved(returns, lengths, 5.0, window=3) == 100
    assert G.steps_to_solved(returns, lengths, 9.0, window=3) == 150
    assert G.steps_to_solved(returns, lengths, 9.5, window=3) is None
    assert G.steps_to_solved(returns[:2], lengths[:2], 0.0, window=3) is None
    # CartPole: 20 episodes of 10 steps, then of 500; the window ending at episode k holds
    # k - 20 of 500, whose mean first reaches 475 at k = 115 (490 k >= 56,300)
    r = [10.0] * 20 + [500.0] * 100
    assert G.steps_to_solved(r, r, 475.0) == 20 * 10 + 95 * 500
    assert G.steps_to_solved(r[:114], r[:114], 475.0) is None


class _Toy(gymnasium.Env):
    """An episode of three steps, -1 each (MountainCar's rewards), that ends at the goal
    (``terminated``) or, with ``truncate``, at a time limit."""

    observation_space = gymnasium.spaces.Box(-1.0, 1.0, (1,))
    action_space = gymnasium.spaces.Discrete(2)

    def __init__(self, reward=-1.0, truncate=False):
        self.reward, self.truncate, self.t = reward, truncate, 0

    def reset(self, *, seed=None, options=None):
        self.t = 0
        return np.zeros(1, dtype=np.float32), {}

    def step(self, action):
        self.t += 1
        end = self.t == 3
        return (np.zeros(1, dtype=np.float32), self.reward, end and not self.truncate,
                end and self.truncate, {})  # fmt: skip


def _episode(env):
    env.reset()
    out = []
    while True:
        _, r, term, trunc, _ = env.step(0)
        out.append(r)
        if term or trunc:
            return out


def test_the_mlp_reward_map_on_hand_made_episodes():
    assert G.mlp_reward("goal", -1.0, False) == 0.0
    assert G.mlp_reward("goal", -1.0, True) == 1.0
    assert G.mlp_reward("goal", 0.0, True) == 1.0  # Acrobot's reward at the goal is 0
    assert G.mlp_reward("scaled-0.01", 1.0, False) == 0.01
    with pytest.raises(ConfigError, match="env, scaled-0.01, goal"):
        G.mlp_reward("shifted", 1.0, False)
    goal = G.RewardMap(_Toy(), "goal")
    assert _episode(goal) == [0.0, 0.0, 1.0]
    limit = G.RewardMap(_Toy(truncate=True), "goal")
    assert _episode(limit) == [0.0, 0.0, 0.0]  # the time limit is not the goal
    pole = G.RewardMap(_Toy(reward=1.0), "scaled-0.01")
    assert _episode(pole) == [0.01, 0.01, 0.01]
    # the returns kept are the environment's own
    assert goal.env_returns == [-3.0] and limit.env_returns == [-3.0]
    assert pole.env_returns == [3.0]
    # CartPole's best discounted scaled return stays below 1
    assert sum(0.01 * 0.99**t for t in range(500)) < 1.0


# --------------------------------------------------------------------------------------------
# run and report


def test_quick_scale_runs_into_a_store_and_reports(tmp_path, capsys):
    store = str(tmp_path / "gym.db")
    small = ["--scale", "quick", "--runs", "1", "--trials", "300", "--store", store]
    for eid in ("gym-classic", "gym-classic-search"):
        assert main(["run", eid, *small, "--workers", "1", "--no-progress", "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["ran"] == (9 if eid == "gym-classic" else 72)  # 3 envs x (6 + 6 + 12)
    out_dir = tmp_path / "out"
    assert main(["report", "gym-classic", *small, "--out", str(out_dir), "--json"]) == 0
    summ = json.loads(capsys.readouterr().out)
    assert len(summ["rows"]) == 9 and summ["runs_total"] == 9
    for r in summ["rows"]:
        assert r["solved"] == 0 and r["median_steps_to_solved"] is None  # 300 steps: too few
        assert r["final_return_mean"] is not None and r["wall_total"] > 0
    names = {p.split("/")[-1] for p in summ["files"]}
    assert names == {"gym-classic.png", "gym-classic.csv", "gym-classic_runs.csv",
                     "gym-classic.json"}  # fmt: skip
    assert main(["report", "gym-classic-search", *small, "--out", str(out_dir)]) == 0
    text = capsys.readouterr().out
    assert text.count("<- pick") == 9
    # without scale options the store's one complete set is found
    assert main(["report", "gym-classic", "--store", store, "--out", str(out_dir)]) == 0
    text = capsys.readouterr().out
    assert "one complete set" in text and "final greedy return" in text
