"""The step-wise chapter-5 agent (issue 13 §1: AHC, SRV and Q-AHC over any bounded Box
action space): fed a fixed sequence it makes the updates of the compiled
``sequence_updates`` to the bit and of the plain-NumPy ``reference.actor_critic``; its
own draws are the seed's stream in the documented order; a seed gives one run; a few
Pendulum episodes through ``fit`` stay within the action bounds; bad spaces and fields
are refused by name; a saved agent loads with the same greedy actions."""

from __future__ import annotations

import numpy as np
import pytest

from sarsalab import _rng
from sarsalab.agents import ACAgent, evaluate, fit
from sarsalab.agents.io import load_agent, save_agent
from sarsalab.agents.mlp import ScaledInputs
from sarsalab.agents.spaces import agent_for
from sarsalab.learners.ac_sequences import sequence_updates
from sarsalab.reference.actor_critic import ac_reference
from sarsalab.validation import ConfigError

N_IN = 3
# inputs over [0, 1]: (obs - 0) * 1 is obs to the bit, so the agent's inputs are the rows X
UNIT = ScaledInputs(np.zeros(N_IN), np.ones(N_IN))
LOW, HIGH = np.array([-2.0, 0.5]), np.array([2.0, 3.0])
# tiny nets (hidden 2) so the whole file runs in seconds; one compiled kernel serves all
CASES = [("ahc", 1, {}), ("srv", 2, {}), ("q-ahc", 2, {}), ("q-ahc", 2, {"spread": True}),
         ("q-ahc", 1, {"restart": True, "restart_after": 4, "partition": True})]  # fmt: skip


def _agent(learner: str, n_comp: int, **kw) -> ACAgent:
    opts = {"learner": learner, "hidden": 2, "elements": 2, "eta": 0.7, "lam": 0.6,
            "gamma": 0.9, "init_scale": 0.5, "seed": 3}  # fmt: skip
    opts.update(kw)
    return ACAgent(LOW[:n_comp], HIGH[:n_comp], UNIT, **opts)


