"""The Q-learning update rules of thesis chapter 2, each as a TD error and a trace decay.

Section 2.1 is the spine of the thesis and of this module.  Every rule is a choice of the
TD error and of the per-step trace decay ``gamma_t`` (with ``lambda`` constant), eqs.
2.9-2.10::

    e_t = gamma_t * lambda * e_{t-1} + eta_t * grad P_t        Delta w_t = delta_t * e_t

Two rules (Q(lambda) and Summation Q(lambda)) use two errors per step: one for the newest
gradient and one for the older traces (eqs. 2.31 and 2.36-2.37, on-line form of fig. 3.4).
To cover both shapes with one interface, every rule function here returns three numbers
for the transition ``(x_t, a_t) -> r_t -> (x_{t+1}, a_{t+1})``:

``delta_new``
    the error applied to the newest gradient, ``eta_t * grad Q_t``;
``delta_old``
    the error applied to the older, already decayed traces (equal to ``delta_new`` for the
    single-error rules);
``decay``
    ``gamma_{t+1}``: the factor that, times ``lambda``, decays the traces before the gradient
    of ``Q_{t+1}`` is added.

An approximator (``sarsalab.approx``) then applies::

    w     += delta_new * g_t + delta_old * e_old
    e_old  = decay * lambda * (e_old + g_t)          # g_t = eta_t * grad Q_t

which is eqs. 2.9-2.10 for the single-error rules and fig. 3.4 for the two-error ones.
The rules see only numbers (the selected value, the action values and probabilities at
``x_{t+1}``), never a table or a network, so the same functions drive the lookup tables of
chapter 2 and the MLPs of chapters 3-4.  At the end of a trial there is no bootstrap term:
the final state's value is 0 (section 2.1, 'Finite Trial Length').

Arguments common to every rule:

``r``: the payoff ``r_t``; ``gamma``: the discount; ``terminal``: the trial ended at
``t + 1``; ``q_sel``: ``Q(x_t, a_t)``; ``q_max``: ``max_a Q(x_t, a)``; ``q_exp``:
``sum_a P(a|x_t) Q(x_t, a)``; ``q_next``: the action values at ``x_{t+1}``; ``p_next``:
the action probabilities at ``x_{t+1}`` under the behaviour policy; ``a_next``: the action
selected at ``x_{t+1}``.  An action is greedy when its value equals the maximum (ties
count as greedy).
"""

from __future__ import annotations

import numpy as np
from numba import njit

# ---------------------------------------------------------------------------------------------
# helpers on the values at x_{t+1}


@njit(cache=True, inline="always", error_model="numpy")
def _max(q):
    m = q[0]
    for i in range(1, q.shape[0]):
        if q[i] > m:
            m = q[i]
    return m


@njit(cache=True, inline="always", error_model="numpy")
def _expect(p, q):
    s = 0.0
    for i in range(q.shape[0]):
        s += p[i] * q[i]
    return s


# ---------------------------------------------------------------------------------------------
# the rules, as the thesis names them


@njit(cache=True, inline="always", error_model="numpy")
def one_step_q(r, gamma, terminal, q_sel, q_max, q_exp, q_next, p_next, a_next):
    """One-step Q-learning (Watkins 1989), eq. 2.21.

    ``delta = r_t + gamma max_a Q(x_{t+1}, a) - Q_t``; no traces (``decay = 0``): any of
    the max rules with lambda = 0.
    """
    target = r if terminal else r + gamma * _max(q_next)
    d = target - q_sel
    return d, d, 0.0


@njit(cache=True, inline="always", error_model="numpy")
def standard_q(r, gamma, terminal, q_sel, q_max, q_exp, q_next, p_next, a_next):
    """Standard Q-learning (Watkins), eq. 2.22 with gamma_{t+1} per eq. 2.24.

    ``delta = r_t + gamma max_a Q(x_{t+1}, a) - Q_t``.  When the action taken at ``t+1``
    is not greedy the earlier eligibilities are cut: ``gamma_{t+1} = 0`` (eq. 2.24),
    otherwise ``gamma_{t+1} = gamma``.
    """
    if terminal:
        d = r - q_sel
        return d, d, 0.0
    m = _max(q_next)
    d = r + gamma * m - q_sel
    return d, d, gamma if q_next[a_next] >= m else 0.0


