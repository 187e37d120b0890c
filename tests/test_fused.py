"""The fused loop (sarsalab.agents.fused, issue 13 §2): an agent run on a compiled twin in
one compiled call equals, bit for bit, the same agent driven one step at a time from Python
over the twin's kernels, and over Gymnasium's own environment started from the twin's
start states; and ``sarsalab bench gym`` runs."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from sarsalab import _rng
from sarsalab.agents import Agent, Tiles
from sarsalab.agents.fused import NO_TIME_LIMIT, fit_twin, make_fused
from sarsalab.envs.classic import TWINS, time_limit_truncated
from sarsalab.validation import ConfigError

#: finite boxes for the tilings (Gymnasium's CartPole velocities are unbounded; Acrobot's
#: observation is cos/sin of the two angles and the two clipped velocities)
BOXES = {
    "MountainCar-v0": ((-1.2, -0.07), (0.6, 0.07)),
    "CartPole-v1": ((-2.4, -3.0, -0.21, -3.5), (2.4, 3.0, 0.21, 3.5)),
    "Acrobot-v1": ((-1, -1, -1, -1, -4 * math.pi, -9 * math.pi),
                   (1, 1, 1, 1, 4 * math.pi, 9 * math.pi)),
}  # fmt: skip
#: (episodes, epsilon): enough episodes that the runs learn, end at the goal and time out
CASES = {"MountainCar-v0": (40, 0.0), "CartPole-v1": (150, 0.05), "Acrobot-v1": (8, 0.05)}
IDS = list(CASES)


def _agent(env_id: str, epsilon: float, seed: int = 3, eta: float = 0.5 / 8) -> Agent:
    lo, hi = BOXES[env_id]
    tiles = (8,) * len(lo) if env_id == "MountainCar-v0" else (4,) * len(lo)
    return Agent(TWINS[env_id].n_actions, Tiles(8, tiles, lo, hi, hashed_size=4096),
                 rule="modified", trace="replacing", eta=eta, lam=0.9, gamma=1.0,
                 epsilon=epsilon, seed=seed)  # fmt: skip


def _stepwise_twin(env_id, agent, episodes, seed, max_steps, log=None):
    """The agent one step at a time over the twin's kernels, called from Python; the
    episodes' lengths and returns are appended to ``log`` (two lists) as they end."""
    twin = TWINS[env_id]
    state, obs = twin.new_state(), twin.new_obs()
    rng = _rng.make_stream(seed, _rng.WORLD)
    lengths, returns = ([], []) if log is None else log
    for _ in range(episodes):
        twin.reset(state, rng)
        twin.observe(state, obs)
        a = agent.begin(obs)
        t, ret = 0, 0.0
        while True:
            r, term = twin.step(state, a, obs)
            t += 1
            ret += r
            trunc = bool(time_limit_truncated(t, max_steps))
            a = agent.step(r, obs, term, trunc)
            if term or trunc:
                break
        lengths.append(t)
        returns.append(ret)
    return lengths, returns


def _stepwise_gymnasium(env_id, agent, episodes, seed):
    """The agent one step at a time over ``gymnasium.make(env_id)`` (its TimeLimit
    included), each episode started from the twin's start state of the same stream."""
    twin = TWINS[env_id]
    env = gym.make(env_id)
    state, obs = twin.new_state(), twin.new_obs()
    rng = _rng.make_stream(seed, _rng.WORLD)
    lengths, returns = [], []
    for _ in range(episodes):
        env.reset()  # (TimeLimit's count starts again; the state is the twin's)
        twin.reset(state, rng)
        env.unwrapped.state = state.copy()
        twin.observe(state, obs)  # the first observation: the state through float32
        a = agent.begin(obs)
        t, ret = 0, 0.0
        while True:
            gobs, r, term, trunc, _ = env.step(a)
            t += 1
            ret += float(r)
            a = agent.step(r, gobs, term, trunc)
            if term or trunc:
                break
        lengths.append(t)
        returns.append(ret)
    env.close()
    return lengths, returns


@pytest.mark.parametrize("env_id", IDS)
def test_fused_equals_stepwise_over_the_twin_and_over_gymnasium(env_id):
    episodes, eps = CASES[env_id]
    limit = TWINS[env_id].max_episode_steps
    fused = _agent(env_id, eps)
    res = fit_twin(env_id, fused, episodes=episodes, seed=5)
    assert res.diverged is None and len(res.lengths) == len(res.returns) == episodes
    stepwise = _agent(env_id, eps)
    lengths, returns = _stepwise_twin(env_id, stepwise, episodes, 5, limit)
    assert res.lengths == lengths and res.returns == returns
    assert np.array_equal(fused.weights, stepwise.weights)
    assert fused.steps == stepwise.steps == sum(lengths)
    assert np.array_equal(fused._st.rng, stepwise._st.rng)  # the same draws
    # the run reached both ends of an episode and learnt
    assert max(lengths) == limit and min(lengths) < limit, lengths
    assert np.count_nonzero(fused.weights) > 100
    # over Gymnasium's own environment: the same trajectory, hence the same weights
    gym_agent = _agent(env_id, eps)
    g_lengths, g_returns = _stepwise_gymnasium(env_id, gym_agent, episodes, 5)
    assert g_lengths == lengths and g_returns == returns
    assert np.array_equal(gym_agent.weights, fused.weights)


