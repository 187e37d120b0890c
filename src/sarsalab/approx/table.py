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

Layout: a ring.  Every entry is multiplied by the same factor each step and a new entry
starts at ``d = factor <= 1``, so ``d`` never increases from the newest entry to the
oldest; entries therefore only ever leave from the old end, and a ring of three arrays
(index, eta, d) with a ``tail`` and a ``count`` needs no compaction.  Its capacity is a
power of two fixed for the run (:func:`buffer_capacity`): with a positive threshold and
lambda < 1 it is the exact bound ``1 + log(threshold) / log(lambda)`` (rounded up), so
nothing is ever lost.  Only with lambda = 1 or threshold 0, where traces need not fade,
can a trial outgrow it; then the oldest entry is dropped (it has the smallest ``d``) and a
warning is due: the default capacity then is 2**20 entries, more than any trial of the
thesis's experiments that uses such settings, and ``buffer_capacity`` can raise it.
Keeping the arrays fixed matters for speed: a buffer that can be reallocated inside the
compiled loop costs a third more per step.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

UNBOUNDED_CAPACITY = 1 << 20


def buffer_capacity(lam: float, threshold: float, requested: int | None = None) -> int:
    """Entries the ring needs (a power of two): the exact bound when ``d`` must fall below a
    positive threshold within a known number of steps (gamma <= 1), else a large default."""
    if requested is not None:
        need = int(requested)
    elif lam == 0.0:
        need = 1
    elif threshold > 0.0 and lam < 1.0:
        need = int(math.ceil(math.log(threshold) / math.log(lam))) + 1
    else:
        need = UNBOUNDED_CAPACITY
    return 1 << max(0, (need - 1).bit_length())


class Buffer(NamedTuple):
    """The eligibility ring: per entry the flat index ``idx`` (int64), the learning rate
    ``eta`` of that visit and the decay product ``dec``."""

    idx: np.ndarray
    eta: np.ndarray
    dec: np.ndarray


def new_buffer(capacity: int) -> Buffer:
    """Empty ring arrays (indices, learning rates, decay products) of ``capacity`` entries,
    a power of two.  The ring's ``tail`` and ``count`` start at 0."""
    if capacity < 1 or capacity & (capacity - 1):
        raise ValueError(f"buffer capacity must be a power of two, got {capacity}")
    return Buffer(
        np.zeros(capacity, dtype=np.int64),
        np.zeros(capacity, dtype=np.float64),
        np.zeros(capacity, dtype=np.float64),
    )


@njit(cache=True, inline="always", error_model="numpy")
def apply_traces(qflat, idx, eta, dec, tail, count, delta_old):
    """``Q += delta_old * e_old`` over the buffered entries, oldest first."""
    mask = idx.shape[0] - 1
    for k in range(count):
        i = (tail + k) & mask
        qflat[idx[i]] += delta_old * eta[i] * dec[i]


@njit(cache=True, inline="always", error_model="numpy")
def update_and_decay(
    qflat, idx, eta, dec, tail, count, delta_old, entry, eta_new, factor, threshold
):
    """One pass over the ring: ``Q += delta_old * e_old`` and ``d *= factor`` per entry
    (oldest first), then drop the old entries whose ``d`` is no longer above threshold,
    then add the newest entry ``(entry, eta_new)`` with ``d = factor`` if it is above it.

    This is ``e_old <- factor * (e_old + g)`` with ``factor = gamma_{t+1} lambda``.
    Returns the new ``(tail, count)``.
    """
    mask = idx.shape[0] - 1
    for k in range(count):
        i = (tail + k) & mask
        qflat[idx[i]] += delta_old * eta[i] * dec[i]
        dec[i] *= factor
    while count > 0 and not dec[tail] > threshold:
        tail = (tail + 1) & mask
        count -= 1
    if factor > threshold:
        if count == mask + 1:  # full (only possible with lambda = 1 or threshold 0)
            tail = (tail + 1) & mask
            count -= 1
        i = (tail + count) & mask
        idx[i] = entry
        eta[i] = eta_new
        dec[i] = factor
        count += 1
    return tail, count


def buffer_entries(idx, eta, dec, tail: int, count: int) -> list[tuple[int, float, float]]:
    """The buffered ``(index, eta, d)`` oldest first (for tests and inspection)."""
    mask = len(idx) - 1
    return [
        (int(idx[(tail + k) & mask]), float(eta[(tail + k) & mask]), float(dec[(tail + k) & mask]))
        for k in range(count)
    ]
