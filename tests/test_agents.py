"""The step-wise agent (issue 13 §1): its compiled steps against a plain-Python twin of the
same equations, and the identities of the trace kinds: true online TD(lambda) is the
on-line lambda-return algorithm; accumulating traces with updates held to the episode's
end are the off-line lambda-return; lambda = 0 makes every trace the same; replacing and
accumulating agree on a path that never revisits a feature; a dutch step by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sarsalab.agents import Agent, DiscreteTable, GridTable, StateRows, fit
from sarsalab.rules import RULES, lambda_returns, td_errors_py
from sarsalab.validation import ConfigError


def _random_walk_episode(rng, n_states=7):
    """A random walk on 0..n-1 from the middle, reward 1 off the right end, 0 off the left."""
    s = n_states // 2
    path, rewards = [s], []
    while True:
        s += 1 if rng.random() < 0.5 else -1
        if s < 0 or s >= n_states:
            rewards.append(1.0 if s >= n_states else 0.0)
            return path, rewards
        rewards.append(0.0)
        path.append(s)


def _run_prediction(agent, path, rewards):
    """Feed one episode to a one-action agent (policy evaluation: Modified Q = TD(lambda))."""
    assert agent.begin([path[0]]) == 0
    for t, r in enumerate(rewards):
        last = t == len(rewards) - 1
        agent.step(r, [path[t + 1] if not last else 0], last, False)


# --------------------------------------------------------------------------------------------
# the forward views, the slow way


def _online_lambda_return(X, episodes, alpha, lam, gamma, w0):
    """Sutton & Barto (2018) section 12.4: at every horizon h redo the episode's updates
    from its first weights with the truncated lambda-returns G_{t:h}^lambda, whose n-step
    returns bootstrap from the weights of horizon t + n - 1; true online TD(lambda) ends
    each episode with the same weights."""
    w = w0.copy()
    for path, rewards in episodes:
        T = len(rewards)
        w_start = w.copy()
        w_final = {0: w_start.copy()}  # w_final[t] = w_t^t, the last weights of horizon t
        for h in range(1, T + 1):
            wh = w_start.copy()
            for t in range(h):
                m = h - t
                G = sum(
                    (1 - lam) * lam ** (n - 1) * _nstep(X, path, rewards, gamma, w_final, t, n)
                    for n in range(1, m)
                )
                G += lam ** (m - 1) * _nstep(X, path, rewards, gamma, w_final, t, m)
                wh = wh + alpha * (G - float(X[path[t]] @ wh)) * X[path[t]]
            w_final[h] = wh
        w = w_final[T]
    return w


def _nstep(X, path, rewards, gamma, w_final, t, n):
    """G_{t:t+n}: n rewards, then (inside the episode) the value of S_{t+n} with the last
    weights of horizon t + n - 1."""
    g, disc = 0.0, 1.0
    for j in range(n):
        g += disc * rewards[t + j]
        disc *= gamma
    if t + n < len(rewards):
        g += disc * float(X[path[t + n]] @ w_final[t + n - 1])
    return g


def test_true_online_td_is_the_online_lambda_return():
    rng = np.random.default_rng(5)
    X = rng.uniform(0, 1, size=(7, 4))
    episodes = [_random_walk_episode(rng) for _ in range(6)]
    alpha, lam, gamma = 0.1, 0.8, 0.95
    agent = Agent(1, StateRows(X), rule="modified", trace="true-online", policy="greedy",
                  eta=alpha, lam=lam, gamma=gamma)  # fmt: skip
    for path, rewards in episodes:
        _run_prediction(agent, path, rewards)
    want = _online_lambda_return(X, episodes, alpha, lam, gamma, np.zeros(4))
    np.testing.assert_allclose(agent.weights[0], want, rtol=0, atol=1e-10)
    # and it is not the accumulating trace's answer (the test can tell them apart)
    acc = Agent(1, StateRows(X), rule="modified", trace="accumulating", policy="greedy",
                eta=alpha, lam=lam, gamma=gamma)  # fmt: skip
    for path, rewards in episodes:
        _run_prediction(acc, path, rewards)
    assert np.abs(acc.weights[0] - want).max() > 1e-6


def test_held_accumulating_updates_are_the_offline_lambda_return():
    rng = np.random.default_rng(8)
    X = rng.uniform(0, 1, size=(7, 3))
    alpha, lam, gamma = 0.2, 0.7, 0.9
    agent = Agent(1, StateRows(X), rule="modified", trace="accumulating", policy="greedy",
                  eta=alpha, lam=lam, gamma=gamma, hold_updates=True)  # fmt: skip
    w = np.zeros(3)
    for _ in range(5):
        path, rewards = _random_walk_episode(rng)
        _run_prediction(agent, path, rewards)
        # off-line lambda-return with the episode's fixed weights (rules.lambda_returns)
        T = len(rewards)
        v_next = np.array([X[path[t + 1]] @ w if t + 1 < T else 0.0 for t in range(T)])
        disc = np.array([gamma if t + 1 < T else 0.0 for t in range(T)])
        G = lambda_returns(np.array(rewards), disc, v_next, lam, np.empty(T))
        w = w + alpha * sum((G[t] - X[path[t]] @ w) * X[path[t]] for t in range(T))
        np.testing.assert_allclose(agent.weights[0], w, rtol=1e-12, atol=1e-14)


# --------------------------------------------------------------------------------------------
# a plain-Python twin of the control agent


class SlowAgent:
    """The module docstring of sarsalab.agents.linear, dense and in plain Python, taking
    the compiled agent's actions (so both see the same trajectory)."""

    def __init__(self, n_actions, X, rule, trace, eta, lam, gamma, epsilon, clear=False):
        self.n, self.X = n_actions, X
        self.w = np.zeros((n_actions, X.shape[1]))
        self.z = np.zeros_like(self.w)
        self.rule, self.trace, self.eta, self.lam = rule, trace, eta, lam
        self.gamma, self.eps, self.clear = gamma, epsilon, clear
        self.q_old = 0.0

    def probs(self, q):
        greedy = (q == q.max()).astype(float)
        greedy /= greedy.sum()
        return (1 - self.eps) * greedy + self.eps / self.n

    def begin(self, s, a):
        self.z[:] = 0.0
        self.s, self.a, self.p = s, a, self.probs(self.w @ self.X[s])
        self.q_old = 0.0

    def step(self, r, s2, a2, terminal):
        x, a = self.X[self.s], self.a
        q = self.w @ x
        if terminal:
            qn, pn = np.zeros(self.n), np.ones(self.n)
            a2 = 0
        else:
            qn = self.w @ self.X[s2]
            pn = self.probs(qn)
        d_new, d_old, decay = td_errors_py(
            self.rule, r, self.gamma, terminal, q[a], q.max(), float(self.p @ q), qn, pn, a2
        )
        g = np.zeros_like(self.w)
        g[a] = self.eta * x
        if self.trace == "replacing":
            active = x != 0
            if self.clear:
                self.z[:, active] = 0.0
            else:
                self.z[a, active] = 0.0
        c = 1.0 - float(self.z[a] @ x) if self.trace in ("dutch", "true-online") else 1.0
        if self.trace == "true-online":
            Z = self.z + c * g
            dq = q[a] - self.q_old
            self.w += (d_new + dq) * Z - dq * g
            self.z = decay * self.lam * Z
        else:
            self.w += d_new * c * g + d_old * self.z
            self.z = decay * self.lam * (self.z + c * g)
        self.q_old = 0.0 if terminal else qn[a2]
        self.s, self.a, self.p = s2, a2, pn


