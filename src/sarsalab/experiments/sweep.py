"""Run many independent runs, resumably, on every core.

A sweep is a list of run configurations and a function that turns one configuration into one
result. :func:`run_sweep` skips every configuration already in the :class:`ResultStore`, runs
the rest (in worker processes, or in the calling process with ``workers=1``) and stores each
result from the parent process the moment it arrives, one transaction per run.

Why it is safe to interrupt: a run is in the store completely or not at all, and stored runs are
never recomputed. After Ctrl-C, a SIGKILL of the parent or a crash, calling the same sweep again
redoes only the runs that were in flight or never started, and can never store a run twice.

Executors: ``executor="local"`` (the default) runs the configurations in worker processes of
this machine, as below. ``executor="ray"`` runs each configuration as one Ray task, on the
cluster at ``address`` or on a local Ray instance (see :func:`_run_ray` and docs/cluster.md).
Either way the results come back to this process, which alone writes the store, so storing,
resuming, the progress bar and the errors are the same; and since a run is a pure function of
its configuration, so are the stored numbers.

Why errors stop the sweep: a run function that raises is a bug, not a result. The sweep stores
nothing for that configuration, cancels the remaining work and raises :class:`SweepError` naming
the configuration, rather than recording a failure that later looks like data. (Numerical
divergence is a result; ``run_fn`` reports it by returning status ``"diverged"``.)

How the worker processes are run (public standard-library API only, no
``concurrent.futures``):

- Workers are :mod:`multiprocessing` processes of the ``"forkserver"`` context on Linux and of
  ``"spawn"`` elsewhere, never ``"fork"``: forking a parent that has threads is unsafe (and
  warned about from Python 3.12 on). A worker therefore imports what it needs afresh: the
  module of ``run_fn`` (which must be a top-level function of an importable module; numba
  kernels it calls are compiled, or loaded from numba's cache, in each worker).
- Each worker has its own duplex :func:`multiprocessing.Pipe` and runs one configuration at a
  time: the parent sends ``(key, config)``, the worker answers ``(key, True, result, wall
  time)`` or ``(key, False, (exception, type name, message, traceback text), wall time)``. With
  one run in flight per worker, a dead worker is known to have died running the configuration
  it was given, and Ctrl-C has no queued work to cancel. The parent waits on every worker's
  pipe and :attr:`~multiprocessing.Process.sentinel` at once
  (:func:`multiprocessing.connection.wait`); a pipe at end-of-file or a sentinel that fires
  without an answer is a dead worker, hence a :class:`SweepError` naming that configuration.
- An exception raised by ``run_fn`` comes back pickled (or, if it cannot be pickled, as a
  ``RuntimeError`` carrying its type and message) with the worker's traceback text attached as
  its ``__cause__``, so the SweepError traceback shows where in the worker it failed.
- Stopping: on success each worker is sent a stop message and joined; on an error or
  KeyboardInterrupt every worker is :meth:`~multiprocessing.Process.terminate`\\ d, joined
  until a short shared deadline, and the stragglers are :meth:`~multiprocessing.Process.kill`\\
  ed and joined with a deadline too. Every wait is bounded, so stopping never hangs; the
  parent is the only process that reaps its workers, so an exit code is never lost.
- Workers ignore SIGINT (a terminal's Ctrl-C goes to the whole process group; the parent
  handles it and stops them). They die with the parent: on Linux by ``prctl(PR_SET_PDEATHSIG,
  SIGKILL)`` (relative to the forkserver, which exits when the parent does), and everywhere
  by a thread that waits on a "lifeline" pipe whose only writer is the parent, which reaches
  end-of-file when the parent dies however it dies; a worker idle on its task pipe also exits
  at end-of-file.
"""

from __future__ import annotations

import contextlib
import copy
import ctypes
import json
import logging
import multiprocessing
import multiprocessing.connection
import os
import pickle
import signal
import socket
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..validation import ConfigError
from .progress import Progress
from .store import STATUSES, ResultStore, config_key

__all__ = [
    "EXECUTORS",
    "ExecutorUnavailable",
    "SweepError",
    "SweepSummary",
    "check_executor",
    "run_sweep",
]

EXECUTORS = ("local", "ray")
"""Where a sweep's runs can execute: this machine's process pool, or Ray tasks."""

