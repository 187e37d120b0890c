"""Run many independent runs, resumably, on every core.

A sweep is a list of run configurations and a function that turns one configuration into one
result. :func:`run_sweep` skips every configuration already in the :class:`ResultStore`, runs
the rest (in worker processes, or in the calling process with ``workers=1``) and stores each
result from the parent process the moment it arrives, one transaction per run.

Why it is safe to interrupt: a run is in the store completely or not at all, and stored runs are
never recomputed. After Ctrl-C, a SIGKILL of the parent or a crash, calling the same sweep again
redoes only the runs that were in flight or never started, and can never store a run twice.

Why errors stop the sweep: a run function that raises is a bug, not a result. The sweep stores
nothing for that configuration, cancels the remaining work and raises :class:`SweepError` naming
the configuration, rather than recording a failure that later looks like data. (Numerical
divergence is a result; ``run_fn`` reports it by returning status ``"diverged"``.)
"""

from __future__ import annotations

import copy
import ctypes
import json
import multiprocessing
import os
import pickle
import signal
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

from .progress import Progress
from .store import STATUSES, ResultStore, config_key

__all__ = ["SweepError", "SweepSummary", "run_sweep"]

RunFn = Callable[[dict[str, Any]], Mapping[str, Any]]

_TERMINATE_GRACE = 2.0  # seconds a worker gets after SIGTERM before SIGKILL


class SweepError(RuntimeError):
    """A run of the sweep failed; nothing was stored for it and the sweep was stopped.

    Attributes:
        config: the configuration whose run failed.
        key: its :func:`~sarsalab.experiments.store.config_key`.
    """

    def __init__(self, message: str, config: Mapping[str, Any], key: str) -> None:
        super().__init__(message)
        self.config = dict(config)
        self.key = key


@dataclass(frozen=True)
class SweepSummary:
    """What a call of :func:`run_sweep` did.

    Attributes:
        total: distinct configurations in the sweep (duplicates counted once).
        already_done: of those, how many were in the store before the call.
        ran: how many were run (and stored) by this call.
        diverged: of the runs made by this call, how many reported status ``"diverged"``.
        wall_time: seconds this call took.
    """

    total: int
    already_done: int
    ran: int
    diverged: int
    wall_time: float


# --------------------------------------------------------------------------- worker side


def _die_with_parent(parent_pid: int) -> None:
    """Make this worker receive SIGKILL when the parent dies (Linux), so none is orphaned.

    Without this, a SIGKILLed parent leaves its workers blocked forever on the task queue.
    """
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1 == PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)


