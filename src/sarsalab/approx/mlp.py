"""Multi-layer perceptrons for action values, with one eligibility per weight (thesis
section 3.3, appendix B).

``K`` action values ``Q(x, a)`` from ``I`` inputs through ``H`` sigmoid hidden units and
sigmoid outputs ``f(s) = 1 / (1 + exp(-s))``, every unit with a bias.  Two architectures:

``"separate"`` (the thesis, section 4.3, after Lin 1992)
    ``K`` networks ``I-H-1``, one per action;
``"multi"``
    one network ``I-H-K`` whose hidden units all outputs share.

Both are stored as **one flat float64 weight vector** ``w``; the eligibilities ``e`` and
gradient buffers ``g`` have the same length and layout.  A network is a *hidden block*
(``W1`` row-major ``H x I``, then the ``H`` hidden biases: ``hb = H (I + 1)`` numbers) and
*output blocks* (for one output unit its ``H`` weights then its bias: ``ob = H + 1``)::

    separate:  [ hidden_0 | out_0 ][ hidden_1 | out_1 ] ... [ hidden_{K-1} | out_{K-1} ]
    multi:     [ hidden   | out_0 | out_1 | ... | out_{K-1} ]

so the gradient of output ``k`` (appendix B, eqs. B.3-B.4) is non-zero only on
``[k nb, (k + 1) nb)`` (``nb = hb + ob``) for separate networks, and on the shared hidden
block plus output block ``k`` for the multi network.  The kernels write and read only
those ranges of ``g``: a gradient buffer is meaningful only on the ranges of the output it
was computed for.

The module knows nothing of rules or robots.  The learners apply the spine of
:mod:`sarsalab.rules`::

    w += d_new * g + d_old * e ;   e = factor * (e + g)          (g = eta * grad Q_t)

over every weight: with separate networks every network moves by ``d_old * e`` and its
trace decays, while only the selected network's block receives the new gradient (eq.
3.17); :func:`update` restricts the ``g`` terms to the block(s) the gradient touches and is
exactly the dense formula with ``g = 0`` elsewhere.

Layout arguments of the compiled kernels are plain integers ``n_in, n_hid, n_out`` and a
boolean ``multi`` (see :class:`Layout`).  Hidden activations are kept in ``hid``
(``K H`` numbers: network ``k``'s units at ``[k H, (k + 1) H)``; the multi network uses
the first ``H``), so the gradient needs no second pass through the network.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from sarsalab import _rng
from sarsalab.validation import ConfigError, check_choice, check_int, check_range

ARCHITECTURES = ("separate", "multi")


@dataclass(frozen=True)
class Layout:
    """The shape of an action-value MLP (validated; the kernels take its integers)."""

    n_in: int = 26
    n_hid: int = 3
    n_out: int = 6
    architecture: str = "separate"

    def __post_init__(self) -> None:
        check_int("n_in (inputs)", self.n_in, 1)
        check_int("hidden", self.n_hid, 1, 1000)
        check_int("n_out (outputs)", self.n_out, 1)
        check_choice("architecture", self.architecture, ARCHITECTURES)

    @property
    def multi(self) -> bool:
        return self.architecture == "multi"

    @property
    def hidden_block(self) -> int:
        """``hb = H (I + 1)``: input-to-hidden weights and hidden biases of one network."""
        return self.n_hid * (self.n_in + 1)

    @property
    def output_block(self) -> int:
        """``ob = H + 1``: one output unit's weights and bias."""
        return self.n_hid + 1

    @property
    def n_weights(self) -> int:
        return n_weights(self.n_in, self.n_hid, self.n_out, self.multi)

    @property
    def args(self) -> tuple[int, int, int, bool]:
        """``(n_in, n_hid, n_out, multi)``, as the kernels take them."""
        return self.n_in, self.n_hid, self.n_out, self.multi

    def to_dict(self) -> dict:
        return {
            "inputs": self.n_in,
            "hidden": self.n_hid,
            "outputs": self.n_out,
            "architecture": self.architecture,
            "n_weights": self.n_weights,
        }

    def check_weights(self, weights) -> np.ndarray:
        """``weights`` as a contiguous float64 vector of this layout's length, or a
        ConfigError."""
        w = np.ascontiguousarray(weights, dtype=np.float64)
        if w.shape != (self.n_weights,):
            raise ConfigError(
                f"weights must be a flat vector of {self.n_weights} numbers for the layout "
                f"{self.n_in}-{self.n_hid}-{self.n_out} {self.architecture}, got shape {w.shape}"
            )
        if not np.isfinite(w).all():
            raise ConfigError("weights must be finite (no NaN or infinity)")
        return w


