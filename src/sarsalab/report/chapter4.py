"""Reports for chapter 4: success tables, contour plots, training curves, evaluations of the
trained controllers on new rooms, and trajectory pictures, each beside the thesis.

A report regenerates the exact run configurations of the experiment (the same scale, seed
and crash options as ``sarsalab run``) and reads those runs from the store, so what it
shows is precisely that sweep, never a mixture of scales.  Evaluations (tables 4.6-4.9)
and trajectories (figs. 4.9-4.14) are computed here from the stored final weights; they
are deterministic (their own random streams, seeded by the training run's seed).

Reading of the tables: a robot is successful when its mean final payoff over the last
5,000 training trials (scaled with the run) exceeds 0.98; updates and trial length are
means over the successful robots only (NOTES.md).  With K robots per cell the count is
given as mean +- sd over the K seeds (seed i of every cell sees the same rooms).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sarsalab.experiments.chapter4 import (
    BLOCK,
    ETAS,
    LAMBDAS,
    SCALES,
    TRAINING_ROOM,
    EvalSpec,
    Experiment,
    Picture,
    RunSpec,
    experiment_configs,
    make_controller,
    scaled,
)
from sarsalab.experiments.store import DEFAULT_STORE, MissingRuns, ResultStore, config_key
from sarsalab.io import save_figure, write_csv, write_json
from sarsalab.report.plots import Curve, contour_grid, learning_curves, robot_trajectories

__all__ = [
    "CONTOUR_LEVELS",
    "MissingRuns",
    "RobotData",
    "RunData",
    "collect",
    "format_table",
    "run_command",
    "summary",
    "write_report",
]

#: the thesis's contours start at 0.95 (fig. 4.4: 'the lowest contour plotted')
CONTOUR_LEVELS = (0.95, 0.96, 0.97, 0.98, 0.99, 1.0001)
AFTER_LEVEL = 0.95  # fig. 4.4 counts robots above the lowest contour


@dataclass
class RunData:
    """The stored runs of one RunSpec, one per seed, in seed order."""

    spec: RunSpec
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
        n = max(int(r["trials_done"]) for r in self.results)
        return np.minimum(np.arange(1, -(-n // BLOCK) + 1) * BLOCK, n).astype(np.float64)


@dataclass
class RobotData:
    """Everything a report of one experiment shows: its runs, and what was computed from
    their weights (evaluation rows, trajectory pictures)."""

    exp: Experiment
    runs: dict[str, RunData]
    n_runs: int
    trials: int
    base_seed: int
    crash: str
    seeds: list[int]
    evaluations: list[dict] = field(default_factory=list)
    pictures: list[dict] = field(default_factory=list)

    @property
    def scale(self) -> str:
        for name, s in SCALES.items():
            if s == {"runs": self.n_runs, "trials": self.trials}:
                return name
        return "custom"


def run_command(
    eid: str,
    *,
    store: str | Path = DEFAULT_STORE,
    runs: int,
    trials: int,
    base_seed: int = 0,
    crash: str = "forward",
) -> str:
    """The ``sarsalab run`` command that stores exactly these runs."""
    parts = ["sarsalab", "run", eid]
    if str(store) != DEFAULT_STORE:
        parts += ["--store", str(store)]
    named = [n for n, s in SCALES.items() if s == {"runs": runs, "trials": trials}]
    if named:
        if named[0] != "paper":
            parts += ["--scale", named[0]]
    else:
        quick = SCALES["quick"]
        base = "quick" if trials == quick["trials"] else "paper"
        if base != "paper":
            parts += ["--scale", base]
        if trials != SCALES[base]["trials"]:
            parts += ["--trials", str(trials)]
        if runs != SCALES[base]["runs"]:
            parts += ["--runs", str(runs)]
    if base_seed:
        parts += ["--seed", str(base_seed)]
    if crash != "forward":
        parts += ["--crash", crash]
    return " ".join(parts)


def read_runs(
    eid: str, specs, configs: dict, store: ResultStore, *, runs: int, trials: int,
    base_seed: int, crash: str,
) -> dict[str, RunData]:  # fmt: skip
    """The stored runs of every spec whose label ``configs`` holds (chapters 4 and 5), or
    MissingRuns naming the command that makes the missing ones."""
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
        cmd = run_command(
            eid, store=store.path, runs=runs, trials=trials, base_seed=base_seed, crash=crash
        )
        raise MissingRuns(
            f"the store {store.path} lacks {missing} of the {total} run(s) of {eid} at "
            f"this scale ({runs} robot(s) per cell, {trials} trials for a 30,000-trial run, "
            f"crash test {crash}, base seed {base_seed}); run `{cmd}` first"
        )
    return out


def collect(
    exp: Experiment,
    store: ResultStore,
    *,
    runs: int,
    trials: int,
    base_seed: int = 0,
    crash: str = "forward",
) -> RobotData:
    """Read every run of the experiment from the store (MissingRuns if any is absent) and
    compute its evaluations and trajectories from the stored weights."""
    configs = experiment_configs(exp, runs=runs, trials=trials, base_seed=base_seed, crash=crash)
    out = read_runs(
        exp.id, exp.runs, configs, store, runs=runs, trials=trials, base_seed=base_seed,
        crash=crash,
    )  # fmt: skip
    seeds = [c["seed"] for c in configs[exp.runs[0].label]]
    data = RobotData(exp, out, runs, trials, base_seed, crash, seeds)
    if exp.evaluation is not None:
        data.evaluations = _evaluate(exp.evaluation, out[exp.evaluation.run])
    for pic in exp.pictures:
        data.pictures.append(_picture(pic, out[pic.run]))
    return data


# --------------------------------------------------------------------------------------------
# evaluations and trajectories from stored weights


def _eval_world(config: dict, kind: str, max_steps: int):
    """The world of an evaluation or picture: the training run's crash test and sensor in a
    room of ``kind`` (each kind with its own A.2 geometry)."""
    from sarsalab.envs.robot import RobotWorld

    w = {k: v for k, v in config["world"].items() if k not in TRAINING_ROOM}
    w.update(kind=kind, max_steps=int(max_steps))
    if kind == "training":
        w.update(TRAINING_ROOM)
    return RobotWorld(**w)


def _first(d: dict, *names: str):
    for n in names:
        if n in d:
            return d[n]
    raise KeyError(f"evaluation result has none of {names}: {sorted(d)}")


def _evaluate(ev: EvalSpec, rd: RunData) -> list[dict]:
    """One row per (max steps, T, target speed): per-seed results of evaluate_robot."""
    from sarsalab.learners.connectionist import evaluate_robot

    rows = []
    speeds = ev.target_speeds or (None,)
    for max_steps in ev.max_steps:
        for temp in ev.temperatures:
            for speed in speeds:
                per_seed = []
                for cfg, res in zip(rd.configs, rd.results, strict=True):
                    world = _eval_world(cfg, ev.world, max_steps)
                    _, params = make_controller(cfg)
                    d = evaluate_robot(
                        world,
                        np.asarray(res["weights"]),
                        params,
                        n_rooms=ev.n_rooms,
                        max_steps=max_steps,
                        temperature=temp,
                        seed=cfg["seed"],
                        target_speed=speed,
                    )
                    per_seed.append(
                        {
                            "payoff": float(_first(d, "payoff", "mean_payoff")),
                            "goal": int(_first(d, "goal", "caught")),
                            "crash": int(d["crash"]),
                            "timeout": int(_first(d, "timeout", "timed_out")),
                            "mean_steps": float(_first(d, "mean_steps", "steps")),
                            "goal_steps": _goal_steps(d),
                        }
                    )
                rows.append(
                    {"max_steps": max_steps, "T": temp, "target_speed": speed, "seeds": per_seed}
                )
    return rows


def _goal_steps(d: dict) -> float | None:
    """Mean length of the trials that reached the goal (the thesis's '25 steps against
    40', section 4.4.3), if the evaluation returned its per-room arrays."""
    from sarsalab.envs.robot import GOAL

    if "lengths" not in d or "outcomes" not in d:
        return None
    hit = np.asarray(d["outcomes"]) == GOAL
    return float(np.asarray(d["lengths"])[hit].mean()) if hit.any() else None


def _initial_weights(cfg: dict) -> np.ndarray:
    """The run's weights before its first trial: what train_robot draws from the INIT
    stream of the run's seed."""
    from sarsalab import _rng
    from sarsalab.approx.mlp import init_weights
    from sarsalab.envs.robot import INIT

    world, params = make_controller(cfg)
    lay = params.layout(world.n_actions)
    return init_weights(lay, _rng.make_stream(cfg["seed"], INIT), params.init_scale)


def _one_start(world, pose) -> tuple:
    """The room arrays of a fixed room with ``pose`` as its only start pose."""
    from sarsalab.envs.robot import M_NSTARTS, M_STARTS

    meta, segs, circs, bounds = world.new_room()
    meta[M_NSTARTS] = 1
    meta[M_STARTS : M_STARTS + 3] = pose
    return meta, segs, circs, bounds


def _picture(pic: Picture, rd: RunData) -> dict:
    """The trajectories of one picture from seed 0's controller: one room (the first room
    of the evaluation stream of seed + room_index, so equal indices give the same room to
    different controllers), or one per built-in room for world "file" (from each of the
    file's start poses once; ``starts`` drawn ones if it lists none)."""
    from sarsalab.learners.connectionist import trajectories

    cfg, res = rd.configs[0], rd.results[0]
    weights = _initial_weights(cfg) if pic.before else np.asarray(res["weights"])
    _, params = make_controller(cfg)
    if pic.world == "file":
        out = []
        for name in pic.rooms:
            world = _eval_world({**cfg, "world": {**cfg["world"], "room_file": name}},
                                "file", pic.max_steps)  # fmt: skip
            starts = world.room.starts
            if len(starts) == 0:
                tr = trajectories(world, weights, params, starts=pic.starts,
                                  max_steps=pic.max_steps)  # fmt: skip
            else:  # every start pose of the file once, in order
                tr = None
                for pose in starts:
                    one = trajectories(world, weights, params, room=_one_start(world, pose),
                                       max_steps=pic.max_steps)  # fmt: skip
                    if tr is None:
                        tr = one
                    else:
                        tr["paths"] += one["paths"]
                        tr["outcomes"] += one["outcomes"]
            out.append(_picture_record(name, tr, world.room.polygons))
        return {"picture": pic, "rooms": out}
    world = _eval_world(cfg, pic.world, pic.max_steps)
    best = None
    for i in range(pic.room_index, pic.room_index + (50 if pic.min_steps else 1)):
        tr = trajectories(
            world,
            weights,
            params,
            seed=(cfg["seed"] + i) % 2**63,
            starts=pic.starts,
            max_steps=pic.max_steps,
            target_speed=pic.target_speed,
        )
        if best is None or len(tr["paths"][0]) > len(best["paths"][0]):
            best = tr
        if len(tr["paths"][0]) - 1 >= pic.min_steps:
            best = tr
            break
    return {"picture": pic, "rooms": [_picture_record("", best)]}


def room_polygons(meta: np.ndarray, segs: np.ndarray) -> list[np.ndarray]:
    """The obstacle polygons of room arrays: group g of ``meta`` ends one past its last
    edge; a polygon's vertices are its edges' first points."""
    from sarsalab.envs.robot import M_GROUPS, M_NGROUPS

    polys, start = [], 0
    for g in range(int(meta[M_NGROUPS])):
        end = int(meta[M_GROUPS + 4 * g + 3])
        if end > start:
            polys.append(np.asarray(segs[start:end, :2], dtype=np.float64).copy())
        start = end
    return polys


def _picture_record(room: str, tr: dict, polygons=None) -> dict:
    """A trajectories() answer as plain arrays for plotting; for the catcher the paths are
    (target, catcher) of the first start and the goals every goal the target headed for."""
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


# --------------------------------------------------------------------------------------------
# summaries


def _mean_sd(x) -> dict:
    a = np.asarray(x, dtype=np.float64)
    a = a[np.isfinite(a)]
    if not a.size:
        return {"mean": None, "sd": None}
    return {"mean": float(a.mean()), "sd": float(a.std())}


def _nan_none(v: float) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)


