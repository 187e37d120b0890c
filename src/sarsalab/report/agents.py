"""Pictures of a saved step-wise agent (``sarsalab show agent.npz``, issue 13 §5).

- :func:`moving_mean`: the mean return of the last ``window`` episodes, per episode;
- :func:`learning_curve_figure`: return per episode (thin) and its moving mean (thick), with
  the environment's "solved" threshold dashed where it has one;
- :func:`cost_to_go_grid` and :func:`cost_to_go_figure`: mountain car's greedy
  cost-to-go ``-max_a Q(x, a)`` over position and velocity, as the 3-D surface of Sutton &
  Barto's figure 10.1, with a colour bar;
- :func:`describe_agent`: the rule, approximator and trace of a saved agent, in words.

Figures are fresh :class:`matplotlib.figure.Figure` objects (no pyplot); save them with
:func:`sarsalab.io.save_figure`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from sarsalab import criteria
from sarsalab.report.plots import set_title

__all__ = [
    "MOUNTAIN_CAR_GRID",
    "cost_to_go_figure",
    "cost_to_go_grid",
    "describe_agent",
    "learning_curve_figure",
    "moving_mean",
]

#: mountain car's state space as figure 10.1 draws it: position, velocity and points per axis
MOUNTAIN_CAR_GRID = {"position": (-1.2, 0.6), "velocity": (-0.07, 0.07), "points": 60}


def moving_mean(returns: Sequence[float], window: int = 100) -> np.ndarray:
    """Per episode ``e`` (from 1), the mean return of episodes ``max(1, e - window + 1)..e``:
    the last ``window`` episodes, fewer at the start."""
    return criteria.window_means(returns, window, partial=True)


def describe_agent(config: dict) -> str:
    """``"modified, 8 tilings of 8x8 tiles (hashed 4096), replacing traces, λ 0.9"``-style
    words for an agent file's config (:func:`sarsalab.agents.io.load_agent`)."""
    a, f = config.get("agent", {}), config.get("features", {})
    kind = f.get("kind")
    if kind == "tiles":
        tiles = "x".join(str(t) for t in f.get("tiles", []))
        hashed = f.get("hashed_size")
        approx = f"{f.get('n_tilings')} tilings of {tiles} tiles"
        if hashed:
            approx += f" (hashed {hashed})"
    elif kind == "grid":
        approx = "grid table " + "x".join(str(b) for b in f.get("bins", []))
    elif kind == "table":
        approx = f"table of {f.get('n')} states"
    elif kind == "rbf":
        approx = "RBF " + "x".join(str(c) for c in f.get("centers", []))
    elif kind in ("scaled", "coarse"):
        # a Q-agent's networks are separate or one shared (architecture); chapter 5's
        # actor-critic has its own (the learner says which), with no such field
        arch = f" ({a['architecture']})" if "architecture" in a else ""
        approx = (
            f"MLP, {a.get('hidden')} hidden{arch}, "
            f"{'scaled' if kind == 'scaled' else 'coarse-coded'} inputs"
        )
    else:
        approx = str(kind)
    trace = a.get("trace") or ("accumulating" if config.get("learner") == "mlp" else None)
    parts = [str(a.get("rule", a.get("learner", "?"))), approx]
    if trace:
        parts.append(f"{trace} traces")
    if "lam" in a:
        parts.append(f"λ {a['lam']:g}")
    return ", ".join(parts)


def learning_curve_figure(
    returns: Sequence[float],
    *,
    title: str,
    threshold: float | None = None,
    window: int = 100,
) -> Figure:
    """Return per training episode (thin) and the mean of the last ``window`` episodes
    (thick; fewer at the start), with ``threshold`` (the environment's "solved" mean
    return) as a dashed line if given.  The legend sits outside the axes, below them, so
    that it covers no curve.

    Returns:
        The figure; its one axes holds the lines return, moving mean and (if any) the
        threshold, in that order.
    """
    r = np.asarray(returns, dtype=np.float64)
    if r.ndim != 1 or r.size == 0:
        raise ValueError("learning_curve_figure needs at least one episode's return")
    x = np.arange(1, r.size + 1)
    fig = Figure(figsize=(7.5, 4.8), layout="constrained")
    ax = fig.add_subplot()
    ax.plot(x, r, color="#1f77b4", linewidth=0.6, alpha=0.55, label="return of the episode")
    ax.plot(x, moving_mean(r, window), color="#1f77b4", linewidth=2.2,
            label=f"mean of the last {window} episodes (fewer at the start)")  # fmt: skip
    if threshold is not None:
        ax.axhline(threshold, color="black", linestyle="--", linewidth=1.2,
                   label=f"solved: mean of {window} ≥ {threshold:g}")  # fmt: skip
    ax.set_xlabel("training episode")
    ax.set_ylabel("return")
    ax.set_xlim(0.5, r.size + 0.5)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # episodes, also when a handful
    ax.grid(True, alpha=0.3)
    # below the axes: a curve can run anywhere inside them
    fig.legend(loc="outside lower center", ncols=3 if threshold is not None else 2,
               fontsize="small", frameon=False)  # fmt: skip
    set_title(ax, title)
    return fig


def cost_to_go_grid(
    agent, *, position=MOUNTAIN_CAR_GRID["position"], velocity=MOUNTAIN_CAR_GRID["velocity"],
    points: int = MOUNTAIN_CAR_GRID["points"],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """``(xs, vs, cost)``: ``points`` positions and velocities spaced evenly over the
    ranges (ends included) and ``cost[i, j] = -max_a Q((xs[i], vs[j]), a)`` from
    ``agent.values``."""
    xs = np.linspace(position[0], position[1], points)
    vs = np.linspace(velocity[0], velocity[1], points)
    cost = np.empty((points, points))
    obs = np.empty(2)
    for i, x in enumerate(xs):
        obs[0] = x
        for j, v in enumerate(vs):
            obs[1] = v
            cost[i, j] = -float(np.max(agent.values(obs)))
    return xs, vs, cost


def cost_to_go_figure(xs: np.ndarray, vs: np.ndarray, cost: np.ndarray, *, title: str) -> Figure:
    """The cost-to-go ``cost[i, j]`` over position ``xs[i]`` and velocity ``vs[j]`` as a 3-D
    surface (Sutton & Barto's figure 10.1 draws it so), coloured by height, with a colour
    bar.

    Returns:
        The figure: the 3-D axes first, then the colour bar's axes.
    """
    xx, vv = np.meshgrid(xs, vs, indexing="ij")
    fig = Figure(figsize=(7.5, 5.6), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    # every grid cell a patch: matplotlib's default down-sampling (50 of the 60 rows) mixes
    # patch sizes, whose padding it projects uninitialised (matplotlib#32272: spurious
    # "overflow encountered in dot" warnings)
    surf = ax.plot_surface(xx, vv, cost, rstride=1, cstride=1, cmap="viridis", linewidth=0,
                           antialiased=True)  # fmt: skip
    fig.colorbar(surf, ax=ax, label="cost-to-go  −max_a Q(x, a)", shrink=0.7, pad=0.08)
    ax.set_xlabel("position")
    ax.set_ylabel("velocity")
    ax.set_zlabel("cost-to-go")
    ax.view_init(elev=30, azim=-120)
    ax.tick_params(labelsize="x-small")
    set_title(fig, title)
    return fig