def _sequence(n: int = 40, seed: int = 5, p_term: float = 0.2):
    """States in [0, 1]^3, payoffs in [0, 0.3), trial ends (the last row one)."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(0.0, 1.0, (n, N_IN))
    R = rng.uniform(0.0, 0.3, n)
    TERM = rng.uniform(size=n) < p_term
    TERM[-1] = True
    return X, R, TERM


def _drive(agent: ACAgent, X, R, TERM, given=None):
    """Run ``agent`` over the sequence (``begin`` at each trial's first row, ``step`` with
    the next row's state, terminated at TERM); ``given = (O, NZ)`` hands it each row's
    options and normals.  Returns the weights and TD errors after each row's update, the
    actions at each row and the options it took (index within the system)."""
    n = len(X)
    W, D, A, O = [], [], [], []
    lo = agent.architecture.sys_lo[0]
    a = None
    start = True
    for t in range(n):
        if start:
            if given is not None:
                agent._give(given[0][t], given[1][t])
            a = agent.begin(X[t])
            start = False
        A.append(a.copy())
        O.append(int(agent._st.opt[agent._st.ints[0], 0] - lo))
        if given is not None and not TERM[t]:
            agent._give(given[0][t + 1], given[1][t + 1])
        a = agent.step(R[t], X[t + 1] if not TERM[t] else X[t], bool(TERM[t]))
        W.append(agent.weights.copy())
        D.append(agent.td_errors.copy())
        start = bool(TERM[t])
    return np.array(W), np.array(D), np.array(A), np.array(O)


# (a) the same updates as sequence_updates and the reference ---------------------------------
#
# The draws are the only part of a step that a given sequence cannot fix, so the agent has a
# hook (_give) taking each row's options and normals, as sequence_updates does: then every
# other part of the agent (scaling the inputs and the actions, the order of act and
# td_update, the swap of the two passes, traces cleared at begin and at the trial's end)
# must give sequence_updates' weights to the bit, and those of the plain-NumPy reference,
# written again from the thesis and sharing no compiled code (1e-12).  The agent's own draws
# are checked next, against a plain-Python replay of its random stream.


@pytest.mark.parametrize(("learner", "n_comp", "kw"), CASES)
def test_given_draws_reproduce_sequence_updates(learner, n_comp, kw):
    agent = _agent(learner, n_comp, **kw)
    X, R, TERM = _sequence()
    rng = np.random.default_rng(11)
    O = rng.integers(0, agent.architecture.sys_n[0], (len(X), 1))  # noqa: E741
    NZ = rng.standard_normal((len(X), n_comp))
    assert np.array_equal(UNIT.encode(X[0]), X[0])
    w0 = agent.weights.copy()
    W, D, A, _ = _drive(agent, X, R, TERM, given=(O, NZ))
    params = agent.params
    info: dict = {}
    Ws, Ds, Us = sequence_updates(params, w0, X, O, NZ, R, TERM, n_comp, n_in=N_IN,
                                  restart_seed=3, info=info)  # fmt: skip
    assert np.array_equal(W, Ws)
    assert np.array_equal(D, Ds)
    lo, hi = LOW[:n_comp], HIGH[:n_comp]
    assert np.array_equal(A, lo + (hi - lo) * Us)
    if params.restart:  # the same restarts (the agent counts them all in one row)
        assert info["restarts"].sum() > 0
        assert np.array_equal(agent._restart.counts[0], info["restarts"].sum(0))
    Wr, Dr, Ur = ac_reference(params, agent.architecture, agent.layout, w0, X, O, NZ, R, TERM,
                              restart_seed=3)  # fmt: skip
    np.testing.assert_allclose(W, Wr, rtol=0, atol=1e-12)
    np.testing.assert_allclose(D, Dr, rtol=0, atol=1e-12)
    np.testing.assert_allclose(A, lo + (hi - lo) * Ur, rtol=0, atol=1e-12)
    assert agent.steps == len(X)
    assert agent.episodes == int(TERM.sum())


def _py_normal(s: _rng.PyStream) -> float:
    """gaussian.normal written again: Box-Muller's cosine branch of two uniforms."""
    u1 = 1.0 - s.uniform()
    u2 = s.uniform()
    return float(np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2))


@pytest.mark.parametrize(("learner", "n_comp"), [("ahc", 1), ("q-ahc", 2)])
def test_own_draws_are_the_seeds_stream(learner, n_comp):
    """The agent drawing for itself: replaying its AGENT stream in plain Python (per
    selection one uniform for q-ahc's Boltzmann choice, then per component two for a
    normal) gives the normals; with the options it took, sequence_updates and the reference
    then reproduce its weights."""
    agent = _agent(learner, n_comp, seed=9, t_start=0.2, t_end=0.2)
    X, R, TERM = _sequence(seed=8)
    w0 = agent.weights.copy()
    W, _, _, O = _drive(agent, X, R, TERM)
    stream = _rng.PyStream(_rng.make_stream(9, _rng.AGENT))
    k = int(agent.architecture.sys_n[0])
    NZ = np.zeros((len(X), n_comp))
    for t in range(len(X)):
        if k > 1:
            stream.uniform()
        NZ[t] = [_py_normal(stream) for _ in range(n_comp)]
    if k > 1:
        assert len(set(O.tolist())) > 1  # Boltzmann took both options
    Ws, _, _ = sequence_updates(agent.params, w0, X, O[:, None], NZ, R, TERM, n_comp, n_in=N_IN)
    np.testing.assert_allclose(W, Ws, rtol=0, atol=1e-12)
    Wr, _, _ = ac_reference(agent.params, agent.architecture, agent.layout, w0, X, O[:, None],
                            NZ, R, TERM)  # fmt: skip
    np.testing.assert_allclose(W, Wr, rtol=0, atol=1e-12)


