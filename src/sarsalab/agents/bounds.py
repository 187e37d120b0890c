"""Bounds for the unbounded dimensions of a Box observation, found by the library where the
user gives none (issue 26): a tile coder, an RBF lattice, a grid or the MLP's scaled inputs
need a finite box, and Gymnasium leaves some unbounded (CartPole-v1's velocities).  The
range a uniform-random policy's observations cover, widened; :func:`agent_for
<sarsalab.agents.spaces.agent_for>` uses them, ``train gym`` prints them with the options
that change them (``--low``, ``--high``), and a saved agent's features record them."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

#: uniform-random steps that find bounds for the unbounded dimensions of a Box observation
BOUNDS_STEPS = 2_000
#: how far those bounds are widened beyond what the random steps saw, as a share of the
#: range they saw, on each side: a learning agent goes where a random one does not (a
#: balanced pole moves slower than a falling one, a car driven up a hill faster)
BOUNDS_MARGIN = 0.5


def unbounded_dims(space) -> list[int]:
    """The dimensions of a flat Box where a bound is infinite."""
    lo = np.asarray(space.low, dtype=np.float64).reshape(-1)
    hi = np.asarray(space.high, dtype=np.float64).reshape(-1)
    return [i for i in range(lo.shape[0]) if not (np.isfinite(lo[i]) and np.isfinite(hi[i]))]


class Rollout(NamedTuple):
    """What a uniform-random policy saw (:func:`random_rollout`): every observation,
    flattened (``obs``, one row each, the resets' included), and per step its ``reward``
    and whether it ended the episode (``terminated``, a time-limit truncation not)."""

    obs: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray


def random_rollout(env, *, steps: int = BOUNDS_STEPS, seed: int = 0) -> Rollout:
    """``steps`` steps of a uniform-random policy on ``env`` (episodes reset with seeds
    ``seed``, ``seed + 1``, ...; actions from a generator of ``seed``, neither the space's
    nor the environment's own).  ``env`` is stepped: a caller that trains on it after
    resets it with its own seed (as :func:`~sarsalab.agents.fit` does)."""
    from gymnasium import spaces

    act = env.action_space
    rng = np.random.default_rng(seed)
    episode = seed
    obs, _ = env.reset(seed=episode)
    seen = [np.asarray(obs, dtype=np.float64).reshape(-1)]
    rewards, ends = [], []
    for _ in range(steps):
        if isinstance(act, spaces.Discrete):
            a = int(act.start + rng.integers(act.n))
        else:
            a = rng.uniform(act.low, act.high).astype(act.dtype)
        obs, r, terminated, truncated, _ = env.step(a)
        seen.append(np.asarray(obs, dtype=np.float64).reshape(-1))
        rewards.append(float(r))
        ends.append(bool(terminated))
        if terminated or truncated:
            episode += 1
            obs, _ = env.reset(seed=episode)
            seen.append(np.asarray(obs, dtype=np.float64).reshape(-1))
    return Rollout(np.array(seen), np.array(rewards), np.array(ends, dtype=bool))


def observed_bounds(env, *, steps: int = BOUNDS_STEPS, margin: float = BOUNDS_MARGIN,
                    seed: int = 0, rollout: Rollout | None = None,
                    ) -> tuple[np.ndarray, np.ndarray, list[int]]:  # fmt: skip
    """``(low, high, found)`` for ``env``'s flat Box observation: the space's bounds where
    they are finite; in each dimension ``found`` where one is not, the range of the
    observations of ``rollout`` (default: :func:`random_rollout` of ``steps`` and ``seed``,
    made only when a dimension is unbounded), widened by ``margin`` of it on each side (a
    dimension that never moved: +-1 around its value)."""
    obs_space = env.observation_space
    lo = np.asarray(obs_space.low, dtype=np.float64).reshape(-1).copy()
    hi = np.asarray(obs_space.high, dtype=np.float64).reshape(-1).copy()
    found = unbounded_dims(obs_space)
    if not found:
        return lo, hi, found
    x = (random_rollout(env, steps=steps, seed=seed) if rollout is None else rollout).obs
    for i in found:
        a, b = float(x[:, i].min()), float(x[:, i].max())
        pad = margin * (b - a) if b > a else 1.0
        if not np.isfinite(lo[i]):
            lo[i] = a - pad
        if not np.isfinite(hi[i]):
            hi[i] = b + pad
    return lo, hi, found


def found_why(found: list[int]) -> str:
    """How the bounds of the unbounded dimensions ``found`` were found, in words."""
    return (
        f"dimension(s) {found} unbounded: {BOUNDS_STEPS:,} uniform-random steps, widened by "
        f"{BOUNDS_MARGIN:g} of their range on each side"
    )


def found_text(low, high, found: list[int]) -> str:
    """The found bounds in one line, with the options that give others (``train gym``'s
    ``bounds_found``)."""
    return (
        f"{found_why(found)}, give low "
        f"{[round(float(low[i]), 3) for i in found]} high "
        f"{[round(float(high[i]), 3) for i in found]} (--low / --high to give them)"
    )
