"""Tests for the Gymnasium face of the race track (sarsalab.envs.racetrack.RaceTrack)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from gymnasium.utils import seeding
from gymnasium.utils.env_checker import check_env

from sarsalab import _rng
from sarsalab.envs.racetrack import FINISHED, RaceTrack, reset_kernel, step_kernel
from sarsalab.reference.racetrack import PyRaceTrack

A_RIGHT, A_NONE = 7, 4


def test_check_env_passes():
    """Gymnasium's own environment checker accepts RaceTrack("small") (spaces, reset/step
    signatures, seeding determinism, observation dtypes and bounds).  Warnings are allowed;
    they are printed so that a new one is noticed."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(RaceTrack("small"), skip_render_check=False)
    for w in caught:
        print(f"\ncheck_env warning: {w.category.__name__}: {w.message}")
    # the one known warning: no spec, so alternative render modes are not tested
    assert all("render" in str(w.message) for w in caught), [str(w.message) for w in caught]


def _rollout(env, seed, actions):
    obs, info = env.reset(seed=seed)
    out = [(tuple(obs.tolist()), info["state"])]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((tuple(obs.tolist()), r, term, trunc, info["state"], info["restarted"]))
        if term:
            break
    return out


def test_reset_seed_is_reproducible(small):
    """reset(seed=s) fixes the whole episode: two environments (and one environment reset
    twice) give identical observations for the same action sequence; another seed gives a
    different episode.  Fails if the world stream is not derived from the seed."""
    actions = np.random.default_rng(0).integers(9, size=300).tolist()
    env1, env2 = RaceTrack(small), RaceTrack(small)
    a = _rollout(env1, 123, actions)
    assert a == _rollout(env2, 123, actions)
    assert a == _rollout(env1, 123, actions)
    assert a != _rollout(env1, 124, actions)
    # reset() without a seed continues the stream instead of repeating the episode
    env1.reset(seed=5)
    first = [env1.step(A_RIGHT)[0].tolist() for _ in range(50)]
    env1.reset()
    again = [env1.step(A_RIGHT)[0].tolist() for _ in range(50)]
    assert first != again


def test_episode_matches_step_kernel_and_reference(tiny):
    """A fixed action sequence through the env gives, step by step, the states, rewards and
    termination of reset_kernel/step_kernel fed with the stream the env derives from its
    seed (Gymnasium's np_random -> integers(2**63)) and of the plain-Python reference."""
    seed = 42
    env = RaceTrack(tiny)
    obs, info = env.reset(seed=seed)
    np_random, _ = seeding.np_random(seed)
    world_seed = int(np_random.integers(2**63))
    world = _rng.make_stream(world_seed, _rng.WORLD)
    pworld = _rng.PyStream(_rng.make_stream(world_seed, _rng.WORLD))
    ref = PyRaceTrack.of(tiny)
    s = int(reset_kernel(tiny.arrays(), world))
    ps = ref.reset_index(pworld)
    assert s == ps == info["state"]
    assert tuple(obs.tolist()) == tiny.decode(s)
    actions = [A_RIGHT, A_RIGHT, 1, A_RIGHT, 5, A_NONE, A_RIGHT] * 20
    terminated = False
    for t, a in enumerate(actions):
        obs, r, terminated, truncated, info = env.step(a)
        nxt, outcome = step_kernel(tiny.arrays(), s, a, world)
        pn, kind = ref.step_index(ps, a, pworld)
        assert r == -1.0 and not truncated
        assert terminated == (kind == "finish") == (int(outcome) == FINISHED), t
        assert info["restarted"] == (kind == "restart")
        if terminated:
            assert info["state"] == -1
            assert tuple(obs.tolist()) == tiny.decode(s)  # the last state is reported
            break
        assert info["state"] == int(nxt) == pn
        assert tuple(obs.tolist()) == tiny.decode(pn)
        assert env.observation_space.contains(obs)
        s, ps = int(nxt), pn
    assert terminated
    with pytest.raises(RuntimeError, match="reset"):
        env.step(A_NONE)


def test_truncation_with_max_episode_steps(tiny):
    """With max_episode_steps=5 an episode that never finishes (zero acceleration from a
    standing start: the car stays put, slip or not) is truncated exactly at step 5, never
    terminated."""
    env = RaceTrack(tiny, max_episode_steps=5)
    obs0, _ = env.reset(seed=1)
    flags = []
    for _ in range(5):
        obs, r, term, trunc, info = env.step(A_NONE)
        assert tuple(obs.tolist()) == tuple(obs0.tolist())
        flags.append((term, trunc))
    assert flags == [(False, False)] * 4 + [(False, True)]
    env.reset(seed=1)
    assert env.step(A_NONE)[3] is False  # reset starts the count again


def test_bad_actions_and_render(tiny):
    """Actions outside Discrete(9) are rejected; the ansi render marks the car with '@'."""
    env = RaceTrack(tiny, render_mode="ansi")
    env.reset(seed=0)
    for bad in (9, -1):
        with pytest.raises(ValueError, match="Discrete"):
            env.step(bad)
    text = env.render()
    assert text.count("@") == 1 and len(text.splitlines()) == 3
    with pytest.raises(ValueError, match="render_mode"):
        RaceTrack(tiny, render_mode="human")
