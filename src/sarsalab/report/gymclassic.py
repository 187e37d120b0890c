"""Reports of ``gym-classic`` (the classic-control table) and ``gym-classic-search`` (the
settings search) from the store.

As for every experiment, a report regenerates the run configurations from the same scale
and seed options as ``sarsalab run`` and reads exactly those runs.

Statistics, per (environment, learner) at one setting.  *Steps to solved*: per seed the
environment steps to the end of the first episode whose last-100 mean return reached the
threshold (:func:`sarsalab.experiments.gymclassic.steps_to_solved`); the table gives how
many seeds solved, the median over all seeds with an unsolved seed counted as more than
the budget (so the median is "not within budget" when fewer than half solved), and the
range of the solved ones.  *Final greedy return*: per seed the mean return of its greedy
evaluation episodes, then the mean over the seeds that did not diverge and its standard
error (sd with ddof 1 over sqrt(n)).  *Wall time*: the store's wall time of each run
(training and evaluation), its mean per run and the total.
"""

from __future__ import annotations

import math
import statistics
import textwrap
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from sarsalab import criteria
from sarsalab.experiments import gymclassic as G
from sarsalab.experiments.store import (
    MissingRuns,
    ResultStore,
    StoredRun,
)
from sarsalab.io import save_figure, write_csv, write_json
from sarsalab.report.cells import CellData, collect_cells
from sarsalab.report.tables import Table, num

