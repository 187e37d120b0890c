"""The step-wise MLP agent (issue 13 §1: the thesis's coarse coding feeding the MLP, one
trace per weight, separate or multi-output, corrected as an option): its weights on a
sequence equal the plain-NumPy twin of figs. 3.3-3.4 (:mod:`sarsalab.reference.mlp`) and
the connectionist learner's compiled on-line update; the thesis's identities under greedy
action and with lambda = 0; the coarse coding by hand; a few CartPole episodes through
``fit``; bad fields refused by name."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sarsalab.agents import evaluate, fit
from sarsalab.agents.mlp import CoarseCoding, ScaledInputs
from sarsalab.agents.mlp_agent import MLPAgent
from sarsalab.reference.mlp import online_reference, ref_forward, ref_gradient
from sarsalab.rules import RULES
from sarsalab.validation import ConfigError

# CartPole's four observation values, each coarse-coded into 4 inputs, and its two actions:
# one layout (16-3-2, separate or multi) for every test, so few kernels to compile
UNITS = (4, 4, 4, 4)
RANGES = ((-2.4, 2.4), (-3.0, 3.0), (-0.21, 0.21), (-3.0, 3.0))
OBS_HI = 1.2 * np.array([hi for _, hi in RANGES])  # a little outside the ranges too
OBS_LO = -OBS_HI
N_ACT = 2


def _coarse_np(obs, units=UNITS, ranges=RANGES) -> np.ndarray:
    """A.4-A.6 written out: unit n of a value x over [lo, hi] (r = hi - lo) is
    1 / (1 + exp(w (x - lo - b_n))), w = 4N/r, b_n = (2n - 1) r / (2N)."""
    out = []
    for x, n_units, (lo, hi) in zip(obs, units, ranges, strict=True):
        r = hi - lo
        w = 4.0 * n_units / r
        for n in range(1, n_units + 1):
            b = (2 * n - 1) * r / (2 * n_units)
            out.append(1.0 / (1.0 + math.exp(w * (x - lo - b))))
    return np.array(out)


def _agent(**kw) -> MLPAgent:
    opts = {"eta": 1.0, "lam": 0.7, "gamma": 0.9, "seed": 3, "init_scale": 0.5}
    opts.update(kw)
    return MLPAgent(N_ACT, CoarseCoding(UNITS, RANGES), **opts)


def _drive(agent: MLPAgent, n: int = 60, seed: int = 7, p_term: float = 0.15) -> dict:
    """Run ``agent`` on a fixed random sequence of observations, payoffs and terminations
    (drawn from ``seed`` alone, whatever the actions); the actions are the agent's.
    Returns the observations, the sequence in reference.mlp's format (the inputs coded in
    NumPy) and the weights after each step."""
    rng = np.random.default_rng(seed)
    obs = rng.uniform(OBS_LO, OBS_HI)
    a = agent.begin(obs)
    rows, acts, rewards, terms, weights = [obs], [a], [], [], []
    kept_max = True  # every a_{t+1} is still the max of Q(x_{t+1}, .) after the update
    for t in range(n):
        r = float(rng.uniform(-0.5, 1.0))
        term = t == n - 1 or bool(rng.random() < p_term)
        obs = rng.uniform(OBS_LO, OBS_HI)
        a2 = agent.step(r, obs, term)
        rewards.append(r)
        terms.append(term)
        weights.append(agent.weights.copy())
        if not term:
            q = agent.values(obs)
            kept_max &= bool(q[a2] == q.max())
        if t == n - 1:
            break
        if term:
            assert a2 == -1
            obs = rng.uniform(OBS_LO, OBS_HI)
            a2 = agent.begin(obs)
        rows.append(obs)
        acts.append(a2)
    return {
        "obs": np.array(rows),
        "X": np.array([_coarse_np(o) for o in rows]),
        "A": np.array(acts),
        "R": np.array(rewards),
        "TERM": np.array(terms),
        "W": np.array(weights),
        "kept_max": kept_max,
    }


# --------------------------------------------------------------------------------------------
# (a) the weights of the plain-NumPy twin and of the connectionist learner


@pytest.mark.parametrize("corrected", [False, True])
@pytest.mark.parametrize("architecture", ["separate", "multi"])
@pytest.mark.parametrize("rule", list(RULES))
def test_weights_equal_the_numpy_twin(rule, architecture, corrected):
    # Boltzmann at a constant temperature (beta = 1): the twin's probabilities, which the
    # summation rules read; every action has a fair chance, so standard Q's cut happens
    temp = 0.3
    agent = _agent(rule=rule, architecture=architecture, corrected=corrected,
                   policy="boltzmann", t_max=temp, beta=1.0)  # fmt: skip
    w0 = agent.weights.copy()
    seq = _drive(agent)
    assert len(set(seq["A"].tolist())) == N_ACT and seq["TERM"].sum() >= 3
    W, _ = online_reference(
        agent.layout, rule, w0, seq["X"], seq["A"], seq["R"], seq["TERM"],
        lam=0.7, gamma=0.9, eta=1.0, temperature=temp, corrected=corrected,
    )  # fmt: skip
    assert np.abs(seq["W"] - W).max() < 1e-12
    assert np.abs(seq["W"][-1] - w0).max() > 1e-2  # it learned something


@pytest.mark.parametrize("corrected", [False, True])
@pytest.mark.parametrize("architecture", ["separate", "multi"])
@pytest.mark.parametrize("rule", ["modified", "standard", "q-lambda", "summation"])
def test_weights_equal_the_connectionist_online_update(rule, architecture, corrected):
    """The thesis's on-line update as the robot learner compiles it (online_sequence), on
    the agent's own sequence: the same kernels in the same order, so the same bits."""
    from sarsalab.learners.connectionist import MLPParams, online_sequence

    temp = 0.3
    agent = _agent(rule=rule, architecture=architecture, corrected=corrected,
                   policy="boltzmann", t_max=temp, beta=1.0)  # fmt: skip
    w0 = agent.weights.copy()
    seq = _drive(agent)
    params = MLPParams(rule=rule, eta=1.0, lam=0.7, gamma=0.9, hidden=3,
                       architecture=architecture, corrected=corrected)  # fmt: skip
    X = np.array([agent.inputs.encode(o) for o in seq["obs"]])  # the compiled coding
    W, _ = online_sequence(agent.layout, params, w0, X, seq["A"], seq["R"], seq["TERM"], temp)
    assert np.array_equal(seq["W"], W)


