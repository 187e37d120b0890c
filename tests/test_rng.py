"""Tests for sarsalab._rng against an independent implementation of xoroshiro128+.

A hand-written generator with a wrong rotation or shift constant still produces numbers
that look random, so the raw 64-bit outputs of the compiled kernel (``_rng.next_u64``) and
of its plain-Python twin (``_rng.PyStream``) are compared word for word with randomgen's
``Xoroshiro128(plusplus=False)`` (Blackman and Vigna's 2018 constants a=24, b=16, c=37)
started from the same 128-bit state.  The derived doubles and integers are then checked
for range, for being exactly the top 53 bits, and for bias (mean, variance, chi-square).

The samples come from fixed seeds, so every statistical check is deterministic; the
bounds are about six standard deviations wide, so a correct generator passes with room
to spare and a biased one (e.g. a skewed ``randint``) fails by far.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import randomgen  # the test extra: randomgen>=2.0
from numba import njit

from sarsalab import _rng

N_RAW = 5000
#: (seed, stream) pairs for make_stream, plus hand-made states with few bits set
SEEDED = [(0, _rng.WORLD), (0, _rng.AGENT), (1, 0), (12345, 1), (2**40 + 7, 3)]
HAND_MADE = [(1, 0), (0, 1), (2**63, 1), (2**64 - 1, 2**64 - 1), (0x0123456789ABCDEF, 42)]


def _states():
    out = [_rng.make_stream(seed, stream) for seed, stream in SEEDED]
    out += [np.array(words, dtype=np.uint64) for words in HAND_MADE]
    return out


STATES = _states()
IDS = [f"seed{a}-{b}" for a, b in SEEDED] + [f"hand{w[0]:x}-{w[1]:x}" for w in HAND_MADE]


def _reference(state: np.ndarray):
    """randomgen's xoroshiro128+ with its 128-bit state set to ``state``."""
    gen = randomgen.Xoroshiro128(0, plusplus=False)
    st = gen.state
    st["s"] = np.array(state, dtype=np.uint64).copy()
    st["plusplus"] = False
    st["has_uint32"] = 0
    st["uinteger"] = 0
    gen.state = st
    assert np.array_equal(gen.state["s"], state)
    assert gen.state["plusplus"] is False
    return gen


@njit(cache=False)
def _raw_block(s, n):
    out = np.empty(n, dtype=np.uint64)
    for i in range(n):
        out[i] = _rng.next_u64(s)
    return out


@njit(cache=False)
def _uniform_block(s, n):
    out = np.empty(n, dtype=np.float64)
    for i in range(n):
        out[i] = _rng.uniform(s)
    return out


@njit(cache=False)
def _randint_block(s, n, k):
    out = np.empty(k, dtype=np.int64)
    for i in range(k):
        out[i] = _rng.randint(s, n)
    return out


# --- raw 64-bit outputs ----------------------------------------------------------------------


@pytest.mark.parametrize("state", STATES, ids=IDS)
def test_compiled_raw_outputs_match_randomgen(state):
    expected = _reference(state).random_raw(N_RAW)
    s = state.copy()
    got = _raw_block(s, N_RAW)
    np.testing.assert_array_equal(got, expected)
    # the kernel's state advanced exactly as randomgen's did
    ref = _reference(state)
    ref.random_raw(N_RAW)
    np.testing.assert_array_equal(s, ref.state["s"])


@pytest.mark.parametrize("state", STATES[:3], ids=IDS[:3])
def test_compiled_next_u64_called_from_python_matches_randomgen(state):
    """The dispatcher path (``_rng.next_u64`` called from Python, not inlined)."""
    expected = _reference(state).random_raw(1000)
    s = state.copy()
    got = np.array([_rng.next_u64(s) for _ in range(1000)], dtype=np.uint64)
    np.testing.assert_array_equal(got, expected)


@pytest.mark.parametrize("state", STATES, ids=IDS)
def test_python_twin_raw_outputs_match_randomgen(state):
    expected = [int(x) for x in _reference(state).random_raw(N_RAW)]
    py = _rng.PyStream(state)
    got = [py.next_u64() for _ in range(N_RAW)]
    assert got == expected
    assert all(0 <= x < 2**64 for x in got)


def test_make_stream_gives_distinct_nonzero_states():
    seen = set()
    for seed in range(50):
        for stream in (_rng.WORLD, _rng.AGENT, 2, 3):
            st = _rng.make_stream(seed, stream)
            assert st.dtype == np.uint64 and st.shape == (2,)
            assert int(st[0]) | int(st[1])
            seen.add((int(st[0]), int(st[1])))
    assert len(seen) == 200
    with pytest.raises(ValueError):
        _rng.make_stream(-1, 0)


