"""Reports for chapter 4: success tables, contour plots, training curves, evaluations of the
trained controllers on new rooms, and trajectory pictures, each beside the thesis.

Built on :mod:`sarsalab.report.robot_runs` (reading the stored runs, the success grid,
curves, contours and the text of a success table, shared with chapter 5).  Evaluations
(tables 4.6-4.9) and trajectories (figs. 4.9-4.14) are computed here from the stored final
weights; they are deterministic (their own random streams, seeded by the training run's
seed).  Fig. 4.4's payoff after one million updates is chapter 4's alone, too.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sarsalab import criteria
from sarsalab.criteria import ABOVE
from sarsalab.experiments.chapter4 import (
    BLOCK,
    CONTOUR_LEVELS,
    TRAINING_ROOM,
    EvalSpec,
    Experiment,
    Picture,
    experiment_configs,
    make_controller,
    scaled,
)
from sarsalab.experiments.readings import READINGS, world_readings
from sarsalab.experiments.store import MissingRuns, ResultStore
from sarsalab.io import save_figure, write_csv, write_json
from sarsalab.report.intervals import interval
from sarsalab.report.plots import robot_trajectories
from sarsalab.report.robot_runs import (
    RobotData,
    RunData,
    contour_files,
    curves_csv,
    format_cells,
    format_count,
    format_head,
    format_interval,
    format_success,
    format_value,
    grid_csv,
    grid_groups,
    grid_tables,
    mean_sd,
    nan_none,
    other_readings,
    picture_outcomes,
    picture_record,
    read_runs,
    scale_note,
    summary_head,
    training_curves,
)
from sarsalab.report.tables import Table, num, pm

__all__ = [
    "AFTER_LEVEL",
    "CONTOUR_LEVELS",
    "Chapter4Data",
    "MissingRuns",
    "collect",
    "format_table",
    "html_tables",
    "statement",
    "payoff_after_updates",
    "summary",
    "write_report",
]

AFTER_LEVEL = 0.95  # fig. 4.4 counts robots above the lowest contour


@dataclass
class Chapter4Data(RobotData):
    """A chapter-4 experiment's stored runs and what was computed from their weights:
    evaluation rows (tables 4.6-4.9) and trajectory pictures (figs. 4.9-4.14)."""

    evaluations: list[dict] = field(default_factory=list)
    pictures: list[dict] = field(default_factory=list)
    #: per label of ``exp.policy_runs``, per seed: :func:`sarsalab.report.policy.angle_policy`
    policies: dict[str, list[dict]] = field(default_factory=dict)


def collect(
    exp: Experiment,
    store: ResultStore,
    *,
    runs: int,
    trials: int,
    base_seed: int = 0,
    **readings,
) -> Chapter4Data:
    """Read every run of the experiment from the store (MissingRuns naming the ``sarsalab
    run`` command if any is absent) and compute its evaluations and trajectories from the
    stored weights (``readings``: keywords of
    :data:`sarsalab.experiments.readings.READINGS`)."""
    world_readings(**readings)  # checks them, naming the field
    readings = {**READINGS, **readings}
    crash = readings["crash"]
    extra = other_readings(**readings)
    configs = experiment_configs(exp, runs=runs, trials=trials, base_seed=base_seed, **readings)
    out = read_runs(
        exp.id, exp.runs, configs, store, runs=runs, trials=trials, base_seed=base_seed,
        crash=crash, readings=extra,
    )  # fmt: skip
    seeds = [c["seed"] for c in configs[exp.runs[0].label]]
    data = Chapter4Data(out, runs, trials, base_seed, crash, seeds, extra)
    if exp.evaluation is not None:
        data.evaluations = _evaluate(exp.evaluation, out[exp.evaluation.run])
    for pic in exp.pictures:
        data.pictures.append(_picture(pic, out[pic.run]))
    for label in exp.policy_runs:
        data.policies[label] = _policies(out[label])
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
    return RobotWorld.from_dict(w)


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
                            "payoff": float(d["payoff"]),
                            "goal": int(d["goal"]),
                            "crash": int(d["crash"]),
                            "timeout": int(d["timeout"]),
                            "mean_steps": float(d["mean_steps"]),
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
            out.append(picture_record(name, tr, world.room.polygons))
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
    return {"picture": pic, "rooms": [picture_record("", best)]}


#: the greedy walks of the policy-by-angle analysis: as many new rooms as an evaluation
POLICY_ROOMS = 1000


def _policies(rd: RunData) -> list[dict]:
    """Each seed's controller: its greedy action against the true goal angle over every
    state of greedy runs in :data:`POLICY_ROOMS` new training-kind rooms, drawn as the
    evaluations draw them (the run's seed)."""
    from sarsalab.report.policy import angle_policy

    out = []
    for cfg, res in zip(rd.configs, rd.results, strict=True):
        world, params = make_controller(cfg)
        world = _eval_world(cfg, "training", world.max_steps)
        out.append(angle_policy(world, np.asarray(res["weights"]), params,
                                n_rooms=POLICY_ROOMS, seed=cfg["seed"]))  # fmt: skip
    return out


def _policy_rows(data: Chapter4Data) -> list[dict]:
    """The policy table: per controller, seed and subset of readings (all; with the
    damaged sensor psi >= 0 and psi < 0; and, for every sensor, the goal on the right,
    psi* in (pi, 2 pi)) the shares of greedy actions that turn left / keep straight / turn
    right and that stay, with the greedy runs' goals."""
    rows = []
    for label, per_seed in data.policies.items():
        for robot, (seed, res) in enumerate(zip(data.seeds, per_seed, strict=True)):
            centres = np.asarray(res["bin_centres_deg"])
            right = centres > 180.0
            for key, sub in res["subsets"].items():
                for side, mask in (("any", np.ones_like(right)), ("right", right)):
                    count = np.asarray(sub["count"])[mask]
                    acts = np.asarray(sub["actions"]).reshape(len(centres), -1)[mask].sum(0)
                    n = int(count.sum())
                    rows.append({
                        "controller": label, "robot": robot, "seed": seed,
                        "damaged": res["damaged"],
                        "readings": key, "goal_side": side, "samples": n,
                        "left": float(acts[0::3].sum() / n) if n else None,
                        "straight": float(acts[1::3].sum() / n) if n else None,
                        "right": float(acts[2::3].sum() / n) if n else None,
                        "stay": float(acts[3:].sum() / n) if n else None,
                        "goal": res["evaluation"]["goal"], "rooms": res["n_rooms"],
                    })  # fmt: skip
    return rows


# --------------------------------------------------------------------------------------------
# summaries


def payoff_after_updates(
    result: dict, threshold: float, window: int, level: float = AFTER_LEVEL
) -> tuple[float, bool, bool]:
    """Mean payoff over the ``window`` trials (in whole blocks) ending with the first block
    whose cumulative updates reach ``threshold``; a run that never got there (it finished
    in fewer updates) gives its final-window mean.  Returns (payoff, reached, above): above
    is whether that mean exceeds ``level`` (fig. 4.4's lowest contour), compared exactly
    (:mod:`sarsalab.criteria`)."""
    upd = np.asarray(result["block_updates"])
    pay = np.asarray(result["block_payoff"], dtype=np.float64)
    if not len(pay):
        return float("nan"), False, False
    wb = max(1, -(-int(window) // BLOCK))
    hit = np.nonzero(upd >= threshold)[0]  # integer counts: exact
    if not len(hit):
        mp = result.get("mean_payoff")
        if mp is None:
            return float("nan"), False, False
        return float(mp), False, criteria.value_meets(mp, ABOVE, level)
    b = int(hit[0])
    blocks = pay[max(0, b - wb + 1) : b + 1]
    return criteria.mean(blocks), True, criteria.mean_meets(blocks, ABOVE, level)


def _grid_summary(exp: Experiment, data: RobotData) -> dict:
    """The shared success grid, plus for fig. 4.4 each cell's payoff after
    ``exp.after_updates`` updates (scaled with the run) and the robots above 0.95 then."""
    groups = grid_groups(exp, data)
    out = {"groups": groups, "marked": {"eta": exp.marked[0], "lambda": exp.marked[1]}}
    if not exp.after_updates:
        return out
    thr = scaled(exp.after_updates, data.trials)
    thesis_after = dict(exp.thesis_after)
    for row in groups:
        cells = row["cells"]
        for spec, cell in zip(exp.group_runs(row["group"]), cells, strict=True):
            rd = data.runs[spec.label]
            after = [
                payoff_after_updates(r, thr, c["window"])
                for r, c in zip(rd.results, rd.configs, strict=True)
            ]
            cell["payoff_after_updates_per_seed"] = [nan_none(p) for p, _, _ in after]
            cell["updates_reached_per_seed"] = [bool(h) for _, h, _ in after]
            cell["above_after_updates_per_seed"] = [bool(a) for _, _, a in after]
            cell["payoff_after_updates"] = nan_none(float(np.nanmean([p for p, _, _ in after])))
        above = [
            sum(c["above_after_updates_per_seed"][i] for c in cells) for i in range(data.n_runs)
        ]
        row["above_095_after_updates_per_seed"] = above
        row["above_095_after_updates"] = mean_sd(above)
        row["thesis_above_095_after_updates"] = thesis_after.get(row["group"])
        if data.n_runs > 1:  # 95 % intervals over the seeds, as for the success counts
            row["above_095_after_updates_interval"] = interval(
                above, row["thesis_above_095_after_updates"], bounds=(0, len(cells))
            )
    out["after_updates"] = thr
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
                "mean_payoff": mean_sd(rd.scalar("mean_payoff")),
                "mean_steps": mean_sd(rd.scalar("mean_steps")),
                "updates_millions": mean_sd(rd.scalar("updates") / 1e6),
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
        extra = {}
        if len(r["seeds"]) > 1:  # 95 % intervals over the controllers (report.intervals)
            tdict = dict(zip(("payoff", "goal", "crash", "timeout"), th, strict=True)) if th else {}
            extra["intervals"] = {n: interval([s[n] for s in r["seeds"]], tdict.get(n),
                                              bounds=(0, ev.n_rooms))
                                  for n in ("goal", "crash", "timeout")}  # fmt: skip
        rows.append(
            {
                "max_steps": r["max_steps"],
                "T": r["T"],
                "target_speed": r["target_speed"],
                **{n: mean_sd([s[n] for s in r["seeds"]])
                   for n in ("payoff", "goal", "crash", "timeout", "mean_steps",
                             "goal_steps")},
                "per_seed": r["seeds"],
                "thesis": dict(zip(("payoff", "goal", "crash", "timeout"), th, strict=True))
                if th else None,
                **extra,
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


def summary(exp: Experiment, data: Chapter4Data) -> dict:
    """The numbers of the report, as a JSON-able dict."""
    head = summary_head(exp, data)
    body = {
        "grid": _grid_summary,
        "curves": _curves_summary,
        "evaluation": _eval_summary,
        "pictures": _pictures_summary,
    }[exp.kind](exp, data)
    if data.policies:
        body["policy_by_angle"] = _policy_rows(data)
    return {**head, **body}


# --------------------------------------------------------------------------------------------
# figures and files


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
                title=f"{title}\n({scale_note(data)})",
                polygons=room["polygons"],
                circles=room["circles"],
                goals=room["goals"],
                labels=room["labels"],
                markers=["+", "x"] if catcher and len(room["paths"]) == 2 else None,
                outcomes=picture_outcomes(room),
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


def _policy_files(exp: Experiment, data: Chapter4Data, summ: dict, out: Path) -> list[Path]:
    """Seed 0's controllers' policy by goal angle as a picture, every seed's per bin as
    CSV, and the summary's table of shares as CSV."""
    from sarsalab.report.policy import policy_angle_figure

    first = [(label, per_seed[0]) for label, per_seed in data.policies.items()]
    fig = policy_angle_figure(
        first, title=f"{exp.id}: greedy action against the true goal angle, the first "
        f"robot's controllers, every state of greedy runs in {POLICY_ROOMS:,} new rooms"
        f"\n({scale_note(data)})",
    )  # fmt: skip
    written = [save_figure(fig, out / f"{exp.id}_policy.png")]
    bins = []
    for label, per_seed in data.policies.items():
        for seed, res in zip(data.seeds, per_seed, strict=True):
            for key, sub in res["subsets"].items():
                for b, lo in enumerate(res["bin_edges_deg"][:-1]):
                    bins.append([label, seed, key, lo, res["bin_edges_deg"][b + 1],
                                 sub["count"][b], *sub["actions"][b]])  # fmt: skip
    n_act = len(next(iter(data.policies.values()))[0]["action_names"])
    written.append(write_csv(
        out / f"{exp.id}_policy_bins.csv",
        ["controller", "seed", "readings", "psi_star_from_deg", "psi_star_to_deg", "samples",
         *(f"action_{a}" for a in range(n_act))],
        bins,
    ))  # fmt: skip
    cols = list(summ["policy_by_angle"][0])
    written.append(write_csv(out / f"{exp.id}_policy.csv", cols,
                             [[r[c] for c in cols] for r in summ["policy_by_angle"]]))  # fmt: skip
    return written


def write_report(exp: Experiment, data: Chapter4Data, out: Path) -> list[Path]:
    """Write PNG figures, CSV data and the JSON summary into ``out``; return the paths."""
    out = Path(out)
    summ = summary(exp, data)
    written: list[Path] = []
    note = scale_note(data)
    if exp.kind == "grid":
        marked = [s for s in exp.runs if (s.eta, s.lam) == exp.marked]
        if exp.contours:
            written += contour_files(
                exp.id, summ["groups"], data, out, levels=CONTOUR_LEVELS, marked=exp.marked
            )
        if exp.after_updates:
            n = summ["after_updates"]
            written += contour_files(
                exp.id, summ["groups"], data, out, levels=CONTOUR_LEVELS, marked=exp.marked,
                name=f"{exp.id}_after_updates", key="payoff_after_updates",
                title=f"payoff after {n:,} updates",
            )  # fmt: skip
        if exp.contours or exp.curves_by_updates:
            for by_updates in (False, True) if exp.curves_by_updates else (False,):
                fig = training_curves(
                    data, marked,
                    f"{exp.id}: eta {exp.marked[0]}, lambda {exp.marked[1]}\n({note})",
                    by_updates=by_updates,
                )  # fmt: skip
                suffix = "_curves_by_updates" if by_updates else "_curves"
                written.append(save_figure(fig, out / f"{exp.id}{suffix}.png"))
            written.append(curves_csv(data, marked, out / f"{exp.id}_curves.csv"))
        extra = ("payoff_after_updates",) if exp.after_updates else ()
        written.append(grid_csv(out / f"{exp.id}.csv", summ["groups"], data, extra))
    elif exp.kind == "curves":
        fig = training_curves(
            data, exp.runs, f"{exp.id}: {exp.title}\n({note})", by_updates=False,
            panels=exp.panels or None,
        )  # fmt: skip
        written.append(save_figure(fig, out / f"{exp.id}.png"))
        written.append(curves_csv(data, exp.runs, out / f"{exp.id}.csv"))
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
    if data.policies:
        written += _policy_files(exp, data, summ, out)
    written.append(write_json(out / f"{exp.id}.json", summ))
    return written


# --------------------------------------------------------------------------------------------
# text


def _format_grid(summ: dict) -> list[str]:
    """The success table, then (fig. 4.4) the robots above 0.95 after the updates mark,
    then the payoff per cell."""
    lines = format_success(summ)
    if "after_updates" in summ:
        k = summ["scale"]["robots_per_cell"]
        lines.append("")
        lines.append(f"robots averaging over 0.95 after {summ['after_updates']:,} updates:")
        for g in summ["groups"]:
            th = g["thesis_above_095_after_updates"]
            lines.append(
                f"  {g['group']:<12}{format_count(g['above_095_after_updates'], k):>10}"
                + (f"   (thesis {th})" if th is not None else "")
                + (format_interval(g["above_095_after_updates_interval"]) if k > 1 else "")
            )
    return lines + format_cells(summ)


def _format_curves(summ: dict) -> list[str]:
    head = f"{'run':<28}{'mean payoff':>16}{'mean steps':>14}{'updates (M)':>13}{'successful':>12}"
    lines = [head, "-" * len(head)]
    for r in summ["runs"]:
        mp, ms, up = r["mean_payoff"], r["mean_steps"], r["updates_millions"]
        lines.append(
            f"{r['label']:<28}"
            + (f"{mp['mean']:>10.3f}±{mp['sd']:<5.3f}" if mp["mean"] is not None else f"{'-':>16}")
            + format_value(ms["mean"], ".1f", 14)
            + format_value(up["mean"], ".2f", 13)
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
    f = format_value
    for r in summ["rows"]:
        th = r["thesis"] or {}
        key = f"{r['target_speed']:<18g}" if catcher else f"{r['max_steps']:<9}{r['T']:>5g}    "
        lines.append(
            key
            + f(r["payoff"]["mean"], ".3f", 9)
            + f(th.get("payoff"), ".3f", 8)
            + f(r["goal"]["mean"], ".0f", 8)
            + f(th.get("goal"), "d", 8)
            + f(r["crash"]["mean"], ".0f", 8)
            + f(th.get("crash"), "d", 8)
            + f(r["timeout"]["mean"], ".0f", 9)
            + f(th.get("timeout"), "d", 8)
            + f(r["mean_steps"]["mean"], ".1f", 8)
            + f(r["goal_steps"]["mean"], ".1f", 9)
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
    if k > 1:
        lines += ["", "95 % prediction intervals for one controller (as the thesis ran), "
                  "and whether the thesis's count lies in them:"]  # fmt: skip
        for r in summ["rows"]:
            key = (f"speed {r['target_speed']:g}" if catcher
                   else f"{r['max_steps']} steps, T {r['T']:g}")  # fmt: skip
            parts = []
            for n in ("goal", "crash", "timeout"):
                iv = r["intervals"][n]
                if iv["pi95"] is None:
                    continue
                lo, hi = max(iv["pi95"][0], 0.0), iv["pi95"][1]  # (a count is not negative)
                mark = {True: "in", False: "OUT", None: ""}[iv["thesis_inside"]]
                parts.append(f"{goal if n == 'goal' else n} [{lo:.0f}, {hi:.0f}] {mark}".rstrip())
            lines.append(f"  {key}: " + "; ".join(parts))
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


def _format_policy(rows: list[dict]) -> list[str]:
    def pct(v):
        return "     -" if v is None else f"{100 * v:6.1f}"

    lines = ["", "greedy action by true goal angle psi* (% of the states of greedy runs; "
             "'right': the goal on the right, psi* in (180, 360) degrees)",
             f"{'controller':<10}{'robot':>6}  {'readings':<15}{'goal':>6}{'samples':>9}"
             f"{'left':>7}{'straight':>9}{'right':>7}{'stay':>7}{'goals':>7}"]  # fmt: skip
    for r in rows:
        lines.append(f"{r['controller']:<10}{r['robot']:>6}  {r['readings']:<15}"
                     f"{r['goal_side']:>6}{r['samples']:>9,}{pct(r['left'])} "
                     f"{pct(r['straight'])}  {pct(r['right'])}{pct(r['stay'])}"
                     f"{r['goal']:>7}")  # fmt: skip
    return lines


def format_table(summ: dict) -> str:
    """The summary as text: the thesis's statement, the scale, then ours beside theirs."""
    lines = format_head(summ)
    lines += {
        "grid": _format_grid,
        "curves": _format_curves,
        "evaluation": _format_eval,
        "pictures": _format_pictures,
    }[summ["kind"]](summ)
    if summ.get("policy_by_angle"):
        lines += _format_policy(summ["policy_by_angle"])
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# the HTML page's tables (sarsalab.report.html)


def _html_curves(summ: dict) -> list[Table]:
    rows = [[r["label"], num(r["eta"], "g"), num(r["lambda"], "g"), num(r["gamma"], "g"),
             pm(r["mean_payoff"], ".3f"), pm(r["mean_steps"], ".1f"),
             pm(r["updates_millions"], ".2f"), f"{r['successful']}/{r['runs']}",
             str(r["diverged"])] for r in summ["runs"]]  # fmt: skip
    return [Table(
        "Over the last training trials, mean ± sd over seeds",
        ["run", "η", "λ", "γ", "mean payoff", "mean steps", "updates (M)", "successful",
         "diverged"],
        rows,
        f"Window: the last {summ['scale']['window']:,} training trials.",
    )]  # fmt: skip


def _html_evaluation(summ: dict) -> list[Table]:
    catcher = summ["catcher"]
    rows = []
    for r in summ["rows"]:
        key = [num(r["target_speed"], "g")] if catcher else [str(r["max_steps"]), num(r["T"], "g")]
        rows.append([*key, *(pm(r[n], ".3f" if n == "payoff" else ".1f")
                             for n in ("payoff", "goal", "crash", "timeout", "mean_steps",
                                       "goal_steps"))])  # fmt: skip
    first = ["target speed"] if catcher else ["max steps", "T"]
    return [Table(
        f"{summ['n_rooms']:,} new {summ['world']} rooms, controller '{summ['controller']}'",
        [*first, "payoff", "caught" if catcher else "goal", "crash", "timeout", "steps",
         "steps to goal"],
        rows,
        "Mean ± sd over the controllers (one per seed); T = 0 is greedy.",
    )]  # fmt: skip


def _html_pictures(summ: dict) -> list[Table]:
    rows = [[p["picture"], p["room"] or "–", (p["title"], "text"), p["controller"],
             "yes" if p["before_training"] else "no", str(p["paths"]),
             (", ".join(map(str, p["path_steps"])), "text"), (", ".join(p["outcomes"]), "text")]
            for p in summ["pictures"]]  # fmt: skip
    return [Table("The trajectories drawn", ["picture", "room", "what", "controller",
                                              "before training", "paths", "steps",
                                              "outcomes"], rows)]  # fmt: skip


def html_tables(summ: dict) -> list[Table]:
    """Our numbers of a summary as the HTML page's tables, by its kind (grid, curves,
    evaluation, pictures)."""
    return {
        "grid": grid_tables,
        "curves": _html_curves,
        "evaluation": _html_evaluation,
        "pictures": _html_pictures,
    }[summ["kind"]](summ)


def statement(summ: dict) -> tuple[str, str]:
    """The ``(label, text)`` line the HTML page heads the numbers with: what the thesis says of
    the experiment."""
    return "Thesis", summ["thesis"]
