"""`train gym`'s choices where the user gives none live in sarsalab.agents.setup (issues 25,
26): made there from the environment (its spaces, its time limit, a random rollout), by
agent_for as by the command line, printed with the option that changes each, and saved."""

from __future__ import annotations

import pytest

gymnasium = pytest.importorskip("gymnasium")
import numpy as np  # noqa: E402
from gymnasium import spaces  # noqa: E402

from sarsalab.agents import setup  # noqa: E402
from sarsalab.cli import build_parser, main  # noqa: E402


class _Coin(gymnasium.Env):
    """A hand-made world whose rewards are known: observation ``(k, k / 10)`` after step
    ``k`` (unbounded box), two actions, reward ``pay`` a step and ``last`` on the fourth,
    which ends the episode."""

    action_space = spaces.Discrete(2)

    def __init__(self, pay: float = 1.0, last: float = 50.0, box: bool = True):
        self.pay, self.last = pay, last
        self.observation_space = (spaces.Box(-np.inf, np.inf, (2,), dtype=np.float64) if box
                                  else spaces.Discrete(5))  # fmt: skip

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.k = 0
        return self._obs(), {}

    def _obs(self):
        if isinstance(self.observation_space, spaces.Box):
            return np.array([self.k, self.k / 10])
        return self.k

    def step(self, action):
        self.k += 1
        done = self.k == 4
        return self._obs(), self.last if done else self.pay, done, False, {}


class _Never(_Coin):
    """A coin that never ends its episodes (a cost a step)."""

    def __init__(self):
        super().__init__(pay=-1.0, box=False)

    def step(self, action):
        obs, r, _, trunc, info = super().step(action)
        self.k %= 4
        return obs, -1.0, False, trunc, info


def _rollout(rewards, ends):
    from sarsalab.agents.bounds import Rollout

    obs = np.zeros((len(rewards) + 1, 1))
    return Rollout(obs, np.array(rewards, float), np.array(ends, dtype=bool))


def test_the_step_size_is_shared_among_the_active_features():
    assert setup.default_eta("tiles", 8) == setup.STEP_PER_ACTIVE / 8
    assert setup.default_eta("tiles", 32) == setup.STEP_PER_ACTIVE / 32
    assert setup.default_eta("rbf") == setup.default_eta("table") == setup.STEP_PER_ACTIVE


def test_the_tile_shape_follows_the_dimensions():
    # tilings: a power of two >= 4 d, at least 16; tiles: about 4096 a tiling, 4 to 8 a
    # dimension; unhashed while tilings x (tiles + 1)^d <= 2^21
    assert setup.tile_shape(1) == (16, 8, None)
    assert setup.tile_shape(2) == (16, 8, None)  # MountainCar-v0
    assert setup.tile_shape(4) == (16, 8, None)  # CartPole-v1: 16 x 9^4 = 104,976
    assert setup.tile_shape(5) == (32, 5, None)  # 4096^(1/5) = 5.3; 32 x 6^5 = 248,832
    assert setup.tile_shape(6) == (32, 4, None)  # Acrobot-v1: 32 x 5^6 = 500,000
    assert setup.tile_shape(7) == (32, 4, setup.HASHED_SIZE)  # 32 x 5^7 = 2,500,000
    assert setup.tile_shape(9) == (64, 4, setup.HASHED_SIZE)  # 4 x 9 = 36 -> 64


def test_the_optimistic_start_is_the_horizon_times_the_best_going_reward():
    # the reward of a step that ends its episode (50) is not a reward a step can repeat
    value, why = setup.optimistic_start(_rollout([1, 2, 50, 1], [0, 0, 1, 0]), 500, 1.0)
    assert value == 1000.0 and "time limit 500" in why
    value, why = setup.optimistic_start(_rollout([0.5, 50], [0, 1]), None, 0.99)
    assert value == pytest.approx(50.0) and "1/(1-γ)" in why
    # a cost a step: 0 is above every return already
    assert setup.optimistic_start(_rollout([-1, -2, 0], [0, 0, 1]), 200, 1.0)[0] == 0.0
    assert setup.optimistic_start(_rollout([-1, 0.0], [0, 0]), 200, 1.0)[0] == 0.0
    assert setup.optimistic_start(_rollout([3.0], [1]), 200, 1.0)[0] == 0.0  # nothing went on
    # a return the registration calls solved, where higher (no random step reached the goal)
    value, why = setup.optimistic_start(_rollout([-0.1, -0.2], [0, 0]), 999, 1.0, 90.0)
    assert value == 90.0 and "solved return 90" in why
    assert setup.optimistic_start(_rollout([1, 1], [0, 0]), 500, 1.0, 475.0)[0] == 500.0