def _chain_step(rng_env, s, a, n_states):
    """A noisy chain: action 0 left, 1 right, 2 stay, slipping 20 % of the time; reward 1
    at the right end (terminal), -0.05 a step otherwise."""
    if rng_env.random() < 0.2:
        a = rng_env.integers(3)
    s2 = max(0, s - 1) if a == 0 else (s + 1 if a == 1 else s)
    if s2 == n_states - 1:
        return s2, 1.0, True
    return s2, -0.05, False


CASES = [
    ("modified", "accumulating", False), ("modified", "replacing", False),
    ("modified", "replacing", True), ("modified", "dutch", False),
    ("modified", "true-online", False), ("standard", "accumulating", False),
    ("q-lambda", "accumulating", False), ("summation", "replacing", False),
    ("summation-q-lambda", "accumulating", False), ("fixed", "dutch", False),
]  # fmt: skip


@pytest.mark.parametrize(("rule", "trace", "clear"), CASES)
def test_compiled_agent_equals_the_plain_twin(rule, trace, clear):
    n_states, n_act = 9, 3
    X = np.eye(n_states)  # one-hot: a table, binary features
    agent = Agent(n_act, StateRows(X) if trace != "replacing" else DiscreteTable(n_states),
                  rule=rule, trace=trace, eta=0.3, lam=0.8, gamma=0.95, epsilon=0.2,
                  clear_others=clear, seed=4)  # fmt: skip
    slow = SlowAgent(n_act, X, rule, trace, 0.3, 0.8, 0.95, 0.2, clear)
    rng_env = np.random.default_rng(1)
    for _ in range(30):
        s = 0
        a = agent.begin([s])
        slow.begin(s, a)
        for _t in range(200):
            s2, r, term = _chain_step(rng_env, s, a, n_states)
            a2 = agent.step(r, [s2], term, False)
            slow.step(r, s2, a2, term)
            if term:
                break
            s, a = s2, a2
        agent.end()
    np.testing.assert_allclose(agent.weights, slow.w, rtol=1e-12, atol=1e-12)
    assert np.abs(agent.weights).max() > 0.1  # it learnt something