def payoff_after_updates(result: dict, threshold: float, window: int) -> tuple[float, bool]:
    """Mean payoff over the ``window`` trials (in whole blocks) ending with the first block
    whose cumulative updates reach ``threshold``; a run that never got there (it finished
    in fewer updates) gives its final-window mean.  Returns (payoff, reached)."""
    upd = np.asarray(result["block_updates"])
    pay = np.asarray(result["block_payoff"], dtype=np.float64)
    if not len(pay):
        return float("nan"), False
    wb = max(1, -(-int(window) // BLOCK))
    hit = np.nonzero(upd >= threshold)[0]
    if not len(hit):
        mp = result.get("mean_payoff")
        return (float("nan") if mp is None else float(mp)), False
    b = int(hit[0])
    return float(pay[max(0, b - wb + 1) : b + 1].mean()), True


def _grid_summary(exp: Experiment, data: RobotData) -> dict:
    thesis = {row[0]: row[1:] for row in exp.thesis_table}
    thesis_after = dict(exp.thesis_after)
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
                "mean_payoff": _nan_none(float(np.nanmean(mp))) if np.isfinite(mp).any() else None,
                "payoff_per_seed": [_nan_none(v) for v in mp],
                "successful_per_seed": [bool(s) for s in rd.successful],
                "updates_per_seed": [int(r["updates"]) for r in rd.results],
                "mean_steps_per_seed": [_nan_none(v) for v in rd.scalar("mean_steps")],
                "diverged": sum(s != "ok" for s in rd.statuses),
            }
            if exp.after_updates:
                thr = scaled(exp.after_updates, data.trials)
                after = [
                    payoff_after_updates(r, thr, c["window"])
                    for r, c in zip(rd.results, rd.configs, strict=True)
                ]
                cell["payoff_after_updates_per_seed"] = [_nan_none(p) for p, _ in after]
                cell["updates_reached_per_seed"] = [bool(h) for _, h in after]
                cell["payoff_after_updates"] = _nan_none(float(np.nanmean([p for p, _ in after])))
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
            "successful": _mean_sd(counts),
            "updates_millions": _nan_none(float(np.mean(upd)) / 1e6) if upd else None,
            "trial_length": _nan_none(float(np.mean(steps))) if steps else None,
            "diverged": sum(c["diverged"] for c in cells),
            "thesis": dict(zip(("successful", "updates_millions", "trial_length"),
                               thesis[g], strict=True)) if g in thesis else None,
        }  # fmt: skip
        if exp.after_updates:
            above = [
                sum((c["payoff_after_updates_per_seed"][i] or 0.0) > AFTER_LEVEL for c in cells)
                for i in range(k)
            ]
            row["above_095_after_updates_per_seed"] = above
            row["above_095_after_updates"] = _mean_sd(above)
            row["thesis_above_095_after_updates"] = thesis_after.get(g)
        groups.append(row)
    out = {"groups": groups, "marked": {"eta": exp.marked[0], "lambda": exp.marked[1]}}
    if exp.after_updates:
        out["after_updates"] = scaled(exp.after_updates, data.trials)
    return out


