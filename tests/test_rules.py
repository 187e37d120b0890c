"""Tests for sarsalab.rules driven through the lookup-table trace machinery.

The core test walks one hand-made three-step trajectory for every rule and compares the
table after each step with numbers worked out by hand from the thesis's equations:
eqs. 2.9-2.10 (``e_t = gamma_t lambda e_{t-1} + eta_t grad Q_t``, ``Delta w = delta_t e_t``)
with the TD error and ``gamma_t`` of each rule (eqs. 2.21-2.29, section 2.2.6), and the
two-error form of fig. 3.4 for Q(lambda) and Summation Q(lambda) (eqs. 2.30-2.37).

The setting (3 states A, B, C; 3 actions; gamma = 0.9, lambda = 0.5, so gamma lambda =
0.45)::

    Q(A) = [ 0.0, -1.0, -2.0]   P(.|A) = [0.5,  0.3, 0.2 ]   max 0,    sum P Q = -0.7
    Q(B) = [-1.0, -1.0, -3.0]   P(.|B) = [0.4,  0.4, 0.2 ]   max -1,   sum P Q = -1.4
    Q(C) = [-2.0, -0.5, -4.0]   P(.|C) = [0.25, 0.5, 0.25]   max -0.5, sum P Q = -1.75

    t = 0: (A, a=0) greedy,        r = -1,  eta = 0.5   -> B
    t = 1: (B, a=1) TIED greedy,   r = 0.5, eta = 0.25  -> C
    t = 2: (C, a=0) NOT greedy,    r = -1,  eta = 0.2   -> end of trial

so standard Q keeps its traces after step 0 (a_1 is tied-greedy) and cuts them after step
1 (a_2 is not greedy), and the summation decay uses P(a_1|B) = 0.4 then P(a_2|C) = 0.25.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sarsalab.approx.table import apply_traces, buffer_entries, new_buffer, update_and_decay
from sarsalab.reference.racetrack import py_rule
from sarsalab.rules import RULES, next_summary, rule_id, td_errors, td_errors_py

GAMMA, LAM = 0.9, 0.5
A, B, C = 0, 1, 2
Q0 = np.array([[0.0, -1.0, -2.0], [-1.0, -1.0, -3.0], [-2.0, -0.5, -4.0]])
P = np.array([[0.5, 0.3, 0.2], [0.4, 0.4, 0.2], [0.25, 0.5, 0.25]])
# (state, action, payoff, eta, next state or None)
TRAJECTORY = [(A, 0, -1.0, 0.5, B), (B, 1, 0.5, 0.25, C), (C, 0, -1.0, 0.2, None)]

# The hand computation.  Every entry: the (delta_new, delta_old, gamma_{t+1}) of each step
# (decay None at the terminal step: it is never used) and the changed table entries after
# each step, {(state, action): value}; all other entries keep their initial value.
# fmt: off
HAND = {
    # eq. 2.25: delta_t = r_t + gamma Q(x_{t+1}, a_{t+1}) - Q_t, gamma_t = gamma
    "modified": (
        [(-1 + 0.9 * -1.0 - 0.0, None, 0.9),  # = -1.9
         (0.5 + 0.9 * -2.0 - -1.0, None, 0.9),  # = -0.3
         (-1 - -2.0, None, None)],  # terminal: no bootstrap, = 1
        [{(A, 0): 0.0 + -1.9 * 0.5},  # e = {A0: 0.5}
         {(A, 0): -0.95 + -0.3 * (0.45 * 0.5),  # e = {A0: 0.225, B1: 0.25}
          (B, 1): -1.0 + -0.3 * 0.25},
         {(A, 0): -1.0175 + 1.0 * (0.45 * 0.225),  # e = {A0: 0.10125, B1: 0.1125, C0: 0.2}
          (B, 1): -1.075 + 1.0 * (0.45 * 0.25),
          (C, 0): -2.0 + 1.0 * 0.2}],
    ),
    # eqs. 2.22, 2.24: delta_t = r_t + gamma max_a Q(x_{t+1}, a) - Q_t; gamma_{t+1} = 0 after
    # a non-greedy a_{t+1}
    "standard": (
        [(-1 + 0.9 * -1.0 - 0.0, None, 0.9),  # a_1 tied with the max: greedy, kept
         (0.5 + 0.9 * -0.5 - -1.0, None, 0.0),  # = 1.05; a_2 not greedy: cut
         (-1 - -2.0, None, None)],
        [{(A, 0): -1.9 * 0.5},
         {(A, 0): -0.95 + 1.05 * 0.225, (B, 1): -1.0 + 1.05 * 0.25},  # -0.71375, -0.7375
         {(A, 0): -0.71375, (B, 1): -0.7375, (C, 0): -2.0 + 1.0 * 0.2}],  # traces were cut
    ),
    # section 2.2.6: standard Q's error, gamma_t = gamma always
    "fixed": (
        [(-1.9, None, 0.9), (1.05, None, 0.9), (1.0, None, None)],
        [{(A, 0): -0.95},
         {(A, 0): -0.71375, (B, 1): -0.7375},
         {(A, 0): -0.71375 + 1.0 * 0.10125, (B, 1): -0.7375 + 1.0 * 0.1125,
          (C, 0): -1.8}],
    ),
    # eq. 2.21: the max error, no traces at all
    "one-step": (
        [(-1.9, None, 0.0), (1.05, None, 0.0), (1.0, None, None)],
        [{(A, 0): -0.95},
         {(A, 0): -0.95, (B, 1): -1.0 + 1.05 * 0.25},
         {(A, 0): -0.95, (B, 1): -0.7375, (C, 0): -1.8}],
    ),
    # eqs. 2.28-2.29: delta_t = r_t + gamma sum_a P(a|x_{t+1}) Q(x_{t+1}, a) - Q_t,
    # gamma_{t+1} = gamma P(a_{t+1}|x_{t+1})
    "summation": (
        [(-1 + 0.9 * -1.4 - 0.0, None, 0.9 * 0.4),  # = -2.26, decay 0.36
         (0.5 + 0.9 * -1.75 - -1.0, None, 0.9 * 0.25),  # = -0.075, decay 0.225
         (1.0, None, None)],
        [{(A, 0): -2.26 * 0.5},  # -1.13
         {(A, 0): -1.13 + -0.075 * (0.5 * 0.36 * 0.5),  # e = {A0: 0.09, B1: 0.25}
          (B, 1): -1.0 + -0.075 * 0.25},  # -1.13675, -1.01875
         {(A, 0): -1.13675 + 1.0 * (0.5 * 0.225 * 0.09),  # e(A0) = 0.010125
          (B, 1): -1.01875 + 1.0 * (0.5 * 0.225 * 0.25),  # e(B1) = 0.028125
          (C, 0): -1.8}],
    ),
    # section 2.2.6: the summation error with gamma_t = gamma (no P in the traces)
    "fixed-summation": (
        [(-2.26, None, 0.9), (-0.075, None, 0.9), (1.0, None, None)],
        [{(A, 0): -1.13},
         {(A, 0): -1.13 + -0.075 * 0.225, (B, 1): -1.01875},  # -1.146875
         {(A, 0): -1.146875 + 1.0 * 0.10125, (B, 1): -1.01875 + 1.0 * 0.1125,
          (C, 0): -1.8}],
    ),
    # fig. 3.4 / eqs. 2.30-2.31: newest gradient gets r + gamma max Q_{t+1} - Q_t, the older
    # traces (decayed: e_old = gamma lambda (e_old + eta grad Q)) get r + gamma max Q_{t+1}
    # - max_a Q(x_t, a)
    "q-lambda": (
        [(-1.9, -1.9 - 0.0, 0.9),
         (1.05, 0.05 - -1.0, 0.9),  # target 0.5 + 0.9 * -0.5 = 0.05; max Q(B) = -1
         (-1 - -2.0, -1 - -0.5, None)],  # terminal target -1; = 1 and -0.5
        [{(A, 0): -0.95},
         {(A, 0): -0.95 + 1.05 * 0.225, (B, 1): -1.0 + 1.05 * 0.25},
         {(A, 0): -0.71375 + -0.5 * 0.10125,  # -0.764375
          (B, 1): -0.7375 + -0.5 * 0.1125,  # -0.79375
          (C, 0): -2.0 + 1.0 * 0.2}],
    ),
    # eqs. 2.36-2.37: as Q(lambda) with probability-weighted sums in place of the maxima
    "summation-q-lambda": (
        [(-2.26, -2.26 - -0.7, 0.9),  # d_old = -1.56 (unused: no older traces yet)
         (-0.075, -1.075 - -1.4, 0.9),  # target 0.5 + 0.9 * -1.75 = -1.075; d_old = 0.325
         (1.0, -1 - -1.75, None)],  # d_old = 0.75
        [{(A, 0): -1.13},
         {(A, 0): -1.13 + 0.325 * 0.225, (B, 1): -1.0 + -0.075 * 0.25},  # -1.056875
         {(A, 0): -1.056875 + 0.75 * 0.10125,  # -0.9809375
          (B, 1): -1.01875 + 0.75 * 0.1125,  # -0.934375
          (C, 0): -1.8}],
    ),
}
# fmt: on


def _drive(rule: str, lam: float = LAM, threshold: float = 0.0):
    """Run TRAJECTORY through td_errors + update_and_decay / apply_traces, the way the
    tabular learner does.  Returns the errors and a copy of the table after each step."""
    q = Q0.copy()
    qflat = q.reshape(-1)
    idx, eta, dec = new_buffer(2)  # capacity 2 < 3 steps: the ring wraps around
    tail = count = 0
    errors, tables = [], []
    rid = rule_id(rule)
    for s, a, r, eta_t, s2 in TRAJECTORY:
        terminal = s2 is None
        q_t = q[s].copy()
        if terminal:  # whatever is passed must not be used: huge values would show
            q_next, p_next, a_next = np.full(3, 1e3), np.full(3, 1 / 3), 0
        else:
            a_next = TRAJECTORY[[x[0] for x in TRAJECTORY].index(s2)][1]
            q_next, p_next = q[s2].copy(), P[s2].copy()
        d_new, d_old, decay = td_errors(
            rid, r, GAMMA, terminal, q_t[a], q_t.max(), float(P[s] @ q_t),
            *next_summary(q_next, p_next, a_next),
        )  # fmt: skip
        errors.append((d_new, d_old, decay))
        qflat[s * 3 + a] += d_new * eta_t
        if terminal:
            apply_traces(qflat, idx, eta, dec, tail, count, d_old)
        else:
            tail, count = update_and_decay(
                qflat, idx, eta, dec, tail, count, d_old, s * 3 + a, eta_t, decay * lam, threshold
            )
        tables.append(q.copy())
    return errors, tables


@pytest.mark.parametrize("rule", list(RULES))
def test_three_step_trajectory_by_hand(rule):
    """Each rule's TD errors, trace decays and the table after each of three steps equal the
    hand computation (HAND) from the thesis's equations.

    Would fail on a wrong target (max vs selected vs expected value), a bootstrap at the
    end of the trial, a missing or extra cut, the wrong probability in the summation decay,
    a single-error form for Q(lambda), eta left out of the traces, or a trace that does not
    accumulate/decay as eq. 2.10 says.
    """
    errors, tables = _drive(rule)
    hand_errors, hand_tables = HAND[rule]
    for t, ((d_new, d_old, decay), (h_new, h_old, h_decay)) in enumerate(
        zip(errors, hand_errors, strict=True)
    ):
        assert math.isclose(d_new, h_new, abs_tol=1e-12), (t, d_new, h_new)
        assert math.isclose(d_old, h_new if h_old is None else h_old, abs_tol=1e-12), t
        if h_decay is not None:
            assert math.isclose(decay, h_decay, abs_tol=1e-12), (t, decay, h_decay)
    for t, (table, changes) in enumerate(zip(tables, hand_tables, strict=True)):
        expected = Q0.copy()
        for (s, a), v in changes.items():
            expected[s, a] = v
        np.testing.assert_allclose(table, expected, rtol=0, atol=1e-12, err_msg=f"step {t}")


def test_hand_numbers_are_consistent():
    """The literal intermediate values used in HAND (e.g. -0.95, -0.71375) are the values
    the previous step's expressions give, so the hand tables chain correctly."""
    m = HAND["modified"][1]
    assert math.isclose(m[0][(A, 0)], -0.95) and math.isclose(m[1][(A, 0)], -1.0175)
    s = HAND["standard"][1]
    assert math.isclose(s[1][(A, 0)], -0.71375) and math.isclose(s[1][(B, 1)], -0.7375)
    su = HAND["summation"][1]
    assert math.isclose(su[0][(A, 0)], -1.13) and math.isclose(su[1][(A, 0)], -1.13675)
    assert math.isclose(su[1][(B, 1)], -1.01875)
    assert math.isclose(HAND["fixed-summation"][1][1][(A, 0)], -1.146875)
    assert math.isclose(HAND["summation-q-lambda"][1][1][(A, 0)], -1.056875)