__all__ = [
    "GymData",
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


#: the stored runs of an experiment (:class:`sarsalab.report.cells.CellData`)
GymData = CellData


def collect(exp: G.Experiment, store: ResultStore, *, runs: int, trials: int,
            base_seed: int = 0) -> CellData:  # fmt: skip
    """Every stored run of the set (:func:`sarsalab.report.cells.collect_cells`)."""
    words = f"{runs} seeds, at most {trials:,} steps a run"
    return collect_cells(G, exp, store, runs=runs, trials=trials, base_seed=base_seed, words=words)


# --------------------------------------------------------------------------------------------
# numbers


def _mean_se(values) -> tuple[float | None, float | None]:
    v = np.asarray(values, dtype=np.float64)
    if v.size == 0:
        return None, None
    if v.size == 1:
        return float(v[0]), None
    return criteria.mean(v), float(v.std(ddof=1) / math.sqrt(v.size))


def cell_summary(rows: list[StoredRun]) -> dict:
    """The numbers of one (environment, learner, setting) over its seeds."""
    c0 = rows[0].config
    steps = [r.result.get("steps_to_solved") for r in rows]
    finals = [r.result.get("final_return") if r.status == "ok" else None for r in rows]
    solved = [s for s in steps if s is not None]
    med = statistics.median(math.inf if s is None else s for s in steps)
    ok_finals = [f for f in finals if f is not None]
    fmean, fse = _mean_se(ok_finals)
    walls = [float(r.wall_time) for r in rows]
    return {
        "env": c0["env"],
        "learner": c0["learner"],
        "alpha": c0["alpha"],
        "lambda": c0["lam"],
        "budget": c0["budget"],
        "threshold": c0["threshold"],
        "eval_episodes": c0["eval_episodes"],
        "seeds": [int(r.config["seed"]) for r in rows],
        "steps_to_solved": steps,
        "solved": len(solved),
        "runs": len(rows),
        "median_steps_to_solved": None if math.isinf(med) else float(med),
        "solved_min": min(solved) if solved else None,
        "solved_max": max(solved) if solved else None,
        "final_returns": finals,
        "final_return_mean": fmean,
        "final_return_se": fse,
        "final_return_median": statistics.median(ok_finals) if ok_finals else None,
        "episodes_trained": [int(len(r.result["returns"])) for r in rows],
        "diverged": sum(r.status != "ok" for r in rows),
        "reasons": [r.result.get("reason") for r in rows if r.status != "ok"],
        "wall_seconds": walls,
        "wall_mean": float(np.mean(walls)),
        "wall_total": float(np.sum(walls)),
    }


def summary(exp: G.Experiment, data: GymData) -> dict:
    """The numbers of the report, as a JSON-able dict."""
    head = {
        "experiment": exp.id,
        "title": exp.title,
        "kind": exp.kind,
        "runs": data.runs,
        "trials": data.trials,
        "base_seed": data.base_seed,
        "protocol": (
            "gymnasium.make(env) with its time limit; agent and first reset seeded with the "
            "run seed; fit for the budget; steps to solved = env steps to the end of the "
            "first episode whose last-100 mean training return reaches the threshold; final "
            "greedy return = mean of the greedy evaluation episodes after the budget (first "
            f"reset seeded {G.EVAL_SEED_OFFSET:,} + seed); epsilon {G.EPSILON:g}"
        ),
        "learners": {k: v[2] for k, v in G.LEARNERS.items()},
    }
    if exp.kind == "search":
        cells = []
        for (env, learner), per in data.cells.items():
            settings = [cell_summary(rows) for rows in per.values()]
            results = {s: (c["steps_to_solved"], c["final_returns"])
                       for s, c in zip(per, settings, strict=True)}  # fmt: skip
            best = G.pick(results)
            for s, c in zip(per, settings, strict=True):
                c["picked"] = s == best
                c["rank_key"] = list(G.search_rank(*results[s]))
            chosen = G.CHOSEN.get((env, learner))
            cells.append({
                "env": env,
                "learner": learner,
                "settings": settings,
                "pick": {"alpha": best[0], "lambda": best[1]},
                "chosen": None if chosen is None else {"alpha": chosen[0], "lambda": chosen[1]},
                "chosen_is_pick": chosen is not None and tuple(chosen) == tuple(best),
            })  # fmt: skip
        walls = [w for c in cells for s in c["settings"] for w in s["wall_seconds"]]
        return {**head, "cells": cells, "wall_total": float(sum(walls)),
                "runs_total": len(walls)}  # fmt: skip
    rows = []
    for per in data.cells.values():
        for r in per.values():
            rows.append(cell_summary(r))
    walls = [w for r in rows for w in r["wall_seconds"]]
    return {**head, "rows": rows, "wall_total": float(sum(walls)), "runs_total": len(walls),
            "diverged": sum(r["diverged"] for r in rows)}  # fmt: skip


# --------------------------------------------------------------------------------------------
# picture


def figure(summ: dict) -> Figure:
    """Steps to solved per environment x learner: each seed a dot, the median a bar, a
    seed that did not solve within the budget a cross above the budget line."""
    from matplotlib import colormaps

    envs = list(dict.fromkeys(r["env"] for r in summ["rows"]))
    learners = list(G.LEARNERS)
    cmap = colormaps["tab10"]
    fig = Figure(figsize=(4.0 * len(envs), 4.6), layout="constrained")
    rng = np.random.default_rng(0)  # the dots' horizontal jitter only
    for k, env in enumerate(envs):
        ax = fig.add_subplot(1, len(envs), k + 1)
        budget = None
        for i, lr in enumerate(learners):
            row = next((r for r in summ["rows"] if r["env"] == env and r["learner"] == lr), None)
            if row is None:
                continue
            budget = row["budget"]
            colour = cmap(i)
            ys = [s for s in row["steps_to_solved"] if s is not None]
            nx = len(row["steps_to_solved"]) - len(ys)
            xj = i + rng.uniform(-0.15, 0.15, len(ys))
            ax.scatter(xj, ys, s=18, color=colour, alpha=0.8, zorder=3)
            if nx:
                xu = i + rng.uniform(-0.15, 0.15, nx)
                ax.scatter(xu, [budget * 1.06] * nx, marker="x", s=22, color=colour, zorder=3)
            med = row["median_steps_to_solved"]
            if med is not None:
                ax.hlines(med, i - 0.3, i + 0.3, color="black", linewidth=2, zorder=4)
            ax.text(i, budget * 1.13, f"{row['solved']}/{row['runs']}", ha="center",
                    fontsize="small")  # fmt: skip
        if budget is not None:
            ax.axhline(budget, color="0.5", linestyle="--", linewidth=1)
            ax.set_ylim(0, budget * 1.2)
        ax.set_xticks(range(len(learners)), [lr.replace("-", "\n") for lr in learners])
        ax.set_xlim(-0.6, len(learners) - 0.4)
        ax.set_title(f"{env} (solved: last-100 mean ≥ {G.SOLVED[env]:g})", fontsize="medium")
        if k == 0:
            ax.set_ylabel("environment steps to solved")
        ax.grid(axis="y", alpha=0.3)
    title = (
        f"{summ['experiment']}: steps to solved, {summ['runs']} seeds each (dots; bar: median "
        "over all seeds, shown when at least half solved; ×: not solved within the budget "
        "(the dashed line); n/N: seeds solved)"
    )
    fig.suptitle(textwrap.fill(title, max(20, int(fig.get_figwidth() / 0.105))), fontsize="medium")
    return fig


def write_report(exp: G.Experiment, data: GymData, out: Path) -> list[Path]:
    """Write the PNG (evaluation), CSVs and the JSON summary into ``out``."""
    out = Path(out)
    summ = summary(exp, data)
    written = []
    head = ["env", "learner", "alpha", "lambda", "budget", "runs", "solved",
            "median_steps_to_solved", "solved_min", "solved_max", "final_return_mean",
            "final_return_se", "diverged", "wall_mean_s", "wall_total_s"]  # fmt: skip

    def line(r):
        return [r["env"], r["learner"], r["alpha"], r["lambda"], r["budget"], r["runs"],
                r["solved"], r["median_steps_to_solved"], r["solved_min"], r["solved_max"],
                r["final_return_mean"], r["final_return_se"], r["diverged"], r["wall_mean"],
                r["wall_total"]]  # fmt: skip

    if exp.kind == "search":
        rows = [[*line(s), s["picked"]] for c in summ["cells"] for s in c["settings"]]
        written.append(write_csv(out / f"{exp.id}.csv", [*head, "picked"], rows))
        all_rows = [s for c in summ["cells"] for s in c["settings"]]
    else:
        written.append(save_figure(figure(summ), out / f"{exp.id}.png"))
        written.append(write_csv(out / f"{exp.id}.csv", head, [line(r) for r in summ["rows"]]))
        all_rows = summ["rows"]
    per_run = [
        [r["env"], r["learner"], r["alpha"], r["lambda"], seed, steps, final, eps, wall]
        for r in all_rows
        for seed, steps, final, eps, wall in zip(r["seeds"], r["steps_to_solved"],
                                                 r["final_returns"], r["episodes_trained"],
                                                 r["wall_seconds"], strict=True)
    ]  # fmt: skip
    written.append(write_csv(
        out / f"{exp.id}_runs.csv",
        ["env", "learner", "alpha", "lambda", "seed", "steps_to_solved", "final_return",
         "episodes_trained", "wall_s"],
        per_run,
    ))  # fmt: skip
    written.append(write_json(out / f"{exp.id}.json", summ))
    return written


# --------------------------------------------------------------------------------------------
# text


def _num(v, fmt: str = ",.0f") -> str:
    return "-" if v is None else format(v, fmt)


def _steps_cell(r: dict) -> str:
    med = r["median_steps_to_solved"]
    return f">{r['budget']:,}" if med is None else _num(med)


def _final_cell(r: dict) -> str:
    if r["final_return_mean"] is None:
        return "-"
    se = r["final_return_se"]
    return f"{r['final_return_mean']:.1f}" + ("" if se is None else f" ± {se:.1f}")


def format_table(summ: dict) -> str:
    """The summary as text."""
    lines = [f"{summ['experiment']}: {summ['title']}", "", "Protocol: " + summ["protocol"], ""]
    if summ["kind"] == "search":
        head = (
            f"{'env':<15}{'learner':<15}{'alpha':>6}{'lam':>6}{'solved':>8}"
            f"{'median steps':>14}{'final return':>16}{'div':>4}{'wall s':>8}  pick"
        )
        lines += [head, "-" * len(head)]
        for c in summ["cells"]:
            for s in c["settings"]:
                mark = "<- pick" if s["picked"] else ""
                lines.append(
                    f"{c['env']:<15}{c['learner']:<15}{s['alpha']:>6g}{s['lambda']:>6g}"
                    f"{str(s['solved']) + '/' + str(s['runs']):>8}{_steps_cell(s):>14}"
                    f"{_final_cell(s):>16}{s['diverged']:>4}{s['wall_total']:>8.1f}  {mark}"
                )
            if c["chosen"] is not None and not c["chosen_is_pick"]:
                lines.append(f"  NOTE: CHOSEN for this cell is {c['chosen']}, not the pick")
        lines.append("")
        lines.append(
            "pick: the best median steps to solved over the search seeds (unsolved = more "
            "than the budget), ties by the best mean final greedy return"
        )
        lines.append(
            f"{summ['runs_total']} runs, {summ['wall_total']:.0f} s of run wall time in all"
        )
        return "\n".join(lines)
    head = (f"{'env':<15}{'learner':<15}{'alpha':>6}{'lam':>6}{'solved':>8}"
            f"{'median steps':>14}{'solved range':>19}{'final greedy return':>22}"
            f"{'div':>4}{'s/run':>7}")  # fmt: skip
    lines += [head, "-" * len(head)]
    for r in summ["rows"]:
        rng = "-" if r["solved_min"] is None else f"{r['solved_min']:,}-{r['solved_max']:,}"
        lines.append(
            f"{r['env']:<15}{r['learner']:<15}{r['alpha']:>6g}{r['lambda']:>6g}"
            f"{str(r['solved']) + '/' + str(r['runs']):>8}{_steps_cell(r):>14}{rng:>19}"
            f"{_final_cell(r):>22}{r['diverged']:>4}{r['wall_mean']:>7.1f}"
        )
    lines.append("")
    lines.append(
        "solved: seeds whose last-100 mean training return reached the threshold within the "
        "budget; median steps: over all seeds, an unsolved seed counted as more than the "
        "budget; final greedy return: mean ± se over seeds of the mean return of "
        f"{summ['rows'][0]['eval_episodes'] if summ['rows'] else '-'} greedy episodes after "
        "the budget (environment units); s/run: wall seconds per run (training + evaluation)"
    )
    lines.append(
        f"{summ['runs_total']} runs, {summ['diverged']} diverged, {summ['wall_total']:.0f} s of "
        "run wall time in all"
    )
    lines.append("learners: " + "; ".join(f"{k} = {v}" for k, v in summ["learners"].items()))
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# the HTML page's tables (sarsalab.report.html)


def _html_row(r: dict, picked: bool | None = None) -> list:
    row = [r["env"], r["learner"], num(r["alpha"], ".4g"), num(r["lambda"], "g"),
           f"{r['solved']}/{r['runs']}", num(r["median_steps_to_solved"], ",.0f"),
           f"{num(r['final_return_mean'], '.1f')} ± {num(r['final_return_se'], '.1f')}",
           str(r["diverged"]), num(r["wall_total"], ",.0f")]  # fmt: skip
    if picked is not None:
        row.append(("pick", "in") if picked else "")
    return row


_HTML_HEAD = ["env", "learner", "α", "λ", "solved", "median steps to solved",
              "final greedy return ± se", "diverged", "wall s"]  # fmt: skip


def html_tables(summ: dict) -> list[Table]:
    """Our numbers of a summary as the HTML page's table: the settings search with its
    picks, or the steps to solved and the final greedy return per (env, learner)."""
    if summ["kind"] == "search":
        rows = [_html_row(s, s["picked"]) for c in summ["cells"] for s in c["settings"]]
        return [Table("The settings search", [*_HTML_HEAD, "picked"], rows)]
    return [Table(f"Steps to solved and final greedy return, {summ['runs']} seeds",
                  _HTML_HEAD, [_html_row(r) for r in summ["rows"]])]  # fmt: skip


def statement(summ: dict) -> tuple[str, str]:
    """The ``(label, text)`` line the HTML page heads the numbers with: how the runs are made
    (the thesis has no such table)."""
    return "Protocol", summ["protocol"]
