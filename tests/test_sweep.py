"""Tests of run_sweep (serial, parallel, resume, failures, interruption) and of Progress."""

from __future__ import annotations

import ast
import io
import multiprocessing
import os
import pickle
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
import types
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from sarsalab.experiments import sweep as sweep_module
from sarsalab.experiments.progress import Progress, format_duration
from sarsalab.experiments.store import ResultStore, StoreError, config_key
from sarsalab.experiments.sweep import SweepError, SweepSummary, run_sweep

TESTS_DIR = Path(__file__).resolve().parent
SRC_DIR = TESTS_DIR.parent / "src"
if str(TESTS_DIR) not in sys.path:
    sys.path.insert(0, str(TESTS_DIR))

import sweep_workers  # noqa: E402  (needs TESTS_DIR on sys.path, for workers too)

HANG_GUARD = 60.0
"""Seconds to wait for something that takes well under a second on an idle machine (a
process to start, exit or be reaped, a run to be stored).  Only a bound that keeps a broken
behaviour from hanging the suite: no test's verdict depends on how fast a busy machine is;
where speed is the property ("stopped, not waited for"), the runs waited for are made
longer than this (:data:`sweep_workers.SLOW_SECONDS`) and the test checks that none ran
to its end."""


def _wait_until(condition, timeout: float = HANG_GUARD, what: str = "the condition") -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f"{what} did not happen within {timeout:.0f} s")
        time.sleep(0.02)


@pytest.fixture
def store(tmp_path: Path):
    with ResultStore(tmp_path / "results.db") as s:
        yield s


def _logged_seeds(log: Path) -> Counter:
    if not log.exists():
        return Counter()
    return Counter(int(line) for line in log.read_text().split())


def _check_results(store: ResultStore, configs: list[dict]) -> None:
    for config in configs:
        run = store.get(config_key(config))
        assert run is not None, config
        assert run.config == config
        assert run.status == "ok"
        assert run.result["total"] == sweep_workers.expected_total(config["seed"])
        np.testing.assert_array_equal(
            run.result["counts"], np.arange(config["seed"] % 5 + 1, dtype=np.int32)
        )
        assert run.result["counts"].dtype == np.int32


def _assert_no_duplicates(path: Path, expected: int) -> None:
    with sqlite3.connect(path) as raw:
        keys = [k for (k,) in raw.execute("SELECT key FROM runs")]
        arrays = raw.execute("SELECT key, name, COUNT(*) FROM arrays GROUP BY key, name").fetchall()
    raw.close()
    assert len(keys) == len(set(keys)) == expected
    assert all(n == 1 for _, _, n in arrays)
    assert len(arrays) == 2 * expected  # "values" and "counts" per run


# --------------------------------------------------------------------------- basic sweeps


@pytest.mark.parametrize("workers", [1, 2])
def test_sweep_stores_every_run_once_with_correct_results(store, tmp_path, workers):
    log = tmp_path / "log.txt"
    configs = [{"seed": s, "log": str(log)} for s in range(6)]
    summary = run_sweep(configs, sweep_workers.seeded_sum, store, workers=workers, progress=False)
    assert isinstance(summary, SweepSummary)
    assert (summary.total, summary.already_done, summary.ran, summary.diverged) == (6, 0, 6, 0)
    assert store.count() == 6
    _check_results(store, configs)
    _assert_no_duplicates(store.path, 6)
    assert _logged_seeds(log) == Counter(range(6))
    pids = {store.get(config_key(c)).result["pid"] for c in configs}
    if workers == 1:
        assert pids == {os.getpid()}  # ran in the calling process
    else:
        assert os.getpid() not in pids and 1 <= len(pids) <= 2


def test_wall_time_measured_per_run(store):
    """Each run's own time, measured where it ran: at least its 0.05 s sleep, and within the
    sweep's time (not the sweep's total, a timestamp or another unit); no bound that a busy
    machine could break."""
    configs = [{"seed": s, "sleep": 0.05} for s in range(2)]
    summary = run_sweep(configs, sweep_workers.seeded_sum, store, workers=2, progress=False)
    for run in store.runs():
        assert 0.05 <= run.wall_time <= summary.wall_time