def test_truncation_bootstraps_then_clears_traces():
    agent = _agent("q-ahc", 2)
    X, R, _ = _sequence(n=4)
    agent.begin(X[0])
    q1 = agent.values(X[1])  # Q(x_1) is read when o_1 is drawn: before the first update
    agent.step(R[0], X[1], False, False)
    assert np.any(agent.traces != 0.0)
    q2 = agent.values(X[2])
    o1 = agent._st.opt[agent._st.ints[0], 0]
    agent.step(R[1], X[2], False, True)
    o2 = agent._st.opt[agent._st.ints[0], 0]  # the option drawn at X[2]
    assert np.all(agent.traces == 0.0)
    assert agent.td_errors[0] == pytest.approx(R[1] + 0.9 * q2[o2] - q1[o1], abs=1e-14)
    agent.begin(X[3])  # a new episode starts as usual


# (b) a seed gives one run -------------------------------------------------------------------


def test_same_seed_same_run():
    X, R, TERM = _sequence(seed=2)
    runs = [_drive(_agent("q-ahc", 2, seed=s), X, R, TERM) for s in (4, 4, 5)]
    for a, b in zip(runs[0], runs[1], strict=True):
        assert np.array_equal(a, b)
    assert not np.array_equal(runs[0][2], runs[2][2])


# (c) Pendulum through fit -------------------------------------------------------------------


def test_pendulum_episodes_within_bounds():
    gym = pytest.importorskip("gymnasium")

    class Record(gym.Wrapper):
        def __init__(self, env):
            super().__init__(env)
            self.actions = []

        def step(self, action):
            self.actions.append(np.array(action, dtype=np.float64))
            return self.env.step(action)

    base = gym.make("Pendulum-v1", max_episode_steps=60)
    # rewards in [-16.3, 0]: scaled so the returns stay within the sigmoid's (0, 1)
    env = Record(gym.wrappers.TransformReward(base, lambda r: 0.5 + r / 400.0))
    for learner in ("ahc", "srv", "q-ahc"):
        agent = agent_for(env, "mlp", learner=learner, hidden=2, elements=2, seed=1)
        del env.actions[:]  # agent_for's random steps (the reward map's rollout)
        assert agent.action_dim == 1
        res = fit(env, agent, episodes=3, seed=0)
        assert res.diverged is None
        assert res.lengths == [60, 60, 60]
        ev = evaluate(env, agent, episodes=1, seed=1)
        assert ev.lengths == [60]
    acts = np.array(env.actions)
    assert acts.shape == (4 * 60, 1)  # the last learner's
    assert np.all(acts >= -2.0) and np.all(acts <= 2.0)
    assert acts.std() > 0.1  # it explores


# (d) refusals -------------------------------------------------------------------------------


class _Env:
    def __init__(self, action_space, observation_space):
        self.action_space = action_space
        self.observation_space = observation_space


def test_refusals():
    gym = pytest.importorskip("gymnasium")
    from gymnasium import spaces

    obs = spaces.Box(-1.0, 1.0, (2,))
    with pytest.raises(ConfigError, match=r"action space Discrete\(3\).*learner 'ahc'"):
        agent_for(_Env(spaces.Discrete(3), obs), "mlp", learner="ahc")
    with pytest.raises(ConfigError, match="unbounded"):
        agent_for(_Env(spaces.Box(-np.inf, np.inf, (1,)), obs), "mlp", learner="q-ahc")
    with pytest.raises(ConfigError, match="Q-learners"):
        agent_for(_Env(spaces.Box(-1.0, 1.0, (1,)), obs), "mlp", learner="q")
    with pytest.raises(
        ConfigError,
        match="hidden: not options of learner 'srv' "
        r"\(LinearACAgent",
    ):  # over tiles: no hidden units
        agent_for(_Env(spaces.Box(-1.0, 1.0, (1,)), obs), "tiles", learner="srv", hidden=3)
    with pytest.raises(ConfigError, match="valid approximators are: tiles, rbf, table, mlp"):
        agent_for(_Env(spaces.Box(-1.0, 1.0, (1,)), obs), "grid", learner="srv")
    with pytest.raises(ConfigError, match="trace: not options of learner 'ahc'"):
        agent_for(_Env(spaces.Box(-1.0, 1.0, (1,)), obs), "mlp", learner="ahc", trace="dutch")
    with pytest.raises(ConfigError, match="action component 0"):
        ACAgent([-np.inf], [1.0], UNIT)
    with pytest.raises(ConfigError, match="action component 1"):
        ACAgent([0.0, 1.0], [1.0, 1.0], UNIT)
    with pytest.raises(ConfigError, match="eta"):
        ACAgent([0.0], [1.0], UNIT, eta=0.0)
    with pytest.raises(ConfigError, match="learner"):
        ACAgent([0.0], [1.0], UNIT, learner="vector-ahc")
    with pytest.raises(ConfigError, match="networks"):
        ACAgent(np.zeros(20), np.ones(20), UNIT, learner="q-ahc", elements=3)
    with pytest.raises(ConfigError, match="observation has 2 values"):
        ACAgent([0.0], [1.0], UNIT).begin([0.0, 0.0])
    assert gym is not None


