"""The ``sarsalab run`` command that stores exactly one set of runs, for every experiment.

A set is a scale dict (``runs`` and the length option: ``epochs`` for the race track,
``trials`` elsewhere; for the robot also its crash test and readings) plus the base
``seed``.  Every report names this command when the store lacks runs (its MissingRuns
message), and the HTML report gives it as the provenance of what it shows, so both read
the same one function: the named scale needing the fewest overrides (on a tie, the nearest
in size), then the overrides, a robot reading only where it differs from today's default,
the seed, and the store.  The command always names ``--scale``: it is a ``run`` command,
and for ``report`` the bare form means "the store's one set", not the paper's.
"""

from __future__ import annotations

import math
import shlex
from pathlib import Path

from sarsalab.experiments.chapter4 import LEGACY, OPTIONAL, READINGS
from sarsalab.experiments.store import DEFAULT_STORE

__all__ = ["run_command", "scale_options", "store_option"]


def scale_options(scales: dict, length: str, opts: dict, *, readings: bool = False) -> str:
    """The options that select exactly the set ``opts`` (a scale dict plus ``seed``) of an
    experiment whose named scales are ``scales`` and whose length option is ``length``;
    ``readings``: its runs take the robot's crash test and readings (a reading missing
    from ``opts`` is the legacy value: :data:`~sarsalab.experiments.chapter4.LEGACY`)."""

    def overrides(name: str) -> list[str]:
        named = scales[name]
        return [f"--{k} {opts[k]}" for k in ("runs", length) if opts[k] != named[k]]

    def distance(name: str) -> tuple[int, float]:
        named = scales[name]
        return len(overrides(name)), sum(abs(math.log(opts[k] / named[k])) for k in named)

    name = min(scales, key=distance)
    parts = [f"--scale {name}", *overrides(name)]
    if opts.get("crash", READINGS["crash"]) != READINGS["crash"]:
        parts.append(f"--crash {opts['crash']}")
    for k in OPTIONAL if readings else ():
        # a reading missing from a set is the legacy value (world_readings leaves it out),
        # which need not be today's default: name it whenever it differs from the default
        value = opts.get(k, LEGACY[k])
        if value != READINGS[k]:
            parts.append(f"--{k.replace('_', '-')} {value:g}" if k == "crash_radius"
                         else f"--{k.replace('_', '-')} {value}")  # fmt: skip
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
    readings: bool = False,
) -> str:
    """``sarsalab run EID OPTIONS [--store PATH]``: the command that stores exactly the
    set ``opts`` (:func:`scale_options`) in ``store``."""
    return f"sarsalab run {eid} {scale_options(scales, length, opts, readings=readings)}" + (
        store_option(store)
    )
