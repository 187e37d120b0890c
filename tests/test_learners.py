"""Tests for sarsalab.learners.tabular against the plain-Python reference and exact values.

* (a) the compiled ``train`` equals ``reference.py_train`` exactly (same trial lengths,
  same Q) for every rule, lambda 0.5 and 0.75, corrected or not;
* (b) the buffer with threshold 0 equals a full per-pair trace table (eq. 2.10 literally);
* (c) all lambda rules coincide when every action is greedy, (d) lambda = 0 collapses the
  families (section 2.3.2);
* (e) under a fixed uniform policy Modified and Summation Q converge to Q^pi, (f) RTDP to
  V* on the states it visits;
* (g) reproducibility, (h) divergence reported as a status, (i) bad input rejected.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import SHORT_TEXT, TINY_TEXT
from sarsalab.learners.tabular import evaluate_greedy, train
from sarsalab.reference.racetrack import RULE_NAMES, py_modified_q_steps, py_train
from sarsalab.solvers import policy_evaluation, value_iteration
from sarsalab.validation import ConfigError

N_TRIALS = 30
LAMBDA_RULES = (
    "standard",
    "fixed",
    "modified",
    "summation",
    "fixed-summation",
    "q-lambda",
    "summation-q-lambda",
)


@pytest.mark.parametrize("corrected", [False, True])
@pytest.mark.parametrize("lam", [0.5, 0.75])
@pytest.mark.parametrize("rule", RULE_NAMES)
def test_compiled_equals_reference(tiny, rule, lam, corrected):
    """(a) ``train`` and ``py_train`` (own dynamics, own rules, own buffer, own Boltzmann,
    same streams) give identical trial lengths, visit counts and Q tables (to 1e-12) over 30
    trials on the tiny track, with the thesis's parameters (T from 75, tau = 300, buffer
    threshold 0.1).  Any difference in the order of stream draws, the temperature schedule,
    the learning rate, a rule, the trace buffer or the (un)corrected values shows up as a
    different action somewhere and a different table."""
    kw = dict(lam=lam, corrected=corrected)
    fast = train(tiny, rule, n_trials=N_TRIALS, seed=3, **kw)
    slow = py_train(tiny, rule, N_TRIALS, 3, text=TINY_TEXT, **kw)
    assert fast.status == slow.status == "ok"
    assert fast.steps.tolist() == slow.steps
    np.testing.assert_array_equal(fast.visits, slow.visits)
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-12)
    assert sum(slow.steps) > 10 * N_TRIALS  # the runs are long enough to exercise the traces


@pytest.mark.parametrize("policy", ["greedy", "uniform"])
def test_compiled_equals_reference_other_policies(tiny, policy):
    """(a) The same equality under the greedy (ties drawn with randint(k)) and uniform
    (randint(9)) selectors, from a tied initial table (q_init = 0)."""
    fast = train(tiny, "modified", n_trials=N_TRIALS, seed=8, policy=policy, max_steps=5000)
    slow = py_train(tiny, "modified", N_TRIALS, 8, 0.75, policy=policy, max_steps=5000)
    assert fast.steps.tolist() == slow.steps and fast.truncated == slow.truncated
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-12)


@pytest.mark.parametrize("lam", [0.5, 0.75])
@pytest.mark.parametrize("rule", ["modified", "summation", "standard", "q-lambda"])
def test_buffer_threshold_zero_equals_full_traces(tiny, rule, lam):
    """(b) With threshold 0 the eligibility buffer (repeated visits as separate entries,
    decay products) is exactly a full trace table: ``py_train(traces="full")`` keeps one
    eligibility per pair, decays all of them every step by gamma_t lambda and adds eta_t at
    the visited pair (eq. 2.10; fig. 3.4 for Q(lambda)).  Same trial lengths, Q within 1e-9.
    """
    fast = train(tiny, rule, n_trials=N_TRIALS, seed=4, lam=lam, threshold=0.0)
    full = py_train(tiny, rule, N_TRIALS, 4, lam, threshold=0.0, traces="full")
    assert fast.steps.tolist() == full.steps
    np.testing.assert_allclose(fast.q, full.q, rtol=0, atol=1e-9)


def test_positive_threshold_differs_from_full_traces(tiny):
    """The previous test can fail: with the thesis's threshold 0.1 the buffer drops old
    entries and the table is not the full-trace one."""
    fast = train(tiny, "modified", n_trials=N_TRIALS, seed=4, lam=0.75, threshold=0.1)
    full = py_train(tiny, "modified", N_TRIALS, 4, 0.75, threshold=0.0, traces="full")
    assert np.abs(fast.q - full.q).max() > 1e-3


def test_all_lambda_rules_agree_when_every_action_is_greedy(tiny):
    """(c) With the greedy policy and a random initial table (distinct values, no ties) every
    action is greedy, the behaviour distribution is one-hot, and the lambda rules' errors and
    decays coincide (max = selected = expected value; no cut; P(a|x) = 1), so all seven
    rules give bit-identical trial lengths and tables."""
    rng = np.random.default_rng(0)
    q0 = -rng.uniform(0.0, 5.0, size=(tiny.n_states, 9))
    results = {
        rule: train(
            tiny,
            rule,
            n_trials=N_TRIALS,
            seed=1,
            lam=0.75,
            policy="greedy",
            q_init=q0,
            max_steps=10_000,
        )
        for rule in LAMBDA_RULES
    }
    base = results["modified"]
    assert base.status == "ok" and base.truncated == 0
    assert not np.array_equal(base.q, q0)
    for rule, res in results.items():
        assert res.steps.tolist() == base.steps.tolist(), rule
        assert np.array_equal(res.q, base.q), rule
    # ... whereas exploration separates them
    a = train(tiny, "standard", n_trials=N_TRIALS, seed=1, lam=0.75, q_init=q0)
    b = train(tiny, "modified", n_trials=N_TRIALS, seed=1, lam=0.75, q_init=q0)
    assert not np.array_equal(a.q, b.q)


def test_lambda_zero_collapses_the_families(tiny):
    """(d) Section 2.3.2: with lambda = 0 Q(lambda) and Fixed Q become one-step Q (= standard
    with lambda 0), and Summation Q(lambda) and Fixed Summation become Summation Q: exactly
    equal tables and trial lengths."""

    def run(rule):
        return train(tiny, rule, n_trials=N_TRIALS, seed=6, lam=0.0)

    one = run("one-step")
    for rule in ("standard", "fixed", "q-lambda"):
        res = run(rule)
        assert res.steps.tolist() == one.steps.tolist(), rule
        assert np.array_equal(res.q, one.q), rule
    summ = run("summation")
    for rule in ("fixed-summation", "summation-q-lambda"):
        res = run(rule)
        assert res.steps.tolist() == summ.steps.tolist(), rule
        assert np.array_equal(res.q, summ.q), rule
    assert not np.array_equal(one.q, summ.q)
    assert not np.array_equal(one.q, run("modified").q)


def _return_sd(tr, sol):
    """Standard deviation of the return of each pair under the uniform policy, from the
    model: N = steps to the finish, E[N^2 | x, a] = sum P (1 + 2 E[N'] + E[N'^2])."""
    m1 = -sol.v
    m2 = np.zeros(tr.n_states)
    model = [[tr.outcomes(s, a) for a in range(9)] for s in range(tr.n_states)]
    for _ in range(100_000):
        q2 = np.array(
            [
                [
                    sum(
                        p * (1.0 if n is None else 1.0 + 2 * m1[n] + m2[n])
                        for p, n, _ in model[s][a]
                    )
                    for a in range(9)
                ]
                for s in range(tr.n_states)
            ]
        )
        new = q2.mean(axis=1)
        if np.abs(new - m2).max() < 1e-12:
            break
        m2 = new
    return np.sqrt(np.maximum(q2 - sol.q**2, 0.0))


@pytest.mark.parametrize(
    ("rule", "lam"), [("modified", 0.5), ("modified", 0.0), ("summation", 0.5)]
)
def test_uniform_policy_converges_to_q_pi(short, rule, lam):
    """(e) Under the fixed uniform policy, Modified and Summation Q estimate Q^pi (eq. 2.26)
    and, with the visit-count rate alpha_n = alpha0 tau / (tau + n) (Robbins-Monro),
    converge to it: after 50,000 trials on the 3x3 track every pair visited >= 1,000 times
    is within 4 standard errors of ``policy_evaluation``'s Q^pi.

    The standard error: for n >> tau the rate is a/n with a = alpha0 tau = 10, and a
    stochastic-approximation average with step a/n has asymptotic variance
    a^2 sigma^2 / ((2a - 1) n) (= 5.3 sigma^2 / n), sigma the sd of the return of the pair
    (computed from the model).  tau = 20 rather than 10: on this track (1 - rho ~ 0.1)
    a = 5 makes the bias decay only like n^(-a (1 - rho)) ~ n^-0.5, as slowly as the noise.
    A rule that learnt Q* instead (max) or a wrong target would miss by several steps.
    """
    pi = np.full((short.n_states, 9), 1 / 9)
    sol = policy_evaluation(short, pi)
    sd = _return_sd(short, sol)
    tau = 20.0
    a = 0.5 * tau
    res = train(short, rule, n_trials=50_000, seed=5, lam=lam, policy="uniform", tau=tau)
    mask = res.visits >= 1000
    assert mask.sum() >= 100  # most of the 28 x 9 pairs
    se = math.sqrt(a * a / (2 * a - 1)) * sd[mask] / np.sqrt(res.visits[mask])
    err = np.abs(res.q - sol.q)[mask]
    assert (err <= 4 * se + 1e-9).all(), (err / se).max()
    # the optimal values are far away: this is Q^pi, not Q*
    assert np.abs(res.q - value_iteration(short).q)[mask].max() > 2.0


def test_rtdp_reaches_value_iteration_values(tiny):
    """(f) RTDP (eq. 2.38) from V = 0: every step costs 1, so V = 0 is optimistic and each
    backup is monotone, hence V >= V* everywhere at all times (to rounding).  After 500
    trials V = V* (within 1e-6) at the start states and on every state an optimal policy
    can reach from them (all V*-greedy actions, all outcomes: slip and restarts), the
    'relevant states' of Barto et al.; states off those paths may still be wrong.

    (The closure under the greedy policy of RTDP's *own* look-ahead is not solved: where
    an unvisited neighbour still has V = 0, its optimism makes bad actions tie with the
    good ones.)
    """
    vi = value_iteration(tiny)
    res = train(tiny, "rtdp", n_trials=500, seed=2)
    v = res.v
    assert (v >= vi.v - 1e-9).all()
    assert np.abs(v[tiny.start_states] - vi.v[tiny.start_states]).max() < 1e-6
    todo = [int(s) for s in tiny.start_states]
    seen = set(todo)
    while todo:
        s = todo.pop()
        for a in np.nonzero(vi.q[s] >= vi.q[s].max() - 1e-9)[0].tolist():
            for _, nxt, _ in tiny.outcomes(s, a):
                if nxt is not None and nxt not in seen:
                    seen.add(nxt)
                    todo.append(nxt)
    path = sorted(seen)
    assert len(path) > 2 * len(tiny.start_states)
    assert np.abs(v[path] - vi.v[path]).max() < 1e-6
    assert math.isclose(-v[tiny.start_states].mean(), vi.expected_steps, abs_tol=1e-6)
    assert (np.abs(v - vi.v) > 1e-3).any()  # not every state is solved: RTDP is lazy
    # the Q that train returns for RTDP is the one-step look-ahead of V
    assert np.abs(res.q.max(axis=1)[path] - v[path]).max() < 1e-6


def test_reproducibility(tiny):
    """(g) The same seed twice gives identical runs; a different seed a different one (the
    world and agent streams are derived from the seed)."""
    a = train(tiny, "modified", n_trials=N_TRIALS, seed=10)
    b = train(tiny, "modified", n_trials=N_TRIALS, seed=10)
    c = train(tiny, "modified", n_trials=N_TRIALS, seed=11)
    assert a.steps.tolist() == b.steps.tolist() and np.array_equal(a.q, b.q)
    assert a.steps.tolist() != c.steps.tolist() and not np.array_equal(a.q, c.q)
    r1 = train(tiny, "rtdp", n_trials=20, seed=10)
    r2 = train(tiny, "rtdp", n_trials=20, seed=10)
    assert r1.steps.tolist() == r2.steps.tolist() and np.array_equal(r1.v, r2.v)


@pytest.mark.parametrize(
    "kw",
    [
        dict(q_init=1e16),  # the end-of-trial error -1 - 1e16 exceeds the 1e15 guard
        dict(alpha0=10.0, tau=1e12),  # a constant rate of 10 overshoots: the error explodes
        dict(alpha0=10.0, tau=1e12, lam=0.0),
    ],
)
def test_divergence_is_a_status_not_an_exception(tiny, kw):
    """(h) A run whose TD error blows up stops with status 'diverged', the trials done so
    far (the failing one included) and a finite table; the reference agrees."""
    res = train(tiny, "modified", n_trials=200, seed=0, **kw)
    assert res.status == "diverged"
    assert 1 <= len(res.steps) < 200
    assert np.isfinite(res.q).all()
    ref = py_train(
        tiny, "modified", 200, 0, kw.get("lam", 0.75), **{k: v for k, v in kw.items() if k != "lam"}
    )
    assert ref.status == "diverged" and ref.steps == res.steps.tolist()


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_q_init_is_rejected(tiny, bad):
    """(i) A non-finite initial table is bad input: ConfigError naming q_init."""
    with pytest.raises(ConfigError, match="q_init"):
        train(tiny, "modified", n_trials=2, seed=0, q_init=bad)


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        (dict(rule="bogus"), "rule"),
        (dict(lam=1.5), "lam"),
        (dict(alpha0=-1.0), "alpha0"),
        (dict(tau=0.0), "tau"),
        (dict(threshold=1.0), "threshold"),
        (dict(policy="softmax"), "policy"),
        (dict(n_trials=0), "n_trials"),
        (dict(seed=-1), "seed"),
        (dict(t_min=80.0), "t_min"),
    ],
)
def test_bad_input_raises_config_error(tiny, kw, field):
    """(i) Out-of-range or unknown parameters raise ConfigError naming the field; an unknown
    rule's message lists every valid name."""
    kw = dict(kw)
    rule = kw.pop("rule", "modified")
    with pytest.raises(ConfigError, match=field) as info:
        train(tiny, rule, **{"n_trials": 2, **kw})
    if field == "rule":
        for name in (*RULE_NAMES, "rtdp"):
            assert name in str(info.value)