@pytest.mark.parametrize("clear", [False, True])
def test_replacing_traces_over_long_episodes_equal_the_plain_twin(clear):
    """Episodes of 2,500 steps with lambda gamma = 0.15: old traces underflow to exactly 0
    (0.15^k leaves the doubles after about 380 steps) and the live list is compacted every
    1,024 steps, which must change no number."""
    n_states, n_act = 9, 3
    agent = Agent(n_act, DiscreteTable(n_states), rule="modified", trace="replacing",
                  eta=0.05, lam=0.3, gamma=0.5, epsilon=0.3, clear_others=clear,
                  seed=7)  # fmt: skip
    slow = SlowAgent(n_act, np.eye(n_states), "modified", "replacing", 0.05, 0.3, 0.5, 0.3, clear)
    rng_env = np.random.default_rng(2)
    underflowed = 0
    for _ in range(3):
        s = 4
        a = agent.begin([s])
        slow.begin(s, a)
        for t in range(2500):
            s2 = int(rng_env.integers(n_states))  # no terminal state: truncated at the end
            r = float(rng_env.normal())
            last = t == 2499
            a2 = agent.step(r, [s2], False, last)
            slow.step(r, s2, a2, False)
            underflowed += int(np.count_nonzero((slow.z == 0) & (np.abs(slow.w) > 0)) > 0)
            s, a = s2, a2
        agent.end()
        slow.z[:] = 0.0
    np.testing.assert_allclose(agent.weights, slow.w, rtol=1e-12, atol=1e-12)
    assert underflowed > 0


def test_lambda_zero_makes_every_trace_the_same():
    out = []
    for trace in ("accumulating", "replacing", "dutch", "true-online"):
        agent = Agent(3, DiscreteTable(9), rule="modified", trace=trace, eta=0.3, lam=0.0,
                      gamma=0.95, epsilon=0.2, seed=2) if trace == "replacing" else Agent(
            3, StateRows(np.eye(9)), rule="modified", trace=trace, eta=0.3, lam=0.0, gamma=0.95,
            epsilon=0.2, seed=2)  # fmt: skip
        rng_env = np.random.default_rng(3)
        for _ in range(20):
            s, a = 0, agent.begin([0])
            for _t in range(100):
                s, r, term = _chain_step(rng_env, s, a, 9)
                a = agent.step(r, [s], term, False)
                if term:
                    break
            agent.end()
        out.append(agent.weights.copy())
    for w in out[1:]:
        np.testing.assert_allclose(w, out[0], rtol=1e-13, atol=1e-15)


