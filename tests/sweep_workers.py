"""Top-level dummy run functions for the sweep tests.

They live in their own importable module (not in a test file) so that worker processes and the
subprocesses of the interruption tests can unpickle and import them.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path
from typing import Any

import numpy as np


def expected_total(seed: int, n: int = 50) -> float:
    """What :func:`seeded_sum` computes for ``seed``, computed independently of the sweep."""
    return float(np.random.default_rng(seed).standard_normal(n).sum())


def _log(config: dict[str, Any]) -> None:
    """Append ``seed`` to the log file named in the config: one line per invocation.

    O_APPEND writes of one short line are atomic, so concurrent workers do not interleave.
    """
    path = config.get("log")
    if path:
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, f"{config['seed']}\n".encode())
        finally:
            os.close(fd)


SLOW_SECONDS = 120.0
"""How much longer a slow run takes (interruption tests): far longer than stopping workers
takes even on a busy machine, so a sweep that waited for its runs in flight instead of
stopping its workers is caught by :func:`slow_runs_finished`, not by a clock."""


def write_slow_switch(path: str | os.PathLike, slow_from: int) -> None:
    """Make the runs of configurations whose ``"slow"`` names ``path`` and whose seed is at
    least ``slow_from`` take :data:`SLOW_SECONDS` more, until the file is removed.

    A file named in the configuration, not an environment variable: multiprocessing's
    forkserver is started once per process, so a variable set after it started never
    reaches the workers it forks.  The configuration (hence the run key) is the same with
    the switch on and off, so a sweep interrupted while it is on resumes, fast, after
    :func:`remove_slow_switch`.
    """
    Path(path).write_text(str(slow_from))


def remove_slow_switch(path: str | os.PathLike) -> None:
    Path(path).unlink()


def slow_runs_finished(path: str | os.PathLike) -> list[int]:
    """The seeds of the slow runs that ran to the end of their :data:`SLOW_SECONDS`."""
    done = Path(f"{path}.finished")
    return [int(line) for line in done.read_text().split()] if done.exists() else []


def _slow(config: dict[str, Any]) -> None:
    path = config.get("slow")
    if not path:
        return
    try:
        slow_from = int(Path(path).read_text())
    except FileNotFoundError:
        return
    if config["seed"] >= slow_from:
        time.sleep(SLOW_SECONDS)
        _log({"log": f"{path}.finished", "seed": config["seed"]})


def seeded_sum(config: dict[str, Any]) -> dict[str, Any]:
    """A deterministic 'run': sum of ``n`` normal draws from an RNG seeded by config['seed']."""
    _log(config)
    if config.get("sleep"):
        time.sleep(config["sleep"])
    _slow(config)
    n = config.get("n", 50)
    values = np.random.default_rng(config["seed"]).standard_normal(n)
    return {
        "total": float(values.sum()),
        "values": values,
        "counts": np.arange(config["seed"] % 5 + 1, dtype=np.int32),
        "pid": os.getpid(),
    }


def sometimes_diverges(config: dict[str, Any]) -> dict[str, Any]:
    """Envelope form: seeds divisible by 3 report divergence."""
    status = "diverged" if config["seed"] % 3 == 0 else "ok"
    return {"status": status, "result": {"seed": config["seed"], "curve": np.ones(3)}}


def fails_on_seed(config: dict[str, Any]) -> dict[str, Any]:
    """Raise for config['bad_seed'] (a bug in a run function), else behave like seeded_sum."""
    _log(config)
    if config["seed"] == config["bad_seed"]:
        raise ValueError(f"boom on seed {config['seed']}")
    if config.get("sleep"):
        time.sleep(config["sleep"])
    return {"total": expected_total(config["seed"])}


def bad_status(config: dict[str, Any]) -> dict[str, Any]:
    """Return a status the store does not accept."""
    return {"status": "exploded", "result": {}}


def mutates_config(config: dict[str, Any]) -> dict[str, Any]:
    """Mutate the argument; the sweep must still store the original configuration."""
    seed = config.pop("seed")
    config["junk"] = True
    return {"seed": seed}


def dies_on_seed(config: dict[str, Any]) -> dict[str, Any]:
    """Kill the worker process itself for config['bad_seed'] (like a segfault or OOM kill)."""
    if config["seed"] == config["bad_seed"]:
        os._exit(3)
    return {"seed": config["seed"]}


MARKER = "as imported"
"""Module state a worker reports (:func:`reports_marker`); a parent that changes it before a sweep
sees its change in the workers only if they were forked from it."""


def reports_marker(config: dict[str, Any]) -> dict[str, Any]:
    """Report this process's :data:`MARKER` and pid."""
    return {"marker": MARKER, "pid": os.getpid()}


class TwoArgError(Exception):
    """An exception that pickles but cannot be unpickled (its constructor needs two args)."""

    def __init__(self, a: int, b: int) -> None:
        super().__init__(f"{a}/{b}")


def raises_unpicklable(config: dict[str, Any]) -> dict[str, Any]:
    """Raise an exception that cannot be sent back as it is."""
    raise TwoArgError(config["seed"], 2)


def returns_unpicklable(config: dict[str, Any]) -> dict[str, Any]:
    """Return a result that cannot be sent to the parent."""
    return {"f": lambda: config["seed"]}


def dies_first_time(config: dict[str, Any]) -> dict[str, Any]:
    """For config['bad_seed'], the first time only, SIGKILL this process (as the OOM killer
    would); ``config['marker']`` is the file that says it happened. Otherwise as fails_on_seed.
    """
    _log(config)
    if config["seed"] == config["bad_seed"]:
        marker = config["marker"]
        if not os.path.exists(marker):
            with open(marker, "w") as f:
                f.write(str(os.getpid()))
            os.kill(os.getpid(), signal.SIGKILL)
    return {"total": expected_total(config["seed"]), "pid": os.getpid()}


def waits_to_be_killed(config: dict[str, Any]) -> dict[str, Any]:
    """For config['bad_seed'], the first time only: write this process's pid to
    ``config['pidfile']`` and sleep (the test kills the process from outside). A retry finds
    the file and answers at once, as does every other seed."""
    _log(config)
    if config["seed"] == config["bad_seed"] and not os.path.exists(config["pidfile"]):
        tmp = config["pidfile"] + ".tmp"
        with open(tmp, "w") as f:
            f.write(str(os.getpid()))
        os.replace(tmp, config["pidfile"])
        time.sleep(120)
    if config.get("sleep"):
        time.sleep(config["sleep"])
    return {"total": expected_total(config["seed"]), "pid": os.getpid()}