@njit(cache=True, inline="always", error_model="numpy")
def fixed_q(r, gamma, terminal, q_sel, q_max, q_exp, q_next, p_next, a_next):
    """Fixed Q-learning, section 2.2.6: standard Q's error, traces never cut (gamma_t = gamma)."""
    target = r if terminal else r + gamma * _max(q_next)
    d = target - q_sel
    return d, d, gamma


@njit(cache=True, inline="always", error_model="numpy")
def modified_q(r, gamma, terminal, q_sel, q_max, q_exp, q_next, p_next, a_next):
    """Modified Q-Learning (SARSA(lambda)), eq. 2.25.

    ``delta = r_t + gamma Q(x_{t+1}, a_{t+1}) - Q_t`` with ``gamma_t = gamma``: the TD errors
    sum to the return whatever actions are taken.
    """
    target = r if terminal else r + gamma * q_next[a_next]
    d = target - q_sel
    return d, d, gamma


@njit(cache=True, inline="always", error_model="numpy")
def summation_q(r, gamma, terminal, q_sel, q_max, q_exp, q_next, p_next, a_next):
    """Summation Q-Learning, eqs. 2.28-2.29.

    ``delta = r_t + gamma sum_a P(a|x_{t+1}) Q(x_{t+1}, a) - Q_t`` with
    ``gamma_{t+1} = gamma P(a_{t+1}|x_{t+1})`` (eq. 2.27), so that the errors sum correctly.
    """
    if terminal:
        d = r - q_sel
        return d, d, 0.0
    d = r + gamma * _expect(p_next, q_next) - q_sel
    return d, d, gamma * p_next[a_next]


@njit(cache=True, inline="always", error_model="numpy")
def fixed_summation_q(r, gamma, terminal, q_sel, q_max, q_exp, q_next, p_next, a_next):
    """Fixed Summation Q-Learning, section 2.2.6: the summation error with
    ``e_t = gamma lambda e_{t-1} + grad Q_t`` (P(a_t|x_t) left out of the trace)."""
    target = r if terminal else r + gamma * _expect(p_next, q_next)
    d = target - q_sel
    return d, d, gamma


@njit(cache=True, inline="always", error_model="numpy")
def q_lambda(r, gamma, terminal, q_sel, q_max, q_exp, q_next, p_next, a_next):
    """Q(lambda) of Peng and Williams (1994), eqs. 2.30-2.32, on-line form of fig. 3.4.

    The newest gradient gets the one-step error ``r_t + gamma max Q_{t+1} - Q_t``; the older
    traces get the difference of successive greedy predictions
    ``r_t + gamma max Q_{t+1} - max_a Q(x_t, a)``; traces decay by ``gamma lambda``.
    """
    target = r if terminal else r + gamma * _max(q_next)
    return target - q_sel, target - q_max, gamma


@njit(cache=True, inline="always", error_model="numpy")
def summation_q_lambda(r, gamma, terminal, q_sel, q_max, q_exp, q_next, p_next, a_next):
    """Summation Q(lambda), eqs. 2.36-2.37 (with the erratum: grad Q_t, not grad Q_k).

    As Q(lambda) with the probability-weighted sums in place of the maxima: newest gradient
    ``r_t + gamma sum_a P Q_{t+1} - Q_t``, older traces
    ``r_t + gamma sum_a P Q_{t+1} - sum_a P(a|x_t) Q(x_t, a)``, decay ``gamma lambda``.
    """
    target = r if terminal else r + gamma * _expect(p_next, q_next)
    return target - q_sel, target - q_exp, gamma


# ---------------------------------------------------------------------------------------------
# names and dispatch

