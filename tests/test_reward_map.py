"""The reward map of the sigmoid networks (sarsalab.agents.reward_map, issue 26 §1): chosen
from hand-made rollouts whose rewards are known, applied by the wrapper with the returns
kept in the environment's units, and chosen, said and used by `train gym --approx mlp`."""

from __future__ import annotations

import json

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from sarsalab.agents import setup  # noqa: E402
from sarsalab.agents.bounds import Rollout  # noqa: E402
from sarsalab.agents.reward_map import Mapped, RewardMap, choose_map  # noqa: E402
from sarsalab.validation import ConfigError  # noqa: E402


def _rollout(rewards, ends=None):
    ends = np.zeros(len(rewards), dtype=bool) if ends is None else np.array(ends, dtype=bool)
    return Rollout(np.zeros((len(rewards) + 1, 1)), np.array(rewards, dtype=float), ends)


def test_a_range_of_rewards_maps_a_horizon_of_them_into_the_unit_interval():
    m, why = choose_map(_rollout([-16.0, -4.0, -0.5, -10.0]), 200.0)
    assert m.kind == "affine" and m.offset == -16.0 and m.scale == 1.0 / (15.5 * 200.0)
    assert "[-16, -0.5]" in why
    # the worst return of 200 steps maps to 0, the best to 1, and the order is kept
    worst, best = 200 * m(-16.0, False), 200 * m(-0.5, False)
    assert worst == 0.0 and best == pytest.approx(1.0)
    assert m(-4.0, False) > m(-10.0, False)


def test_a_constant_pay_is_scaled_and_a_constant_cost_becomes_the_goal():
    m, why = choose_map(_rollout([1.0, 1.0, 1.0], [0, 0, 1]), 500.0)
    assert (m.kind, m.scale, m.offset) == ("affine", 1.0 / 500.0, 0.0)
    assert 500 * m(1.0, False) == pytest.approx(1.0) and "paid 1" in why
    m, why = choose_map(_rollout([-1.0, -1.0]), 200.0)
    assert m.kind == "goal" and "cost -1" in why
    assert (m(-1.0, False), m(-1.0, True)) == (0.0, 1.0)


def test_the_horizon_is_the_time_limit_or_the_discount_s_if_shorter():
    assert setup.horizon(500, 1.0) == 500.0
    assert setup.horizon(500, 0.99) == pytest.approx(100.0)
    assert setup.horizon(50, 0.99) == 50.0
    assert setup.horizon(None, 1.0) == pytest.approx(1.0 / (1.0 - setup.GAMMA_WITHOUT_LIMIT))


def test_the_wrapper_maps_the_rewards_and_keeps_the_environment_s_returns():
    env = Mapped(gymnasium.make("MountainCar-v0"), RewardMap("goal"))
    env.reset(seed=0)
    total, n = 0.0, 0
    while True:
        _, r, term, trunc, _ = env.step(1)
        total, n = total + r, n + 1
        if term or trunc:
            break
    assert total == 0.0 and env.env_returns == [-float(n)]  # coasting never reaches the goal
    with pytest.raises(ConfigError, match="valid maps are: affine, goal"):
        RewardMap("log")
    with pytest.raises(ConfigError, match="scale must be a finite number > 0"):
        RewardMap("affine", 0.0)


def test_train_gym_chooses_says_and_uses_the_map_of_the_networks(capsys):
    from sarsalab.cli import main

    assert main(["train", "gym", "MountainCar-v0", "--approx", "mlp", "--episodes", "2",
                 "--json"]) == 0  # fmt: skip
    out = json.loads(capsys.readouterr().out)
    chosen = {c["key"]: c for c in out["chosen"]}
    assert out["reward_map"] == chosen["reward_map"]["value"] == RewardMap("goal").to_dict()
    assert chosen["reward_map"]["option"] == "--reward-scale"
    assert out["mean_return_last_100"] == -200.0  # in the environment's units, not 0
    # a scale given is used instead, and no map is said to be chosen
    assert main(["train", "gym", "MountainCar-v0", "--approx", "mlp", "--episodes", "2",
                 "--reward-scale", "0.01", "--json"]) == 0  # fmt: skip
    out = json.loads(capsys.readouterr().out)
    assert out["reward_map"] == {"kind": "affine", "scale": 0.01, "offset": 0.0}
    assert "reward_map" not in {c["key"] for c in out["chosen"]}
    assert out["mean_return_last_100"] == -200.0


def test_agent_for_says_the_map_and_mapped_for_applies_it():
    from sarsalab.agents.reward_map import mapped_for
    from sarsalab.agents.spaces import agent_for

    env = gymnasium.make("MountainCar-v0")
    mlp = agent_for(env, "mlp")
    wrapped = mapped_for(env, mlp)
    assert isinstance(wrapped, Mapped) and wrapped.reward_map == RewardMap("goal")
    assert mapped_for(env, agent_for(env)) is env  # tiles: no map
