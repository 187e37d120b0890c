"""Reports for chapter 5: success tables, contour plots at the thesis's levels, training
curves, the policy analysis of the Q-AHC systems and the remedies' verdicts, each beside
the thesis.

Built on :mod:`sarsalab.report.robot_runs` (reading the stored runs with MissingRuns naming
the ``sarsalab run`` command that stores exactly the missing ones, the success grid, the
training curves, contours and the text of a success table, shared with chapter 4).  Groups
that cannot be run yet (:func:`sarsalab.experiments.chapter5.unavailable`) are listed as
not run instead of being asked for.

Policy analysis (readings of 'almost exclusively' and 'at the limits'): a robot uses a
*single* element when one option takes at least :data:`SINGLE` of the steps of its success
window; an element's mean action is *at a limit* when it lies within :data:`LIMIT` of an
end of its range (as a fraction of the range); a robot's elements are at *opposite ends*
when, for some component, one element sits at each end.

Remedy verdicts: a remedied Q-AHC *beats* its reference when it has more successful robots
(of 36), *matches* it with as many, and is *worse* with fewer; the mean final payoff over
the 36 cells, the best cell and the cells where it is at least as good are given beside.
"""

from __future__ import annotations

import dataclasses
import textwrap
from pathlib import Path

import numpy as np

from sarsalab import criteria
from sarsalab.criteria import AT_LEAST, AT_MOST
from sarsalab.experiments.chapter4 import BEST
from sarsalab.experiments.chapter5 import (
    FIXED_LEARNERS,
    Experiment5,
    experiment_configs,
    unavailable,
)
from sarsalab.experiments.readings import READINGS, world_readings
from sarsalab.experiments.store import MissingRuns, ResultStore
from sarsalab.io import save_figure, write_csv, write_json
from sarsalab.report.robot_runs import (
    RobotData,
    contour_files,
    curves_csv,
    format_cells,
    format_head,
    format_success,
    grid_csv,
    grid_groups,
    grid_tables,
    other_readings,
    read_runs,
    scale_note,
    summary_head,
    training_curves,
)
from sarsalab.report.tables import Table

__all__ = [
    "GROUPED_PARTITION_NOTE",
    "LIMIT",
    "SINGLE",
    "MissingRuns",
    "collect",
    "format_table",
    "html_tables",
    "statement",
    "summary",
    "write_report",
]

SINGLE = 0.9
#: an option is *used* by a robot when it takes at least this share of the window's steps
USED = 0.1
LIMIT = 0.1

#: how the partition remedy is drawn for grouped Q-AHC: the learner's choice (option i is
#: steering element i with speed element i, element i of a component confined to the i-th
#: third of its range), stated wherever the report shows a grouped partition group
GROUPED_PARTITION_NOTE = (
    "Grouped Q-AHC partition (our choice; the thesis does not say how): option i pairs "
    "steering element i, confined to the i-th third of the turn range counted from -15 deg, "
    "with speed element i, confined to the i-th third of the speed range counted from 0, so "
    "the thesis's grouped actions (-theta, d) and (+theta, 0) are out of reach."
)


def partition_note(exp: Experiment5, group: str) -> str | None:
    """:data:`GROUPED_PARTITION_NOTE` if ``group`` is grouped Q-AHC with the partition
    remedy, else None."""
    specs = exp.group_runs(group)
    if not specs or specs[0].learner != "grouped-q-ahc":
        return None
    return GROUPED_PARTITION_NOTE if dict(specs[0].options).get("partition") else None


def _available_view(exp: Experiment5) -> Experiment5:
    """The experiment restricted to its runnable groups."""
    runs = tuple(r for r in exp.runs if unavailable(r) is None)
    groups = tuple(g for g in exp.groups if any(r.group == g for r in runs))
    return dataclasses.replace(exp, runs=runs, groups=groups)


def _unavailable_groups(exp: Experiment5) -> list[dict]:
    out = []
    for g in exp.groups:
        why = unavailable(exp.group_runs(g)[0])
        if why is not None:
            out.append({"group": g, "reason": why})
    return out


def collect(
    exp: Experiment5,
    store: ResultStore,
    *,
    runs: int,
    trials: int,
    base_seed: int = 0,
    **readings,
) -> RobotData:
    """Read every runnable run of the experiment from the store (MissingRuns naming the
    ``sarsalab run`` command if any is absent)."""
    readings = {**READINGS, **readings}
    crash = readings["crash"]
    world_readings(**readings)  # checks them, naming the field
    extra = other_readings(**readings)
    configs = experiment_configs(exp, runs=runs, trials=trials, base_seed=base_seed, **readings)
    out = read_runs(
        exp.id, exp.runs, configs, store, runs=runs, trials=trials, base_seed=base_seed,
        crash=crash, readings=extra,
    )  # fmt: skip
    first = next(iter(configs.values()))
    return RobotData(out, runs, trials, base_seed, crash, [c["seed"] for c in first], extra)