def test_terminal_step_has_no_bootstrap():
    """At the end of a trial every rule's target is the payoff alone: the values and
    probabilities passed for x_{t+1} make no difference."""
    for name in RULES:
        a = td_errors_py(name, -1.0, 0.9, True, -2.0, -0.5, -1.75, [5.0] * 9, [1 / 9] * 9, 3)
        b = td_errors_py(name, -1.0, 0.9, True, -2.0, -0.5, -1.75, [-7.0] * 9, [0.0] * 8 + [1.0], 8)
        assert a[0] == b[0] == 1.0 and a[1] == b[1], name


def test_standard_q_cuts_after_non_greedy_not_after_tie():
    """Standard Q's gamma_{t+1} is gamma when a_{t+1} is greedy, including a tie for the
    maximum, and 0 when it is not; Fixed Q never cuts (section 2.2.6)."""
    q_next = [1.0, 3.0, 3.0, 2.0, -1.0, 0.0, 0.0, 0.0, 0.0]
    p = [1 / 9] * 9
    for a_next, expected in ((1, 0.9), (2, 0.9), (3, 0.0), (4, 0.0)):
        _, _, decay = td_errors_py("standard", -1.0, 0.9, False, 0.0, 0.0, 0.0, q_next, p, a_next)
        assert decay == expected, a_next
        _, _, decay = td_errors_py("fixed", -1.0, 0.9, False, 0.0, 0.0, 0.0, q_next, p, a_next)
        assert decay == 0.9