RunFn = Callable[[dict[str, Any]], Mapping[str, Any]]
Task = tuple[str, dict[str, Any]]  # (config key, config)

_TERMINATE_GRACE = 1.0  # seconds all workers get, together, after SIGTERM before SIGKILL
_STOP_GRACE = 5.0  # seconds idle workers get to exit after the stop message, at a normal end
_KILL_WAIT = 2.0  # seconds, together, to reap the workers after SIGKILL
_POLL = 1.0  # seconds between checks while waiting for answers
_RAY_RETRIES = 3  # times Ray reruns a task whose worker process or node died
_RAY_CONNECT_TIMEOUT = 5.0  # seconds to wait for a Ray head at --address to answer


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


class ExecutorUnavailable(RuntimeError):
    """The executor asked for cannot be used here (Ray is not installed, or no cluster)."""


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


def _die_with_parent() -> None:
    """Linux: make this worker receive SIGKILL when the process that started it dies.

    That process is the forkserver, which exits when the sweep's parent does. The lifeline
    thread of :func:`_worker_main` covers every platform (and the moment before this call).
    """
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1 == PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass


def _watch_lifeline(lifeline: multiprocessing.connection.Connection) -> None:
    """Exit the worker when the parent is gone: it never writes, so any wake-up means EOF."""
    try:
        lifeline.poll(None)
    except (OSError, EOFError):
        pass
    os._exit(1)


def _exception_payload(exc: BaseException) -> tuple[BaseException | None, str, str, str]:
    """What the parent needs to report ``exc``: the exception itself if it survives pickling."""
    text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    try:
        sendable: BaseException | None = pickle.loads(pickle.dumps(exc))
    except Exception:
        sendable = None
    return sendable, type(exc).__name__, str(exc), text


def _worker_main(
    conn: multiprocessing.connection.Connection,
    lifeline: multiprocessing.connection.Connection,
    pickled_fn: bytes,
) -> None:
    """A worker: answer ``(key, config)`` messages on ``conn`` until ``None`` or end-of-file.

    SIGINT is ignored: a terminal sends it to the whole foreground process group, and the
    parent, which handles it, stops the workers; a KeyboardInterrupt inside ``run_fn`` would
    otherwise come back as an ordinary run failure.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent()
    threading.Thread(target=_watch_lifeline, args=(lifeline,), daemon=True).start()
    try:
        run_fn, load_error = pickle.loads(pickled_fn), None
    except Exception as exc:  # e.g. run_fn's module cannot be imported here
        run_fn, load_error = None, exc
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return  # the parent is gone
        if task is None:
            return
        key, config = task
        start = time.perf_counter()
        try:
            if load_error is not None:
                raise load_error
            reply = (key, True, run_fn(config), time.perf_counter() - start)
        except Exception as exc:
            reply = (key, False, _exception_payload(exc), time.perf_counter() - start)
        try:
            conn.send(reply)
        except (EOFError, OSError):
            return
        except Exception as exc:  # the result cannot be pickled: report that instead
            # (say so in words: Python 3.13 raises AttributeError, not PicklingError, for
            # a local function in the result)
            why = RuntimeError(
                f"the run's result cannot be pickled to send it to the parent: "
                f"{type(exc).__name__}: {exc}"
            )
            conn.send((key, False, _exception_payload(why), reply[3]))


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


class _RemoteTraceback(Exception):
    """The traceback text of an exception raised in a worker (shown as its ``__cause__``)."""

    def __init__(self, text: str) -> None:
        super().__init__(text)
        self.text = text

    def __str__(self) -> str:
        return f'\n"""\n{self.text.rstrip()}\n"""'


def _remote_exception(payload: tuple[BaseException | None, str, str, str]) -> BaseException:
    exc, type_name, message, text = payload
    if exc is None:
        exc = RuntimeError(f"{type_name}: {message} (the exception could not be pickled)")
    exc.__cause__ = _RemoteTraceback(text)
    return exc


def _failure(config: dict[str, Any], key: str, exc: BaseException) -> SweepError:
    return SweepError(
        f"run failed for config {_describe(config)}: {type(exc).__name__}: {exc}", config, key
    )


def _start_method() -> str:
    """``"forkserver"`` on Linux, ``"spawn"`` elsewhere; never ``"fork"`` (see the module doc)."""
    if sys.platform.startswith("linux") and "forkserver" in multiprocessing.get_all_start_methods():
        return "forkserver"
    return "spawn"


class _Worker:
    """One worker process, the parent's end of its pipe and the run it was given, if any."""

    def __init__(self, proc: multiprocessing.process.BaseProcess, conn: Any) -> None:
        self.proc = proc
        self.conn = conn
        self.task: Task | None = None
        self.answers = 0  # runs it has answered


