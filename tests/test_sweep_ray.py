"""The Ray executor: same stored numbers as the local pool, retries of dead workers, errors.

Every test here shares one local Ray instance (module fixture; ``xdist_group`` keeps them on
one pytest-xdist worker), except the command-line test, which lets ``sarsalab run --executor
ray`` start and stop its own. Interruption (Ctrl-C, SIGKILL) of a Ray sweep is tested beside
the local pool's, in test_sweep.py.
"""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import ray

from sarsalab import cli
from sarsalab.chapters import resolve
from sarsalab.experiments import sweep as sweep_module
from sarsalab.experiments.store import ResultStore, config_key
from sarsalab.experiments.sweep import ExecutorUnavailable, SweepError, run_sweep

TESTS_DIR = Path(__file__).resolve().parent
if str(TESTS_DIR) not in sys.path:
    sys.path.insert(0, str(TESTS_DIR))

import sweep_workers  # noqa: E402  (needs TESTS_DIR on sys.path, for Ray's workers too)

pytestmark = pytest.mark.xdist_group("ray")


@pytest.fixture(scope="module")
def ray_session():
    """A local Ray instance for the module, set up as run_sweep sets up its own."""
    ray.init(
        address="local",
        num_cpus=2,
        include_dashboard=False,
        configure_logging=False,
        logging_level=logging.WARNING,
        runtime_env=sweep_module._local_ray_env(),
    )
    yield
    ray.shutdown()


def store_contents(path: Path) -> dict[str, tuple]:
    """Everything a stored run says except when and how long: key -> (config, status,
    scalars, arrays as (dtype, shape, bytes))."""
    out = {}
    with ResultStore(path) as s:
        for r in s.runs():
            scalars = {k: v for k, v in r.result.items() if not isinstance(v, np.ndarray)}
            arrays = {
                k: (v.dtype.str, v.shape, v.tobytes())
                for k, v in r.result.items()
                if isinstance(v, np.ndarray)
            }
            out[r.key] = (r.config, r.status, scalars, arrays)
    return out


def _logged(log: Path) -> Counter:
    return Counter(int(line) for line in log.read_text().split())


def _experiment_configs(eid: str, scale: dict, prefix: str = "") -> tuple[list[dict], object]:
    """The configurations of an experiment's runs (of its curves whose label starts with
    ``prefix``) and the run function of its chapter."""
    chapter, (exp_id,) = resolve(eid)
    mod = chapter.experiments
    cfgs = mod.experiment_configs(mod.get_experiment(exp_id), base_seed=3, **scale)
    configs = [c for label, cs in cfgs.items() if label.startswith(prefix) for c in cs]
    assert configs
    return configs, mod.run_config


# One experiment of each chapter, small enough for the suite: the race track (chapter 2),
# on-line robot MLPs (chapter 4) and chapter 5's Q-AHC (its 36 cells of fig. 5.4; the other
# two learners of that figure would add ~30 s of compiling on a cold cache).
QUICK = [
    ("fig2.2", {"runs": 1, "epochs": 3}, ""),
    ("table4.2", {"runs": 1, "trials": 300, "crash": "forward"}, ""),
    ("fig5.4", {"runs": 1, "trials": 300, "crash": "forward"}, "q-ahc "),
]


@pytest.mark.parametrize("eid, scale, prefix", QUICK, ids=[q[0] for q in QUICK])
def test_both_executors_store_identical_results(ray_session, tmp_path, eid, scale, prefix):
    configs, run_fn = _experiment_configs(eid, scale, prefix)
    # The local side runs in this process (workers=1; the pool's workers are the same code,
    # tested in test_sweep.py): its kernels compile once, here, into numba's cache, and
    # Ray's workers load them from there instead of compiling them again.
    for executor, workers in (("local", 1), ("ray", 2)):
        with ResultStore(tmp_path / f"{executor}.db") as store:
            summary = run_sweep(
                configs, run_fn, store, workers=workers, executor=executor, progress=False
            )
        assert summary.ran == summary.total == len({config_key(c) for c in configs})
    local, on_ray = store_contents(tmp_path / "local.db"), store_contents(tmp_path / "ray.db")
    assert len(local) == summary.total
    assert local.keys() == on_ray.keys()
    for key in local:
        assert local[key] == on_ray[key], key


def _seeds(tmp_path: Path, n: int = 8, **extra) -> list[dict]:
    return [{"seed": s, "log": str(tmp_path / "log.txt"), **extra} for s in range(n)]


def test_worker_that_dies_costs_only_its_run(ray_session, tmp_path):
    """The run's worker is SIGKILLed the first time: Ray reruns that run alone."""
    configs = _seeds(tmp_path, bad_seed=5, marker=str(tmp_path / "died"))
    with ResultStore(tmp_path / "r.db") as store:
        summary = run_sweep(
            configs, sweep_workers.dies_first_time, store, executor="ray", progress=False
        )
        assert summary.ran == 8 and store.count() == 8
        for c in configs:
            assert store.get(config_key(c)).result["total"] == sweep_workers.expected_total(
                c["seed"]
            )
        retried = store.get(config_key(configs[5])).result["pid"]
    killed = int((tmp_path / "died").read_text())
    assert retried != killed
    logged = _logged(tmp_path / "log.txt")
    assert logged == Counter({**{s: 1 for s in range(8)}, 5: 2})