def test_summation_decay_uses_next_action_probability():
    """Summation Q's gamma_{t+1} is gamma P(a_{t+1}|x_{t+1}) (eq. 2.27), the probability of
    the action selected at x_{t+1}, not of a_t; its error uses sum_a P Q at x_{t+1}."""
    p = [0.05, 0.6, 0.35] + [0.0] * 6
    q_next = [1.0, 2.0, 4.0] + [0.0] * 6
    d, _, decay = td_errors_py("summation", -1.0, 0.5, False, 1.5, 9.0, 9.0, q_next, p, 2)
    assert math.isclose(decay, 0.5 * 0.35)
    assert math.isclose(d, -1.0 + 0.5 * (0.05 * 1 + 0.6 * 2 + 0.35 * 4) - 1.5)


def test_buffer_threshold_is_on_the_decay_product():
    """The buffer keeps an entry while its decay product d (not eta * d) exceeds the
    threshold: an entry with eta = 0.01 and d = 0.5 survives a 0.6 decay (d = 0.3 > 0.1
    although eta d = 0.003), an older one with d = 0.15 does not (0.09); the new entry is
    pushed with d = factor.  Q += delta_old eta d is applied to every entry first."""
    q = np.zeros(4)
    idx, eta, dec = new_buffer(4)
    idx[:2] = [1, 0]  # oldest first: (1, eta 0.9, d 0.15), then (0, eta 0.01, d 0.5)
    eta[:2] = [0.9, 0.01]
    dec[:2] = [0.15, 0.5]
    tail, count = update_and_decay(q, idx, eta, dec, 0, 2, 2.0, 3, 0.2, 0.6, 0.1)
    assert count == 2
    kept = buffer_entries(idx, eta, dec, tail, count)
    assert [k[0] for k in kept] == [0, 3]
    np.testing.assert_allclose([k[1] for k in kept], [0.01, 0.2])
    np.testing.assert_allclose([k[2] for k in kept], [0.3, 0.6])
    np.testing.assert_allclose(q, [2.0 * 0.01 * 0.5, 2.0 * 0.9 * 0.15, 0.0, 0.0])