class _WorkerPool:
    """``workers`` processes that each run one configuration at a time; see the module doc."""

    def __init__(self, run_fn: RunFn, workers: int) -> None:
        ctx = multiprocessing.get_context(_start_method())
        pickled_fn = pickle.dumps(run_fn)
        self.workers: list[_Worker] = []
        lifeline_r, self._lifeline = ctx.Pipe(duplex=False)
        try:
            for i in range(workers):
                conn, child_conn = ctx.Pipe()
                proc = ctx.Process(
                    target=_worker_main,
                    args=(child_conn, lifeline_r, pickled_fn),
                    name=f"sarsalab-sweep-worker-{i}",
                )
                self.workers.append(_Worker(proc, conn))
                proc.start()
                child_conn.close()  # the worker's copy is its own: EOF here when it dies
        except BaseException:
            self.stop(graceful=False)
            raise
        finally:
            lifeline_r.close()

    def run(self, todo: list[Task], recorder: _Recorder) -> None:
        """Run every task, recording each result as it arrives; raise on the first failure."""
        pending = iter(todo)
        self._feed(self.workers, pending)
        while busy := [w for w in self.workers if w.task is not None]:
            waitables = [w.conn for w in busy] + [w.proc.sentinel for w in busy]
            ready = set(multiprocessing.connection.wait(waitables, timeout=_POLL))
            done: list[tuple[_Worker, Task, Any, float]] = []
            failed: SweepError | None = None
            for w in busy:
                if w.conn not in ready and w.proc.sentinel not in ready:
                    continue
                task = w.task
                assert task is not None
                if not w.conn.poll():  # exited without answering
                    raise self._died(w, task)
                try:
                    key, ok, payload, wall_time = w.conn.recv()
                except (EOFError, OSError):
                    raise self._died(w, task) from None
                assert key == task[0], (key, task[0])
                w.task = None
                w.answers += 1
                if ok:
                    done.append((w, task, payload, wall_time))
                elif failed is None:
                    exc = _remote_exception(payload)
                    failed = _failure(task[1], task[0], exc)
                    failed.__cause__ = exc
            if failed is None:
                self._feed([w for w, *_ in done], pending)  # next runs start before storing
            for _, (key, config), out, wall_time in done:  # valid results, even beside a failure
                recorder.record(key, config, out, wall_time)
            if failed is not None:
                raise failed

    def _feed(self, idle: list[_Worker], pending: Any) -> None:
        for w in idle:
            task = next(pending, None)
            if task is None:
                return
            w.task = task
            try:
                w.conn.send(task)
            except OSError:
                raise self._died(w, task) from None

    def _died(self, w: _Worker, task: Task) -> SweepError:
        w.proc.join(0.5)  # let its exit code arrive
        code = w.proc.exitcode
        if code is None:
            how = "it closed its pipe"
        elif code < 0:
            how = f"killed by signal {-code}"
        else:
            how = f"exit code {code}"
        key, config = task
        hint = ""
        if w.answers == 0:
            hint = (
                "; it had not finished a run yet, so its start-up may have failed (see its "
                "error output above; a script that calls run_sweep must do so under "
                "`if __name__ == '__main__':`, as worker processes import the main module)"
            )
        return SweepError(
            f"a worker process died ({how}: a crash, out of memory or killed from outside) "
            f"while running config {_describe(config)}{hint}",
            config,
            key,
        )

    def stop(self, graceful: bool) -> None:
        """Make sure no worker survives, waiting a bounded time only; never raises.

        ``graceful``: the workers are idle, so ask them to exit; otherwise SIGTERM them at once
        (their runs are abandoned). Either way, stragglers get SIGKILL.
        """
        procs = [w.proc for w in self.workers if w.proc.pid is not None]
        for w in self.workers:
            if graceful and w.proc.pid is not None:
                try:
                    w.conn.send(None)
                except OSError:
                    pass
            elif w.proc.pid is not None:
                w.proc.terminate()
        deadline = time.monotonic() + (_STOP_GRACE if graceful else _TERMINATE_GRACE)
        for proc in procs:
            proc.join(max(0.0, deadline - time.monotonic()))
        stragglers = [proc for proc in procs if proc.exitcode is None]
        for proc in stragglers:
            proc.kill()
        deadline = time.monotonic() + _KILL_WAIT
        for proc in stragglers:
            proc.join(max(0.0, deadline - time.monotonic()))
        for w in self.workers:
            w.conn.close()
            if w.proc.pid is not None and w.proc.exitcode is not None:
                w.proc.close()
        self._lifeline.close()


