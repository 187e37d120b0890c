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

Arguments common to every rule, all plain numbers (so that a rule cannot assume anything
about where they come from, and costs nothing to call from compiled code):

``r``: the payoff ``r_t``; ``gamma``: the discount; ``terminal``: the trial ended at
``t + 1``; ``q_sel``: ``Q(x_t, a_t)``; ``q_max``: ``max_a Q(x_t, a)``; ``q_exp``:
``sum_a P(a|x_t) Q(x_t, a)``; ``next_sel``: ``Q(x_{t+1}, a_{t+1})``, the value of the
action selected at ``x_{t+1}``; ``next_max``: ``max_a Q(x_{t+1}, a)``; ``next_exp``:
``sum_a P(a|x_{t+1}) Q(x_{t+1}, a)`` under the behaviour policy; ``next_p``:
``P(a_{t+1}|x_{t+1})``.  An action is greedy when its value equals the maximum (ties
count as greedy).  :func:`next_summary` computes the ``next_*`` numbers from a row of
action values and probabilities.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# ---------------------------------------------------------------------------------------------
# the rules, as the thesis names them


@njit(cache=True, inline="always", error_model="numpy")
def one_step_q(r, gamma, terminal, q_sel, q_max, q_exp, next_sel, next_max, next_exp, next_p):
    """One-step Q-learning (Watkins 1989), eq. 2.21.

    ``delta = r_t + gamma max_a Q(x_{t+1}, a) - Q_t``; no traces (``decay = 0``): any of
    the max rules with lambda = 0.
    """
    d = (r if terminal else r + gamma * next_max) - q_sel
    return d, d, 0.0


@njit(cache=True, inline="always", error_model="numpy")
def standard_q(r, gamma, terminal, q_sel, q_max, q_exp, next_sel, next_max, next_exp, next_p):
    """Standard Q-learning (Watkins), eq. 2.22 with gamma_{t+1} per eq. 2.24.

    ``delta = r_t + gamma max_a Q(x_{t+1}, a) - Q_t``.  When the action taken at ``t+1``
    is not greedy the earlier eligibilities are cut: ``gamma_{t+1} = 0`` (eq. 2.24),
    otherwise ``gamma_{t+1} = gamma``.
    """
    if terminal:
        d = r - q_sel
        return d, d, 0.0
    d = r + gamma * next_max - q_sel
    return d, d, gamma if next_sel >= next_max else 0.0


@njit(cache=True, inline="always", error_model="numpy")
def fixed_q(r, gamma, terminal, q_sel, q_max, q_exp, next_sel, next_max, next_exp, next_p):
    """Fixed Q-learning, section 2.2.6: standard Q's error, traces never cut (gamma_t = gamma)."""
    d = (r if terminal else r + gamma * next_max) - q_sel
    return d, d, gamma


@njit(cache=True, inline="always", error_model="numpy")
def modified_q(r, gamma, terminal, q_sel, q_max, q_exp, next_sel, next_max, next_exp, next_p):
    """Modified Q-Learning (SARSA(lambda)), eq. 2.25.

    ``delta = r_t + gamma Q(x_{t+1}, a_{t+1}) - Q_t`` with ``gamma_t = gamma``: the TD errors
    sum to the return whatever actions are taken.
    """
    d = (r if terminal else r + gamma * next_sel) - q_sel
    return d, d, gamma


@njit(cache=True, inline="always", error_model="numpy")
def summation_q(r, gamma, terminal, q_sel, q_max, q_exp, next_sel, next_max, next_exp, next_p):
    """Summation Q-Learning, eqs. 2.28-2.29.

    ``delta = r_t + gamma sum_a P(a|x_{t+1}) Q(x_{t+1}, a) - Q_t`` with
    ``gamma_{t+1} = gamma P(a_{t+1}|x_{t+1})`` (eq. 2.27), so that the errors sum correctly.
    """
    if terminal:
        d = r - q_sel
        return d, d, 0.0
    d = r + gamma * next_exp - q_sel
    return d, d, gamma * next_p


