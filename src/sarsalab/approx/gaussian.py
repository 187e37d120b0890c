"""Gaussian action units (thesis section 5.1.1): sampling, the range of the action, and
the log-likelihood gradients of eqs. 5.4-5.5, as compiled helpers.

Units.  An actor works in *fractions of its action range*: a unit whose range is
``[lo, hi]`` (0 and 1 for a whole component; a part of it for a restricted element) has
its mean ``mu = lo + (hi - lo) f`` from a sigmoid network output ``f`` in (0, 1), and its
standard deviation ``sigma = (hi - lo) (sigma_min + (sigma_max - sigma_min) f_s)`` from a
second network's output ``f_s`` (Gaussian ASLA) or from the critic's prediction ``V``
(SRV: ``f_s = 1 - clip(V, 0, 1)``: V is a prediction of a payoff in [0, 1], so the unit
explores most where the predicted return is 0 and least, ``sigma_min``, where it is 1).
The world's action is ``low + (high - low) u`` for the bounded fraction ``u``.

Sampling: ``z = mu + sigma n`` with ``n`` standard normal (Box-Muller, one normal from two
uniforms of the stream).  The sample is kept in ``[lo, hi]`` by the bound:

``clip``
    ``u = min(max(z, lo), hi)``;
``squash``
    ``u = lo + (hi - lo) s((z - lo) / (hi - lo))`` with ``s(y) = 1 / (1 + exp(-8 (y - 1/2)))``
    (slope 2 at the centre; ``mu`` at an end of its range gives 1.8 % / 98.2 %).

Either way the log-likelihood gradient is taken at the *unbounded* sample ``z`` (the
Gaussian's own draw).  For ``squash`` that is exact for the executed action too: the
squash is a fixed bijection, so ``ln p(u) = ln p(z) - ln |du/dz|`` and the Jacobian does
not depend on ``mu`` or ``sigma``.  For ``clip`` it is the REINFORCE gradient of the
Gaussian with the clipping counted as part of the world (the clipped action has point
masses at the ends, whose likelihood the Gaussian's density does not give).

Eqs. 5.4-5.5 (5.5 with the erratum: it is d ln p / d sigma)::

    d ln p / d mu    = (z - mu) / sigma^2
    d ln p / d sigma = ((z - mu)^2 - sigma^2) / sigma^3

Boosted rates (section 5.1.1): the factors ``1/sigma^2`` and ``1/sigma^3`` are dropped,
i.e. learning rates ``eta sigma^2`` and ``eta sigma^3``.
"""

from __future__ import annotations

import math

from numba import njit

from sarsalab import _rng

BOUNDS = ("clip", "squash")
CLIP, SQUASH = 0, 1
_SQUASH_K = 8.0


@njit(cache=True, inline="always", error_model="numpy")
def normal(rng):
    """A standard normal from two uniforms of ``rng`` (Box-Muller, the cosine branch)."""
    u1 = 1.0 - _rng.uniform(rng)  # (0, 1]: the log is finite
    u2 = _rng.uniform(rng)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@njit(cache=True, inline="always", error_model="numpy")
def bound(z, lo, hi, mode):
    """The sample ``z`` kept in ``[lo, hi]`` (``mode`` CLIP or SQUASH; module docstring)."""
    if mode == SQUASH:
        span = hi - lo
        return lo + span / (1.0 + math.exp(-_SQUASH_K * ((z - lo) / span - 0.5)))
    if z < lo:
        return lo
    if z > hi:
        return hi
    return z


@njit(cache=True, inline="always", error_model="numpy")
def ll_coefficients(z, mu, sigma, boosted):
    """``(d ln p/d mu, d ln p/d sigma)`` at the sample ``z`` (eqs. 5.4-5.5), or with
    ``boosted`` those times ``sigma^2`` and ``sigma^3``: ``(z - mu, (z - mu)^2 -
    sigma^2)``."""
    dz = z - mu
    c_mu = dz
    c_sig = dz * dz - sigma * sigma
    if not boosted:
        c_mu /= sigma * sigma
        c_sig /= sigma * sigma * sigma
    return c_mu, c_sig


@njit(cache=True, inline="always", error_model="numpy")
def sigma_of(f, sigma_min, sigma_max):
    """The standard deviation as a fraction of the range from an output ``f`` in (0, 1)."""
    return sigma_min + (sigma_max - sigma_min) * f


@njit(cache=True, inline="always", error_model="numpy")
def srv_sigma(v, sigma_min, sigma_max):
    """SRV: ``sigma_min + (sigma_max - sigma_min) (1 - clip(V, 0, 1))``."""
    if v < 0.0:
        v = 0.0
    elif v > 1.0:
        v = 1.0
    return sigma_min + (sigma_max - sigma_min) * (1.0 - v)


def log_likelihood(z: float, mu: float, sigma: float) -> float:
    """``ln p(z | mu, sigma)`` of eq. 5.2 (plain Python, for tests)."""
    return -0.5 * math.log(2.0 * math.pi * sigma * sigma) - (z - mu) ** 2 / (2.0 * sigma**2)


@njit(cache=True, error_model="numpy")
def _ll_coefficients_py(z, mu, sigma, boosted):
    return ll_coefficients(z, mu, sigma, boosted)


@njit(cache=True, error_model="numpy")
def _bound_py(z, lo, hi, mode):
    return bound(z, lo, hi, mode)


def ll_gradient(z: float, mu: float, sigma: float, boosted: bool = False) -> tuple[float, float]:
    """The compiled coefficients (:func:`ll_coefficients`) from Python."""
    c = _ll_coefficients_py(float(z), float(mu), float(sigma), bool(boosted))
    return float(c[0]), float(c[1])


def bounded(z: float, lo: float, hi: float, mode: str) -> float:
    """The compiled :func:`bound` from Python (``mode`` 'clip' or 'squash')."""
    return float(_bound_py(float(z), float(lo), float(hi), BOUNDS.index(mode)))