def _curves_summary(exp: Experiment, data: RobotData) -> dict:
    rows = []
    for spec in exp.runs:
        rd = data.runs[spec.label]
        rows.append(
            {
                "label": spec.label,
                "rule": spec.rule,
                "eta": spec.eta,
                "lambda": spec.lam,
                "gamma": spec.gamma,
                "mean_payoff": _mean_sd(rd.scalar("mean_payoff")),
                "mean_steps": _mean_sd(rd.scalar("mean_steps")),
                "updates_millions": _mean_sd(rd.scalar("updates") / 1e6),
                "successful": int(rd.successful.sum()),
                "runs": len(rd.results),
                "diverged": sum(s != "ok" for s in rd.statuses),
            }
        )
    return {"runs": rows}


def _eval_summary(exp: Experiment, data: RobotData) -> dict:
    ev = exp.evaluation
    catcher = ev.target_speeds is not None
    thesis = {}
    for row in exp.thesis_table:
        if catcher:
            thesis[(None, None, row[0])] = row[1:]
        else:
            thesis[(row[0], row[1], None)] = row[2:]
    rows = []
    for r in data.evaluations:
        key = (None, None, r["target_speed"]) if catcher else (r["max_steps"], r["T"], None)
        th = thesis.get(key)
        rows.append(
            {
                "max_steps": r["max_steps"],
                "T": r["T"],
                "target_speed": r["target_speed"],
                **{n: _mean_sd([s[n] for s in r["seeds"]])
                   for n in ("payoff", "goal", "crash", "timeout", "mean_steps",
                             "goal_steps")},
                "per_seed": r["seeds"],
                "thesis": dict(zip(("payoff", "goal", "crash", "timeout"), th, strict=True))
                if th else None,
            }
        )  # fmt: skip
    return {
        "world": ev.world,
        "controller": ev.run,
        "n_rooms": ev.n_rooms,
        "catcher": catcher,
        "rows": rows,
    }


