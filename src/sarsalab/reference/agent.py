"""Slow plain-Python / NumPy twin of the step-wise agent on mountain car, for ``sarsalab bench
gym`` to time beside the compiled agent, and for the tests to check that it does the same
work.

Sutton & Barto's set-up (2018, section 10.1): SARSA(lambda) (the thesis's Modified
Q-learning) with replacing traces and epsilon-greedy selection over linear action values of
tiles3's hashed tile coding, on Gymnasium's MountainCar-v0 dynamics.  Nothing here calls
compiled code: the car (Gymnasium's ``mountain_car.py``, as
:mod:`sarsalab.envs.classic` reads it), tiles3's ``IHT`` and ``tiles``, the selection and
the update are written again from their definitions, in Python floats and ints, with the
weights and traces as dense NumPy arrays (``w += delta * z`` over the whole table, as a
NumPy programmer would write it).  Shared with the compiled code: the random numbers
(:class:`sarsalab._rng.PyStream` on the streams of :func:`sarsalab._rng.make_stream`: the
world's for the starts, the agent's for breaking ties and exploring).

The floating-point operations are those of :mod:`sarsalab.agents.linear` in the same order
(values summed tiling by tiling, the trace's term added before the new gradient's, the
trace decayed by ``gamma * lambda``), so the runs are equal to the compiled agent's on the
twin bit for bit, as long as the index table does not overflow (then tiles3 hashes with
Python's ``hash``, the compiled table with its own; 8 tilings of 8 x 8 over the car's box
use at most 648 of the 4096 entries).
"""

from __future__ import annotations

import math

import numpy as np

from sarsalab._rng import AGENT, WORLD, PyStream, make_stream

#: MountainCar-v0's box, time limit and actions
LOW = (-1.2, -0.07)
HIGH = (0.6, 0.07)
MAX_EPISODE_STEPS = 200
N_ACTIONS = 3


# --------------------------------------------------------------------------------------------
# the car (gymnasium/envs/classic_control/mountain_car.py)


def car_reset(rng: PyStream) -> list[float]:
    """A start ``[position, velocity]``: position uniform in [-0.6, -0.4), velocity 0."""
    return [-0.6 + (-0.4 - -0.6) * rng.uniform(), 0.0]


def car_step(state: list[float], action: int) -> tuple[float, bool]:
    """One step of the car in place; ``(reward, terminated)``."""
    position, velocity = state
    velocity = velocity + ((action - 1) * 0.001 + math.cos(3 * position) * (-0.0025))
    velocity = min(max(velocity, -0.07), 0.07)
    position = position + velocity
    position = min(max(position, -1.2), 0.6)
    if position == -1.2 and velocity < 0.0:
        velocity = 0.0
    state[0] = position
    state[1] = velocity
    return -1.0, position >= 0.5 and velocity >= 0.0


def car_observe(state: list[float]) -> list[float]:
    """Gymnasium's float32 observation, as Python floats."""
    return [float(np.float32(state[0])), float(np.float32(state[1]))]


# --------------------------------------------------------------------------------------------
# tiles3 (incompleteideas.net/tiles/tiles3.html)


class IHT:
    """tiles3's index hash table: each new coordinate tuple gets the next index, until
    ``size`` are stored; then ``hash(coords) % size`` (an overflow)."""

    def __init__(self, size: int) -> None:
        self.size = size
        self.dictionary: dict[tuple, int] = {}
        self.overflows = 0

    def index(self, coords: tuple) -> int:
        d = self.dictionary
        if coords in d:
            return d[coords]
        if len(d) >= self.size:
            self.overflows += 1
            return hash(coords) % self.size
        d[coords] = len(d)
        return d[coords]


