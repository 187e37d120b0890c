"""Reports of ``modern`` (today's agents beside the thesis's) and ``modern-search`` (the
tiny search for the tuned settings) from the store; they need no Stable-Baselines3.

As for every experiment, a report regenerates the run configurations from the same scale
and seed options as ``sarsalab run`` and reads exactly those runs.

Statistics, per (task, learner, setting) over its seeds: how many reached the criterion
within the budget; the median environment steps and wall time to it over all seeds (a
seed that did not reach it counts as more than the budget, so the median is "not within
the budget" when fewer than half did) and the range of those that did; the final greedy
result's mean over the seeds (robot: goals, crashes, time-outs of 1,000 rooms and the mean
payoff; race track: the mean greedy trial length and its ratio to the floor); the training
speed (environment steps per second of training wall time) and the wall time per run.
"""

from __future__ import annotations

import math
import statistics
import textwrap
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import LogFormatterSciNotation, LogLocator, NullFormatter

from sarsalab import criteria
from sarsalab.experiments import sb3 as M
from sarsalab.experiments.store import MissingRuns, ResultStore
from sarsalab.io import save_figure, write_csv, write_json
from sarsalab.report.cells import CellData, collect_cells
from sarsalab.report.tables import Table, num

__all__ = [
    "ModernData",
    "MissingRuns",
    "cell_summary",
    "collect",
    "figure",
    "format_table",
    "html_tables",
    "statement",
    "summary",
    "write_report",
]

#: line colours per (learner, setting)
COLOURS = {
    ("modified-q", "thesis"): "black",
    ("dqn", "default"): "tab:blue",
    ("dqn", "tuned"): "tab:cyan",
    ("ppo", "default"): "tab:red",
    ("ppo", "tuned"): "tab:orange",
}


#: the stored runs of an experiment (:class:`sarsalab.report.cells.CellData`)
ModernData = CellData


def collect(exp: M.Experiment, store: ResultStore, *, runs: int, trials: int,
            base_seed: int = 0) -> CellData:  # fmt: skip
    """Every stored run of the comparison's set (:func:`sarsalab.report.cells.collect_cells`)."""
    words = f"{runs} seeds, {trials:,} trials for a 30,000-trial run"
    return collect_cells(M, exp, store, runs=runs, trials=trials, base_seed=base_seed, words=words)


# --------------------------------------------------------------------------------------------
# numbers


def _median_inf(values) -> float | None:
    med = statistics.median(math.inf if v is None else v for v in values)
    return None if math.isinf(med) else float(med)


def _mean(values) -> float | None:
    v = [x for x in values if x is not None]
    return float(np.mean(v)) if v else None


def cell_summary(rows) -> dict:
    """The numbers of one (task, learner, setting) over its seeds."""
    c0 = rows[0].config
    res = [r.result for r in rows]
    steps = [r.get("steps_to_success") for r in res]
    walls = [r.get("wall_to_success") for r in res]
    reached = [s for s in steps if s is not None]
    reached_w = [w for w in walls if w is not None]
    out = {
        "env": c0["env"],
        "learner": c0["learner"],
        "setting": c0["setting"],
        "candidate": c0.get("candidate"),
        "hyper": c0.get("hyper"),
        "budget": c0["budget"],
        "seeds": [int(r.config["seed"]) for r in rows],
        "runs": len(rows),
        "reached": len(reached),
        "steps_to_success": steps,
        "wall_to_success": walls,
        "median_steps_to_success": _median_inf(steps),
        "median_wall_to_success": _median_inf(walls),
        "steps_min": min(reached) if reached else None,
        "steps_max": max(reached) if reached else None,
        "wall_min": min(reached_w) if reached_w else None,
        "wall_max": max(reached_w) if reached_w else None,
        "steps_done": [int(r["steps_done"]) for r in res],
        "trials_done": [int(r["trials_done"]) for r in res],
        "train_wall": [float(r["train_wall"]) for r in res],
        "steps_per_second": _mean(r.get("steps_per_second") for r in res),
        "run_wall": [float(r.wall_time) for r in rows],
        "run_wall_mean": float(np.mean([r.wall_time for r in rows])),
        "run_wall_total": float(np.sum([r.wall_time for r in rows])),
    }
    if c0["env"] == "robot":
        out["window"] = c0["window"]
        out["n_rooms"] = c0["n_rooms"]
        w = c0["window"]
        out["final_window_payoff"] = [
            criteria.mean(r["payoff"][-w:]) if len(r["payoff"]) else None for r in res
        ]
        for k in ("final_payoff", "final_goal", "final_crash", "final_timeout",
                  "final_mean_steps"):  # fmt: skip
            out[k] = [r[k] for r in res]
            out[k + "_mean"] = _mean(out[k])
    else:
        out["floor"] = float(res[0]["floor"])
        out["margin"] = c0["margin"]
        for k in ("final_mean_steps", "final_capped", "final_ratio"):
            out[k] = [r[k] for r in res]
            out[k + "_mean"] = _mean(out[k])
    return out