def _pictures_summary(exp: Experiment, data: RobotData) -> dict:
    out = []
    for p in data.pictures:
        pic = p["picture"]
        for room in p["rooms"]:
            out.append(
                {
                    "picture": pic.name,
                    "title": pic.title,
                    "room": room["room"],
                    "controller": pic.run,
                    "before_training": pic.before,
                    "paths": len(room["paths"]),
                    "path_steps": [max(0, len(a) - 1) for a in room["paths"]],
                    "outcomes": [str(o) for o in room["outcomes"]],
                }
            )
    return {"pictures": out}


def summary(exp: Experiment, data: RobotData) -> dict:
    """The numbers of the report, as a JSON-able dict."""
    cfg = data.runs[exp.runs[0].label].configs[0]
    head = {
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
            "window": cfg["window"],
            "t_trials": cfg["params"]["t_trials"],
        },
        "n_trials": {spec.label: data.runs[spec.label].configs[0]["n_trials"]
                     for spec in exp.runs},
    }  # fmt: skip
    body = {
        "grid": _grid_summary,
        "curves": _curves_summary,
        "evaluation": _eval_summary,
        "pictures": _pictures_summary,
    }[exp.kind](exp, data)
    return {**head, **body}


# --------------------------------------------------------------------------------------------
# figures and files


