"""Chapter 5's learners over linear features (sarsalab.agents.linear_ac, issue 26 §2)
against their plain-Python twin (sarsalab.reference.linear_ac: dense weights and traces,
no live list, the units, eqs. 5.4-5.5's coefficients and the TD update written out again,
drawing from a pure-Python copy of the agent's stream), step by step and bit for bit; and
what the agent refuses."""

from __future__ import annotations

import math

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
from gymnasium import spaces  # noqa: E402

from sarsalab.agents.features import DiscreteTable, StateRows, Tiles  # noqa: E402
from sarsalab.agents.linear_ac import LinearACAgent, LinearACParams  # noqa: E402
from sarsalab.approx.tiles import active_tiles  # noqa: E402
from sarsalab.reference.linear_ac import PyLinearAC  # noqa: E402
from sarsalab.validation import ConfigError  # noqa: E402


def _logistic(x: float) -> float:
    return 1.0 / (1.0 + math.exp(-x))


def _twin(agent: LinearACAgent, features) -> PyLinearAC:
    """The plain-Python twin with the agent's options, weights and stream."""
    opts = {k: v for k, v in agent.config.items() if k != "seed"}
    twin = PyLinearAC(agent.low, agent.high, agent.features.size, agent.features.max_active,
                      features, binary=agent.features.binary, seed=agent.config["seed"],
                      **opts)  # fmt: skip
    twin.w[:] = agent.weights
    return twin


def _follow(env, x, agent, twin, steps: int) -> None:
    """From the first observation ``x``, ``steps`` steps of ``env`` with the agent's
    actions: the twin's actions, traces and weights equal the agent's at every step."""
    np.testing.assert_array_equal(agent.begin(x), twin.begin([float(v) for v in x]))
    for _ in range(steps):
        x, r, term, trunc, _ = env.step(agent._action.copy())
        got = agent.step(r, x, term, trunc).copy()
        want = twin.step(float(r), [float(v) for v in x], term, trunc)
        np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(agent.traces, twin.e)
        np.testing.assert_array_equal(agent.weights, twin.w)


class Drift(gymnasium.Env):
    """States 0..4 in turn (a Discrete observation); the reward is minus the squared
    distance of each action component from s / 4; an episode ends (terminated) after 6
    steps, or is cut (truncated) after 4 every third episode."""

    observation_space = spaces.Discrete(5)

    def __init__(self, n_comp: int = 2):
        self.action_space = spaces.Box(-1.0, 1.0, (n_comp,), dtype=np.float64)
        self.episode = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.episode += 1
        self.s, self.t = self.episode % 5, 0
        return self.s, {}

    def step(self, action):
        r = -float(np.sum((np.asarray(action) - self.s / 4) ** 2))
        self.s, self.t = (self.s + 1) % 5, self.t + 1
        cut = self.episode % 3 == 0 and self.t == 4
        return self.s, r, self.t == 6, cut, {}


_ROWS = np.array([[1.0, 0.0, 0.5], [0.2, 1.0, 0.0], [0.0, 0.3, 1.0], [0.7, 0.7, 0.0],
                  [0.1, 0.0, 0.9]])  # fmt: skip


@pytest.mark.parametrize(
    ("learner", "extra"),
    [("ahc", {}), ("srv", {"value_low": -2.0, "value_high": 0.5}),
     ("q-ahc", {"elements": 3, "epsilon": 0.3}), ("ahc", {"boosted": False, "gamma": 0.9})],
    ids=["ahc", "srv", "q-ahc", "ahc-unboosted"],
)  # fmt: skip
def test_the_kernels_follow_the_equations_step_by_step(learner, extra):
    env = Drift()
    feats = StateRows(_ROWS)
    opts = {"eta": 0.3, "eta_actor": 0.2, "lam": 0.8, "initial_value": 0.0, **extra}
    agent = LinearACAgent(env.action_space.low, env.action_space.high, feats, learner=learner,
                          seed=5, **opts)  # fmt: skip
    agent.weights[:] = np.random.default_rng(1).normal(0.0, 0.3, agent.weights.shape)
    twin = _twin(agent, lambda s: (list(range(3)), [float(v) for v in _ROWS[int(s)]]))
    for _ in range(8):
        x, _ = env.reset()
        np.testing.assert_array_equal(agent.begin(x), twin.begin(x))
        while True:
            a = agent._action.copy()
            x, r, term, trunc, _ = env.step(a)
            got = agent.step(r, x, term, trunc).copy()
            want = twin.step(r, x, term, trunc)
            np.testing.assert_array_equal(agent.weights, twin.w)
            np.testing.assert_array_equal(agent.traces, twin.e)
            if term or trunc:
                break
            np.testing.assert_array_equal(got, want)
        assert not agent.traces.any()  # an episode's end clears every trace
    assert agent.episodes == 8 and agent.steps == twin_steps(8)


def twin_steps(episodes: int) -> int:
    """Drift's steps in its first ``episodes`` episodes (every third cut at 4, else 6)."""
    return sum(4 if e % 3 == 0 else 6 for e in range(1, episodes + 1))