def test_without_the_time_limit_and_in_pieces():
    """Sutton & Barto's mountain car (no 200-step limit): the first episode runs on past 200
    steps to the goal, as step by step; a short limit cuts every episode there, and the agent
    goes on learning across calls in both paths."""
    a = _agent("MountainCar-v0", 0.0)
    res = fit_twin("MountainCar-v0", a, episodes=5, seed=1, max_steps=NO_TIME_LIMIT)
    assert res.lengths[0] > 200 and all(
        r == -n for r, n in zip(res.returns, res.lengths, strict=True)
    )
    b = _agent("MountainCar-v0", 0.0)
    lengths, _ = _stepwise_twin("MountainCar-v0", b, 5, 1, NO_TIME_LIMIT)
    assert lengths == res.lengths and np.array_equal(a.weights, b.weights)
    # a short limit cuts every episode there; the agent goes on learning across calls
    res2 = fit_twin("MountainCar-v0", a, episodes=3, seed=2, max_steps=50)
    lengths2, _ = _stepwise_twin("MountainCar-v0", b, 3, 2, 50)
    assert res2.lengths == lengths2 == [50, 50, 50] and np.array_equal(a.weights, b.weights)


def test_one_loop_per_twin_and_featuriser_and_refusals():
    a = _agent("CartPole-v1", 0.0)
    twin = TWINS["CartPole-v1"]
    assert make_fused(twin, a.features.kind) is make_fused(twin, a.features.kind)
    assert make_fused(twin, a.features.kind) is not make_fused(TWINS["Acrobot-v1"], a.features.kind)
    with pytest.raises(ConfigError, match="actions"):
        fit_twin("MountainCar-v0", a, episodes=1)
    with pytest.raises(ConfigError, match="observation"):
        fit_twin("Acrobot-v1", _agent("MountainCar-v0", 0.0), episodes=1)
    with pytest.raises(ConfigError, match="env_id"):
        fit_twin("Pendulum-v1", a, episodes=1)
    # (on the mountain car, whose loop the other tests compile: CartPole's is another
    # compile of the loop, run by the extended test_fused_equals_stepwise_...[CartPole-v1])
    assert fit_twin("MountainCar-v0", _agent("MountainCar-v0", 0.0), episodes=0).lengths == []


def test_divergence_is_reported_with_the_episodes_before_it():
    a = _agent("MountainCar-v0", 0.0, eta=2.0)  # a step size far too large
    res = fit_twin("MountainCar-v0", a, episodes=20, seed=0)
    assert res.diverged is not None and 0 < len(res.lengths) < 20
    b = _agent("MountainCar-v0", 0.0, eta=2.0)
    log = ([], [])
    with pytest.raises(FloatingPointError) as err:
        _stepwise_twin("MountainCar-v0", b, 20, 0, 200, log)
    assert log == (res.lengths, res.returns) and a.steps == b.steps
    # fit()'s message: the agent's updates, then the environment step that diverged
    assert res.diverged == f"{err.value} (environment step {b.steps + 1})"


def test_bench_gym_runs_and_its_reference_does_the_same_work():
    from sarsalab.bench import bench_gym, format_bench_gym
    from sarsalab.reference.agent import py_sarsa_mountain_car

    b = bench_gym(steps=600, numpy_steps=300, repeats=1)
    rates = [r["steps_per_second"] for r in b["methods"]] + [
        b["numpy_reference"]["steps_per_second"]
    ]
    assert len(rates) == 5 and all(r > 0 for r in rates)
    assert all(r["steps"] == b["methods"][0]["steps"] >= 600 for r in b["methods"])
    assert b["speedup_fused_vs_numpy"] > 0
    assert "fused" in format_bench_gym(b)
    # the table-size rows: the same walk, so the same steps, for a 4,096- and a 2**20-entry
    # table (the times are the bench's to print, not a test's to judge)
    sizes = b["table_sizes"]
    assert [r["method"].split(", ")[-1] for r in sizes] == ["4,096 entries", "1,048,576 entries"]
    assert sizes[0]["steps"] == sizes[1]["steps"] == 600 - 600 // 200
    assert b["small_over_large_table"] > 0 and "1,048,576 entries" in format_bench_gym(b)
    # chapter 5's AHC over tiles and its plain-Python twin: the same episodes
    ac = b["actor_critic"]
    assert ac["same_work"] and ac["reference"]["steps"] >= 300
    assert ac["methods"][0]["steps"] >= 600 and "compiled / plain Python" in format_bench_gym(b)
    # the plain twin of the bench's agent and car: the fused run's episodes, bit for bit
    ref = py_sarsa_mountain_car(3 * 200, seed=0)
    fused = _agent("MountainCar-v0", 0.0, seed=0)
    res = fit_twin("MountainCar-v0", fused, episodes=len(ref["lengths"]), seed=0)
    assert res.lengths == ref["lengths"] and res.returns == ref["returns"]
    assert np.array_equal(fused.weights, ref["weights"])
