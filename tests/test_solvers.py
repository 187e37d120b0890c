"""Tests for sarsalab.solvers: value iteration and policy evaluation on the race track.

Optimal trial lengths are computed by hand on one-row corridors; on the small track the
Bellman optimality residual is recomputed in plain Python from ``Track.outcomes``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import TINY_TEXT
from sarsalab.envs.racetrack import Track
from sarsalab.reference.racetrack import FINISH, RESTART, PyRaceTrack
from sarsalab.solvers import policy_evaluation, value_iteration

CORRIDOR = "S..F\n"  # x = 0 start, x = 1, 2 track, x = 3 finish


@pytest.mark.parametrize("p", [0.0, 0.1, 0.3])
def test_corridor_optimal_steps_by_hand(p):
    """``S..F`` with slip p, max_speed >= 2.  Any a_y != 0 or a_x = -1 leaves the one-row
    grid (restart); so from (0, v=0) the only progress is a_x = +1:

    * (2, v=1): v=1 or 2 both reach x=3 -> V = -1;
    * (1, v=1): +1 gives v=2, path x=2, x=3 'F' (finish) with prob 1-p; the slip keeps v=1
      -> (2, 1), one more step: E = 1 + p (holding v=1 costs 2);
    * (0, v=0): +1 reaches (1, 1) with prob 1-p, else stays: E = 1 + (1-p)(1+p) + p E,
      so E* = 1/(1-p) + 1 + p  (= 2 with p = 0).

    Fails if the solver's model (slip, path test, finish) or its backup is wrong.
    """
    tr = Track.from_text(CORRIDOR, "corridor", max_speed=8, slip=p)
    sol = value_iteration(tr)
    assert sol.converged
    assert math.isclose(sol.expected_steps, 1 / (1 - p) + 1 + p, abs_tol=1e-9)
    assert math.isclose(sol.v[tr.state_index(1, 0, 1, 0)], -(1 + p), abs_tol=1e-9)
    assert math.isclose(sol.v[tr.state_index(2, 0, 1, 0)], -1.0, abs_tol=1e-9)


@pytest.mark.parametrize("p", [0.0, 0.1])
def test_corridor_with_speed_limit_one(p):
    """The same corridor with max_speed=1: (1, v=1) can no longer speed up (+1 clips to
    v=1), so it takes 2 more steps whatever happens: E* = 1/(1-p) + 2 (= 3 with p = 0)."""
    tr = Track.from_text(CORRIDOR, "corridor", max_speed=1, slip=p)
    assert math.isclose(value_iteration(tr).expected_steps, 1 / (1 - p) + 2, abs_tol=1e-9)


def _python_backup(tr: Track, v: np.ndarray) -> np.ndarray:
    """``max_a sum_x' P(x'|x,a) [-1 + V(x')]`` for every state, from ``Track.outcomes``."""
    out = np.empty(tr.n_states)
    for s in range(tr.n_states):
        best = -math.inf
        for a in range(9):
            q = sum(p * (r + (0.0 if nxt is None else v[nxt])) for p, nxt, r in tr.outcomes(s, a))
            best = max(best, q)
        out[s] = best
    return out


def test_bellman_residual_on_small_track(small):
    """V* from value iteration satisfies the Bellman optimality equation on the small track:
    the backup recomputed in Python from the model differs from V* by < 1e-8 everywhere,
    and Q* is the one-step look-ahead of V*."""
    sol = value_iteration(small)
    assert sol.converged
    backup = _python_backup(small, sol.v)
    assert np.abs(backup - sol.v).max() < 1e-8
    assert np.abs(sol.q.max(axis=1) - sol.v).max() < 1e-8
    assert math.isclose(sol.expected_steps, -sol.v[small.start_states].mean())
    print(f"\nsmall track: optimal expected trial length {sol.expected_steps:.6f}")


def test_policy_evaluation_of_greedy_policy_is_optimal(small):
    """Evaluating the deterministic greedy policy of Q* gives back V* (within 1e-7): the
    greedy policy of the optimal values is optimal (and proper, since every step costs)."""
    sol = value_iteration(small)
    pi = np.zeros((small.n_states, 9))
    pi[np.arange(small.n_states), sol.q.argmax(axis=1)] = 1.0
    ev = policy_evaluation(small, pi)
    assert ev.converged
    assert np.abs(ev.v - sol.v).max() < 1e-7
    assert math.isclose(ev.expected_steps, sol.expected_steps, abs_tol=1e-7)


def test_policy_evaluation_satisfies_its_bellman_equation(tiny):
    """V^pi of the uniform policy on the tiny track solves V = sum_a pi(a) Q^pi(x, a), with
    Q^pi recomputed in Python from the model, and V^pi <= V*."""
    pi = np.full((tiny.n_states, 9), 1 / 9)
    ev = policy_evaluation(tiny, pi)
    for s in range(tiny.n_states):
        for a in range(9):
            q = sum(p * (r + (0.0 if n is None else ev.v[n])) for p, n, r in tiny.outcomes(s, a))
            assert math.isclose(q, ev.q[s, a], abs_tol=1e-8)
    assert np.abs(ev.q.mean(axis=1) - ev.v).max() < 1e-8
    assert (ev.v <= value_iteration(tiny).v + 1e-9).all()


def test_value_iteration_matches_reference_model_iteration(tiny):
    """Value iteration on the tiny track equals a plain-Python value iteration over the
    reference dynamics (PyRaceTrack.move, restart uniform over the start cells)."""
    env = PyRaceTrack.from_text(TINY_TEXT, max_speed=2, slip=tiny.slip)
    model = env.transitions()
    states = list(model)
    starts = [(x, y, 0, 0) for (x, y) in env.starts]
    v = dict.fromkeys(states, 0.0)
    for _ in range(10_000):
        restart = sum(v[s] for s in starts) / len(starts)

        def value(out, restart=restart):
            if out == FINISH:
                return 0.0
            return restart if out == RESTART else v[out]

        change = 0.0
        for s in states:
            row = model[s]
            best = max(
                (1 - env.slip) * (-1 + value(row[a])) + env.slip * (-1 + value(row[4]))
                for a in range(9)
            )
            change = max(change, abs(best - v[s]))
            v[s] = best
        if change < 1e-12:
            break
    sol = value_iteration(tiny)
    for s, t in enumerate(tiny.decode_all().tolist()):
        assert math.isclose(sol.v[s], v[tuple(t)], abs_tol=1e-8)


def test_unconverged_solution_is_flagged(small):
    """A sweep budget too small to converge is reported as not converged."""
    sol = value_iteration(small, max_sweeps=3)
    assert not sol.converged


def test_unconverged_solution_reports_the_sweeps_done(small):
    """Solution.sweeps is the number of sweeps performed: max_sweeps when it did not
    converge."""
    assert value_iteration(small, max_sweeps=3).sweeps == 3