def n_weights(n_in: int, n_hid: int, n_out: int, multi: bool) -> int:
    """Length of the flat weight vector."""
    hb = n_hid * (n_in + 1)
    ob = n_hid + 1
    return hb + n_out * ob if multi else n_out * (hb + ob)


def init_weights(layout: Layout, rng: np.ndarray, scale: float = 0.1) -> np.ndarray:
    """Weights uniform in ``[-scale, scale)`` drawn in order from the xoroshiro stream
    ``rng`` (section 4.3: ``+-0.1``)."""
    check_range("init_scale", scale, 0.0, None)
    w = np.empty(layout.n_weights)
    _fill_uniform(w, rng, float(scale))
    return w


@njit(cache=True, error_model="numpy")
def _fill_uniform(w, rng, scale):
    for j in range(w.shape[0]):
        w[j] = scale * (2.0 * _rng.uniform(rng) - 1.0)


# --------------------------------------------------------------------------------------------
# forward pass (eqs. B.1-B.2)


@njit(cache=True, inline="always", error_model="numpy")
def sigmoid(s):
    """``f(s) = 1 / (1 + exp(-s))`` (section 4.3)."""
    return 1.0 / (1.0 + math.exp(-s))


@njit(cache=True, inline="always", error_model="numpy")
def _hidden(w, base, x, n_in, n_hid, hid, hoff):
    """Hidden units of the network whose hidden block starts at ``base``: ``hid[hoff + h] =
    f(sum_i W1[h, i] x_i + b1[h])``."""
    bias = base + n_hid * n_in
    n4 = n_in - n_in % 4
    for h in range(n_hid):
        row = base + h * n_in
        # four partial sums: a chain of n_in dependent additions would cost its latency
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        s3 = 0.0
        for i in range(0, n4, 4):
            s0 += w[row + i] * x[i]
            s1 += w[row + i + 1] * x[i + 1]
            s2 += w[row + i + 2] * x[i + 2]
            s3 += w[row + i + 3] * x[i + 3]
        for i in range(n4, n_in):
            s0 += w[row + i] * x[i]
        hid[hoff + h] = sigmoid(((s0 + s1) + (s2 + s3)) + w[bias + h])


@njit(cache=True, inline="always", error_model="numpy")
def _output(w, obase, hid, hoff, n_hid):
    """Output unit whose block starts at ``obase``: ``f(sum_h w2[h] hid_h + b2)``."""
    s = 0.0
    for h in range(n_hid):
        s += w[obase + h] * hid[hoff + h]
    return sigmoid(s + w[obase + n_hid])


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def forward(w, x, n_in, n_hid, n_out, multi, hid, q):
    """All ``K`` outputs ``q[k] = Q(x, k)``; hidden activations kept in ``hid``."""
    hb = n_hid * (n_in + 1)
    ob = n_hid + 1
    if multi:
        _hidden(w, 0, x, n_in, n_hid, hid, 0)
        for k in range(n_out):
            q[k] = _output(w, hb + k * ob, hid, 0, n_hid)
    else:
        nb = hb + ob
        for k in range(n_out):
            _hidden(w, k * nb, x, n_in, n_hid, hid, k * n_hid)
            q[k] = _output(w, k * nb + hb, hid, k * n_hid, n_hid)


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def forward_one(w, x, n_in, n_hid, n_out, multi, hid, q, k):
    """Only output ``k`` (into ``q[k]``; for the multi network the shared hidden layer is
    recomputed too).  The same arithmetic as :func:`forward` for that output."""
    hb = n_hid * (n_in + 1)
    ob = n_hid + 1
    if multi:
        _hidden(w, 0, x, n_in, n_hid, hid, 0)
        q[k] = _output(w, hb + k * ob, hid, 0, n_hid)
    else:
        nb = hb + ob
        _hidden(w, k * nb, x, n_in, n_hid, hid, k * n_hid)
        q[k] = _output(w, k * nb + hb, hid, k * n_hid, n_hid)