def test_q_init_shape_is_checked(tiny):
    """(i) A q_init array of the wrong shape raises ConfigError naming q_init."""
    with pytest.raises(ConfigError, match="q_init"):
        train(tiny, "modified", n_trials=2, q_init=np.zeros((3, 9)))


def test_rtdp_does_not_silently_ignore_gamma(tiny):
    """RTDP with gamma != 1 must either be rejected or use the discount: the values it
    learns may not equal those of gamma = 1."""
    try:
        a = train(tiny, "rtdp", n_trials=50, seed=0, gamma=0.5)
    except ConfigError:
        return
    b = train(tiny, "rtdp", n_trials=50, seed=0, gamma=1.0)
    assert not np.array_equal(a.v, b.v)


def test_reference_benchmark_counts_steps(tiny):
    """py_modified_q_steps (the ``sarsalab bench`` baseline) does exactly the steps asked,
    across trial boundaries, and is the same Modified Q as py_train (its first trials have
    the same lengths)."""
    assert py_modified_q_steps(tiny, 2_000, 1) == 2_000
    assert py_modified_q_steps("small", 500, 1) == 500
    ref = py_train(tiny, "modified", 5, 1, 0.75)
    assert sum(ref.steps) == ref.total_steps
    assert py_modified_q_steps(tiny, ref.total_steps, 1) == ref.total_steps


