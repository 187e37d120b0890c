"""Reports for chapter 2: learning curves, trajectories and tables from the store.

A report regenerates the exact run configurations of the experiment (same scale and seed
options as ``sarsalab run``) and reads those runs from the store, so what it shows is
precisely that sweep, never a mixture of scales.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np

from sarsalab.envs.racetrack import ACTIONS, Track, load_track
from sarsalab.experiments import scales
from sarsalab.experiments.chapter2 import (
    SCALES,
    TRIALS_PER_EPOCH,
    Experiment,
    experiment_configs,
)
from sarsalab.experiments.store import MissingRuns, ResultStore, config_key
from sarsalab.io import save_figure, write_csv, write_json
from sarsalab.report.plots import Curve, learning_curves, track_trajectory
from sarsalab.report.tables import Table, num, pm
from sarsalab.solvers import optimal_expected_steps

__all__ = [
    "TABLE_EPOCHS",
    "CurveData",
    "DrawnPath",
    "MissingRuns",
    "collect",
    "drawn_path",
    "floor",
    "format_table",
    "html_tables",
    "statement",
    "summary",
    "trajectory_figure",
    "write_report",
]

TABLE_EPOCHS = (1, 10, 50, 100, 250, 500)


@cache
def floor(track: str) -> float:
    """Optimal expected trial length from the start line (value iteration)."""
    return optimal_expected_steps(track)


@dataclass
class CurveData:
    label: str
    track: str
    rule: str
    lam: float
    steps: np.ndarray  # (runs, trials)
    greedy_mean: np.ndarray  # (runs,) median greedy trial length per run
    greedy_capped: np.ndarray  # (runs,)
    paths: list[np.ndarray]
    diverged: int
    truncated: int  # trials stopped at max_steps, over all runs
    #: per run, the accelerations applied along ``paths`` (None: not in the store)
    moves: list[np.ndarray | None] = field(default_factory=list)

    @property
    def epochs(self) -> np.ndarray:
        """(runs, epochs) mean steps per trial in each epoch of 20 trials."""
        r, n = self.steps.shape
        return self.steps[:, : n - n % TRIALS_PER_EPOCH].reshape(r, -1, TRIALS_PER_EPOCH).mean(2)

    @property
    def reference(self) -> bool:
        return self.rule in ("one-step", "rtdp")


def collect(
    exp: Experiment, store: ResultStore, *, runs: int, epochs: int, base_seed: int = 0
) -> list[CurveData]:
    """Read every run of the experiment from the store (MissingRuns if any is absent)."""
    out = []
    missing = 0
    configs = experiment_configs(exp, runs=runs, epochs=epochs, base_seed=base_seed)
    for spec in exp.curves:
        rows = [store.get(config_key(c)) for c in configs[spec.label]]
        missing += sum(r is None for r in rows)
        if any(r is None for r in rows):  # count every curve's missing runs, then refuse
            continue
        ok = [r for r in rows if r.status == "ok"]
        n = epochs * TRIALS_PER_EPOCH
        steps = np.array([r.result["steps"] for r in ok]).reshape(len(ok), n)
        out.append(
            CurveData(
                spec.label,
                spec.track,
                spec.rule,
                spec.lam,
                steps.astype(np.float64),
                np.array([np.median(r.result["greedy_steps"]) for r in ok]),
                np.array([r.result["greedy_capped"] for r in ok]),
                [np.asarray(r.result["greedy_path"]) for r in ok],
                len(rows) - len(ok),
                sum(int(r.result["truncated"]) for r in ok),
                [r.result.get("greedy_moves") for r in ok],
            )
        )
    if missing:
        opts = {"runs": runs, "epochs": epochs, "seed": base_seed}
        raise scales.missing_runs(exp.id, SCALES, "epochs", opts, store=store.path,
                                  missing=missing, words=f"{runs} runs per curve, {epochs} "
                                  "epochs")  # fmt: skip
    return out


def summary(exp: Experiment, data: list[CurveData]) -> dict:
    """The numbers of the report, as a JSON-able dict."""
    curves = []
    for d in data:
        ep = d.epochs
        at = {
            str(e): {"mean": float(ep[:, e - 1].mean()), "sd": float(ep[:, e - 1].std())}
            for e in TABLE_EPOCHS
            if e <= ep.shape[1]
        }
        at[str(ep.shape[1])] = {
            "mean": float(ep[:, -1].mean()),
            "sd": float(ep[:, -1].std()),
        }
        curves.append(
            {
                "label": d.label,
                "track": d.track,
                "rule": d.rule,
                "lambda": d.lam,
                "runs": int(ep.shape[0]),
                "diverged": d.diverged,
                "first_trial_mean": float(d.steps[:, 0].mean()),
                "first_trial_sd": float(d.steps[:, 0].std()),
                "mean_over_all_epochs": float(ep.mean()),
                "epochs": at,
                "greedy_median_steps": float(np.median(d.greedy_mean)),
                "truncated_trials": int(d.truncated),
                "greedy_capped_trials": int(d.greedy_capped.sum()),
            }
        )
    ranking = {}
    for track in exp.tracks:
        cs = [c for c in curves if c["track"] == track]
        ranking[track] = [c["label"] for c in sorted(cs, key=lambda c: c["mean_over_all_epochs"])]
    return {
        "experiment": exp.id,
        "title": exp.title,
        "thesis": exp.thesis,
        "floor": {t: floor(t) for t in exp.tracks},
        "curves": curves,
        "ranking_by_mean_steps_over_all_epochs": ranking,
    }


def _breaks(path: np.ndarray) -> list[int]:
    """Indices where the car did not move by its velocity: a restart on the start line."""
    return [
        i
        for i in range(1, len(path))
        if not np.array_equal(path[i, :2], path[i - 1, :2] + path[i, 2:])
    ]


@dataclass
class DrawnPath:
    """A recorded trial as drawn: positions ``(x, y)`` with ``y`` from the bottom, one
    per state plus the end of every move that did not land on a state (a crash or the
    finish); ``breaks`` and ``crashes`` index ``points``."""

    points: np.ndarray  # (m, 2)
    breaks: list[int]  # the segment into points[i] is not drawn (a restart's jump)
    crashes: list[int]  # points[i] is where the car left the track
    finished: bool  # the last point is the finish cell the last move reached


def drawn_path(track: Track, path: np.ndarray, moves: np.ndarray | None = None) -> DrawnPath:
    """Turn the states ``(p_x, p_y, v_x, v_y)`` of a trial and the accelerations applied to
    them (``moves``, action numbers after the slip) into the path to draw.

    Each move is followed to where it ended (:meth:`Track.move_end`): the next state's
    position, the first off-track cell (a crash, marked; the car then restarts on the start
    line, not joined) or the first finish cell, so a finished trial is drawn up to the
    finish line.  Without ``moves`` (stores written before they were recorded) only the
    states are drawn, restarts not joined.
    """
    path = np.asarray(path).reshape(-1, 4)
    if moves is None or len(moves) != len(path):
        return DrawnPath(path[:, :2].copy(), _breaks(path), [], False)
    vmax = track.max_speed
    points: list[tuple[int, int]] = []
    breaks: list[int] = []
    crashes: list[int] = []
    finished = False
    for i, (px, py, vx, vy) in enumerate(np.asarray(path, dtype=np.int64).tolist()):
        if not points:
            points.append((px, py))
        elif points[-1] != (px, py):  # after a crash: the car stands on the start line
            breaks.append(len(points))
            points.append((px, py))
        ax, ay = (int(c) for c in ACTIONS[int(moves[i])])
        nvx = min(max(vx + ax, -vmax), vmax)
        nvy = min(max(vy + ay, -vmax), vmax)
        kind, x, y = track.move_end(px, py, nvx, nvy)
        if (x, y) != points[-1]:
            points.append((x, y))
        if kind == "restart":
            crashes.append(len(points) - 1)
        elif kind == "finish":
            finished = i == len(path) - 1
    return DrawnPath(np.array(points, dtype=np.int64).reshape(-1, 2), breaks, crashes, finished)


def trajectory_figure(track: Track, path: np.ndarray, title: str, moves: np.ndarray | None = None):
    """A car's states ``(p_x, p_y, v_x, v_y)`` drawn on its track (p_y counts from the
    bottom, the picture's rows from the top), each move to where it ended (see
    :func:`drawn_path`): up to the finish line, crashes marked, restarts not joined."""
    d = drawn_path(track, path, moves)
    xy = np.stack([d.points[:, 0], track.grid.shape[0] - 1 - d.points[:, 1]], axis=1)
    return track_trajectory(track.grid, xy, title=title, breaks=d.breaks, crashes=d.crashes)


def write_report(exp: Experiment, data: list[CurveData], out: Path) -> list[Path]:
    """Write PNG figures, CSV curves and the JSON summary into ``out``; return the paths."""
    out = Path(out)
    written = []
    summ = summary(exp, data)
    by_label = {d.label: d for d in data}
    for track in exp.tracks:
        panels = [[lab for lab in p if by_label[lab].track == track] for p in exp.panels]
        panels = [p for p in panels if p]
        curves = []
        for lab in dict.fromkeys(lab for p in panels for lab in p):
            d = by_label[lab]
            ep = d.epochs
            curves.append(
                Curve(lab, ep.mean(0), ep.std(0), style="reference" if d.reference else None)
            )
        n_runs = data[0].steps.shape[0]
        fig = learning_curves(
            curves,
            title=f"{exp.id}: {exp.title} ({track} track, {n_runs} runs, ±1 sd)",
            floor=floor(track),
            panels=panels,
            logx=True,
        )
        name = exp.id if len(exp.tracks) == 1 else f"{exp.id}_{track}"
        written.append(save_figure(fig, out / f"{name}.png"))
    if exp.trajectory is not None:
        tr = load_track(data[0].track)
        for d in data:
            if not d.reference:
                continue
            # the run whose greedy performance is the median one: a typical trajectory
            i = int(np.argsort(d.greedy_mean)[len(d.greedy_mean) // 2])
            fig = trajectory_figure(
                tr,
                d.paths[i],
                f"{exp.id}: greedy trajectory after training, {d.label} (median run)",
                moves=d.moves[i] if i < len(d.moves) else None,
            )
            written.append(save_figure(fig, out / f"{exp.id}_trajectory_{d.rule}.png"))
    rows = []
    for d in data:
        ep = d.epochs
        for e in range(ep.shape[1]):
            rows.append([d.label, d.track, d.rule, d.lam, e + 1, ep[:, e].mean(), ep[:, e].std()])
    written.append(
        write_csv(
            out / f"{exp.id}.csv",
            ["label", "track", "rule", "lambda", "epoch", "mean_steps", "sd_steps"],
            rows,
        )
    )
    written.append(write_json(out / f"{exp.id}.json", summ))
    return written


def format_table(summ: dict) -> str:
    """The summary as a text table (the thesis's statement first, then ours)."""
    lines = [f"{summ['experiment']}: {summ['title']}", "", "Thesis: " + summ["thesis"], ""]
    for t, f in summ["floor"].items():
        lines.append(f"optimal expected steps from the start line ({t} track): {f:.3f}")
    lines.append("")
    epochs = list(summ["curves"][0]["epochs"])
    head = (
        f"{'curve':<26}{'runs':>5}{'trial 1':>10}"
        + "".join(f"{'epoch ' + e:>15}" for e in epochs)
        + f"{'greedy':>9}"
    )
    lines.append(head)
    lines.append("-" * len(head))
    for c in summ["curves"]:
        cells = "".join(
            f"{c['epochs'][e]['mean']:>9.1f}±{c['epochs'][e]['sd']:<5.0f}" for e in epochs
        )
        lines.append(
            f"{c['label']:<26}{c['runs']:>5}{c['first_trial_mean']:>10.0f}{cells}"
            f"{c['greedy_median_steps']:>9.1f}"
            + (f"  ({c['diverged']} diverged)" if c["diverged"] else "")
            + (f"  ({c['truncated_trials']} trials capped)" if c["truncated_trials"] else "")
        )
    lines.append("")
    lines.append(
        "columns: mean ± sd over runs of the mean steps per trial in that epoch "
        "(20 trials); greedy = median over runs of the median length of 100 greedy "
        "trials after training (capped at 1000 steps; greedy ties broken uniformly at random)"
    )
    for t, r in summ["ranking_by_mean_steps_over_all_epochs"].items():
        lines.append(
            f"ranking on the {t} track (fewest mean steps over all epochs first): " + " < ".join(r)
        )
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# the HTML page's tables (sarsalab.report.html)


def html_tables(summ: dict) -> list[Table]:
    """Our numbers of a summary as the HTML page's tables: every curve's trial 1, the
    epochs of the text table and its greedy trial, with the floors and the ranking."""
    epochs = list(summ["curves"][0]["epochs"]) if summ["curves"] else []
    rows = []
    for c in summ["curves"]:
        rows.append([
            c["label"], c["track"], num(c["lambda"], "g"), str(c["runs"]),
            f"{c['first_trial_mean']:,.0f} ± {c['first_trial_sd']:,.0f}",
            *(pm(c["epochs"][e], ",.1f") for e in epochs),
            num(c["greedy_median_steps"], ".1f"), str(c["diverged"]),
            str(c["truncated_trials"]),
        ])  # fmt: skip
    floors = "; ".join(f"{t} track {v:.3f}" for t, v in summ["floor"].items())
    ranking = summ["ranking_by_mean_steps_over_all_epochs"]
    ranks = "; ".join(f"{t}: " + " < ".join(r) for t, r in ranking.items())
    return [Table(
        "Mean steps per trial, mean ± sd over the runs",
        ["curve", "track", "λ", "runs", "trial 1", *(f"epoch {e}" for e in epochs),
         "greedy", "diverged", "capped trials"],
        rows,
        f"An epoch is 20 trials; greedy = median over runs of the median length of 100 greedy "
        f"trials after training. Optimal expected steps from the start line: {floors}. "
        f"Ranking by mean steps over all epochs (fewest first): {ranks}.",
    )]  # fmt: skip


def statement(summ: dict) -> tuple[str, str]:
    """The ``(label, text)`` line the HTML page heads the numbers with: what the thesis says of
    the experiment."""
    return "Thesis", summ["thesis"]