def _search_results(rows) -> list[dict]:
    return [{**r.result, "window": r.config.get("window")} for r in rows]


def _floor() -> float:
    from sarsalab.solvers import optimal_expected_steps

    return float(optimal_expected_steps(M.TRACK))


def summary(exp: M.Experiment, data: ModernData) -> dict:
    """The numbers of the report, as a JSON-able dict."""
    head = {
        "experiment": exp.id,
        "title": exp.title,
        "kind": exp.kind,
        "runs": data.runs,
        "trials": data.trials,
        "base_seed": data.base_seed,
        "budgets": {env: M.budget(env, data.trials) for env in M.ENVS},
        "window": M.window(data.trials),
        "protocol": (
            "robot: Robot-v0 with table 4.6's world, the training rooms of the seed; criterion "
            "= the first trial at which the mean final payoff of the last "
            f"{M.window(data.trials):,} training trials exceeds {M.SUCCESS:g}; final = greedy "
            "on the 1,000 new rooms of table 4.6 (EVAL streams of the seed, 200 steps). "
            "race track: RaceTrack-v0 (small); "
            f"criterion = every budget/{M.CHECKS} steps, {M.CHECK_TRIALS} greedy trials, mean "
            f"length within {M.MARGIN:.0%} of the optimal floor; final = {M.FINAL_TRIALS:,} "
            "greedy trials. Wall time on one core, training only."
        ),
        "learners": dict(M.LEARNERS),
        "floor": _floor(),
    }
    if exp.kind == "search":
        cells = []
        for (env, learner), per in data.cells.items():
            settings = {s: cell_summary(rows) for s, rows in per.items()}
            results = {s: _search_results(rows) for s, rows in per.items()}
            best = M.pick(env, results)
            chosen = M.CHOSEN.get((learner, env))
            for s, c in settings.items():
                c["picked"] = s == best
                c["rank_key"] = list(M.search_rank(env, results[s]))
            cells.append({
                "env": env,
                "learner": learner,
                "settings": list(settings.values()),
                "pick": best,
                "chosen": chosen,
                "chosen_is_pick": chosen == best,
            })  # fmt: skip
        walls = [w for c in cells for s in c["settings"] for w in s["run_wall"]]
        return {**head, "cells": cells, "wall_total": float(sum(walls)),
                "runs_total": len(walls)}  # fmt: skip
    rows = [cell_summary(r) for per in data.cells.values() for r in per.values()]
    walls = [w for r in rows for w in r["run_wall"]]
    versions = {}
    for per in data.cells.values():
        for rs in per.values():
            for r in rs:
                for k in ("sb3_version", "torch_version"):
                    if k in r.result:
                        versions[k] = r.result[k]
    return {**head, "rows": rows, "wall_total": float(sum(walls)), "runs_total": len(walls),
            **versions}  # fmt: skip


# --------------------------------------------------------------------------------------------
# picture


def _thin(x: np.ndarray, y: np.ndarray, n: int = 600) -> tuple[np.ndarray, np.ndarray]:
    if len(x) <= n:
        return x, y
    idx = np.unique(np.linspace(0, len(x) - 1, n).astype(np.int64))
    return x[idx], y[idx]


def _label_short_log_axis(ax) -> None:
    """On a log x axis of at most two decades, minor ticks at 2 and 5 of each decade,
    labelled (matplotlib labels every minor tick on such short axes, and the labels
    overlap); on a longer one the decades alone are labelled."""
    lo, hi = ax.get_xlim()
    if lo > 0 and math.log10(hi / lo) <= 2.0:
        ax.xaxis.set_minor_locator(LogLocator(base=10, subs=(2.0, 5.0)))
        ax.xaxis.set_minor_formatter(
            LogFormatterSciNotation(labelOnlyBase=False, minor_thresholds=(math.inf, math.inf))
        )
    else:
        ax.xaxis.set_minor_formatter(NullFormatter())


