"""The figures a reader compares with the thesis.

Everything is drawn on a fresh :class:`matplotlib.figure.Figure` (never pyplot, so there is no
global state and no display is needed); save the returned figure with
:func:`sarsalab.io.save_figure`.

- :func:`learning_curves`: mean steps per trial against epoch, ±1 sd bands, optional optimal
  floor line, one panel per label group (the thesis's upper and lower graphs, chapter 2);
- :func:`track_trajectory`: a race track with a car's path drawn over it;
- :func:`contour_grid`: filled contours of a result over an (η, λ) parameter grid;
- :func:`robot_trajectories`: a robot room (walls, obstacles, goal crosses) with paths.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

__all__ = [
    "DEFAULT_CELL_CODES",
    "Curve",
    "contour_grid",
    "learning_curves",
    "robot_trajectories",
    "track_trajectory",
]

#: Race-track cell codes, as in the environment's grid: off track, track, start and finish line.
DEFAULT_CELL_CODES: Mapping[str, int] = {"off": 0, "track": 1, "start": 2, "finish": 3}

_CELL_COLOURS: Mapping[str, str] = {
    "off": "#3a3a3a",  # dark
    "track": "#f4f4f0",  # light
    "start": "#9ecae1",  # shaded blue
    "finish": "#fdae6b",  # shaded orange
}
_CELL_NAMES = {"off": "off track", "track": "track", "start": "start line", "finish": "finish line"}

_REFERENCE_GREYS = ("0.35", "0.55", "0.2", "0.7")
_REFERENCE_DASHES: tuple[Any, ...] = ("--", "-.", (0, (5, 1, 1, 1, 1, 1)), (0, (1, 1)))


def set_title(target: Any, text: str) -> None:
    """``target.set_title`` (an Axes) or ``target.suptitle`` (a Figure), wrapped to its width.

    A long title (an experiment's id and caption, its track and run count) would otherwise
    run off both sides of the picture and lose its start and end.
    """
    if isinstance(target, Figure):
        inches, setter = target.get_figwidth(), target.suptitle
    else:
        fig = target.get_figure()
        inches, setter = target.get_position().width * fig.get_figwidth(), target.set_title
    # about 0.105 inch per character of the default 12-point title font
    setter(textwrap.fill(text, max(20, int(inches / 0.105))))


@dataclass(frozen=True, eq=False)
class Curve:
    """One learning curve: per-epoch mean and standard deviation over independent runs.

    ``x`` defaults to epochs ``1..n``.  ``style="reference"`` marks a reference line (RTDP,
    one-step Q-learning), drawn dashed in grey.  Arrays are converted to float arrays on
    construction; ``mean``, ``sd`` and ``x`` must be 1-D and of equal length.  (``eq=False``:
    curves hold arrays, so they compare and hash by identity.)
    """

    label: str
    mean: np.ndarray
    sd: np.ndarray
    x: np.ndarray | None = None
    style: str | None = None

    def __post_init__(self) -> None:
        mean = np.asarray(self.mean, dtype=float)
        sd = np.asarray(self.sd, dtype=float)
        if mean.ndim != 1 or sd.shape != mean.shape:
            raise ValueError(
                f"curve {self.label!r}: mean and sd must be 1-D of equal length, "
                f"got shapes {mean.shape} and {sd.shape}"
            )
        x = np.arange(1, mean.size + 1, dtype=float) if self.x is None else np.asarray(self.x)
        if x.shape != mean.shape:
            raise ValueError(f"curve {self.label!r}: x has shape {x.shape}, mean {mean.shape}")
        if self.style not in (None, "reference"):
            raise ValueError(f"curve {self.label!r}: unknown style {self.style!r}")
        object.__setattr__(self, "mean", mean)
        object.__setattr__(self, "sd", sd)
        object.__setattr__(self, "x", x)


def _label_colours(curves: Sequence[Curve]) -> dict[str, Any]:
    """Colour per label, fixed by order in ``curves`` so that every panel agrees."""
    from matplotlib import colormaps

    normal = [c.label for c in curves if c.style != "reference"]
    refs = [c.label for c in curves if c.style == "reference"]
    cmap = colormaps["tab10" if len(normal) <= 10 else "tab20"]
    colours: dict[str, Any] = {lab: cmap(i % cmap.N) for i, lab in enumerate(normal)}
    for i, lab in enumerate(refs):
        colours[lab] = _REFERENCE_GREYS[i % len(_REFERENCE_GREYS)]
    return colours


def _reference_dashes(curves: Sequence[Curve]) -> dict[str, Any]:
    refs = [c.label for c in curves if c.style == "reference"]
    return {lab: _REFERENCE_DASHES[i % len(_REFERENCE_DASHES)] for i, lab in enumerate(refs)}


def _band_clip(curves: Sequence[Curve], floor: float | None) -> float:
    """Small positive lower limit for sd bands on a log axis (half the smallest positive value)."""
    values = [c.mean[np.isfinite(c.mean) & (c.mean > 0)] for c in curves]
    if floor is not None and math.isfinite(floor) and floor > 0:
        values.append(np.array([floor]))
    positive = np.concatenate(values) if values else np.empty(0)
    return 0.5 * float(positive.min()) if positive.size else 1e-3


def _legend_inches(texts: Sequence[str]) -> float:
    """About how wide (inches) a "small" legend of ``texts`` beside an axes is: the
    longest text (about 0.065 inch a character) plus the line sample and the padding."""
    return 0.75 + 0.065 * max((len(t) for t in texts), default=0)


def learning_curves(
    curves: Sequence[Curve],
    *,
    title: str,
    floor: float | None = None,
    floor_label: str = "optimal (value iteration)",
    xlabel: str = "epoch (20 trials)",
    ylabel: str = "mean steps per trial",
    logy: bool = True,
    logx: bool = False,
    panels: Sequence[Sequence[str]] | None = None,
    panel_titles: Sequence[str] | None = None,
    legend: str = "inside",
    ncols: int = 1,
    names: Mapping[str, str] | None = None,
) -> Figure:
    """Plot learning curves (mean line and translucent ±1 sd band per curve).

    Args:
        curves: the curves; labels must be unique.  Colours (tab10, in this order; reference
            curves in greys, dashed) are fixed per label, so they agree across panels.
        title: figure title.
        floor: if given, a dotted black horizontal line at this value in every panel, labelled
            ``"<floor_label>: <value>"`` (e.g. the optimal steps per trial from value iteration).
        floor_label: text before the floor value in the legend.
        xlabel, ylabel: axis labels (x label on the bottom panel of each column only; y label
            on the first column only).
        logx: logarithmic x axis (epochs 1, 10, 100, ...).
        logy: logarithmic y axis (default: early trials take thousands of steps, converged
            ones tens); sd bands are then clipped below at a small positive value.
        panels: optional groups of labels, one subplot per group, with a shared x axis; a
            label may appear in several groups.  Default: one panel, all curves.  Unknown
            labels raise :class:`ValueError`.
        panel_titles: optional title per panel (same length as ``panels``).
        legend: ``"inside"``: each panel's legend in its upper right corner (over the axes);
            ``"outside"``: to the right of the panel, outside the axes, so that it hides no
            curve (the figure is widened for it).
        ncols: panels per row: the panels fill a grid of ``ncols`` columns row by row (the
            last row's empty places are left out); 1 stacks them in one column.
        names: optional legend text per label (default: the label itself), e.g. a panel titled
            by a run's name whose legend says only "payoff".

    Returns:
        The figure; ``fig.axes[i]`` is panel ``i``, whose ``lines`` are one line per curve (in
        group order, labelled with the curve's label) followed by the floor line, and whose
        ``collections`` are the sd bands.
    """
    curves = list(curves)
    if not curves:
        raise ValueError("learning_curves needs at least one curve")
    by_label: dict[str, Curve] = {}
    for c in curves:
        if c.label in by_label:
            raise ValueError(f"duplicate curve label {c.label!r}")
        by_label[c.label] = c
    groups = [[c.label for c in curves]] if panels is None else [list(g) for g in panels]
    if not groups:
        raise ValueError("panels must contain at least one group")
    missing = sorted({lab for g in groups for lab in g} - by_label.keys())
    if missing:
        raise ValueError(f"panels name labels with no curve: {missing}")
    if panel_titles is not None and len(panel_titles) != len(groups):
        raise ValueError(f"{len(panel_titles)} panel titles for {len(groups)} panels")
    if legend not in ("inside", "outside"):
        raise ValueError(f"legend must be 'inside' or 'outside', got {legend!r}")
    if isinstance(ncols, bool) or not isinstance(ncols, int) or ncols < 1:
        raise ValueError(f"ncols must be a positive integer, got {ncols!r}")
    names = dict(names or {})

    def shown(lab: str) -> str:
        return names.get(lab, lab)

    colours = _label_colours(curves)
    dashes = _reference_dashes(curves)
    clip = _band_clip(curves, floor) if logy else None

    ncols = min(ncols, len(groups))
    nrows = -(-len(groups) // ncols)
    floor_text = f"{floor_label}: {floor:.2f}" if floor is not None else None
    width = {1: 7.5, 2: 5.0}.get(ncols, 4.2) * ncols
    if legend == "outside":
        texts = [shown(lab) for g in groups for lab in g] + ([floor_text] if floor_text else [])
        width += ncols * _legend_inches(texts)
    height = 1.0 + (3.8 if ncols == 1 else 3.0) * nrows
    fig = Figure(figsize=(width, height), layout="constrained")
    grid = fig.subplots(nrows, ncols, sharex=True, squeeze=False)
    for ax in grid.ravel()[len(groups) :]:
        fig.delaxes(ax)
    axes = grid.ravel()[: len(groups)]
    for i, (ax, group) in enumerate(zip(axes, groups, strict=True)):
        for lab in group:
            c = by_label[lab]
            ref = c.style == "reference"
            lo, hi = c.mean - c.sd, c.mean + c.sd
            if clip is not None:
                lo = np.maximum(lo, clip)
            ax.fill_between(
                c.x, lo, hi, color=colours[lab], alpha=0.12 if ref else 0.2, linewidth=0
            )
            ax.plot(
                c.x,
                c.mean,
                color=colours[lab],
                linestyle=dashes.get(lab, "-"),
                linewidth=1.3 if ref else 1.6,
                label=lab,
            )
        if floor is not None:
            ax.axhline(floor, color="black", linestyle=":", linewidth=1.2, label=floor_text)
        if logy:
            ax.set_yscale("log")
        if logx:
            # the rules differ most in the first tens of epochs; a log axis shows those and
            # the flat tail in one picture
            ax.set_xscale("log")
        if i % ncols == 0:
            ax.set_ylabel(ylabel)
        ax.grid(True, which="major", alpha=0.3)
        handles = list(ax.lines)
        texts = [shown(h.get_label()) if h.get_label() in by_label else h.get_label()
                 for h in handles]  # fmt: skip
        if legend == "outside":
            ax.legend(handles, texts, loc="upper left", bbox_to_anchor=(1.02, 1.0),
                      borderaxespad=0.0, fontsize="small")  # fmt: skip
        else:
            ax.legend(handles, texts, loc="upper right", fontsize="small", framealpha=0.9)
        if panel_titles is not None:
            set_title(ax, panel_titles[i])
    for col in range(ncols):  # the lowest panel of each column shows the x axis
        bottom = axes[[j for j in range(len(axes)) if j % ncols == col][-1]]
        bottom.xaxis.set_tick_params(which="both", labelbottom=True)
        bottom.set_xlabel(xlabel)
    if len(groups) == 1 and panel_titles is None:
        set_title(axes[0], title)
    else:
        set_title(fig, title)
    return fig


def _cell_palette(
    grid: np.ndarray, cell_codes: Mapping[str, int] | None
) -> tuple[ListedColormap, BoundaryNorm, list[tuple[int, str]]]:
    codes = dict(DEFAULT_CELL_CODES)
    if cell_codes is not None:
        unknown = set(cell_codes) - codes.keys()
        if unknown:
            raise ValueError(f"unknown cell kinds {sorted(unknown)}; expected {sorted(codes)}")
        codes.update({k: int(v) for k, v in cell_codes.items()})
    if len(set(codes.values())) != len(codes):
        raise ValueError(f"cell codes must be distinct, got {codes}")
    stray = set(np.unique(grid).tolist()) - set(codes.values())
    if stray:
        raise ValueError(f"grid holds codes {sorted(stray)} not in cell codes {codes}")
    order = sorted(codes.items(), key=lambda kv: kv[1])  # (kind, code) by code
    values = [code for _, code in order]
    bounds = [values[0] - 0.5]
    bounds += [(a + b) / 2 for a, b in zip(values[:-1], values[1:], strict=True)]
    bounds += [values[-1] + 0.5]
    cmap = ListedColormap([_CELL_COLOURS[kind] for kind, _ in order])
    norm = BoundaryNorm(bounds, cmap.N)
    return cmap, norm, [(code, kind) for kind, code in order]


def _split_at(points: np.ndarray, breaks: Sequence[int] | None) -> list[np.ndarray]:
    n = len(points)
    cuts = sorted({int(b) for b in breaks}) if breaks else []
    bad = [b for b in cuts if not 1 <= b < n]
    if bad:
        raise ValueError(f"breaks must lie in 1..{n - 1} (trajectory length {n}), got {bad}")
    edges = [0, *cuts, n]
    return [points[a:b] for a, b in zip(edges[:-1], edges[1:], strict=True) if b > a]


def track_trajectory(
    grid: np.ndarray,
    trajectory: np.ndarray,
    *,
    title: str,
    cell_codes: Mapping[str, int] | None = None,
    breaks: Sequence[int] | None = None,
    crashes: Sequence[int] | None = None,
) -> Figure:
    """Draw the race track and a car's path over it.

    Args:
        grid: 2-D integer array, row 0 = top row of the track file; codes (default
            :data:`DEFAULT_CELL_CODES`) 0 off track (dark), 1 track (light), 2 start line and
            3 finish line (two shades).
        trajectory: ``(n, 2)`` integer positions ``(column, row)``, row 0 = top (the grid's
            indexing), the car's successive positions.  Drawn as a line with a marker at every
            position; the start (green square) and end (black cross) are marked distinctly.
        title: axes title.
        cell_codes: override some or all codes, e.g. ``{"start": 5}``; keys ``off``, ``track``,
            ``start``, ``finish``.  Every value in ``grid`` must be one of the codes.
        breaks: indices ``i`` (``1 <= i < n``) where the segment from position ``i - 1`` to
            ``i`` is not drawn, e.g. a restart on the start line after leaving the track; the
            path is then drawn as separate polylines.
        crashes: indices of positions where the car left the track, marked (orange star).

    Returns:
        The figure.  ``fig.axes[0].images[0]`` shows ``grid`` itself (cell ``(c, r)`` centred at
        ``(c, r)``, y inverted so it reads like the file); ``fig.axes[0].lines`` are the path's
        polylines in order (start/end markers are scatter collections).
    """
    grid = np.asarray(grid)
    if grid.ndim != 2 or grid.size == 0:
        raise ValueError(f"grid must be a non-empty 2-D array, got shape {grid.shape}")
    if not np.issubdtype(grid.dtype, np.integer):
        raise ValueError(f"grid must hold integer codes, got dtype {grid.dtype}")
    points = np.asarray(trajectory)
    if points.size == 0:
        points = points.reshape(0, 2)
    if points.ndim != 2 or points.shape[1] != 2:
        raise ValueError(f"trajectory must have shape (n, 2), got {points.shape}")
    cmap, norm, legend_codes = _cell_palette(grid, cell_codes)

    nrows, ncols = grid.shape
    width = min(12.0, max(4.0, 0.28 * ncols + 2.5))
    height = min(12.0, max(3.0, width * nrows / (ncols + 9.0) + 0.8))
    fig = Figure(figsize=(width, height), layout="constrained")
    ax = fig.add_subplot()
    ax.imshow(grid, cmap=cmap, norm=norm, interpolation="nearest", origin="upper")
    # thin cell lines: minor "ticks" at the cell edges, drawn as grid lines, ticks hidden
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_xticks(np.arange(-0.5, ncols, 1.0), minor=True)
    ax.set_yticks(np.arange(-0.5, nrows, 1.0), minor=True)
    ax.grid(which="minor", color="0.6", linewidth=0.3)
    ax.tick_params(
        which="both", length=0, bottom=False, left=False, labelbottom=False, labelleft=False
    )

    path_colour = "#c0392b"
    for seg in _split_at(points, breaks):
        ax.plot(
            seg[:, 0],
            seg[:, 1],
            color=path_colour,
            linewidth=1.4,
            marker="o",
            markersize=3.0,
            gid="trajectory",
        )
    handles: list[Any] = [
        Patch(facecolor=_CELL_COLOURS[kind], edgecolor="0.5", label=_CELL_NAMES[kind])
        for code, kind in legend_codes
        if kind in ("start", "finish") and np.any(grid == code)
    ]
    crash_at = sorted({int(c) for c in crashes}) if crashes else []
    if any(not 0 <= c < len(points) for c in crash_at):
        raise ValueError(f"crashes must lie in 0..{len(points) - 1}, got {crash_at}")
    if len(points):
        ax.scatter(*points[0], s=60, marker="s", color="#2ca02c", edgecolor="black", zorder=3)
        ax.scatter(*points[-1], s=70, marker="X", color="black", zorder=3)
        handles += [
            Line2D([], [], color=path_colour, marker="o", markersize=3.0, label="path"),
            Line2D([], [], linestyle="", marker="s", color="#2ca02c", label="start"),
            Line2D([], [], linestyle="", marker="X", color="black", label="end"),
        ]
    if crash_at:
        ax.scatter(
            points[crash_at, 0],
            points[crash_at, 1],
            s=110,
            marker="*",
            color="#ff7f0e",
            edgecolor="black",
            linewidth=0.5,
            zorder=4,
            gid="crash",
        )
        handles.append(
            Line2D([], [], linestyle="", marker="*", color="#ff7f0e", label="crash (restart)")
        )
    ax.set_xlim(-0.5, ncols - 0.5)
    ax.set_ylim(nrows - 0.5, -0.5)
    if len(points):  # a path may leave the grid (a crash): keep all of it in view
        xmin, ymin = points.min(axis=0)
        xmax, ymax = points.max(axis=0)
        ax.set_xlim(min(-0.5, xmin - 0.5), max(ncols - 0.5, xmax + 0.5))
        ax.set_ylim(max(nrows - 0.5, ymax + 0.5), min(-0.5, ymin - 0.5))
    ax.set_aspect("equal")
    set_title(ax, title)
    if handles:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    return fig


#: how far (points) a contour plot's value texts stand off the axis lines, and the height of
#: one such text (x-small) with its box
_EDGE_PT = 5
_TEXT_PT = 10


def _level_ticks(levels: Sequence[float]) -> tuple[list[float], list[str]] | None:
    """Colour-bar ticks for contour ``levels``: each level rounded to the decimals of the
    smallest step between levels, with that many decimals, so that a top level set just
    above a value the data reach (1.0001, to keep a payoff of 1 inside the top band) reads
    "1.00", not "1.0001".  None for fewer than two levels or a zero step."""
    lv = np.asarray(levels, dtype=float)
    if lv.ndim != 1 or lv.size < 2:
        return None
    step = float(np.min(np.diff(lv)))
    if not math.isfinite(step) or step <= 0:
        return None
    decimals = max(0, -math.floor(math.log10(step) + 1e-6))
    ticks = [round(float(v), decimals) for v in lv]
    return ticks, [f"{t:.{decimals}f}" for t in ticks]


def contour_grid(
    values: np.ndarray,
    etas: Sequence[float],
    lambdas: Sequence[float],
    *,
    title: str,
    levels: int | Sequence[float] | None = None,
    label: str = "",
) -> Figure:
    """Filled contours of a result over a parameter grid, η on x and λ on y.

    Args:
        values: 2-D array of shape ``(len(etas), len(lambdas))``: ``values[i, j]`` is the result
            for ``etas[i]`` and ``lambdas[j]``.  NaN/inf (e.g. diverged runs) are left blank.
        etas, lambdas: the grid's parameter values (each at least two, strictly increasing).
        title: axes title.
        levels: contour levels, as for :meth:`matplotlib.axes.Axes.contourf` (a count or
            the boundaries); default: matplotlib's choice.  Given boundaries are the colour
            bar's ticks, labelled at the decimals of the smallest step between them (a top
            boundary of 1.0001 reads "1.00").
        label: colour-bar label.

    Returns:
        The figure: the contour axes first, then the colour bar's axes.  The contour axes hold
        one text per grid point with its value (``"%.3g"``; ``"n/a"`` for non-finite values),
        each inside the axes, clear of the axis lines.
    """
    z = np.asarray(values, dtype=float)
    x = np.asarray(etas, dtype=float)
    y = np.asarray(lambdas, dtype=float)
    if x.ndim != 1 or y.ndim != 1 or x.size < 2 or y.size < 2:
        raise ValueError("etas and lambdas must be 1-D with at least two values each")
    if np.any(np.diff(x) <= 0) or np.any(np.diff(y) <= 0):
        raise ValueError("etas and lambdas must be strictly increasing")
    if z.shape != (x.size, y.size):
        raise ValueError(
            f"values must have shape (len(etas), len(lambdas)) = {(x.size, y.size)}, got {z.shape}"
        )
    zt = np.ma.masked_invalid(z.T)  # contourf wants Z[row=λ, column=η]
    if zt.count() == 0:
        raise ValueError("values holds no finite number")

    fig = Figure(figsize=(6.5, 5.0), layout="constrained")
    ax = fig.add_subplot()
    xx, yy = np.meshgrid(x, y)
    kwargs: dict[str, Any] = {"cmap": "viridis"}
    if levels is not None:
        kwargs["levels"] = levels
    cs = ax.contourf(xx, yy, zt, **kwargs)
    bar = fig.colorbar(cs, ax=ax, label=label)
    ticks = None if levels is None or np.ndim(levels) == 0 else _level_ticks(levels)
    if ticks is not None:
        bar.set_ticks(ticks[0], labels=ticks[1])
    ax.plot(xx.ravel(), yy.ravel(), linestyle="", marker=".", markersize=2.0, color="black")
    span = float(x[-1] - x[0])
    for j, eta in enumerate(x):
        # a column close to its left neighbour (eta 0.1 and 0.5 on a 0.1-4 axis) puts its
        # texts below the points, so that neighbouring texts do not run into each other
        crowded = j > 0 and (x[j] - x[j - 1]) < 0.15 * span
        for i, lam in enumerate(y):
            v = z[j, i]
            # text just above its point, pushed inwards at the edges so it stays inside the
            # axes: the first and last columns and rows sit on the axis lines, so their texts
            # are moved _EDGE_PT off them (the box of the text clear of the line)
            ha = "left" if j == 0 else "right" if j == x.size - 1 else "center"
            va = "top" if i == y.size - 1 else "bottom"
            if crowded and i > 0:
                va = "top"
            dx = {"left": _EDGE_PT, "right": -_EDGE_PT, "center": 0}[ha]
            dy = _EDGE_PT if i in (0, y.size - 1) else 2
            if crowded and i in (0, y.size - 1):
                dy += _TEXT_PT  # one text-height further, clear of the left column's text
            if va == "top":
                dy = -dy
            ax.annotate(
                f"{v:.3g}" if math.isfinite(v) else "n/a",
                (eta, lam),
                xytext=(dx, dy),
                textcoords="offset points",
                ha=ha,
                va=va,
                fontsize="x-small",
                bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.6},
            )
    ax.set_xlabel("η")
    ax.set_ylabel("λ")
    set_title(ax, title)
    return fig


_PATH_COLOURS = ("#c0392b", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2")


def robot_trajectories(
    size: float,
    paths: Sequence[np.ndarray],
    *,
    title: str,
    segments: np.ndarray | None = None,
    polygons: Sequence[np.ndarray] | None = None,
    circles: np.ndarray | None = None,
    goals: Sequence[Sequence[float]] | np.ndarray = (),
    labels: Sequence[str] | None = None,
    markers: Sequence[str | None] | None = None,
    outcomes: Sequence[str] | None = None,
) -> Figure:
    """Draw a square robot room ``[0, size]^2`` with its obstacles, goal(s) and paths.

    Args:
        size: the room's side (the walls are the square's sides).
        paths: one ``(n, 2)`` or ``(n, 3)`` array per path of successive poses ``(x, y[,
            heading])``; each is a line in its own colour with a circle at its start (an
            arrow along the heading if given) and a small dot at its end.
        title: axes title.
        segments: ``(m, 4)`` obstacle edges ``x1, y1, x2, y2`` (drawn as dark lines).
        polygons: obstacle polygons, ``(k, 2)`` vertex arrays (filled grey; concave allowed).
        circles: ``(c, 3)`` circular obstacles ``x, y, r`` (filled grey).
        goals: goal positions, each drawn as a large cross (several for a moving goal).
        labels: optional legend label per path (e.g. ``"target"``, ``"catcher"``).
        markers: optional marker per path drawn at every pose (e.g. ``"+"`` and ``"x"`` for
            the thesis's target and catcher robots); None draws a plain line.
        outcomes: optional outcome of each path's trial (``"goal"``, ``"crash"``,
            ``"timeout"``), counted in the legend's entry for the end dots; fewer than the
            paths (the catcher: one trial, two robots) are counted as given.

    The legend (``fig.legends[0]``) stands below the room, outside it, and says what the
    marks are: each labelled path, the goal cross, the start circle (with the arrow of the
    start heading when the poses have one) and the end dot, the last pose of the trial:
    where it stopped (goal, crash or time-out).

    Returns:
        The figure; ``fig.axes[0].lines`` are the paths, in order (obstacle edges are a
        line collection, circles and polygons patches).
    """
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Circle, Polygon, Rectangle

    size = float(size)
    if not math.isfinite(size) or size <= 0:
        raise ValueError(f"size must be a positive number, got {size}")
    pts = []
    for i, p in enumerate(paths):
        a = np.asarray(p, dtype=float)
        if a.size == 0:
            a = a.reshape(0, 2)
        if a.ndim != 2 or a.shape[1] not in (2, 3):
            raise ValueError(f"path {i} must have shape (n, 2) or (n, 3), got {a.shape}")
        pts.append(a)
    for name, seq in (("labels", labels), ("markers", markers)):
        if seq is not None and len(seq) != len(pts):
            raise ValueError(f"{len(seq)} {name} for {len(pts)} paths")

    fig = Figure(figsize=(6.0, 6.4), layout="constrained")
    ax = fig.add_subplot()
    ax.add_patch(Rectangle((0, 0), size, size, fill=False, edgecolor="black", linewidth=2.0))
    for poly in polygons or ():
        v = np.asarray(poly, dtype=float)
        ax.add_patch(Polygon(v, closed=True, facecolor="0.75", edgecolor="0.2", linewidth=1.0))
    if segments is not None:
        segs = np.asarray(segments, dtype=float).reshape(-1, 2, 2)
        ax.add_collection(LineCollection(segs, colors="0.2", linewidths=1.5, gid="obstacles"))
    if circles is not None:
        for x, y, r in np.asarray(circles, dtype=float).reshape(-1, 3):
            ax.add_patch(Circle((x, y), r, facecolor="0.75", edgecolor="0.2", linewidth=1.0))
    handles: list[Any] = []
    for i, a in enumerate(pts):
        colour = _PATH_COLOURS[i % len(_PATH_COLOURS)]
        marker = markers[i] if markers is not None else None
        label = labels[i] if labels is not None else None
        (line,) = ax.plot(
            a[:, 0],
            a[:, 1],
            color=colour,
            linewidth=1.2,
            marker=marker or "",
            markersize=4.0,
            label=label,
            gid="path",
        )
        if label is not None:
            handles.append(line)
        if len(a):
            ax.scatter(*a[0, :2], s=36, marker="o", facecolor="white", edgecolor=colour, zorder=3)
            if a.shape[1] == 3:
                h = a[0, 2]
                ax.annotate(
                    "",
                    xy=(a[0, 0] + 1.8 * math.cos(h), a[0, 1] + 1.8 * math.sin(h)),
                    xytext=(a[0, 0], a[0, 1]),
                    arrowprops={"arrowstyle": "->", "color": colour, "linewidth": 1.2},
                )
            ax.scatter(*a[-1, :2], s=12, marker="o", color=colour, zorder=3)
    g = np.asarray(goals, dtype=float).reshape(-1, 2)
    if len(g):
        ax.scatter(g[:, 0], g[:, 1], s=160, marker="x", color="black", linewidths=2.5, zorder=4)
        handles.append(
            Line2D([], [], linestyle="", marker="x", color="black", markersize=10, label="goal")
        )
    drawn = [a for a in pts if len(a)]
    if drawn:
        heading = any(a.shape[1] == 3 for a in drawn)
        handles.append(
            Line2D([], [], linestyle="", marker="o", markersize=6, markerfacecolor="white",
                   markeredgecolor="0.2", label="start" + (" (arrow: heading)" if heading else ""))
        )  # fmt: skip
        handles.append(
            Line2D([], [], linestyle="", marker="o", markersize=3.5, color="0.2",
                   label=_end_label(outcomes))
        )  # fmt: skip
    ax.set_xlim(-0.02 * size, 1.02 * size)
    ax.set_ylim(-0.02 * size, 1.02 * size)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    set_title(ax, title)
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncols=min(3, len(handles)),
                   fontsize="small", frameon=False)  # fmt: skip
    return fig


#: outcomes as the legend names them, in the order it counts them
_OUTCOME_TEXT = {"goal": "goal", "caught": "caught", "crash": "crash", "timeout": "time-out"}


def _end_label(outcomes: Sequence[str] | None) -> str:
    """The legend text of the end dots: the trial's last pose, and how the trials ended
    (``"end of the trial: 3 goal, 1 crash"``) when the outcomes are known."""
    if not outcomes:
        return "end of the trial (goal, crash or time-out)"
    names = [str(o) for o in outcomes]
    order = [*_OUTCOME_TEXT, *sorted(set(names) - _OUTCOME_TEXT.keys())]
    told = ", ".join(f"{names.count(o)} {_OUTCOME_TEXT.get(o, o)}" for o in order if o in names)
    return f"end of the trial: {told}"
