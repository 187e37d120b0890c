"""The main job of the README: Modified Q-Learning on the small race track, then the best
robot controller of chapter 4.

Race track: trains one run for 10,000 trials (the thesis's 500 epochs of 20; a fraction
of a second), prints a short summary, and writes the learning curve (PNG and CSV) and a
picture of a greedy trajectory.  Shorter training leaves greedy policies that stand still:
after 500 trials (seed 0) 38 of 200 greedy trials stop at rest in a state whose greedy
action is "no acceleration" and never finish; after 10,000 none do.  Robot: trains the
thesis's best controller (on-line Modified Q, eta = 2.0, lambda = 0.25, 30,000 rooms),
evaluates it greedily on 1,000 new rooms (table 4.6's test) and draws its trajectories from
several starts in a new room.  Everything goes into the output folder.
"""

from __future__ import annotations

import time
from pathlib import Path

from sarsalab.envs.racetrack import load_track
from sarsalab.io import save_figure, write_csv, write_json
from sarsalab.learners.tabular import GREEDY_TIES, evaluate_greedy, train
from sarsalab.solvers import optimal_expected_steps


def run_demo(
    out: str | Path = "sarsalab-demo",
    n_trials: int = 10_000,
    seed: int = 0,
    robot_trials: int = 30_000,
    robot_rooms: int = 1_000,
) -> dict:
    """Train, evaluate, draw; return the summary (the robot's part under ``"robot"``)."""
    # the pictures' modules (matplotlib) are imported here, not with the module, so that
    # the command line reads this function's defaults without loading them
    from sarsalab.report.chapter2 import trajectory_figure
    from sarsalab.report.plots import Curve, learning_curves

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
        logx=n_ep > 50,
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
        moves=ev.moves,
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
        "greedy_trials": len(ev.steps),
        "greedy_ties": GREEDY_TIES,
        "greedy_finished": ev.finished,
        "greedy_finished_fraction": ev.finished_fraction,
        "greedy_finished_mean_steps": ev.finished_mean_steps,
        "greedy_median_steps": ev.median_steps,
        "greedy_capped_trials": ev.capped,
        "greedy_stuck_at_rest": ev.stuck_at_rest,
        "greedy_max_steps": ev.max_steps,
        "greedy_path_steps": int(len(ev.path)),
        "optimal_expected_steps": best,
        "seconds": time.perf_counter() - t0,
        "files": [str(f) for f in files],
    }
    if robot_trials > 0:
        summ["robot"] = run_robot_demo(out, n_trials=robot_trials, rooms=robot_rooms, seed=seed)
        summ["files"] += summ["robot"]["files"]
    summ["total_seconds"] = time.perf_counter() - t0
    files.append(write_json(out / "summary.json", summ))
    summ["files"].append(str(files[-1]))
    return summ


