"""Agents for Gymnasium spaces (refusals that name the space) and saved agents (no pickle,
the hashed tile coder's table kept): issue 13 §1 and §5."""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
from gymnasium import spaces  # noqa: E402

from sarsalab.agents import fit  # noqa: E402
from sarsalab.agents.io import is_agent_file, load_agent, save_agent  # noqa: E402
from sarsalab.agents.spaces import agent_for, features_for  # noqa: E402
from sarsalab.validation import ConfigError  # noqa: E402


class _Spaces(gymnasium.Env):
    def __init__(self, obs, act):
        self.observation_space, self.action_space = obs, act


def test_unsupported_spaces_are_refused_naming_them():
    box = spaces.Box(-1.0, 1.0, shape=(2,))
    with pytest.raises(ConfigError, match=r"observation space Dict.*not supported"):
        agent_for(_Spaces(spaces.Dict({"a": box}), spaces.Discrete(2)))
    with pytest.raises(ConfigError, match=r"action space MultiDiscrete.*Discrete"):
        agent_for(_Spaces(box, spaces.MultiDiscrete([2, 2])))
    unbounded = spaces.Box(-np.inf, np.inf, shape=(3,))
    with pytest.raises(ConfigError, match=r"unbounded in dimension\(s\) \[0, 1, 2\].*--low"):
        features_for(unbounded, "tiles")
    f = features_for(unbounded, "tiles", low=[-1, -1, -1], high=[1, 1, 1])
    assert f.n_obs == 3 and f.max_active == 8
    with pytest.raises(ConfigError, match="use --approx table"):
        features_for(spaces.Discrete(4), "tiles")
    with pytest.raises(ConfigError, match="valid approximators are: tiles, rbf, table"):
        features_for(box, "cmac")


def test_a_saved_agent_loads_without_pickle_and_acts_the_same(tmp_path):
    env = gymnasium.make("MountainCar-v0")
    hashed = {"n_tilings": 8, "tiles": 8, "hashed_size": 4096}  # tiles3's index table saved
    agent = agent_for(env, "tiles", rule="modified", trace="replacing", eta=0.5 / 8,
                      lam=0.9, epsilon=0.0, seed=3, feature_options=hashed)  # fmt: skip
    fit(env, agent, episodes=3, seed=0)
    path = save_agent(tmp_path / "a.npz", agent, env_id="MountainCar-v0", summary={"n": 3})
    assert is_agent_file(path) and not is_agent_file(tmp_path / "missing.npz")
    with np.load(path, allow_pickle=False) as z:  # everything is plain arrays
        assert "feat.iht.keys" in z.files and z["weights"].shape == (3, 4096)
    back, config = load_agent(path)
    assert config["env_id"] == "MountainCar-v0" and config["summary"] == {"n": 3}
    np.testing.assert_array_equal(back.weights, agent.weights)
    rng = np.random.default_rng(0)
    for _ in range(50):  # the same index table: the same values everywhere
        x = rng.uniform(env.observation_space.low, env.observation_space.high)
        np.testing.assert_array_equal(back.values(x), agent.values(x))
    # a file written before the tile coder kept its memo (a cache) loads, acting the same
    with np.load(path, allow_pickle=False) as z:
        old = {k: z[k] for k in z.files if k != "feat.memo"}
    np.savez(tmp_path / "old.npz", **old)
    before, _ = load_agent(tmp_path / "old.npz")
    for _ in range(20):
        x = rng.uniform(env.observation_space.low, env.observation_space.high)
        np.testing.assert_array_equal(before.values(x), agent.values(x))
    # the held increments exist only when held (an episode's end would otherwise pass over
    # the whole table); a file of before, with a table-sized dw of zeros, still loads, and
    # one whose dw holds an increment is refused rather than losing it
    assert agent._lin.dw.shape == (0,) and "state.lin.dw" in old
    old["state.lin.dw"] = np.zeros(agent.weights.size)
    np.savez(tmp_path / "old_dw.npz", **old)
    np.testing.assert_array_equal(load_agent(tmp_path / "old_dw.npz")[0].weights, agent.weights)
    old["state.lin.dw"][7] = 0.5
    np.savez(tmp_path / "old_dw_held.npz", **old)
    with pytest.raises(ConfigError, match="state.lin.dw"):
        load_agent(tmp_path / "old_dw_held.npz")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ConfigError, match="not an agent file"):
        load_agent(bad)


