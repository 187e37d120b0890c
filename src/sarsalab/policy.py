"""Action selection: Boltzmann exploration and its limits, as compiled kernels.

Eq. 4.1 is printed as exp(-Q/T), from Barto et al.'s cost-minimising setting; here payoffs
are maximised (NOTES.md erratum), so ``P(a|x) = exp(Q(x,a)/T) / sum_b exp(Q(x,b)/T)``,
computed stably by subtracting the maximum first.

Every selector fills ``p_out`` with the probabilities it sampled from, because the
summation rules need ``P(a|x_{t+1})``.
"""

from __future__ import annotations

import math

from numba import njit

from sarsalab import _rng

#: the one table of behaviour-policy ids, for every learner family (each accepts a subset)
BOLTZMANN, EPSILON_GREEDY, GREEDY, UNIFORM = 0, 1, 2, 3
POLICIES = {"boltzmann": BOLTZMANN, "epsilon-greedy": EPSILON_GREEDY, "greedy": GREEDY,
            "uniform": UNIFORM}  # fmt: skip
#: the race track's tabular learners (:func:`select`; uniform: a fixed behaviour policy for
#: the policy-evaluation checks)
TABULAR_POLICIES = ("boltzmann", "uniform", "greedy")
#: the step-wise agents (:mod:`sarsalab.agents`)
AGENT_POLICIES = ("boltzmann", "epsilon-greedy", "greedy")


# exp(-37) < 2**-53: a weight that small cannot change a sum that contains the maximum's 1.0
# by more than the last bit, so it is not worth an exp() call (the costliest part of a step)
_NEGLIGIBLE = -37.0


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def boltzmann(q, temperature, rng, p_out, n):
    """Sample from ``P(a) ∝ exp((q_a - max q) / T)``; probabilities go to ``p_out``.

    Weights below ``exp(-37)`` relative to the largest are taken as 0 (see _NEGLIGIBLE).
    """
    m = q[0]
    for i in range(1, n):
        if q[i] > m:
            m = q[i]
    inv_t = 1.0 / temperature
    total = 0.0
    for i in range(n):
        x = (q[i] - m) * inv_t
        w = math.exp(x) if x > _NEGLIGIBLE else 0.0
        p_out[i] = w
        total += w
    u = _rng.uniform(rng) * total
    # the first i whose cumulative weight exceeds u, counted without a branch: the sums do
    # not decrease, so it is the number of sums not above u (a random action's branch would
    # be mispredicted about every other step)
    a = 0
    acc = 0.0
    for i in range(n):
        acc += p_out[i]
        a += acc <= u
    a = min(a, n - 1)
    inv = 1.0 / total
    for i in range(n):
        p_out[i] *= inv
    return a


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def greedy(q, rng, p_out, n):
    """An action of maximal value, ties broken uniformly at random; ``p_out`` is the greedy
    distribution (``1/k`` on each of the ``k`` tied maxima)."""
    m = q[0]
    for i in range(1, n):
        if q[i] > m:
            m = q[i]
    k = 0
    for i in range(n):
        if q[i] == m:
            k += 1
    pick = 0 if k == 1 else _rng.randint(rng, k)
    a = 0
    j = 0
    for i in range(n):
        if q[i] == m:
            p_out[i] = 1.0 / k
            if j == pick:
                a = i
            j += 1
        else:
            p_out[i] = 0.0
    return a


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def uniform(q, rng, p_out, n):
    """A uniformly random action (a fixed behaviour policy, for policy-evaluation checks)."""
    for i in range(n):
        p_out[i] = 1.0 / n
    return _rng.randint(rng, n)


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def epsilon_greedy(q, epsilon, rng, p_out, n):
    """With probability ``epsilon`` a uniformly random action, else a greedy one (ties
    broken at random); ``p_out`` the resulting distribution."""
    a = greedy(q, rng, p_out, n)
    if epsilon > 0.0:
        for i in range(n):
            p_out[i] = (1.0 - epsilon) * p_out[i] + epsilon / n
        if _rng.uniform(rng) < epsilon:
            a = _rng.randint(rng, n)
    return a


@njit(cache=True, inline="always", error_model="numpy")
def select(policy, q, temperature, rng, p_out, n):
    """Dispatch on the id of one of :data:`TABULAR_POLICIES`; ``n`` actions (a constant
    where the caller knows it, so that the loops over actions unroll)."""
    if policy == BOLTZMANN:
        return boltzmann(q, temperature, rng, p_out, n)
    if policy == GREEDY:
        return greedy(q, rng, p_out, n)
    return uniform(q, rng, p_out, n)


@njit(cache=True, inline="always", error_model="numpy")
def next_temperature(t, t_min, beta):
    """Appendix A.1, eq. A.2: ``T_{k+1} = T_min + beta (T_k - T_min)``, once per step k."""
    return t_min + beta * (t - t_min)