@njit(cache=True, inline="always", error_model="numpy")
def fixed_summation_q(
    r, gamma, terminal, q_sel, q_max, q_exp, next_sel, next_max, next_exp, next_p
):
    """Fixed Summation Q-Learning, section 2.2.6: the summation error with
    ``e_t = gamma lambda e_{t-1} + grad Q_t`` (P(a_t|x_t) left out of the trace)."""
    d = (r if terminal else r + gamma * next_exp) - q_sel
    return d, d, gamma


@njit(cache=True, inline="always", error_model="numpy")
def q_lambda(r, gamma, terminal, q_sel, q_max, q_exp, next_sel, next_max, next_exp, next_p):
    """Q(lambda) of Peng and Williams (1994), eqs. 2.30-2.32, on-line form of fig. 3.4.

    The newest gradient gets the one-step error ``r_t + gamma max Q_{t+1} - Q_t``; the older
    traces get the difference of successive greedy predictions
    ``r_t + gamma max Q_{t+1} - max_a Q(x_t, a)``; traces decay by ``gamma lambda``.
    (Eq. 2.31 applies the second error to an ``e_{t-1}`` that, by eq. 2.32, still holds
    ``grad Q_{t-1}`` at weight 1; eq. 2.30 and fig. 3.4 weight it by ``gamma lambda``, and
    so does this code.)
    """
    target = r if terminal else r + gamma * next_max
    return target - q_sel, target - q_max, gamma


@njit(cache=True, inline="always", error_model="numpy")
def summation_q_lambda(
    r, gamma, terminal, q_sel, q_max, q_exp, next_sel, next_max, next_exp, next_p
):
    """Summation Q(lambda), eqs. 2.36-2.37 (with the erratum: grad Q_t, not grad Q_k).

    As Q(lambda) with the probability-weighted sums in place of the maxima: newest gradient
    ``r_t + gamma sum_a P Q_{t+1} - Q_t``, older traces
    ``r_t + gamma sum_a P Q_{t+1} - sum_a P(a|x_t) Q(x_t, a)``, decay ``gamma lambda``.
    """
    target = r if terminal else r + gamma * next_exp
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


def rule_id(name: str) -> int:
    """The numeric id of a rule name, or a ValueError listing the valid names."""
    try:
        return RULES[name][0]
    except KeyError:
        raise ValueError(
            f"unknown rule {name!r}; valid rules are: {', '.join(RULES)}"
            + (" (and 'rtdp' where a model is available)" if name != "rtdp" else "")
        ) from None


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def td_errors(rule, r, gamma, terminal, q_sel, q_max, q_exp, next_sel, next_max, next_exp, next_p):
    """Dispatch to the rule with id ``rule``; returns ``(delta_new, delta_old, decay)``.

    A chain of integer tests: the rule is constant within a run, so the branch is free.
    """
    if rule == MODIFIED:
        return modified_q(
            r, gamma, terminal, q_sel, q_max, q_exp, next_sel, next_max, next_exp, next_p
        )
    if rule == STANDARD:
        return standard_q(
            r, gamma, terminal, q_sel, q_max, q_exp, next_sel, next_max, next_exp, next_p
        )
    if rule == FIXED:
        return fixed_q(
            r, gamma, terminal, q_sel, q_max, q_exp, next_sel, next_max, next_exp, next_p
        )
    if rule == ONE_STEP:
        return one_step_q(
            r, gamma, terminal, q_sel, q_max, q_exp, next_sel, next_max, next_exp, next_p
        )
    if rule == SUMMATION:
        return summation_q(
            r, gamma, terminal, q_sel, q_max, q_exp, next_sel, next_max, next_exp, next_p
        )
    if rule == FIXED_SUMMATION:
        return fixed_summation_q(
            r, gamma, terminal, q_sel, q_max, q_exp, next_sel, next_max, next_exp, next_p
        )
    if rule == Q_LAMBDA:
        return q_lambda(
            r, gamma, terminal, q_sel, q_max, q_exp, next_sel, next_max, next_exp, next_p
        )
    return summation_q_lambda(
        r, gamma, terminal, q_sel, q_max, q_exp, next_sel, next_max, next_exp, next_p
    )


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def row_errors(rule, r, gamma, terminal, q_t, p_t, a, q_n, p_n, a2, n):
    """:func:`td_errors` of the transition ``(x_t, a) -> r -> (x_{t+1}, a2)`` from the rows
    of ``n`` action values and selection probabilities at both states (``q_t, p_t`` and
    ``q_n, p_n``; those at ``x_{t+1}`` are not read when ``terminal``).

    The numbers each rule receives, computed the way every learner computes them (the
    maxima first largest, the expectations summed in action order), and only those some
    rule needs: the expectation at ``x_{t+1}`` for the summation rules, the maximum at
    ``x_t`` for Q(lambda), the expectation at ``x_t`` for Summation Q(lambda).
    """
    next_sel = 0.0
    next_max = 0.0
    next_exp = 0.0
    next_p = 0.0
    if not terminal:
        next_sel = q_n[a2]
        next_p = p_n[a2]
        next_max = q_n[0]
        for i in range(1, n):
            if q_n[i] > next_max:
                next_max = q_n[i]
        if rule == SUMMATION or rule == FIXED_SUMMATION or rule == SUMMATION_Q_LAMBDA:
            for i in range(n):
                next_exp += p_n[i] * q_n[i]
    q_sel = q_t[a]
    q_max = q_t[0]
    q_exp = 0.0
    if rule == Q_LAMBDA:
        for i in range(1, n):
            if q_t[i] > q_max:
                q_max = q_t[i]
    elif rule == SUMMATION_Q_LAMBDA:
        for i in range(n):
            q_exp += p_t[i] * q_t[i]
    return td_errors(
        rule, r, gamma, terminal, q_sel, q_max, q_exp, next_sel, next_max, next_exp, next_p
    )


