"""The stored runs of a family whose runs form a two-level table of cells over seeds (the
classic-control table, :mod:`sarsalab.report.gymclassic`; today's agents beside the
thesis's, :mod:`sarsalab.report.sb3`): one record and one reader for both."""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType
from typing import Any

from sarsalab.experiments import scales
from sarsalab.experiments.store import ResultStore

__all__ = ["CellData", "collect_cells"]


@dataclass
class CellData:
    """The stored runs of an experiment: ``cells[(env, learner)][setting]`` is the list of
    its runs over the seeds, in seed order (the setting is the family's: a step size and
    λ for the classic-control table, a named setting for today's agents)."""

    exp: Any
    runs: int
    trials: int
    base_seed: int
    cells: dict


def collect_cells(
    family: ModuleType, exp: Any, store: ResultStore, *, runs: int, trials: int,
    base_seed: int, words: str,
) -> CellData:  # fmt: skip
    """Every run of ``exp`` from the experiments module ``family`` (its ``cell_configs`` and
    ``SCALES``); MissingRuns naming the ``sarsalab run`` command if any is absent
    (:func:`sarsalab.experiments.scales.stored_cells`; ``words`` says the set's scale)."""
    cells = family.cell_configs(exp, runs=runs, trials=trials, base_seed=base_seed)
    opts = {"runs": runs, "trials": trials, "seed": base_seed}
    out = scales.stored_cells(store, cells, exp.id, family.SCALES, "trials", opts, words=words)
    return CellData(exp, runs, trials, base_seed, out)
