"""What the robot reports of chapters 4 and 5 share: reading a sweep's stored runs, the
success grid over the 36 (eta, lambda) cells, training curves, contour plots, the text of a
success table, and the picture of a controller's trajectories.

A report regenerates the exact run configurations of its experiment (the same scale, seed
and crash options as ``sarsalab run``) and reads those runs from the store
(:func:`read_runs`), so what it shows is precisely that sweep, never a mixture of scales;
a missing run raises :class:`MissingRuns` naming the ``sarsalab run`` command that stores
exactly the missing ones (:func:`run_command`).

The functions here read an experiment through :class:`RobotExperiment` and its training
runs through :class:`RobotRun`: the fields both chapters' specifications have, nothing
else.  Each chapter adds what is its own (chapter 4: evaluations, pictures, payoff after a
number of updates; chapter 5: the policy analysis and the remedies' verdicts).

Reading of the tables (section 4.4; chapter 5 keeps it): a robot is successful when its
mean final payoff over the last 5,000 training trials (scaled with the run) exceeds 0.98;
updates and trial length are means over the successful robots only (NOTES.md).  With K
robots per cell the count is given as mean +- sd over the K seeds (seed i of every cell
sees the same rooms).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from sarsalab.experiments import scales
from sarsalab.experiments.chapter4 import ETAS, LAMBDAS, SCALES
from sarsalab.experiments.readings import READINGS
from sarsalab.experiments.store import DEFAULT_STORE, MissingRuns, ResultStore, config_key
from sarsalab.io import save_figure, write_csv
from sarsalab.report.intervals import interval
from sarsalab.report.plots import Curve, contour_grid, learning_curves, robot_trajectories
from sarsalab.report.tables import Table, num, pm

__all__ = [
    "DEFAULT_STORE",
    "MissingRuns",
    "RobotData",
    "RobotExperiment",
    "RobotRun",
    "RunData",
    "contour_files",
    "curves_csv",
    "format_cells",
    "format_count",
    "format_head",
    "format_interval",
    "format_success",
    "format_value",
    "grid_csv",
    "grid_groups",
    "grid_tables",
    "mean_sd",
    "nan_none",
    "other_readings",
    "picture_outcomes",
    "picture_record",
    "read_runs",
    "run_command",
    "scale_note",
    "summary_head",
    "training_curves",
    "trajectory_figure",
]


class RobotRun(Protocol):
    """A training run as the shared report reads it: ``label`` keys its configurations
    (one per seed), ``group`` is the table row / contour plot it belongs to, ``eta`` and
    ``lam`` its (eta, lambda) cell."""

    @property
    def label(self) -> str: ...

    @property
    def group(self) -> str: ...

    @property
    def eta(self) -> float: ...

    @property
    def lam(self) -> float: ...


class RobotExperiment(Protocol):
    """A thesis table or figure as the shared report reads it: its id, title, kind
    (``grid``, ``curves``, ...), what the thesis says, its training runs and their groups,
    and the thesis's numbers (``thesis_table``: for a grid, rows ``(group, successful,
    updates (millions), trial length)``)."""

    @property
    def id(self) -> str: ...

    @property
    def title(self) -> str: ...

    @property
    def kind(self) -> str: ...

    @property
    def thesis(self) -> str: ...

    @property
    def runs(self) -> Sequence[RobotRun]: ...

    @property
    def groups(self) -> Sequence[str]: ...

    @property
    def thesis_table(self) -> Sequence[tuple]: ...

    def group_runs(self, group: str) -> Sequence[RobotRun]: ...


@dataclass
class RunData:
    """The stored runs of one training run spec, one per seed, in seed order."""

    spec: RobotRun
    configs: list[dict]
    results: list[dict]
    statuses: list[str]

    def scalar(self, name: str) -> np.ndarray:
        """(seeds,) float values of a stored scalar (None, e.g. a diverged run, is NaN)."""
        return np.array([np.nan if r.get(name) is None else float(r[name]) for r in self.results])

    @property
    def successful(self) -> np.ndarray:
        return np.array([bool(r.get("successful", False)) for r in self.results])

    def blocks(self, name: str) -> np.ndarray:
        """(seeds, blocks) of a per-block array, NaN-padded where a run stopped early."""
        arrs = [np.asarray(r[name], dtype=np.float64) for r in self.results]
        nb = max(len(a) for a in arrs)
        out = np.full((len(arrs), nb), np.nan)
        for i, a in enumerate(arrs):
            out[i, : len(a)] = a
        return out

    @property
    def block_trials(self) -> np.ndarray:
        """Trials done at the end of each block (the longest run's)."""
        block = int(self.configs[0]["block"])
        n = max(int(r["trials_done"]) for r in self.results)
        return np.minimum(np.arange(1, -(-n // block) + 1) * block, n).astype(np.float64)


@dataclass
class RobotData:
    """The stored runs of one experiment (run label -> RunData) and the scale they were
    read at."""

    runs: dict[str, RunData]
    n_runs: int
    trials: int
    base_seed: int
    crash: str
    seeds: list[int]
    #: the other readings (besides the crash test) where they are not the default
    #: (:data:`sarsalab.experiments.readings.READINGS`)
    readings: dict = field(default_factory=dict)

    @property
    def scale(self) -> str:
        for name, s in SCALES.items():
            if s == {"runs": self.n_runs, "trials": self.trials}:
                return name
        return "custom"


# --------------------------------------------------------------------------------------------
# reading the store


def run_command(
    eid: str,
    *,
    store: str | Path = DEFAULT_STORE,
    runs: int,
    trials: int,
    base_seed: int = 0,
    **readings,
) -> str:
    """The ``sarsalab run`` command that stores exactly these runs (``readings``: keywords
    of :data:`sarsalab.experiments.readings.READINGS`;
    :func:`sarsalab.experiments.scales.run_command`)."""
    opts = {"runs": runs, "trials": trials, **READINGS, **readings, "seed": base_seed}
    return scales.run_command(eid, SCALES, "trials", opts, store=store, readings=READINGS)


def other_readings(**readings) -> dict:
    """The readings besides the crash test that are not today's defaults
    (:data:`sarsalab.experiments.readings.READINGS`): what a report names, and the options
    its commands need."""
    return {k: v for k, v in readings.items() if k != "crash" and v != READINGS[k]}


#: how a reading is named in a report's words
_READING_WORDS = {"crash_radius": "radius", "angle_coding": "angle coding",
                  "turn_order": "order", "range_r": "range r", "centres": "centres",
                  "gradient": "gradient"}  # fmt: skip


def readings_text(crash: str, readings: dict) -> str:
    """``crash test C`` with the radius and the other readings when not the default."""
    text = f"crash test {crash}"
    if "crash_radius" in readings:
        text += f" (radius {readings['crash_radius']:g})"
    for k, words in _READING_WORDS.items():
        if k != "crash_radius" and k in readings:
            v = readings[k]
            text += f", {words} {v:g}" if isinstance(v, float) else f", {words} {v}"
    return text


def read_runs(
    eid: str, specs: Sequence[RobotRun], configs: dict[str, list[dict]], store: ResultStore,
    *, runs: int, trials: int, base_seed: int, crash: str, readings: dict | None = None,
) -> dict[str, RunData]:  # fmt: skip
    """The stored runs of every spec whose label ``configs`` holds, or MissingRuns naming
    the command that makes the missing ones."""
    out: dict[str, RunData] = {}
    missing = total = 0
    for spec in specs:
        if spec.label not in configs:
            continue
        cs = configs[spec.label]
        rows = [store.get(config_key(c)) for c in cs]
        total += len(rows)
        missing += sum(r is None for r in rows)
        if any(r is None for r in rows):
            continue
        out[spec.label] = RunData(
            spec, cs, [dict(r.result) for r in rows], [r.status for r in rows]
        )
    if missing:
        extra = readings or {}
        opts = {"runs": runs, "trials": trials, **READINGS, **extra, "crash": crash,
                "seed": base_seed}  # fmt: skip
        words = (f"{runs} robot(s) per cell, {trials} trials for a 30,000-trial run, "
                 f"{readings_text(crash, extra)}")  # fmt: skip
        raise scales.missing_runs(eid, SCALES, "trials", opts, store=store.path,
                                  missing=missing, total=total, words=words,
                                  readings=READINGS)  # fmt: skip
    return out


# --------------------------------------------------------------------------------------------
# summaries


def mean_sd(x) -> dict:
    """``{"mean", "sd"}`` of the finite values of ``x`` (both None if there is none)."""
    a = np.asarray(x, dtype=np.float64)
    a = a[np.isfinite(a)]
    if not a.size:
        return {"mean": None, "sd": None}
    return {"mean": float(a.mean()), "sd": float(a.std())}


def nan_none(v: float | None) -> float | None:
    """``v`` as a float, None if it is None or not finite (JSON has no NaN)."""
    return None if v is None or not math.isfinite(v) else float(v)


def summary_head(exp: RobotExperiment, data: RobotData) -> dict:
    """What every robot summary starts with: the experiment, the thesis's statement, the
    scale (robots per cell, trials, seeds, crash test, success window, schedule length) and
    each run's trial count."""
    cfg = data.runs[exp.runs[0].label].configs[0]
    return {
        "experiment": exp.id,
        "title": exp.title,
        "kind": exp.kind,
        "thesis": exp.thesis,
        "scale": {
            "name": data.scale,
            "robots_per_cell": data.n_runs,
            "trials_per_30000": data.trials,
            "base_seed": data.base_seed,
            "seeds": data.seeds,
            "crash": data.crash,
            **data.readings,
            "window": cfg["window"],
            "t_trials": cfg["params"]["t_trials"],
        },
        "n_trials": {spec.label: data.runs[spec.label].configs[0]["n_trials"]
                     for spec in exp.runs},
    }  # fmt: skip


def grid_groups(exp: RobotExperiment, data: RobotData) -> list[dict]:
    """One row per group of a grid experiment: its cells (payoff, success, updates and
    trial length per seed, in ``exp.group_runs`` order), the number of successful robots
    per seed (and their mean +- sd), updates and trial length over the successful robots,
    diverged runs, and the thesis's row (None if it gives none)."""
    thesis = {row[0]: row[1:] for row in exp.thesis_table}
    k = data.n_runs
    groups = []
    for g in exp.groups:
        cells = []
        for spec in exp.group_runs(g):
            rd = data.runs[spec.label]
            mp = rd.scalar("mean_payoff")
            cell = {
                "eta": spec.eta,
                "lambda": spec.lam,
                "mean_payoff": nan_none(float(np.nanmean(mp))) if np.isfinite(mp).any() else None,
                "payoff_per_seed": [nan_none(v) for v in mp],
                "successful_per_seed": [bool(s) for s in rd.successful],
                "updates_per_seed": [int(r["updates"]) for r in rd.results],
                "mean_steps_per_seed": [nan_none(v) for v in rd.scalar("mean_steps")],
                "diverged": sum(s != "ok" for s in rd.statuses),
            }
            cells.append(cell)
        counts = [sum(c["successful_per_seed"][i] for c in cells) for i in range(k)]
        upd = [c["updates_per_seed"][i] for c in cells for i in range(k)
               if c["successful_per_seed"][i]]  # fmt: skip
        steps = [c["mean_steps_per_seed"][i] for c in cells for i in range(k)
                 if c["successful_per_seed"][i]]  # fmt: skip
        row = {
            "group": g,
            "cells": cells,
            "successful_per_seed": counts,
            "successful": mean_sd(counts),
            "updates_millions": nan_none(float(np.mean(upd)) / 1e6) if upd else None,
            "trial_length": nan_none(float(np.mean(steps))) if steps else None,
            "diverged": sum(c["diverged"] for c in cells),
            "thesis": dict(zip(("successful", "updates_millions", "trial_length"),
                               thesis[g], strict=True)) if g in thesis else None,
        }  # fmt: skip
        if k > 1:  # 95 % intervals over the seeds (sarsalab.report.intervals)
            row["successful_interval"] = interval(
                counts,
                thesis[g][0] if g in thesis and thesis[g][0] is not None else None,
                bounds=(0, len(cells)),
            )
        groups.append(row)
    return groups


# --------------------------------------------------------------------------------------------
# figures and files


def scale_note(data: RobotData) -> str:
    """The scale in a few words, for figure titles."""
    return (
        f"{data.scale} scale, {data.n_runs} robot(s) per cell, "
        f"{readings_text(data.crash, data.readings)}, base seed {data.base_seed}"
    )


def _curve_pair(rd: RunData, name: str, *, by_updates: bool, dotted: bool) -> list[Curve]:
    """Payoff and steps/200 per block, mean and sd over seeds (``dotted``: the steps curve
    drawn dashed in grey, as the thesis's dotted line)."""
    pay = rd.blocks("block_payoff")
    steps = rd.blocks("block_steps") / 200.0
    if by_updates:
        x = np.nanmean(rd.blocks("block_updates"), axis=0) / 1e6
    else:
        x = rd.block_trials[: pay.shape[1]]
    return [
        Curve(f"{name} payoff", np.nanmean(pay, 0), np.nanstd(pay, 0), x=x),
        Curve(
            f"{name} steps/200",
            np.nanmean(steps, 0),
            np.nanstd(steps, 0),
            x=x,
            style="reference" if dotted else None,
        ),
    ]


def training_curves(
    data: RobotData,
    specs: Sequence[RobotRun],
    title: str,
    *,
    by_updates: bool,
    panels: Sequence[Sequence[str]] | None = None,
    ncols: int | None = None,
):
    """The training curves of ``specs`` as the thesis draws them: one panel per spec, titled
    by its group, with its payoff and (dashed) steps/200, or for ``panels`` (groups of run
    labels) one payoff panel and one steps panel per group; against trials or
    (``by_updates``) updates.  A spec may be given more than once (a reference drawn
    beside each run compared with it).

    Every legend stands to the right of its panel, outside the axes, so that no curve is
    hidden.  The panels fill a grid of ``ncols`` columns (default: one column for up to
    three panels, else two; with ``panels``, one column per group, payoff in the first
    row and steps in the second)."""
    curves, groups, titles, names = [], [], [], {}
    seen: set[str] = set()
    for spec in specs:
        name = spec.group if panels is None else spec.label
        pair = _curve_pair(data.runs[spec.label], name, by_updates=by_updates,
                           dotted=panels is None)  # fmt: skip
        if pair[0].label not in seen:
            seen.add(pair[0].label)
            curves += pair
        if panels is None:
            groups.append([c.label for c in pair])
            titles.append(spec.group)
            names.update({pair[0].label: "payoff", pair[1].label: "steps/200"})
    if panels is not None:
        group_of = {spec.label: spec.group for spec in specs}
        for what in ("payoff", "steps/200"):
            for p in panels:
                groups.append([f"{lab} {what}" for lab in p])
                owners = list(dict.fromkeys(group_of[lab] for lab in p))
                titles.append(f"{', '.join(owners)}: {what}")
                for lab in p:  # the legend names the run within its panel's group
                    short = lab.removeprefix(f"{group_of[lab]} ") if len(owners) == 1 else lab
                    names[f"{lab} {what}"] = short or lab
    if ncols is None:
        ncols = len(panels) if panels is not None else 1 if len(groups) <= 3 else 2
    fig = learning_curves(
        curves,
        title=title,
        panels=groups,
        panel_titles=titles,
        logy=False,
        xlabel="updates (millions)" if by_updates else "trials",
        ylabel="payoff; steps/200",
        legend="outside",
        ncols=ncols,
        names=names,
    )
    for ax in fig.axes:
        ax.set_ylim(0.0, 1.05)
    return fig


def curves_csv(data: RobotData, specs: Sequence[RobotRun], path: Path) -> Path:
    """The per-block curves of ``specs`` (one column per seed) as CSV."""
    rows = []
    for spec in specs:
        rd = data.runs[spec.label]
        x = rd.block_trials
        for name in ("block_payoff", "block_steps", "block_updates", "block_goal",
                     "block_crash", "block_timeout"):  # fmt: skip
            b = rd.blocks(name)
            for i in range(b.shape[1]):
                rows.append([spec.label, name[6:], int(x[i]), *b[:, i]])
    k = data.n_runs
    return write_csv(path, ["run", "quantity", "trials", *(f"seed_{i}" for i in range(k))], rows)


def contour_files(
    eid: str,
    groups: list[dict],
    data: RobotData,
    out: Path,
    *,
    levels: Sequence[float],
    marked: tuple[float, float],
    name: str | None = None,
    key: str = "mean_payoff",
    title: str = "final payoff",
) -> list[Path]:
    """One contour plot over (eta, lambda) per group of a grid summary (``groups``, as
    :func:`grid_groups` gives them) of the cell value ``key``, at ``levels`` (blank below
    the lowest), with a + at ``marked``; written as ``{name}_{group}.png`` (``name``
    defaults to ``eid``).  A group with no finite value gets no plot."""
    written = []
    for g in groups:
        z = np.full((len(ETAS), len(LAMBDAS)), np.nan)
        for c in g["cells"]:
            v = c[key]
            z[ETAS.index(c["eta"]), LAMBDAS.index(c["lambda"])] = np.nan if v is None else v
        if not np.isfinite(z).any():
            continue
        fig = contour_grid(
            z,
            ETAS,
            LAMBDAS,
            title=f"{eid} {g['group']}: {title}\n({scale_note(data)})",
            levels=list(levels),
            label=f"mean payoff (blank below {levels[0]:g})",
        )
        fig.axes[0].plot(*marked, marker="+", markersize=16, color="red", mew=2)
        group = g["group"].replace(" ", "_")
        written.append(save_figure(fig, out / f"{name or eid}_{group}.png"))
    return written


def grid_csv(path: Path, groups: list[dict], data: RobotData, extra: Sequence[str] = ()) -> Path:
    """Every robot of a grid summary, one row each (group, cell, seed, payoff, success,
    updates, trial length), plus a column per name in ``extra`` read from the cell's
    ``{name}_per_seed``."""
    rows = []
    for g in groups:
        for c in g["cells"]:
            for i in range(data.n_runs):
                rows.append(
                    [g["group"], c["eta"], c["lambda"], i, data.seeds[i],
                     c["payoff_per_seed"][i], c["successful_per_seed"][i],
                     c["updates_per_seed"][i], c["mean_steps_per_seed"][i]]
                    + [c[f"{n}_per_seed"][i] for n in extra]
                )  # fmt: skip
    return write_csv(
        path,
        ["group", "eta", "lambda", "run", "seed", "mean_payoff", "successful", "updates",
         "mean_steps", *extra],
        rows,
    )  # fmt: skip


def picture_record(room: str, tr: dict, polygons=None) -> dict:
    """A trajectories() answer as plain arrays for plotting; for the catcher the paths are
    (target, catcher) of the first start and the goals every goal the target headed for."""
    from sarsalab.envs.robot import room_polygons

    catcher = "targets" in tr
    paths = [tr["targets"][0], tr["paths"][0]] if catcher else tr["paths"]
    if polygons is None:
        polygons = tr["polygons"] if "polygons" in tr else room_polygons(*tr["room"][:2])
    goals = tr["target_goals"][0] if catcher and "target_goals" in tr else tr["goal"]
    return {
        "room": room,
        "size": float(tr["size"]),
        "polygons": [np.asarray(p) for p in polygons],
        "circles": np.asarray(tr["circles"]),
        "goals": np.asarray(goals, dtype=np.float64).reshape(-1, 2),
        "paths": [np.asarray(p) for p in paths],
        "outcomes": list(tr["outcomes"][:1] if catcher else tr["outcomes"]),
        "labels": ["target", "catcher"] if catcher else None,
    }


def picture_outcomes(room: dict) -> list[str]:
    """How the trials of a :func:`picture_record` ended, as its legend counts them (the
    catcher's one trial: a goal is a catch)."""
    catcher = room["labels"] is not None
    return [("caught" if catcher and str(o) == "goal" else str(o)) for o in room["outcomes"]]


def trajectory_figure(tr: dict, *, title: str):
    """The picture of one trajectories answer (chapter 4's
    :func:`~sarsalab.learners.connectionist.trajectories` or chapter 5's
    :func:`~sarsalab.learners.actor_critic.trajectories_ac`): the room, its goal(s) and
    every path (for the catcher: target ``+`` and catcher ``x`` of the first start), as
    figs. 4.9-4.14 draw them.  Used by ``sarsalab show`` and the demo."""
    room = picture_record("", tr)
    catcher = room["labels"] is not None
    return robot_trajectories(
        room["size"],
        room["paths"],
        title=title,
        polygons=room["polygons"],
        circles=room["circles"],
        goals=room["goals"],
        labels=room["labels"],
        markers=["+", "x"] if catcher else None,
        outcomes=picture_outcomes(room),
    )


# --------------------------------------------------------------------------------------------
# text


def format_value(v, fmt: str, width: int) -> str:
    """``v`` right-aligned in ``width`` with ``fmt``, or ``-`` for None."""
    return f"{'-':>{width}}" if v is None else f"{v:>{width}{fmt}}"


def format_count(ms: dict, k: int) -> str:
    """A count over ``k`` seeds: the count itself for one seed, else ``mean ± sd``."""
    if ms["mean"] is None:
        return "-"
    return f"{ms['mean']:.0f}" if k == 1 else f"{ms['mean']:.1f} ± {ms['sd']:.1f}"


def format_interval(iv: dict) -> str:
    """``  95 % [lo, hi] thesis in|OUT`` of an :func:`~sarsalab.report.intervals.interval`."""
    if iv["pi95"] is None:
        return ""
    lo, hi = iv["pi95"]
    mark = {True: "in", False: "OUT", None: ""}[iv["thesis_inside"]]
    return f"  95 % [{lo:.1f}, {hi:.1f}] {mark}".rstrip()


def format_head(summ: dict) -> list[str]:
    """The first lines of a robot report's text: the experiment, the thesis's statement
    and the scale."""
    sc = summ["scale"]
    return [
        f"{summ['experiment']}: {summ['title']}",
        "",
        "Thesis: " + summ["thesis"],
        "",
        f"scale {sc['name']}: {sc['robots_per_cell']} robot(s) per cell, trials "
        + ", ".join(f"{n:,}" for n in sorted(set(summ["n_trials"].values())))
        + f" (thesis 30,000 / 50,000), T over {sc['t_trials']:,} trials, success window "
        f"{sc['window']:,}; {readings_text(sc['crash'], sc)}; base seed {sc['base_seed']} "
        "(run seeds " + ", ".join(str(x) for x in sc["seeds"]) + ")",
        "",
    ]


def format_success(summ: dict) -> list[str]:
    """A grid summary's success table, ours beside the thesis's, and how to read it."""
    k = summ["scale"]["robots_per_cell"]
    f = format_value
    wide = max([12] + [len(g["group"]) + 1 for g in summ["groups"]])  # chapter 5's names
    head = (
        f"{'':<{wide}}{'successful (of 36)':>22}{'thesis':>8}{'updates (M)':>14}{'thesis':>8}"
        f"{'trial length':>14}{'thesis':>8}"
    )
    lines = [head, "-" * len(head)]
    for g in summ["groups"]:
        th = g["thesis"] or {}
        lines.append(
            f"{g['group']:<{wide}}{format_count(g['successful'], k):>22}"
            f"{f(th.get('successful'), 'd', 8)}"
            f"{f(g['updates_millions'], '.2f', 14)}{f(th.get('updates_millions'), '.1f', 8)}"
            f"{f(g['trial_length'], '.1f', 14)}{f(th.get('trial_length'), '.1f', 8)}"
            + (f"  ({g['diverged']} diverged)" if g["diverged"] else "")
            + (format_interval(g["successful_interval"]) if k > 1 else "")
        )
    lines.append("")
    lines.append(
        "successful: mean payoff > 0.98 over the last "
        f"{summ['scale']['window']:,} training trials"
        + (
            " (mean ± sd over seeds of the count; then the 95 % prediction interval for "
            "one robot per cell, as the thesis ran, and whether the thesis's count lies in "
            "it: sarsalab.report.intervals)"
            if k > 1
            else ""
        )
        + "; updates and trial length (mean steps per trial over that window) are means "
        "over the successful robots. Our updates are for our trial counts "
        f"({', '.join(f'{n:,}' for n in sorted(set(summ['n_trials'].values())))} trials)."
    )
    return lines


def format_cells(summ: dict) -> list[str]:
    """A grid summary's mean payoff per cell, one matrix (eta x lambda) per group."""
    lines = ["", "mean payoff over the window, per cell (rows eta, columns lambda):"]
    for g in summ["groups"]:
        lines.append(f"  {g['group']}")
        corner = "eta \\ lambda"
        lines.append("  " + f"{corner:>12}" + "".join(f"{lam:>7g}" for lam in LAMBDAS))
        cell = {(c["eta"], c["lambda"]): c["mean_payoff"] for c in g["cells"]}
        for eta in ETAS:
            vals = "".join(format_value(cell.get((eta, lam)), ".3f", 7) for lam in LAMBDAS)
            lines.append("  " + f"{eta:>12g}" + vals)
    return lines


# --------------------------------------------------------------------------------------------
# the HTML page's tables (sarsalab.report.html)


def grid_tables(summ: dict, *, best_payoff: bool = False) -> list[Table]:
    """A grid summary's tables on the HTML page: the successful robots per group (with
    chapter 5's best cell's payoff if ``best_payoff``) and the mean payoff per cell."""
    k = summ["scale"]["robots_per_cell"]
    rows = []
    for g in summ["groups"]:
        iv = g.get("successful_interval") or {}
        pi = iv.get("pi95")
        count = pm(g["successful"], ".1f") if k > 1 else num(g["successful"]["mean"], ".0f")
        rows.append([
            g["group"], count,
            f"[{pi[0]:.1f}, {pi[1]:.1f}]" if pi else "–",
            " ".join(str(c) for c in g["successful_per_seed"]),
            num(g["updates_millions"], ".2f"), num(g["trial_length"], ".1f"), str(g["diverged"]),
            *([num(g.get("best_payoff"), ".3f")] if best_payoff else []),
        ])  # fmt: skip
    out = [Table(
        f"Successful robots of 36 (η, λ) cells, {k} robot(s) per cell",
        ["group", "successful", "95 % interval, one run", "per seed", "updates (M)",
         "trial length", "diverged", *(["best cell payoff"] if best_payoff else [])],
        rows,
        f"Successful: mean payoff over 0.98 over the last {summ['scale']['window']:,} training "
        "trials; updates and trial length are means over the successful robots.",
    )]  # fmt: skip
    cells = {}
    for g in summ["groups"]:
        for c in g["cells"]:
            cells.setdefault(g["group"], {})[(c["eta"], c["lambda"])] = c["mean_payoff"]
    etas = sorted({e for v in cells.values() for e, _ in v})
    lams = sorted({lam for v in cells.values() for _, lam in v})
    if etas and lams:
        rows = [[g, num(eta, "g"), *(num(v.get((eta, lam)), ".3f") for lam in lams)]
                for g, v in cells.items() for eta in etas]  # fmt: skip
        out.append(
            Table(
                "Mean payoff over the success window, per (η, λ) cell (mean over seeds)",
                ["group", "η \\ λ", *(num(x, "g") for x in lams)],
                rows,
            )
        )
    return out