def _list_model(entries, q, delta_old, entry, eta_new, factor, threshold, capacity):
    """The buffer as a plain list, oldest first: eq. 2.10 with the threshold on d."""
    for i, e, d in entries:
        q[i] += delta_old * e * d
    kept = [(i, e, d * factor) for i, e, d in entries if d * factor > threshold]
    if factor > threshold:
        kept.append((entry, eta_new, factor))
    return kept[-capacity:]  # a full ring drops its oldest entry


def test_ring_buffer_equals_list_model():
    """Many random steps through the ring (wrapping around, cuts, thresholds 0 and 0.1, a
    ring that fills up) leave the same table and the same entries as the list model."""
    rng = np.random.default_rng(1)
    for threshold, capacity in ((0.1, 8), (0.0, 4), (0.0, 64)):
        q1 = rng.normal(size=10)
        q2 = q1.copy()
        idx, eta, dec = new_buffer(capacity)
        tail = count = 0
        model: list = []
        for _ in range(300):
            factor = float(rng.choice([0.0, 0.3, 0.75, 0.9, 1.0], p=[0.05, 0.2, 0.35, 0.3, 0.1]))
            d_old, entry, eta_new = rng.normal(), int(rng.integers(10)), rng.uniform(0.1, 1)
            tail, count = update_and_decay(
                q1, idx, eta, dec, tail, count, d_old, entry, eta_new, factor, threshold
            )
            model = _list_model(model, q2, d_old, entry, eta_new, factor, threshold, capacity)
            np.testing.assert_allclose(q1, q2, rtol=0, atol=1e-12)
            assert buffer_entries(idx, eta, dec, tail, count) == model