def _resume_case(kind: str):
    """(environment id, a fresh agent) whose learning draws random numbers: epsilon-greedy
    tiles, Boltzmann MLP, Q-AHC with the restart remedy (its idle counts and bonuses)."""
    from sarsalab.agents import ACAgent, MLPAgent
    from sarsalab.agents.mlp import ScaledInputs

    if kind == "linear":
        env_id = "MountainCar-v0"
        opts = {"rule": "modified", "trace": "replacing", "eta": 0.5 / 8, "lam": 0.9,
                "epsilon": 0.1, "seed": 3}  # fmt: skip
        return env_id, agent_for(gymnasium.make(env_id), "tiles", **opts)
    if kind == "linear-ac":  # Q-AHC over tiles: options drawn epsilon-greedily, samples
        env = gymnasium.make("Pendulum-v1")
        return "Pendulum-v1", agent_for(env, "tiles", learner="q-ahc", elements=2,
                                        epsilon=0.2, seed=3)  # fmt: skip
    if kind == "mlp":
        box = ScaledInputs([-2.4, -3.0, -0.21, -3.5], [2.4, 3.0, 0.21, 3.5])
        return "CartPole-v1", MLPAgent(2, box, hidden=2, eta=0.5, lam=0.7, seed=3)
    box = ScaledInputs([-1, -1, -8], [1, 1, 8])
    return "Pendulum-v1", ACAgent([-2.0], [2.0], box, learner="q-ahc", hidden=2, elements=2,
                                  restart=True, restart_after=4, seed=3)  # fmt: skip


@pytest.mark.parametrize("kind", ["linear", "mlp", "ac", "linear-ac"])
def test_a_loaded_agent_goes_on_learning_exactly_as_the_saved_one(tmp_path, kind):
    """Train, save, load; then the saved agent and the loaded one learn on from the same
    environment seeds: the same returns and weights to the bit (traces, counters, the
    random streams and the restart remedy's state travel in the file)."""
    env_id, agent = _resume_case(kind)
    fit(gymnasium.make(env_id), agent, episodes=3, seed=0)
    path = save_agent(tmp_path / "a.npz", agent, env_id=env_id)
    back, _ = load_agent(path)
    on = fit(gymnasium.make(env_id), agent, episodes=3, seed=7)
    resumed = fit(gymnasium.make(env_id), back, episodes=3, seed=7)
    assert resumed.returns == on.returns and resumed.lengths == on.lengths
    np.testing.assert_array_equal(back.weights, agent.weights)
    # a file written before the state was saved loads with a fresh one; a file with part
    # of it is refused, naming what it lacks
    with np.load(path, allow_pickle=False) as z:
        files = {k: z[k] for k in z.files}
    state = sorted(k for k in files if k.startswith("state."))
    np.savez(tmp_path / "old.npz", **{k: v for k, v in files.items() if k not in state})
    old, _ = load_agent(tmp_path / "old.npz")
    np.testing.assert_array_equal(old.weights, np.load(path)["weights"])
    np.savez(tmp_path / "part.npz", **{k: v for k, v in files.items() if k != state[0]})
    with pytest.raises(ConfigError, match=f"learning state lacks {state[0]}"):
        load_agent(tmp_path / "part.npz")


def test_train_gym_from_the_command_line(tmp_path, capsys):
    import json

    from sarsalab.cli import main

    path = tmp_path / "lake.npz"
    assert main(["train", "gym", "FrozenLake-v1", "--episodes", "40", "--epsilon", "0.1",
                 "--save", str(path), "--json"]) == 0  # fmt: skip
    out = json.loads(capsys.readouterr().out)
    assert out["env_id"] == "FrozenLake-v1" and out["episodes"] == 40
    assert out["features"]["kind"] == "table" and out["agent"]["trace"] == "replacing"
    agent, config = load_agent(path)
    assert len(config["summary"]["returns"]) == 40 and agent.n_actions == 4
    assert main(["train", "gym"]) == 2
    assert "needs an environment id" in capsys.readouterr().err
    assert main(["train", "gym", "FrozenLake-v1", "--track", "small"]) == 2
    assert "--track applies to `sarsalab train [racetrack]`" in capsys.readouterr().err
    assert main(["train", "--approx", "tiles", "--trials", "2"]) == 2
    assert "--approx applies to `sarsalab train gym ENV_ID`" in capsys.readouterr().err
    assert main(["train", "gym", "Nope-v9"]) == 2
    assert "unknown or unusable environment 'Nope-v9'" in capsys.readouterr().err


def test_solved_at_counts_the_episodes_to_the_threshold():
    from sarsalab.agents import solved_at

    r = [0.0] * 50 + [10.0] * 100
    # the mean of 100 reaches 9.5 when 95 of the last 100 are 10: after 145 episodes
    assert solved_at(r, 9.5) == 145
    assert solved_at(r, 10.5) is None and solved_at(r[:99], 0.0) is None