def test_non_finite_observation_is_an_error():
    agent = _agent("ahc", 1)
    agent.begin(np.full(N_IN, 0.5))
    with pytest.raises(FloatingPointError, match="non-finite observation"):
        agent.step(0.0, [np.nan, 0.0, 0.0], False)


# (e) save and load --------------------------------------------------------------------------


def test_save_load_round_trip(tmp_path):
    agent = ACAgent([-2.0, 0.0], [2.0, 1.0], ScaledInputs([-1, -1, -8], [1, 1, 8]),
                    learner="q-ahc", hidden=2, elements=2, seed=2, bound="squash")  # fmt: skip
    rng = np.random.default_rng(0)
    a = agent.begin(rng.uniform(-1, 1, 3))
    for t in range(30):
        a = agent.step(0.1, rng.uniform(-1, 1, 3), t % 10 == 9)
        if t % 10 == 9:
            a = agent.begin(rng.uniform(-1, 1, 3))
    assert a.shape == (2,)
    path = save_agent(tmp_path / "ac.npz", agent, env_id="Pendulum-v1", summary={"steps": 30})
    loaded, config = load_agent(path)
    assert isinstance(loaded, ACAgent)
    assert config["learner"] == "ac" and config["n_actions"] == 2
    assert loaded.config == agent.config
    assert np.array_equal(loaded.weights, agent.weights)
    for obs in rng.uniform(-1, 1, (5, 3)):
        g = agent.greedy_action(obs)
        assert np.array_equal(loaded.greedy_action(obs), g)
        assert np.all(g >= [-2.0, 0.0]) and np.all(g <= [2.0, 1.0])


def test_cli_train_gym_learner(tmp_path, capsys):
    import json

    gym = pytest.importorskip("gymnasium")
    from sarsalab.cli import main

    path = tmp_path / "srv.npz"
    argv = ["train", "gym", "Pendulum-v1", "--learner", "srv", "--approx", "mlp",
            "--episodes", "1", "--hidden", "2", "--reward-scale", "0.002", "--save", str(path),
            "--json"]  # fmt: skip
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["learner"] == "srv" and out["engine"] == "gymnasium" and out["steps"] == 200
    assert out["agent"]["hidden"] == 2 and out["reward_scale"] == 0.002
    agent, _ = load_agent(path)
    assert agent.params.learner == "srv"
    # returns in Pendulum's own units, not the scaled rewards the agent learnt from: the
    # greedy mean is the library's on the plain environment, and the training return of
    # 200 steps (each reward in [-16.3, 0]) lies far below the scaled range [-6.6, 0]
    want = evaluate(gym.make("Pendulum-v1"), agent, episodes=100, seed=1)
    assert out["greedy_mean_return"] == pytest.approx(np.mean(want.returns), rel=1e-12)
    assert -16.3 * 200 <= out["mean_return_last_100"] < -50.0
    # `sarsalab evaluate` of the saved file: the library's greedy episodes, same numbers
    assert main(["evaluate", str(path), "--episodes", "2", "--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    env = gym.make("Pendulum-v1")
    want = evaluate(env, load_agent(path)[0], episodes=2, seed=0)
    assert ev["episodes"] == 2 and ev["mean_return"] == pytest.approx(np.mean(want.returns))
    assert main(["train", "gym", "CartPole-v1", "--learner", "q-ahc", "--episodes", "1"]) == 2
    assert "Discrete(2)" in capsys.readouterr().err