# --------------------------------------------------------------------------------------------
# properties

_value = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
_values9 = st.lists(_value, min_size=9, max_size=9)

#: rules whose trace decay is gamma whenever the next action is greedy and P one-hot
_GAMMA_DECAY = ("standard", "fixed", "modified", "summation", "fixed-summation")


@settings(max_examples=200, deadline=None)
@given(
    r=_value,
    gamma=st.floats(0, 1),
    q_t=_values9,
    q_next=_values9,
    terminal=st.booleans(),
    pick=st.integers(0, 8),
)
def test_greedy_one_hot_rules_coincide(r, gamma, q_t, q_next, terminal, pick):
    """With a greedy a_{t+1} (one of the maxima, chosen by ``pick`` among ties) and P one-hot
    on it, max, selected and expected values at x_{t+1} coincide, so every rule's delta_new is
    the same number; with a_t greedy and P(.|x_t) one-hot too, the two-error rules' delta_old
    equals it as well; standard/fixed/modified/summation/fixed-summation decay by gamma."""
    m = max(q_next)
    ties = [i for i, v in enumerate(q_next) if v == m]
    a_next = ties[pick % len(ties)]
    p_next = [1.0 if i == a_next else 0.0 for i in range(9)]
    a_t = q_t.index(max(q_t))
    q_sel = q_t[a_t]
    out = {
        name: td_errors_py(name, r, gamma, terminal, q_sel, max(q_t), q_sel, q_next, p_next, a_next)
        for name in RULES
    }
    deltas = {v[0] for v in out.values()}
    assert len(deltas) == 1, out
    assert out["q-lambda"][1] == out["summation-q-lambda"][1] == out["modified"][0]
    if not terminal:
        assert {out[name][2] for name in _GAMMA_DECAY} == {gamma}