# --------------------------------------------------------------------------------------------
# summaries


def _marked(exp: Experiment5, groups: list[dict]) -> tuple[float, float]:
    if not isinstance(exp.marked, str):
        return tuple(exp.marked)
    cells = [c for c in groups[0]["cells"] if c["mean_payoff"] is not None]
    if not cells:
        return BEST
    best = max(cells, key=lambda c: c["mean_payoff"])
    if exp.marked == "best":
        return best["eta"], best["lambda"]
    other = [c for c in cells if c["eta"] != best["eta"]] or cells
    c = max(other, key=lambda c: c["mean_payoff"])
    return c["eta"], c["lambda"]


def _robot_policy(res: dict) -> dict:
    share = np.asarray(res["window_selection"], dtype=np.float64)
    fr = np.array([np.nan if v is None else v for v in res["mean_action_fractions"]])
    comp = np.asarray(res["element_component"])
    # each fraction and share against its reading's level, exactly (sarsalab.criteria)
    at_lo = np.array([criteria.value_meets(v, AT_MOST, LIMIT) for v in fr], dtype=bool)
    at_hi = np.array([criteria.value_meets(v, AT_LEAST, 1 - criteria.as_exact(LIMIT))
                      for v in fr], dtype=bool)  # fmt: skip
    opposite = any(at_lo[comp == c].any() and at_hi[comp == c].any() for c in np.unique(comp))
    single = bool(share.size and criteria.value_meets(share.max(), AT_LEAST, SINGLE))
    return {
        "dominant_share": float(share.max()) if share.size else None,
        "options_used": sum(criteria.value_meets(v, AT_LEAST, USED) for v in share),
        "single": single,
        "opposite_ends": bool(opposite),
        "q_like": bool(opposite and not single),
        "elements_at_limit": int((at_lo | at_hi).sum()),
        "elements": int(len(fr)),
        "mean_action_fractions": [None if not np.isfinite(v) else float(v) for v in fr],
    }


def _policy_summary(exp: Experiment5, data: RobotData, marked) -> list[dict]:
    out = []
    for g in exp.groups:
        specs = exp.group_runs(g)
        if specs[0].learner in FIXED_LEARNERS:
            continue
        robots = []
        for spec in specs:
            for i, res in enumerate(data.runs[spec.label].results):
                robots.append({"eta": spec.eta, "lambda": spec.lam, "seed_index": i,
                               "mean_payoff": res.get("mean_payoff"),
                               **_robot_policy(res)})  # fmt: skip
        n = len(robots)
        multi = len(data.runs[specs[0].label].results[0]["window_selection"]) > 1
        els = sum(r["elements"] for r in robots)
        mk = next(s for s in specs if (s.eta, s.lam) == tuple(marked))
        r0 = data.runs[mk.label].results[0]
        out.append(
            {
                "group": g,
                "robots": n,
                # one option (AHC): nothing is selected, so no single / Q-like counts
                "single_element": sum(r["single"] for r in robots) if multi else None,
                "opposite_ends": sum(r["opposite_ends"] for r in robots),
                "q_like": sum(r["q_like"] for r in robots) if multi else None,
                "elements_at_limit_fraction": (
                    sum(r["elements_at_limit"] for r in robots) / els if els else None
                ),
                "mean_dominant_share": float(np.mean([r["dominant_share"] for r in robots])),
                "payoff_single": _mean([r["mean_payoff"] for r in robots if r["single"]]),
                "payoff_q_like": _mean([r["mean_payoff"] for r in robots if r["q_like"]]),
                "marked": {
                    "eta": mk.eta,
                    "lambda": mk.lam,
                    "window_selection": r0["window_selection"],
                    "mean_actions": r0["mean_actions"],
                    "mean_action_fractions": r0["mean_action_fractions"],
                    "option_elements": r0["option_elements"],
                    "element_component": r0["element_component"],
                },
                "per_robot": robots,
            }
        )
    return out


def _mean(xs) -> float | None:
    a = np.array([np.nan if x is None else x for x in xs], dtype=np.float64)
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else None