ONE_STEP, STANDARD, FIXED, MODIFIED, SUMMATION, FIXED_SUMMATION, Q_LAMBDA, SUMMATION_Q_LAMBDA = (
    range(8)
)

#: command-line name -> (id, rule function, thesis name, equation)
RULES: dict[str, tuple[int, object, str, str]] = {
    "one-step": (ONE_STEP, one_step_q, "One-step Q-learning", "eq. 2.21"),
    "standard": (STANDARD, standard_q, "Standard Q-learning", "eqs. 2.22, 2.24"),
    "fixed": (FIXED, fixed_q, "Fixed Q-learning", "section 2.2.6"),
    "modified": (MODIFIED, modified_q, "Modified Q-Learning", "eq. 2.25"),
    "summation": (SUMMATION, summation_q, "Summation Q-Learning", "eqs. 2.28-2.29"),
    "fixed-summation": (
        FIXED_SUMMATION,
        fixed_summation_q,
        "Fixed Summation Q-Learning",
        "section 2.2.6",
    ),
    "q-lambda": (Q_LAMBDA, q_lambda, "Q(lambda)", "eqs. 2.31-2.32, fig. 3.4"),
    "summation-q-lambda": (
        SUMMATION_Q_LAMBDA,
        summation_q_lambda,
        "Summation Q(lambda)",
        "eqs. 2.36-2.37",
    ),
}

#: every name a user may give: the TD rules above plus the model-based comparison
ALL_METHODS = (*RULES, "rtdp")

#: rules whose error or decay needs the action probabilities at x_{t+1}
NEEDS_PROBS = frozenset({SUMMATION, FIXED_SUMMATION, SUMMATION_Q_LAMBDA})


def rule_id(name: str) -> int:
    """The numeric id of a rule name, or a ValueError listing the valid names."""
    try:
        return RULES[name][0]
    except KeyError:
        raise ValueError(
            f"unknown rule {name!r}; valid rules are: {', '.join(RULES)}"
            + (" (and 'rtdp' where a model is available)" if name != "rtdp" else "")
        ) from None


@njit(cache=True, inline="always", error_model="numpy")
def td_errors(rule, r, gamma, terminal, q_sel, q_max, q_exp, q_next, p_next, a_next):
    """Dispatch to the rule with id ``rule``; returns ``(delta_new, delta_old, decay)``.

    A chain of integer tests: the rule is constant within a run, so the branch is free.
    """
    if rule == MODIFIED:
        return modified_q(r, gamma, terminal, q_sel, q_max, q_exp, q_next, p_next, a_next)
    if rule == STANDARD:
        return standard_q(r, gamma, terminal, q_sel, q_max, q_exp, q_next, p_next, a_next)
    if rule == FIXED:
        return fixed_q(r, gamma, terminal, q_sel, q_max, q_exp, q_next, p_next, a_next)
    if rule == ONE_STEP:
        return one_step_q(r, gamma, terminal, q_sel, q_max, q_exp, q_next, p_next, a_next)
    if rule == SUMMATION:
        return summation_q(r, gamma, terminal, q_sel, q_max, q_exp, q_next, p_next, a_next)
    if rule == FIXED_SUMMATION:
        return fixed_summation_q(r, gamma, terminal, q_sel, q_max, q_exp, q_next, p_next, a_next)
    if rule == Q_LAMBDA:
        return q_lambda(r, gamma, terminal, q_sel, q_max, q_exp, q_next, p_next, a_next)
    return summation_q_lambda(r, gamma, terminal, q_sel, q_max, q_exp, q_next, p_next, a_next)


def td_errors_py(name: str, r, gamma, terminal, q_sel, q_max, q_exp, q_next, p_next, a_next):
    """Call a rule by name from Python (arrays converted to float64)."""
    fn = RULES[name][1]
    return fn(
        float(r),
        float(gamma),
        bool(terminal),
        float(q_sel),
        float(q_max),
        float(q_exp),
        np.asarray(q_next, dtype=np.float64),
        np.asarray(p_next, dtype=np.float64),
        int(a_next),
    )