def test_duplicate_configs_run_once(store, tmp_path):
    log = tmp_path / "log.txt"
    a = {"seed": 1, "log": str(log), "alpha": 0.5}
    a_reordered = {"alpha": 0.5, "log": str(log), "seed": 1}
    b = {"seed": 2, "log": str(log), "alpha": 0.5}
    summary = run_sweep([a, b, a_reordered, a, b], sweep_workers.seeded_sum, store, workers=1)
    assert (summary.total, summary.ran) == (2, 2)
    assert _logged_seeds(log) == Counter({1: 1, 2: 1})
    assert store.count() == 2


@pytest.mark.parametrize("workers", [1, 2])
def test_second_sweep_runs_nothing_and_tags(store, tmp_path, workers):
    log = tmp_path / "log.txt"
    configs = [{"seed": s, "log": str(log)} for s in range(5)]
    run_sweep(configs[:3], sweep_workers.seeded_sum, store, workers=workers, experiment="one")
    summary = run_sweep(configs, sweep_workers.seeded_sum, store, workers=workers, experiment="two")
    assert (summary.total, summary.already_done, summary.ran) == (5, 3, 2)
    again = run_sweep(configs, sweep_workers.seeded_sum, store, workers=workers, experiment="two")
    assert (again.total, again.already_done, again.ran) == (5, 5, 0)
    assert _logged_seeds(log) == Counter(range(5))
    assert store.count() == 5 and store.count("one") == 3 and store.count("two") == 5


def test_diverged_runs_counted_and_stored(store):
    configs = [{"seed": s} for s in range(7)]
    summary = run_sweep(configs, sweep_workers.sometimes_diverges, store, workers=2)
    assert summary.diverged == 3  # seeds 0, 3, 6
    statuses = {r.config["seed"]: r.status for r in store.runs()}
    assert statuses == {s: "diverged" if s % 3 == 0 else "ok" for s in range(7)}
    np.testing.assert_array_equal(store.runs()[0].result["curve"], np.ones(3))


def test_run_fn_cannot_change_stored_config(store):
    config = {"seed": 4, "alpha": 0.1}
    run_sweep([config], sweep_workers.mutates_config, store, workers=1, progress=False)
    assert config == {"seed": 4, "alpha": 0.1}
    assert store.get(config_key(config)).config == config


def test_empty_sweep(store):
    summary = run_sweep([], sweep_workers.seeded_sum, store, workers=2)
    assert (summary.total, summary.ran) == (0, 0)


def test_invalid_workers(store):
    with pytest.raises(ValueError, match="workers"):
        run_sweep([{"seed": 1}], sweep_workers.seeded_sum, store, workers=0)


def test_unpicklable_run_fn_needs_workers_1(store):
    def local_fn(config):
        return {"seed": config["seed"]}

    with pytest.raises(TypeError, match="workers=1"):
        run_sweep([{"seed": 1}, {"seed": 2}], local_fn, store, workers=2)
    assert store.count() == 0
    run_sweep([{"seed": 1}], local_fn, store, workers=1)
    assert store.count() == 1


def test_never_more_workers_than_missing_runs(store, monkeypatch):
    created: list[int] = []

    class RecordingPool(sweep_module._WorkerPool):
        def __init__(self, run_fn, workers):
            created.append(workers)
            super().__init__(run_fn, workers)

    monkeypatch.setattr(sweep_module, "_WorkerPool", RecordingPool)
    configs = [{"seed": s} for s in range(5)]
    run_sweep(configs[:3], sweep_workers.seeded_sum, store, workers=1)
    assert created == []  # workers=1: no pool at all
    run_sweep(configs, sweep_workers.seeded_sum, store, workers=8)
    assert created == [2]
    run_sweep(configs, sweep_workers.seeded_sum, store, workers=8)
    assert created == [2]  # nothing missing: no pool
    assert store.count() == 5


# --------------------------------------------------------------------------- failures


@pytest.mark.parametrize("workers", [1, 2])
def test_raising_run_fn_gives_sweep_error_and_stores_nothing_for_it(store, workers):
    configs = [{"seed": s, "bad_seed": 3, "sleep": 0.02} for s in range(8)]
    with pytest.raises(SweepError) as info:
        run_sweep(configs, sweep_workers.fails_on_seed, store, workers=workers, progress=False)
    err = info.value
    assert err.config == configs[3]
    assert err.key == config_key(configs[3])
    assert '"seed": 3' in str(err) and "boom on seed 3" in str(err)
    assert isinstance(err.__cause__, ValueError)
    if workers == 2:  # the worker's traceback comes back as the cause of the exception
        assert "in fails_on_seed" in str(err.__cause__.__cause__)
        assert "boom on seed 3" in str(err.__cause__.__cause__)
    assert not store.has(config_key(configs[3]))
    stored = {r.config["seed"] for r in store.runs()}
    assert 3 not in stored
    assert stored < set(range(8))  # pending work was cancelled
    if workers == 1:
        assert stored == {0, 1, 2}
    for run in store.runs():
        assert run.result["total"] == sweep_workers.expected_total(run.config["seed"])