# --------------------------------------------------------------------------------------------
# (b) greedy action: the rules coincide


def _greedy_runs(corrected: bool, architecture: str, lam: float = 0.7, eta: float = 2.0) -> dict:
    out = {}
    for rule in RULES:
        agent = _agent(rule=rule, policy="greedy", corrected=corrected, lam=lam,
                       architecture=architecture, eta=eta)  # fmt: skip
        out[rule] = _drive(agent, n=200)
    return out


@pytest.mark.parametrize("architecture", ["separate", "multi"])
def test_greedy_action_makes_every_rule_but_one_step_the_same(architecture):
    """Section 2.2: under purely greedy action a_{t+1} is the max, so Modified Q's target
    is Watkins's, standard Q never cuts its traces and fixed Q is standard Q; the
    summation rules' expectations are the max (P one-hot) and their decay gamma; and
    Q(lambda)'s second error is its first, since Q(x_t, a_t) read when a_t was chosen is
    the max of those values.  Exactly the same numbers, so exactly the same weights."""
    runs = _greedy_runs(False, architecture)
    ref = runs["modified"]
    for rule, seq in runs.items():
        same = np.array_equal(seq["A"], ref["A"]) and np.array_equal(seq["W"], ref["W"])
        assert same == (rule != "one-step"), rule  # one-step Q has no traces (lambda > 0)