def test_choose_fills_only_what_is_not_given_and_says_each_choice():
    env = gymnasium.wrappers.TimeLimit(_Coin(pay=2.0), max_episode_steps=30)
    got = setup.choose(env, seed=3)
    keys = [c.key for c in got.choices]
    assert keys == ["approx", "low/high", "episodes", "n_tilings", "tiles", "hashed_size",
                    "eta", "trace", "lam", "gamma", "epsilon", "initial_value"]  # fmt: skip
    o, f = got.agent_options, got.feature_options
    assert got.approx == "tiles" and (f["n_tilings"], f["tiles"], f["hashed_size"]) == (16, 8, None)
    assert o["eta"] == setup.STEP_PER_ACTIVE / 16 and o["trace"] == "replacing"
    assert (o["lam"], o["gamma"], o["epsilon"]) == (0.9, 1.0, 0.0)
    assert o["initial_value"] == 30 * 2.0  # the time limit x the best going reward
    assert got.episodes == setup.TRAIN_EPISODES
    assert {c.key: c.value for c in got.choices}["initial_value"] == 60.0
    # what is given is kept and not said; the step size follows the tilings given
    got = setup.choose(env, "tiles", given={"lam": 0.5, "eta": None, "initial_value": -1.0},
                       features={"n_tilings": 4, "low": [0, 0], "high": [5, 1]})  # fmt: skip
    keys = [c.key for c in got.choices]
    assert "lam" not in keys and "n_tilings" not in keys and "low/high" not in keys
    assert "approx" not in keys and "initial_value" not in keys
    assert got.agent_options["lam"] == 0.5 and got.agent_options["initial_value"] == -1.0
    assert got.agent_options["eta"] == setup.STEP_PER_ACTIVE / 4
    # a table: λ 0, ten episodes a state where that is more; no time limit: γ 0.99 and
    # the horizon 1 / (1 - γ)
    table = setup.choose(_Coin(pay=-1.0, box=False))
    assert table.approx == "table" and table.agent_options["lam"] == 0.0
    assert table.agent_options["gamma"] == setup.GAMMA_WITHOUT_LIMIT
    assert table.agent_options["initial_value"] == 0.0
    assert table.episodes == max(setup.TRAIN_EPISODES, setup.EPISODES_PER_STATE * 5)
    big = setup.choose(_Coin(box=False))
    assert big.agent_options["initial_value"] == pytest.approx(1.0 / (1.0 - 0.99))
    # under a time limit with nothing paid on the way, γ = 1 would keep a looping state's
    # optimistic start for ever: 0.99; with a cost on the way, 1
    limited = gymnasium.wrappers.TimeLimit(_Coin(pay=0.0, box=False), max_episode_steps=9)
    assert setup.choose(limited).agent_options["gamma"] == setup.GAMMA_WITHOUT_LIMIT
    limited = gymnasium.wrappers.TimeLimit(_Coin(pay=-1.0, box=False), max_episode_steps=9)
    assert setup.choose(limited).agent_options["gamma"] == 1.0
    # no random episode ended: the task may never end and the limit only cuts it
    never = gymnasium.wrappers.TimeLimit(_Never(), max_episode_steps=40)
    got = setup.choose(never)
    assert got.agent_options["gamma"] == 1.0 - setup.HORIZON_SHARE / 40
    assert "a horizon of 10 steps" in {c.key: c.why for c in got.choices}["gamma"]


