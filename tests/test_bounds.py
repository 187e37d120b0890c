"""Bounds found for the unbounded dimensions of a Box observation (sarsalab.agents.bounds,
issue 26): on a hand-made environment whose observations are known, through agent_for,
and as `train gym` says and saves them."""

from __future__ import annotations

import json

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
from gymnasium import spaces  # noqa: E402

from sarsalab.agents import setup  # noqa: E402
from sarsalab.agents.bounds import BOUNDS_MARGIN, observed_bounds, unbounded_dims  # noqa: E402
from sarsalab.agents.spaces import agent_for  # noqa: E402


class Counter(gymnasium.Env):
    """Observations ``(0, k, 5, k / 2)`` after step ``k`` of an episode of 4 steps: a
    bounded dimension, one unbounded both ways, one that never moves, one bounded below
    only (``[0, inf)``)."""

    observation_space = spaces.Box(np.array([-1.0, -np.inf, -np.inf, 0.0]),
                                   np.array([1.0, np.inf, np.inf, np.inf]),
                                   dtype=np.float64)  # fmt: skip
    action_space = spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.k = 0
        return self._obs(), {}

    def _obs(self):
        return np.array([0.0, self.k, 5.0, self.k / 2])

    def step(self, action):
        self.k += 1
        return self._obs(), 0.0, self.k == 4, False, {}


def test_the_random_steps_range_widened_by_half_of_it_and_the_finite_bounds_kept():
    env = Counter()
    assert unbounded_dims(env.observation_space) == [1, 2, 3]
    lo, hi, found = observed_bounds(env, steps=30)
    assert found == [1, 2, 3]
    # dimension 1 saw 0 .. 4: widened by half of 4 on each side; dimension 2 never moved:
    # +-1; dimension 3 saw 0 .. 2 and keeps its finite low
    m = BOUNDS_MARGIN
    np.testing.assert_array_equal(lo, [-1.0, 0 - m * 4, 4.0, 0.0])
    np.testing.assert_array_equal(hi, [1.0, 4 + m * 4, 6.0, 2 + m * 2])


def test_agent_for_finds_bounds_only_where_none_are_given():
    env = Counter()
    agent = agent_for(env, "tiles", seed=1)
    spec = agent.features.spec()
    want_lo, want_hi, _ = observed_bounds(Counter(), seed=1)
    assert spec["low"] == want_lo.tolist() and spec["high"] == want_hi.tolist()
    given = {"low": [-1, -9, 0, 0], "high": [1, 9, 10, 3]}
    assert setup.choose(env, features=given).feature_options["low"] == given["low"]
    finite = setup.choose(gymnasium.make("MountainCar-v0")).feature_options  # a finite box
    assert "low" not in finite and "high" not in finite
    assert agent_for(env, "tiles", feature_options=given).features.spec()["low"] == [-1, -9, 0, 0]


def test_train_gym_says_the_bounds_it_found_and_saves_them(tmp_path, capsys):
    from sarsalab.agents.io import load_agent
    from sarsalab.cli import main

    path = tmp_path / "pole.npz"
    assert main(["train", "gym", "CartPole-v1", "--episodes", "3", "--save", str(path),
                 "--json"]) == 0  # fmt: skip
    out = json.loads(capsys.readouterr().out)
    lo, hi, found = observed_bounds(gymnasium.make("CartPole-v1"), seed=0)
    assert found == [1, 3] and out["bounds_found"].startswith("dimension(s) [1, 3] unbounded")
    assert f"low {[round(float(lo[i]), 3) for i in found]}" in out["bounds_found"]
    assert "--low / --high" in out["bounds_found"]
    _, config = load_agent(path)  # the choice is in the saved agent's configuration
    assert config["features"]["low"] == lo.tolist() and config["features"]["high"] == hi.tolist()
    assert main(["train", "gym", "CartPole-v1", "--episodes", "2", "--low=-5,-5,-1,-5",
                 "--high=5,5,1,5", "--json"]) == 0  # fmt: skip
    assert json.loads(capsys.readouterr().out)["bounds_found"] is None


def test_the_docs_state_the_bounds_rule_of_the_library():
    """README and docs/gym.md say the number of random steps and the widening that
    sarsalab.agents.bounds uses (its constants are the rule's one home)."""
    from pathlib import Path

    from sarsalab.agents.bounds import BOUNDS_STEPS

    root = Path(__file__).resolve().parents[1]
    words = {0.5: "half"}  # the prose's word for the margin: a new margin needs new prose
    assert BOUNDS_MARGIN in words, BOUNDS_MARGIN
    readme = " ".join((root / "README.md").read_text().split())
    guide = " ".join((root / "docs" / "gym.md").read_text().split())
    assert f"bounds found from {BOUNDS_STEPS:,} random steps" in readme
    assert (f"the range {BOUNDS_STEPS:,} uniform-random steps cover, widened by "
            f"{words[BOUNDS_MARGIN]} of it on each side") in guide  # fmt: skip