# --------------------------------------------------------------------------------------------
# gradient of the selected output (eqs. B.3-B.4)


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def gradient(w, x, n_in, n_hid, n_out, multi, hid, q, k, eta, g):
    """``g = eta * dQ(x, k)/dw`` on the ranges output ``k`` touches, from the activations
    kept by the forward pass (``hid``, ``q``) and the current output weights.

    Eq. B.3: ``dq/dw2_h = f'(s_out) hid_h`` (and ``f'(s_out)`` for its bias); eq. B.4:
    ``dq/dW1_hi = f'(s_out) w2_h f'(s_h) x_i`` (and without ``x_i`` for the hidden bias),
    with ``f'(s) = f(s) (1 - f(s))``.
    """
    hb = n_hid * (n_in + 1)
    ob = n_hid + 1
    if multi:
        base = 0
        obase = hb + k * ob
        hoff = 0
    else:
        base = k * (hb + ob)
        obase = base + hb
        hoff = k * n_hid
    qk = q[k]
    d_out = eta * (qk * (1.0 - qk))
    bias = base + n_hid * n_in
    for h in range(n_hid):
        a = hid[hoff + h]
        g[obase + h] = d_out * a
        d_h = d_out * w[obase + h] * (a * (1.0 - a))
        row = base + h * n_in
        for i in range(n_in):
            g[row + i] = d_h * x[i]
        g[bias + h] = d_h
    g[obase + n_hid] = d_out


# --------------------------------------------------------------------------------------------
# the spine's update


@njit(cache=True, inline="always", error_model="numpy")
def decay_block(w, e, lo, hi, d_old, factor):
    """``w += d_old e; e = factor e`` on ``[lo, hi)`` (where ``g`` is 0)."""
    for j in range(lo, hi):
        ej = e[j]
        w[j] += d_old * ej
        e[j] = factor * ej


