"""Tests for sarsalab.report.plots: the figures' content, not only that they draw."""

from __future__ import annotations

import ast
import inspect

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PolyCollection
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure

from sarsalab.io import save_figure
from sarsalab.report import plots
from sarsalab.report.plots import Curve, contour_grid, learning_curves, track_trajectory

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
FLOOR = 12.96
UPPER = ["one-step", "standard", "fixed", "summation", "rtdp"]
LOWER = ["one-step", "q-lambda", "fixed-summation", "summation-q-lambda", "modified", "rtdp"]


def _curve(label: str, k: int, n: int = 12, style: str | None = None) -> Curve:
    epochs = np.arange(1, n + 1)
    mean = 13.0 + 2000.0 * np.exp(-epochs / (2.0 + k))
    return Curve(label, mean, 1.5 * mean, style=style)  # sd > mean: band would go negative


@pytest.fixture
def curves() -> list[Curve]:
    labels = list(dict.fromkeys(UPPER + LOWER))
    return [
        _curve(lab, k, style="reference" if lab in ("one-step", "rtdp") else None)
        for k, lab in enumerate(labels)
    ]


def _legend_texts(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


def _floor_label() -> str:
    return f"optimal (value iteration): {FLOOR:.2f}"


# ---------------------------------------------------------------- Curve


def test_curve_defaults_and_validation():
    c = Curve("a", [3, 2, 1], [0.1, 0.2, 0.3])
    assert c.mean.dtype == float and c.sd.dtype == float
    np.testing.assert_array_equal(c.x, [1, 2, 3])
    np.testing.assert_array_equal(Curve("b", [1, 2], [0, 0], x=[20, 40]).x, [20, 40])
    with pytest.raises(ValueError):
        Curve("bad", [1, 2, 3], [1, 2])
    with pytest.raises(ValueError):
        Curve("bad", [1, 2, 3], [1, 2, 3], x=[1, 2])
    with pytest.raises(ValueError):
        Curve("bad", [1, 2], [1, 2], style="fancy")


# ---------------------------------------------------------------- learning_curves


def test_learning_curves_single_panel(curves, tmp_path):
    chosen = curves[:4]
    fig = learning_curves(chosen, title="small track", floor=FLOOR)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 1
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    assert ax.get_title() == "small track"
    assert ax.get_xlabel() == "epoch (20 trials)" and ax.get_ylabel() == "mean steps per trial"
    assert len(ax.lines) == len(chosen) + 1
    for line, c in zip(ax.lines, chosen, strict=False):
        assert line.get_label() == c.label
        np.testing.assert_array_equal(line.get_xdata(), np.arange(1, c.mean.size + 1))
        np.testing.assert_array_equal(line.get_ydata(), c.mean)
    floor_line = ax.lines[-1]
    np.testing.assert_array_equal(floor_line.get_ydata(), [FLOOR, FLOOR])
    assert floor_line.get_linestyle() == ":"
    assert to_rgba(floor_line.get_color()) == to_rgba("black")
    assert floor_line.get_label() == "optimal (value iteration): 12.96"
    assert _legend_texts(ax) == [c.label for c in chosen] + [_floor_label()]
    # one sd band per curve, clipped to stay positive on the log axis
    bands = [col for col in ax.collections if isinstance(col, PolyCollection)]
    assert len(bands) == len(chosen)
    for band, c in zip(bands, chosen, strict=True):
        ys = band.get_paths()[0].vertices[:, 1]
        assert ys.min() > 0
        assert ys.max() == pytest.approx((c.mean + c.sd).max())
    colours = [to_rgba(line.get_color()) for line in ax.lines[:-1]]
    assert len(set(colours)) == len(colours)

    path = save_figure(fig, tmp_path / "lc.png")
    data = path.read_bytes()
    assert data.startswith(PNG_SIGNATURE) and len(data) > 10_000


def test_learning_curves_linear_band_and_no_floor():
    c = Curve("a", [10.0, 5.0, 2.0], [1.0, 1.0, 3.0], x=[20, 40, 60])
    fig = learning_curves([c], title="t", logy=False, ylabel="y", xlabel="x")
    ax = fig.axes[0]
    assert ax.get_yscale() == "linear"
    assert len(ax.lines) == 1  # no floor line
    np.testing.assert_array_equal(ax.lines[0].get_xdata(), [20, 40, 60])
    band = ax.collections[0].get_paths()[0].vertices
    assert band[:, 1].min() == pytest.approx(-1.0)  # mean - sd, unclipped
    assert band[:, 1].max() == pytest.approx(11.0)
    assert ax.get_xlabel() == "x" and ax.get_ylabel() == "y"


def test_learning_curves_panels(curves):
    fig = learning_curves(curves, title="Figure 2.x", floor=FLOOR, panels=[UPPER, LOWER])
    assert len(fig.axes) == 2
    by_label = {c.label: c for c in curves}
    colour_of: dict[str, tuple] = {}
    for ax, group in zip(fig.axes, [UPPER, LOWER], strict=True):
        assert ax.get_yscale() == "log"
        assert len(ax.lines) == len(group) + 1
        assert _legend_texts(ax) == group + [_floor_label()]
        np.testing.assert_array_equal(ax.lines[-1].get_ydata(), [FLOOR, FLOOR])
        for line, lab in zip(ax.lines, group, strict=False):
            np.testing.assert_array_equal(line.get_ydata(), by_label[lab].mean)
            rgba = to_rgba(line.get_color())
            assert colour_of.setdefault(lab, rgba) == rgba  # same colour in every panel
        panel_colours = [to_rgba(line.get_color()) for line in ax.lines[:-1]]
        assert len(set(panel_colours)) == len(panel_colours)
    assert fig.axes[-1].get_xlabel() == "epoch (20 trials)"
    # reference curves dashed, the others solid
    styles = {line.get_label(): line.get_linestyle() for line in fig.axes[0].lines[:-1]}
    assert styles["standard"] == "-"
    assert styles["one-step"] != "-" and styles["rtdp"] != "-"


def _extent(artist, renderer):
    return artist.get_window_extent(renderer)


def _overlaps(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_learning_curves_legends_outside_in_a_grid(curves):
    """legend="outside": every legend right of its panel, over no panel and no other
    legend; ncols=2 with three panels: two columns, the empty place left out, and the x
    axis shown on the lowest panel of each column."""
    groups = [UPPER[:2], LOWER[:3], ["rtdp"]]
    names = {"standard": "std"}
    fig = learning_curves(
        curves, title="t", floor=FLOOR, panels=groups, panel_titles=["a", "b", "c"],
        legend="outside", ncols=2, names=names,
    )  # fmt: skip
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    r = canvas.get_renderer()
    assert len(fig.axes) == 3
    frames = [_extent(ax, r) for ax in fig.axes]
    assert len({round(f.x0) for f in frames}) == 2  # two columns
    assert len({round(f.y0) for f in frames}) == 2  # two rows
    legends = [_extent(ax.get_legend(), r) for ax in fig.axes]
    for i, leg in enumerate(legends):
        assert leg.x0 >= frames[i].x1  # right of its own panel
        assert not any(_overlaps(leg, f) for f in frames)
        assert not any(_overlaps(leg, other) for j, other in enumerate(legends) if j != i)
        assert leg.x1 <= fig.bbox.x1 and leg.y0 >= 0  # inside the picture
    # legend texts through `names`; the lines keep the curves' labels
    assert _legend_texts(fig.axes[0]) == ["one-step", "std", _floor_label()]
    assert [line.get_label() for line in fig.axes[0].lines[:2]] == ["one-step", "standard"]
    # the x axis on the lowest panel of each column: panel 2 (below 0) and panel 1 (its
    # column's last row is empty)
    assert [ax.get_xlabel() for ax in fig.axes] == ["", "epoch (20 trials)", "epoch (20 trials)"]
    shown = [any(t.get_visible() and t.get_text() for t in ax.get_xticklabels())
             for ax in fig.axes]  # fmt: skip
    assert shown == [False, True, True]
    assert [ax.get_ylabel() for ax in fig.axes] == [
        "mean steps per trial",
        "",
        "mean steps per trial",
    ]
    with pytest.raises(ValueError, match="legend"):
        learning_curves(curves, title="t", legend="below")
    with pytest.raises(ValueError, match="ncols"):
        learning_curves(curves, title="t", ncols=0)


def test_learning_curves_rejects_bad_input(curves):
    with pytest.raises(ValueError, match="no-such-rule"):
        learning_curves(curves, title="t", panels=[["standard", "no-such-rule"]])
    with pytest.raises(ValueError, match="duplicate"):
        learning_curves([curves[0], curves[0]], title="t")
    with pytest.raises(ValueError):
        learning_curves([], title="t")


def test_plots_do_not_import_pyplot():
    imported = set()
    for node in ast.walk(ast.parse(inspect.getsource(plots))):
        if isinstance(node, ast.Import):
            imported |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            imported |= {f"{node.module}.{alias.name}" for alias in node.names}
    assert "matplotlib.figure.Figure" in imported
    assert not any("pyplot" in name for name in imported)


# ---------------------------------------------------------------- track_trajectory

GRID = np.array(
    [
        [0, 0, 0, 3, 3],
        [0, 1, 1, 1, 1],
        [1, 1, 1, 1, 0],
        [2, 2, 1, 0, 0],
    ],
    dtype=np.int8,
)
TRAJ = np.array([[0, 3], [1, 2], [2, 1], [4, 2], [1, 3], [1, 2], [2, 1], [3, 0]])


def test_track_trajectory_image_and_path(tmp_path):
    fig = track_trajectory(GRID, TRAJ, title="tiny")
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    assert ax.get_title() == "tiny"
    img = ax.images[0]
    np.testing.assert_array_equal(np.asarray(img.get_array()), GRID)
    # cell (c, r) centred at (c, r), y inverted like the file
    assert img.get_extent() == pytest.approx([-0.5, 4.5, 3.5, -0.5])
    assert ax.yaxis_inverted()
    assert ax.get_aspect() == 1.0
    assert len(ax.get_xticks()) == 0 and len(ax.get_yticks()) == 0
    # four kinds of cell, four distinct colours; off track darker than track
    rgba = {code: img.cmap(img.norm(code)) for code in range(4)}
    assert len(set(rgba.values())) == 4

    def lum(c):
        return 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2]

    assert lum(rgba[0]) < 0.4 < 0.8 < lum(rgba[1])
    # the path: one polyline through every position, with markers
    assert len(ax.lines) == 1
    line = ax.lines[0]
    np.testing.assert_array_equal(line.get_xdata(), TRAJ[:, 0])
    np.testing.assert_array_equal(line.get_ydata(), TRAJ[:, 1])
    assert line.get_marker() not in (None, "", "None")
    # distinct start and end markers at the first and last positions
    offsets = [tuple(col.get_offsets()[0]) for col in ax.collections]
    assert tuple(TRAJ[0]) in offsets and tuple(TRAJ[-1]) in offsets

    data = save_figure(fig, tmp_path / "track.png").read_bytes()
    assert data.startswith(PNG_SIGNATURE) and len(data) > 2_000


def test_track_trajectory_breaks_split_the_path():
    fig = track_trajectory(GRID, TRAJ, title="restart", breaks=[4])
    lines = fig.axes[0].lines
    assert len(lines) == 2
    np.testing.assert_array_equal(
        np.column_stack([lines[0].get_xdata(), lines[0].get_ydata()]), TRAJ[:4]
    )
    np.testing.assert_array_equal(
        np.column_stack([lines[1].get_xdata(), lines[1].get_ydata()]), TRAJ[4:]
    )
    fig = track_trajectory(GRID, TRAJ, title="two", breaks=[6, 2])
    assert [len(line.get_xdata()) for line in fig.axes[0].lines] == [2, 4, 2]
    for bad in ([0], [len(TRAJ)], [-1]):
        with pytest.raises(ValueError):
            track_trajectory(GRID, TRAJ, title="bad", breaks=bad)


def test_track_trajectory_custom_cell_codes_keep_colours():
    remap = {"off": 9, "track": 4, "start": 7, "finish": -1}
    lookup = np.array([remap["off"], remap["track"], remap["start"], remap["finish"]])
    grid2 = lookup[GRID]
    img1 = track_trajectory(GRID, TRAJ, title="a").axes[0].images[0]
    img2 = track_trajectory(grid2, TRAJ, title="b", cell_codes=remap).axes[0].images[0]
    np.testing.assert_array_equal(np.asarray(img2.get_array()), grid2)
    np.testing.assert_allclose(img1.cmap(img1.norm(GRID)), img2.cmap(img2.norm(grid2)))
    with pytest.raises(ValueError):
        track_trajectory(GRID + 5, TRAJ, title="stray codes")
    with pytest.raises(ValueError):
        track_trajectory(GRID, TRAJ, title="dup", cell_codes={"start": 1})
    with pytest.raises(ValueError):
        track_trajectory(GRID, TRAJ, title="shape", breaks=None, cell_codes={"grass": 4})


def test_track_trajectory_empty_path_and_bad_shape():
    fig = track_trajectory(GRID, np.empty((0, 2), dtype=int), title="no path")
    assert len(fig.axes[0].lines) == 0
    with pytest.raises(ValueError):
        track_trajectory(GRID, np.arange(6), title="bad")


# ---------------------------------------------------------------- contour_grid


def _pixel(fig: Figure, canvas: FigureCanvasAgg, ax, x: float, y: float) -> tuple:
    px, py = ax.transData.transform((x, y))
    buf = np.asarray(canvas.buffer_rgba())
    return tuple(buf[int(round(buf.shape[0] - py)), int(round(px))])


def test_contour_grid_annotations_and_orientation(tmp_path):
    etas = [0.1, 0.5, 0.9]
    lambdas = [0.0, 0.3, 0.6, 0.9]
    # value depends on eta only (rows of `values` are etas)
    values = np.repeat(np.array([[10.0], [20.0], [30.0]]), len(lambdas), axis=1)
    values[1, 2] = 21.5
    fig = contour_grid(values, etas, lambdas, title="grid", label="steps")
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 2  # contour axes + colour bar
    ax = fig.axes[0]
    assert ax.get_title() == "grid"
    assert fig.axes[1].get_ylabel() == "steps"
    texts = {tuple(np.round(t.xy, 9)): t.get_text() for t in ax.texts}
    assert len(texts) == values.size
    for i, eta in enumerate(etas):
        for j, lam in enumerate(lambdas):
            assert texts[(round(eta, 9), round(lam, 9))] == f"{values[i, j]:.3g}"
    # the fill varies along x (η) and not along y (λ)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    left_low = _pixel(fig, canvas, ax, 0.2, 0.15)
    left_high = _pixel(fig, canvas, ax, 0.2, 0.75)
    right_low = _pixel(fig, canvas, ax, 0.8, 0.15)
    assert left_low == left_high
    assert left_low != right_low
    data = save_figure(fig, tmp_path / "c.png").read_bytes()
    assert data.startswith(PNG_SIGNATURE)


ETAS6 = [0.1, 0.5, 1.0, 2.0, 3.0, 4.0]
LAMBDAS6 = [0.0, 0.25, 0.5, 0.75, 0.85, 1.0]
PAYOFF_LEVELS = [0.95, 0.96, 0.97, 0.98, 0.99, 1.0001]  # chapter 4's, top just above 1


def _payoff_grid() -> np.ndarray:
    eta, lam = np.meshgrid(ETAS6, LAMBDAS6, indexing="ij")
    return 0.999 - 0.01 * eta * lam  # varies with eta and lambda, some cells below 0.95


@pytest.mark.parametrize(
    "levels",
    [PAYOFF_LEVELS, [0.80, 0.84, 0.88, 0.91, 0.93, 0.95, 1.0001]],  # chapter 5's lower ones
)
def test_contour_grid_colour_bar_ticks_are_round(levels):
    fig = contour_grid(_payoff_grid(), ETAS6, LAMBDAS6, title="t", levels=levels)
    FigureCanvasAgg(fig).draw()
    bar = fig.axes[1]
    labels = [t.get_text() for t in bar.get_yticklabels() if t.get_text()]
    assert len(labels) == len(levels)
    assert "1.0001" not in labels and labels[-1] == "1.00"
    for text, level in zip(labels, levels, strict=True):
        assert len(text) <= 4, labels  # "0.95", "1.00", never "1.0001" or "0.9500"
        assert float(text) == pytest.approx(level, abs=0.005)
    np.testing.assert_allclose(bar.get_yticks(), np.round(levels, 2))


def test_contour_grid_value_texts_clear_of_the_axis_lines():
    """Every value text (with its box) lies inside the axes, at least 3 points off each
    axis line: the grid's first and last columns and rows sit on those lines."""
    fig = contour_grid(_payoff_grid(), ETAS6, LAMBDAS6, title="t", levels=PAYOFF_LEVELS)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    ax = fig.axes[0]
    frame = ax.get_window_extent(renderer)
    margin = 3.0 * fig.dpi / 72.0  # 3 points in pixels
    assert len(ax.texts) == len(ETAS6) * len(LAMBDAS6)
    for t in ax.texts:
        box = t.get_bbox_patch().get_window_extent(renderer)
        where = (t.get_text(), t.xy)
        assert box.x0 >= frame.x0 + margin and box.x1 <= frame.x1 - margin, where
        assert box.y0 >= frame.y0 + margin and box.y1 <= frame.y1 - margin, where


def test_contour_grid_nan_and_validation():
    values = np.arange(6, dtype=float).reshape(2, 3)
    values[0, 1] = np.nan
    fig = contour_grid(values, [1.0, 2.0], [0.0, 0.5, 1.0], title="t", levels=5)
    assert sorted(t.get_text() for t in fig.axes[0].texts) == sorted(
        ["0", "n/a", "2", "3", "4", "5"]
    )
    with pytest.raises(ValueError):
        contour_grid(values.T, [1.0, 2.0], [0.0, 0.5, 1.0], title="transposed")
    with pytest.raises(ValueError):
        contour_grid(np.zeros((1, 3)), [1.0], [0.0, 0.5, 1.0], title="one eta")
    with pytest.raises(ValueError):
        contour_grid(np.full((2, 2), np.nan), [1.0, 2.0], [0.0, 1.0], title="all nan")


# ---------------------------------------------------------------- greedy paths as drawn


def _check_moves_agree_with_states(track, ev, d):
    """Every recorded move ends where the next state stands, or in a crash (then a break)."""
    pos = [tuple(p) for p in ev.path[:, :2].tolist()]
    pts = [tuple(p) for p in d.points.tolist()]
    assert len(ev.moves) == len(ev.path)
    assert pts[0] == pos[0]
    assert set(pos) <= set(pts)
    for c in d.crashes:
        x, y = pts[c]
        assert not (0 <= x < track.grid.shape[1] and 0 <= y < track.grid.shape[0]) or (
            track.codes[y, x] == 0
        )
    # a break follows every crash but the last point's, and nothing else
    assert d.breaks == [c + 1 for c in d.crashes if c + 1 < len(pts)]
    for b in d.breaks:
        x, y = pts[b]
        assert track.codes[y, x] == 2  # back on the start line


def test_greedy_trajectory_is_drawn_up_to_the_finish_line(small):
    from sarsalab.envs.racetrack import FINISH
    from sarsalab.learners.tabular import evaluate_greedy
    from sarsalab.report.chapter2 import drawn_path, trajectory_figure
    from sarsalab.solvers import value_iteration

    vi = value_iteration(small)
    ev = evaluate_greedy(small, vi.q, n_trials=21, seed=3)
    assert ev.capped == 0 and len(ev.path) == np.median(ev.steps)
    d = drawn_path(small, ev.path, ev.moves)
    _check_moves_agree_with_states(small, ev, d)
    assert d.finished
    x, y = d.points[-1]
    assert small.codes[y, x] == FINISH  # the final move is drawn, to the finish cell
    assert small.codes[ev.path[-1, 1], ev.path[-1, 0]] != FINISH  # the last state is not
    # the picture's last polyline ends on that finish cell (rows from the top there)
    fig = trajectory_figure(small, ev.path, "vi", moves=ev.moves)
    ax = fig.axes[0]
    last = ax.lines[-1]
    col, row = last.get_xdata()[-1], last.get_ydata()[-1]
    assert small.grid[row, col] == FINISH
    assert (col, row) == (x, small.grid.shape[0] - 1 - y)
    offsets = [tuple(c.get_offsets()[0]) for c in ax.collections]
    assert (col, row) in offsets  # the end marker sits on it
    # without the moves (an old store): the states only, as before
    old = drawn_path(small, ev.path)
    np.testing.assert_array_equal(old.points, ev.path[:, :2])
    assert not old.finished


def test_greedy_trajectory_marks_crashes_and_does_not_join_restarts(tiny):
    from sarsalab.learners.tabular import evaluate_greedy
    from sarsalab.report.chapter2 import drawn_path, trajectory_figure

    q = np.zeros((tiny.n_states, 9))
    q[:, 5] = 1.0  # always accelerate up (a = (0, +1)): the car leaves the grid at the top
    ev = evaluate_greedy(tiny, q, n_trials=3, max_steps=12, seed=0)
    assert ev.capped == 3
    d = drawn_path(tiny, ev.path, ev.moves)
    _check_moves_agree_with_states(tiny, ev, d)
    assert d.crashes and not d.finished
    assert all(d.points[c, 1] >= tiny.grid.shape[0] for c in d.crashes)  # above the grid
    fig = trajectory_figure(tiny, ev.path, "crash", moves=ev.moves)
    ax = fig.axes[0]
    assert len(ax.lines) == len(d.breaks) + 1
    stars = [c for c in ax.collections if c.get_gid() == "crash"]
    assert len(stars) == 1 and len(stars[0].get_offsets()) == len(d.crashes)
    assert "crash (restart)" in _legend_texts(ax)


def test_track_trajectory_rejects_bad_crash_indices():
    with pytest.raises(ValueError):
        track_trajectory(GRID, TRAJ, title="bad", crashes=[len(TRAJ)])