def test_agent_for_makes_the_choices_the_command_line_makes(tmp_path, capsys):
    """`train gym` with no option and agent_for(env) with none build the same agent; every
    choice printed appears in the saved agent's configuration."""
    import json

    from sarsalab.agents.io import load_agent
    from sarsalab.agents.spaces import agent_for

    path = tmp_path / "car.npz"
    assert main(["train", "gym", "MountainCar-v0", "--save", str(path), "--json",
                 "--episodes", "2"]) == 0  # fmt: skip
    out = json.loads(capsys.readouterr().out)
    _, config = load_agent(path)
    chosen = {c["key"]: c["value"] for c in out["chosen"]}
    assert "episodes" not in chosen  # given
    assert set(chosen) >= {"approx", "n_tilings", "tiles", "hashed_size", "eta", "trace",
                           "lam", "gamma", "epsilon", "initial_value"}  # fmt: skip
    assert chosen.pop("learner") == out["learner"] == "q"  # for a Discrete action space
    for key, value in chosen.items():
        if key == "approx":
            assert config["features"]["kind"] == value
        elif key == "tiles":  # one number a dimension
            assert config["features"][key] == [value] * 2
        elif key in config["features"]:
            assert config["features"][key] == value, key
        else:
            assert config["agent"][key] == value, key
    assert config["summary"]["chosen"] == out["chosen"]
    agent = agent_for(gymnasium.make("MountainCar-v0"))
    assert agent.config == config["agent"]
    assert agent.features.spec() == config["features"]
    # the text output says each choice with the option that changes it
    assert main(["train", "gym", "MountainCar-v0", "--episodes", "1"]) == 0
    text = capsys.readouterr().out
    for c in out["chosen"]:
        assert (
            f"chosen                 {c['key']} = " in text and f"({c['option']} to change)" in text
        )


@pytest.mark.parametrize(
    ("env_id", "extra", "learner"),
    [("MountainCarContinuous-v0", [], "ahc"), ("FrozenLake-v1", [], "q"),
     ("CartPole-v1", ["--approx", "mlp"], "q")],
    ids=["linear-ac", "table", "mlp"],
)  # fmt: skip
def test_every_choice_said_is_in_the_saved_file(tmp_path, capsys, env_id, extra, learner):
    """For chapter 5's learner over tiles, a table and the MLP (whose reward map is a
    choice too, kept in the file's summary): what `train gym` says it chose is what the
    saved agent holds, and agent_for(env) with nothing given chooses the same."""
    import json

    from sarsalab.agents.bounds import unbounded_dims
    from sarsalab.agents.io import load_agent
    from sarsalab.agents.spaces import agent_for

    path = tmp_path / "a.npz"
    assert main(["train", "gym", env_id, *extra, "--save", str(path), "--json",
                 "--episodes", "1"]) == 0  # fmt: skip
    out = json.loads(capsys.readouterr().out)
    _, config = load_agent(path)
    chosen = {c["key"]: c["value"] for c in out["chosen"]}
    assert chosen.pop("learner") == out["learner"] == learner
    shape = gymnasium.make(env_id).observation_space.shape
    dims = shape[0] if shape else 1
    for key, value in chosen.items():
        if key == "approx":
            assert config["features"]["kind"] in (value, "scaled")
        elif key == "low/high":  # the found bounds of the unbounded dimensions, rounded
            found = unbounded_dims(gymnasium.make(env_id).observation_space)
            lo, hi = config["features"]["low"], config["features"]["high"]
            assert value == [[round(lo[i], 3) for i in found], [round(hi[i], 3) for i in found]]
        elif key == "reward_map":
            assert out["reward_map"] == value
        elif key == "tiles":
            assert config["features"][key] == [value] * dims
        elif key in config["features"]:
            assert config["features"][key] == value, key
        else:
            assert config["agent"][key] == value, key
    assert config["summary"]["chosen"] == out["chosen"]
    again = agent_for(gymnasium.make(env_id), *(["mlp"] if extra else []))
    assert again.config == config["agent"]


def test_approximator_and_engine_follow_the_spaces_and_the_twins():
    box = spaces.Box(-1.0, 1.0, shape=(2,))
    assert setup.default_approx(spaces.Discrete(4)) == "table"
    assert setup.default_approx(box) == "tiles"
    assert setup.default_approx(box, "q-ahc") == "tiles"  # chapter 5's over linear features
    assert setup.default_engine("MountainCar-v0", "tiles", None, "ahc") == "gymnasium"
    assert setup.default_engine("CartPole-v1", "tiles", None) == "twin"
    assert setup.default_engine("CartPole-v1", "tiles", 1000) == "gymnasium"
    assert setup.default_engine("CartPole-v1", "mlp", None) == "gymnasium"
    assert setup.default_engine("FrozenLake-v1", "table", None) == "gymnasium"