@njit(cache=True, inline="always", error_model="numpy")
def update_block(w, e, g, lo, hi, d_new, d_old, factor):
    """``w += d_new g + d_old e; e = factor (e + g)`` on ``[lo, hi)``."""
    for j in range(lo, hi):
        ej = e[j]
        gj = g[j]
        w[j] += d_new * gj + d_old * ej
        e[j] = factor * (ej + gj)


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def update(w, e, g, k, n_in, n_hid, n_out, multi, d_new, d_old, factor, live):
    """``w += d_new g + d_old e;  e = factor (e + g)`` over every weight, ``g`` being the
    gradient buffer of output ``k`` (zero outside the ranges that output touches).

    With separate networks this is eq. 3.17: every network moves by ``d_old e`` and its
    trace decays; only network ``k``'s block gets the new gradient.

    ``live`` is a bit mask of the output blocks whose traces may be non-zero (bit ``kk``
    for output ``kk``; -1: all).  A block whose trace is exactly 0 and that gets no
    gradient is unchanged by the formula, so it is skipped: after the traces are reset
    (trial start, ``live = 0``) only the networks selected since are touched.  Returns the
    new mask (0 when ``factor`` is 0: every trace is then 0).
    """
    hb = n_hid * (n_in + 1)
    ob = n_hid + 1
    if multi:
        update_block(w, e, g, 0, hb, d_new, d_old, factor)
        for kk in range(n_out):
            lo = hb + kk * ob
            if kk == k:
                update_block(w, e, g, lo, lo + ob, d_new, d_old, factor)
            elif (live >> kk) & 1:
                decay_block(w, e, lo, lo + ob, d_old, factor)
    else:
        # network by network: every inner loop has the same trip count (a constant in the
        # training loop), so only the tests on kk depend on the action
        nb = hb + ob
        for kk in range(n_out):
            lo = kk * nb
            if kk == k:
                update_block(w, e, g, lo, lo + nb, d_new, d_old, factor)
            elif (live >> kk) & 1:
                decay_block(w, e, lo, lo + nb, d_old, factor)
    if factor == 0.0:
        return 0
    return live | (1 << k)


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def apply_gradient(w, g, k, n_in, n_hid, n_out, multi, delta):
    """``w += delta g`` on the ranges of output ``k`` (plain back-propagation, eq. 3.15:
    backward replay has no traces)."""
    hb = n_hid * (n_in + 1)
    ob = n_hid + 1
    if multi:
        for j in range(hb):
            w[j] += delta * g[j]
        lo = hb + k * ob
        hi = lo + ob
    else:
        lo = k * (hb + ob)
        hi = lo + hb + ob
    for j in range(lo, hi):
        w[j] += delta * g[j]


@njit(cache=True, inline="always", error_model="numpy")
def all_within(w, bound):
    """True if every weight is finite and of magnitude below ``bound``."""
    for j in range(w.shape[0]):
        if not abs(w[j]) < bound:
            return False
    return True


# --------------------------------------------------------------------------------------------
# Python-callable wrappers (tests, inspection)


@njit(cache=True, error_model="numpy")
def _forward_py(w, x, n_in, n_hid, n_out, multi, hid, q):
    forward(w, x, n_in, n_hid, n_out, multi, hid, q)


@njit(cache=True, error_model="numpy")
def _gradient_py(w, x, n_in, n_hid, n_out, multi, hid, q, k, eta, g):
    forward(w, x, n_in, n_hid, n_out, multi, hid, q)
    gradient(w, x, n_in, n_hid, n_out, multi, hid, q, k, eta, g)


@njit(cache=True, error_model="numpy")
def _update_py(w, e, g, k, n_in, n_hid, n_out, multi, d_new, d_old, factor, live):
    return update(w, e, g, k, n_in, n_hid, n_out, multi, d_new, d_old, factor, live)


def action_values(layout: Layout, w: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``Q(x, .)`` (``K`` numbers) from the compiled forward pass."""
    q = np.empty(layout.n_out)
    hid = np.empty(layout.n_out * layout.n_hid)
    _forward_py(w, np.ascontiguousarray(x, dtype=np.float64), *layout.args, hid, q)
    return q


def output_gradient(layout: Layout, w: np.ndarray, x: np.ndarray, k: int) -> np.ndarray:
    """``dQ(x, k)/dw`` as a dense vector (zeros outside output ``k``'s ranges)."""
    q = np.empty(layout.n_out)
    hid = np.empty(layout.n_out * layout.n_hid)
    g = np.zeros(layout.n_weights)
    x = np.ascontiguousarray(x, dtype=np.float64)
    _gradient_py(w, x, *layout.args, hid, q, int(k), 1.0, g)
    return g


def apply_update(
    layout: Layout, w, e, g, k: int, d_new: float, d_old: float, factor: float, live: int = -1
) -> int:
    """The spine's update in place (see :func:`update`); returns the new live mask."""
    return int(
        _update_py(
            w, e, g, int(k), *layout.args, float(d_new), float(d_old), float(factor), int(live)
        )
    )