def test_dead_worker_is_a_sweep_error(store):
    configs = [{"seed": s, "bad_seed": 2} for s in range(6)]
    with pytest.raises(SweepError, match="worker process died"):
        run_sweep(configs, sweep_workers.dies_on_seed, store, workers=2, progress=False)
    assert not store.has(config_key(configs[2]))
    assert multiprocessing.active_children() == []
    summary = run_sweep(configs[3:], sweep_workers.dies_on_seed, store, workers=2)
    assert summary.already_done + summary.ran == 3  # the store is fine after a dead worker
    assert store.done_keys(config_key(c) for c in configs[3:]) == {
        config_key(c) for c in configs[3:]
    }


def test_unpicklable_exception_comes_back_with_type_and_message(store):
    with pytest.raises(SweepError, match=r"TwoArgError: 5/2") as info:
        run_sweep([{"seed": 5}], sweep_workers.raises_unpicklable, store, workers=2)
    assert info.value.config == {"seed": 5}
    assert "in raises_unpicklable" in str(info.value.__cause__.__cause__)
    assert store.count() == 0


def test_unpicklable_result_is_a_sweep_error(store):
    configs = [{"seed": 1}, {"seed": 2}]
    with pytest.raises(SweepError, match=r"[Pp]ickle") as info:
        run_sweep(configs, sweep_workers.returns_unpicklable, store, workers=2, progress=False)
    assert info.value.config in configs
    assert store.count() == 0


def test_run_fn_not_importable_in_workers_is_a_sweep_error(store, monkeypatch):
    """A function the parent can pickle but a worker cannot import: reported, not a hang."""
    module = types.ModuleType("sweep_only_in_parent")
    exec("def run(config):\n    return {'x': 1}\n", module.__dict__)
    monkeypatch.setitem(sys.modules, module.__name__, module)
    with pytest.raises(SweepError, match="ModuleNotFoundError.*sweep_only_in_parent"):
        run_sweep([{"seed": 1}, {"seed": 2}], module.run, store, workers=2, progress=False)
    assert store.count() == 0
    assert multiprocessing.active_children() == []


@pytest.mark.parametrize("workers", [1, 2])
def test_bad_status_is_a_sweep_error(store, workers):
    with pytest.raises(SweepError, match="exploded"):
        run_sweep([{"seed": 1}, {"seed": 2}], sweep_workers.bad_status, store, workers=workers)
    assert store.count() == 0


def test_flat_result_status_is_the_run_status(store):
    def flat(config):
        return {"status": "diverged", "steps": 7}

    summary = run_sweep([{"seed": 1}], flat, store, workers=1)
    run = store.get(config_key({"seed": 1}))
    assert (summary.diverged, run.status, run.result) == (1, "diverged", {"steps": 7})


def test_keyboard_interrupt_in_serial_run_propagates(store):
    def interrupted(config):
        if config["seed"] == 2:
            raise KeyboardInterrupt
        return {"seed": config["seed"]}

    with pytest.raises(KeyboardInterrupt):
        run_sweep([{"seed": s} for s in range(5)], interrupted, store, workers=1)
    assert sorted(r.result["seed"] for r in store.runs()) == [0, 1]