def run_robot_demo(out: Path, *, n_trials: int, rooms: int, seed: int) -> dict:
    """The best controller of chapter 4: train, save, evaluate on new rooms, draw."""
    from sarsalab.envs.robot import RobotWorld
    from sarsalab.experiments.chapter4 import BEST, compact_result
    from sarsalab.learners.connectionist import MLPParams, evaluate_robot, train_robot
    from sarsalab.learners.controller import save_controller
    from sarsalab.report.robot_runs import trajectory_figure

    t0 = time.perf_counter()
    world = RobotWorld()
    eta, lam = BEST  # the thesis's best cell (section 4.4.3), with the record's other fields
    params = MLPParams(rule="modified", method="online", eta=eta, lam=lam)
    res = train_robot(world, params, n_trials=n_trials, seed=seed)
    window = min(5_000, n_trials)
    r = compact_result(res, block=100, window=window)
    train_seconds = time.perf_counter() - t0
    saved = save_controller(
        out / "robot-controller.npz",
        weights=res.weights,
        world=world.to_dict(),
        params=params.to_dict(),
        n_trials=n_trials,
        seed=seed,
        summary={k: r[k] for k in ("mean_payoff", "mean_steps", "updates", "successful")},
    )
    ev = evaluate_robot(world, res.weights, params, n_rooms=rooms, temperature=0.0, seed=seed)
    paths = trajectories_for_demo(world, res.weights, params, seed)
    fig = trajectory_figure(
        paths, title=f"trained robot (on-line Modified Q, {n_trials:,} rooms): a new room"
    )
    pic = save_figure(fig, out / "robot-trajectories.png")
    return {
        "rule": params.rule,
        "method": params.method,
        "eta": params.eta,
        "lambda": params.lam,
        "trials": n_trials,
        "train_seconds": train_seconds,
        "window": window,
        "final_payoff": r["mean_payoff"],
        "updates": r["updates"],
        "mean_steps": r["mean_steps"],
        "status": r["status"],
        "evaluation": {
            "n_rooms": ev["n_rooms"],
            "temperature": 0.0,
            **{k: ev[k] for k in ("payoff", "goal", "crash", "timeout", "mean_steps")},
        },
        "seconds": time.perf_counter() - t0,
        "files": [str(saved), str(pic)],
    }


def trajectories_for_demo(world, weights, params, seed: int):
    from sarsalab.learners.connectionist import trajectories

    return trajectories(world, weights, params, seed=seed, starts=4, max_steps=world.max_steps)


def _format_greedy(s: dict) -> list[str]:
    n, done = s["greedy_trials"], s["greedy_finished"]
    best = s["optimal_expected_steps"]
    lines = [
        f"  greedy policy ({s['greedy_ties']}), {n} trials:",
        f"    finished:                  {done:>8} of {n} ({100 * done / n:.1f} %)",
    ]
    if done:
        mean = s["greedy_finished_mean_steps"]
        lines.append(
            f"    their mean:                {mean:>8.1f} steps = optimal + {mean - best:.1f} "
            f"({100 * (mean / best - 1):.0f} % above the floor)"
        )
    if done < n:
        lines.append(
            f"    not finished in {s['greedy_max_steps']} steps:  {n - done:>5} "
            f"({s['greedy_stuck_at_rest']} standing still at rest: 'no acceleration' is the "
            "greedy action there)"
        )
    return lines


def format_demo(s: dict) -> str:
    return "\n".join(
        [
            f"Modified Q-Learning, lambda = {s['lambda']}, {s['trials']:,} trials on the "
            f"{s['track']} track (seed {s['seed']}), {s['seconds']:.1f} s",
            f"  first trial:                 {s['first_trial_steps']:>8} steps",
            f"  last epoch (20 trials) mean: {s['last_epoch_mean_steps']:>8.1f} steps",
            f"  optimal (value iteration):   {s['optimal_expected_steps']:>8.2f} steps "
            "(the floor: expected steps from the start line)",
        ]
        + _format_greedy(s)
        + (_format_robot(s["robot"]) if "robot" in s else [])
        + ["  wrote: " + ", ".join(s["files"])]
    )


def _format_robot(r: dict) -> list[str]:
    ev = r["evaluation"]
    n = ev["n_rooms"]
    return [
        "",
        f"Robot (chapter 4): on-line Modified Q, eta = {r['eta']}, lambda = {r['lambda']}, "
        f"{r['trials']:,} training rooms, {r['train_seconds']:.1f} s",
        f"  average final payoff, last {r['window']:,} rooms: {r['final_payoff']:.3f}  "
        f"(updates {r['updates']:,}, mean trial {r['mean_steps']:.1f} steps)",
        f"  greedy on {n:,} new rooms:   goal {ev['goal']} ({100 * ev['goal'] / n:.1f} %), "
        f"crash {ev['crash']}, time-out {ev['timeout']}, average payoff {ev['payoff']:.3f}",
    ]
