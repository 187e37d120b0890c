"""Tests for sarsalab.learners.actor_critic (thesis chapter 5) and approx.gaussian.

* the log-likelihood gradients (eqs. 5.4-5.5) against finite differences of ln p; the
  boosted rates, on the coefficients and on a whole update;
* the compiled on-line update against the plain-NumPy reference.actor_critic (1e-12) for every
  learner and both bounds; Q-AHC's trace bookkeeping worked by hand on two steps; the
  critic's TD(lambda) against chapter 3's reference;
* a one-state continuous bandit: the Gaussian actor moves its mean to the optimum and
  shrinks sigma; the network counts of section 5.3; bad options refused naming the field;
  reproducibility; a short steering run learns; the vector task runs; evaluation;
* each vector learner learns the vector task (a few thousand trials);
* the catcher task with a chapter-5 controller;
* the restart remedy against the reference on a sequence with restarts, and an element
  never selected that is restarted and then selected.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sarsalab.approx.gaussian import bounded, ll_gradient, log_likelihood
from sarsalab.approx.mlp import Layout, action_values, output_gradient
from sarsalab.envs.robot import W_D, W_GOAL_R, RobotWorld
from sarsalab.learners.ac_sequences import bandit_run, sequence_updates
from sarsalab.learners.actor_critic import (
    LEARNERS,
    ACParams,
    evaluate_ac,
    initial_weights,
    selection_blocks,
    train_ac,
    trajectories_ac,
)
from sarsalab.reference.actor_critic import ac_reference
from sarsalab.reference.mlp import online_reference
from sarsalab.validation import ConfigError

STEERING = RobotWorld(task="steering")
#: the steering world at A.2's crash radius of 1, the world test_restart's scenario (an
#: element never selected before its restart) was placed in
STEERING_R1 = RobotWorld(task="steering", crash_radius=1.0)
VECTOR = RobotWorld(task="vector")


def _sequence(params, seed, lengths=(6, 1, 9)):
    arch = params.architecture()
    rng = np.random.default_rng(seed)
    n = sum(lengths)
    X = rng.uniform(0, 1, (n, 26))
    O = np.stack([rng.integers(0, k, n) for k in arch.sys_n], 1)
    NZ = rng.normal(0, 1.5, (n, arch.n_comp))  # wide: some samples leave the range
    TERM = np.zeros(n, dtype=bool)
    TERM[np.cumsum(lengths) - 1] = True
    R = np.where(TERM, rng.uniform(0, 1, n), 0.0)
    return X, O, NZ, R, TERM


# --------------------------------------------------------------------------------------------
# Gaussian units


@pytest.mark.parametrize("z, mu, sigma", [(0.3, 0.5, 0.2), (0.9, 0.1, 0.05), (0.5, 0.5, 0.3)])
def test_ll_gradients_match_finite_differences(z, mu, sigma):
    h = 1e-6
    d_mu = (log_likelihood(z, mu + h, sigma) - log_likelihood(z, mu - h, sigma)) / (2 * h)
    d_sig = (log_likelihood(z, mu, sigma + h) - log_likelihood(z, mu, sigma - h)) / (2 * h)
    c_mu, c_sig = ll_gradient(z, mu, sigma, boosted=False)
    assert c_mu == pytest.approx(d_mu, rel=1e-6, abs=1e-6)
    assert c_sig == pytest.approx(d_sig, rel=1e-6, abs=1e-6)
    b_mu, b_sig = ll_gradient(z, mu, sigma, boosted=True)
    assert b_mu == pytest.approx(c_mu * sigma**2, rel=1e-12, abs=1e-15)
    assert b_sig == pytest.approx(c_sig * sigma**3, rel=1e-12, abs=1e-15)


def test_bounds_keep_the_range():
    for z in (-3.0, -0.01, 0.0, 0.3, 1.0, 7.0):
        for mode in ("clip", "squash"):
            u = bounded(z, 0.25, 0.5, mode)
            assert 0.25 <= u <= 0.5
    assert bounded(-1.0, 0.0, 1.0, "clip") == 0.0
    assert bounded(0.4, 0.0, 1.0, "clip") == 0.4
    assert bounded(0.5, 0.0, 1.0, "squash") == pytest.approx(0.5)
    assert bounded(0.0, 0.0, 1.0, "squash") == pytest.approx(1 / (1 + math.exp(4)))


def test_boosted_update_is_unboosted_times_sigma_powers():
    """One terminal step of AHC: the critic's change is the same, the mean network's is
    sigma^2 times and the sigma network's sigma^3 times the unboosted one."""
    base = ACParams(learner="ahc", eta=0.5)
    lay = base.layout()
    w0 = initial_weights(base, 3)
    rng = np.random.default_rng(1)
    X = rng.uniform(0, 1, (1, 26))
    args = (X, np.zeros((1, 1)), np.array([[0.7]]), np.array([0.9]), np.array([True]))
    wb = sequence_updates(base, w0, *args)[0][0] - w0
    wu = sequence_updates(ACParams(learner="ahc", eta=0.5, boosted=False), w0, *args)[0][0] - w0
    f_sig = action_values(lay, w0, X[0])[2]
    sigma = base.sigma_min + (base.sigma_max - base.sigma_min) * f_sig
    nb = lay.n_weights // 3
    np.testing.assert_allclose(wb[:nb], wu[:nb], rtol=1e-12)
    np.testing.assert_allclose(wb[nb : 2 * nb], sigma**2 * wu[nb : 2 * nb], rtol=1e-10)
    np.testing.assert_allclose(wb[2 * nb :], sigma**3 * wu[2 * nb :], rtol=1e-10)
    assert np.abs(wb[nb:]).max() > 0