def _scale_note(data: RobotData) -> str:
    return (
        f"{data.scale} scale, {data.n_runs} robot(s) per cell, crash test {data.crash}, "
        f"base seed {data.base_seed}"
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


def _training_curves(data, specs, title, *, by_updates, panels=None):
    """One panel per spec (payoff and steps/200), or for ``panels`` (groups of run labels)
    one payoff panel and one steps panel per group."""
    curves, groups = [], []
    for spec in specs:
        name = spec.group if panels is None else spec.label
        pair = _curve_pair(data.runs[spec.label], name, by_updates=by_updates,
                           dotted=panels is None)  # fmt: skip
        curves += pair
        if panels is None:
            groups.append([c.label for c in pair])
    if panels is not None:
        groups = [[f"{lab} {what}" for lab in p] for what in ("payoff", "steps/200")
                  for p in panels]  # fmt: skip
    fig = learning_curves(
        curves,
        title=title,
        panels=groups,
        logy=False,
        xlabel="updates (millions)" if by_updates else "trials",
        ylabel="payoff; steps/200",
    )
    for ax in fig.axes:
        ax.set_ylim(0.0, 1.05)
    return fig


def _contours(exp, data, summ, key: str, title: str, out: Path, name: str) -> list[Path]:
    written = []
    for g in summ["groups"]:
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
            title=f"{exp.id} {g['group']}: {title}\n({_scale_note(data)})",
            levels=list(CONTOUR_LEVELS),
            label="mean payoff (blank below 0.95)",
        )
        fig.axes[0].plot(*exp.marked, marker="+", markersize=16, color="red", mew=2)
        written.append(save_figure(fig, out / f"{name}_{g['group']}.png"))
    return written


