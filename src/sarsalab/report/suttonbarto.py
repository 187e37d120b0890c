"""Reports for Sutton & Barto's mountain car (figs 10.1, 10.2, 12.10, 12.11) from the store.

As for the thesis's chapters, a report regenerates the experiment's run configurations from
the same scale and seed options as ``sarsalab run`` and reads exactly those runs.

Statistics.  Fig 10.2: per episode, the mean over the runs of the steps of that episode and
its standard error (sd over runs, ddof 1, over sqrt(runs)).  Figs 12.10 and 12.11: per run
the mean over its episodes (steps; fig 12.11 reward, -steps, since gamma = 1 and the reward
is -1 a step), then per alpha the mean of those over the runs that did not diverge and its
standard error.  A point with a diverged run is not drawn and its curve stops at the last
alpha before it, as the book's curves stop where alpha is too large; the summary still gives
its numbers over the runs that finished, with the diverged count.

``book`` in a summary is what the book's figure shows, in words, and the range of its y
axis as read from the figure (approximate); its curves' numbers are not filled in, they
are to be read from the figure itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from sarsalab.experiments import scales
from sarsalab.experiments.store import MissingRuns, ResultStore, config_key
from sarsalab.experiments.suttonbarto import (
    HIGH,
    LOW,
    N_TILINGS,
    SCALES,
    CurveSpec,
    Experiment,
    experiment_configs,
    grid_axes,
    point_label,
)
from sarsalab.io import save_figure, write_csv, write_json
from sarsalab.report.plots import Curve, learning_curves
from sarsalab.report.tables import Table, num, pm

__all__ = [
    "BOOK_AXES",
    "TABLE_EPISODES",
    "MissingRuns",
    "Point",
    "SBData",
    "collect",
    "cost_to_go_figure",
    "format_table",
    "html_tables",
    "statement",
    "mean_se",
    "summary",
    "sweep_figure",
    "write_report",
]

#: the episodes fig 10.2's table shows
TABLE_EPISODES = (1, 2, 5, 10, 20, 50, 100, 200, 500)
#: the y-axis range of the book's figure, read from it (approximate)
BOOK_AXES = {
    "sb10.2": (100.0, 1000.0),
    "sb12.10": (180.0, 300.0),
    "sb12.11": (-550.0, -150.0),
}
_NOTE = (
    "the book's curves are not transcribed here: compare the pictures with the book's "
    "figure, whose numbers are to be read from it"
)


@dataclass
class Point:
    """The stored runs of one curve at one alpha: ``lengths`` of the runs that did not
    diverge (``(ok, episodes)``), ``diverged`` of the others with their ``reasons``, the
    ``seeds`` of the ok runs; for fig 10.1 the run's ``grids`` and ``grid_episodes``."""

    curve: CurveSpec
    alpha: float
    runs: int
    lengths: np.ndarray
    diverged: int
    reasons: list[str] = field(default_factory=list)
    seeds: list[int] = field(default_factory=list)
    grids: np.ndarray | None = None
    grid_episodes: np.ndarray | None = None

    @property
    def label(self) -> str:
        return point_label(self.curve, self.alpha)


@dataclass
class SBData:
    """Every point of an experiment at one scale, in the experiment's order."""

    exp: Experiment
    runs: int
    trials: int
    base_seed: int
    episodes: int
    points: list[Point]