def test_keyboard_interrupt_in_parent_stops_pool_workers(store, monkeypatch, tmp_path):
    """Ctrl-C while the parent stores a result: KeyboardInterrupt, no worker left, store intact,
    and the runs in flight (slow ones) were stopped, not waited for: none ran to its end."""
    original = sweep_module._Recorder.record
    pids: list[int] = []

    def record_then_interrupt(self, key, config, out, wall_time):
        original(self, key, config, out, wall_time)
        pids.extend(p.pid for p in multiprocessing.active_children())
        if self.ran == 2:
            raise KeyboardInterrupt

    monkeypatch.setattr(sweep_module._Recorder, "record", record_then_interrupt)
    slow = tmp_path / "slow"
    sweep_workers.write_slow_switch(slow, 2)  # the runs in flight at the interrupt are slow
    configs = [{"seed": s, "sleep": 0.05, "slow": str(slow)} for s in range(10)]
    with pytest.raises(KeyboardInterrupt):
        run_sweep(configs, sweep_workers.seeded_sum, store, workers=2, progress=False)
    assert sweep_workers.slow_runs_finished(slow) == []  # stopped, not waited for
    assert pids  # the pool had live workers ...
    assert multiprocessing.active_children() == []  # ... and none survived
    assert store.count() == 2
    monkeypatch.undo()
    sweep_workers.remove_slow_switch(slow)
    summary = run_sweep(configs, sweep_workers.seeded_sum, store, workers=2, progress=False)
    assert (summary.already_done, summary.ran, store.count()) == (2, 8, 10)


def test_workers_are_not_forked_from_the_parent(store, monkeypatch):
    """Workers import run_fn's module afresh (forkserver or spawn), so they do not see state the
    parent changed; a forked worker would (and forking a threaded parent is unsafe)."""
    assert sweep_module._start_method() in ("forkserver", "spawn")
    monkeypatch.setattr(sweep_workers, "MARKER", "changed in the parent")
    run_sweep([{"seed": s} for s in range(3)], sweep_workers.reports_marker, store, workers=2)
    assert {r.result["marker"] for r in store.runs()} == {"as imported"}


WARNINGS_SCRIPT = textwrap.dedent(
    """
    import sys, threading, time
    import sweep_workers
    from sarsalab.experiments.store import ResultStore
    from sarsalab.experiments.sweep import SweepError, run_sweep

    if __name__ == "__main__":
        # A live thread in the parent: Python 3.12+ warns (DeprecationWarning) on a fork now.
        threading.Thread(target=time.sleep, args=(30,), daemon=True).start()
        with ResultStore(sys.argv[1]) as store:
            configs = [{"seed": s} for s in range(6)]
            summary = run_sweep(configs, sweep_workers.seeded_sum, store, workers=2)
            assert summary.ran == 6, summary
            try:  # the error and stop paths too
                run_sweep([{"seed": 9, "bad_seed": 9}, {"seed": 10, "bad_seed": 9}],
                          sweep_workers.fails_on_seed, store, workers=2, progress=False)
            except SweepError:
                pass
            else:
                raise AssertionError("no SweepError")
        print("done")
    """
)


def test_pool_runs_warning_free(tmp_path):
    """The whole parallel path, with a thread alive in the parent, under -W error."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(SRC_DIR), str(TESTS_DIR)]))
    res = subprocess.run(
        [
            sys.executable,
            "-W",
            "error::DeprecationWarning",
            "-W",
            "error::RuntimeWarning",
            "-W",
            "error::ResourceWarning",
            "-c",
            WARNINGS_SCRIPT,
            str(tmp_path / "r.db"),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=5 * HANG_GUARD,
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "done"
    assert "Warning" not in res.stderr, res.stderr


def test_pool_uses_no_private_api():
    """No concurrent.futures, and no private attribute of anything but the module's own
    objects (``self._x``); os._exit is public (documented) API."""
    source = Path(sweep_module.__file__).read_text()
    tree = ast.parse(source)
    imported = {
        alias.name
        for node in ast.walk(tree)
        if isinstance(node, ast.Import)
        for alias in node.names
    } | {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.module}
    assert not any(name.startswith("concurrent") for name in imported), imported
    assert "ProcessPoolExecutor" not in source
    private = [
        ast.unparse(node)
        for node in ast.walk(tree)
        if isinstance(node, ast.Attribute)
        and node.attr.startswith("_")
        and not node.attr.startswith("__")
        and not (isinstance(node.value, ast.Name) and node.value.id == "self")
    ]
    assert set(private) <= {"os._exit"}, private


def test_lifeline_stops_a_busy_worker_when_the_parent_goes(tmp_path):
    """The portable parent-death fallback: a worker in the middle of a (slow) run exits once
    the lifeline's writer is closed, though its task pipe is still open.  Exit code 1 is the
    lifeline's; without it the worker would finish its run and then wait on its task pipe for
    ever, so the join's bound (far shorter than the run) only keeps a failure from hanging."""
    ctx = multiprocessing.get_context(sweep_module._start_method())
    conn, child_conn = ctx.Pipe()
    lifeline_r, lifeline_w = ctx.Pipe(duplex=False)
    log = tmp_path / "log.txt"
    proc = ctx.Process(
        target=sweep_module._worker_main,
        args=(child_conn, lifeline_r, pickle.dumps(sweep_workers.seeded_sum)),
    )
    proc.start()
    try:
        child_conn.close()
        lifeline_r.close()
        conn.send(("k", {"seed": 1, "sleep": 4 * HANG_GUARD, "log": str(log)}))
        _wait_until(lambda: log.exists() or not proc.is_alive())  # the run has started
        assert log.exists() and proc.is_alive()
        lifeline_w.close()
        proc.join(HANG_GUARD)
        assert proc.exitcode == 1
    finally:
        proc.kill()
        proc.join(HANG_GUARD)
        conn.close()