# --------------------------------------------------------------------------------------------
# the update against the reference


@pytest.mark.parametrize("learner", LEARNERS)
@pytest.mark.parametrize("bound", ["clip", "squash"])
def test_update_matches_reference(learner, bound):
    params = ACParams(learner=learner, eta=0.7, lam=0.6, gamma=0.9, bound=bound)
    arch, lay = params.architecture(), params.layout()
    w0 = np.random.default_rng(5).uniform(-0.5, 0.5, lay.n_weights)
    seq = _sequence(params, 11)
    W, D, U = sequence_updates(params, w0, *seq)
    Wr, Dr, Ur = ac_reference(params, arch, lay, w0, *seq)
    np.testing.assert_allclose(W, Wr, rtol=0, atol=1e-12)
    np.testing.assert_allclose(D, Dr, rtol=0, atol=1e-12)
    np.testing.assert_allclose(U, Ur, rtol=0, atol=1e-12)
    assert np.abs(W[-1] - w0).max() > 1e-3


@pytest.mark.parametrize("option", ["spread", "partition"])
def test_remedy_options_match_reference(option):
    params = ACParams(learner="grouped-q-ahc", eta=0.7, lam=0.6, **{option: True})
    w0 = initial_weights(params, 2)
    seq = _sequence(params, 3)
    W, _, U = sequence_updates(params, w0, *seq)
    Wr, _, Ur = ac_reference(params, params.architecture(), params.layout(), w0, *seq)
    np.testing.assert_allclose(W, Wr, rtol=0, atol=1e-12)
    np.testing.assert_allclose(U, Ur, rtol=0, atol=1e-12)
    arch = params.architecture()
    if option == "partition":  # element i of 3 acts only within its third of the range
        for t, o in enumerate(seq[1][:, 0]):
            assert arch.el_lo[o] <= U[t, 0] <= arch.el_hi[o]
    else:  # the mean networks start at 1/6, 1/2, 5/6 of the range
        means = action_values(params.layout(), w0, seq[0][0])[arch.el_mu]
        np.testing.assert_allclose(means[:3], [1 / 6, 1 / 2, 5 / 6], atol=0.05)