def collect(
    exp: Experiment, store: ResultStore, *, runs: int, trials: int, base_seed: int = 0
) -> SBData:
    """Read every run of the experiment from the store (MissingRuns naming the ``sarsalab
    run`` command if any is absent)."""
    configs = experiment_configs(exp, runs=runs, trials=trials, base_seed=base_seed)
    episodes = exp.episodes_at(trials)
    points = []
    missing = 0
    for curve in exp.curves:
        for alpha in curve.alphas:
            cfgs = configs[point_label(curve, alpha)]
            rows = [store.get(config_key(c)) for c in cfgs]
            missing += sum(r is None for r in rows)
            if any(r is None for r in rows):
                continue
            ok = [r for r in rows if r.status == "ok"]
            bad = [r for r in rows if r.status != "ok"]
            lengths = np.array([r.result["lengths"] for r in ok], dtype=np.int64)
            p = Point(
                curve,
                alpha,
                len(rows),
                lengths.reshape(len(ok), episodes),
                len(bad),
                [str(r.result.get("reason")) for r in bad],
                [int(r.config["seed"]) for r in ok],
            )
            if exp.kind == "cost-to-go" and ok:
                p.grids = np.asarray(ok[0].result["cost_to_go"])
                p.grid_episodes = np.asarray(ok[0].result["snapshot_episodes"])
            points.append(p)
    if missing:
        opts = {"runs": runs, "trials": trials, "seed": base_seed}
        raise scales.missing_runs(exp.id, SCALES, "trials", opts, store=store.path,
                                  missing=missing, words=f"{runs} runs per point, at most "
                                  f"{trials} episodes")  # fmt: skip
    return SBData(exp, runs, trials, base_seed, episodes, points)


# --------------------------------------------------------------------------------------------
# numbers


def mean_se(values) -> tuple[float | None, float | None]:
    """The mean of ``values`` and its standard error (sd with ddof 1 over sqrt(n)); None
    for what ``n`` cannot give (no value; one value has no standard error)."""
    v = np.asarray(values, dtype=np.float64)
    if v.size == 0:
        return None, None
    if v.size == 1:
        return float(v[0]), None
    return float(v.mean()), float(v.std(ddof=1) / math.sqrt(v.size))


def _sign(exp: Experiment) -> float:
    return -1.0 if exp.measure == "reward" else 1.0


def _run_scores(exp: Experiment, p: Point) -> np.ndarray:
    """Per ok run, its mean steps (or reward) per episode."""
    if p.lengths.shape[0] == 0:
        return np.zeros(0)
    return _sign(exp) * p.lengths.mean(axis=1)


def _book(exp: Experiment) -> dict:
    axes = BOOK_AXES.get(exp.id)
    return {
        "figure": exp.book,
        "y_axis": list(axes) if axes else None,
        "numbers": None,
        "note": _NOTE,
    }


def _sweep_summary(exp: Experiment, data: SBData) -> dict:
    curves = []
    for curve in exp.curves:
        pts = [p for p in data.points if p.curve == curve]
        rows = []
        stopped = False
        for p in pts:
            mean, se = mean_se(_run_scores(exp, p))
            stopped = stopped or p.diverged > 0 or mean is None
            rows.append({
                "alpha_x_tilings": p.alpha,
                "alpha": p.alpha / N_TILINGS,
                "runs": p.runs,
                "ok": p.runs - p.diverged,
                "diverged": p.diverged,
                "mean": mean,
                "se": se,
                "plotted": not stopped,
            })  # fmt: skip
        drawn = [r for r in rows if r["plotted"]]
        best = None
        if drawn:
            pick = min if exp.measure == "steps" else max
            b = pick(drawn, key=lambda r: r["mean"])
            best = {"alpha_x_tilings": b["alpha_x_tilings"], "mean": b["mean"], "se": b["se"]}
        curves.append({
            "label": curve.label,
            "trace": curve.trace,
            "lambda": curve.lam,
            "points": rows,
            "best": best,
            "diverged_from_alpha_x_tilings": next(
                (r["alpha_x_tilings"] for r in rows if r["diverged"]), None),
        })  # fmt: skip
    bests = [c for c in curves if c["best"] is not None]
    overall = None
    if bests:
        pick = min if exp.measure == "steps" else max
        c = pick(bests, key=lambda c: c["best"]["mean"])
        overall = {"label": c["label"], **c["best"]}
    return {"curves": curves, "best": overall}