@settings(max_examples=200, deadline=None)
@given(data=st.data(), n=st.integers(1, 25))
def test_modified_q_errors_telescope(data, n):
    """Modified Q with lambda = gamma = 1 over any trajectory of distinct states ending in a
    terminal step: the TD errors sum to the return minus Q_0 (section 2.1), and driven
    through the buffer (threshold 0) every visited entry moves by exactly eta_k (G_k - Q_k),
    G_k the return from step k, i.e. an every-visit Monte-Carlo update."""
    q = np.array(data.draw(st.lists(_values9, min_size=n, max_size=n)))  # state t at row t
    actions = data.draw(st.lists(st.integers(0, 8), min_size=n, max_size=n))
    payoffs = data.draw(st.lists(_value, min_size=n, max_size=n))
    etas = data.draw(st.lists(st.floats(0.01, 1.0), min_size=n, max_size=n))
    q0 = q.copy()
    qflat = q.reshape(-1)
    idx, eta, dec = new_buffer(32)
    tail = count = 0
    deltas = []
    for t in range(n):
        terminal = t == n - 1
        q_next = q[t + 1].copy() if not terminal else np.zeros(9)
        a_next = 0 if terminal else actions[t + 1]
        d, d_old, decay = td_errors_py(
            "modified",
            payoffs[t],
            1.0,
            terminal,
            q[t, actions[t]],
            0.0,
            0.0,
            q_next,
            np.full(9, 1 / 9),
            a_next,
        )
        deltas.append(d)
        qflat[t * 9 + actions[t]] += d * etas[t]
        if terminal:
            apply_traces(qflat, idx, eta, dec, tail, count, d_old)
        else:
            tail, count = update_and_decay(
                qflat, idx, eta, dec, tail, count, d_old, t * 9 + actions[t], etas[t], decay, 0.0
            )
    g0 = math.fsum(payoffs)
    scale = 1e-9 * (1 + sum(abs(x) for x in payoffs) + np.abs(q0).max())
    assert abs(math.fsum(deltas) - (g0 - q0[0, actions[0]])) < scale
    for k in range(n):
        g_k = math.fsum(payoffs[k:])
        expected = q0[k, actions[k]] + etas[k] * (g_k - q0[k, actions[k]])
        assert abs(q[k, actions[k]] - expected) < scale * 10


_probs9 = st.lists(st.floats(0.0, 1.0), min_size=9, max_size=9).filter(lambda p: sum(p) > 0.1)


@settings(max_examples=200, deadline=None)
@given(
    r=_value,
    gamma=st.floats(0, 1),
    q_t=_values9,
    q_next=_values9,
    w_t=_probs9,
    w_next=_probs9,
    a_t=st.integers(0, 8),
    a_next=st.integers(0, 8),
    terminal=st.booleans(),
)
def test_compiled_rules_equal_reference_rules(
    r, gamma, q_t, q_next, w_t, w_next, a_t, a_next, terminal
):
    """Every compiled rule returns the same (delta_new, delta_old, decay) as the independent
    plain-Python ``reference.py_rule`` on arbitrary values and probabilities (the reference
    ignores the decay at the end of a trial only where the compiled one may differ: there
    it is never used)."""
    p_t = [w / sum(w_t) for w in w_t]
    p_next = [w / sum(w_next) for w in w_next]
    q_exp = 0.0
    for p, q in zip(p_t, q_t, strict=True):
        q_exp += p * q
    for name in RULES:
        got = td_errors_py(
            name, r, gamma, terminal, q_t[a_t], max(q_t), q_exp, q_next, p_next, a_next
        )
        want = py_rule(name, r, gamma, terminal, q_t, p_t, a_t, q_next, p_next, a_next)
        assert got[0] == want[0] and got[1] == want[1], name
        if not terminal:
            assert got[2] == want[2], name