def test_bad_config_refused_before_running(store):
    with pytest.raises(TypeError, match="seed"):
        run_sweep([{"seed": {1, 2}}], sweep_workers.seeded_sum, store, workers=1)


# --------------------------------------------------------------------------- interruption

SWEEP_SCRIPT = textwrap.dedent(
    """
    import faulthandler, signal, sys
    import sweep_workers
    faulthandler.register(signal.SIGUSR1, all_threads=True)  # the tests' hang report
    # As a program started from a terminal: SIGINT with Python's handler and not blocked,
    # whatever the pytest worker that starts us has (an ignored or a blocked SIGINT is
    # inherited through fork and exec; a hang report showed a sweep that never saw it).
    mask = sorted(int(x) for x in signal.pthread_sigmask(signal.SIG_BLOCK, []))
    print(f"inherited: SIGINT {signal.getsignal(signal.SIGINT)!r}, blocked {mask}", file=sys.stderr)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    from sarsalab.experiments.store import ResultStore
    from sarsalab.experiments.sweep import run_sweep

    store_path, log_path, slow_path, executor = sys.argv[1:5]
    configs = [{"seed": s, "sleep": 0.3, "log": log_path, "slow": slow_path} for s in range(12)]
    with ResultStore(store_path) as store:
        run_sweep(
            configs, sweep_workers.seeded_sum, store, workers=2, executor=executor,
            progress=False,
        )
    """
)


def _configs(log: Path) -> list[dict]:
    slow = log.parent / "slow"
    return [{"seed": s, "sleep": 0.3, "log": str(log), "slow": str(slow)} for s in range(12)]


# The interruption tests run on both executors; Ray's share one pytest-xdist worker.
def _on_ray(target: str):
    return pytest.param("ray", target, marks=pytest.mark.xdist_group("ray"), id="ray-" + target)


def _communicate_or_report(proc) -> bytes:
    """The sweep subprocess's stderr once it has exited; if it has not within the hang
    guard, fail with where each of its threads stands (faulthandler, SIGUSR1)."""
    try:
        return proc.communicate(timeout=HANG_GUARD)[1]
    except subprocess.TimeoutExpired:
        os.kill(proc.pid, signal.SIGUSR1)
        time.sleep(2.0)
        os.killpg(proc.pid, signal.SIGKILL)
        err = proc.communicate()[1].decode(errors="replace")
        pytest.fail(f"the sweep did not exit within {HANG_GUARD:.0f} s of SIGINT; it stood at:\n"
                    f"{err[-6000:]}")  # fmt: skip