def _init_worker(parent_pid: int) -> None:
    """Worker initialiser: Ctrl-C is handled by the parent alone, which then stops the workers.

    A terminal sends SIGINT to the whole foreground process group; if workers reacted too, a
    KeyboardInterrupt inside ``run_fn`` would come back as an ordinary task failure.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent(parent_pid)


def _timed_call(run_fn: RunFn, config: dict[str, Any]) -> tuple[Any, float]:
    """Run one configuration and measure its wall time where it ran."""
    start = time.perf_counter()
    out = run_fn(config)
    return out, time.perf_counter() - start


# --------------------------------------------------------------------------- parent side


def _describe(config: Mapping[str, Any], limit: int = 400) -> str:
    try:
        text = json.dumps(config, sort_keys=True, default=repr)
    except (TypeError, ValueError):
        text = repr(config)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _unpack(out: Any) -> tuple[str, Mapping[str, Any]]:
    """Split a run function's return value into ``(status, result)``.

    ``{"status": ..., "result": {...}}`` (no other keys, ``result`` a dict) is an envelope. Any
    other dict is the result itself; a top-level ``"status"`` in it is still taken as the run's
    status rather than stored as data, so a flat ``{"status": "diverged", ...}`` cannot be
    silently recorded as a successful run.
    """
    if not isinstance(out, Mapping):
        raise TypeError(f"run_fn must return a dict, got {type(out).__name__}")
    if isinstance(out.get("result"), Mapping) and set(out) <= {"status", "result"}:
        status, result = out.get("status", "ok"), out["result"]
    else:
        status = out.get("status", "ok")
        result = {k: v for k, v in out.items() if k != "status"}
    if status not in STATUSES:
        raise ValueError(f"run_fn returned status {status!r}; expected one of {STATUSES}")
    return status, result


class _Recorder:
    """Stores finished runs and keeps the counts; shared by the serial and parallel paths."""

    def __init__(self, store: ResultStore, experiment: str | None, progress: Progress) -> None:
        self.store = store
        self.experiment = experiment
        self.progress = progress
        self.ran = 0
        self.diverged = 0

    def record(self, key: str, config: dict[str, Any], out: Any, wall_time: float) -> None:
        try:
            status, result = _unpack(out)
            self.store.put(
                key,
                config,
                result,
                status=status,
                wall_time=wall_time,
                experiment=self.experiment,
            )
        except (TypeError, ValueError) as exc:
            raise SweepError(
                f"run_fn returned an unusable result for config {_describe(config)}: {exc}",
                config,
                key,
            ) from exc
        self.ran += 1
        self.diverged += status == "diverged"
        info = f"{self.diverged} diverged" if self.diverged else ""
        self.progress.update(1, info=info)


def _failure(config: dict[str, Any], key: str, exc: BaseException) -> SweepError:
    if isinstance(exc, BrokenProcessPool):
        return SweepError(
            "a worker process died (crash, out of memory or killed from outside) while running "
            f"config {_describe(config)} or another run in flight: {exc}",
            config,
            key,
        )
    return SweepError(
        f"run failed for config {_describe(config)}: {type(exc).__name__}: {exc}", config, key
    )


def _mp_context() -> multiprocessing.context.BaseContext | None:
    """Fork on Linux (fast start, no re-import); the platform default elsewhere."""
    if sys.platform.startswith("linux") and "fork" in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("fork")
    return None


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    """Cancel queued work and make sure no worker process survives, without waiting for runs.

    Workers are killed first, so the pool's manager thread takes its "broken pool" path, which
    also unblocks its queues; then that thread is joined, because it is the one reaping the
    workers (polling them from here as well could report a dead, just-reaped worker as alive).
    """
    processes = list((getattr(pool, "_processes", None) or {}).values())
    manager = getattr(pool, "_executor_manager_thread", None)
    for proc in processes:
        proc.terminate()  # no-op for a worker already reaped
    pool.shutdown(wait=False, cancel_futures=True)
    deadline = time.monotonic() + _TERMINATE_GRACE
    if manager is not None:
        manager.join(_TERMINATE_GRACE)
    for proc in processes:
        proc.join(max(0.0, deadline - time.monotonic()))
        if proc.exitcode is None:
            proc.kill()
            proc.join(_TERMINATE_GRACE)


def _run_serial(todo: list[tuple[str, dict[str, Any]]], run_fn: RunFn, recorder: _Recorder) -> None:
    for key, config in todo:
        try:
            # A copy, so a run function that mutates its argument cannot change what is stored.
            out, wall_time = _timed_call(run_fn, copy.deepcopy(config))
        except Exception as exc:
            raise _failure(config, key, exc) from exc
        recorder.record(key, config, out, wall_time)


def _run_parallel(
    todo: list[tuple[str, dict[str, Any]]], run_fn: RunFn, recorder: _Recorder, workers: int
) -> None:
    try:
        pickle.dumps(run_fn)
    except Exception as exc:
        raise TypeError(
            f"run_fn {run_fn!r} cannot be sent to worker processes ({exc}); use a top-level "
            "function of an importable module, or workers=1"
        ) from exc

    pool = ProcessPoolExecutor(
        max_workers=workers,
        mp_context=_mp_context(),
        initializer=_init_worker,
        initargs=(os.getpid(),),
    )
    queue: Iterator[tuple[str, dict[str, Any]]] = iter(todo)
    in_flight: dict[Future, tuple[str, dict[str, Any]]] = {}
    # Keep only a few runs queued beyond those running: an interrupt then has little to cancel.
    limit = 2 * workers

    def refill() -> None:
        while len(in_flight) < limit:
            item = next(queue, None)
            if item is None:
                return
            try:
                future = pool.submit(_timed_call, run_fn, item[1])
            except BrokenProcessPool as exc:
                # A worker died; the run it was doing is in flight and will fail next, naming
                # its configuration. Only with nothing in flight is there no better culprit.
                if not in_flight:
                    raise _failure(item[1], item[0], exc) from exc
                return
            in_flight[future] = item

    try:
        refill()
        while in_flight:
            finished, _ = wait(in_flight, timeout=0.5, return_when=FIRST_COMPLETED)
            failed: list[tuple[str, dict[str, Any], BaseException]] = []
            for future in finished:
                key, config = in_flight.pop(future)
                exc = future.exception()
                if exc is not None:
                    failed.append((key, config, exc))
                else:
                    recorder.record(key, config, *future.result())
            if failed:  # store the successes of this batch first: they are valid results
                key, config, exc = failed[0]
                raise _failure(config, key, exc) from exc
            refill()
    except BaseException:
        _stop_pool(pool)
        raise
    pool.shutdown(wait=True)


def run_sweep(
    configs: Sequence[Mapping[str, Any]],
    run_fn: RunFn,
    store: ResultStore,
    *,
    workers: int | None = None,
    experiment: str | None = None,
    progress: bool = True,
    desc: str = "",
) -> SweepSummary:
    """Run every configuration not yet in ``store`` and store each result as it finishes.

    Args:
        configs: run configurations (JSON-serialisable dicts). Equal configurations run once.
        run_fn: ``run_fn(config)`` returns the result dict, or
            ``{"status": "ok" | "diverged", "result": {...}}``. With ``workers > 1`` it must be
            picklable (a top-level function of an importable module).
        store: where results go; written only by this (the calling) process.
        workers: worker processes; None means ``os.cpu_count()``, 1 runs everything in this
            process. Never more workers than runs to do.
        experiment: tag added to every run of the sweep, including those already stored.
        progress: show a progress bar on stderr over the runs to do.
        desc: label for the progress bar.

    Raises:
        SweepError: ``run_fn`` raised or returned something unusable; that run is not stored
            and pending runs are cancelled. Runs finished before stay stored.
        KeyboardInterrupt: re-raised after cancelling pending runs and stopping all workers.
    """
    start = time.perf_counter()
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive int or None, got {workers!r}")

    unique: dict[str, dict[str, Any]] = {}
    for config in configs:
        unique.setdefault(config_key(config), copy.deepcopy(dict(config)))
    done = store.done_keys(unique)
    if experiment is not None and done:
        store.tag_many(done, experiment)
    todo = [(key, config) for key, config in unique.items() if key not in done]

    with Progress(len(todo), desc=desc, enabled=progress and bool(todo)) as bar:
        recorder = _Recorder(store, experiment, bar)
        if todo:
            if workers == 1:
                _run_serial(todo, run_fn, recorder)
            else:
                _run_parallel(todo, run_fn, recorder, min(workers, len(todo)))

    return SweepSummary(
        total=len(unique),
        already_done=len(done),
        ran=recorder.ran,
        diverged=recorder.diverged,
        wall_time=time.perf_counter() - start,
    )
