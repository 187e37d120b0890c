"""Tests for sarsalab.approx.mlp: layout, forward pass, gradient (appendix B), the spine's
update restricted to the touched block, initial weights.

The compiled kernels are compared with the plain-NumPy twins of
:mod:`sarsalab.reference.mlp` and with central finite differences.
"""

from __future__ import annotations

import numpy as np
import pytest

from sarsalab import _rng
from sarsalab.approx.mlp import (
    Layout,
    action_values,
    apply_update,
    init_weights,
    output_gradient,
)
from sarsalab.reference.mlp import ref_forward, ref_gradient, unpack
from sarsalab.validation import ConfigError

LAYOUTS = [
    Layout(26, 3, 6, "separate"),
    Layout(26, 3, 7, "multi"),
    Layout(5, 4, 3, "separate"),
    Layout(5, 2, 4, "multi"),
]


def _weights(layout, seed, scale=1.0):
    return np.random.default_rng(seed).uniform(-scale, scale, layout.n_weights)


def test_layout_sizes():
    """Separate: K (H (I + 2) + 1) weights (6 x 85 = 510 for the thesis's 26-3-1 nets);
    multi: H (I + 1) + K (H + 1)."""
    assert Layout(26, 3, 6).n_weights == 510
    assert Layout(26, 3, 6, "multi").n_weights == 3 * 27 + 6 * 4
    assert Layout(26, 3, 6).to_dict() == {
        "inputs": 26, "hidden": 3, "outputs": 6, "architecture": "separate", "n_weights": 510
    }  # fmt: skip


@pytest.mark.parametrize("layout", LAYOUTS, ids=lambda lay: f"{lay.architecture}{lay.n_out}")
def test_forward_matches_reference(layout):
    """The compiled forward pass equals the NumPy one (W1 x + b1, sigmoid, w2 h + b2)."""
    for seed in range(5):
        w = _weights(layout, seed)
        x = np.random.default_rng(100 + seed).uniform(0, 1, layout.n_in)
        np.testing.assert_allclose(
            action_values(layout, w, x), ref_forward(layout, w, x), rtol=0, atol=1e-14
        )


@pytest.mark.parametrize("layout", LAYOUTS, ids=lambda lay: f"{lay.architecture}{lay.n_out}")
def test_gradient_matches_finite_differences(layout):
    """dQ(x, k)/dw of the compiled kernel (eqs. B.3-B.4 with biases) equals central finite
    differences of the compiled forward pass for every weight and every output k, is zero
    exactly where output k cannot reach, and equals the NumPy reference."""
    rng = np.random.default_rng(7)
    w = _weights(layout, 1, 0.8)
    x = rng.uniform(0, 1, layout.n_in)
    h = 1e-6
    for k in range(layout.n_out):
        g = output_gradient(layout, w, x, k)
        fd = np.empty_like(w)
        for j in range(len(w)):
            wp = w.copy()
            wm = w.copy()
            wp[j] += h
            wm[j] -= h
            fd[j] = (action_values(layout, wp, x)[k] - action_values(layout, wm, x)[k]) / (2 * h)
        np.testing.assert_allclose(g, fd, rtol=0, atol=1e-9)
        assert np.abs(g).max() > 1e-3
        np.testing.assert_allclose(g, ref_gradient(layout, w, x, k), rtol=0, atol=1e-15)
        # the finite differences themselves are zero outside output k's weights
        np.testing.assert_array_equal(g == 0.0, fd == 0.0)


def test_separate_gradient_touches_one_block():
    """With separate networks output k's gradient lives on [k nb, (k + 1) nb) only."""
    lay = Layout(26, 3, 6)
    w = _weights(lay, 2)
    x = np.random.default_rng(3).uniform(0, 1, 26)
    nb = 85
    for k in range(6):
        g = output_gradient(lay, w, x, k)
        nz = np.flatnonzero(g)
        assert nz.min() >= k * nb and nz.max() < (k + 1) * nb


