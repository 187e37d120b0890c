"""Slow plain-Python / NumPy twin of :class:`sarsalab.agents.linear_ac.LinearACAgent`
(chapter 5's AHC, SRV and Q-AHC over linear features), for ``sarsalab bench gym`` to time
beside the compiled agent and for the tests to check it against, step by step.

The equations are those of :mod:`sarsalab.agents.linear_ac`'s docstring, written again
from their definitions: dense weights and traces (``w += delta * e`` over the whole table,
as a NumPy programmer would write it; no live list), the logistic units, eqs. 5.4-5.5's
coefficients, the epsilon-greedy option selector and Box-Muller's normal, in Python
floats, drawing from :class:`sarsalab._rng.PyStream` on the agent's stream.  The features
come from a function ``features(obs) -> (indices, values)``: tiles3's hashed tile coding
of :mod:`sarsalab.reference.agent` for the bench, any hand-made one for the tests.

The floating-point operations are the compiled agent's in the same order (values summed
feature by feature, the trace's term added before the new gradient's, the trace decayed by
``gamma * lambda`` before the new gradient joins it), so the two agree bit for bit over the
same features.
"""

from __future__ import annotations

import math

import numpy as np

from sarsalab._rng import AGENT, PyStream, make_stream
from sarsalab.reference.agent import epsilon_greedy

_SQUASH_K = 8.0


def _logistic(x: float) -> float:
    return 1.0 / (1.0 + math.exp(-x))


class PyLinearAC:
    """Chapter 5's ``learner`` over ``n_features`` linear features for the action box
    ``[low, high]``; the options as :class:`sarsalab.agents.linear_ac.LinearACParams`'s."""

    def __init__(self, low, high, n_features: int, max_active: int, features, *,
                 learner: str = "ahc", elements: int = 3, eta: float = 0.1,
                 eta_actor: float = 0.1, lam: float = 0.9, gamma: float = 1.0,
                 epsilon: float = 0.0, sigma_min: float = 0.02, sigma_max: float = 0.5,
                 bound: str = "clip", boosted: bool = True, initial_value: float = 0.0,
                 value_low: float = 0.0, value_high: float = 1.0, binary: bool = True,
                 seed: int = 0) -> None:  # fmt: skip
        self.low, self.high = [float(x) for x in low], [float(x) for x in high]
        self.C = len(self.low)
        self.K = elements if learner == "q-ahc" else 1
        self.asla = learner != "srv"
        self.n_nets = self.K + self.K * self.C * (2 if self.asla else 1)
        self.features = features
        self.eta, self.eta_actor, self.lam, self.gamma, self.eps = (
            eta, eta_actor, lam, gamma, epsilon)  # fmt: skip
        self.smin, self.smax, self.bound, self.boosted = sigma_min, sigma_max, bound, boosted
        self.vlo, self.vhi = value_low, value_high
        self.w = np.zeros((self.n_nets, n_features))
        # spread over the active features of binary ones; else the features sum to 1
        self.w[: self.K] = initial_value / max_active if binary else initial_value
        self.e = np.zeros_like(self.w)
        self.rng = PyStream(make_stream(seed, AGENT))
        self.steps = 0

    def _dot(self, j: int, idx, val) -> float:
        s = 0.0
        row = self.w[j]
        for i, v in zip(idx, val, strict=True):
            s += v * float(row[i])
        return s

    def _normal(self) -> float:
        u1 = 1.0 - self.rng.uniform()
        u2 = self.rng.uniform()
        return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)

    def _bounded(self, z: float) -> float:
        if self.bound == "squash":
            return 1.0 / (1.0 + math.exp(-_SQUASH_K * (z - 0.5)))
        return min(max(z, 0.0), 1.0)

    def _act(self, obs):
        idx, val = self.features(obs)
        K, C = self.K, self.C
        q = [self._dot(o, idx, val) for o in range(K)]
        o = epsilon_greedy(q, self.eps, self.rng)
        units, action = [], []
        for c in range(C):
            j_mu = K + o * C + c
            fmu = _logistic(self._dot(j_mu, idx, val))
            if self.asla:
                fs = _logistic(self._dot(j_mu + K * C, idx, val))
                sigma = self.smin + (self.smax - self.smin) * fs
            else:
                fs = (q[0] - self.vlo) / (self.vhi - self.vlo)
                sigma = self.smin + (self.smax - self.smin) * (1.0 - min(max(fs, 0.0), 1.0))
            z = fmu + sigma * self._normal()
            units.append((z, fmu, sigma, fs))
            action.append(self.low[c] + (self.high[c] - self.low[c]) * self._bounded(z))
        return idx, val, q, o, units, np.array(action)

    def begin(self, obs) -> np.ndarray:
        self.e[:] = 0.0
        self.now = self._act(obs)
        return self.now[5]

    def step(self, r: float, obs, terminated: bool, truncated: bool) -> np.ndarray:
        idx, val, q, o, units, action = self.now
        K, C = self.K, self.C
        q_next = 0.0
        if not terminated:
            self.now = self._act(obs)
            q_next = self.now[2][self.now[3]]
        delta = r + self.gamma * q_next - q[o]
        decay = self.gamma * self.lam
        self.w += delta * self.e
        self.e *= decay
        coefs = [(o, self.eta)]
        for c, (z, mu, sigma, fs) in enumerate(units):
            dz = z - mu
            c_mu, c_sig = dz, dz * dz - sigma * sigma  # eqs. 5.4-5.5, boosted
            if not self.boosted:
                c_mu /= sigma * sigma
                c_sig /= sigma * sigma * sigma
            j_mu = K + o * C + c
            coefs.append((j_mu, self.eta_actor * c_mu * mu * (1.0 - mu)))
            if self.asla:
                span = self.smax - self.smin
                coefs.append((j_mu + K * C, self.eta_actor * c_sig * span * fs * (1.0 - fs)))
        for j, coef in coefs:
            for i, v in zip(idx, val, strict=True):
                g = coef * v
                self.w[j, i] += delta * g
                self.e[j, i] += decay * g
        self.steps += 1
        if terminated or truncated:
            self.e[:] = 0.0
        return self.now[5] if not terminated else action


def py_ahc_episodes(env, agent: PyLinearAC, steps: int, seed: int) -> dict:
    """Whole episodes of ``agent`` on the Gymnasium ``env`` (its first reset seeded with
    ``seed``) until at least ``steps`` steps are taken: ``{"steps", "lengths",
    "returns"}``."""
    lengths, returns = [], []
    total, first = 0, True
    while total < steps:
        obs, _ = env.reset(seed=seed if first else None)
        first = False
        a = agent.begin([float(x) for x in obs])
        t, ret = 0, 0.0
        while True:
            obs, r, term, trunc, _ = env.step(a)
            t += 1
            ret += float(r)
            a = agent.step(float(r), [float(x) for x in obs], term, trunc)
            if term or trunc:
                break
        lengths.append(t)
        returns.append(ret)
        total += t
    return {"steps": total, "lengths": lengths, "returns": returns}