def _curve_summary(exp: Experiment, data: SBData) -> dict:
    curves = []
    for p in data.points:
        at = {}
        n = data.episodes
        for e in sorted({*(e for e in TABLE_EPISODES if e <= n), n}):
            mean, se = mean_se(p.lengths[:, e - 1])
            at[str(e)] = {"mean": mean, "se": se}
        tail = min(50, n)
        last, last_se = mean_se(p.lengths[:, n - tail :].mean(axis=1) if p.lengths.size else [])
        total, total_se = mean_se(p.lengths.mean(axis=1) if p.lengths.size else [])
        curves.append({
            "label": p.curve.label,
            "alpha_x_tilings": p.alpha,
            "alpha": p.alpha / N_TILINGS,
            "runs": p.runs,
            "ok": p.runs - p.diverged,
            "diverged": p.diverged,
            "episodes": at,
            f"last_{tail}_mean": last,
            f"last_{tail}_se": last_se,
            "mean_over_all_episodes": total,
            "mean_over_all_episodes_se": total_se,
        })  # fmt: skip
    return {"curves": curves}


def _start_cell(xs: np.ndarray, vs: np.ndarray) -> tuple[int, int]:
    """The grid point nearest the middle of the start states (x = -0.5, xdot = 0)."""
    return int(np.abs(xs + 0.5).argmin()), int(np.abs(vs).argmin())


def _grid_summary(exp: Experiment, data: SBData) -> dict:
    p = data.points[0]
    snaps = []
    if p.grids is not None:
        xs, vs = grid_axes(p.grids.shape[1:])
        i0, j0 = _start_cell(xs, vs)
        for k, e in enumerate(p.grid_episodes.tolist()):
            g = p.grids[k]
            snaps.append({
                "episode": int(e),
                "steps_in_episode": int(p.lengths[0, e - 1]),
                "max": float(g.max()),
                "min": float(g.min()),
                "mean": float(g.mean()),
                "at_start": float(g[i0, j0]),
            })  # fmt: skip
    lengths = p.lengths[0].tolist() if p.lengths.shape[0] else []
    return {
        "alpha_x_tilings": p.alpha,
        "seed": p.seeds[0] if p.seeds else None,
        "diverged": p.diverged,
        "snapshots": snaps,
        "first_episodes": lengths[:12],
        "grid": {"positions": [LOW[0], HIGH[0]], "velocities": [LOW[1], HIGH[1]],
                 "points": list(p.grids.shape[1:]) if p.grids is not None else None},
    }  # fmt: skip


def summary(exp: Experiment, data: SBData) -> dict:
    """The numbers of the report, as a JSON-able dict."""
    head = {
        "experiment": exp.id,
        "title": exp.title,
        "kind": exp.kind,
        "book": _book(exp),
        "runs": data.runs if exp.kind != "cost-to-go" else 1,
        "episodes": data.episodes,
        "base_seed": data.base_seed,
        "step_cap": exp.step_cap,
        "measure": (
            f"{'reward' if exp.measure == 'reward' else 'steps'} per episode averaged over the "
            f"first {data.episodes} episodes"
            if exp.kind == "alpha-sweep"
            else "steps per episode"
        ),
        "diverged": sum(p.diverged for p in data.points),
    }
    if exp.kind == "alpha-sweep":
        return {**head, **_sweep_summary(exp, data)}
    if exp.kind == "learning-curve":
        return {**head, **_curve_summary(exp, data)}
    return {**head, **_grid_summary(exp, data)}


# --------------------------------------------------------------------------------------------
# pictures


def _limits(values: list[float], book: tuple[float, float] | None, bad_high: bool):
    """y limits: the book's range, widened to the data, but at most one range further on
    the bad side (where too large an alpha takes the curves), as the book's curves leave
    its axes."""
    if book is None or not values:
        return None
    lo_b, hi_b = book
    span = hi_b - lo_b
    dmin, dmax = min(values), max(values)
    if bad_high:
        return min(lo_b, dmin - 0.05 * span), max(hi_b, min(dmax + 0.05 * span, hi_b + span))
    return min(lo_b, max(dmin - 0.05 * span, lo_b - span)), max(hi_b, dmax + 0.05 * span)