@pytest.mark.parametrize("layout", LAYOUTS, ids=lambda lay: f"{lay.architecture}{lay.n_out}")
def test_update_is_the_dense_spine(layout):
    """update() over the touched blocks equals the dense w += d_new g + d_old e;
    e = f (e + g) with the dense gradient (zero elsewhere): every network moves by
    d_old e and its trace decays (eq. 3.17)."""
    rng = np.random.default_rng(11)
    w = _weights(layout, 4)
    x = rng.uniform(0, 1, layout.n_in)
    for k in range(layout.n_out):
        e = rng.normal(size=layout.n_weights)
        g_dense = 0.3 * ref_gradient(layout, w, x, k)
        # the kernel's gradient buffer holds garbage outside output k's ranges
        g_buf = rng.normal(size=layout.n_weights) * 1e3
        touched = output_gradient(layout, w, x, k) != 0
        g_buf[touched] = g_dense[touched]
        w2 = w.copy()
        e2 = e.copy()
        apply_update(layout, w2, e2, g_buf, k, 0.7, -0.2, 0.5)
        np.testing.assert_allclose(w2, w + 0.7 * g_dense - 0.2 * e, rtol=0, atol=1e-14)
        np.testing.assert_allclose(e2, 0.5 * (e + g_dense), rtol=0, atol=1e-14)


def test_init_weights_range_and_stream():
    """Initial weights uniform in +-scale from the given stream: reproducible, in range,
    spread over it, different streams differ."""
    lay = Layout(26, 3, 6)
    a = init_weights(lay, _rng.make_stream(1, 6), 0.1)
    b = init_weights(lay, _rng.make_stream(1, 6), 0.1)
    c = init_weights(lay, _rng.make_stream(2, 6), 0.1)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.abs(a).max() <= 0.1 and np.abs(a).max() > 0.09 and abs(a.mean()) < 0.02


def test_unpack_matches_documented_packing():
    """The reference's reading of the packing: separate nets in blocks of H (I + 2) + 1,
    W1 row-major first; multi: shared hidden block, then (w2, b2) per output."""
    lay = Layout(2, 2, 2, "separate")
    w = np.arange(lay.n_weights, dtype=float)
    w1, b1, w2, b2 = unpack(lay, w)[1]
    assert w1.tolist() == [[9, 10], [11, 12]] and b1.tolist() == [13, 14]
    assert w2.tolist() == [15, 16] and b2 == 17
    lay = Layout(2, 2, 2, "multi")
    w = np.arange(lay.n_weights, dtype=float)
    w1, b1, w2, b2 = unpack(lay, w)[1]
    assert w1.tolist() == [[0, 1], [2, 3]] and b1.tolist() == [4, 5]
    assert w2.tolist() == [9, 10] and b2 == 11


def test_bad_layout_refused():
    for kw, field in (
        (dict(n_hid=0), "hidden"),
        (dict(architecture="deep"), "architecture"),
        (dict(n_out=0), "n_out"),
    ):
        with pytest.raises(ConfigError, match=field):
            Layout(**kw)
    with pytest.raises(ConfigError, match="510"):
        Layout().check_weights(np.zeros(10))


@pytest.mark.parametrize("arch", ["separate", "multi"])
def test_live_mask_skips_only_zero_traces(arch):
    """From zero traces, a run of updates that tracks the live mask (skipping networks
    never selected since) gives exactly the weights and traces of the full update; the
    mask has the selected outputs' bits and is 0 after a factor-0 (terminal) update."""
    lay = Layout(26, 3, 6, arch)
    rng = np.random.default_rng(12)
    w_a = _weights(lay, 5)
    w_b = w_a.copy()
    e_a = np.zeros(lay.n_weights)
    e_b = np.zeros(lay.n_weights)
    live = 0
    for k in (2, 2, 5, 0, 5):
        x = rng.uniform(0, 1, 26)
        g = 0.5 * output_gradient(lay, w_a, x, k)
        d_new, d_old = rng.normal(size=2)
        live = apply_update(lay, w_a, e_a, g, k, d_new, d_old, 0.7, live)
        apply_update(lay, w_b, e_b, g, k, d_new, d_old, 0.7, -1)
        np.testing.assert_array_equal(w_a, w_b)
        np.testing.assert_array_equal(e_a, e_b)
    assert live == (1 << 0) | (1 << 2) | (1 << 5)
    assert apply_update(lay, w_a, e_a, g, 1, 0.1, 0.1, 0.0, live) == 0
    assert not e_a.any()
