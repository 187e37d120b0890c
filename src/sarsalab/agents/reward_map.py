"""The rewards a sigmoid value network learns from (issue 26 §1).

Chapter 3's and chapter 5's networks end in sigmoid units, so every value they can hold
lies in (0, 1), as the thesis's payoffs do.  On a task whose returns lie elsewhere (a cost
of -1 a step, a reward of +1 a step for 500 steps) every value they learn is wrong from
the first step.  Where the user gives no map (``--reward-scale``), the library chooses one
from the rewards of a uniform-random rollout and the horizon ``H`` (the time limit, or
``1 / (1 - gamma)`` where that is shorter), and says it:

``affine``
    ``r' = (r - r_lo) / ((r_hi - r_lo) H)`` over the range ``[r_lo, r_hi]`` the random
    steps saw (or ``r / (r_hi H)`` where every step paid the same ``r_hi > 0``): a return
    of at most ``H`` steps then lies in [0, 1], and a better return is a larger one.
``goal``
    ``r' = 1`` on a step that ends the episode (``terminated``), else 0, where every
    random step cost the same: an affine map of a constant cost is a constant, which
    tells no episode from another, while ``gamma^(steps to the end)`` does (with ``gamma <
    1``), ranking the episodes that reach the end by their length and those cut by the
    time limit below them.

:class:`Mapped` wraps an environment with a map and keeps its finished episodes' returns
in the environment's own units (``env_returns``), which is what ``train gym`` reports;
:func:`mapped_for` wraps an environment with the map ``agent_for`` chose for an agent.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import gymnasium
import numpy as np

from sarsalab.validation import ConfigError

__all__ = ["Mapped", "RewardMap", "choose_map", "mapped_for"]

KINDS = ("affine", "goal")


@dataclass(frozen=True)
class RewardMap:
    """``kind`` (:data:`KINDS`); for ``affine`` ``r' = scale (r - offset)``."""

    kind: str
    scale: float = 1.0
    offset: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ConfigError(f"unknown reward map {self.kind!r}; valid maps are: "
                              + ", ".join(KINDS))  # fmt: skip
        if self.kind == "affine" and not (np.isfinite(self.scale) and self.scale > 0.0):
            raise ConfigError(f"reward map scale must be a finite number > 0, got {self.scale}")

    def __call__(self, reward: float, terminated: bool) -> float:
        if self.kind == "goal":
            return 1.0 if terminated else 0.0
        return self.scale * (float(reward) - self.offset)

    def to_dict(self) -> dict:
        return asdict(self)


def choose_map(rollout, horizon: float) -> tuple[RewardMap, str]:
    """The map of the module docstring for the rewards of ``rollout``
    (:class:`~sarsalab.agents.bounds.Rollout`) and the ``horizon`` H, and why."""
    r = rollout.reward
    if r.size == 0:
        return RewardMap("affine", 1.0 / horizon), "no random step: 1 / the horizon"
    lo, hi = float(r.min()), float(r.max())
    if hi > lo:
        return RewardMap("affine", 1.0 / ((hi - lo) * horizon), lo), (
            f"the random steps' rewards [{lo:g}, {hi:g}] mapped to [0, 1 / {horizon:g}]: a "
            f"return of {horizon:g} steps in [0, 1], the sigmoid's range"
        )
    if hi > 0.0:
        return RewardMap("affine", 1.0 / (hi * horizon)), (
            f"every random step paid {hi:g}: r / ({hi:g} × {horizon:g}), a return of "
            f"{horizon:g} steps in [0, 1], the sigmoid's range"
        )
    return RewardMap("goal"), (
        f"every random step cost {hi:g}: 1 on the step that ends an episode, else 0 (values "
        "γ^(steps to the end), in the sigmoid's range)"
    )


class Mapped(gymnasium.Wrapper):
    """``env`` with its rewards through ``reward_map``; ``env_returns`` the returns of its
    finished episodes in the environment's own units."""

    def __init__(self, env, reward_map: RewardMap) -> None:
        super().__init__(env)
        self.reward_map = reward_map
        self.env_returns: list[float] = []
        self._ret = 0.0

    def reset(self, **kwargs):
        self._ret = 0.0
        return self.env.reset(**kwargs)

    def step(self, action):
        obs, r, terminated, truncated, info = self.env.step(action)
        self._ret += float(r)
        if terminated or truncated:
            self.env_returns.append(self._ret)
        return obs, self.reward_map(r, terminated), terminated, truncated, info


def mapped_for(env, agent):
    """``env`` wrapped in :class:`Mapped` with the reward map that
    :func:`~sarsalab.agents.spaces.agent_for` chose for ``agent`` (its ``choices``), or
    ``env`` itself where it chose none (the linear agents, whose values have any range)."""
    for choice in getattr(agent, "choices", ()):
        if choice.key == "reward_map":
            return Mapped(env, RewardMap(**choice.value))
    return env