@pytest.fixture
def sweep_proc(tmp_path: Path, request):
    """Start the sweep subprocess in its own session; kill whatever is left of it afterwards.

    Parametrised indirectly with the executor (default local); yields it too.
    """
    executor = getattr(request, "param", "local")
    db, log, slow = tmp_path / "results.db", tmp_path / "log.txt", tmp_path / "slow"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(SRC_DIR), str(TESTS_DIR)]))
    # Seeds 0-3 take 0.3 s, later ones SLOW_SECONDS more: the runs in flight when we interrupt
    # (after >= 3 are stored) are long, so waiting for them rather than stopping workers would
    # show, as a slow run that finished (sweep_workers.slow_runs_finished).  The resumed sweep
    # runs after the switch is removed, fast.
    sweep_workers.write_slow_switch(slow, 4)
    proc = subprocess.Popen(
        [sys.executable, "-c", SWEEP_SCRIPT, str(db), str(log), str(slow), executor],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    try:
        yield proc, db, log, executor
    finally:
        # The session's process group outlives its leader while any member is alive.
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.communicate()


def _stored_keys(db: Path) -> set[str]:
    try:
        with ResultStore(db) as s:
            return {r.key for r in s.runs()}
    except StoreError:  # the subprocess may not have created the schema yet
        return set()


def _wait_for_runs(proc: subprocess.Popen, db: Path, n: int) -> None:
    """Until ``n`` runs are stored: as long as the sweep takes to start (a cold start of Ray
    on a busy machine can take a minute), bounded only against a hang."""
    deadline = time.monotonic() + 5 * HANG_GUARD
    while time.monotonic() < deadline:
        if db.exists() and len(_stored_keys(db)) >= n:
            return
        if proc.poll() is not None:
            _, err = proc.communicate()
            pytest.fail(f"sweep subprocess exited early ({proc.returncode}): {err.decode()}")
        time.sleep(0.03)
    pytest.fail(f"store did not reach {n} runs within {5 * HANG_GUARD:.0f} s")


RAY_AGENTS = ("ray::DashboardAgent", "ray::RuntimeEnvAgent")
"""Idle helpers of a Ray node. After a SIGKILL of the driver that started the local instance,
they see their raylet gone and exit by themselves about a minute later (Ray's own
fate-sharing; measured with Ray 2.61), longer than a test should wait. They run no sweep work,
so they are not counted; the fixture's killpg ends them."""


def _is_ray_agent(pid: str) -> bool:
    try:
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")[0].decode()
    except OSError:
        return False
    return cmdline in RAY_AGENTS


def _session_processes(sid: int) -> list[int]:
    """Live (non-zombie) processes of session ``sid``, read from /proc, Ray's idle agents
    excepted (see :data:`RAY_AGENTS`)."""
    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        state, session = fields[0], int(fields[3])
        if session == sid and state != "Z" and not _is_ray_agent(entry):
            pids.append(int(entry))
    return pids


def _wait_no_session_processes(sid: int) -> list[int]:
    """The processes of session ``sid`` still alive after they were given HANG_GUARD seconds
    to go: a worker that lingered would still be in its slow run (SLOW_SECONDS, longer)."""
    deadline = time.monotonic() + HANG_GUARD
    while (alive := _session_processes(sid)) and time.monotonic() < deadline:
        time.sleep(0.05)
    return alive


def _resume_and_check(db: Path, log: Path, stored_before: set[str]) -> None:
    """Check that no run in flight at the interruption ran to its end, then resume on the
    local pool, whichever executor was interrupted (resuming on Ray is tested in
    test_sweep_ray.py, on a Ray instance the tests share)."""
    slow = log.parent / "slow"
    assert sweep_workers.slow_runs_finished(slow) == []  # stopped, not waited for or left
    sweep_workers.remove_slow_switch(slow)
    configs = _configs(log)
    assert 3 <= len(stored_before) <= 4, "seeds 0-3 are the only quick runs"
    logged_before = _logged_seeds(log)
    with ResultStore(db) as store:
        summary = run_sweep(
            configs,
            sweep_workers.seeded_sum,
            store,
            workers=2,
            progress=False,
        )
        assert summary.already_done == len(stored_before)
        assert summary.ran == 12 - len(stored_before)
        assert store.count() == 12
        _check_results(store, configs)
    _assert_no_duplicates(db, 12)
    logged = _logged_seeds(log)
    for config in configs:
        if config_key(config) in stored_before:
            # Stored before the interruption: run exactly once, never again on resume.
            assert logged[config["seed"]] == 1, config
        else:
            assert logged[config["seed"]] == logged_before[config["seed"]] + 1, config


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="uses /proc and killpg")
@pytest.mark.parametrize(
    "sweep_proc, target",
    [("local", "group"), ("local", "parent"), _on_ray("parent")],
    indirect=["sweep_proc"],
)
def test_resume_after_sigkill(sweep_proc, target):
    """SIGKILL of the whole process group, or of the parent alone (workers must not linger;
    on Ray: nor the local Ray instance the parent started)."""
    proc, db, log, executor = sweep_proc
    _wait_for_runs(proc, db, 3)
    if target == "parent":
        os.kill(proc.pid, signal.SIGKILL)
    else:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=HANG_GUARD)
    assert proc.returncode == -signal.SIGKILL
    assert _wait_no_session_processes(proc.pid) == []
    _resume_and_check(db, log, _stored_keys(db))


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="uses /proc and killpg")
@pytest.mark.parametrize(
    "sweep_proc, target",
    [("local", "parent"), ("local", "group"), _on_ray("group")],
    indirect=["sweep_proc"],
)
def test_ctrl_c_stops_workers_and_resume_completes(sweep_proc, target):
    """SIGINT to the parent alone, or to the whole group as a terminal's Ctrl-C does.  The
    runs in flight are slow (SLOW_SECONDS): a parent that waited for them instead of
    stopping its workers would not exit within the hang guard, nor would any of them
    finish (checked in _resume_and_check)."""
    proc, db, log, executor = sweep_proc
    _wait_for_runs(proc, db, 3)
    with ResultStore(db) as s:
        workers = {r.result["pid"] for r in s.runs()}  # the processes that made the runs
    assert 1 <= len(workers) <= 2 and proc.pid not in workers
    assert workers <= set(_session_processes(proc.pid))  # alive in the session until SIGINT
    if target == "parent":
        os.kill(proc.pid, signal.SIGINT)
    else:
        os.killpg(proc.pid, signal.SIGINT)
    err = _communicate_or_report(proc)
    assert proc.returncode != 0
    assert b"KeyboardInterrupt" in err, err.decode()
    assert b"SweepError" not in err, err.decode()
    assert _wait_no_session_processes(proc.pid) == []
    _resume_and_check(db, log, _stored_keys(db))


