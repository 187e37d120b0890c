"""Exact solutions of the race track's model: value iteration and policy evaluation.

They give the floor every race-track curve is measured against (the optimal expected trial
length from the start line, start cell uniform) and the exact ``Q^pi`` that the tests
compare learners with.  Both sweep in place (Gauss-Seidel) over the compiled transition
table; the restart outcome is valued at the mean of V over the start states (zero
velocity), refreshed after every sweep.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from sarsalab.envs.racetrack import Track, load_track


@njit(cache=True)
def _backup(table, slip, v, restart_v, s, a, gamma=1.0):
    total = 0.0
    for k in range(2):
        p = (1.0 - slip) if k == 0 else slip
        if p == 0.0:
            continue
        nxt = table[s, a if k == 0 else 4]
        if nxt >= 0:
            val = v[nxt]
        elif nxt == -1:
            val = 0.0
        else:
            val = restart_v
        total += p * (-1.0 + gamma * val)
    return total


@njit(cache=True)
def _value_iteration(table, start_states, slip, v, tol, max_sweeps):
    n = v.shape[0]
    for sweep in range(max_sweeps):
        restart_v = 0.0
        for j in range(start_states.shape[0]):
            restart_v += v[start_states[j]]
        restart_v /= start_states.shape[0]
        change = 0.0
        for s in range(n):
            best = -1e300
            for a in range(9):
                b = _backup(table, slip, v, restart_v, s, a)
                if b > best:
                    best = b
            d = abs(best - v[s])
            if d > change:
                change = d
            v[s] = best
        if change < tol:
            return sweep + 1, True
    return max_sweeps, False


@njit(cache=True)
def _policy_evaluation(table, start_states, slip, pi, v, tol, max_sweeps):
    n = v.shape[0]
    for sweep in range(max_sweeps):
        restart_v = 0.0
        for j in range(start_states.shape[0]):
            restart_v += v[start_states[j]]
        restart_v /= start_states.shape[0]
        change = 0.0
        for s in range(n):
            val = 0.0
            for a in range(9):
                if pi[s, a] != 0.0:
                    val += pi[s, a] * _backup(table, slip, v, restart_v, s, a)
            d = abs(val - v[s])
            if d > change:
                change = d
            v[s] = val
        if change < tol:
            return sweep + 1, True
    return max_sweeps, False


@njit(cache=True)
def q_from_v(table, start_states, slip, v, q, gamma=1.0):
    """``Q(s, a)``: the one-step look-ahead of ``V`` with the model."""
    restart_v = 0.0
    for j in range(start_states.shape[0]):
        restart_v += v[start_states[j]]
    restart_v /= start_states.shape[0]
    for s in range(v.shape[0]):
        for a in range(9):
            q[s, a] = _backup(table, slip, v, restart_v, s, a, gamma)


@dataclass
class Solution:
    """``v`` and ``q`` over state indices; ``start_value`` is the mean of V over the start
    line, so ``expected_steps = -start_value`` (every step pays -1, gamma = 1)."""

    v: np.ndarray
    q: np.ndarray
    sweeps: int
    converged: bool

    start_value: float = 0.0

    @property
    def expected_steps(self) -> float:
        return -self.start_value


def _finish(tr: Track, v: np.ndarray, result: tuple[int, bool]) -> Solution:
    q = np.empty((tr.n_states, 9))
    q_from_v(tr.table, tr.start_states, tr.slip, v, q)
    sweeps, converged = result
    return Solution(v, q, int(sweeps), bool(converged), float(v[tr.start_states].mean()))


def value_iteration(track: str | Track, *, tol: float = 1e-10, max_sweeps: int = 100_000):
    """Optimal values ``V*`` and ``Q*`` of the track; ``.expected_steps`` is the floor."""
    tr = load_track(track)
    v = np.zeros(tr.n_states)
    sweeps = _value_iteration(tr.table, tr.start_states, tr.slip, v, tol, max_sweeps)
    return _finish(tr, v, sweeps)


def policy_evaluation(
    track: str | Track, policy: np.ndarray, *, tol: float = 1e-10, max_sweeps: int = 1_000_000
) -> Solution:
    """``V^pi`` and ``Q^pi`` of a fixed stochastic policy ``policy[s, a] = pi(a|s)``."""
    tr = load_track(track)
    pi = np.ascontiguousarray(policy, dtype=np.float64)
    if pi.shape != (tr.n_states, 9):
        raise ValueError(f"policy must have shape {(tr.n_states, 9)}, got {pi.shape}")
    if not np.allclose(pi.sum(axis=1), 1.0) or (pi < 0).any():
        raise ValueError("every row of policy must be a probability distribution")
    v = np.zeros(tr.n_states)
    sweeps = _policy_evaluation(tr.table, tr.start_states, tr.slip, pi, v, tol, max_sweeps)
    return _finish(tr, v, sweeps)


def optimal_expected_steps(track: str | Track) -> float:
    """The floor: optimal expected trial length from the start line (start cell uniform)."""
    return value_iteration(track).expected_steps