def _comparisons(exp: Experiment5, groups: list[dict]) -> list[dict]:
    by = {g["group"]: g for g in groups}
    out = []
    for g, ref in exp.compare:
        row = {"group": g, "reference": ref}
        if g not in by or ref not in by:
            row["verdict"] = "not run"
            row["missing"] = [x for x in (g, ref) if x not in by]
            out.append(row)
            continue
        a, b = by[g], by[ref]
        sa, sb = a["successful"]["mean"], b["successful"]["mean"]
        pa = {(c["eta"], c["lambda"]): c["mean_payoff"] for c in a["cells"]}
        pb = {(c["eta"], c["lambda"]): c["mean_payoff"] for c in b["cells"]}
        both = [k for k in pa if pa[k] is not None and pb.get(k) is not None]
        row.update(
            {
                "successful": sa,
                "reference_successful": sb,
                "mean_payoff": _mean(pa.values()),
                "reference_mean_payoff": _mean(pb.values()),
                "best_payoff": max((v for v in pa.values() if v is not None), default=None),
                "reference_best_payoff": max(
                    (v for v in pb.values() if v is not None), default=None
                ),
                "cells_at_least_as_good": sum(pa[k] >= pb[k] for k in both),
                "cells_compared": len(both),
                "verdict": "beats" if sa > sb else "matches" if sa == sb else "worse",
            }
        )
        out.append(row)
    return out


def summary(exp: Experiment5, data: RobotData) -> dict:
    """The numbers of the report, as a JSON-able dict: chapter 4's grid summary of the
    runnable groups, plus ``unavailable``, ``levels``, ``marked``, ``policy``,
    ``comparisons``, ``thesis_best`` and ``notes`` (the report's own readings, e.g.
    :data:`GROUPED_PARTITION_NOTE`)."""
    view = _available_view(exp)
    summ = {**summary_head(view, data), "groups": grid_groups(view, data)}
    best = dict(exp.thesis_best)
    for g in summ["groups"]:
        vals = [c["mean_payoff"] for c in g["cells"] if c["mean_payoff"] is not None]
        g["best_payoff"] = max(vals) if vals else None
        g["thesis_best_payoff"] = best.get(g["group"])
    marked = _marked(exp, summ["groups"])
    summ["marked"] = {"eta": marked[0], "lambda": marked[1]}
    summ["chapter"] = 5
    summ["levels"] = list(exp.levels) if exp.levels else None
    summ["unavailable"] = _unavailable_groups(exp)
    summ["policy"] = _policy_summary(view, data, marked)
    notes = list(dict.fromkeys(n for g in view.groups if (n := partition_note(exp, g))))
    if notes:  # (only where there is one: the JSON of every other report is as before)
        summ["notes"] = notes
    summ["comparisons"] = _comparisons(exp, summ["groups"])
    summ["scale"]["selection_block"] = next(
        (c[0].get("selection_block") for c in
         (rd.configs for rd in data.runs.values()) if "selection_block" in c[0]), None
    )  # fmt: skip
    return summ


# --------------------------------------------------------------------------------------------
# figures and files