def trajectory_figure(tr: dict, *, title: str):
    """The picture of one :func:`~sarsalab.learners.connectionist.trajectories` answer:
    the room, its goal(s) and every path (for the catcher: target ``+`` and catcher ``x``
    of the first start), as figs. 4.9-4.14 draw them.  Used by ``sarsalab show`` and the
    demo."""
    room = _picture_record("", tr)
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
    )


def _picture_files(exp, data, out: Path) -> list[Path]:
    written = []
    for p in data.pictures:
        pic = p["picture"]
        for room in p["rooms"]:
            catcher = pic.target_speed is not None
            title = f"{exp.id}: {pic.title}" + (f" ({room['room']})" if room["room"] else "")
            fig = robot_trajectories(
                room["size"],
                room["paths"],
                title=f"{title}\n({_scale_note(data)})",
                polygons=room["polygons"],
                circles=room["circles"],
                goals=room["goals"],
                labels=room["labels"],
                markers=["+", "x"] if catcher and len(room["paths"]) == 2 else None,
            )
            suffix = pic.name + (f"_{room['room']}" if room["room"] else "")
            written.append(save_figure(fig, out / f"{exp.id}_{suffix}.png"))
            rows = [[i, j, *pose] for i, a in enumerate(room["paths"]) for j, pose in enumerate(a)]
            width = max((np.asarray(a).shape[1] for a in room["paths"]), default=3)
            written.append(
                write_csv(
                    out / f"{exp.id}_{suffix}.csv",
                    ["path", "step", "x", "y", "heading"][: 2 + width],
                    rows,
                )
            )
    return written


def _curves_csv(data: RobotData, specs, path: Path) -> Path:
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


def write_report(exp: Experiment, data: RobotData, out: Path) -> list[Path]:
    """Write PNG figures, CSV data and the JSON summary into ``out``; return the paths."""
    out = Path(out)
    summ = summary(exp, data)
    written: list[Path] = []
    note = _scale_note(data)
    if exp.kind == "grid":
        marked = [s for s in exp.runs if (s.eta, s.lam) == exp.marked]
        if exp.contours:
            written += _contours(exp, data, summ, "mean_payoff", "final payoff", out, exp.id)
        if exp.after_updates:
            n = summ["after_updates"]
            written += _contours(
                exp, data, summ, "payoff_after_updates", f"payoff after {n:,} updates", out,
                f"{exp.id}_after_updates",
            )  # fmt: skip
        if exp.contours or exp.curves_by_updates:
            for by_updates in (False, True) if exp.curves_by_updates else (False,):
                fig = _training_curves(
                    data, marked,
                    f"{exp.id}: eta {exp.marked[0]}, lambda {exp.marked[1]}\n({note})",
                    by_updates=by_updates,
                )  # fmt: skip
                suffix = "_curves_by_updates" if by_updates else "_curves"
                written.append(save_figure(fig, out / f"{exp.id}{suffix}.png"))
            written.append(_curves_csv(data, marked, out / f"{exp.id}_curves.csv"))
        rows = []
        for g in summ["groups"]:
            for c in g["cells"]:
                for i in range(data.n_runs):
                    rows.append(
                        [g["group"], c["eta"], c["lambda"], i, data.seeds[i],
                         c["payoff_per_seed"][i], c["successful_per_seed"][i],
                         c["updates_per_seed"][i], c["mean_steps_per_seed"][i]]
                        + ([c["payoff_after_updates_per_seed"][i]] if exp.after_updates else [])
                    )  # fmt: skip
        written.append(
            write_csv(
                out / f"{exp.id}.csv",
                ["group", "eta", "lambda", "run", "seed", "mean_payoff", "successful",
                 "updates", "mean_steps"]
                + (["payoff_after_updates"] if exp.after_updates else []),
                rows,
            )
        )  # fmt: skip
    elif exp.kind == "curves":
        fig = _training_curves(
            data, exp.runs, f"{exp.id}: {exp.title}\n({note})", by_updates=False,
            panels=exp.panels or None,
        )  # fmt: skip
        written.append(save_figure(fig, out / f"{exp.id}.png"))
        written.append(_curves_csv(data, exp.runs, out / f"{exp.id}.csv"))
    elif exp.kind == "evaluation":
        rows = [
            [r["max_steps"], r["T"], r["target_speed"], i, data.seeds[i], *s.values()]
            for r in data.evaluations
            for i, s in enumerate(r["seeds"])
        ]
        written.append(
            write_csv(
                out / f"{exp.id}.csv",
                ["max_steps", "T", "target_speed", "run", "seed", "payoff", "goal", "crash",
                 "timeout", "mean_steps", "goal_steps"],
                rows,
            )
        )  # fmt: skip
    else:
        written += _picture_files(exp, data, out)
    written.append(write_json(out / f"{exp.id}.json", summ))
    return written