def sweep_figure(exp: Experiment, summ: dict) -> Figure:
    """Figs 12.10 / 12.11: the mean (±1 standard error) against alpha x tilings, each curve
    up to its last alpha before one that diverged."""
    curves = []
    values = []
    for c in summ["curves"]:
        pts = [p for p in c["points"] if p["plotted"]]
        if not pts:
            continue
        mean = np.array([p["mean"] for p in pts])
        se = np.array([p["se"] if p["se"] is not None else 0.0 for p in pts])
        curves.append(Curve(c["label"], mean, se, x=np.array([p["alpha_x_tilings"] for p in pts])))
        values += (mean - se).tolist() + (mean + se).tolist()
    title = (
        f"{exp.id}: {exp.title} ({summ['runs']} runs, first {summ['episodes']} episodes, "
        "±1 se; a curve stops before its first alpha with a diverged run)"
    )
    what = "reward" if exp.measure == "reward" else "steps"
    ylabel = f"{what} per episode, mean over the first {summ['episodes']} episodes"
    xlabel = f"alpha × number of tilings ({N_TILINGS})"
    if not curves:
        fig = Figure(figsize=(7.5, 4.8), layout="constrained")
        ax = fig.add_subplot()
        ax.text(0.5, 0.5, "every point has a diverged run", ha="center", va="center",
                transform=ax.transAxes)  # fmt: skip
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize="small", wrap=True)
        return fig
    fig = learning_curves(curves, title=title, xlabel=xlabel, ylabel=ylabel, logy=False)
    ax = fig.axes[0]
    for line in ax.lines:
        line.set_marker("o")
        line.set_markersize(3.5)
    lim = _limits(values, BOOK_AXES.get(exp.id), exp.measure == "steps")
    if lim is not None:
        ax.set_ylim(*lim)
    ax.set_xlim(0.0, max(a for c in exp.curves for a in c.alphas) * 1.05)
    return fig


def _curve_figure(exp: Experiment, data: SBData) -> Figure:
    curves = []
    for p in data.points:
        n = p.lengths.shape[0]
        mean = p.lengths.mean(axis=0) if n else np.full(data.episodes, np.nan)
        se = p.lengths.std(axis=0, ddof=1) / math.sqrt(n) if n > 1 else np.zeros(data.episodes)
        curves.append(Curve(p.curve.label, mean, se))
    fig = learning_curves(
        curves,
        title=f"{exp.id}: {exp.title} ({data.runs} runs, ±1 se)",
        xlabel="episode",
        ylabel="steps per episode (log scale)",
        logy=True,
    )
    ax = fig.axes[0]
    lo, hi = ax.get_ylim()
    ticks = [t for t in (50, 100, 200, 400, 1000, 2000, 4000, 10000) if lo <= t <= hi]
    if len(ticks) >= 2:  # the book's ticks (100, 200, 400, 1000), in plain numbers
        ax.set_yticks(ticks, labels=[f"{t:,}" for t in ticks])
        ax.set_yticks([], minor=True)
    return fig