def tiles(iht: IHT, n_tilings: int, floats: list[float]) -> list[int]:
    """tiles3's ``tiles(iht, numtilings, floats)``: one index per tiling."""
    qs = [math.floor(f * n_tilings) for f in floats]
    out = []
    for tiling in range(n_tilings):
        coords = [tiling]
        b = tiling
        for q in qs:
            coords.append((q + b) // n_tilings)
            b += 2 * tiling
        out.append(iht.index(tuple(coords)))
    return out


# --------------------------------------------------------------------------------------------
# the agent


def epsilon_greedy(q: list[float], epsilon: float, rng: PyStream) -> int:
    """An index of the largest ``q`` (ties broken by the stream), or with probability
    ``epsilon`` a uniformly random one: the draws of :func:`sarsalab.policy.epsilon_greedy`
    in its order (a tie's draw only where there is a tie, the explore draw only where
    ``epsilon > 0``)."""
    m = max(q)
    best = [a for a in range(len(q)) if q[a] == m]
    a = best[0] if len(best) == 1 else best[rng.randint(len(best))]
    if epsilon > 0.0 and rng.uniform() < epsilon:
        a = rng.randint(len(q))
    return a


class SarsaLambdaTiles:
    """SARSA(lambda) with replacing traces, epsilon-greedy (ties broken at random) over
    ``Q(x, a) = sum of w[a, i]`` on the ``n_tilings`` hashed tiles of ``x`` in the box
    ``[low, high]`` cut into ``n_tiles`` tiles per dimension; ``eta`` is the step size
    per tile."""

    def __init__(
        self, n_actions: int, n_tilings: int, n_tiles: int, low, high, size: int, *,
        eta: float, lam: float, gamma: float = 1.0, epsilon: float = 0.0, seed: int = 0,
    ) -> None:  # fmt: skip
        self.n, self.n_tilings = n_actions, n_tilings
        self.low = [float(x) for x in low]
        self.scale = [n_tiles / (float(h) - float(lo)) for lo, h in zip(low, high, strict=True)]
        self.iht = IHT(size)
        self.w = np.zeros((n_actions, size))
        self.z = np.zeros((n_actions, size))
        self.eta, self.lam, self.gamma, self.eps = eta, lam, gamma, epsilon
        self.rng = PyStream(make_stream(seed, AGENT))
        self.steps = 0

    def features(self, obs: list[float]) -> list[int]:
        scaled = [(x - lo) * s for x, lo, s in zip(obs, self.low, self.scale, strict=True)]
        return tiles(self.iht, self.n_tilings, scaled)

    def values(self, idx: list[int]) -> list[float]:
        out = []
        for a in range(self.n):
            row = self.w[a]
            s = 0.0
            for i in idx:
                s += float(row[i])
            out.append(s)
        return out

    def choose(self, q: list[float]) -> int:
        return epsilon_greedy(q, self.eps, self.rng)

    def begin(self, obs: list[float]) -> int:
        self.z[:] = 0.0
        self.idx = self.features(obs)
        self.a = self.choose(self.values(self.idx))
        return self.a

    def step(self, r: float, obs: list[float], terminated: bool, truncated: bool) -> int:
        a, idx = self.a, self.idx
        q_sel = self.values(idx)[a]  # with the current weights
        if terminated:
            a2, idx2 = -1, idx
            delta = r - q_sel
        else:
            idx2 = self.features(obs)
            q2 = self.values(idx2)
            a2 = self.choose(q2)
            delta = r + self.gamma * q2[a2] - q_sel
        self.z[a, idx] = 0.0  # replacing: the newest gradient replaces the trace
        if delta != 0.0:
            self.w += delta * self.z
        self.w[a, idx] += delta * self.eta
        self.z[a, idx] += self.eta
        self.z *= self.gamma * self.lam
        self.steps += 1
        if terminated or truncated:
            self.z[:] = 0.0
        self.a, self.idx = a2, idx2
        return a2


def py_sarsa_mountain_car(
    steps: int, *, seed: int = 0, agent_seed: int = 0, max_steps: int = MAX_EPISODE_STEPS,
    n_tilings: int = 8, n_tiles: int = 8, size: int = 4096, eta: float = 0.5 / 8,
    lam: float = 0.9, epsilon: float = 0.0,
) -> dict:  # fmt: skip
    """Whole episodes of :class:`SarsaLambdaTiles` on the car until at least ``steps``
    steps are taken (starts from the world stream of ``seed``; episodes cut after
    ``max_steps`` steps): ``{"steps", "lengths", "returns", "weights"}``."""
    agent = SarsaLambdaTiles(N_ACTIONS, n_tilings, n_tiles, LOW, HIGH, size, eta=eta,
                             lam=lam, epsilon=epsilon, seed=agent_seed)  # fmt: skip
    rng = PyStream(make_stream(seed, WORLD))
    lengths, returns = [], []
    total = 0
    while total < steps:
        state = car_reset(rng)
        a = agent.begin(car_observe(state))
        t, ret = 0, 0.0
        while True:
            r, term = car_step(state, a)
            t += 1
            ret += r
            trunc = t >= max_steps
            a = agent.step(r, car_observe(state), term, trunc)
            if term or trunc:
                break
        lengths.append(t)
        returns.append(ret)
        total += t
    return {"steps": total, "lengths": lengths, "returns": returns, "weights": agent.w}