@pytest.mark.parametrize("learner", ["q-ahc", "combined-q-ahc", "separate-q-ahc"])
def test_restart_matches_reference(learner):
    """The restart remedy over a sequence of five trials with N = 3 steps: elements are
    restarted at trial starts (fresh networks from the RESTART stream, the bonus), the
    bonus moves the greedy option and so the idle counts; compiled = reference."""
    params = ACParams(learner=learner, eta=0.7, lam=0.6, restart=True, restart_after=3,
                      bonus=0.3, bonus_decay=0.8)  # fmt: skip
    w0 = initial_weights(params, 2)
    seq = _sequence(params, 3, lengths=(6, 1, 9, 5, 4))
    info, info_r = {}, {}
    W, D, U = sequence_updates(params, w0, *seq, restart_seed=4, info=info)
    Wr, Dr, Ur = ac_reference(params, params.architecture(), params.layout(), w0, *seq,
                              restart_seed=4, info=info_r)  # fmt: skip
    np.testing.assert_allclose(W, Wr, rtol=0, atol=1e-12)
    np.testing.assert_allclose(D, Dr, rtol=0, atol=1e-12)
    np.testing.assert_allclose(U, Ur, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(info["restarts"], info_r["restarts"])
    np.testing.assert_allclose(info["bonus"], info_r["bonus"], rtol=0, atol=1e-15)
    assert info["restarts"][1:].sum() >= 2  # restarts happen after the first trial
    assert info["restarts"][0].sum() == 0 and info["bonus"].max() > 0
    # without restart the same sequence gives other weights
    plain = sequence_updates(ACParams(learner=learner, eta=0.7, lam=0.6), w0, *seq)[0]
    assert np.abs(plain[-1] - W[-1]).max() > 1e-3


def test_restart_revives_an_unselected_element():
    """Q-AHC on the steering task with element 2's Q network starting at about 0 (output
    bias -10): it is never selected until, idle for 300 steps, it is restarted with a
    bonus of 1 (above any Q), and is then selected in the trials that follow.  A run
    whose elements are never restarted is the plain run exactly."""
    params = ACParams(learner="q-ahc", restart=True, restart_after=300, bonus=1.0,
                      bonus_decay=0.99)  # fmt: skip
    nb = params.layout().n_weights // 9
    w = initial_weights(params, 3)
    w[2 * nb + nb - 1] = -10.0
    r = train_ac(STEERING_R1, params, n_trials=300, seed=3, weights=w)
    first = int(np.flatnonzero(r.restarts[:, 2])[0])
    assert first > 0
    assert r.selected[:first, 2].sum() == 0
    assert r.selected[first : first + 3, 2].min() > 0
    assert r.restarts.shape == (300, 3) and r.restarts[:, :2].sum() > 0
    base = train_ac(STEERING, ACParams(learner="q-ahc"), n_trials=200, seed=3)
    never = ACParams(learner="q-ahc", restart=True, restart_after=10**9)
    same = train_ac(STEERING, never, n_trials=200, seed=3)
    np.testing.assert_array_equal(same.payoff, base.payoff)
    np.testing.assert_array_equal(same.weights, base.weights)
    assert not same.restarts.any()


def test_q_ahc_trace_bookkeeping_by_hand():
    """Two steps of Q-AHC (3 elements): option 0 then option 1.  Step 0 changes only the
    networks of option 0 (Q_0, mu_0, sigma_0); at step 1 they move by eps_1 gamma lambda
    g_0 (their decayed traces), option 1's by eps_1 g_1, option 2's not at all."""
    params = ACParams(learner="q-ahc", eta=0.8, lam=0.5, gamma=0.9)
    lay = params.layout()
    nb = lay.n_weights // 9
    w0 = np.random.default_rng(0).uniform(-0.5, 0.5, lay.n_weights)
    rng = np.random.default_rng(4)
    X = rng.uniform(0, 1, (2, 26))
    O = np.array([[0], [1]])
    NZ = np.array([[0.4], [-0.8]])
    R = np.array([0.0, 0.6])
    TERM = np.array([False, True])
    W, D, _ = sequence_updates(params, w0, X, O, NZ, R, TERM)
    q0 = action_values(lay, w0, X[0])
    q1 = action_values(lay, w0, X[1])
    eps0 = 0.0 + 0.9 * q1[1] - q0[0]  # eq. 5.6 with the next selected option's value
    assert D[0, 0] == pytest.approx(eps0, abs=1e-14)
    assert D[1, 0] == pytest.approx(0.6 - q1[1], abs=1e-14)  # terminal: no bootstrap
    g_q0 = 0.8 * output_gradient(lay, w0, X[0], 0)
    blocks = {j: slice(j * nb, (j + 1) * nb) for j in range(9)}
    # nets: Q0 Q1 Q2 mu0 sig0 mu1 sig1 mu2 sig2
    step0 = W[0] - w0
    for j in (1, 2, 5, 6, 7, 8):
        assert not step0[blocks[j]].any()
    np.testing.assert_allclose(step0[blocks[0]], eps0 * g_q0[blocks[0]], atol=1e-15)
    step1 = W[1] - W[0]
    np.testing.assert_allclose(step1[blocks[0]], D[1, 0] * 0.45 * g_q0[blocks[0]], atol=1e-15)
    g_q1 = 0.8 * output_gradient(lay, w0, X[1], 1)
    np.testing.assert_allclose(step1[blocks[1]], D[1, 0] * g_q1[blocks[1]], atol=1e-15)
    for j in (2, 7, 8):
        assert not step1[blocks[j]].any()
    # the actor of option 0: its step-1 change is its decayed step-0 change rescaled
    np.testing.assert_allclose(
        step1[blocks[3]], step0[blocks[3]] * 0.45 * D[1, 0] / eps0, rtol=1e-10
    )


def test_critic_is_td_lambda():
    """AHC's critic block follows chapter 3's on-line TD(lambda) of one network (Modified Q
    with a single action is TD(lambda) on V)."""
    params = ACParams(learner="ahc", eta=0.6, lam=0.7, gamma=0.95)
    lay = params.layout()
    w0 = np.random.default_rng(8).uniform(-0.5, 0.5, lay.n_weights)
    X, O, NZ, R, TERM = _sequence(params, 9)
    W, D, _ = sequence_updates(params, w0, X, O, NZ, R, TERM)
    nb = lay.n_weights // 3
    one = Layout(26, 3, 1)
    Wv, Dv = online_reference(one, "modified", w0[:nb], X, np.zeros(len(X), dtype=np.int64), R,
                              TERM, lam=0.7, gamma=0.95, eta=0.6, temperature=0.0)  # fmt: skip
    np.testing.assert_allclose(W[:, :nb], Wv, atol=1e-12)
    np.testing.assert_allclose(D[:, 0], Dv, atol=1e-12)


# --------------------------------------------------------------------------------------------
# learning


def test_bandit_moves_mean_to_optimum_and_shrinks_sigma():
    params = ACParams(learner="ahc", eta=2.0, lam=0.0)
    res = bandit_run(params, a_star=0.8, width=0.15, n_trials=4000, seed=1)
    mu, sig = res["mu"][:, 0], res["sigma"][:, 0]
    assert abs(mu[0] - 0.5) < 0.05
    assert abs(mu[-200:].mean() - 0.8) < 0.05
    assert sig[-200:].mean() < 0.5 * sig[0]
    assert res["payoff"][-500:].mean() > res["payoff"][:500].mean() + 0.1


def test_network_counts():
    counts = {learner: ACParams(learner=learner).architecture().n_nets for learner in LEARNERS}
    assert counts == {
        "ahc": 3, "srv": 2, "q-ahc": 9, "vector-ahc": 5, "separate-q-ahc": 18,
        "combined-q-ahc": 16, "grouped-q-ahc": 15,
    }  # fmt: skip
    arch = ACParams(learner="combined-q-ahc").architecture()
    assert arch.n_opt == 6 and sorted(map(tuple, arch.opt_elem.tolist())) == [
        (a, 3 + s) for a in range(3) for s in range(2)
    ]


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"learner": "sarsa"}, "learner"),
        ({"eta": 0.0}, "eta"),
        ({"lam": 1.5}, "lam"),
        ({"sigma_min": 0.0}, "sigma_min"),
        ({"sigma_max": 0.01}, "sigma_max"),
        ({"bound": "wrap"}, "bound"),
        ({"elements": 0}, "elements"),
        ({"boosted": "yes"}, "boosted"),
        ({"learner": "ahc", "spread": True}, "spread"),
        ({"learner": "vector-ahc", "restart": True}, "restart"),
        ({"restart_after": 0}, "restart_after"),
        ({"bonus": -0.1}, "bonus"),
        ({"bonus_decay": 1.5}, "bonus_decay"),
        ({"t_trials": -1}, "t_trials"),
    ],
)
def test_bad_params_refused(kw, field):
    with pytest.raises(ConfigError, match=field):
        ACParams(**kw)


