"""A lookup table with an eligibility buffer (thesis section 2.3.1 and 2.3.5).

For a table ``dQ_t/dw`` is 1 at the entry ``(x_t, a_t)`` and 0 elsewhere, so a trace is a
list of recently visited entries.  The buffer holds, per entry, the flat table index, the
learning rate ``eta_k`` it was visited with and its *decay product* ``d`` (the product of
``gamma_t lambda`` and, for summation Q, the ``P`` terms since the visit); its eligibility
is ``eta_k * d``.  Repeated visits give repeated entries, i.e. accumulating traces exactly
as eq. 2.10 adds gradients.

The threshold (0.1 in the thesis) is applied to ``d``, not to ``eta_k d`` (NOTES.md): a
threshold on the eta-scaled trace would silently make every rule one-step once the
visit-count learning rate falls below 0.1.  An entry is kept while ``d > threshold``; with
threshold 0 the buffer is exactly a full per-entry trace table (entries leave only when a
cut sets ``d`` to 0).

The buffer grows (doubling) when it is full, so no threshold or lambda can overflow it;
with a positive threshold and lambda < 1 its size is bounded by
``1 + log(threshold) / log(lambda)`` and it never grows after the first steps.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def initial_capacity(lam: float, threshold: float) -> int:
    """Entries needed when ``d`` falls at least by ``lambda`` per step (gamma <= 1)."""
    if threshold > 0.0 and 0.0 < lam < 1.0:
        return int(math.ceil(math.log(threshold) / math.log(lam))) + 2
    if lam == 0.0:
        return 2
    return 1024


@njit(cache=True, error_model="numpy")
def new_buffer(capacity):
    """Empty buffer arrays: indices, learning rates, decay products."""
    return (
        np.empty(capacity, dtype=np.int64),
        np.empty(capacity, dtype=np.float64),
        np.empty(capacity, dtype=np.float64),
    )


@njit(cache=True, inline="always", error_model="numpy")
def apply_traces(qflat, idx, eta, dec, count, delta_old):
    """``Q += delta_old * e_old`` over the buffered entries."""
    for i in range(count):
        qflat[idx[i]] += delta_old * eta[i] * dec[i]


@njit(cache=True, error_model="numpy")
def _grow(idx, eta, dec):
    n = idx.shape[0]
    idx2, eta2, dec2 = new_buffer(2 * n)
    idx2[:n] = idx
    eta2[:n] = eta
    dec2[:n] = dec
    return idx2, eta2, dec2


@njit(cache=True, inline="always", error_model="numpy")
def update_and_decay(qflat, idx, eta, dec, count, delta_old, entry, eta_new, factor, threshold):
    """One pass over the buffer: ``Q += delta_old * e_old``, then
    ``e_old <- factor * (e_old + g)`` with ``g`` the newest entry, dropping entries whose
    decay product is not above the threshold.  Same result as :func:`apply_traces`
    followed by :func:`push_and_decay`, with one pass instead of two.

    Returns the (possibly grown) arrays and the new count.
    """
    j = 0
    for i in range(count):
        qflat[idx[i]] += delta_old * eta[i] * dec[i]
        d = dec[i] * factor
        if d > threshold:
            idx[j] = idx[i]
            eta[j] = eta[i]
            dec[j] = d
            j += 1
    if factor > threshold:
        if j == idx.shape[0]:
            idx, eta, dec = _grow(idx, eta, dec)
        idx[j] = entry
        eta[j] = eta_new
        dec[j] = factor
        j += 1
    return idx, eta, dec, j


@njit(cache=True, inline="always", error_model="numpy")
def push_and_decay(idx, eta, dec, count, entry, eta_new, factor, threshold):
    """``e_old <- factor * (e_old + g)``: add the newest entry, scale every decay product by
    ``factor = gamma_{t+1} lambda`` and drop entries whose product is not above threshold.

    Returns the (possibly grown) arrays and the new count.
    """
    if factor == 0.0:
        return idx, eta, dec, 0
    if count == idx.shape[0]:
        idx, eta, dec = _grow(idx, eta, dec)
    idx[count] = entry
    eta[count] = eta_new
    dec[count] = 1.0
    count += 1
    j = 0
    for i in range(count):
        d = dec[i] * factor
        if d > threshold:
            idx[j] = idx[i]
            eta[j] = eta[i]
            dec[j] = d
            j += 1
    return idx, eta, dec, j