# --- uniform doubles -------------------------------------------------------------------------


@pytest.mark.parametrize("state", STATES, ids=IDS)
def test_uniform_is_top_53_bits(state):
    raw = _reference(state).random_raw(N_RAW)
    expected = (raw >> np.uint64(11)).astype(np.float64) * 2.0**-53
    got = _uniform_block(state.copy(), N_RAW)
    np.testing.assert_array_equal(got, expected)
    py = _rng.PyStream(state)
    assert [py.uniform() for _ in range(N_RAW)] == expected.tolist()
    assert np.all(got >= 0.0) and np.all(got < 1.0)


def test_uniform_extremes_stay_in_unit_interval():
    # s0 + s1 = 2**64 - 1 gives the largest output, s0 + s1 = 2**64 gives 0
    top = np.array([2**64 - 1, 0], dtype=np.uint64)
    assert _rng.uniform(top.copy()) == 1.0 - 2.0**-53
    assert _rng.PyStream(top).uniform() == 1.0 - 2.0**-53
    bottom = np.array([1, 2**64 - 1], dtype=np.uint64)
    assert _rng.uniform(bottom.copy()) == 0.0
    assert _rng.PyStream(bottom).uniform() == 0.0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_uniform_moments_and_chi_square(seed):
    n = 200_000
    u = _uniform_block(_rng.make_stream(seed, _rng.AGENT), n)
    assert u.min() >= 0.0 and u.max() < 1.0
    # mean 1/2 (sd 1/sqrt(12 n)), variance 1/12 (sd sqrt((1/80 - 1/144) / n))
    assert abs(u.mean() - 0.5) < 6 * math.sqrt(1 / (12 * n))
    assert abs(u.var() - 1 / 12) < 6 * math.sqrt((1 / 80 - 1 / 144) / n)
    # chi-square over 50 equal bins: mean df = 49, sd sqrt(2 df) ~ 9.9
    bins = 50
    counts = np.bincount((u * bins).astype(np.int64), minlength=bins)
    assert counts.size == bins
    chi2 = float(((counts - n / bins) ** 2 / (n / bins)).sum())
    df = bins - 1
    assert chi2 < df + 6 * math.sqrt(2 * df), chi2
    # the low bits of the 53 used are not stuck either: bins of the fractional part of 2**20 u
    frac = (u * 2**20) % 1.0
    counts = np.bincount((frac * bins).astype(np.int64), minlength=bins)
    chi2 = float(((counts - n / bins) ** 2 / (n / bins)).sum())
    assert chi2 < df + 6 * math.sqrt(2 * df), chi2


# --- integers in [0, n) ----------------------------------------------------------------------


@pytest.mark.parametrize("n", [2, 5, 7, 9, 16, 100])
def test_randint_covers_range_without_bias(n):
    k = 20_000 * n if n <= 16 else 400_000
    draws = _randint_block(_rng.make_stream(3, _rng.AGENT), n, k)
    assert draws.min() == 0 and draws.max() == n - 1
    counts = np.bincount(draws, minlength=n)
    assert counts.size == n  # nothing at n or above
    assert np.all(counts > 0)
    chi2 = float(((counts - k / n) ** 2 / (k / n)).sum())
    df = n - 1
    assert chi2 < df + 6 * math.sqrt(2 * df), (n, chi2, counts)


@pytest.mark.parametrize("n", [1, 2, 3, 7, 9, 1000, 2**31 - 1])
def test_randint_never_returns_n_even_at_the_largest_output(n):
    top = np.array([2**64 - 1, 0], dtype=np.uint64)  # next output is 2**64 - 1
    assert _rng.randint(top.copy(), n) == n - 1
    assert _rng.PyStream(top).randint(n) == n - 1
    bottom = np.array([1, 2**64 - 1], dtype=np.uint64)  # next output is 0
    assert _rng.randint(bottom.copy(), n) == 0
    assert _rng.PyStream(bottom).randint(n) == 0


@pytest.mark.parametrize("n", [3, 7, 10])
def test_python_twin_randint_matches_compiled(n):
    state = _rng.make_stream(9, _rng.WORLD)
    compiled = _randint_block(state.copy(), n, 3000)
    py = _rng.PyStream(state)
    assert [py.randint(n) for _ in range(3000)] == compiled.tolist()