@pytest.mark.parametrize("architecture", ["separate", "multi"])
def test_greedy_action_corrected_splits_off_q_lambda(architecture):
    """Corrected, Q(x_{t+1}, .) is read again after the update, when a_{t+1} need no
    longer be its max: Q(lambda)'s second error (against that max) then differs from its
    first.  Summation Q(lambda)'s expectation keeps the one-hot probabilities a_{t+1} was
    chosen with, so it stays the selected value and the rule stays with the others.
    (Q(lambda) too on a sequence where every a_{t+1} stays the max after the update.)"""
    runs = _greedy_runs(True, architecture, eta=8.0)  # large steps: the max changes more often
    ref = runs["modified"]
    for rule, seq in runs.items():
        same = np.array_equal(seq["A"], ref["A"]) and np.array_equal(seq["W"], ref["W"])
        assert same == (rule != "one-step" and (rule != "q-lambda" or ref["kept_max"])), rule
    assert not ref["kept_max"]  # the sequence has a step that splits Q(lambda) off


# --------------------------------------------------------------------------------------------
# (c) lambda = 0: one-step SARSA and one-step Q


def _one_step_sarsa(layout, w0, seq, eta, gamma) -> np.ndarray:
    """w += eta (r + gamma Q(x', a') - Q(x, a)) grad Q(x, a), Q(x, a) and its gradient
    read when a was chosen (with the weights before the previous update)."""
    X, A, R, TERM = seq["X"], seq["A"], seq["R"], seq["TERM"]
    w = w0.copy()
    out = []
    q = grad = None
    for t in range(len(A)):
        if q is None:
            q, grad = ref_forward(layout, w, X[t])[A[t]], ref_gradient(layout, w, X[t], A[t])
        q_n = grad_n = None
        target = R[t]
        if not TERM[t]:
            q_n = ref_forward(layout, w, X[t + 1])[A[t + 1]]
            grad_n = ref_gradient(layout, w, X[t + 1], A[t + 1])
            target += gamma * q_n
        w = w + eta * (target - q) * grad
        out.append(w)
        q, grad = q_n, grad_n
    return np.array(out)


@pytest.mark.parametrize("architecture", ["separate", "multi"])
def test_lambda_0_is_one_step_sarsa(architecture):
    agent = _agent(rule="modified", lam=0.0, policy="epsilon-greedy", epsilon=0.4,
                   architecture=architecture)  # fmt: skip
    w0 = agent.weights.copy()
    seq = _drive(agent)
    W = _one_step_sarsa(agent.layout, w0, seq, eta=1.0, gamma=0.9)
    assert np.abs(seq["W"] - W).max() < 1e-12
    assert np.count_nonzero(agent.traces) == 0


def test_lambda_0_collapses_to_one_step_q_on_a_greedy_sequence():
    runs = _greedy_runs(False, "separate", lam=0.0)
    for rule in ("modified", "standard", "q-lambda", "fixed"):
        assert np.array_equal(runs[rule]["W"], runs["one-step"]["W"]), rule
        assert np.array_equal(runs[rule]["A"], runs["one-step"]["A"]), rule


def test_lambda_0_standard_and_q_lambda_are_one_step_q_whatever_the_actions():
    runs = {}
    for rule in ("one-step", "standard", "q-lambda"):
        agent = _agent(rule=rule, lam=0.0, policy="epsilon-greedy", epsilon=0.4)
        runs[rule] = _drive(agent)
    for rule in ("standard", "q-lambda"):
        assert np.array_equal(runs[rule]["W"], runs["one-step"]["W"]), rule


# --------------------------------------------------------------------------------------------
# (d) the coarse coding


def test_coarse_coding_by_hand():
    # value 0: N = 2 over [0, 4] (w = 2, b = 1, 3); value 1: N = 3 over [-1, 2] (w = 4,
    # b = 0.5, 1.5, 2.5 above -1)
    cc = CoarseCoding((2, 3), (4.0, (-1.0, 2.0)))
    assert (cc.n_obs, cc.n_inputs) == (2, 5)
    s = 1.0 / (1.0 + math.exp(4.0))
    assert cc.encode([1.0, 0.5]) == pytest.approx([0.5, 1 - s, s, 0.5, 1 - s], abs=1e-15)
    assert cc.encode([1.0, 0.5]) == pytest.approx(
        [0.5, 0.9820137900379085, 0.01798620996209156, 0.5, 0.9820137900379085], abs=1e-15
    )
    # at the bottom of both ranges every unit is (nearly) on, the first least
    assert cc.encode([0.0, -1.0]) == pytest.approx(
        [0.8807970779778823, 0.9975273768433653, 0.8807970779778823, 0.9975273768433653,
         0.9999546021312976], abs=1e-15,
    )  # fmt: skip
    by_formula = _coarse_np([1.0, 0.5], (2, 3), ((0.0, 4.0), (-1.0, 2.0)))
    assert cc.encode([1.0, 0.5]) == pytest.approx(by_formula, abs=1e-15)


