"""Featurisers for the linear agent: an observation to its active features ``(i_j, v_j)``.

Each featuriser is a small Python object with ``n_obs`` (the observation's length),
``size`` (features per action),
``max_active`` (the most features one observation can switch on), ``binary`` (every active
value is 1, which replacing traces need), ``record()`` (the
:class:`~sarsalab.agents.linear.Features` arrays its kernel reads) and ``kind``, the
integer that names its compiled kernel in :mod:`sarsalab.agents.featurize` (``(obs, feat,
idx_out, val_out) -> k``: the ``k`` active features of ``obs``, ``feat`` the record; it
allocates nothing).  :func:`sarsalab.agents.linear.make_kernels` compiles the agent's
steps for that kind.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sarsalab.agents import featurize as F
from sarsalab.agents.linear import Features
from sarsalab.approx.tiles import RBFLattice, TileCoding
from sarsalab.validation import ConfigError

__all__ = [
    "RBF",
    "DiscreteTable",
    "GridTable",
    "StateRows",
    "Tiles",
    "features_from_spec",
    "start_weight",
]


@dataclass(frozen=True)
class DiscreteTable:
    """A lookup table over a Discrete observation of ``n`` values (one feature on)."""

    n: int

    def __post_init__(self) -> None:
        if not isinstance(self.n, (int, np.integer)) or self.n < 1:
            raise ConfigError(f"n must be a positive integer, got {self.n!r}")

    size = property(lambda self: int(self.n))
    n_obs = 1
    max_active = 1
    binary = True
    kind = F.DISCRETE

    def record(self) -> Features:
        return Features(np.zeros(1), np.zeros(1, dtype=np.int64))

    def spec(self) -> dict:
        return {"kind": "table", "n": int(self.n)}


class StateRows:
    """Given features of a Discrete state: state ``s`` has row ``s`` of ``matrix`` (states x
    features), every feature active with its real value (linear function approximation
    with features of one's own choosing, as in Sutton & Barto's random-walk examples)."""

    n_obs = 1
    binary = False
    kind = F.ROWS

    def __init__(self, matrix) -> None:
        m = np.asarray(matrix, dtype=np.float64)
        if m.ndim != 2 or m.shape[0] < 1 or m.shape[1] < 1:
            raise ConfigError(f"matrix must be 2-d (states x features), got shape {m.shape}")
        if not np.all(np.isfinite(m)):
            raise ConfigError("matrix must be finite")
        self.matrix = m
        self.size = self.max_active = int(m.shape[1])

    def record(self) -> Features:
        return Features(np.ascontiguousarray(self.matrix).ravel(),
                        np.array([self.matrix.shape[1]], dtype=np.int64))  # fmt: skip

    def spec(self) -> dict:
        return {"kind": "rows", "matrix": self.matrix.tolist()}


@dataclass(frozen=True)
class GridTable:
    """A lookup table over a Box observation cut into ``bins`` equal cells per dimension
    between ``low`` and ``high`` (values outside fall in the edge cells)."""

    low: tuple
    high: tuple
    bins: tuple

    def __post_init__(self) -> None:
        lo, hi, b = (tuple(np.atleast_1d(x).tolist()) for x in (self.low, self.high, self.bins))
        object.__setattr__(self, "low", tuple(float(x) for x in lo))
        object.__setattr__(self, "high", tuple(float(x) for x in hi))
        object.__setattr__(self, "bins", tuple(int(x) for x in b))
        if not len(self.low) == len(self.high) == len(self.bins):
            raise ConfigError("low, high and bins must have one entry per dimension")
        for d, (lo_, hi_, b_) in enumerate(zip(self.low, self.high, self.bins, strict=True)):
            if not (np.isfinite(lo_) and np.isfinite(hi_) and hi_ > lo_):
                raise ConfigError(f"low[{d}], high[{d}] must be finite with high > low")
            if b_ < 1:
                raise ConfigError(f"bins[{d}] must be at least 1, got {b_}")

    @property
    def size(self) -> int:
        return int(np.prod(self.bins))

    @property
    def n_obs(self) -> int:
        return len(self.low)

    max_active = 1
    binary = True
    kind = F.GRID

    def record(self) -> Features:
        fp = []
        for lo, hi, b in zip(self.low, self.high, self.bins, strict=True):
            fp += [lo, (hi - lo) / b]
        return Features(np.array(fp, dtype=np.float64), np.array(self.bins, dtype=np.int64))

    def spec(self) -> dict:
        return {"kind": "grid", "low": list(self.low), "high": list(self.high),
                "bins": list(self.bins)}  # fmt: skip


class Tiles:
    """Tile coding (:class:`sarsalab.approx.tiles.TileCoding`: n tilings with the usual
    asymmetric offsets, an unhashed grid or, with ``hashed_size``, tiles3's index table):
    ``n_tilings`` binary features active.  Each agent gets a fresh index table."""

    binary = True
    kind = F.TILES

    def __init__(self, n_tilings: int, tiles, low, high, hashed_size: int | None = None):
        self.args = {"n_tilings": int(n_tilings),
                     "tiles": np.atleast_1d(tiles).astype(int).tolist(),
                     "low": np.atleast_1d(low).astype(float).tolist(),
                     "high": np.atleast_1d(high).astype(float).tolist(),
                     "hashed_size": None if hashed_size is None else int(hashed_size)}  # fmt: skip
        self.coding = TileCoding(n_tilings, tiles, low, high, hashed_size=hashed_size)
        self.n_obs = self.coding.dims
        self.size = self.coding.size
        self.max_active = self.coding.n_tilings

    def record(self):
        return self.coding.arrays()

    def spec(self) -> dict:
        return {"kind": "tiles", **self.args}


class RBF:
    """An RBF lattice (:class:`sarsalab.approx.tiles.RBFLattice`): every centre active with
    its Gaussian value (normalised to sum 1 with ``normalized``); real-valued features."""

    binary = False

    def __init__(self, centers, low, high, sigma=1.0, normalized: bool = False):
        self.args = {"centers": np.atleast_1d(centers).astype(int).tolist(),
                     "low": np.atleast_1d(low).astype(float).tolist(),
                     "high": np.atleast_1d(high).astype(float).tolist(),
                     "sigma": np.atleast_1d(sigma).astype(float).tolist(),
                     "normalized": bool(normalized)}  # fmt: skip
        self.lattice = RBFLattice(centers, low, high, sigma=sigma, normalized=normalized)
        self.n_obs = self.lattice.dims
        self.size = self.lattice.size
        self.max_active = self.lattice.size
        self.kind = F.RBF_NORMALIZED if normalized else F.RBF_PLAIN

    def record(self):
        return self.lattice.arrays()

    def spec(self) -> dict:
        return {"kind": "rbf", **self.args}


def features_from_spec(spec: dict):
    """The featuriser a :meth:`spec` dict describes (a saved agent's), or a ConfigError."""
    if not isinstance(spec, dict) or spec.get("kind") not in _KINDS:
        raise ConfigError(f"features: kind must be one of {', '.join(_KINDS)}, got {spec!r}")
    args = {k: v for k, v in spec.items() if k != "kind"}
    try:
        return _KINDS[spec["kind"]](**args)
    except TypeError as e:
        raise ConfigError(f"features: {e}") from None


_KINDS = {"table": DiscreteTable, "grid": GridTable, "tiles": Tiles, "rbf": RBF,
          "rows": StateRows}  # fmt: skip


def start_weight(features, initial_value: float) -> float:
    """The weight every feature starts at so that each value starts at ``initial_value``:
    spread over the ``max_active`` features of a binary featuriser (one tile per tiling, one
    cell), the value itself for a normalised RBF lattice (its features sum to 1).  Other
    features (an unnormalised lattice, given rows) have no such weight: refused unless 0."""
    if initial_value == 0.0:
        return 0.0
    if features.binary:
        return initial_value / features.max_active
    if features.kind == F.RBF_NORMALIZED:
        return float(initial_value)
    raise ConfigError(
        f"initial_value = {initial_value}: a start value needs binary features (tiles, a "
        f"table, a grid) or a normalised RBF lattice, not {type(features).__name__} "
        "(whose features do not sum to a constant)"
    )