def _run_serial(todo: list[Task], run_fn: RunFn, recorder: _Recorder) -> None:
    for key, config in todo:
        try:
            # A copy, so a run function that mutates its argument cannot change what is stored.
            out, wall_time = _timed_call(run_fn, copy.deepcopy(config))
        except Exception as exc:
            raise _failure(config, key, exc) from exc
        recorder.record(key, config, out, wall_time)


def _run_parallel(todo: list[Task], run_fn: RunFn, recorder: _Recorder, workers: int) -> None:
    try:
        pickle.dumps(run_fn)
    except Exception as exc:
        raise TypeError(
            f"run_fn {run_fn!r} cannot be sent to worker processes ({exc}); use a top-level "
            "function of an importable module, or workers=1"
        ) from exc

    pool = _WorkerPool(run_fn, workers)
    try:
        pool.run(todo, recorder)
    except BaseException:
        pool.stop(graceful=False)
        raise
    pool.stop(graceful=True)


# --------------------------------------------------------------------------- Ray executor

_RAY_MISSING = "--executor ray needs Ray, which is not installed: pip install 'sarsalab[ray]'"


def _import_ray() -> Any:
    """The ``ray`` module, or :class:`ExecutorUnavailable` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise ExecutorUnavailable(_RAY_MISSING) from None
    return ray


def check_executor(executor: str, address: str | None = None) -> None:
    """Refuse an unknown executor, an address without Ray, Ray when it is not installed, or
    a ``host:port`` address where nothing answers.

    Called by :func:`run_sweep` before any work, and by the CLI before it opens the store.
    """
    if executor not in EXECUTORS:
        raise ConfigError(
            f"executor: unknown executor {executor!r}; valid executors are: {', '.join(EXECUTORS)}"
        )
    if address is not None and executor != "ray":
        raise ConfigError("address (--address) applies to the ray executor only (--executor ray)")
    if executor == "ray":
        _import_ray()
        if address is not None:
            _probe_ray_address(address)


def _ray_run(run_fn: RunFn, key: str, config: dict[str, Any]) -> tuple[str, bool, Any, float]:
    """The body of one Ray task: a worker's answer for one configuration (as in the pool).

    The run function's exceptions are caught here and sent back as data, so that Ray never
    retries a run that raised (a bug is reported, not repeated); Ray retries only when the
    worker process or its node dies, which is what ``max_retries`` counts.
    """
    start = time.perf_counter()
    try:
        return key, True, run_fn(config), time.perf_counter() - start
    except Exception as exc:
        return key, False, _exception_payload(exc), time.perf_counter() - start


def _local_ray_env() -> dict[str, Any]:
    """The runtime environment of a Ray instance this process starts itself.

    Its workers get this process's ``sys.path`` (as ``PYTHONPATH``), so a run function that
    the local pool can import (one in a script's folder, or a test helper module) can be
    imported by the Ray workers too. A cluster's nodes are other machines: there sarsalab and
    the run function's module must be installed (docs/cluster.md).
    """
    paths = [p or os.getcwd() for p in sys.path]
    return {"env_vars": {"PYTHONPATH": os.pathsep.join(dict.fromkeys(paths))}}


def _probe_ray_address(address: str, timeout: float = _RAY_CONNECT_TIMEOUT) -> None:
    """Refuse, within ``timeout`` seconds, a ``host:port`` where nothing listens.

    ``ray.init`` retries an unreachable head for a long time without a word (more than ten
    minutes, measured with Ray 2.61); a typo in ``--address`` should be a one-line error
    instead. ``"auto"`` and ``ray://`` addresses are left to Ray, which answers those at once.
    """
    if address == "auto" or "://" in address:
        return
    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit():
        raise ConfigError(
            f"address: expected host:port (e.g. 10.0.0.5:6379), 'auto' or ray://host:port, "
            f"got {address!r}"
        )
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as exc:
        raise ExecutorUnavailable(
            f"no Ray cluster answers at {address} ({exc}); start one with `ray start --head` "
            "there, or leave out --address for a local Ray instance"
        ) from None


def _ray_slots(ray: Any, workers: int | None) -> int:
    """How many tasks to keep submitted: ``workers`` if given, else 2 per CPU of the cluster
    (the second keeps a run queued at every CPU, so no CPU waits for the driver)."""
    if workers is not None:
        return workers
    cpus = int(ray.cluster_resources().get("CPU", 1))
    return 2 * max(1, cpus)


@contextlib.contextmanager
def _ray_connection(address: str | None) -> Iterator[tuple[Any, bool]]:
    """The ``ray`` module, connected for the length of the ``with`` block, and whether the
    Ray instance is this sweep's own.

    Connects to the cluster at ``address`` (``"auto"``: the one this machine belongs to, or
    ``RAY_ADDRESS``), or, with no address, starts a new local Ray instance (even if a cluster
    runs on this machine; the sweep's own) and shuts it down at the end. If Ray is already
    initialised in this process (a notebook, a test), that session is used as it is and left
    running.
    """
    ray = _import_ray()
    if ray.is_initialized():
        yield ray, False
        return
    kwargs: dict[str, Any] = {
        "include_dashboard": False,
        "configure_logging": False,
        "logging_level": logging.WARNING,
    }
    if address is None:
        # "local": always a new instance of our own, never a cluster that happens to be
        # running on this machine (Ray's default would silently attach to it).
        address = "local"
        kwargs["runtime_env"] = _local_ray_env()
    try:
        ray.init(address=address, **kwargs)
    except ConnectionError as exc:
        raise ExecutorUnavailable(
            f"cannot connect to the Ray cluster at {address}: {exc}"
        ) from None
    try:
        yield ray, address == "local"
    finally:
        ray.shutdown()


def _run_ray(
    ray: Any,
    todo: list[Task],
    run_fn: RunFn,
    recorder: _Recorder,
    workers: int | None,
    own_instance: bool,
) -> None:
    """Run every task as a Ray task (``ray`` connected) and record each result here.

    - At most :func:`_ray_slots` tasks are submitted at once; the next is submitted when one
      finishes, so a Ctrl-C abandons few runs and the driver's memory does not grow with the
      sweep.
    - A task whose worker process dies (killed, out of memory, a crash in compiled code) or
      whose node is lost is rerun by Ray up to :data:`_RAY_RETRIES` times; only that run is
      redone. A run that raises is not retried: it stops the sweep with a :class:`SweepError`
      naming its configuration, as with the local pool.
    - On any exception (including KeyboardInterrupt) every submitted task is cancelled;
      on a Ray instance of the sweep's own (``own_instance``) the ``ray.shutdown`` that
      follows stops them all instead.  There, cancelling each task first raced Ray's driver
      into aborting ("Check failed: ... Tried to complete task that was not pending", in 5
      of 40 Ctrl-Cs with Ray 2.61) when a task finished as it was cancelled.
    """
    remote = ray.remote(num_cpus=1, max_retries=_RAY_RETRIES, retry_exceptions=False)(_ray_run)
    fn_ref = ray.put(run_fn)  # sent once, not once per task
    pending: dict[Any, Task] = {}
    queue = iter(todo)
    slots = _ray_slots(ray, workers)

    def submit(n: int) -> None:
        for _ in range(n):
            task = next(queue, None)
            if task is None:
                return
            pending[remote.remote(fn_ref, task[0], task[1])] = task

    submit(slots)
    try:
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=_POLL)
            done = []
            for ref in ready:
                key, config = pending.pop(ref)
                try:
                    answer = ray.get(ref)
                except ray.exceptions.RayError as exc:
                    # Only dead workers and lost nodes are retried; say so only for those.
                    lost = tuple(
                        getattr(ray.exceptions, name)
                        for name in ("WorkerCrashedError", "NodeDiedError")
                        if hasattr(ray.exceptions, name)  # not every Ray release has both
                    )
                    tries = f" (tried {_RAY_RETRIES + 1} times)" if isinstance(exc, lost) else ""
                    raise SweepError(
                        f"Ray could not run config {_describe(config)}{tries}: "
                        f"{type(exc).__name__}: {exc}",
                        config,
                        key,
                    ) from exc
                got_key, ok, payload, wall_time = answer
                assert got_key == key, (got_key, key)
                if not ok:
                    exc = _remote_exception(payload)
                    failure = _failure(config, key, exc)
                    raise failure from exc
                done.append((key, config, payload, wall_time))
            submit(len(done))  # the next runs start before these are stored
            for key, config, out, wall_time in done:
                recorder.record(key, config, out, wall_time)
    except BaseException:
        if not own_instance:
            for ref in pending:
                ray.cancel(ref, force=True)
        raise


def run_sweep(
    configs: Sequence[Mapping[str, Any]],
    run_fn: RunFn,
    store: ResultStore,
    *,
    workers: int | None = None,
    executor: str = "local",
    address: str | None = None,
    experiment: str | None = None,
    progress: bool = True,
    desc: str = "",
) -> SweepSummary:
    """Run every configuration not yet in ``store`` and store each result as it finishes.

    Args:
        configs: run configurations (JSON-serialisable dicts). Equal configurations run once.
        run_fn: ``run_fn(config)`` returns the result dict, or
            ``{"status": "ok" | "diverged", "result": {...}}``. With ``workers > 1`` it must be
            picklable and importable in a fresh process (a top-level function of an importable
            module), and a script that calls run_sweep must do so under
            ``if __name__ == "__main__":``, because workers import the main module.
        store: where results go; written only by this (the calling) process.
        workers: with the local executor, worker processes: None means ``os.cpu_count()``,
            1 runs everything in this process; never more workers than runs to do. With Ray,
            the runs submitted at once: None means two per CPU of the cluster.
        executor: ``"local"`` (this machine's processes) or ``"ray"`` (one Ray task per run;
            needs the ``ray`` extra). The stored results do not depend on it.
        address: with ``executor="ray"``, the Ray cluster to connect to (``"auto"`` or
            ``host:port``); None starts a local Ray instance for the sweep.
        experiment: tag added to every run of the sweep, including those already stored.
        progress: show a progress bar on stderr over the runs to do.
        desc: label for the progress bar.

    Raises:
        SweepError: ``run_fn`` raised or returned something unusable, or (Ray) a run's worker
            died on every retry; that run is not stored and pending runs are cancelled. Runs
            finished before stay stored.
        ExecutorUnavailable: ``executor="ray"`` without Ray installed, or no cluster at
            ``address``; raised before any run starts.
        KeyboardInterrupt: re-raised after cancelling pending runs and stopping all workers.
    """
    start = time.perf_counter()
    ray_workers = workers  # Ray's default (None) is the cluster's size, not this machine's
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive int or None, got {workers!r}")
    check_executor(executor, address)

    unique: dict[str, dict[str, Any]] = {}
    for config in configs:
        unique.setdefault(config_key(config), copy.deepcopy(dict(config)))
    done = store.done_keys(unique)
    if experiment is not None and done:
        store.tag_many(done, experiment)
    todo = [(key, config) for key, config in unique.items() if key not in done]

    with contextlib.ExitStack() as stack:
        # Ray connects (or fails to) before the progress bar starts.
        ray, own_instance = (
            stack.enter_context(_ray_connection(address))
            if executor == "ray" and todo
            else (None, False)
        )
        bar = stack.enter_context(Progress(len(todo), desc=desc, enabled=progress and bool(todo)))
        recorder = _Recorder(store, experiment, bar)
        if ray is not None:
            _run_ray(ray, todo, run_fn, recorder, ray_workers, own_instance)
        elif todo:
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
