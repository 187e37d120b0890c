"""The step-wise agent fused with a compiled environment twin: whole episodes in one compiled
call (issue 13 §2).

:class:`~sarsalab.agents.agent.Agent` makes one compiled call per step, so a run over
Gymnasium's environment costs a Python round trip (and Gymnasium's ``env.step``) a step.
Over a compiled twin of :mod:`sarsalab.envs.classic` the whole loop can be compiled
instead: :func:`make_fused` builds it from the twin's ``reset`` / ``observe`` / ``step``
and the agent's compiled ``begin`` / ``step`` for the featuriser's family (the step-wise
agent's own, :func:`sarsalab.agents.linear.make_kernels`, called through
:func:`~sarsalab.agents.linear.begin_of` / :func:`~sarsalab.agents.linear.step_of`), so one
loop serves every twin and every featuriser, each pair compiled once and cached on disk::

    for each episode:
        twin.reset(env_state, env_rng); twin.observe(env_state, obs)
        a = begin(feat, lin, pk, st, obs)
        until terminated or truncated:
            r, terminated = twin.step(env_state, a, obs); t += 1
            truncated = t >= max_steps_per_episode        (Gymnasium's TimeLimit)
            a = step(feat, lin, pk, st, obs, r, terminated, truncated)

It makes the same calls, in the same order, with the same numbers, as a Python loop that
calls the twin's kernels and :meth:`Agent.begin` / :meth:`Agent.step` one at a time, so
both give the same episodes and the same weights bit for bit (``tests/test_fused.py``);
and since the twins equal Gymnasium step for step, so does the agent over ``gymnasium.make``
when its start states are the twin's.

:func:`fit_twin` is the Python face: :func:`sarsalab.agents.agent.fit`'s result for a run
of ``episodes`` episodes on a twin, its start states drawn from the world stream of
``seed``.  ``max_steps`` replaces the registration's time limit (Sutton & Barto's mountain
car has none: pass a very large number).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numba import njit

from sarsalab import _rng
from sarsalab.agents import linear as L
from sarsalab.agents.agent import Agent, FitResult
from sarsalab.agents.featurize import FAMILY
from sarsalab.envs.classic import (
    TWINS,
    ClassicTwin,
    time_limit_truncated,
    twin_observe,
    twin_reset,
    twin_step,
)
from sarsalab.validation import ConfigError, check_choice, check_int

__all__ = ["NO_TIME_LIMIT", "fit_twin", "make_fused"]

#: a ``max_steps`` that never truncates (Sutton & Barto's mountain car)
NO_TIME_LIMIT = 2**62

#: (twin number, featuriser family) -> the fused loop
_FUSED: dict = {}


def make_fused(twin: ClassicTwin, kind: int) -> Callable:
    """The compiled loop ``run(feat, lin, pk, st, env_state, obs, env_rng,
    max_steps_per_episode, out_lengths, out_returns) -> n`` of the agent's steps for the
    featuriser ``kind`` (:mod:`sarsalab.agents.featurize`) on ``twin`` (module docstring):
    it runs ``len(out_lengths)`` episodes, writes each one's length and return, and returns
    the number of episodes run, or ``-(k + 1)`` when the agent diverged in episode ``k``
    (whose steps so far and return are then in ``out_lengths[k]``, ``out_returns[k]``).

    The twin's number and the kind's family are compile-time constants of the loop, which calls the
    twin's kernels (:func:`sarsalab.envs.classic.twin_step` ...) and the agent's
    (:func:`sarsalab.agents.linear.step_of` ...), the same compiled ones the step-wise
    agent calls; numba caches it on disk keyed by the two numbers.  Loops are kept per
    ``(twin.index, family of kind)``."""
    key = (int(twin.index), FAMILY[int(kind)])
    if key not in _FUSED:
        _FUSED[key] = _make_run(*key)
    return _FUSED[key]


def _make_run(twin_index: int, family: int) -> Callable:
    TWIN, FAM = twin_index, family  # noqa: N806 (compile-time constants)

    @njit(cache=True, error_model="numpy", _nrt=False)
    def run(feat, lin, pk, st, env_state, obs, env_rng, max_steps, out_lengths, out_returns):
        """``len(out_lengths)`` episodes of the agent on the environment (see
        :func:`make_fused`)."""
        n_episodes = out_lengths.shape[0]
        for e in range(n_episodes):
            twin_reset(TWIN, env_state, env_rng)
            twin_observe(TWIN, env_state, obs)
            a = L.begin_of(FAM, feat, lin, pk, st, obs)
            t = 0
            ret = 0.0
            while True:
                r, terminated = twin_step(TWIN, env_state, a, obs)
                t += 1
                ret += r
                truncated = time_limit_truncated(t, max_steps)
                a = L.step_of(FAM, feat, lin, pk, st, obs, r, terminated, truncated)
                if a <= -2:  # diverged (a TD error or the state not finite): cut here
                    out_lengths[e] = t
                    out_returns[e] = ret
                    return -(e + 1)
                if terminated or truncated:
                    break
            out_lengths[e] = t
            out_returns[e] = ret
        return n_episodes

    return run


def fit_twin(
    env_id: str, agent: Agent, *, episodes: int, seed: int = 0, max_steps: int | None = None
) -> FitResult:
    """Run ``agent`` for ``episodes`` episodes on the compiled twin of the Gymnasium
    environment ``env_id`` (:data:`sarsalab.envs.classic.TWINS`) in one compiled call; the
    start states come from the world stream of ``seed``, episodes are truncated after
    ``max_steps`` steps (default: the registration's limit, 200 or 500).  The agent
    learns in place, as with :func:`sarsalab.agents.agent.fit`; a diverged run keeps the
    episodes completed and names the step in ``diverged``."""
    check_choice("env_id", env_id, TWINS, "compiled twins")
    twin = TWINS[env_id]
    episodes = check_int("episodes", episodes, lo=0)
    limit = twin.max_episode_steps if max_steps is None else check_int("max_steps", max_steps, 1)
    if agent.n_actions != twin.n_actions:
        raise ConfigError(
            f"{env_id} has {twin.n_actions} actions; the agent was made for {agent.n_actions}"
        )
    if agent.features.n_obs != twin.obs_size:
        raise ConfigError(
            f"{env_id}'s observation has {twin.obs_size} values; the agent's features read "
            f"{agent.features.n_obs}"
        )
    run = make_fused(twin, agent.features.kind)
    lengths = np.zeros(episodes, dtype=np.int64)
    returns = np.zeros(episodes)
    n = run(agent._feat, agent._lin, agent._hy, agent._st, twin.new_state(), twin.new_obs(),
            _rng.make_stream(seed, _rng.WORLD), limit, lengths, returns)  # fmt: skip
    done = n if n >= 0 else -n - 1
    out = FitResult(returns=returns[:done].tolist(), lengths=lengths[:done].tolist())
    if n < 0:
        total = int(lengths[: done + 1].sum())
        out.diverged = (
            f"diverged: a TD error stopped being finite at step {agent.steps} "
            f"(environment step {total})"
        )
    return out