# ---------------------------------------------------------------------------------------------
# the lambda-return of backward replay (section 3.2.2)


@njit(cache=True, inline="always", error_model="numpy")
def lambda_return_step(r, discount, bootstrap, lam, g_next):
    """One step of backward replay's recursion, eq. 3.16 with a per-step discount::

        G_t = r_t + gamma_t [(1 - lambda) v_{t+1} + lambda G_{t+1}]

    ``bootstrap`` is ``v_{t+1}``: ``max_a Q_{t+1}`` for Lin's Q(lambda), the selected
    action's ``Q_{t+1}`` for Modified Q (the max dropped, section 3.2.2); standard Q passes
    ``lam = 0`` after a non-greedy action.  ``discount`` is ``gamma_t`` (0 past the end of
    a trial)."""
    return r + discount * ((1.0 - lam) * bootstrap + lam * g_next)


@njit(cache=True, error_model="numpy")
def lambda_returns(rewards, discounts, bootstraps, lam, out):
    """Every ``G_t`` of a stored sequence by eq. 3.16's recursion, last step first, into
    ``out`` (and returned): ``bootstraps[t]`` is the value of the state after step ``t``,
    and the recursion starts from it, ``G_n = v_n`` (the return beyond the stored steps is
    the bootstrap itself).  With every discount 1 and lambda 1 this is the sum of the
    rewards plus the last bootstrap; with lambda 0 it is the one-step target."""
    n = rewards.shape[0]
    g = bootstraps[n - 1] if n else 0.0
    for t in range(n - 1, -1, -1):
        g = lambda_return_step(rewards[t], discounts[t], bootstraps[t], lam, g)
        out[t] = g
    return out


def next_summary(q_next, p_next, a_next: int) -> tuple[float, float, float, float]:
    """``(next_sel, next_max, next_exp, next_p)`` of a row of action values and
    probabilities at ``x_{t+1}`` and the action selected there."""
    q = np.asarray(q_next, dtype=np.float64)
    p = np.asarray(p_next, dtype=np.float64)
    exp = 0.0
    for i in range(len(q)):  # the same order of summation as the compiled loop
        exp += p[i] * q[i]
    return float(q[a_next]), float(q.max()), exp, float(p[a_next])


def td_errors_py(name: str, r, gamma, terminal, q_sel, q_max, q_exp, q_next, p_next, a_next):
    """Call a rule by name from Python, with the row of action values ``q_next`` and
    probabilities ``p_next`` at ``x_{t+1}`` and the selected action ``a_next``."""
    fn = RULES[name][1]
    return fn(
        float(r), float(gamma), bool(terminal), float(q_sel), float(q_max), float(q_exp),
        *next_summary(q_next, p_next, a_next),
    )  # fmt: skip