# --------------------------------------------------------------------------------------------
# text


def _f(v, fmt: str, width: int) -> str:
    return f"{'-':>{width}}" if v is None else f"{v:>{width}{fmt}}"


def _count(ms: dict, k: int) -> str:
    if ms["mean"] is None:
        return "-"
    return f"{ms['mean']:.0f}" if k == 1 else f"{ms['mean']:.1f} ± {ms['sd']:.1f}"


def _format_grid(summ: dict) -> list[str]:
    k = summ["scale"]["robots_per_cell"]
    head = (
        f"{'':<12}{'successful (of 36)':>22}{'thesis':>8}{'updates (M)':>14}{'thesis':>8}"
        f"{'trial length':>14}{'thesis':>8}"
    )
    lines = [head, "-" * len(head)]
    for g in summ["groups"]:
        th = g["thesis"] or {}
        lines.append(
            f"{g['group']:<12}{_count(g['successful'], k):>22}"
            f"{_f(th.get('successful'), 'd', 8)}"
            f"{_f(g['updates_millions'], '.2f', 14)}{_f(th.get('updates_millions'), '.1f', 8)}"
            f"{_f(g['trial_length'], '.1f', 14)}{_f(th.get('trial_length'), '.1f', 8)}"
            + (f"  ({g['diverged']} diverged)" if g["diverged"] else "")
        )
    lines.append("")
    lines.append(
        "successful: mean payoff > 0.98 over the last "
        f"{summ['scale']['window']:,} training trials"
        + (" (mean ± sd over seeds of the count)" if k > 1 else "")
        + "; updates and trial length (mean steps per trial over that window) are means "
        "over the successful robots. Our updates are for our trial counts "
        f"({', '.join(f'{n:,}' for n in sorted(set(summ['n_trials'].values())))} trials)."
    )
    if "after_updates" in summ:
        lines.append("")
        lines.append(f"robots averaging over 0.95 after {summ['after_updates']:,} updates:")
        for g in summ["groups"]:
            th = g["thesis_above_095_after_updates"]
            lines.append(
                f"  {g['group']:<12}{_count(g['above_095_after_updates'], k):>10}"
                + (f"   (thesis {th})" if th is not None else "")
            )
    lines.append("")
    lines.append("mean payoff over the window, per cell (rows eta, columns lambda):")
    for g in summ["groups"]:
        lines.append(f"  {g['group']}")
        corner = "eta \\ lambda"
        lines.append("  " + f"{corner:>12}" + "".join(f"{lam:>7g}" for lam in LAMBDAS))
        cell = {(c["eta"], c["lambda"]): c["mean_payoff"] for c in g["cells"]}
        for eta in ETAS:
            vals = "".join(_f(cell.get((eta, lam)), ".3f", 7) for lam in LAMBDAS)
            lines.append("  " + f"{eta:>12g}" + vals)
    return lines