def test_task_mismatch_refused():
    with pytest.raises(ConfigError, match="task"):
        train_ac(VECTOR, ACParams(learner="q-ahc"), n_trials=1, seed=0)
    with pytest.raises(ConfigError, match="task"):
        train_ac(RobotWorld(), ACParams(learner="ahc"), n_trials=1, seed=0)


@pytest.fixture(scope="module")
def steering_run():
    return train_ac(STEERING, ACParams(learner="q-ahc"), n_trials=5000, seed=2)


def test_short_steering_run_learns(steering_run):
    r = steering_run
    assert r.status == "ok" and r.trials_done == 5000
    assert r.payoff[-1000:].mean() > r.payoff[:1000].mean() + 0.3
    assert r.selected.shape == (5000, 3)
    np.testing.assert_array_equal(r.selected.sum(1), r.steps)
    assert np.all(np.abs(r.start_actions) <= math.radians(15) + 1e-12)
    assert r.mean_actions.shape == (3,)
    blocks = selection_blocks(r.selected, 1000)
    np.testing.assert_allclose(blocks.sum(1), 1.0)
    assert r.updates[-1] == r.steps.sum()


def test_reproducible_and_same_rooms(steering_run):
    a = train_ac(STEERING, ACParams(learner="q-ahc"), n_trials=300, seed=2)
    np.testing.assert_array_equal(a.payoff, steering_run.payoff[:300])
    np.testing.assert_array_equal(a.rooms, steering_run.rooms[:300])
    b = train_ac(STEERING, ACParams(learner="q-ahc", eta=1.5), n_trials=300, seed=2)
    np.testing.assert_array_equal(a.rooms, b.rooms)
    assert not np.array_equal(a.payoff, b.payoff)


