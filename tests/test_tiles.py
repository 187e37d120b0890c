"""Tile coding and the RBF lattice (sarsalab.approx.tiles): the hashed coder against a
plain-Python tiles3 written here from its published description, hand-worked cases, the
generalisation properties of the asymmetric offsets, the RBF values, and validation."""

from __future__ import annotations

import math
from dataclasses import FrozenInstanceError

import numpy as np
import pytest

from sarsalab.approx import tiles as T
from sarsalab.validation import ConfigError

NO_INTS = np.zeros(0, dtype=np.int64)

# ----------------------------------------------------------------- tiles3, in plain Python
# From the description at incompleteideas.net/tiles/tiles3.html: the floats are scaled by
# the user so that one tile is one unit; each is quantised to 1/numtilings of a unit; tiling
# t's coordinate tuple is (t, then per float k (q_k + t (2k + 1)) // numtilings, then the
# ints); an IHT numbers tuples in order of first appearance until it is full, then returns
# hash(tuple) % size for a new tuple and counts it as an overflow.


class RefIHT:
    def __init__(self, size: int) -> None:
        self.size = size
        self.overfull = 0
        self.table: dict[tuple[int, ...], int] = {}

    def index(self, key: tuple[int, ...], readonly: bool = False) -> int | None:
        if key in self.table:
            return self.table[key]
        if readonly:
            return None
        if len(self.table) >= self.size:
            self.overfull += 1
            return hash(key) % self.size
        self.table[key] = len(self.table)
        return self.table[key]