# --------------------------------------------------------------------------- progress


class FakeClock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


class TTYStream(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_format_duration():
    assert format_duration(0) == "0s"
    assert format_duration(42.4) == "42s"
    assert format_duration(63) == "1m03s"
    assert format_duration(200) == "3m20s"
    assert format_duration(7500) == "2h05m"


def test_progress_line_contents():
    clock = FakeClock()
    p = Progress(50, desc="fig4", stream=io.StringIO(), clock=clock)
    clock.t += 63
    p.update(12, info="2 diverged")
    line = p.line()
    assert line.startswith("fig4 [")
    assert "12/50 (24%)" in line
    assert "1m03s elapsed" in line
    assert "eta 3m20s" in line
    assert line.endswith("  2 diverged")


def test_progress_non_tty_prints_rarely_plus_final_line():
    clock, out = FakeClock(), io.StringIO()
    with Progress(100, stream=out, clock=clock) as p:
        for _ in range(100):
            clock.t += 0.2  # 20 s in total
            p.update()
    lines = out.getvalue().splitlines()
    assert "\r" not in out.getvalue()
    assert 4 <= len(lines) <= 5  # one every 5 s, plus the final one
    assert "100/100 (100%)" in lines[-1]


def test_progress_short_non_tty_run_prints_only_final_line():
    clock, out = FakeClock(), io.StringIO()
    with Progress(3, stream=out, clock=clock) as p:
        for _ in range(3):
            clock.t += 0.5
            p.update()
    assert out.getvalue().splitlines() == [p.line()]
    assert "3/3" in out.getvalue()


def test_progress_tty_redraws_in_place_at_most_10_per_second():
    clock, out = FakeClock(), TTYStream()
    with Progress(1000, stream=out, clock=clock) as p:
        for _ in range(1000):
            clock.t += 0.001  # 1 s in total
            p.update()
    text = out.getvalue()
    assert text.endswith("\n") and text.count("\n") == 1
    assert 3 <= text.count("\r") <= 13  # initial draw, ~10 redraws, final
    assert "1000/1000" in text.rsplit("\r", 1)[1]


def test_progress_disabled_prints_nothing():
    out = TTYStream()
    with Progress(5, stream=out, enabled=False) as p:
        p.update(5)
    assert out.getvalue() == ""


def test_sweep_progress_goes_to_stderr(store, capsys):
    run_sweep([{"seed": 1}, {"seed": 2}], sweep_workers.seeded_sum, store, workers=1, desc="xy")
    assert "xy [" in capsys.readouterr().err
    run_sweep([{"seed": 3}], sweep_workers.seeded_sum, store, workers=1, progress=False)
    assert capsys.readouterr().err == ""