def test_replacing_equals_accumulating_without_revisits():
    # a corridor walked left to right once: no feature is active twice
    def run(trace):
        agent = Agent(1, DiscreteTable(12), rule="modified", trace=trace, policy="greedy",
                      eta=0.5, lam=0.9, gamma=0.9, initial_value=0.3)  # fmt: skip
        agent.begin([0])
        for s in range(1, 12):
            agent.step(1.0 if s == 11 else 0.1, [s], s == 11, False)
        return agent.weights.copy()

    np.testing.assert_allclose(run("replacing"), run("accumulating"), rtol=1e-14)

    # and they differ once a feature repeats (the test can tell them apart)
    def loop(trace):
        agent = Agent(1, DiscreteTable(3), rule="modified", trace=trace, policy="greedy",
                      eta=0.5, lam=0.9, gamma=0.9)  # fmt: skip
        agent.begin([0])
        for s in (1, 0, 1, 2):
            agent.step(1.0, [s], s == 2, False)
        return agent.weights.copy()

    assert np.abs(loop("replacing") - loop("accumulating")).max() > 1e-3


def test_a_dutch_step_by_hand():
    # features x0 = (1, 0.5) then x1 = (0.5, 1), then terminal; one action, eta 0.1,
    # gamma 0.9, lambda 0.5, rewards 0 then 1, weights from 0
    X = np.array([[1.0, 0.5], [0.5, 1.0]])
    agent = Agent(1, StateRows(X), rule="modified", trace="dutch", policy="greedy", eta=0.1,
                  lam=0.5, gamma=0.9)  # fmt: skip
    agent.begin([0])
    # step 1: delta = 0 + 0.9 * 0 - 0 = 0; c = 1 (z = 0); z = 0.45 * (0 + 0.1 x0)
    agent.step(0.0, [1], False, False)
    np.testing.assert_allclose(agent.traces[0], [0.045, 0.0225], rtol=1e-14)
    np.testing.assert_allclose(agent.weights[0], [0.0, 0.0], atol=0)
    # step 2: delta = 1 - 0 = 1; c = 1 - z.x1 = 1 - (0.0225 + 0.0225) = 0.955;
    # w = z + c * 0.1 * x1 = (0.045 + 0.04775, 0.0225 + 0.0955) = (0.09275, 0.118)
    agent.step(1.0, [0], True, False)
    np.testing.assert_allclose(agent.weights[0], [0.09275, 0.118], rtol=1e-13)


def test_bad_combinations_are_refused_naming_why():
    with pytest.raises(ConfigError, match="two"):
        Agent(2, DiscreteTable(3), rule="q-lambda", trace="dutch")
    with pytest.raises(ConfigError, match="'modified'"):
        Agent(2, DiscreteTable(3), rule="standard", trace="true-online")
    with pytest.raises(ConfigError, match="binary"):
        Agent(2, StateRows(np.eye(3)), trace="replacing")
    with pytest.raises(ConfigError, match="rules"):
        Agent(2, DiscreteTable(3), rule="sarsa")
    with pytest.raises(ConfigError, match="lam"):
        Agent(2, DiscreteTable(3), lam=1.5)
    with pytest.raises(ConfigError, match="hold_updates"):
        Agent(2, DiscreteTable(3), trace="true-online", hold_updates=True)
    with pytest.raises(ConfigError, match="bins"):
        GridTable((0.0,), (1.0,), (0,))