def test_over_tiles_a_step_touches_only_the_live_traces():
    """Binary tiles (hashed into 23, so tilings may share an index): the twin's dense
    traces equal the kernel's live-list ones, and the critic's start is spread over the
    active tiles."""
    env = gymnasium.make("MountainCarContinuous-v0")
    obs_lo, obs_hi = env.observation_space.low, env.observation_space.high
    feats = Tiles(4, (3, 3), obs_lo, obs_hi, hashed_size=23)
    agent = LinearACAgent(env.action_space.low, env.action_space.high, feats, seed=2,
                          eta=0.05, eta_actor=0.1, lam=0.9, initial_value=4.0)  # fmt: skip
    coder = agent._feat

    def phi(x):
        idx = np.zeros(4, dtype=np.int64)
        active_tiles(coder, np.asarray(x, dtype=np.float64), idx)
        return idx.tolist(), [1.0] * 4  # a shared index twice, as the kernel sums it

    x, _ = env.reset(seed=0)
    assert agent.values(x)[0] == pytest.approx(4.0)  # 4 tilings x 4 / 4
    _follow(env, x, agent, _twin(agent, phi), 60)


def test_the_greedy_action_is_the_mean_and_leaves_learning_alone():
    env = Drift(n_comp=1)
    agent = LinearACAgent([-1.0], [1.0], DiscreteTable(5), learner="ahc", seed=0)
    agent.weights[1, 2] = 2.0  # the mean network at state 2
    before = agent._st.rng.copy()
    want = -1.0 + 2.0 * _logistic(2.0)
    assert agent.greedy_action(2)[0] == pytest.approx(want)
    assert agent.greedy_action(0)[0] == pytest.approx(0.0)  # mu = s(0) = 1/2: the middle
    np.testing.assert_array_equal(agent._st.rng, before)  # the training stream untouched
    assert env.action_space.contains(agent.begin(3).astype(np.float64))


def test_bad_options_and_spaces_are_refused_naming_them():
    box = ([-1.0], [1.0])
    with pytest.raises(ConfigError, match="unknown option 'hidden'"):
        LinearACAgent(*box, DiscreteTable(3), hidden=3)
    with pytest.raises(ConfigError, match="eta"):
        LinearACAgent(*box, DiscreteTable(3), eta=0.0)
    with pytest.raises(ConfigError, match="sigma_max"):
        LinearACParams(sigma_min=0.3, sigma_max=0.2)
    with pytest.raises(ConfigError, match="value_high"):
        LinearACParams(value_low=1.0, value_high=1.0)
    with pytest.raises(ConfigError, match="finite with high > low"):
        LinearACAgent([-1.0], [np.inf], DiscreteTable(3))
    with pytest.raises(ConfigError, match="learner"):
        LinearACAgent(*box, DiscreteTable(3), learner="vector-ahc")


def test_the_critic_starts_at_the_initial_value_where_the_features_allow_one():
    """Spread over the active tiles, the value itself over a normalised RBF lattice (its
    features sum to 1); refused over features with no constant sum."""
    from sarsalab.agents import RBF, Agent

    box = ([-1.0], [1.0])
    lattice = RBF((5,), [0.0], [1.0], normalized=True)
    agent = LinearACAgent(*box, lattice, initial_value=7.0)
    assert agent.values(np.array([0.37]))[0] == pytest.approx(7.0)
    q = Agent(2, RBF((5,), [0.0], [1.0], normalized=True), initial_value=-3.0)
    np.testing.assert_allclose(q.values(np.array([0.81])), [-3.0, -3.0])
    with pytest.raises(ConfigError, match="initial_value = 7.0: a start value needs binary"):
        LinearACAgent(*box, RBF((5,), [0.0], [1.0], normalized=False), initial_value=7.0)
    with pytest.raises(ConfigError, match="not StateRows"):
        Agent(2, StateRows(_ROWS), initial_value=1.0)


def test_over_an_rbf_lattice_the_kernels_follow_the_equations_too():
    """Real-valued features (a normalised lattice, every centre active): the third
    featuriser family, against the twin."""
    from sarsalab.agents import RBF
    from sarsalab.approx.tiles import rbf_features

    env = gymnasium.make("MountainCarContinuous-v0")
    lattice = RBF((4, 3), env.observation_space.low, env.observation_space.high, normalized=True)
    agent = LinearACAgent(env.action_space.low, env.action_space.high, lattice, seed=4,
                          learner="q-ahc", elements=2, epsilon=0.3, eta=0.2, eta_actor=0.3,
                          initial_value=2.0)  # fmt: skip
    record = agent._feat

    def phi(x):
        val = np.zeros(12)
        rbf_features(record, np.asarray(x, dtype=np.float64), True, val)
        return list(range(12)), val.tolist()

    x, _ = env.reset(seed=3)
    _follow(env, x, agent, _twin(agent, phi), 80)
