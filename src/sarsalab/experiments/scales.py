"""A chapter's named scales, the same way for every chapter: the options ``--scale``,
``--runs`` and the length option (``--epochs`` for the race track, ``--trials`` elsewhere)
resolved to one scale and refused by name when out of range (:func:`resolve`), and the
``sarsalab run`` command that stores exactly one set of runs (:func:`run_command`).

A set is a scale dict (``runs`` and the length option; for the robot also its crash test
and readings) plus the base ``seed``.  Every report names its command when the store lacks
runs (its MissingRuns message), and the HTML report gives it as the provenance of what it
shows: the named scale needing the fewest overrides (on a tie, the nearest in size), then
the overrides, each reading that differs from today's default, the seed and the store.
The command always names ``--scale``: it is a ``run`` command, and for ``report`` the bare
form means "the store's one set", not the paper's.  :func:`missing_runs` is that message,
the same for every report; :func:`stored_cells` reads a two-level table of a set's runs
(the classic-control and modern experiments) or raises it.
"""

from __future__ import annotations

import math
import shlex
from pathlib import Path

from sarsalab.experiments.store import DEFAULT_STORE, MissingRuns
from sarsalab.validation import ConfigError, check_int

__all__ = [
    "missing_runs",
    "resolve",
    "run_command",
    "scale_options",
    "store_option",
    "stored_cells",
]


def resolve(
    scales: dict, scale: str, *, runs: int | None, length: str, value: int | None, low: int,
    high: int,
) -> tuple[int, int]:  # fmt: skip
    """``(runs, length)`` of the named ``scale`` of ``scales`` with the overrides given
    (``runs`` in 1..10,000, the length option ``length`` in ``low..high``), each refused
    by name when out of range, an unknown scale with the valid ones."""
    if scale not in scales:
        raise ConfigError(f"unknown scale {scale!r}; valid scales are: {', '.join(scales)}")
    r = scales[scale]["runs"] if runs is None else check_int("runs", runs, 1, 10_000)
    n = scales[scale][length] if value is None else check_int(length, value, low, high)
    return r, n


def scale_options(
    scales: dict, length: str, opts: dict, *, readings: dict | None = None,
    legacy: dict | None = None,
) -> str:  # fmt: skip
    """The options that select exactly the set ``opts`` (a scale dict plus ``seed``) of
    an experiment whose named scales are ``scales`` and whose length option is ``length``.
    ``readings``: today's default of each reading its sets hold (the robot's crash test and
    readings, :data:`~sarsalab.experiments.readings.READINGS`), named only where the set's
    value differs; ``legacy``: the value of a reading a set does not list (the sets stored
    before the reading existed, :data:`~sarsalab.experiments.readings.LEGACY`), which need
    not be today's default."""

    def overrides(name: str) -> list[str]:
        named = scales[name]
        return [f"--{k} {opts[k]}" for k in ("runs", length) if opts[k] != named[k]]

    def distance(name: str) -> tuple[int, float]:
        named = scales[name]
        return len(overrides(name)), sum(abs(math.log(opts[k] / named[k])) for k in named)

    name = min(scales, key=distance)
    parts = [f"--scale {name}", *overrides(name)]
    legacy = legacy or {}
    for k, default in (readings or {}).items():
        value = opts.get(k, legacy.get(k, default))
        if value != default:
            shown = f"{value:g}" if isinstance(value, float) else str(value)
            parts.append(f"--{k.replace('_', '-')} {shown}")
    if opts.get("seed"):
        parts.append(f"--seed {opts['seed']}")
    return " ".join(parts)


def store_option(store: str | Path) -> str:
    """`` --store PATH`` (quoted for a shell), or nothing for the default store."""
    return "" if str(store) == DEFAULT_STORE else f" --store {shlex.quote(str(store))}"


def run_command(
    eid: str,
    scales: dict,
    length: str,
    opts: dict,
    *,
    store: str | Path = DEFAULT_STORE,
    readings: dict | None = None,
    legacy: dict | None = None,
) -> str:
    """``sarsalab run EID OPTIONS [--store PATH]``: the command that stores exactly the
    set ``opts`` (:func:`scale_options`) in ``store``."""
    options = scale_options(scales, length, opts, readings=readings, legacy=legacy)
    return f"sarsalab run {eid} {options}{store_option(store)}"


def missing_runs(
    eid: str, scales: dict, length: str, opts: dict, *, store: str | Path, missing: int,
    words: str, total: int | None = None, readings: dict | None = None,
) -> MissingRuns:  # fmt: skip
    """The MissingRuns a report raises when ``store`` lacks ``missing`` (of ``total``, if
    given) runs of the set ``opts`` of ``eid``: it says the set's scale in the words of
    its experiment (``words``; the base seed is added) and names the ``sarsalab run``
    command that stores exactly that set (:func:`run_command`, ``readings`` as there)."""
    cmd = run_command(eid, scales, length, opts, store=store, readings=readings)
    runs = f"{missing} run(s)" if total is None else f"{missing} of the {total} run(s)"
    return MissingRuns(
        f"the store {store} lacks {runs} of {eid} at this scale ({words}, base seed "
        f"{opts['seed']}); run `{cmd}` first"
    )


def stored_cells(
    store, cells: dict, eid: str, scales: dict, length: str, opts: dict, *, words: str
) -> dict:
    """The stored runs of the set ``opts`` of ``eid`` whose configurations are the
    two-level table ``cells`` (``cells[a][b]`` one configuration per seed), as
    ``ResultStore.get_cells`` gives them, or the :func:`missing_runs` of the set if the
    store lacks any."""
    out, missing = store.get_cells(cells)
    if missing:
        raise missing_runs(eid, scales, length, opts, store=store.path, missing=missing,
                           words=words)  # fmt: skip
    return out