def test_fit_on_a_gymnasium_environment_and_divergence():
    gymnasium = pytest.importorskip("gymnasium")
    env = gymnasium.make("FrozenLake-v1", is_slippery=False)
    agent = Agent(4, DiscreteTable(16), rule="modified", trace="replacing", eta=0.5,
                  lam=0.9, gamma=0.95, epsilon=0.2, seed=0)  # fmt: skip
    res = fit(env, agent, episodes=300, seed=0)
    assert len(res.returns) == len(res.lengths) == 300 and res.diverged is None
    assert np.mean(res.returns[-100:]) > np.mean(res.returns[:100])
    obs, _ = env.reset(seed=1)  # the greedy policy crosses the 4 x 4 lake without slips
    for _ in range(20):
        obs, r, term, trunc, _ = env.step(int(np.argmax(agent.values([obs]))))
        if term or trunc:
            break
    assert r == 1.0
    res = fit(env, agent, steps=500)
    assert sum(res.lengths) <= 500

    class NaNReward(gymnasium.Wrapper):
        def step(self, a):
            obs, r, term, trunc, info = self.env.step(a)
            return obs, math.nan, term, trunc, info

    res = fit(NaNReward(env), agent, episodes=1)
    assert res.diverged == "a non-finite reward at step 1"


def test_rules_listed_are_all_accepted():
    for rule in RULES:
        Agent(2, DiscreteTable(3), rule=rule)


def test_tile_coding_agent_learns_mountain_car():
    """SARSA(lambda) with replacing traces over 8 hashed tilings (Sutton & Barto's set-up,
    with Gymnasium's 200-step limit): after 100 episodes most episodes end at the goal."""
    gymnasium = pytest.importorskip("gymnasium")
    from sarsalab.agents import Tiles

    env = gymnasium.make("MountainCar-v0")
    lo, hi = env.observation_space.low, env.observation_space.high
    agent = Agent(3, Tiles(8, (8, 8), lo, hi, hashed_size=4096), rule="modified",
                  trace="replacing", eta=0.5 / 8, lam=0.9, gamma=1.0, epsilon=0.0)  # fmt: skip
    res = fit(env, agent, episodes=100, seed=0)
    assert res.lengths[0] == 200  # the first episode times out
    assert sum(n < 200 for n in res.lengths[-20:]) >= 15
    # the hashed table holds every tile it met, 8 per observation
    assert agent.features.size == 4096 and np.count_nonzero(agent.weights) > 100


def test_rbf_agent_values_are_the_lattice_sums():
    from sarsalab.agents import RBF
    from sarsalab.approx.tiles import rbf_features

    feats = RBF((5, 4), (0.0, -1.0), (1.0, 1.0), sigma=0.7, normalized=True)
    agent = Agent(2, feats, rule="modified", trace="accumulating", eta=0.2, lam=0.5,
                  gamma=0.9, epsilon=0.3, seed=1)  # fmt: skip
    rng = np.random.default_rng(0)
    agent.begin(rng.uniform(size=2))
    for _ in range(50):
        agent.step(rng.normal(), rng.uniform(size=2), False, False)
    x = np.array([0.3, 0.2])
    phi = np.zeros(feats.size)
    rbf_features(feats.record(), x, True, phi)
    np.testing.assert_allclose(agent.values(x), agent.weights @ phi, rtol=1e-12)
    assert phi.sum() == pytest.approx(1.0) and np.abs(agent.weights).max() > 0


def test_a_non_finite_observation_is_a_divergence_naming_the_step():
    agent = Agent(2, GridTable((0.0, 0.0), (1.0, 1.0), (4, 4)), eta=0.1)
    agent.begin([0.5, 0.5])
    agent.step(0.0, [0.2, 0.3], False)
    with pytest.raises(FloatingPointError, match="non-finite observation at step 1"):
        agent.step(0.0, [math.nan, 0.3], False)
    with pytest.raises(ConfigError, match="observation has 3 values, expected 2"):
        agent.step(0.0, [0.1, 0.2, 0.3], False)