def ref_coords(numtilings: int, floats, ints=()) -> list[tuple[int, ...]]:
    q = [math.floor(f * numtilings) for f in floats]
    return [
        (t, *((qk + t * (2 * k + 1)) // numtilings for k, qk in enumerate(q)), *ints)
        for t in range(numtilings)
    ]


def ref_tiles(iht: RefIHT, numtilings: int, floats, ints=(), readonly=False) -> list:
    return [iht.index(c, readonly) for c in ref_coords(numtilings, floats, ints)]


# ----------------------------------------------------------------- helpers

MC_LOW, MC_HIGH = (-1.2, -0.07), (0.5, 0.07)  # mountain car's position and velocity


def active(coder: T.TileCoder, x) -> np.ndarray:
    out = np.empty(coder.grid.base.shape[0], dtype=np.int64)
    T.active_tiles(coder, np.asarray(x, dtype=np.float64), out)
    return out


def scaled(coder: T.TileCoder, x) -> list[float]:
    """The floats tiles3 is given: ``(x - low) * scale`` in float64, as the coder forms them."""
    g = coder.grid
    return [(float(v) - float(lo)) * float(s) for v, lo, s in zip(x, g.low, g.scale, strict=True)]


def box_points(rng, n, low, high, margin=0.0) -> np.ndarray:
    low, high = np.asarray(low), np.asarray(high)
    span = high - low
    return rng.uniform(low - margin * span, high + margin * span, size=(n, len(low)))


# ----------------------------------------------------------------- hashed = tiles3


def test_hashed_coder_gives_tiles3s_indices_on_the_mountain_car_box():
    spec = T.TileCoding(8, 8, MC_LOW, MC_HIGH, hashed_size=4096)
    coder = spec.arrays()
    ref = RefIHT(4096)
    rng = np.random.default_rng(1)
    # some points a little outside the box: negative and large coordinates, no clipping
    pts = box_points(rng, 3000, MC_LOW, MC_HIGH, margin=0.1)
    for x in pts:
        assert active(coder, x).tolist() == ref_tiles(ref, 8, scaled(coder, x))
    assert ref.overfull == 0  # the comparison ran without overflow ...
    assert T.iht_count(coder.iht) == len(ref.table) > 500  # ... over many distinct tiles
    assert T.iht_overflows(coder.iht) == 0


def test_the_memo_changes_no_index_nor_count_even_when_the_table_overflows():
    """active_tiles' memo of a hashed coder (a point in the box looked up by its unhashed
    cells) against the same coder without one, on points inside and outside the box,
    revisited, with a table small enough to overflow: the same indices and the same
    stored and overflow counts, look-up after look-up."""
    spec = T.TileCoding(4, (6, 5), MC_LOW, MC_HIGH, hashed_size=90)
    with_memo = spec.arrays()
    plain = spec.arrays()._replace(memo=np.empty(0, dtype=np.int64))
    assert with_memo.memo.shape == (4 * 7 * 6,)
    rng = np.random.default_rng(3)
    pts = box_points(rng, 400, MC_LOW, MC_HIGH, margin=0.15)
    pts = np.concatenate([pts, pts[rng.integers(0, 400, 800)]])  # revisits: memo hits
    for x in pts:
        assert active(with_memo, x).tolist() == active(plain, x).tolist()
        assert with_memo.iht.state.tolist() == plain.iht.state.tolist()
    assert T.iht_count(plain.iht) == 90 and T.iht_overflows(plain.iht) > 100
    kept = with_memo.memo[with_memo.memo >= 0]
    assert 0 < kept.size < with_memo.memo.size and kept.max() < 90


def test_hashed_tiles_with_ints_match_tiles3_until_overflow_and_stored_tuples_after():
    n, size = 8, 700
    iht = T.new_iht(size, 1 + 2 + 1)
    ref = RefIHT(size)
    rng = np.random.default_rng(2)
    out = np.empty(n, dtype=np.int64)
    overflowed_at = None
    for call in range(2500):
        floats = rng.uniform(-2.0, 10.0, size=2)  # tiles3 floats: one unit per tile
        a = int(rng.integers(3))
        before = ref.overfull
        want = ref_tiles(ref, n, floats.tolist(), [a])
        T.hashed_tiles(iht, n, floats, np.array([a], dtype=np.int64), out)
        assert T.iht_overflows(iht) == ref.overfull
        if overflowed_at is None and ref.overfull == before:
            assert out.tolist() == want
            continue
        overflowed_at = call if overflowed_at is None else overflowed_at
        for i, key in enumerate(ref_coords(n, floats.tolist(), [a])):
            if key in ref.table:
                assert out[i] == want[i]  # a stored tuple keeps its index
            else:
                assert 0 <= out[i] < size  # a fallback index (not Python's hash)
    assert overflowed_at is not None and 50 < overflowed_at < 1000
    assert T.iht_count(iht) == len(ref.table) == size
    assert T.iht_overflows(iht) == ref.overfull > 0


def test_hashed_hand_cases_overflow_and_readonly():
    # 2 tilings, tiles3 floats (one unit per tile): 0.6 -> q = floor(1.2) = 1;
    # tiling 0: (0, (1 + 0) // 2) = (0, 0) -> index 0; tiling 1: (1, (1 + 1) // 2) = (1, 1) -> 1
    iht = T.new_iht(3, 2)
    out = np.empty(2, dtype=np.int64)
    T.hashed_tiles(iht, 2, np.array([0.6]), NO_INTS, out)
    assert out.tolist() == [0, 1]
    # 1.1 -> q = 2: (0, 1) is new -> 2; (1, (2 + 1) // 2) = (1, 1) was seen -> 1
    T.hashed_tiles(iht, 2, np.array([1.1]), NO_INTS, out)
    assert out.tolist() == [2, 1]
    # -0.3 -> q = floor(-0.6) = -1: (0, -1 // 2) = (0, -1) and (1, 0 // 2) = (1, 0) are
    # new; readonly gives -1 for both and neither stores nor counts
    T.hashed_tiles(iht, 2, np.array([-0.3]), NO_INTS, out, True)
    assert out.tolist() == [-1, -1] and T.iht_count(iht) == 3 and T.iht_overflows(iht) == 0
    T.hashed_tiles(iht, 2, np.array([1.1]), NO_INTS, out, True)
    assert out.tolist() == [2, 1]  # readonly finds stored tuples
    # the table is full: (0, -1) and (1, 0) overflow, hashed into [0, 3)
    T.hashed_tiles(iht, 2, np.array([-0.3]), NO_INTS, out)
    first = out.tolist()
    assert all(0 <= i < 3 for i in first) and T.iht_overflows(iht) == 2
    T.hashed_tiles(iht, 2, np.array([-0.3]), NO_INTS, out)  # not stored: counted again,
    assert out.tolist() == first and T.iht_overflows(iht) == 4  # the same fallback
    # 5.0 -> q = 10: (0, 5) new, (1, 11 // 2) = (1, 5) new
    T.hashed_tiles(iht, 2, np.array([5.0]), NO_INTS, out)
    assert T.iht_overflows(iht) == 6
    T.hashed_tiles(iht, 2, np.array([0.6]), NO_INTS, out)
    assert out.tolist() == [0, 1] and T.iht_count(iht) == 3


def test_hashed_tiles_refuse_a_table_of_the_wrong_width():
    iht = T.new_iht(16, 3)
    with pytest.raises(ValueError, match="width"):
        T.hashed_tiles(iht, 2, np.array([0.5]), NO_INTS, np.empty(2, dtype=np.int64))


# ----------------------------------------------------------------- unhashed grid by hand


def test_unhashed_hand_cases_one_dimension():
    # 2 tilings over [0, 1), 2 tiles (width 0.5): s = 2x tiles, q = floor(2s) = floor(4x).
    # Tiling 0 (offset 0): c = q // 2 -> [0, .5) cell 0, [.5, 1) cell 1.
    # Tiling 1 (offset 1/2 tile): c = (q + 1) // 2 -> [0, .25) 0, [.25, .75) 1, [.75, 1) 2.
    # Cells per tiling 2 + 1 = 3, so tiling 1's indices are 3 + c.
    coder = T.TileCoding(2, 2, [0.0], [1.0]).arrays()
    assert active(coder, [0.1]).tolist() == [0, 3]
    assert active(coder, [0.3]).tolist() == [0, 4]
    assert active(coder, [0.6]).tolist() == [1, 4]
    assert active(coder, [0.9]).tolist() == [1, 5]
    assert active(coder, [1.0]).tolist() == [2, 5]  # the top edge: q = 4 -> c = 2, 2
    assert active(coder, [-3.0]).tolist() == [0, 3]  # clipped to the box
    assert active(coder, [7.0]).tolist() == [2, 5]


def test_unhashed_hand_case_two_dimensions():
    # 2 tilings, 2 x 2 tiles on [0, 1)^2; offsets (i * 1, i * 3) mod 2 = (i, i) halves.
    # cells = 3 * 3 = 9, flat = 3 c_0 + c_1.  x = (0.3, 0.8): q = (1, 3).
    # tiling 0: c = (1 // 2, 3 // 2) = (0, 1) -> 1; tiling 1: c = (2 // 2, 4 // 2) = (1, 2)
    # -> 9 + 5 = 14.
    coder = T.TileCoding(2, 2, [0.0, 0.0], [1.0, 1.0]).arrays()
    assert active(coder, [0.3, 0.8]).tolist() == [1, 14]
    # x = (0.1, 0.6): q = (0, 2): tiling 0 (0, 1) -> 1; tiling 1 (0, 1) -> 9 + 1 = 10
    assert active(coder, [0.1, 0.6]).tolist() == [1, 10]


def test_asymmetric_offsets_are_the_first_odd_integers_mod_n():
    off = T.asymmetric_offsets(8, 3)
    assert off[1].tolist() == [1, 3, 5]
    assert off[3].tolist() == [3, 9 % 8, 15 % 8]
    assert off[:, 1].tolist() == [0, 3, 6, 1, 4, 7, 2, 5]  # every eighth once
    assert off[0].tolist() == [0, 0, 0]


# ----------------------------------------------------------------- properties

PROP_LOW, PROP_HIGH, PROP_TILES = (-1.0, 0.0, 2.0), (1.0, 5.0, 3.0), (4, 5, 6)


@pytest.fixture(scope="module")
def prop_coder() -> T.TileCoder:
    return T.TileCoding(8, PROP_TILES, PROP_LOW, PROP_HIGH).arrays()


def test_unhashed_indices_one_per_tiling_within_its_block(prop_coder):
    spec = T.TileCoding(8, PROP_TILES, PROP_LOW, PROP_HIGH)
    assert spec.size == 8 * 5 * 6 * 7 and spec.cells == 210
    rng = np.random.default_rng(3)
    for x in box_points(rng, 2000, PROP_LOW, PROP_HIGH, margin=0.2):
        idx = active(prop_coder, x)
        assert idx.shape == (8,)
        assert ((idx >= np.arange(8) * 210) & (idx < np.arange(1, 9) * 210)).all()
    assert active(prop_coder, PROP_LOW)[0] == 0
    assert active(prop_coder, PROP_HIGH)[0] == 209  # the top corner is the last cell


def test_points_in_the_same_sub_tile_share_every_tile(prop_coder):
    rng = np.random.default_rng(4)
    g = prop_coder.grid
    kept = 0
    for x in box_points(rng, 1000, PROP_LOW, PROP_HIGH):
        s = (x - g.low) * g.scale
        y = g.low + (np.floor(s * 8) + rng.uniform(0, 1, 3)) / 8 / g.scale
        if (np.floor((y - g.low) * g.scale * 8) == np.floor(s * 8)).all():
            kept += 1
            assert active(prop_coder, x).tolist() == active(prop_coder, y).tolist()
    assert kept > 950


def test_points_a_tile_apart_share_no_tile(prop_coder):
    rng = np.random.default_rng(5)
    width = (np.array(PROP_HIGH) - np.array(PROP_LOW)) / np.array(PROP_TILES)
    kept = 0
    for x in box_points(rng, 1000, PROP_LOW, PROP_HIGH):
        k = rng.integers(3)
        y = x + rng.uniform(-0.9, 0.9, 3) * width  # near in the other dimensions
        y[k] = x[k] + rng.choice([-1, 1]) * rng.uniform(1.0, 1.5) * width[k]
        if not PROP_LOW[k] <= y[k] <= PROP_HIGH[k]:
            continue  # clipping would bring it nearer
        kept += 1
        assert not set(active(prop_coder, x)) & set(active(prop_coder, y))
    assert kept > 300


def test_shared_tiles_fall_linearly_along_one_dimension(prop_coder):
    # 8 tilings: 2k + 1 = 1, 3, 5 are odd, so each dimension's boundaries sit at all eight
    # eighths of a tile and moving q_k by m eighths changes exactly min(m, 8) tilings
    rng = np.random.default_rng(6)
    g = prop_coder.grid
    width = (np.array(PROP_HIGH) - np.array(PROP_LOW)) / np.array(PROP_TILES)
    seen = set()
    for x in box_points(rng, 2000, PROP_LOW, PROP_HIGH):
        k = rng.integers(3)
        y = x.copy()
        y[k] = x[k] + rng.uniform(0.0, 1.3) * width[k]
        if y[k] >= PROP_HIGH[k]:
            continue
        m = int(np.floor((y[k] - g.low[k]) * g.scale[k] * 8) - np.floor(s_k(g, x, k) * 8))
        shared = len(set(active(prop_coder, x)) & set(active(prop_coder, y)))
        assert shared == max(0, 8 - m)
        seen.add(shared)
    assert seen == set(range(9))


def s_k(g: T.Grid, x, k) -> float:
    return (x[k] - g.low[k]) * g.scale[k]


def test_unhashed_partition_is_tiles3s(prop_coder):
    # which tilings two nearby points share is the same as with tiles3's coordinates
    rng = np.random.default_rng(7)
    width = (np.array(PROP_HIGH) - np.array(PROP_LOW)) / np.array(PROP_TILES)
    for x in box_points(rng, 1000, PROP_LOW, PROP_HIGH):
        y = np.clip(x + rng.uniform(-0.7, 0.7, 3) * width, PROP_LOW, np.nextafter(PROP_HIGH, 0))
        ours = active(prop_coder, x) == active(prop_coder, y)
        cx = ref_coords(8, scaled(prop_coder, x))
        cy = ref_coords(8, scaled(prop_coder, y))
        assert ours.tolist() == [a == b for a, b in zip(cx, cy, strict=True)]


# ----------------------------------------------------------------- linear value, gradient


def test_value_and_gradient_step_over_the_active_tiles():
    spec = T.TileCoding(4, [3, 3], [0.0, 0.0], [1.0, 1.0])
    coder = spec.arrays()
    rng = np.random.default_rng(8)
    w = rng.normal(size=(3, spec.size))
    assert spec.weights(3).shape == (3, spec.size) and not spec.weights(3).any()
    idx = active(coder, [0.4, 0.7])
    assert T.tile_value(w, 1, idx) == pytest.approx(w[1, idx].sum())
    q = np.empty(3)
    T.tile_values(w, idx, q)
    assert q == pytest.approx(w[:, idx].sum(axis=1))
    alpha, delta = 0.5, 0.3
    T.add_to_tiles(w, 1, idx, alpha / 4 * delta)  # the value moves by alpha * delta
    q2 = np.empty(3)
    T.tile_values(w, idx, q2)
    assert q2 - q == pytest.approx([0.0, alpha * delta, 0.0])
    # the same through the flat view: feature i of action a is a * size + i
    assert w.reshape(-1)[1 * spec.size + idx].sum() == pytest.approx(q2[1])


# ----------------------------------------------------------------- RBF lattice


def rbf(spec: T.RBFLattice, x) -> np.ndarray:
    out = np.empty(spec.size)
    T.rbf_features(spec.arrays(), np.asarray(x, dtype=np.float64), spec.normalized, out)
    return out


def test_rbf_hand_values_at_a_centre_and_half_way():
    # centres 0, 1, 2 (spacing 1), sigma = 1 spacing: exp(-d^2 / 2)
    spec = T.RBFLattice(3, [0.0], [2.0])
    assert spec.size == 3 and spec.spacing() == (1.0,)
    assert rbf(spec, [1.0]) == pytest.approx([math.exp(-0.5), 1.0, math.exp(-0.5)])
    # half-way between centres 0 and 1: distances 1/2, 1/2, 3/2
    half = [math.exp(-1 / 8), math.exp(-1 / 8), math.exp(-9 / 8)]
    assert rbf(spec, [0.5]) == pytest.approx(half)
    norm = T.RBFLattice(3, [0.0], [2.0], normalized=True)
    assert rbf(norm, [0.5]) == pytest.approx(np.array(half) / sum(half))
    # sigma in input units: sigma = 0.5 -> exp(-d^2 / 0.5)
    inp = T.RBFLattice(3, [0.0], [2.0], sigma=0.5, sigma_units="input")
    assert rbf(inp, [0.0]) == pytest.approx([1.0, math.exp(-2.0), math.exp(-8.0)])
    half_spacing = T.RBFLattice(3, [0.0], [4.0], sigma=0.5)  # spacing 2 -> sigma 1 again
    assert rbf(half_spacing, [2.0]) == pytest.approx([math.exp(-2.0), 1.0, math.exp(-2.0)])


def test_rbf_lattice_is_row_major_products():
    spec = T.RBFLattice([2, 3], [0.0, 0.0], [1.0, 4.0], sigma=[1.0, 0.5])
    assert spec.size == 6 and spec.spacing() == (1.0, 2.0)
    x = np.array([0.3, 2.5])
    c0, c1 = spec.center_coordinates()
    assert c1.tolist() == [0.0, 2.0, 4.0]
    want = [
        math.exp(-((x[0] - c0[i]) ** 2) / 2.0) * math.exp(-((x[1] - c1[j]) ** 2) / 2.0)
        for i in range(2)
        for j in range(3)
    ]
    assert rbf(spec, x) == pytest.approx(want)
    one = T.RBFLattice([1, 2], [0.0, 0.0], [2.0, 1.0])  # one centre: the middle
    assert one.center_coordinates()[0].tolist() == [1.0] and one.spacing()[0] == 2.0


def test_normalised_features_sum_to_one_even_far_away():
    spec = T.RBFLattice([4, 5, 3], [-1.0, 0.0, 0.0], [1.0, 1.0, 9.0], normalized=True)
    lat = spec.arrays()
    out = np.empty(spec.size)
    rng = np.random.default_rng(9)
    for x in box_points(rng, 200, spec.low, spec.high, margin=0.5):
        T.rbf_features(lat, x, True, out)
        assert out.sum() == pytest.approx(1.0) and (out > 0).all()
    far = T.RBFLattice(3, [0.0], [1.0], sigma=0.01, normalized=True)
    f = rbf(far, [1e4])  # each Gaussian underflows; normalised, the nearest centre has it all
    assert np.isfinite(f).all() and f == pytest.approx([0.0, 0.0, 1.0])
    w = np.arange(spec.size * 2, dtype=np.float64).reshape(2, -1)
    assert T.dense_value(w, 1, out) == pytest.approx(w[1] @ out)
    T.add_dense(w, 0, out, 2.0)
    assert w[0] == pytest.approx(np.arange(spec.size) + 2.0 * out)


# ----------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"n_tilings": 0}, "n_tilings"),
        ({"n_tilings": 2.5}, "n_tilings"),
        ({"tiles": [4, 0]}, r"tiles\[1\]"),
        ({"tiles": [4, 4, 4]}, "tiles"),
        ({"high": [1.0, 0.0]}, r"high\[1\]"),
        ({"high": [1.0]}, "high"),
        ({"low": [float("nan"), 0.0]}, r"low\[0\]"),
        ({"low": [-math.inf, 0.0]}, r"low\[0\]"),
        ({"low": "ab"}, "low"),
        ({"hashed_size": 0}, "hashed_size"),
        ({"hashed_size": 4.5}, "hashed_size"),
        ({"tiles": 10**9, "n_tilings": 8, "low": [0.0] * 4, "high": [1.0] * 4}, "tiles"),
    ],
)
def test_tile_coding_refuses_bad_fields_naming_them(kwargs, field):
    fields = {"n_tilings": 8, "tiles": 4, "low": [0.0, 0.0], "high": [1.0, 1.0]} | kwargs
    with pytest.raises(ConfigError, match=field):
        T.TileCoding(**fields)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"centers": [3, 0]}, r"centers\[1\]"),
        ({"sigma": 0.0}, r"sigma\[0\]"),
        ({"sigma": [1.0, -1.0]}, r"sigma\[1\]"),
        ({"sigma": [1.0, math.inf]}, r"sigma\[1\]"),
        ({"normalized": "yes"}, "normalized"),
        ({"sigma_units": "metres"}, "sigma_units"),
        ({"low": [0.0, 2.0]}, r"high\[1\]"),
    ],
)
def test_rbf_lattice_refuses_bad_fields_naming_them(kwargs, field):
    fields = {"centers": 3, "low": [0.0, 0.0], "high": [1.0, 1.0]} | kwargs
    with pytest.raises(ConfigError, match=field):
        T.RBFLattice(**fields)


def test_specs_are_frozen_and_normalised():
    spec = T.TileCoding(8, 4, [0, 0], [1, 1])
    assert spec.tiles == (4, 4) and spec.low == (0.0, 0.0) and spec.size == 8 * 25
    assert T.TileCoding(8, 4, 0.0, 1.0, hashed_size=64).size == 64
    with pytest.raises(FrozenInstanceError):
        spec.n_tilings = 4  # type: ignore[misc]
    with pytest.raises(ConfigError, match="n_actions"):
        spec.weights(0)
    with pytest.raises(ConfigError, match="size"):
        T.new_iht(-1, 3)