def test_worker_killed_from_outside_is_retried(ray_session, tmp_path):
    """A Ray worker killed (SIGKILL) by someone else in the middle of a run, as when a node's
    process is lost: the sweep finishes, only that run is redone (its seed logged twice, its
    stored result from another process), not waited for (the killed run would sleep 120 s
    and its process cannot answer).  No clock: the killer waits for the run to start for as
    long as the sweep runs."""
    pidfile = tmp_path / "pid"
    configs = _seeds(tmp_path, n=10, bad_seed=2, pidfile=str(pidfile), sleep=0.2)
    killed: list[int] = []
    swept = threading.Event()

    def killer() -> None:
        while not pidfile.exists() and not swept.is_set():
            time.sleep(0.05)
        if pidfile.exists():
            pid = int(pidfile.read_text())
            killed.append(pid)
            os.kill(pid, signal.SIGKILL)

    thread = threading.Thread(target=killer, daemon=True)
    thread.start()
    try:
        with ResultStore(tmp_path / "r.db") as store:
            summary = run_sweep(
                configs, sweep_workers.waits_to_be_killed, store, executor="ray", progress=False
            )
            assert summary.ran == 10 and store.count() == 10
            assert len(killed) == 1
            assert store.get(config_key(configs[2])).result["pid"] != killed[0]
    finally:
        swept.set()
        thread.join(60)
    assert _logged(tmp_path / "log.txt") == Counter({**{s: 1 for s in range(10)}, 2: 2})


INTERRUPTED_TWICE = """
import logging, sys
import ray
import sweep_workers
from sarsalab.experiments import sweep
from sarsalab.experiments.store import ResultStore

cancels = []
cancel = ray.cancel
def recording_cancel(ref, **kw):
    cancels.append(ref)
    return cancel(ref, **kw)
ray.cancel = recording_cancel

record = sweep._Recorder.record
def record_then_interrupt(self, *args):
    record(self, *args)
    if self.ran == 2:
        raise KeyboardInterrupt
sweep._Recorder.record = record_then_interrupt

def cancels_on_ctrl_c(db):
    # seeds 0 and 1 are quick, 2 and 3 (in flight at the interrupt) slow
    configs = [{"seed": s, "slow": sys.argv[1]} for s in range(8)]
    before = len(cancels)
    with ResultStore(db) as store:
        try:
            sweep.run_sweep(configs, sweep_workers.seeded_sum, store, workers=2,
                            executor="ray", progress=False)
        except KeyboardInterrupt:
            return len(cancels) - before
    raise AssertionError("the sweep was not interrupted")

own = cancels_on_ctrl_c(sys.argv[2])  # on a local Ray instance of its own
ray.init(address="local", num_cpus=2, include_dashboard=False, configure_logging=False,
         logging_level=logging.WARNING, runtime_env=sweep._local_ray_env())
shared = cancels_on_ctrl_c(sys.argv[3])  # on a session it did not start
ray.shutdown()
print(own, shared)
"""


def test_ctrl_c_cancels_tasks_only_on_an_instance_not_its_own(tmp_path):
    """Interrupted on the local Ray instance it started, a sweep leaves stopping its tasks
    to the ray.shutdown that follows: cancelling each task first raced Ray's driver into
    an abort ("Check failed: ... Tried to complete task that was not pending") in 5 of 40
    Ctrl-Cs of test_sweep.py's Ray sweep on a busy machine (0 of 80 without).  On a session
    it did not start (a cluster, a notebook's), which goes on after the sweep, it cancels
    its tasks in flight (two here: workers=2).  That they are then stopped, not waited for,
    is test_sweep.py's test_ctrl_c_stops_workers_and_resume_completes[ray-group]."""
    slow = tmp_path / "slow"
    sweep_workers.write_slow_switch(slow, 2)
    env = dict(
        os.environ, PYTHONPATH=os.pathsep.join([str(TESTS_DIR.parent / "src"), str(TESTS_DIR)])
    )
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            INTERRUPTED_TWICE,
            str(slow),
            str(tmp_path / "a.db"),
            str(tmp_path / "b.db"),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=900,  # only against a hang
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["0", "2"]


def test_worker_that_always_dies_is_a_sweep_error_after_retries(ray_session, tmp_path):
    configs = [{"seed": s, "bad_seed": 0} for s in range(3)]
    with ResultStore(tmp_path / "r.db") as store:
        with pytest.raises(SweepError) as info:
            run_sweep(configs, sweep_workers.dies_on_seed, store, executor="ray", progress=False)
        assert info.value.config == configs[0]
        assert f"tried {sweep_module._RAY_RETRIES + 1} times" in str(info.value)
        assert '"bad_seed": 0, "seed": 0' in str(info.value)
        assert not store.has(config_key(configs[0]))


