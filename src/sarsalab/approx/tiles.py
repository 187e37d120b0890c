"""Linear feature approximators: tile coding (CMAC, thesis section 3.1.2) and an RBF
lattice (section 3.1.3), as compiled helpers over NumPy arrays.

Both give ``Q(x, a) = sum_i w[a, i] phi_i(x)``: a sum of weights over a fixed feature
vector, so ``dQ/dw[a, i] = phi_i(x)`` and a learner applies the spine of
:mod:`sarsalab.rules` (``w += d_new * g + d_old * e``) with ``g = eta * phi`` on row ``a``.
They know nothing of rules or worlds.

**Weights** are one C-contiguous float64 array shaped ``(n_actions, size)`` (a state
value is ``n_actions = 1``, ``a = 0``).  Its flat view ``w.reshape(-1)`` numbers feature
``i`` of action ``a`` as ``a * size + i``, which is the flat index an eligibility ring of
:mod:`sarsalab.approx.table` would buffer.

Tile coding (CMAC; Albus 1981; Sutton & Barto 2nd ed., section 9.5.4)
--------------------------------------------------------------------
``n`` tilings of a box ``[low, high]`` of ``d`` real inputs, each tiling a grid of
``tiles[k]`` tiles of width ``(high[k] - low[k]) / tiles[k]`` per dimension.  A point is
measured in tile widths, ``s_k = (x_k - low_k) * scale_k`` with ``scale_k = tiles[k] /
(high[k] - low[k])``, and quantised to ``1/n`` of a tile, ``q_k = floor(s_k n)``.  With
*the usual asymmetric offsets* tiling ``i`` is displaced by ``i (1, 3, 5, 7, ...) / n`` of
a tile width in the successive dimensions (the first odd integers; S&B 9.5.4, and Sutton's
tiles3, incompleteideas.net/tiles/tiles3.html), and the point's tile coordinate in
dimension ``k`` is ``(q_k + i (2k + 1)) // n`` (the point moves forward by the
displacement, i.e. the tiling's boundaries move back by it, as in tiles3).  The ``n``
active features are one tile of each tiling; the value is the sum of their weights (the
thesis: "summing together the values found for the current state from each of the lookup
tables").

Along one dimension ``k`` the boundaries of the ``n`` tilings lie at ``i (2k+1) / n``
(mod 1) tile widths; when ``2k + 1`` and ``n`` have no common factor (``n`` a power of
two, as S&B recommend, with ``n >= 4 d``) these are all ``n`` multiples of ``1/n``, so a
point moved along that dimension alone keeps ``max(0, n - (q'_k - q_k))`` of its ``n``
tiles: generalisation falls linearly over one tile width, and two points at least one
tile width apart in some dimension share no tile.

Two index schemes:

*unhashed grid* (:func:`grid_tiles`, :class:`Grid`)
    The displacement of tiling ``i`` in dimension ``k`` is taken modulo one tile,
    ``o_ik = (i (2k + 1)) mod n`` (in ``1/n`` of a tile), so the coordinate ``c_k = (q_k +
    o_ik) // n`` is in ``[0, tiles[k]]``: ``tiles[k] + 1`` cells per dimension, the one
    more because the offset pushes points into a further tile.  The partition is exactly
    tiles3's (its coordinates are these plus the integer ``(i (2k+1)) // n`` per tiling
    and dimension).  Each tiling owns a block of
    ``cells = prod(tiles + 1)`` features; the active index is ``i * cells + flat(c)``
    (row-major, last dimension fastest), the size ``n * cells`` known in advance.  Inputs
    are clipped to the closed box (a point outside counts as on its edge; NaN as ``low``).

*hashed index table* (:func:`hashed_tiles`, :class:`IHT`; tiles3's ``IHT``)
    As tiles3's ``tiles(iht, numtilings, floats, ints)``: the floats are already scaled so
    that one tile is one unit (for a box, ``s_k`` above: :func:`box_hashed_tiles`), and the
    coordinates of tiling ``i`` are the tuple ``(i, (q_0 + i) // n, (q_1 + 3 i) // n, ...,
    (q_{d-1} + (2d-1) i) // n, ints...)`` with ``q_k = floor(floats[k] * n)`` and ``//``
    floor division (negative coordinates included).  No clipping: like tiles3 the hashed
    coder has no boundary.  An index table gives each new coordinate tuple the next free
    index in order of first appearance (tilings in order within a call), until ``size``
    tuples are stored; after that a tuple not yet stored gets ``hash(coords) % size``
    and counts one *overflow* (tiles3's ``overfullCount``; it is not stored, so asking
    again counts again), while stored tuples keep their indices.  ``readonly`` returns -1
    for a tuple not stored (tiles3 returns None) and never stores or counts.

The IHT in numba
----------------
An open-addressing hash table in NumPy arrays (no typed dict, no allocation per call; a
record of arrays passes into compiled loops without reference counting):

``keys`` (``size x width`` int64)
    row ``j`` holds the coordinate tuple that was given index ``j``; ``width = 1 + d +
    n_ints`` is fixed when the table is made;
``slots`` (int64, a power of two ``>= 2 size``, ``-1`` = empty)
    the index stored in each slot; a tuple's home slot is its 64-bit hash masked, then
    linear probing.  Lookup compares the whole tuple with ``keys`` row by row, so two
    tuples are the same entry exactly when they are equal, as in a Python dict; the load
    factor stays at most 1/2, so a probe always ends at an empty slot;
``state`` (2 int64)
    ``[count, overflows]``: tuples stored and overflow look-ups;
``coords`` (``width`` int64)
    scratch for the tuple being looked up (one table serves one thread).

The indices are therefore equal to tiles3's for any sequence of queries until the table is
full, and stay equal for every tuple stored before that.  The overflow fallback is not
tiles3's: tiles3 returns Python's ``hash(tuple(coords)) % size`` (the tuple hash of
CPython, xxHash-based since 3.8; deterministic for ints but not reproduced here), this
module a splitmix64-style mix of the coordinates (:func:`coords_hash`, the same hash that
places tuples in ``slots``) modulo ``size``.  Both are in ``[0, size)``; which colliding
tiles they pick differ.  Coordinates must fit int64 (``|floats * n| < 2**62``); tiles3's
Python integers have no such bound.

Using the active set (linear value and its gradient)
---------------------------------------------------
``Q(x, a) = sum_j w[a, idx[j]]`` (:func:`tile_value`); its gradient is 1 on each active
feature (twice on a feature that appears twice, possible only after an overflow), so a
gradient step with step size ``alpha / n`` is ``w[a, idx] += alpha / n * delta``
(:func:`add_to_tiles`), and with an eligibility vector ``e`` over the same features
(accumulating: ``e[a, idx] += 1``, i.e. ``add_to_tiles(e, a, idx, 1.0)``; replacing: set
to 1) the trace update is ``w += alpha / n * delta * e; e *= gamma * lambda``.  Dividing
``alpha`` by ``n`` keeps the step of the *value* at ``alpha * delta`` whatever the number
of tilings.

RBF lattice (section 3.1.3)
---------------------------
Gaussians on a regular lattice: ``centers[k] >= 1`` per dimension, evenly spaced from
``low[k]`` to ``high[k]`` inclusive (spacing ``h_k = (high[k] - low[k]) / (centers[k] -
1)``; one centre sits at the middle and takes ``h_k = high[k] - low[k]``), and

    phi_j(x) = exp(-sum_k (x_k - c_{k, j_k})^2 / (2 sigma_k^2))

with ``sigma_k = sigma * h_k`` (``sigma_units = "spacing"``, the default) or ``sigma_k =
sigma`` in input units (``"input"``).  Normalised features are ``phi_j / sum_l phi_l``
(they sum to 1; computed with each dimension's largest factor taken out, so they never
underflow to 0/0).  Features are numbered row-major over the lattice, last dimension
fastest.  The value is ``w[a] . phi`` (:func:`dense_value`), its gradient ``phi``
(:func:`add_dense`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from sarsalab.validation import ConfigError, check_choice, check_int, check_range

SIGMA_UNITS = ("spacing", "input")
#: the largest feature count accepted (an index must fit int64 with room to spare)
MAX_SIZE = 1 << 62
#: the most unhashed-grid cells a hashed coder keeps a memo of (8 MB of int64)
MEMO_MAX = 1 << 20

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)


# --------------------------------------------------------------------------- records


class Grid(NamedTuple):
    """The box and the unhashed layout of a tile coder (module docstring): per dimension
    ``low`` and ``scale`` (tiles per input unit, float64) and ``tiles`` (int64), the
    offsets ``offsets[i, k] = (i (2k + 1)) mod n`` (int64, ``n x d``), the row-major
    ``strides`` of a tiling's ``tiles + 1`` cells per dimension, and ``base[i] = i *
    cells``, the first index of tiling ``i``."""

    low: np.ndarray
    scale: np.ndarray
    tiles: np.ndarray
    offsets: np.ndarray
    strides: np.ndarray
    base: np.ndarray


class IHT(NamedTuple):
    """tiles3's index hash table as arrays (module docstring): ``keys`` (``size x
    width``), ``slots`` (power of two, -1 empty), ``state = [count, overflows]`` and the
    scratch ``coords``."""

    keys: np.ndarray
    slots: np.ndarray
    state: np.ndarray
    coords: np.ndarray


class TileCoder(NamedTuple):
    """What :func:`active_tiles` takes: the :class:`Grid`, an :class:`IHT` (empty,
    ``size`` 0, for the unhashed grid) and, for a hashed coder of a box, ``memo``: the IHT's
    index of each unhashed-grid feature's coordinate tuple (-1 not known yet; empty when the
    grid is too large to keep, :data:`MEMO_MAX`).  See :func:`active_tiles`."""

    grid: Grid
    iht: IHT
    memo: np.ndarray


class Lattice(NamedTuple):
    """An RBF lattice: ``centers`` (``d x m_max``, row ``k`` the ``counts[k]`` centres of
    dimension ``k``), ``inv_two_var = 1 / (2 sigma_k^2)`` and the scratch ``factors``
    (``d x m_max``, the one-dimensional Gaussians of the current point)."""

    centers: np.ndarray
    counts: np.ndarray
    inv_two_var: np.ndarray
    factors: np.ndarray


def asymmetric_offsets(n_tilings: int, dims: int) -> np.ndarray:
    """``(i (2k + 1)) mod n`` for tiling ``i`` and dimension ``k`` (int64, ``n x d``): the
    displacement of each tiling in ``1/n`` of a tile width, reduced modulo one tile."""
    i = np.arange(n_tilings, dtype=np.int64)[:, None]
    k = np.arange(dims, dtype=np.int64)[None, :]
    return (i * (2 * k + 1)) % n_tilings


def new_iht(size: int, width: int) -> IHT:
    """An empty index hash table for ``size`` indices and coordinate tuples of ``width``
    integers (``1 + len(floats) + len(ints)``); ``size`` 0 makes the empty placeholder of an
    unhashed :class:`TileCoder`."""
    size = check_int("size", size, lo=0)
    width = check_int("width", width, lo=1)
    capacity = 1 << max(1, (2 * size - 1).bit_length())
    return IHT(
        np.zeros((size, width), dtype=np.int64),
        np.full(capacity, -1, dtype=np.int64),
        np.zeros(2, dtype=np.int64),
        np.zeros(width, dtype=np.int64),
    )


def iht_count(iht: IHT) -> int:
    """Coordinate tuples stored (tiles3's ``iht.count()``)."""
    return int(iht.state[0])


def iht_overflows(iht: IHT) -> int:
    """Look-ups of a new tuple after the table was full (tiles3's ``overfullCount``)."""
    return int(iht.state[1])


# --------------------------------------------------------------------------- kernels


@njit(cache=True, inline="always", error_model="numpy")
def coords_hash(coords: np.ndarray) -> np.uint64:
    """A 64-bit hash of an int64 array (each value folded in with a splitmix64 step):
    places tuples in the IHT's slots and, modulo the size, indexes an overflowing tuple."""
    h = _GOLDEN
    for j in range(coords.shape[0]):
        z = (h ^ np.uint64(coords[j])) + _GOLDEN
        z = (z ^ (z >> _S30)) * _MIX1
        z = (z ^ (z >> _S27)) * _MIX2
        h = z ^ (z >> _S31)
    return h


@njit(cache=True, inline="always", error_model="numpy")
def iht_index(iht: IHT, readonly: bool) -> int:
    """The index of the tuple in ``iht.coords`` (tiles3's ``IHT.getindex``): its stored
    index; else, unless ``readonly`` (then -1), the next free index, or once the table is
    full its hash modulo the size (counted as an overflow)."""
    keys, slots, state, coords = iht
    width = coords.shape[0]
    h = coords_hash(coords)
    mask = slots.shape[0] - 1
    p = np.int64(h & np.uint64(mask))
    while True:
        e = slots[p]
        if e < 0:
            break
        same = True
        for j in range(width):
            if keys[e, j] != coords[j]:
                same = False
                break
        if same:
            return e
        p = (p + 1) & mask
    if readonly:
        return np.int64(-1)
    count = state[0]
    size = keys.shape[0]
    if count >= size:
        state[1] += 1
        return np.int64(h % np.uint64(size))
    for j in range(width):
        keys[count, j] = coords[j]
    slots[p] = count
    state[0] = count + 1
    return count


@njit(cache=True, inline="always", error_model="numpy")
def _hashed(iht, n, v, low, scale, box, ints, n_ints, out, readonly):
    """tiles3's ``tiles``: floats ``v`` (or, with ``box``, ``(v - low) * scale``)."""
    coords = iht.coords
    d = v.shape[0]
    if coords.shape[0] != 1 + d + n_ints:
        raise ValueError("IHT width must be 1 + len(floats) + len(ints)")
    for i in range(n):
        coords[0] = i
        b = i
        for k in range(d):
            f = (v[k] - low[k]) * scale[k] if box else v[k]
            q = np.int64(math.floor(f * n))
            coords[1 + k] = (q + b) // n
            b += 2 * i
        for j in range(n_ints):
            coords[1 + d + j] = ints[j]
        out[i] = iht_index(iht, readonly)


@njit(cache=True, inline="always", error_model="numpy")
def hashed_tiles(
    iht: IHT,
    n_tilings: int,
    floats: np.ndarray,
    ints: np.ndarray,
    out: np.ndarray,
    readonly: bool = False,
) -> None:
    """The ``n_tilings`` indices of tiles3's ``tiles(iht, n_tilings, floats, ints,
    readonly)`` written into ``out`` (int64; ``floats`` float64 already scaled so one tile
    is one unit, ``ints`` int64, possibly empty).  The table's width must be ``1 +
    len(floats) + len(ints)``."""
    _hashed(iht, n_tilings, floats, floats, floats, False, ints, ints.shape[0], out, readonly)


@njit(cache=True, inline="always", error_model="numpy")
def box_hashed_tiles(
    grid: Grid, iht: IHT, x: np.ndarray, out: np.ndarray, readonly: bool = False
) -> None:
    """:func:`hashed_tiles` of the box's scaled inputs ``(x - low) * scale`` (no ints, not
    clipped)."""
    n = grid.base.shape[0]
    _hashed(iht, n, x, grid.low, grid.scale, True, iht.coords, 0, out, readonly)


@njit(cache=True, inline="always", error_model="numpy")
def grid_tiles(grid: Grid, x: np.ndarray, out: np.ndarray) -> None:
    """The ``n`` active indices of the unhashed grid for the point ``x`` (module
    docstring), written into ``out`` (int64): ``i * cells + flat(c)``, ``c_k = (q_k +
    o_ik) // n``, ``x`` clipped to the box."""
    low, scale, tiles, offsets, strides, base = grid
    n = base.shape[0]
    for i in range(n):
        out[i] = base[i]
    for k in range(low.shape[0]):
        s = (x[k] - low[k]) * scale[k]
        if not s >= 0.0:
            s = 0.0
        elif s > tiles[k]:
            s = np.float64(tiles[k])
        q = np.int64(math.floor(s * n))
        for i in range(n):
            out[i] += ((q + offsets[i, k]) // n) * strides[k]


@njit(cache=True, inline="always", error_model="numpy")
def _in_box(grid: Grid, x: np.ndarray) -> bool:
    """``0 <= (x_k - low_k) scale_k <= tiles_k`` for every input (False for NaN): the
    point needs no clipping, so its unhashed cells name its hashed tuples one to one."""
    for k in range(grid.low.shape[0]):
        s = (x[k] - grid.low[k]) * grid.scale[k]
        if not (s >= 0.0 and s <= grid.tiles[k]):
            return False
    return True


@njit(cache=True, inline="always", error_model="numpy")
def _hashed_tiling(grid: Grid, iht: IHT, x: np.ndarray, i: int) -> int:
    """:func:`box_hashed_tiles`'s index for tiling ``i`` alone."""
    coords = iht.coords
    n = grid.base.shape[0]
    coords[0] = i
    b = i
    for k in range(grid.low.shape[0]):
        q = np.int64(math.floor((x[k] - grid.low[k]) * grid.scale[k] * n))
        coords[1 + k] = (q + b) // n
        b += 2 * i
    return iht_index(iht, False)


@njit(cache=True, inline="always", error_model="numpy")
def active_tiles(coder: TileCoder, x: np.ndarray, out: np.ndarray) -> None:
    """The active indices of a :class:`TileCoder` for the point ``x`` into ``out``: the
    hashed table's when it has a size, else the unhashed grid's.

    A hashed coder with a ``memo`` looks a point inside its box up by its unhashed cells
    first: tiling ``i``'s cell ``c`` and its hashed tuple ``(i, c_k + (i (2k + 1)) // n)``
    (module docstring) determine each other, so ``memo[i * cells + flat(c)]`` can keep the
    table's index of the tuple once the table has given it one.  A miss asks the table, in
    tiling order as :func:`box_hashed_tiles` does, so every index is the same as without
    the memo, stored tuples are counted the same, and a tuple the full table could not
    store (an overflow) is never kept, so it is asked for, and counted, every time.  It
    saves the hashing and probing, most of a hashed coder's time."""
    iht = coder.iht
    if iht.keys.shape[0] == 0:
        grid_tiles(coder.grid, x, out)
        return
    memo = coder.memo
    grid = coder.grid
    if memo.shape[0] == 0 or not _in_box(grid, x):
        box_hashed_tiles(grid, iht, x, out, False)
        return
    grid_tiles(grid, x, out)
    for i in range(grid.base.shape[0]):
        cell = out[i]
        e = memo[cell]
        if e < 0:
            overflows = iht.state[1]
            e = _hashed_tiling(grid, iht, x, i)
            if iht.state[1] == overflows:
                memo[cell] = e
        out[i] = e


@njit(cache=True, inline="always", error_model="numpy")
def tile_value(w: np.ndarray, a: int, idx: np.ndarray) -> float:
    """``Q(x, a) = sum_j w[a, idx[j]]`` over the active indices ``idx``."""
    s = 0.0
    for j in range(idx.shape[0]):
        s += w[a, idx[j]]
    return s


@njit(cache=True, inline="always", error_model="numpy")
def tile_values(w: np.ndarray, idx: np.ndarray, out: np.ndarray) -> None:
    """:func:`tile_value` of every action into ``out`` (length ``w.shape[0]``)."""
    for a in range(w.shape[0]):
        s = 0.0
        for j in range(idx.shape[0]):
            s += w[a, idx[j]]
        out[a] = s


@njit(cache=True, inline="always", error_model="numpy")
def add_to_tiles(v: np.ndarray, a: int, idx: np.ndarray, amount: float) -> None:
    """``v[a, idx[j]] += amount`` for each active index: the gradient step of
    :func:`tile_value` (``amount = alpha / n * delta``) or an accumulating trace
    (``amount = 1``) on weights or traces shaped ``(n_actions, size)``."""
    for j in range(idx.shape[0]):
        v[a, idx[j]] += amount


@njit(cache=True, inline="always", error_model="numpy")
def rbf_features(lat: Lattice, x: np.ndarray, normalized: bool, out: np.ndarray) -> None:
    """The lattice's Gaussian features of ``x`` into ``out`` (float64, ``prod(counts)``),
    normalised to sum 1 if ``normalized`` (module docstring)."""
    centers, counts, inv_two_var, factors = lat
    d = counts.shape[0]
    for k in range(d):
        m = counts[k]
        least = np.inf
        for j in range(m):
            z = x[k] - centers[k, j]
            e = z * z * inv_two_var[k]
            factors[k, j] = e
            if e < least:
                least = e
        if not normalized:
            least = 0.0
        for j in range(m):
            factors[k, j] = math.exp(least - factors[k, j])
    # outer product, expanded in place from the back (row-major, last dimension fastest)
    out[0] = 1.0
    cur = 1
    for k in range(d):
        m = counts[k]
        for f in range(cur - 1, -1, -1):
            base = out[f]
            for j in range(m - 1, -1, -1):
                out[f * m + j] = base * factors[k, j]
        cur *= m
    if normalized:
        total = 0.0
        for f in range(cur):
            total += out[f]
        for f in range(cur):
            out[f] /= total


@njit(cache=True, inline="always", error_model="numpy")
def dense_value(w: np.ndarray, a: int, phi: np.ndarray) -> float:
    """``Q(x, a) = w[a] . phi`` for a dense feature vector ``phi``."""
    s = 0.0
    for i in range(phi.shape[0]):
        s += w[a, i] * phi[i]
    return s


@njit(cache=True, inline="always", error_model="numpy")
def add_dense(v: np.ndarray, a: int, phi: np.ndarray, amount: float) -> None:
    """``v[a] += amount * phi``: the gradient step of :func:`dense_value` or an
    accumulating trace."""
    for i in range(phi.shape[0]):
        v[a, i] += amount * phi[i]


# --------------------------------------------------------------------------- specs


def _per_dim(name: str, value, dims: int | None) -> tuple:
    """``value`` as a tuple of ``dims`` entries (a scalar is repeated)."""
    if isinstance(value, (str, bytes)):
        raise ConfigError(f"{name} must be a number or a sequence of numbers, got {value!r}")
    if isinstance(value, Sequence) or isinstance(value, np.ndarray):
        items = tuple(np.asarray(value).reshape(-1).tolist())
        if len(items) == 0:
            raise ConfigError(f"{name} must have at least one entry")
        if dims is not None and len(items) != dims:
            raise ConfigError(f"{name} has {len(items)} entries; the box has {dims} dimensions")
        return items
    return (value,) * (1 if dims is None else dims)


def _box(low, high, counts_name: str, counts) -> tuple[tuple, tuple, tuple]:
    """Validated ``(low, high, counts)`` per dimension (``counts`` may be a scalar)."""
    lo = tuple(check_range(f"low[{k}]", v) for k, v in enumerate(_per_dim("low", low, None)))
    d = len(lo)
    hi = tuple(check_range(f"high[{k}]", v) for k, v in enumerate(_per_dim("high", high, d)))
    for k in range(d):
        for name, v in ((f"low[{k}]", lo[k]), (f"high[{k}]", hi[k])):
            if not math.isfinite(v):
                raise ConfigError(f"{name} must be finite, got {v!r}")
        if not hi[k] > lo[k]:
            raise ConfigError(f"high[{k}] = {hi[k]!r} must be greater than low[{k}] = {lo[k]!r}")
    cnt = tuple(
        check_int(f"{counts_name}[{k}]", v, lo=1)
        for k, v in enumerate(_per_dim(counts_name, counts, d))
    )
    return lo, hi, cnt


@dataclass(frozen=True)
class TileCoding:
    """Tile coding of the box ``[low, high]`` (one entry per input; a scalar for one
    input) with ``n_tilings`` tilings of ``tiles`` tiles per dimension (an int for every
    dimension, or one per dimension) and the asymmetric offsets; unhashed grid unless
    ``hashed_size`` is given (then tiles3's index hash table of that size).  Fields are
    validated and stored as tuples."""

    n_tilings: int
    tiles: int | Sequence[int]
    low: float | Sequence[float]
    high: float | Sequence[float]
    hashed_size: int | None = None

    def __post_init__(self) -> None:
        n = check_int("n_tilings", self.n_tilings, lo=1)
        lo, hi, tiles = _box(self.low, self.high, "tiles", self.tiles)
        hashed = None
        if self.hashed_size is not None:
            hashed = check_int("hashed_size", self.hashed_size, lo=1, hi=MAX_SIZE)
        elif n * math.prod(t + 1 for t in tiles) > MAX_SIZE:
            raise ConfigError(f"tiles = {tiles} make more than 2**62 features; use hashed_size")
        for name, v in (("n_tilings", n), ("tiles", tiles), ("low", lo), ("high", hi)):
            object.__setattr__(self, name, v)
        object.__setattr__(self, "hashed_size", hashed)

    @property
    def dims(self) -> int:
        """The number of inputs ``d``."""
        return len(self.low)

    @property
    def cells(self) -> int:
        """Cells per tiling of the unhashed grid, ``prod(tiles + 1)``."""
        return math.prod(t + 1 for t in self.tiles)

    @property
    def size(self) -> int:
        """The number of features: ``hashed_size``, else ``n_tilings * cells``."""
        return self.hashed_size if self.hashed_size is not None else self.n_tilings * self.cells

    def grid(self) -> Grid:
        """The :class:`Grid` arrays of this coding."""
        n, d = self.n_tilings, self.dims
        tiles = np.array(self.tiles, dtype=np.int64)
        low = np.array(self.low, dtype=np.float64)
        scale = tiles / (np.array(self.high, dtype=np.float64) - low)
        strides = np.ones(d, dtype=np.int64)
        for k in range(d - 2, -1, -1):
            strides[k] = strides[k + 1] * (tiles[k + 1] + 1)
        base = np.arange(n, dtype=np.int64) * self.cells
        return Grid(low, scale, tiles, asymmetric_offsets(n, d), strides, base)

    def arrays(self) -> TileCoder:
        """A fresh :class:`TileCoder` for :func:`active_tiles` (a hashed coding's table
        starts empty and fills as points are coded: one coder per learner)."""
        cells = self.n_tilings * self.cells
        memo = cells if self.hashed_size and cells <= MEMO_MAX else 0
        return TileCoder(
            self.grid(),
            new_iht(self.hashed_size or 0, 1 + self.dims),
            np.full(memo, -1, dtype=np.int64),
        )

    def weights(self, n_actions: int = 1, value: float = 0.0) -> np.ndarray:
        """Weights ``(n_actions, size)`` all equal to ``value``."""
        n_actions = check_int("n_actions", n_actions, lo=1)
        return np.full((n_actions, self.size), float(value), dtype=np.float64)


@dataclass(frozen=True)
class RBFLattice:
    """Gaussian features on a lattice of ``centers`` per dimension (an int for every
    dimension or one per dimension) spread evenly over ``[low, high]`` (ends included),
    of width ``sigma`` (one or one per dimension; in lattice spacings unless
    ``sigma_units = "input"``), optionally normalised to sum 1."""

    centers: int | Sequence[int]
    low: float | Sequence[float]
    high: float | Sequence[float]
    sigma: float | Sequence[float] = 1.0
    normalized: bool = False
    sigma_units: str = "spacing"

    def __post_init__(self) -> None:
        lo, hi, centers = _box(self.low, self.high, "centers", self.centers)
        d = len(lo)
        sigma = tuple(
            check_range(f"sigma[{k}]", v, 0.0, None, lo_open=True)
            for k, v in enumerate(_per_dim("sigma", self.sigma, d))
        )
        for k, v in enumerate(sigma):
            if not math.isfinite(v):
                raise ConfigError(f"sigma[{k}] must be finite, got {v!r}")
        if not isinstance(self.normalized, (bool, np.bool_)):
            raise ConfigError(f"normalized must be True or False, got {self.normalized!r}")
        check_choice("sigma_units", self.sigma_units, SIGMA_UNITS, "sigma units")
        if math.prod(centers) > MAX_SIZE:
            raise ConfigError(f"centers = {centers} make more than 2**62 features")
        for name, v in (("centers", centers), ("low", lo), ("high", hi), ("sigma", sigma)):
            object.__setattr__(self, name, v)
        object.__setattr__(self, "normalized", bool(self.normalized))

    @property
    def dims(self) -> int:
        """The number of inputs ``d``."""
        return len(self.low)

    @property
    def size(self) -> int:
        """The number of features, ``prod(centers)``."""
        return math.prod(self.centers)

    def spacing(self) -> tuple[float, ...]:
        """The lattice spacing per dimension (``high - low`` for a single centre)."""
        return tuple(
            (h - lo) / (m - 1) if m > 1 else h - lo
            for m, lo, h in zip(self.centers, self.low, self.high, strict=True)
        )

    def center_coordinates(self) -> list[np.ndarray]:
        """The centres of each dimension (float64 arrays)."""
        out = []
        for m, lo, h in zip(self.centers, self.low, self.high, strict=True):
            out.append(np.linspace(lo, h, m) if m > 1 else np.array([(lo + h) / 2.0]))
        return out

    def arrays(self) -> Lattice:
        """The :class:`Lattice` for :func:`rbf_features` (its scratch is per learner)."""
        d, m_max = self.dims, max(self.centers)
        centers = np.zeros((d, m_max), dtype=np.float64)
        for k, c in enumerate(self.center_coordinates()):
            centers[k, : c.shape[0]] = c
        widths = np.array(self.sigma, dtype=np.float64)
        if self.sigma_units == "spacing":
            widths = widths * np.array(self.spacing(), dtype=np.float64)
        return Lattice(
            centers,
            np.array(self.centers, dtype=np.int64),
            1.0 / (2.0 * widths * widths),
            np.zeros((d, m_max), dtype=np.float64),
        )

    def weights(self, n_actions: int = 1, value: float = 0.0) -> np.ndarray:
        """Weights ``(n_actions, size)`` all equal to ``value``."""
        n_actions = check_int("n_actions", n_actions, lo=1)
        return np.full((n_actions, self.size), float(value), dtype=np.float64)