def test_short_track_text_is_the_fixture(short):
    """Guard: the 3x3 track of (e) is the one described (28 states, 3 start cells)."""
    assert short.n_states == 28 and len(short.start_states) == 3
    assert SHORT_TEXT.count("S") == 3


def test_docstring_examples_run():
    """The examples in the public API's docstrings are true."""
    import doctest

    import sarsalab.learners.tabular as tabular

    result = doctest.testmod(tabular)
    assert result.attempted >= 2 and result.failed == 0


def test_greedy_evaluation_counts_cars_standing_still_at_rest(tiny):
    """A policy whose greedy action at rest is "no acceleration" never leaves the start
    line (a slip also means no acceleration): every trial is capped and counted as stuck."""
    q = np.zeros((tiny.n_states, 9))
    q[:, 4] = 1.0
    ev = evaluate_greedy(tiny, q, n_trials=7, max_steps=30, seed=1)
    assert ev.capped == 7 and ev.stuck_at_rest == 7
    assert ev.finished == 0 and ev.finished_fraction == 0.0
    assert np.isnan(ev.finished_mean_steps)
    # a tie between staying and moving is not "stuck": the random tie-break moves the car
    q[:, 7] = 1.0  # a = (+1, 0): towards the finish
    ev = evaluate_greedy(tiny, q, n_trials=7, max_steps=30, seed=1)
    assert ev.stuck_at_rest == 0 and ev.finished == 7
    assert ev.finished_mean_steps == ev.mean_steps


def test_demo_greedy_trials_finish_and_say_how_ties_are_broken(tmp_path):
    from sarsalab.demo import format_demo, run_demo

    s = run_demo(tmp_path, seed=0, robot_trials=0)
    assert s["trials"] == 10_000
    assert s["greedy_finished"] == s["greedy_trials"] == 200
    assert s["greedy_finished_mean_steps"] < 1.5 * s["optimal_expected_steps"]
    text = format_demo(s)
    assert "ties broken uniformly at random" in text
    assert "200 of 200 (100.0 %)" in text and "above the floor" in text