def _format_curves(summ: dict) -> list[str]:
    head = f"{'run':<28}{'mean payoff':>16}{'mean steps':>14}{'updates (M)':>13}{'successful':>12}"
    lines = [head, "-" * len(head)]
    for r in summ["runs"]:
        mp, ms, up = r["mean_payoff"], r["mean_steps"], r["updates_millions"]
        lines.append(
            f"{r['label']:<28}"
            + (f"{mp['mean']:>10.3f}±{mp['sd']:<5.3f}" if mp["mean"] is not None else f"{'-':>16}")
            + _f(ms["mean"], ".1f", 14)
            + _f(up["mean"], ".2f", 13)
            + f"{r['successful']:>8}/{r['runs']}"
        )
    lines.append("")
    lines.append(
        f"over the last {summ['scale']['window']:,} training trials; mean ± sd over seeds; "
        "curves: payoff and steps/200 per block of 100 trials"
    )
    return lines


def _format_eval(summ: dict) -> list[str]:
    catcher = summ["catcher"]
    first = "target speed" if catcher else "max steps      T"
    goal = "caught" if catcher else "goal"
    head = (
        f"{first:<18}{'payoff':>9}{'thesis':>8}{goal:>8}{'thesis':>8}{'crash':>8}{'thesis':>8}"
        f"{'timeout':>9}{'thesis':>8}{'steps':>8}{'to goal':>9}"
    )
    lines = [head, "-" * len(head)]
    for r in summ["rows"]:
        th = r["thesis"] or {}
        key = f"{r['target_speed']:<18g}" if catcher else f"{r['max_steps']:<9}{r['T']:>5g}    "
        lines.append(
            key
            + _f(r["payoff"]["mean"], ".3f", 9)
            + _f(th.get("payoff"), ".3f", 8)
            + _f(r["goal"]["mean"], ".0f", 8)
            + _f(th.get("goal"), "d", 8)
            + _f(r["crash"]["mean"], ".0f", 8)
            + _f(th.get("crash"), "d", 8)
            + _f(r["timeout"]["mean"], ".0f", 9)
            + _f(th.get("timeout"), "d", 8)
            + _f(r["mean_steps"]["mean"], ".1f", 8)
            + _f(r["goal_steps"]["mean"], ".1f", 9)
        )
    lines.append("")
    k = summ["scale"]["robots_per_cell"]
    lines.append(
        f"{summ['n_rooms']} new {summ['world']} rooms (evaluation streams, seeded by the "
        f"training run), controller '{summ['controller']}', crash test "
        f"{summ['scale']['crash']}; T = 0 is greedy (ties at random)"
        + (f"; means over {k} controllers" if k > 1 else "")
        + "; steps = mean steps per trial, to goal = over the trials that reached it"
    )
    return lines


def _format_pictures(summ: dict) -> list[str]:
    lines = []
    for p in summ["pictures"]:
        where = f" [{p['room']}]" if p["room"] else ""
        lines.append(
            f"{p['picture']}{where}: {p['title']}; controller '{p['controller']}'"
            + (" before training" if p["before_training"] else "")
            + f"; {p['paths']} path(s) of {', '.join(map(str, p['path_steps']))} steps"
            + (f" ({', '.join(p['outcomes'])})" if p["outcomes"] else "")
        )
    return lines


def format_table(summ: dict) -> str:
    """The summary as text: the thesis's statement, the scale, then ours beside theirs."""
    sc = summ["scale"]
    lines = [
        f"{summ['experiment']}: {summ['title']}",
        "",
        "Thesis: " + summ["thesis"],
        "",
        f"scale {sc['name']}: {sc['robots_per_cell']} robot(s) per cell, trials "
        + ", ".join(f"{n:,}" for n in sorted(set(summ["n_trials"].values())))
        + f" (thesis 30,000 / 50,000), T over {sc['t_trials']:,} trials, success window "
        f"{sc['window']:,}; crash test {sc['crash']}; base seed {sc['base_seed']} (run seeds "
        + ", ".join(str(x) for x in sc["seeds"])
        + ")",
        "",
    ]
    lines += {
        "grid": _format_grid,
        "curves": _format_curves,
        "evaluation": _format_eval,
        "pictures": _format_pictures,
    }[summ["kind"]](summ)
    return "\n".join(lines)
