"""The featurisers' compiled kernels, one per kind, and :func:`featurize`, which picks one by
an integer kind.

A kind's family (:data:`FAMILY`) is a compile-time constant of the agent's kernels
(:func:`sarsalab.agents.linear.make_kernels`, :func:`sarsalab.agents.fused.make_fused`),
so numba prunes the other branches and caches the kernels on disk keyed by the number, as
the MLP agent's are keyed by its layout: a kernel made around a featuriser *function*
could not be cached (numba keys a function argument or closure by its address).

Each kernel is ``(obs, feat, idx_out, val_out) -> k``: the ``k`` active features
``(i_j, v_j)`` of the observation ``obs`` written into ``idx_out``, ``val_out``, from the
featuriser's record ``feat`` (:class:`sarsalab.agents.linear.Features`, a
:class:`~sarsalab.approx.tiles.TileCoder` or a :class:`~sarsalab.approx.tiles.Lattice`);
none allocates.
"""

from __future__ import annotations

from numba import njit

from sarsalab.approx.tiles import active_tiles, rbf_features

#: the featuriser kinds (:mod:`sarsalab.agents.features`' classes carry one as ``kind``)
DISCRETE, GRID, TILES, RBF_PLAIN, RBF_NORMALIZED, ROWS = range(6)
#: the kernels' families: kinds whose records have the same type share one compiled kernel
#: and are told apart at run time (a branch a step), so three kernels serve six kinds
FEATURES, TILE_CODING, RBF_LATTICE = range(3)
FAMILY = {DISCRETE: FEATURES, GRID: FEATURES, ROWS: FEATURES, TILES: TILE_CODING,
          RBF_PLAIN: RBF_LATTICE, RBF_NORMALIZED: RBF_LATTICE}  # fmt: skip
KINDS = {"table": DISCRETE, "grid": GRID, "tiles": TILES, "rbf": RBF_PLAIN,
         "rbf-normalized": RBF_NORMALIZED, "rows": ROWS}  # fmt: skip


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def discrete(obs, feat, idx_out, val_out):
    """A Discrete observation: the one feature ``obs[0]``."""
    idx_out[0] = int(obs[0])
    val_out[0] = 1.0
    return 1


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def grid(obs, feat, idx_out, val_out):
    """A Box cut into equal cells: the one cell of ``obs`` (``feat.fp = [low_0, width_0,
    low_1, width_1, ...]``, ``feat.ip`` the bins per dimension; outside the box, the edge
    cell)."""
    fp, ip = feat.fp, feat.ip
    flat = 0
    for d in range(ip.shape[0]):
        b = int((obs[d] - fp[2 * d]) / fp[2 * d + 1])
        b = min(max(b, 0), ip[d] - 1)
        flat = flat * ip[d] + b
    idx_out[0] = flat
    val_out[0] = 1.0
    return 1


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def rows(obs, feat, idx_out, val_out):
    """A Discrete state ``s`` with given features: row ``s`` of a matrix (``feat.fp`` the
    matrix row by row, ``feat.ip[0]`` its width), every feature active."""
    fp, ip = feat.fp, feat.ip
    s = int(obs[0])
    k = ip[0]
    for j in range(k):
        idx_out[j] = j
        val_out[j] = fp[s * k + j]
    return k


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def tiles(obs, coder, idx_out, val_out):
    """Tile coding: one tile of each tiling, each of value 1."""
    active_tiles(coder, obs, idx_out)
    k = idx_out.shape[0]
    for j in range(k):
        val_out[j] = 1.0
    return k


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def rbf(obs, lat, normalized, idx_out, val_out):
    """An RBF lattice: every centre with its Gaussian value (summing to 1 if
    ``normalized``)."""
    rbf_features(lat, obs, normalized, val_out)
    for j in range(val_out.shape[0]):
        idx_out[j] = j
    return val_out.shape[0]


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def featurize(family, kind, obs, feat, idx_out, val_out):
    """The active features of ``obs`` by the featuriser ``kind`` of the ``family`` (a
    compile-time constant where it is called, so only its branch is compiled; ``kind`` is
    read at run time within it); returns their number."""
    if family == TILE_CODING:
        return tiles(obs, feat, idx_out, val_out)
    if family == RBF_LATTICE:
        return rbf(obs, feat, kind == RBF_NORMALIZED, idx_out, val_out)
    if kind == DISCRETE:
        return discrete(obs, feat, idx_out, val_out)
    if kind == GRID:
        return grid(obs, feat, idx_out, val_out)
    return rows(obs, feat, idx_out, val_out)