def test_vector_task_runs():
    r = train_ac(VECTOR, ACParams(learner="separate-q-ahc"), n_trials=200, seed=0)
    assert r.status == "ok" and r.selected.shape == (200, 6)
    # every step selects one option of each of the two systems
    np.testing.assert_array_equal(r.selected[:, :3].sum(1), r.steps)
    np.testing.assert_array_equal(r.selected[:, 3:].sum(1), r.steps)
    assert np.all((r.start_actions[:, 3:] >= 0) & (r.start_actions[:, 3:] <= 0.9))


@pytest.mark.parametrize(
    "learner, n_trials",
    [("vector-ahc", 5000), ("separate-q-ahc", 5000), ("grouped-q-ahc", 5000),
     ("combined-q-ahc", 8000)],
)  # fmt: skip
def test_vector_learners_learn(learner, n_trials):
    """Each vector learner learns the vector task at the default cell (eta 2, lambda
    0.25).  Seeds 0-4 over 10,000 trials: first-1,000 payoff 0.18-0.22, last-1,000
    0.94-0.98 for all four; at these lengths the last 1,000 trials were at least 0.77
    (combined, the slowest starter: 0.85 by trial 8,000) on every seed."""
    r = train_ac(VECTOR, ACParams(learner=learner), n_trials=n_trials, seed=0)
    assert r.status == "ok"
    assert r.payoff[-1000:].mean() > r.payoff[:1000].mean() + 0.4


def test_evaluate_and_trajectories(steering_run):
    params = ACParams(learner="q-ahc")
    ev = evaluate_ac(STEERING, steering_run.weights, params, n_rooms=50, seed=1)
    assert ev["goal"] + ev["crash"] + ev["timeout"] == 50
    again = evaluate_ac(STEERING, steering_run.weights, params, n_rooms=50, seed=1)
    np.testing.assert_array_equal(ev["payoffs"], again["payoffs"])
    tr = trajectories_ac(STEERING, steering_run.weights, params, starts=2, seed=1)
    assert len(tr["paths"]) == 2 and tr["paths"][0].shape[1] == 3
    assert len(tr["paths"][0]) == tr["steps"][0] + 1


@pytest.mark.parametrize("speed", [0.5, 1.0])
def test_catcher_evaluation(steering_run, speed):
    """The catcher task (section 4.4.4) with a chapter-5 controller: the target moves S d
    a step (or crashes and stays), gets new goals on arrival, and a catch ends the trial
    with the catcher within the goal radius of the target."""
    params = ACParams(learner="q-ahc")
    kw = {"max_steps": 500, "seed": 1, "target_speed": speed}
    ev = evaluate_ac(STEERING, steering_run.weights, params, n_rooms=40, **kw)
    assert ev["caught"] == ev["goal"] and ev["goal"] + ev["crash"] + ev["timeout"] == 40
    assert ev["goal"] > 0
    np.testing.assert_array_equal(
        ev["payoffs"],
        evaluate_ac(STEERING, steering_run.weights, params, n_rooms=40, **kw)["payoffs"],
    )
    plain = evaluate_ac(STEERING, steering_run.weights, params, n_rooms=40, max_steps=500)
    assert "caught" not in plain and not np.array_equal(plain["lengths"], ev["lengths"])
    tr = trajectories_ac(STEERING, steering_run.weights, params, starts=8, **kw)
    assert max(len(g) for g in tr["target_goals"]) > 1  # a target reached a goal
    wp = STEERING.params_array()
    d, gr = wp[W_D], wp[W_GOAL_R]
    for path, target, goals, out in zip(
        tr["paths"], tr["targets"], tr["target_goals"], tr["outcomes"], strict=True
    ):
        assert target.shape == path.shape
        step = np.hypot(*np.diff(target[:, :2], axis=0).T)
        assert step.max() <= speed * d + 1e-9
        np.testing.assert_allclose(goals[0], tr["goal"])
        if out == "goal":
            assert np.hypot(*(path[-1, :2] - target[-1, :2])) <= gr + 1e-9
    # the vector task: the target's speed is S times the controller's speed component
    vp = ACParams(learner="grouped-q-ahc")
    tv = trajectories_ac(VECTOR, initial_weights(vp, 0), vp, **(kw | {"max_steps": 50}))
    step = np.hypot(*np.diff(tv["targets"][0][:, :2], axis=0).T)
    assert 0 < step.max() <= speed * d + 1e-9
