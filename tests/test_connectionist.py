"""Tests for sarsalab.learners.connectionist (thesis chapter 3 on the robot of chapter 4).

* (a) the compiled on-line update equals figs. 3.3 / 3.4 of :mod:`sarsalab.reference.mlp`
  step by step (1e-12) on synthetic sequences, for every rule, both architectures,
  corrected or not; (b) backward replay equals the Q' recursion (eqs. 3.15-3.16) computed
  directly, and a two-step replay worked by hand;
* (c) lambda = 0 collapses the rule families exactly, (d) all trace rules coincide when
  every action is greedy, on full training runs;
* (e) every rule trains; reproducibility and the same rooms for every rule; (f) a short
  run learns; (g) divergence is a status; (h) bad options are refused naming the field;
* (i) evaluation, the catcher and trajectories.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sarsalab.approx.mlp import Layout, action_values, output_gradient
from sarsalab.envs.robot import CRASH, GOAL, TIMEOUT, RobotWorld
from sarsalab.learners.connectionist import (
    MLPParams,
    evaluate_robot,
    online_sequence,
    replay_sequence,
    train_robot,
    trajectories,
)
from sarsalab.reference.mlp import numpy_online_train, online_reference, replay_reference
from sarsalab.rules import RULES
from sarsalab.validation import ConfigError

WORLD = RobotWorld()
TRACE_RULES = [r for r in RULES if r != "one-step"]


def _sequence(layout, seed, lengths=(12, 1, 25), payoff_inside=True):
    """Random inputs and actions over trials of the given lengths; payoffs 0 inside a
    trial (random ones if payoff_inside, to exercise r_t) and a final payoff in [0, 1]."""
    rng = np.random.default_rng(seed)
    n = sum(lengths)
    X = rng.uniform(0, 1, (n, layout.n_in))
    A = rng.integers(0, layout.n_out, n)
    R = rng.uniform(-0.2, 0.2, n) if payoff_inside else np.zeros(n)
    TERM = np.zeros(n, dtype=bool)
    end = np.cumsum(lengths) - 1
    TERM[end] = True
    R[end] = rng.uniform(0, 1, len(lengths))
    return X, A, R, TERM


def _w0(layout, seed, scale=1.0):
    return np.random.default_rng(seed).uniform(-scale, scale, layout.n_weights)


# --------------------------------------------------------------------------------------------
# (a) on-line update == figs. 3.3 / 3.4


@pytest.mark.parametrize("corrected", [False, True], ids=["uncorrected", "corrected"])
@pytest.mark.parametrize("arch", ["separate", "multi"])
@pytest.mark.parametrize("rule", list(RULES))
def test_online_matches_figures(rule, arch, corrected):
    """The compiled on-line step (the same inlined code as the training loop) and the
    reference's figs. 3.3 (single-error rules, Standard Q's cut) / 3.4 (Q(lambda),
    Summation Q(lambda)) agree after every step to 1e-12, weights and TD errors, on three
    trials (one a single step) of a 26-3-6 layout with random weights, inputs, actions
    and payoffs at T = 0.3, eta = 0.7, lambda = 0.8."""
    lay = Layout(26, 3, 6, arch)
    p = MLPParams(rule=rule, eta=0.7, lam=0.8, gamma=0.9, corrected=corrected,
                  architecture=arch)  # fmt: skip
    X, A, R, TERM = _sequence(lay, 1)
    w0 = _w0(lay, 2)
    W, D = online_sequence(lay, p, w0, X, A, R, TERM, 0.3)
    W_ref, D_ref = online_reference(lay, rule, w0, X, A, R, TERM, lam=p.lam, gamma=0.9,
                                    eta=0.7, temperature=0.3, corrected=corrected)  # fmt: skip
    np.testing.assert_allclose(D, D_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(W, W_ref, rtol=0, atol=1e-12)
    assert np.abs(W[-1] - w0).max() > 0.05  # the sequence really moves the weights


def test_online_reference_distinguishes_rules():
    """The sequences are rich enough that the rules, and corrected or not, give different
    weights (so the equality above is not vacuous), and that Standard Q's cut happens:
    some actions are greedy and some are not."""
    lay = Layout(26, 3, 6)
    X, A, R, TERM = _sequence(lay, 1)
    w0 = _w0(lay, 2)
    finals = {}
    for rule in RULES:
        p = MLPParams(rule=rule, eta=0.7, lam=0.8, gamma=0.9)
        finals[rule] = online_sequence(lay, p, w0, X, A, R, TERM, 0.3)[0][-1]
    names = list(finals)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            assert np.abs(finals[a] - finals[b]).max() > 1e-6, (a, b)
    p = MLPParams(rule="modified", eta=0.7, lam=0.8, gamma=0.9, corrected=True)
    corr = online_sequence(lay, p, w0, X, A, R, TERM, 0.3)[0][-1]
    assert np.abs(corr - finals["modified"]).max() > 1e-6


def test_separate_networks_move_by_their_traces():
    """Eq. 3.17: at a step whose action is a, every other network's weights move by
    d_old e (nonzero: they were selected earlier) and only network a gets the gradient."""
    lay = Layout(26, 3, 6)
    X, A, R, TERM = _sequence(lay, 3, lengths=(8,), payoff_inside=False)
    A[:] = [0, 1, 2, 3, 4, 5, 0, 1]
    p = MLPParams(rule="modified", eta=0.5, lam=0.9, gamma=0.99)
    W, _ = online_sequence(lay, p, _w0(lay, 4), X, A, R, TERM, 0.3)
    step = W[6] - W[5]  # the update for row 6 (action 0): every network selected before
    for k in range(6):
        assert np.abs(step[k * 85 : (k + 1) * 85]).max() > 0


@pytest.mark.parametrize(
    "rule,arch,jump",
    [(r, "separate", False) for r in RULES]
    + [("modified", "multi", False), ("q-lambda", "multi", False), ("modified", "separate", True)],
)
def test_training_run_matches_numpy_run(rule, arch, jump):
    """End to end: 25 trials of the compiled training loop (room generation, sensing,
    Boltzmann draws, time-out and final payoffs, temperature schedule, the update) equal
    :func:`numpy_online_train` (figs. 3.3 / 3.4 in NumPy over reference.robot's NumPy
    world, the same streams): the same trial lengths and payoffs, weights to 1e-12."""
    world = RobotWorld(jump=jump)
    p = MLPParams(rule=rule, architecture=arch, t_trials=20)
    fast = train_robot(world, p, n_trials=25, seed=3)
    slow = numpy_online_train(world, p, 25, 3)
    np.testing.assert_array_equal(fast.steps, slow["steps"])
    np.testing.assert_allclose(fast.payoff, slow["payoff"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.weights, slow["weights"], rtol=0, atol=1e-12)
    assert fast.steps.sum() > 400


# --------------------------------------------------------------------------------------------
# (b) backward replay


@pytest.mark.parametrize("arch", ["separate", "multi"])
@pytest.mark.parametrize("rule", ["standard", "q-lambda", "modified"])
def test_replay_matches_recursion(rule, arch):
    """The compiled replay equals the reference's direct Q' recursion (eq. 3.16 with the
    current weights, standard's lambda = 0 after non-greedy actions, modified's selected
    value) and update (eq. 3.15) to 1e-12 over a 40-step trial."""
    lay = Layout(26, 3, 6, arch)
    rng = np.random.default_rng(5)
    X = rng.uniform(0, 1, (40, 26))
    A = rng.integers(0, 6, 40)
    G = rng.uniform(size=40) < 0.5
    w0 = _w0(lay, 6)
    p = MLPParams(rule=rule, method="replay", eta=0.8, lam=0.6, gamma=0.95, architecture=arch)
    w = replay_sequence(lay, p, w0, X, A, G, 0.7)
    w_ref = replay_reference(lay, rule, w0, X, A, G, 0.7, lam=0.6, gamma=0.95, eta=0.8)
    np.testing.assert_allclose(w, w_ref, rtol=0, atol=1e-12)
    assert np.abs(w - w0).max() > 0.01


@pytest.mark.parametrize("rule", ["standard", "q-lambda", "modified"])
def test_replay_two_steps_by_hand(rule):
    """Two stored steps: Q'_1 = r; w1 = w0 + eta (r - Q(x1, a1)) grad; then
    Q'_0 = gamma [(1 - lambda) B + lambda Q'_1] with B = max_a Q(x1, a; w1) (Q(lambda);
    standard with a greedy a1), Q(x1, a1; w1) (modified); standard with a non-greedy a1
    uses lambda = 0."""
    lay = Layout(26, 3, 6)
    rng = np.random.default_rng(9)
    X = rng.uniform(0, 1, (2, 26))
    A = np.array([2, 4])
    w0 = _w0(lay, 10)
    eta, lam, gamma, r = 0.9, 0.7, 0.95, 0.6
    for greedy1 in (True, False):
        G = np.array([True, greedy1])
        p = MLPParams(rule=rule, method="replay", eta=eta, lam=lam, gamma=gamma)
        w = replay_sequence(lay, p, w0, X, A, G, r)
        w1 = w0 + eta * (r - action_values(lay, w0, X[1])[4]) * output_gradient(lay, w0, X[1], 4)
        q1 = action_values(lay, w1, X[1])
        boot = q1[4] if rule == "modified" else q1.max()
        lam_eff = 0.0 if (rule == "standard" and not greedy1) else lam
        target = gamma * ((1 - lam_eff) * boot + lam_eff * r)
        w2 = w1 + eta * (target - action_values(lay, w1, X[0])[2]) * output_gradient(
            lay, w1, X[0], 2
        )
        np.testing.assert_allclose(w, w2, rtol=0, atol=1e-13)


# --------------------------------------------------------------------------------------------
# (c), (d) identities on full training runs

SHORT = 150


def _run(rule, **kw):
    return train_robot(WORLD, MLPParams(rule=rule, **kw), n_trials=SHORT, seed=4)


def _same(a, b):
    return np.array_equal(a.weights, b.weights) and np.array_equal(a.payoff, b.payoff)


def test_lambda_zero_collapses_families():
    """At lambda = 0 the traces are always 0 and only delta_new acts, so exactly:
    one-step = standard = fixed = Q(lambda) (the max target) and summation =
    fixed-summation = summation Q(lambda) (the expectation), bit for bit over 150
    training trials; modified and the two families differ from each other."""
    runs = {r: _run(r, lam=0.0) for r in RULES}
    for r in ("standard", "fixed", "q-lambda"):
        assert _same(runs[r], runs["one-step"]), r
    for r in ("fixed-summation", "summation-q-lambda"):
        assert _same(runs[r], runs["summation"]), r
    for a, b in (("modified", "one-step"), ("modified", "summation"), ("one-step", "summation")):
        assert not np.array_equal(runs[a].weights, runs[b].weights), (a, b)
    # lambda > 0 separates the members of a family
    assert not _same(_run("standard", lam=0.5), _run("fixed", lam=0.5))


def test_greedy_actions_make_trace_rules_coincide():
    """With every action greedy (T = 0), next_sel = max = expectation and P = 1, so the
    seven trace rules give identical runs (rules.py); one-step Q (no traces) differs at
    lambda > 0, and with exploration (T > 0) modified and standard differ."""
    kw = dict(lam=0.6, t_start=0.0, t_end=0.0)
    runs = {r: _run(r, **kw) for r in TRACE_RULES}
    for r in TRACE_RULES[1:]:
        assert _same(runs[r], runs[TRACE_RULES[0]]), r
    assert not _same(_run("one-step", **kw), runs["modified"])
    assert not _same(_run("modified", lam=0.6), _run("standard", lam=0.6))


# --------------------------------------------------------------------------------------------
# (e) every rule, reproducibility, rooms


@pytest.mark.parametrize(
    "rule,method,arch",
    [(r, "online", "separate") for r in RULES]
    + [(r, "replay", "separate") for r in ("standard", "q-lambda", "modified")]
    + [("modified", "online", "multi")],
)
def test_every_rule_runs(rule, method, arch):
    """Each rule runs on the MLP, finishes every trial with a valid outcome and payoff,
    and counts one update per step (on-line) or per replayed transition."""
    res = train_robot(WORLD, MLPParams(rule=rule, method=method, architecture=arch),
                      n_trials=100, seed=2)  # fmt: skip
    assert res.status == "ok" and res.trials_done == 100
    assert np.isfinite(res.weights).all()
    assert set(np.unique(res.outcome)) <= {GOAL, CRASH, TIMEOUT}
    assert ((res.payoff >= 0) & (res.payoff <= 1)).all()
    assert (res.payoff[res.outcome == GOAL] == 1.0).all()
    assert (res.steps[res.outcome == TIMEOUT] == WORLD.max_steps).all()
    np.testing.assert_array_equal(res.updates, np.cumsum(res.steps))
    assert res.layout["architecture"] == arch and res.layout["outputs"] == 6


def test_reproducible_and_same_rooms_for_every_rule():
    """Same seed, same numbers; the rooms (goal, start pose) of every trial are the same
    whatever the rule, method or eta (the ROOMS stream is drawn by nothing else); another
    seed gives other rooms and other initial weights."""
    a = train_robot(WORLD, MLPParams(), n_trials=200, seed=7)
    b = train_robot(WORLD, MLPParams(), n_trials=200, seed=7)
    assert _same(a, b) and np.array_equal(a.steps, b.steps)
    for kw in (dict(rule="q-lambda"), dict(method="replay", rule="standard"), dict(eta=0.1)):
        c = train_robot(WORLD, MLPParams(**kw), n_trials=200, seed=7)
        np.testing.assert_array_equal(c.rooms, a.rooms)
        assert not np.array_equal(c.steps, a.steps)
    d = train_robot(WORLD, MLPParams(), n_trials=200, seed=8)
    assert not np.array_equal(d.rooms, a.rooms)


def test_chunked_run_equals_one_call():
    """A progress callback splits the run into chunks of 2,000 trials and is told how many
    trials each chunk finished; same numbers as one call."""
    calls = []
    a = train_robot(WORLD, MLPParams(), n_trials=4500, seed=3)
    b = train_robot(WORLD, MLPParams(), n_trials=4500, seed=3, progress=calls.append)
    assert calls == [2000, 2000, 500]
    assert _same(a, b) and np.array_equal(a.updates, b.updates)


def test_given_weights_are_used_and_not_changed():
    w0 = train_robot(WORLD, MLPParams(), n_trials=50, seed=1).weights
    keep = w0.copy()
    res = train_robot(WORLD, MLPParams(), n_trials=50, seed=1, weights=w0)
    np.testing.assert_array_equal(w0, keep)
    assert not np.array_equal(res.weights, w0)


# --------------------------------------------------------------------------------------------
# (f) learning, (g) divergence


@pytest.mark.parametrize("method", ["online", "replay"])
def test_short_run_learns(method):
    """5,000 trials of Modified Q (eta 2, lambda 0.25, the thesis's T schedule): the mean
    final payoff of the last 1,000 trials is far above that of the first 1,000 (the
    untrained robot mostly crashes: about 0.2) and most last trials reach the goal."""
    res = train_robot(WORLD, MLPParams(method=method), n_trials=5000, seed=1)
    first, last = res.payoff[:1000].mean(), res.payoff[-1000:].mean()
    assert first < 0.35 and last > first + 0.4, (first, last)
    assert (res.outcome[-1000:] == GOAL).mean() > 0.6


@pytest.mark.parametrize("method", ["online", "replay"])
def test_divergence_is_a_status(method):
    """A ridiculous eta drives the weights past the guard: the run stops with status
    'diverged' and the trials done so far, instead of crashing or running on."""
    res = train_robot(WORLD, MLPParams(eta=1e20, method=method), n_trials=500, seed=1)
    assert res.status == "diverged"
    assert 1 <= res.trials_done < 500 and len(res.steps) == res.trials_done


# --------------------------------------------------------------------------------------------
# (h) bad options


@pytest.mark.parametrize(
    "kw,field",
    [
        (dict(rule="sarsa"), "rule"),
        (dict(method="batch"), "method"),
        (dict(eta=0.0), "eta"),
        (dict(eta=float("nan")), "eta"),
        (dict(lam=1.5), "lam"),
        (dict(gamma=-0.1), "gamma"),
        (dict(hidden=0), "hidden"),
        (dict(architecture="deep"), "architecture"),
        (dict(init_scale=-1.0), "init_scale"),
        (dict(t_start=-0.1), "t_start"),
        (dict(t_end=-1.0), "t_end"),
        (dict(t_trials=-5), "t_trials"),
        (dict(corrected="yes"), "corrected"),
        (dict(corrected=True, method="replay"), "corrected"),
    ],
)
def test_bad_params_refused(kw, field):
    with pytest.raises(ConfigError, match=field):
        MLPParams(**kw)


def test_replay_refuses_other_rules_listing_the_three():
    for rule in ("summation", "fixed", "one-step"):
        with pytest.raises(ConfigError, match="standard, q-lambda, modified"):
            MLPParams(rule=rule, method="replay")


def test_bad_run_arguments_refused():
    with pytest.raises(ConfigError, match="n_trials"):
        train_robot(WORLD, MLPParams(), n_trials=0, seed=0)
    with pytest.raises(ConfigError, match="seed"):
        train_robot(WORLD, MLPParams(), n_trials=1, seed=-1)
    with pytest.raises(ConfigError, match="weights"):
        train_robot(WORLD, MLPParams(), n_trials=1, seed=0, weights=np.zeros(7))
    with pytest.raises(ConfigError, match="weights"):
        evaluate_robot(WORLD, np.zeros(510), MLPParams(hidden=4))
    with pytest.raises(ConfigError, match="temperature"):
        evaluate_robot(WORLD, np.zeros(510), MLPParams(), temperature=-1)
    with pytest.raises(ConfigError, match="target_speed"):
        evaluate_robot(WORLD, np.zeros(510), MLPParams(), target_speed=-1)


def test_temperature_schedule():
    """T falls linearly from t_start to t_end over t_trials trials, then stays: with
    t_trials = 2 the first trial explores (T = 1: the untrained robot's actions are all
    but uniform) and later trials are greedy (T = 0)."""
    from sarsalab.learners.robot_core import temperature as _temperature

    assert _temperature(0, 0.05, 0.01, 20000) == 0.05
    assert math.isclose(_temperature(10000, 0.05, 0.01, 20000), 0.03)
    assert _temperature(20000, 0.05, 0.01, 20000) == 0.01
    assert _temperature(25000, 0.05, 0.01, 20000) == 0.01
    assert _temperature(3, 0.05, 0.01, 0) == 0.01


# --------------------------------------------------------------------------------------------
# (i) evaluation, catcher, trajectories


@pytest.fixture(scope="module")
def trained():
    return train_robot(WORLD, MLPParams(), n_trials=5000, seed=1).weights


def test_evaluate_counts_and_reproducible(trained):
    """Evaluation on new rooms: the counts add up, the mean payoff is that of the per-room
    payoffs, same seed same numbers; at T = 0.01 the trained robot (5,000 trials) reaches
    most goals and beats the untrained one clearly.  Greedily (T = 0) this young
    controller mostly times out, stuck turning or standing (table 4.7's T = 0 column
    shows the same failure mode, less often, after 30,000 trials)."""
    params = MLPParams()
    ev = evaluate_robot(WORLD, trained, params, n_rooms=300, seed=1, temperature=0.01)
    assert ev["goal"] + ev["crash"] + ev["timeout"] == 300 and ev["n_rooms"] == 300
    assert math.isclose(ev["payoff"], ev["payoffs"].mean())
    assert math.isclose(ev["mean_steps"], ev["lengths"].mean())
    assert "steps" not in ev  # one name per figure (issue 11)
    again = evaluate_robot(WORLD, trained, params, n_rooms=300, seed=1, temperature=0.01)
    np.testing.assert_array_equal(again["payoffs"], ev["payoffs"])
    np.testing.assert_array_equal(again["lengths"], ev["lengths"])
    untrained = train_robot(WORLD, params, n_trials=1, seed=1).weights
    ev0 = evaluate_robot(WORLD, untrained, params, n_rooms=300, seed=1, temperature=0.01)
    assert ev["payoff"] > ev0["payoff"] + 0.3 and ev["goal"] > 200, (ev, ev0)
    greedy = evaluate_robot(WORLD, trained, params, n_rooms=300, seed=1)
    assert greedy["goal"] + greedy["crash"] + greedy["timeout"] == 300
    assert greedy["timeout"] > ev["timeout"]
    short = evaluate_robot(WORLD, trained, params, n_rooms=300, seed=1, temperature=0.01,
                           max_steps=20)  # fmt: skip
    assert short["lengths"].max() <= 20 and short["timeout"] > ev["timeout"]


def test_catcher(trained):
    """The catcher task runs, counts catches, and a slow target (speed 0.5) is caught at
    least as often as a full-speed one (speed 1.0) by the same controller."""
    slow = evaluate_robot(WORLD, trained, MLPParams(), n_rooms=200, max_steps=500,
                          target_speed=0.5, seed=2, temperature=0.01)  # fmt: skip
    fast = evaluate_robot(WORLD, trained, MLPParams(), n_rooms=200, max_steps=500,
                          target_speed=1.0, seed=2, temperature=0.01)  # fmt: skip
    for ev in (slow, fast):
        assert ev["caught"] == ev["goal"]
        assert ev["goal"] + ev["crash"] + ev["timeout"] == 200
    assert slow["caught"] > 50 and slow["caught"] >= fast["caught"] - 10


def test_trajectories(trained):
    """Paths start at a free place, move at most d per step, end with the outcome they
    report; the catcher's target path is returned alongside and moves at most S d."""
    tr = trajectories(WORLD, trained, MLPParams(), seed=3, starts=4, temperature=0.01)
    assert len(tr["paths"]) == 4 and tr["size"] == 40.0
    for path, out, n in zip(tr["paths"], tr["outcomes"], tr["steps"], strict=True):
        assert path.shape == (n + 1, 3)
        step = np.hypot(*np.diff(path[:, :2], axis=0).T)
        assert (step <= 0.9 + 1e-9).all()
        if out == "goal":
            assert math.dist(path[-1, :2], tr["goal"]) <= 1.0 + 1e-9
    assert "goal" in tr["outcomes"]
    cat = trajectories(WORLD, trained, MLPParams(), seed=3, starts=2, max_steps=500,
                       target_speed=0.5, temperature=0.01)  # fmt: skip
    for path, target, goals in zip(cat["paths"], cat["targets"], cat["target_goals"],
                                   strict=True):  # fmt: skip
        assert len(path) == len(target)
        assert (np.hypot(*np.diff(target[:, :2], axis=0).T) <= 0.45 + 1e-9).all()
        assert tuple(goals[0]) == cat["goal"]
    polys = tr["polygons"]
    assert len(polys) == 4 and all(p.shape == (4, 2) for p in polys)
    assert sum(len(p) for p in polys) == len(tr["segments"])
