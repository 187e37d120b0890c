"""``sarsalab bench racetrack``: agent steps per second, compiled vs plain Python.

A step is everything a training run does per step: the environment step (slip, path,
restart), the action selection (Boltzmann over 9 actions) and the update (TD error, table
and eligibility buffer).  Each rule trains from scratch on the large track with
lambda = 0.75 for a fixed number of trials, on one core, after a warm-up run that loads the
compiled kernels; steps per second = steps taken / wall time, the best of ``repeats``
identical runs (the usual way to time code on a machine that does other things too).  The
plain-Python reference (:func:`sarsalab.reference.py_modified_q_steps`) does the same work
for Modified Q, timed once.
"""

from __future__ import annotations

import platform
import time

from sarsalab.envs.racetrack import load_track
from sarsalab.learners.tabular import train
from sarsalab.rules import ALL_METHODS


def bench_racetrack(
    n_trials: int = 100, python_steps: int = 100_000, lam: float = 0.75, repeats: int = 3
) -> dict:
    """Measure every method's compiled steps/s and the Python reference's, in one run."""
    track = load_track("large")
    rows = []
    for rule in ALL_METHODS:
        train("small", rule, lam=lam, n_trials=1, seed=0)  # warm-up: load the kernels
        dt = float("inf")
        for _ in range(repeats):
            t0 = time.perf_counter()
            res = train(track, rule, lam=lam, n_trials=n_trials, seed=0)
            dt = min(dt, time.perf_counter() - t0)
        steps = int(res.steps.sum())
        rows.append({"method": rule, "steps": steps, "seconds": dt, "steps_per_second": steps / dt})
    from sarsalab.reference import py_modified_q_steps

    t0 = time.perf_counter()
    done = py_modified_q_steps(track, python_steps, seed=0, lam=lam)
    dt = time.perf_counter() - t0
    py_rate = done / dt
    modified = next(r for r in rows if r["method"] == "modified")
    return {
        "track": "large",
        "lambda": lam,
        "trials_per_method": n_trials,
        "repeats": repeats,
        "machine": f"{platform.processor() or platform.machine()}, Python "
        f"{platform.python_version()}",
        "methods": rows,
        "python_reference": {
            "method": "modified (plain Python)",
            "steps": done,
            "seconds": dt,
            "steps_per_second": py_rate,
        },
        "speedup_modified_vs_python": modified["steps_per_second"] / py_rate,
    }


def format_bench(b: dict) -> str:
    lines = [
        f"race track bench: large track, lambda = {b['lambda']}, {b['trials_per_method']} "
        f"trials from scratch per method, best of {b['repeats']}, one core ({b['machine']})",
        "",
        f"{'method':<26}{'steps':>12}{'seconds':>10}{'steps/s':>14}",
    ]
    for r in [*b["methods"], b["python_reference"]]:
        lines.append(
            f"{r['method']:<26}{r['steps']:>12,}{r['seconds']:>10.3f}"
            f"{r['steps_per_second']:>14,.0f}"
        )
    lines.append("")
    lines.append(f"modified, compiled / plain Python: {b['speedup_modified_vs_python']:,.0f} x")
    return "\n".join(lines)