def test_coarse_coding_is_the_robots_for_its_ranges_and_goal_distance():
    from sarsalab.envs.robot import encode

    raw = np.array([0.3, 2.0, 7.5, 12.0, 4.4, 18.0, 1.0])
    inputs = np.zeros(26)
    encode(raw, inputs, 0)
    cc = CoarseCoding((3,) * 5 + (5,), (8.0,) * 5 + (25.0,))
    assert np.array_equal(cc.encode(raw[:6]), inputs[:20])


def test_scaled_inputs():
    sc = ScaledInputs([-1.0, 0.0], [1.0, 4.0])
    assert sc.encode([0.0, 5.0]).tolist() == [0.5, 1.25]  # not clipped


# --------------------------------------------------------------------------------------------
# (e) a Gymnasium environment through fit


def test_fit_runs_cartpole():
    gym = pytest.importorskip("gymnasium")
    env = gym.make("CartPole-v1")
    agent = MLPAgent(2, CoarseCoding(4, RANGES), eta=0.5, lam=0.7, gamma=0.9)
    out = fit(env, agent, episodes=5, seed=0)
    assert out.diverged is None and len(out.returns) == 5
    assert sum(out.lengths) == agent.steps
    ev = evaluate(env, agent, episodes=2, seed=1)
    assert len(ev.returns) == 2
    env.close()


# --------------------------------------------------------------------------------------------
# end of episodes, divergence


def test_truncation_bootstraps_then_clears_the_traces():
    a, b = _agent(), _agent()
    obs = np.array([0.2, 0.7, 0.01, -0.5])
    nxt = np.array([-0.3, 1.1, 0.02, 0.4])
    assert a.begin(obs) == b.begin(obs)
    a2 = a.step(0.5, nxt, False, True)
    b2 = b.step(0.5, nxt, False, False)
    b.end()
    assert a2 == b2 >= 0
    assert np.array_equal(a.weights, b.weights) and not a.traces.any()


def test_non_finite_observation_diverges_naming_the_step():
    agent = _agent()
    agent.begin([0.0, 1.0, 0.0, 0.0])
    agent.step(0.0, [0.1, 1.0, 0.0, 0.0], False)
    with pytest.raises(FloatingPointError, match="non-finite observation at step 1"):
        agent.step(0.0, [math.nan, 1.0, 0.0, 0.0], False)
    with pytest.raises(FloatingPointError, match="non-finite observation"):
        agent.begin([math.inf, 1.0, 0.0, 0.0])


def test_non_finite_reward_diverges():
    agent = _agent()
    agent.begin([0.0, 1.0, 0.0, 0.0])
    w = agent.weights.copy()
    with pytest.raises(FloatingPointError, match="TD error"):
        agent.step(math.nan, [0.1, 1.0, 0.0, 0.0], False)
    assert np.array_equal(agent.weights, w)


# --------------------------------------------------------------------------------------------
# (f) bad fields


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("rule", "watkins"),
        ("policy", "softmax"),
        ("architecture", "shared"),
        ("eta", 0.0),
        ("lam", 1.5),
        ("gamma", -0.1),
        ("hidden", 0),
        ("corrected", "yes"),
        ("epsilon", 2.0),
        ("t_max", 0.0),
        ("t_min", -1.0),
        ("beta", 1.1),
        ("init_scale", -0.1),
        ("seed", -1),
    ],
)
def test_bad_fields_are_refused_by_name(field, value):
    with pytest.raises(ConfigError, match=field):
        _agent(**{field: value})


