"""The main job of the README: Modified Q-Learning (lambda = 0.75) on the small track.

Trains one run for a few hundred trials, prints a short summary, and writes the learning
curve (PNG and CSV) and a picture of a greedy trajectory into the output folder.
"""

from __future__ import annotations

import time
from pathlib import Path

from sarsalab.envs.racetrack import load_track
from sarsalab.io import save_figure, write_csv, write_json
from sarsalab.learners.tabular import evaluate_greedy, train
from sarsalab.report.plots import Curve, learning_curves
from sarsalab.report.racetrack import trajectory_figure
from sarsalab.solvers import optimal_expected_steps


def run_demo(out: str | Path = "sarsalab-demo", n_trials: int = 500, seed: int = 0) -> dict:
    """Train, evaluate, draw; return the summary."""
    out = Path(out)
    t0 = time.perf_counter()
    track = load_track("small")
    res = train(track, "modified", lam=0.75, n_trials=n_trials, seed=seed)
    ev = evaluate_greedy(track, res.q, n_trials=200, seed=seed)
    best = optimal_expected_steps(track)
    n_ep = n_trials // 20
    ep = res.steps[: n_ep * 20].reshape(n_ep, 20)
    fig = learning_curves(
        [Curve("modified, lambda = 0.75", ep.mean(1), ep.std(1))],
        title=f"Modified Q, small track, seed {seed} (band: ±1 sd within each epoch)",
        floor=best,
    )
    files = [save_figure(fig, out / "learning_curve.png")]
    files.append(
        write_csv(
            out / "learning_curve.csv",
            ["trial", "steps"],
            [[i + 1, int(s)] for i, s in enumerate(res.steps)],
        )
    )
    fig = trajectory_figure(
        track,
        ev.path,
        f"greedy trajectory (the median of 200 greedy trials) after {n_trials} trials",
    )
    files.append(save_figure(fig, out / "trajectory.png"))
    summ = {
        "track": "small",
        "rule": "modified",
        "lambda": 0.75,
        "trials": n_trials,
        "seed": seed,
        "first_trial_steps": int(res.steps[0]),
        "last_epoch_mean_steps": float(ep[-1].mean()),
        "greedy_median_steps": ev.median_steps,
        "greedy_capped_trials": ev.capped,
        "greedy_path_steps": int(len(ev.path)),
        "optimal_expected_steps": best,
        "seconds": time.perf_counter() - t0,
        "files": [str(f) for f in files],
    }
    files.append(write_json(out / "summary.json", summ))
    summ["files"].append(str(files[-1]))
    return summ


def format_demo(s: dict) -> str:
    return "\n".join(
        [
            f"Modified Q-Learning, lambda = {s['lambda']}, {s['trials']} trials on the "
            f"{s['track']} track (seed {s['seed']}), {s['seconds']:.1f} s",
            f"  first trial:                 {s['first_trial_steps']:>8} steps",
            f"  last epoch (20 trials) mean: {s['last_epoch_mean_steps']:>8.1f} steps",
            f"  greedy policy, 200 trials:   {s['greedy_median_steps']:>8.1f} steps (median; "
            f"{s['greedy_capped_trials']} trials did not finish within 1000 steps)",
            f"  optimal (value iteration):   {s['optimal_expected_steps']:>8.2f} steps",
            "  wrote: " + ", ".join(s["files"]),
        ]
    )