def test_an_mlp_agent_saves_loads_and_trains_from_the_command_line(tmp_path, capsys):
    import json

    from sarsalab.cli import main

    env = gymnasium.make("CartPole-v1")
    bounds = {"low": [-2.4, -3, -0.21, -3.5], "high": [2.4, 3, 0.21, 3.5]}
    agent = agent_for(env, "mlp", feature_options=bounds, rule="q-lambda", eta=0.5,
                      lam=0.5, gamma=0.9, seed=2)  # fmt: skip
    fit(env, agent, episodes=3, seed=0)
    back, config = load_agent(save_agent(tmp_path / "m.npz", agent, env_id="CartPole-v1"))
    assert config["learner"] == "mlp" and back.config == agent.config
    np.testing.assert_array_equal(back.weights, agent.weights)
    x = np.array([0.1, -0.2, 0.05, 0.3])
    np.testing.assert_array_equal(back.values(x), agent.values(x))
    with pytest.raises(ConfigError, match="trace: options of the linear agent"):
        agent_for(env, "mlp", feature_options=bounds, trace="replacing")
    assert main(["train", "gym", "CartPole-v1", "--approx", "mlp", "--low=-2.4,-3,-0.21,-3.5",
                 "--high=2.4,3,0.21,3.5", "--episodes", "5", "--eta", "0.5",
                 "--json"]) == 0  # fmt: skip
    out = json.loads(capsys.readouterr().out)
    assert out["episodes"] == 5 and out["features"]["kind"] == "scaled"
    assert out["engine"] == "gymnasium"  # the fused loop takes the linear agents


def test_the_boltzmann_start_is_t_max_and_the_old_name_still_loads(tmp_path):
    """The agents name the Boltzmann schedule's start eq. A.2's T_max (``t_max``), as the
    race track's TableParams does; ``temperature=`` still works with a warning, and a file
    written with the old key loads with the same schedule."""
    import json

    from sarsalab.agents import Agent, MLPAgent
    from sarsalab.agents.mlp import ScaledInputs
    from sarsalab.agents.spaces import features_for

    env = gymnasium.make("MountainCar-v0")
    feats = features_for(env.observation_space, "tiles")
    new = Agent(3, feats, policy="boltzmann", t_max=0.3)
    with pytest.warns(DeprecationWarning, match="t_max"):
        old = Agent(3, feats, policy="boltzmann", temperature=0.3)
    assert new.config["t_max"] == old.config["t_max"] == 0.3 and "temperature" not in new.config
    with pytest.warns(DeprecationWarning):
        mlp = MLPAgent(3, ScaledInputs([0.0, 0.0], [1.0, 1.0]), temperature=0.2)
    assert mlp.config["t_max"] == 0.2
    path = save_agent(tmp_path / "a.npz", new, env_id="MountainCar-v0")
    with np.load(path, allow_pickle=False) as z:
        files = {k: z[k] for k in z.files}
    cfg = json.loads(str(files["config"]))
    cfg["agent"]["temperature"] = cfg["agent"].pop("t_max")
    files["config"] = np.array(json.dumps(cfg))
    np.savez(tmp_path / "old.npz", **files)
    back, _ = load_agent(tmp_path / "old.npz")
    assert back.config["t_max"] == 0.3


def test_an_agent_file_is_described_by_its_own_fields():
    """The words `evaluate` prints for an agent file: a Q-agent's rule, features, trace and
    lambda; an actor-critic's learner and networks (it has no rule, architecture or trace)."""
    from sarsalab.report.agents import describe_agent

    tiles = {"kind": "tiles", "n_tilings": 8, "tiles": [8, 8], "hashed_size": 4096}
    q = {"rule": "modified", "trace": "replacing", "lam": 0.9}
    assert describe_agent({"agent": q, "features": tiles}) == (
        "modified, 8 tilings of 8x8 tiles (hashed 4096), replacing traces, λ 0.9"
    )
    mlp = {"rule": "modified", "hidden": 3, "architecture": "separate", "lam": 0.9}
    assert describe_agent({"learner": "mlp", "agent": mlp, "features": {"kind": "scaled"}}) == (
        "modified, MLP, 3 hidden (separate), scaled inputs, accumulating traces, λ 0.9"
    )
    ac = {"learner": "ahc", "hidden": 3, "lam": 0.25}
    assert describe_agent({"learner": "ac", "agent": ac, "features": {"kind": "scaled"}}) == (
        "ahc, MLP, 3 hidden, scaled inputs, λ 0.25"
    )