def _policy_figure(exp, data, pol: dict, out: Path) -> Path:
    """The policy picture of one group: the selection frequencies of the '+' cell's robot
    (left) and every robot's final mean action per element (right), coloured by the policy
    analysis's reading of that robot; both legends stand below their axes, so that they
    hide no point or curve."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    fig = Figure(figsize=(11, 5.6), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    mk = pol["marked"]
    spec = next(s for s in exp.group_runs(pol["group"])
                if (s.eta, s.lam) == (mk["eta"], mk["lambda"]))  # fmt: skip
    res = data.runs[spec.label].results[0]
    sel = np.asarray(res["selection_blocks"], dtype=np.float64)
    sb = int(res["selection_block"])
    x = np.minimum(np.arange(1, len(sel) + 1) * sb, int(res["trials_done"]))
    for o in range(sel.shape[1]):
        ax1.plot(x, sel[:, o], label=f"option {o} (elements {res['option_elements'][o]})")
    ax1.set_ylim(0, 1.02)
    ax1.set_xlabel("trials")
    ax1.set_ylabel("fraction of steps selected")
    ax1.set_title(f"selection, eta {mk['eta']:g}, lambda {mk['lambda']:g}", fontsize=9)
    ax1.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16),
               ncols=min(2, sel.shape[1]), frameon=False)  # fmt: skip
    comps = ("steering", "speed")
    multi = pol["single_element"] is not None  # one option (AHC): nothing is selected
    kinds = _POLICY_KINDS if multi else _ONE_OPTION_KIND
    for r in pol["per_robot"]:
        fr = r["mean_action_fractions"]
        kind = (
            "one" if not multi else "single" if r["single"] else "q" if r["q_like"] else "neither"
        )
        for e, v in enumerate(fr):
            if v is None:
                continue
            ax2.plot(e + 0.25 * (r["lambda"] - 0.5), v, "o", ms=3, color=kinds[kind][0])
    ax2.set_xticks(range(len(res["element_component"])))
    ax2.set_xticklabels([f"{e}\n{comps[c]}" for e, c in enumerate(res["element_component"])])
    ax2.set_ylim(-0.03, 1.03)
    ax2.set_ylabel("mean action (fraction of range)")
    ax2.set_title("final mean action per element, one point per robot of every cell\n"
                  "(within an element, from left to right: lambda 0 to 1)", fontsize=9)  # fmt: skip
    handles = [Line2D([], [], linestyle="", marker="o", ms=4, color=colour,
                      label=textwrap.fill(text, 70, subsequent_indent="  "))
               for colour, text in kinds.values()]  # fmt: skip
    ax2.legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16),
               frameon=False)  # fmt: skip
    fig.suptitle(f"{exp.id} {pol['group']}: policy analysis ({scale_note(data)})",
                 fontsize=10)  # fmt: skip
    note = partition_note(exp, pol["group"])
    if note:
        fig.supxlabel(textwrap.fill(note, 150), fontsize=8, gid="caption")
    return save_figure(fig, out / f"{exp.id}_{pol['group'].replace(' ', '_')}_policy.png")


#: the policy picture's point colours and what they mean (chapter 5's module docstring)
_POLICY_KINDS = {
    "single": ("C3", f"single element: one option took at least {SINGLE:.0%} of the steps "
                     "of the success window"),
    "q": ("C0", f"Q-like: no option took {SINGLE:.0%} of the steps, and some component has "
                f"elements at both ends of its range (one within {LIMIT:.0%} of each end)"),
    "neither": ("0.5", f"neither: no option took {SINGLE:.0%} of the steps, and no component "
                       "has elements at both ends"),
}  # fmt: skip
_ONE_OPTION_KIND = {
    "one": ("0.3", "a robot: one option, so nothing is selected (no single-element or "
                   "Q-like reading)"),
}  # fmt: skip


def _curve_panels(exp: Experiment5, marked: list) -> tuple[list, int | None]:
    """The runs of the curves figure, one panel each, and its columns: for a remedy, one
    row per remedied learner (remedied, plain, fixed-action reference: the reference is
    drawn again in each row that compares with it), three columns; otherwise the runs in
    order and the default layout."""
    by_group = {s.group: s for s in marked}
    rows: dict[str, list[str]] = {}
    for g, ref in exp.compare:
        rows.setdefault(g, [g]).append(ref)
    if not rows:
        return marked, None
    ordered = []
    for first, *refs in rows.values():
        learner = exp.group_runs(first)[0].learner
        # the plain learner (the remedied one without the remedy) before the fixed reference
        refs.sort(key=lambda r: exp.group_runs(r)[0].learner != learner)
        ordered.append([first, *refs])
    if not all(len(r) == 3 and all(x in by_group for x in r) for r in ordered):
        return marked, None  # a group not run: the runs there are, in the default layout
    return [by_group[x] for r in ordered for x in r], 3


def write_report(exp: Experiment5, data: RobotData, out: Path) -> list[Path]:
    """Write PNG figures, CSV data and the JSON summary into ``out``; return the paths."""
    out = Path(out)
    summ = summary(exp, data)
    view = _available_view(exp)
    written: list[Path] = []
    if exp.levels:
        mark = (summ["marked"]["eta"], summ["marked"]["lambda"])
        written += contour_files(exp.id, summ["groups"], data, out, levels=exp.levels, marked=mark)
        marked = [s for s in view.runs if (s.eta, s.lam) == mark]
        if marked:
            panels, ncols = _curve_panels(exp, marked)
            fig = training_curves(
                data, panels,
                f"{exp.id}: eta {summ['marked']['eta']:g}, lambda {summ['marked']['lambda']:g}"
                f"\n({scale_note(data)})", by_updates=False, ncols=ncols,
            )  # fmt: skip
            written.append(save_figure(fig, out / f"{exp.id}_curves.png"))
            written.append(curves_csv(data, marked, out / f"{exp.id}_curves.csv"))
    for pol in summ["policy"]:
        written.append(_policy_figure(view, data, pol, out))
    written.append(grid_csv(out / f"{exp.id}.csv", summ["groups"], data))
    prow = []
    for pol in summ["policy"]:
        for r in pol["per_robot"]:
            prow.append([pol["group"], r["eta"], r["lambda"], r["seed_index"], r["mean_payoff"],
                         r["dominant_share"], r["options_used"], r["single"], r["q_like"],
                         " ".join("-" if v is None else f"{v:.3f}"
                                  for v in r["mean_action_fractions"])])  # fmt: skip
    if prow:
        written.append(write_csv(out / f"{exp.id}_policy.csv",
                                 ["group", "eta", "lambda", "run", "mean_payoff",
                                  "dominant_share", "options_used", "single", "q_like",
                                  "mean_action_fractions"], prow))  # fmt: skip
    written.append(write_json(out / f"{exp.id}.json", summ))
    return written


# --------------------------------------------------------------------------------------------
# text


def _f(v, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def format_table(summ: dict) -> str:
    """The summary as text: chapter 4's grid table (ours beside the thesis), then the best
    cells, the groups not run, the policy analysis and the remedies' verdicts."""
    lines = [*format_head(summ), *format_success(summ), *format_cells(summ), ""]
    if summ.get("levels"):
        lines.append("contour levels: " + ", ".join(f"{v:g}" for v in summ["levels"][:-1])
                     + f"; + at eta {summ['marked']['eta']:g}, lambda "
                     f"{summ['marked']['lambda']:g}")  # fmt: skip
    for g in summ["groups"]:
        if g.get("thesis_best_payoff") is not None:
            lines.append(f"best cell {g['group']}: {_f(g['best_payoff'], '.3f')} "
                         f"(thesis about {g['thesis_best_payoff']:.2f})")  # fmt: skip
    for u in summ["unavailable"]:
        lines.append(f"not run: {u['group']}: {u['reason']}")
    for note in summ.get("notes", ()):
        lines += ["", note]
    if summ["policy"]:
        lines += [
            "",
            "policy analysis (success window; single: one option >= "
            f"{SINGLE:g} of steps; Q-like: elements at opposite ends, several used):",
        ]
        head = (f"  {'group':<24}{'single':>8}{'Q-like':>8}{'at limit':>10}{'dominant':>10}"
                f"{'payoff single':>15}{'payoff Q-like':>15}")  # fmt: skip
        lines.append(head)
        for p in summ["policy"]:
            lines.append(
                f"  {p['group']:<24}{_f(p['single_element'], 'd'):>5}/{p['robots']:<2}"
                f"{_f(p['q_like'], 'd'):>5}/{p['robots']:<2}"
                f"{_f(p['elements_at_limit_fraction'], '.0%'):>10}"
                f"{p['mean_dominant_share']:>10.2f}{_f(p['payoff_single'], '.3f'):>15}"
                f"{_f(p['payoff_q_like'], '.3f'):>15}"
            )
            mk = p["marked"]
            acts = ", ".join(_f(v, ".2f") for v in mk["mean_action_fractions"])
            shares = ", ".join(f"{v:.2f}" for v in mk["window_selection"])
            lines.append(f"    + cell: selection {shares}; element mean actions (fraction of "
                         f"range) {acts}")  # fmt: skip
    if summ["comparisons"]:
        lines += ["", "remedy against reference (successful of 36; mean / best final payoff; "
                  "cells at least as good):"]  # fmt: skip
        for c in summ["comparisons"]:
            if c["verdict"] == "not run":
                lines.append(f"  {c['group']} vs {c['reference']}: not run "
                             f"({', '.join(c['missing'])})")  # fmt: skip
                continue
            lines.append(
                f"  {c['group']} vs {c['reference']}: {c['verdict']} "
                f"({_f(c['successful'], '.1f')} vs {_f(c['reference_successful'], '.1f')}; "
                f"{_f(c['mean_payoff'], '.3f')} vs {_f(c['reference_mean_payoff'], '.3f')}; "
                f"{_f(c['best_payoff'], '.3f')} vs {_f(c['reference_best_payoff'], '.3f')}; "
                f"{c['cells_at_least_as_good']}/{c['cells_compared']})"
            )
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# the HTML page's tables (sarsalab.report.html)


def html_tables(summ: dict) -> list[Table]:
    """Our numbers of a summary as the HTML page's tables: chapter 4's grid tables with
    each group's best cell's payoff."""
    return grid_tables(summ, best_payoff=True)


def statement(summ: dict) -> tuple[str, str]:
    """The ``(label, text)`` line the HTML page heads the numbers with: what the thesis says of
    the experiment."""
    return "Thesis", summ["thesis"]