def test_help_prints_the_library_rules():
    gym = build_parser()._subparsers._group_actions[0].choices["train"]
    gym = gym._subparsers._group_actions[0].choices["gym"]
    helps = {a.dest: " ".join(a.help.split()) for a in gym._actions if a.help}
    assert (
        f"(default {setup.TRAIN_EPISODES}, or {setup.EPISODES_PER_STATE} per" in helps["episodes"]
    )
    assert f"at least {setup.MIN_TILINGS})" in helps["tilings"]
    assert f"{setup.LAM_BY_APPROX['table']:g} over table" in helps["lam"]
    assert "replacing with tiles" in helps["trace"] and "accumulating with rbf" in helps["trace"]


def test_the_guide_states_the_library_rules():
    """docs/gym.md's sentence on `train gym`'s defaults says the rules of agents.setup."""
    from pathlib import Path

    page = Path(__file__).resolve().parents[1] / "docs" / "gym.md"
    text = " ".join(page.read_text().split())
    start = text.index("Where you give nothing")
    said = text[start : text.index("`--low`", start)]
    lo, hi = setup.TILES_RANGE
    for phrase in (
        f"a step size of {setup.STEP_PER_ACTIVE} shared among the active features",
        f"λ = {setup.LAM_BY_APPROX['tiles']:g} over tiles and {setup.LAM_BY_APPROX['table']:g} "
        "over a table",
        f"else {setup.GAMMA_WITHOUT_LIMIT:g}", "paid exactly 0", "ε = 0", "calls solved",
        f"1 − {setup.HORIZON_SHARE} / the limit where no random episode ended",
        f"at least {setup.MIN_TILINGS}", f"about {setup.TILES_PER_TILING:,} tiles a tiling",
        f"{lo} to {hi} a dimension", f"{setup.UNHASHED_MAX:,} features",
        f"hashed into {setup.HASHED_SIZE:,}",
        f"{setup.TRAIN_EPISODES:,} episodes", f"{setup.EPISODES_PER_STATE} per state",
        f"{setup.TRACE_BY_APPROX['tiles']} traces over tiles and tables",
        f"{setup.TRACE_BY_APPROX['rbf']} over RBFs",
    ):  # fmt: skip
        assert phrase in said, phrase


def test_packed_constants_name_back_to_the_record():
    """The agents hand their constants to the kernels as two arrays (agents.linear.Packed)
    and the kernels name them at entry: pack then named gives back every field, in both
    agents' records."""
    import numba
    import numpy as np

    from sarsalab.agents import linear as L
    from sarsalab.agents import mlp as M

    for mod in (L, M):
        fields = mod.Hyper._fields
        values = [
            0.5 + k if k < len(L.packed_fields(mod.Hyper)[0]) else 3 + k for k in range(len(fields))
        ]
        hy = mod.Hyper(*values)
        f_names, i_names = L.packed_fields(mod.Hyper)
        assert f_names + i_names == fields  # floats first, as named() reads them
        back = numba.njit(lambda pk, named=mod.named: named(pk))(mod.pack(hy))
        assert tuple(back) == tuple(hy), mod.__name__
        assert isinstance(mod.pack(hy).f, np.ndarray) and mod.pack(hy).i.dtype == np.int64


def test_a_tuple_of_discrete_observations_gets_a_table_of_every_combination():
    """Blackjack-v1's observation, a Tuple of Discrete spaces: one table row per
    combination, each combination its own row (the grid of one cell per value)."""
    from sarsalab.agents import Agent
    from sarsalab.agents.spaces import features_for

    space = spaces.Tuple((spaces.Discrete(3), spaces.Discrete(2, start=1)))
    assert setup.default_approx(space) == "table"
    feats = features_for(space, "table")
    assert feats.size == 6
    agent = Agent(1, feats, epsilon=0.0)
    agent.weights[0] = np.arange(6.0)
    rows = {int(agent.values((a, b))[0]) for a in range(3) for b in (1, 2)}
    assert rows == set(range(6))
    with pytest.raises(Exception, match="Tuple of Discrete: use --approx table"):
        features_for(space, "tiles")
    env = gymnasium.make("Blackjack-v1")
    got = setup.choose(env)
    assert got.approx == "table" and got.episodes == setup.EPISODES_PER_STATE * 32 * 11 * 2