def cost_to_go_figure(
    xs: np.ndarray, vs: np.ndarray, grids: np.ndarray, episodes, title: str, *,
    surface: bool = True,
) -> Figure:  # fmt: skip
    """One panel per snapshot: the cost-to-go over position (x) and velocity, as 3-D
    surfaces like the book's (``surface``) or as maps with a colour bar each."""
    n = len(grids)
    cols = min(n, 3)
    rows = -(-n // cols)
    fig = Figure(figsize=(4.2 * cols, 3.6 * rows + 0.6), layout="constrained")
    xx, vv = np.meshgrid(xs, vs, indexing="ij")
    for k, (g, e) in enumerate(zip(grids, episodes, strict=True)):
        if surface:
            ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
            ax.plot_surface(xx, vv, g, cmap="viridis", linewidth=0, antialiased=True)
            ax.set_zlabel("cost-to-go", fontsize="small")
            ax.view_init(elev=30, azim=-120)
        else:
            ax = fig.add_subplot(rows, cols, k + 1)
            mesh = ax.pcolormesh(xs, vs, g.T, cmap="viridis", shading="nearest")
            fig.colorbar(mesh, ax=ax, label="cost-to-go")
        ax.set_xlabel("position")
        ax.set_ylabel("velocity")
        ax.set_title(f"episode {int(e)} (max {g.max():.0f})", fontsize="medium")
        ax.tick_params(labelsize="x-small")
    fig.suptitle(title, fontsize="medium")
    return fig


def _grid_title(exp: Experiment, summ: dict) -> str:
    return (
        f"{exp.id}: cost-to-go -max_a q(s, a) during one run, alpha = "
        f"{summ['alpha_x_tilings']:g}/{N_TILINGS}, lambda = 0 (seed {summ['seed']})"
    )


def write_report(exp: Experiment, data: SBData, out: Path) -> list[Path]:
    """Write the PNG figure(s), CSV numbers and the JSON summary into ``out``; return the
    paths."""
    out = Path(out)
    summ = summary(exp, data)
    written = []
    if exp.kind == "alpha-sweep":
        written.append(save_figure(sweep_figure(exp, summ), out / f"{exp.id}.png"))
        rows = [
            [c["label"], c["trace"], c["lambda"], p["alpha_x_tilings"], p["alpha"], p["runs"],
             p["ok"], p["diverged"], p["mean"], p["se"], p["plotted"]]
            for c in summ["curves"]
            for p in c["points"]
        ]  # fmt: skip
        what = "reward" if exp.measure == "reward" else "steps"
        written.append(write_csv(
            out / f"{exp.id}.csv",
            ["curve", "trace", "lambda", "alpha_x_tilings", "alpha", "runs", "ok", "diverged",
             f"mean_{what}", f"se_{what}", "plotted"],
            rows,
        ))  # fmt: skip
        per_run = []
        for p in data.points:
            scores = _run_scores(exp, p)
            for seed, s in zip(p.seeds, scores.tolist(), strict=True):
                per_run.append([p.curve.label, p.alpha, seed, "ok", s, ""])
            for reason in p.reasons:
                per_run.append([p.curve.label, p.alpha, "", "diverged", None, reason])
        written.append(write_csv(
            out / f"{exp.id}_runs.csv",
            ["curve", "alpha_x_tilings", "seed", "status", f"mean_{what}", "reason"],
            per_run,
        ))  # fmt: skip
    elif exp.kind == "learning-curve":
        written.append(save_figure(_curve_figure(exp, data), out / f"{exp.id}.png"))
        rows = []
        for p in data.points:
            for e in range(data.episodes):
                mean, se = mean_se(p.lengths[:, e])
                rows.append([p.curve.label, p.alpha, e + 1, p.lengths.shape[0], mean, se])
        written.append(write_csv(
            out / f"{exp.id}.csv",
            ["curve", "alpha_x_tilings", "episode", "runs", "mean_steps", "se_steps"],
            rows,
        ))  # fmt: skip
    else:
        p = data.points[0]
        if p.grids is not None and len(p.grids):
            xs, vs = grid_axes(p.grids.shape[1:])
            title = _grid_title(exp, summ)
            eps = p.grid_episodes.tolist()
            written.append(save_figure(cost_to_go_figure(xs, vs, p.grids, eps, title),
                                       out / f"{exp.id}.png"))  # fmt: skip
            written.append(save_figure(
                cost_to_go_figure(xs, vs, p.grids, eps, title, surface=False),
                out / f"{exp.id}_map.png",
            ))  # fmt: skip
            rows = [
                [e, float(x), float(v), float(p.grids[k, i, j])]
                for k, e in enumerate(eps)
                for i, x in enumerate(xs)
                for j, v in enumerate(vs)
            ]
            written.append(write_csv(
                out / f"{exp.id}.csv", ["episode", "position", "velocity", "cost_to_go"], rows
            ))  # fmt: skip
        lengths = p.lengths[0].tolist() if p.lengths.shape[0] else []
        written.append(write_csv(out / f"{exp.id}_lengths.csv", ["episode", "steps"],
                                 [[e + 1, n] for e, n in enumerate(lengths)]))  # fmt: skip
    written.append(write_json(out / f"{exp.id}.json", summ))
    return written


# --------------------------------------------------------------------------------------------
# text


def _num(v: float | None, fmt: str = ".1f") -> str:
    return "-" if v is None else format(v, fmt)


def _sweep_table(summ: dict) -> list[str]:
    alphas = [p["alpha_x_tilings"] for p in summ["curves"][0]["points"]]
    for c in summ["curves"][1:]:
        alphas = sorted(set(alphas) | {p["alpha_x_tilings"] for p in c["points"]})
    head = f"{'curve':<22}" + "".join(f"{a:>9g}" for a in alphas) + f"{'best':>22}"
    lines = ["alpha x tilings ->", head, "-" * len(head)]
    ses = []
    for c in summ["curves"]:
        by = {p["alpha_x_tilings"]: p for p in c["points"]}
        cells = ""
        for a in alphas:
            p = by.get(a)
            if p is None:
                cells += f"{'':>9}"
            elif p["diverged"]:
                cells += f"{'div ' + str(p['diverged']):>9}"
            else:
                text = _num(p["mean"]) if p["plotted"] else f"({_num(p['mean'])})"
                cells += f"{text:>9}"
                if p["se"] is not None:
                    ses.append(p["se"])
        b = c["best"]
        best = "-"
        if b is not None:
            best = f"{_num(b['mean'])} ± {_num(b['se'])} at {b['alpha_x_tilings']:g}"
        lines.append(f"{c['label']:<22}{cells}{best:>22}")
    lines.append("")
    lines.append(
        f"cells: {summ['measure']}, mean over the runs that finished; 'div k': k of the "
        f"{summ['runs']} runs diverged (an episode reached {summ['step_cap']:,} steps or a TD "
        "error stopped being finite), where the curve stops; (x): drawn no more, after a "
        "diverged point"
    )
    if ses:
        lines.append(f"standard errors over runs: {min(ses):.1f} to {max(ses):.1f}")
    if summ["best"] is not None:
        b = summ["best"]
        lines.append(
            f"best: {b['label']} at alpha x tilings = {b['alpha_x_tilings']:g}: "
            f"{_num(b['mean'])} ± {_num(b['se'])}"
        )
    return lines


def _curve_table(summ: dict) -> list[str]:
    eps = list(summ["curves"][0]["episodes"])
    head = f"{'curve':<16}{'runs':>5}" + "".join(f"{'ep ' + e:>15}" for e in eps)
    tails = [k for k in summ["curves"][0] if k.startswith("last_") and k.endswith("_mean")]
    tail = tails[0] if tails else None
    if tail:
        head += f"{tail.replace('_mean', '').replace('_', ' '):>17}"
    lines = [head, "-" * len(head)]
    for c in summ["curves"]:
        cells = "".join(
            f"{_num(c['episodes'][e]['mean']):>9}±{_num(c['episodes'][e]['se'], '<5.1f')}"
            for e in eps
        )
        row = f"{c['label']:<16}{c['ok']:>5}{cells}"
        if tail:
            row += f"{_num(c[tail]):>10}±{_num(c[tail.replace('mean', 'se')], '<6.1f')}"
        if c["diverged"]:
            row += f"  ({c['diverged']} diverged)"
        lines.append(row)
    lines.append("")
    lines.append("columns: mean ± standard error over runs of the steps of that episode")
    return lines


def _grid_table(summ: dict) -> list[str]:
    head = f"{'after episode':>14}{'its steps':>11}{'max':>9}{'min':>9}{'mean':>9}{'at start':>10}"
    lines = [head, "-" * len(head)]
    for s in summ["snapshots"]:
        lines.append(
            f"{s['episode']:>14}{s['steps_in_episode']:>11}{s['max']:>9.1f}{s['min']:>9.1f}"
            f"{s['mean']:>9.1f}{s['at_start']:>10.1f}"
        )
    lines.append("")
    lines.append(
        "cost-to-go -max_a q over the book's box (positions -1.2..0.5, velocities "
        "-0.07..0.07); 'at start': at x = -0.5, velocity 0"
    )
    lines.append("steps of the first episodes: " + ", ".join(map(str, summ["first_episodes"])))
    if summ["diverged"]:
        lines.append("the run diverged")
    return lines


def format_table(summ: dict) -> str:
    """The summary as text: what the book shows, then ours."""
    lines = [f"{summ['experiment']}: {summ['title']}", "", "Book: " + summ["book"]["figure"]]
    if summ["book"]["y_axis"]:
        lo, hi = summ["book"]["y_axis"]
        lines.append(f"(the book's y axis runs from about {lo:g} to {hi:g}; {_NOTE})")
    lines.append("")
    lines.append(
        f"{summ['runs']} run(s), {summ['episodes']} episodes each, base seed {summ['base_seed']}"
    )
    lines.append("")
    if summ["kind"] == "alpha-sweep":
        lines += _sweep_table(summ)
    elif summ["kind"] == "learning-curve":
        lines += _curve_table(summ)
    else:
        lines += _grid_table(summ)
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# the HTML page's tables (sarsalab.report.html)


def _html_curves(summ: dict) -> list[Table]:
    eps = list(summ["curves"][0]["episodes"]) if summ["curves"] else []
    eps.sort(key=int)
    rows = [[c["label"], num(c["alpha"], ".4g"), f"{c['ok']}/{c['runs']}",
             *(pm(c["episodes"][e], ".1f", "se") for e in eps),
             f"{num(c['mean_over_all_episodes'], '.1f')} ± "
             f"{num(c['mean_over_all_episodes_se'], '.1f')}"] for c in summ["curves"]]  # fmt: skip
    return [Table(f"Steps per episode, mean ± se over {summ['runs']} runs",
                  ["curve", "α", "runs ok", *(f"episode {e}" for e in eps), "all episodes"],
                  rows)]  # fmt: skip


def _html_sweep(summ: dict) -> list[Table]:
    alphas = sorted({p["alpha_x_tilings"] for c in summ["curves"] for p in c["points"]})
    rows = []
    for c in summ["curves"]:
        pts = {p["alpha_x_tilings"]: p for p in c["points"]}
        cells = []
        for a in alphas:
            p = pts.get(a)
            if p is None:
                cells.append("")
            elif p["mean"] is None:
                cells.append((f"{p['diverged']} diverged", "muted"))
            else:
                text = f"{p['mean']:.1f} ± {num(p['se'], '.1f')}"
                if p["diverged"]:
                    text += f" ({p['diverged']} div.)"
                cells.append(text if p["plotted"] else (text, "muted"))
        best = c.get("best")
        rows.append(
            [
                c["label"],
                *cells,
                f"{best['mean']:.1f} at {best['alpha_x_tilings']:g}" if best else "–",
            ]
        )
    best = summ.get("best")
    return [Table(
        f"{summ['measure']}, mean ± se over {summ['runs']} runs, against α × 8 tilings",
        ["curve", *(num(a, "g") for a in alphas), "best"],
        rows,
        "Greyed: not drawn (a diverged run at this α or a smaller one)."
        + (f" Best overall: {best['label']}, {best['mean']:.1f} at α × 8 = "
           f"{best['alpha_x_tilings']:g}." if best else ""),
    )]  # fmt: skip


def _html_grid(summ: dict) -> list[Table]:
    rows = [[str(s["episode"]), str(s["steps_in_episode"]), num(s["min"], ".1f"),
             num(s["mean"], ".1f"), num(s["max"], ".1f"), num(s["at_start"], ".1f")]
            for s in summ["snapshots"]]  # fmt: skip
    return [
        Table(
            "The cost-to-go -max_a q(s, a) after each episode shown",
            ["after episode", "steps in it", "min", "mean", "max", "near the start"],
            rows,
            "First episodes' lengths: " + ", ".join(map(str, summ["first_episodes"])),
        )
    ]


def html_tables(summ: dict) -> list[Table]:
    """Our numbers of a summary as the HTML page's tables, by its kind (learning curve,
    alpha sweep, cost-to-go)."""
    return {
        "learning-curve": _html_curves,
        "alpha-sweep": _html_sweep,
        "cost-to-go": _html_grid,
    }[summ["kind"]](summ)


def statement(summ: dict) -> tuple[str, str]:
    """The ``(label, text)`` line the HTML page heads the numbers with: the figure of Sutton &
    Barto's book the experiment reproduces."""
    return "Book", summ["book"]["figure"]