def _robot_curve(result: dict, window: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(steps, wall, mean payoff of the last window trials)`` at each trial's end from
    the window's first full one on."""
    p = np.asarray(result["payoff"], dtype=np.float64)
    if len(p) < window:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    means = criteria.window_means(p, window)  # exact, as the criterion compares them
    steps = np.cumsum(np.asarray(result["length"], dtype=np.int64))[window - 1 :]
    wall = np.asarray(result["wall"], dtype=np.float64)[window - 1 :]
    return steps, wall, means


def figure(data: ModernData, summ: dict) -> Figure:
    """Success against environment steps (left) and wall time (right): the robot's
    criterion (the last-window mean training payoff) and the race track's (the greedy
    mean trial length over the floor), one thin line per seed, a cross where a seed first
    met the criterion."""
    fig = Figure(figsize=(12.5, 8.8), layout="constrained")
    axes = fig.subplots(2, 2)
    labels_done = set()
    reached = {(r["env"], r["learner"], r["setting"]): r["reached"] for r in summ["rows"]}
    for (env, learner), per in data.cells.items():
        row = 0 if env == "robot" else 1
        for setting, runs in per.items():
            colour = COLOURS.get((learner, setting), "tab:gray")
            n_ok = reached[(env, learner, setting)]
            label = f"{learner} {setting} ({n_ok}/{len(runs)} reached)"
            for run in runs:
                res, cfg = run.result, run.config
                if env == "robot":
                    steps, wall, y = _robot_curve(res, cfg["window"])
                    hit_y = M.SUCCESS
                else:
                    steps = np.asarray(res["check_steps"], dtype=np.float64)
                    wall = np.asarray(res["check_wall"], dtype=np.float64)
                    y = np.asarray(res["check_mean"], dtype=np.float64) / res["floor"]
                    hit_y = 1.0 + M.MARGIN
                for col, x in ((0, steps), (1, wall)):
                    ax = axes[row, col]
                    if len(x):
                        xs, ys = _thin(np.asarray(x, dtype=np.float64), y)
                        key = (row, col, learner, setting)
                        ax.plot(xs, ys, color=colour, lw=0.9, alpha=0.7,
                                label=label if key not in labels_done else None)  # fmt: skip
                        labels_done.add(key)
                    hit = res.get("steps_to_success") if col == 0 else res.get("wall_to_success")
                    if hit is not None and hit > 0:
                        ax.plot([hit], [hit_y], marker="x", color=colour, ms=8, mew=2)
    budgets = summ["budgets"]
    for col in (0, 1):
        ax = axes[0, col]
        ax.axhline(M.SUCCESS, color="0.4", ls="--", lw=1)
        ax.set_ylim(0.3, 1.01)
        ax.set_ylabel(f"mean final payoff, last {summ['window']:,} training trials")
        ax.set_title(f"robot (Robot-v0): criterion > {M.SUCCESS:g}; budget "
                     f"{budgets['robot']:,} steps", fontsize="medium")  # fmt: skip
        ax = axes[1, col]
        ax.axhline(1.0 + M.MARGIN, color="0.4", ls="--", lw=1)
        ax.set_yscale("log")
        ax.set_ylim(0.9, 1.15 * M.GREEDY_MAX_STEPS / summ["floor"])
        ax.set_ylabel("greedy mean trial length / optimal floor (top: every trial cut)")
        ax.set_title(f"race track (RaceTrack-v0, small): criterion ≤ {1 + M.MARGIN:.2f}; "
                     f"budget {budgets['racetrack']:,} steps", fontsize="medium")  # fmt: skip
        for r in (0, 1):
            axes[r, col].set_xscale("log")
            _label_short_log_axis(axes[r, col])
            axes[r, col].grid(alpha=0.3)
            axes[r, col].set_xlabel("environment steps" if col == 0 else
                                    "training wall time (s, one core)")  # fmt: skip
    # one legend a row, in the middle of the wall-time panel: the compiled learner's lines
    # end below 1 s and SB3's begin near 10 s, so the decades between are empty (legends in
    # the corners hid curves); the steps panel has the same lines
    for r in (0, 1):
        axes[r, 1].legend(fontsize="x-small", loc="center")
    title = (
        f"{summ['experiment']}: today's agents beside Modified Q, {summ['runs']} seeds each "
        "(one line per seed; x: where a seed first met the thesis's criterion)"
    )
    fig.suptitle(textwrap.fill(title, 140), fontsize="medium")
    return fig


_HEAD = ["env", "learner", "setting", "candidate", "budget", "runs", "reached",
         "median_steps_to_success", "steps_min", "steps_max", "median_wall_to_success",
         "wall_min", "wall_max", "final_goal_mean", "final_crash_mean", "final_timeout_mean",
         "final_payoff_mean", "final_mean_steps_mean", "final_ratio_mean",
         "steps_per_second", "run_wall_mean", "run_wall_total"]  # fmt: skip


def write_report(exp: M.Experiment, data: ModernData, out: Path) -> list[Path]:
    """Write the PNG (evaluation), CSVs and the JSON summary into ``out``."""
    out = Path(out)
    summ = summary(exp, data)
    written = []
    if exp.kind == "search":
        rows = [s for c in summ["cells"] for s in c["settings"]]
        head = [*_HEAD, "picked"]
    else:
        written.append(save_figure(figure(data, summ), out / f"{exp.id}.png"))
        rows = summ["rows"]
        head = _HEAD
    written.append(write_csv(out / f"{exp.id}.csv", head, [[r.get(k) for k in head]
                                                           for r in rows]))  # fmt: skip
    per_run = []
    for r in rows:
        finals = r.get("final_goal") or r.get("final_mean_steps")
        for i, seed in enumerate(r["seeds"]):
            per_run.append([r["env"], r["learner"], r["setting"], seed, r["steps_to_success"][i],
                            r["wall_to_success"][i], r["steps_done"][i], r["trials_done"][i],
                            r["train_wall"][i], finals[i], r["run_wall"][i]])  # fmt: skip
    written.append(write_csv(
        out / f"{exp.id}_runs.csv",
        ["env", "learner", "setting", "seed", "steps_to_success", "wall_to_success",
         "steps_done", "trials_done", "train_wall_s", "final_goal_or_mean_steps", "run_wall_s"],
        per_run,
    ))  # fmt: skip
    written.append(write_json(out / f"{exp.id}.json", summ))
    return written


# --------------------------------------------------------------------------------------------
# text


def _num(v, fmt: str = ",.0f") -> str:
    return "-" if v is None else format(v, fmt)


def _to_cell(r: dict, key: str, fmt: str) -> str:
    med = r[f"median_{key}_to_success"]
    if med is None:
        return "not reached"
    return format(med, fmt)


def _final_cell(r: dict) -> str:
    if r["env"] == "robot":
        return (f"{r['final_goal_mean']:.1f}/{r['final_crash_mean']:.1f}/"
                f"{r['final_timeout_mean']:.1f} ({r['final_payoff_mean']:.3f})")  # fmt: skip
    return f"{r['final_mean_steps_mean']:.1f} ({r['final_ratio_mean']:.2f} x floor)"


def format_table(summ: dict) -> str:
    """The summary as text."""
    lines = [f"{summ['experiment']}: {summ['title']}", "", "Protocol: " + summ["protocol"], ""]
    b = summ["budgets"]
    lines.append(f"budgets: robot {b['robot']:,} steps, race track {b['racetrack']:,} steps; "
                 f"{summ['runs']} seeds (trials {summ['trials']:,})")  # fmt: skip
    lines.append("")
    head = (f"{'task':<10}{'learner':<11}{'setting':<9}{'reached':>8}{'median steps':>14}"
            f"{'median wall s':>14}{'greedy final':>30}{'steps/s':>10}{'s/run':>8}")  # fmt: skip
    if summ["kind"] == "search":
        lines += [head + "  pick", "-" * (len(head) + 6)]
        for c in summ["cells"]:
            for s in c["settings"]:
                lines.append(_row(s) + ("  <- pick" if s["picked"] else ""))
            if c["chosen"] is not None and not c["chosen_is_pick"]:
                lines.append(f"  NOTE: CHOSEN for this cell is {c['chosen']}, not the pick")
        lines.append("")
        lines.append(
            "pick: the best median steps to the criterion on the search seeds (not reached: "
            "more than the budget), then the best mean payoff of the last window of training "
            "trials (robot) or the shortest final greedy mean length (race track)"
        )
        for c in summ["cells"]:
            pick = next(s for s in c["settings"] if s["picked"])
            lines.append(f"  {c['learner']} on {c['env']}: pick {c['pick']} = {pick['hyper']}")
        lines.append(f"{summ['runs_total']} runs, {summ['wall_total']:.0f} s of run wall time")
        return "\n".join(lines)
    lines += [head, "-" * len(head)]
    for r in summ["rows"]:
        lines.append(_row(r))
    lines.append("")
    lines.append(
        "reached: seeds that met the criterion within the budget; median steps / wall s: "
        "environment steps and training wall time (one core) to the criterion, over all "
        "seeds, a seed not reaching it counted as more than the budget; greedy final: robot "
        "goals/crashes/time-outs of the 1,000 rooms of table 4.6 (mean over seeds) and the "
        "mean final payoff; race track: mean greedy trial length over 1,000 trials and its "
        "ratio to the optimal floor; steps/s: environment steps per second of training; "
        "s/run: wall time of a whole run (training, checks, evaluation)"
    )
    tuned = [r for r in summ["rows"] if r["setting"] == "tuned"]
    for r in tuned:
        lines.append(f"  tuned {r['learner']} on {r['env']} ({r['candidate']}): {r['hyper']}")
    if "sb3_version" in summ:
        lines.append(f"Stable-Baselines3 {summ['sb3_version']}, torch {summ['torch_version']}")
    lines.append(f"{summ['runs_total']} runs, {summ['wall_total']:.0f} s of run wall time in all")
    return "\n".join(lines)


def _row(r: dict) -> str:
    setting = r["setting"] if r["setting"] in ("default", "tuned", "thesis") else r["setting"]
    return (
        f"{r['env']:<10}{r['learner']:<11}{setting:<9}"
        f"{str(r['reached']) + '/' + str(r['runs']):>8}{_to_cell(r, 'steps', ',.0f'):>14}"
        f"{_to_cell(r, 'wall', ',.1f'):>14}{_final_cell(r):>30}"
        f"{_num(r['steps_per_second']):>10}{r['run_wall_mean']:>8.0f}"
    )


# --------------------------------------------------------------------------------------------
# the HTML page's tables (sarsalab.report.html)


def _html_final(r: dict) -> str:
    """The greedy final result of a ``modern`` row: robot goals / crashes / time-outs of
    the 1,000 rooms (mean over the seeds) and the mean payoff; race track the mean greedy
    length and its ratio to the floor."""
    if r["env"] == "robot":
        counts = " / ".join(num(r[f"final_{k}_mean"], ".1f") for k in ("goal", "crash", "timeout"))
        return f"{counts} ({num(r['final_payoff_mean'], '.3f')})"
    return f"{num(r['final_mean_steps_mean'], '.1f')} ({num(r['final_ratio_mean'], '.2f')} × floor)"


def _html_row(r: dict, picked: bool | None = None) -> list:
    setting = r["setting"] + (
        f" ({r['candidate']})" if r.get("candidate") not in (None, r["setting"]) else ""
    )
    row = [r["env"], r["learner"], setting, f"{r['reached']}/{r['runs']}",
           num(r["median_steps_to_success"], ",.0f"), num(r["median_wall_to_success"], ",.1f"),
           _html_final(r), num(r["steps_per_second"], ",.0f"),
           num(r["run_wall_total"], ",.0f")]  # fmt: skip
    if picked is not None:
        row.append(("pick", "in") if picked else "")
    return row


_HTML_HEAD = ["task", "learner", "setting", "reached", "median steps to the criterion",
              "median wall s to it", "greedy final", "steps/s", "wall s, all runs"]  # fmt: skip


def html_tables(summ: dict) -> list[Table]:
    """Our numbers of a summary as the HTML page's table: ``modern`` (today's agents
    beside Modified Q) or ``modern-search`` (the settings tried, with the picks)."""
    note = (f"budgets {summ['budgets']['robot']:,} robot / {summ['budgets']['racetrack']:,} "
            f"race-track steps; robot window {summ['window']:,} training trials")  # fmt: skip
    if summ["kind"] == "search":
        rows = [_html_row(s, s["picked"]) for c in summ["cells"] for s in c["settings"]]
        return [Table("The tuned settings' search", [*_HTML_HEAD, "picked"], rows, note)]
    return [Table(f"Steps and wall time to the thesis's criterion, {summ['runs']} seeds",
                  _HTML_HEAD, [_html_row(r) for r in summ["rows"]], note)]  # fmt: skip


def statement(summ: dict) -> tuple[str, str]:
    """The ``(label, text)`` line the HTML page heads the numbers with: how the runs are made
    (the thesis has no such experiment)."""
    return "Protocol", summ["protocol"]