def test_run_that_raises_is_reported_with_its_config_and_not_retried(ray_session, tmp_path):
    configs = _seeds(tmp_path, n=4, bad_seed=0)
    with ResultStore(tmp_path / "r.db") as store:
        with pytest.raises(SweepError) as info:
            run_sweep(configs, sweep_workers.fails_on_seed, store, executor="ray", workers=1)
        assert info.value.config == configs[0]
        assert "ValueError: boom on seed 0" in str(info.value)
        assert '"seed": 0' in str(info.value)
        assert isinstance(info.value.__cause__, ValueError)
        assert "fails_on_seed" in str(info.value.__cause__.__cause__)  # the worker's traceback
        assert not store.has(config_key(configs[0]))
    assert _logged(tmp_path / "log.txt")[0] == 1  # a bug is reported, not retried


def test_resume_on_ray_runs_only_what_is_missing(ray_session, tmp_path):
    configs = _seeds(tmp_path, n=10)
    with ResultStore(tmp_path / "r.db") as store:
        run_sweep(configs[:4], sweep_workers.seeded_sum, store, workers=1, progress=False)
        summary = run_sweep(
            configs, sweep_workers.seeded_sum, store, executor="ray", progress=False
        )
        assert (summary.already_done, summary.ran, store.count()) == (4, 6, 10)
    assert _logged(tmp_path / "log.txt") == Counter({s: 1 for s in range(10)})


def test_ray_progress_bar_counts_runs(ray_session, tmp_path, capsys):
    with ResultStore(tmp_path / "r.db") as store:
        run_sweep(_seeds(tmp_path, n=5), sweep_workers.seeded_sum, store, executor="ray", desc="rp")
    err = capsys.readouterr().err
    assert "rp" in err and "5/5" in err


def test_without_ray_a_one_line_message_and_no_work(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now raises ImportError
    with ResultStore(tmp_path / "r.db") as store:
        with pytest.raises(ExecutorUnavailable, match=r"pip install 'sarsalab\[ray\]'"):
            run_sweep(_seeds(tmp_path), sweep_workers.seeded_sum, store, executor="ray")
        assert store.count() == 0
    assert not (tmp_path / "log.txt").exists()
    db = tmp_path / "cli.db"
    code = cli.main(["run", "fig2.7", "--scale", "quick", "--executor", "ray", "--store", str(db)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.strip().count("\n") == 0, err
    assert "pip install 'sarsalab[ray]'" in err
    assert not db.exists()  # refused before the store was made


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--address", "10.0.0.1:6379"], "--address"),
        (["--executor", "dask"], "invalid choice: 'dask'"),
        (["--executor", "ray", "--address", "nohost"], "address: expected host:port"),
        # nothing listens on port 1: refused at once, not after Ray's long retries
        (["--executor", "ray", "--address", "127.0.0.1:1"], "no Ray cluster answers at"),
    ],
)
def test_bad_executor_options_are_refused(tmp_path, capsys, argv, needle):
    db = tmp_path / "r.db"
    try:
        code = cli.main(["run", "fig2.7", "--scale", "quick", "--store", str(db), *argv])
    except SystemExit as exc:  # argparse
        code = exc.code
    assert code == 2
    assert needle in capsys.readouterr().err
    assert not db.exists()


def test_run_sweep_refuses_unknown_executor(tmp_path):
    with ResultStore(tmp_path / "r.db") as store:
        with pytest.raises(ValueError, match="valid executors are: local, ray"):
            run_sweep([{"seed": 1}], sweep_workers.seeded_sum, store, executor="threads")


def test_cli_run_on_its_own_ray_instance_matches_local_and_reports(tmp_path, monkeypatch):
    """`sarsalab run --executor ray` starts (and stops) a local Ray instance; the store it
    writes equals the local pool's, and `sarsalab report` reads it."""
    opts = ["fig2.7", "--scale", "quick", "--runs", "1", "--epochs", "2", "--seed", "4"]
    env = dict(os.environ, PYTHONPATH=str(TESTS_DIR.parent / "src"))
    proc = subprocess.run(
        [sys.executable, "-m", "sarsalab", "run", *opts, "--executor", "ray", "--json"]
        + ["--no-progress", "--store", "ray.db"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,  # only against a hang: a cold start of Ray on a busy machine is slow
    )
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["executor"] == "ray" and out["ran"] == out["distinct_runs"] > 0
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", *opts, "--workers", "2", "--no-progress", "--store", "local.db"]) == 0
    assert store_contents(tmp_path / "ray.db") == store_contents(tmp_path / "local.db")
    assert cli.main(["report", *opts, "--store", "ray.db", "--json"]) == 0