def test_bad_construction_is_refused_by_name():
    cc = CoarseCoding(UNITS, RANGES)
    with pytest.raises(ConfigError, match="n_actions"):
        MLPAgent(0, cc)
    with pytest.raises(ConfigError, match="n_actions"):
        MLPAgent(100, cc)
    with pytest.raises(ConfigError, match="inputs"):
        MLPAgent(2, object())
    with pytest.raises(ConfigError, match="n_units"):
        CoarseCoding(0, RANGES)
    with pytest.raises(ConfigError, match="n_units"):
        CoarseCoding((2, 3, 4), RANGES[:2])
    with pytest.raises(ConfigError, match="ranges"):
        CoarseCoding(3, 5.0)
    with pytest.raises(ConfigError, match="ranges"):
        CoarseCoding(3, [(1.0, 1.0)])
    with pytest.raises(ConfigError, match="ranges"):
        CoarseCoding(3, [(0.0, 1.0, 2.0)])
    with pytest.raises(ConfigError, match="high > low"):
        ScaledInputs([0.0], [math.inf])
    with pytest.raises(ConfigError, match="observation has 3 values"):
        _agent().begin([0.0, 1.0, 2.0])
    with pytest.raises(ConfigError, match="observation has 3 values"):
        CoarseCoding(UNITS, RANGES).encode([0.0, 1.0, 2.0])


# --------------------------------------------------------------------------------------------
# end to end: the values approach exact ones on a small chain


class _Chain:
    """States 0..4 (one-hot observations), the start uniform; action 1 moves right, 0 left
    (0 stays at 0); right from state 4 ends the episode paying ``GOAL``, every other step
    pays 0; episodes are truncated after 200 steps."""

    N, GOAL, GAMMA = 5, 0.8, 0.9

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def _obs(self) -> np.ndarray:
        return np.eye(self.N)[self.s]

    def reset(self, seed=None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.s, self.t = int(self.rng.integers(self.N)), 0
        return self._obs(), {}

    def step(self, a):
        self.t += 1
        if a == 1 and self.s == self.N - 1:
            return self._obs(), self.GOAL, True, False, {}
        self.s = min(self.s + 1, self.N - 1) if a == 1 else max(self.s - 1, 0)
        return self._obs(), 0.0, False, self.t >= 200, {}

    @classmethod
    def exact_q(cls, eps: float) -> np.ndarray:
        """The fixed point of SARSA under epsilon-greedy action: Q of the epsilon-greedy
        policy of Q itself (epsilon = 1: the uniform policy's Q), by value iteration."""
        n, g = cls.N, cls.GAMMA
        q = np.zeros((n, 2))
        for _ in range(2000):
            v = (1 - eps) * q.max(1) + eps * q.mean(1)
            q = np.array([[g * v[max(s - 1, 0)], cls.GOAL if s == n - 1 else g * v[s + 1]]
                          for s in range(n)])  # fmt: skip
        return q


@pytest.mark.parametrize(
    ("eps", "eta", "steps", "tol"),
    [(0.1, 0.5, 100_000, 0.03), (1.0, 0.02, 600_000, 0.04)],  # seeds 1, 2 gave 0.010-0.012
)
def test_sarsa_values_approach_the_exact_ones_on_a_chain(eps, eta, steps, tol):
    """Modified Q (SARSA(lambda)) through fit: the learned Q(s, a) of every state and action
    within ``tol`` of the exact Q of the policy it follows (the gym-classic check that the
    MLP's failure on CartPole is not a bug; an error in the update, the traces or the
    bootstrap would leave it far off)."""
    n = _Chain.N
    inputs = ScaledInputs(np.zeros(n), np.ones(n))
    agent = MLPAgent(2, inputs, policy="epsilon-greedy", epsilon=eps, eta=eta, lam=0.7,
                     gamma=_Chain.GAMMA, hidden=8, seed=1)  # fmt: skip
    out = fit(_Chain(1), agent, steps=steps, seed=1)
    assert out.diverged is None
    q = np.array([agent.values(np.eye(n)[s]) for s in range(n)])
    assert np.abs(q - _Chain.exact_q(eps)).max() < tol
