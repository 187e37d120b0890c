"""What a trained robot does as a function of where its goal is (thesis sections 4.4.1 and
4.4.3, fig. 4.10): the greedy action of a chapter-4 controller against the true relative
goal angle.

The goal-angle sensor reads ``psi = mod(phi - theta)`` in ``[0, 2 pi)`` (goal to the left:
``psi`` in ``(0, pi)``); the damaged sensor of section 4.4.1 drops the mod, so its reading
``psi = phi - theta`` lies in ``(-2 pi, 2 pi)``, and a negative reading means the goal is
at ``psi* = psi + 2 pi``, a direction the coding was not designed for.  The true angle is
``psi* = psi mod 2 pi`` (the same arithmetic as the normal sensor's, so a damaged robot's
``psi*`` equals the normal sensor's reading at the same pose bit for bit).  The thesis says
the damaged robots that succeed "keep the goal slightly to the left of the current facing
of the robot at all times", where ``theta < phi`` and the reading is unambiguous.

A reading ``psi < 0`` happens when ``theta > phi``; for a given ``psi*`` that is when
``phi < psi*``, so it is not confined to the goal being on the right: with headings and
goal directions spread evenly, ``P(psi < 0 | psi*)`` is about ``psi* / 2 pi`` (rarely for a
goal just left of ahead, almost always for a goal just right of it).

The states (:func:`angle_samples`):

``"greedy"`` (default)
    every state of greedy runs (no learning, ties at random) of the controller itself in
    ``n_rooms`` new rooms, drawn exactly as :func:`sarsalab.learners.connectionist.
    evaluate_robot` draws them (the EVAL_* streams of ``seed``): the same rooms, the same
    trials, step for step, so the trials' outcomes and lengths are evaluate_robot's.  A
    robot that spins or stands still until the time-out contributes every step of it.
``"uniform"``
    ``poses_per_room`` free poses (the start rule of A.2.1: more than the gap from every
    obstacle's bounding circle and the walls, heading uniform) in each of ``n_rooms`` new
    rooms; the greedy action at each.  The pose distribution does not depend on the
    controller.

:func:`policy_by_angle` bins the samples by ``psi*`` (24 bins of 15 degrees by default)
and gives per bin the counts of each action and the shares of the greedy actions that turn
left / keep the heading / turn right and that move / stay (action ``a = 3 m + k``), for all
samples and, with the damaged sensor only, split by whether the reading was ``psi < 0``.
Its result holds only plain numbers, lists and dicts (empty bins' shares are ``None``), so
:func:`sarsalab.io.write_json` stores it as it is.  :func:`angle_policy` is the two in one
call; :func:`controller_args` unpacks a saved controller; :func:`policy_angle_figure` draws
one or more results side by side.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from numba import njit

from sarsalab import _rng
from sarsalab.approx.mlp import forward
from sarsalab.envs.robot import (
    N_RAW,
    OUTCOME_NAMES,
    R_GOAL_ANGLE,
    RUNNING,
    TIMEOUT,
    RobotWorld,
    free_place,
    move,
    new_body,
    observe,
)
from sarsalab.learners.connectionist import MLPParams, Policy, new_pass
from sarsalab.learners.controller import Controller, learner_of
from sarsalab.learners.robot_core import (
    check_seed,
    evaluation_streams,
    first_room,
    log_outcome,
    new_outcomes,
    select,
    target_for,
)
from sarsalab.report.plots import set_title
from sarsalab.validation import ConfigError, check_choice, check_int

__all__ = [
    "MOVE_NAMES",
    "SOURCES",
    "TURN_NAMES",
    "action_names",
    "angle_policy",
    "angle_samples",
    "controller_args",
    "policy_angle_figure",
    "policy_by_angle",
    "true_angle",
]

#: where the states come from (the module docstring)
SOURCES = ("greedy", "uniform")
#: ``k = a % 3``: turn +15 degrees (left), keep the heading, turn -15 degrees (right)
TURN_NAMES = ("left", "straight", "right")
#: ``m = a // 3``: move d forward, stay
MOVE_NAMES = ("move", "stay")
#: the subsets of the samples :func:`policy_by_angle` reports (the last two: damaged only)
SUBSETS = ("all", "reading_nonneg", "reading_neg")
_TWO_PI = 2.0 * math.pi


class Samples(NamedTuple):
    """Per sampled state ``i``: the raw sensors ``raw[i]`` (five ranges, goal distance, the
    goal-angle reading psi), the pose ``pose[i]`` (x, y, heading), the action values
    ``q[i]``, the greedy action ``action[i]``, the trial (or room) ``trial[i]`` and the
    step within it ``step[i]``."""

    raw: np.ndarray
    pose: np.ndarray
    q: np.ndarray
    action: np.ndarray
    trial: np.ndarray
    step: np.ndarray


def _new_samples(n: int, n_out: int) -> Samples:
    return Samples(np.zeros((n, N_RAW)), np.zeros((n, 3)), np.zeros((n, n_out)),
                   np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64),
                   np.zeros(n, dtype=np.int64))  # fmt: skip


# --------------------------------------------------------------------------------------------
# compiled samplers


@njit(cache=True, inline="always", error_model="numpy")
def _choose_and_keep(world, body, policy, scratch, rng, rec, i, trial, step):
    """The controller's action at ``body``'s pose, as connectionist's evaluation chooses it
    (observe, forward, select at the policy's temperature), kept in row ``i`` of ``rec``."""
    w, n_in, n_hid, n_out, multi, temp = policy
    observe(world, body, scratch.x)
    forward(w, scratch.x, n_in, n_hid, n_out, multi, scratch.hid, scratch.q)
    a = select(temp, scratch.q, rng, scratch.p, n_out)
    for j in range(N_RAW):
        rec.raw[i, j] = body.raw[j]
    for j in range(3):
        rec.pose[i, j] = body.pose[j]
    for j in range(n_out):
        rec.q[i, j] = scratch.q[j]
    rec.action[i] = a
    rec.trial[i] = trial
    rec.step[i] = step
    return a


@njit(cache=True, error_model="numpy", _nrt=False)
def _walks(world, body, target, streams, policy, scratch, max_steps, out, rec):
    """One greedy trial in each of ``len(out.payoff)`` new rooms, the draws in the order of
    connectionist's evaluation (so the same trials); every state into ``rec``, the trials'
    results into ``out``.  Returns the number of states kept."""
    n = 0
    for k in range(out.payoff.shape[0]):
        first_room(world, streams.rooms, body, False, target)
        outcome = TIMEOUT
        steps = max_steps
        for t in range(max_steps):
            a = _choose_and_keep(world, body, policy, scratch, streams.agent, rec, n, k, t)
            n += 1
            o = move(world, body, a, streams.events)
            if o != RUNNING:
                outcome = o
                steps = t + 1
                break
        log_outcome(out, k, world, body, outcome, steps)
    return n


@njit(cache=True, error_model="numpy", _nrt=False)
def _poses(world, body, target, streams, policy, scratch, n_rooms, per_room, rec):
    """``per_room`` free poses (the start rule, heading uniform; rooms stream) in each of
    ``n_rooms`` new rooms, the controller's action at each into ``rec``."""
    n = 0
    for k in range(n_rooms):
        first_room(world, streams.rooms, body, False, target)
        for j in range(per_room):
            free_place(world, streams.rooms, body.pose)
            body.pose[2] = _TWO_PI * _rng.uniform(streams.rooms)
            _choose_and_keep(world, body, policy, scratch, streams.agent, rec, n, k, j)
            n += 1
    return n


# --------------------------------------------------------------------------------------------
# the Python API


def action_names(n_actions: int) -> list[str]:
    """The actions' names in order: ``"left move"``, ``"straight move"``, ... (``a = 3 m +
    k``); three actions (the steering task's forward moves) are ``"left"``, ``"straight"``,
    ``"right"``."""
    if n_actions == 3:
        return list(TURN_NAMES)
    return [f"{TURN_NAMES[a % 3]} {MOVE_NAMES[a // 3]}" for a in range(n_actions)]


def _check_world(world: RobotWorld, params: MLPParams) -> None:
    if not isinstance(world, RobotWorld):
        raise ConfigError("world must be a RobotWorld")
    if not isinstance(params, MLPParams):
        raise ConfigError("params must be an MLPParams (a chapter-4 Q-learner's controller)")
    if world.jump or world.task == "vector":
        raise ConfigError(
            "the angle policy reads the actions as turn and move (a = 3 m + k): a world "
            "with the jump or the vector task has other actions"
        )


def controller_args(controller: Controller) -> tuple[RobotWorld, np.ndarray, MLPParams]:
    """``(world, weights, params)`` of a saved chapter-4 controller
    (:func:`sarsalab.learners.controller.load_controller`), as :func:`angle_samples` and the
    learners' evaluation functions take them."""
    params, _evaluate, _paths = learner_of(controller.params)
    if not isinstance(params, MLPParams):
        raise ConfigError("the angle policy takes chapter 4's Q-learners, not actor-critics")
    return RobotWorld.from_dict(controller.world), controller.weights, params


def angle_samples(
    world: RobotWorld,
    weights: np.ndarray,
    params: MLPParams,
    *,
    source: str = "greedy",
    n_rooms: int = 1000,
    poses_per_room: int = 50,
    max_steps: int | None = None,
    seed: int = 0,
) -> dict[str, Any]:
    """The states a controller meets and its greedy action in each (the module docstring
    says how ``source`` draws them; ``max_steps``, greedy runs only, defaults to the
    world's, ``poses_per_room`` is for ``"uniform"`` only).

    Returns numpy arrays, one row per state: ``psi`` (the sensor's reading), ``psi_star``
    (the true angle ``psi mod 2 pi`` in ``[0, 2 pi)``), ``action``, ``turn`` (``a % 3``: 0
    left, 1 straight, 2 right), ``stay`` (``a // 3 == 1``), ``q`` (the action values),
    ``pose`` (x, y, heading), ``raw`` (the seven raw sensors), ``trial`` (the trial, or
    for ``"uniform"`` the room) and ``step``; and ``source``, ``seed``, ``n_rooms``,
    ``poses_per_room`` (``"uniform"``) or ``max_steps`` (``"greedy"``), ``damaged``,
    ``n_actions`` and ``world`` / ``params`` (their dicts).  Greedy runs add per trial
    ``payoffs``, ``lengths`` and ``outcomes`` (GOAL / CRASH / TIMEOUT codes) and their
    ``evaluation`` counts ``goal``, ``crash``, ``timeout``, as evaluate_robot's.
    """
    _check_world(world, params)
    check_choice("source", source, SOURCES, "sources")
    n_rooms = check_int("n_rooms", n_rooms, 1, 1_000_000)
    seed = check_seed(seed)
    max_steps = world.max_steps if max_steps is None else max_steps
    max_steps = check_int("max_steps", max_steps, 1, 100_000)
    lay = params.layout(world.n_actions)
    w = lay.check_weights(weights)
    policy = Policy(w, int(lay.n_in), int(lay.n_hid), int(lay.n_out), bool(lay.multi), 0.0)
    scratch = new_pass(lay, 1)
    arrays = world.arrays()
    body = new_body()
    target = target_for(arrays, None)
    streams = evaluation_streams(seed)
    res: dict[str, Any] = {"source": source, "seed": seed, "n_rooms": n_rooms}
    if source == "greedy":
        rec = _new_samples(n_rooms * max_steps, lay.n_out)
        out = new_outcomes(n_rooms)
        n = _walks(arrays, body, target, streams, policy, scratch, max_steps, out, rec)
        res["max_steps"] = max_steps
    else:
        per_room = check_int("poses_per_room", poses_per_room, 1, 1_000_000)
        rec = _new_samples(n_rooms * per_room, lay.n_out)
        n = _poses(arrays, body, target, streams, policy, scratch, n_rooms, per_room, rec)
        res["poses_per_room"] = per_room
    psi = rec.raw[:n, R_GOAL_ANGLE].copy()
    action = rec.action[:n].copy()
    res.update(
        psi=psi,
        psi_star=true_angle(psi),
        action=action,
        turn=action % 3,
        stay=action // 3 == 1,
        q=rec.q[:n].copy(),
        pose=rec.pose[:n].copy(),
        raw=rec.raw[:n].copy(),
        trial=rec.trial[:n].copy(),
        step=rec.step[:n].copy(),
        damaged=bool(world.damaged),
        n_actions=int(lay.n_out),
        world=world.to_dict(),
        params=params.to_dict(),
    )
    if source == "greedy":
        res.update(payoffs=out.payoff, lengths=out.steps, outcomes=out.outcome)
        res["evaluation"] = {
            name: int((out.outcome == code).sum())
            for code, name in enumerate(OUTCOME_NAMES)
            if name != "running"
        }
    return res


def true_angle(psi: np.ndarray) -> np.ndarray:
    """``psi* = psi mod 2 pi`` in ``[0, 2 pi)``, by the normal sensor's own arithmetic
    (``psi + 2 pi`` for a negative reading, 0 where that rounds to ``2 pi``)."""
    psi = np.asarray(psi, dtype=np.float64)
    star = np.where(psi < 0.0, psi + _TWO_PI, psi)
    star[star >= _TWO_PI] = 0.0
    return star


def _share(num: np.ndarray, den: np.ndarray) -> list[float | None]:
    return [None if d == 0 else float(x) / float(d) for x, d in zip(num, den, strict=True)]


def _subset(bins: np.ndarray, action: np.ndarray, trial: np.ndarray, n_bins: int,
            n_actions: int) -> dict[str, Any]:  # fmt: skip
    counts = np.zeros((n_bins, n_actions), dtype=np.int64)
    np.add.at(counts, (bins, action), 1)
    count = counts.sum(axis=1)
    turns = np.stack([counts[:, k::3].sum(axis=1) for k in range(3)], axis=1)
    moves = np.stack([counts[:, 3 * m : 3 * m + 3].sum(axis=1) for m in range(2)], axis=1)
    trials = np.zeros(n_bins, dtype=np.int64)
    if len(bins):
        pairs = np.unique(np.stack([bins, trial], axis=1), axis=0)
        np.add.at(trials, pairs[:, 0], 1)
    res: dict[str, Any] = {
        "count": count.tolist(),
        "trials": trials.tolist(),
        "actions": counts.tolist(),
    }
    for k, name in enumerate(TURN_NAMES):
        res[name] = _share(turns[:, k], count)
    for m, name in enumerate(MOVE_NAMES):
        res[name] = _share(moves[:, m], count)
    total = int(count.sum())
    res["total"] = {"count": total, "trials": int(len(np.unique(trial)))}
    for k, name in enumerate(TURN_NAMES):
        res["total"][name] = _share(turns[:, k].sum(keepdims=True), [total])[0]
    for m, name in enumerate(MOVE_NAMES):
        res["total"][name] = _share(moves[:, m].sum(keepdims=True), [total])[0]
    return res


def policy_by_angle(samples: Mapping[str, Any], *, n_bins: int = 24) -> dict[str, Any]:
    """The greedy actions of :func:`angle_samples`'s ``samples`` per bin of the true goal
    angle ``psi*`` (``n_bins`` equal bins of ``[0, 2 pi)``, bin ``b`` holding ``psi*`` in
    ``[b, b + 1) 2 pi / n_bins``).

    Returns a JSON-able dict: ``n_bins``, ``bin_edges_deg`` (``n_bins + 1``),
    ``bin_centres_deg``, ``n_samples``, ``damaged``, ``action_names``, the samples'
    ``source``, ``seed``, ``n_rooms``, ``max_steps`` / ``poses_per_room``, ``world``,
    ``params`` and (greedy runs) ``evaluation``; and ``subsets``: ``"all"`` and, with the
    damaged sensor only, ``"reading_nonneg"`` (``psi >= 0``) and ``"reading_neg"``
    (``psi < 0``), each with per bin ``count``, ``trials`` (distinct trials, or rooms for
    uniform poses, with a sample in the bin), ``actions`` (``n_bins`` rows of per-action
    counts), the shares ``left``, ``straight``, ``right``, ``move``, ``stay`` (``None`` for
    an empty bin) and ``total`` (the same over every bin).  The damaged sensor also gives
    ``reading_neg_share``, per bin the share of samples whose reading was ``psi < 0``.
    """
    n_bins = check_int("n_bins", n_bins, 1, 3600)
    psi = np.asarray(samples["psi"], dtype=np.float64)
    star = true_angle(psi)
    action = np.asarray(samples["action"], dtype=np.int64)
    trial = np.asarray(samples["trial"], dtype=np.int64)
    n_actions = int(samples["n_actions"])
    if not (len(action) == len(psi) == len(trial)):
        raise ConfigError("samples: psi, action and trial must have one row per sample")
    if len(action) and (action.min() < 0 or action.max() >= n_actions):
        raise ConfigError(f"samples: actions must lie in [0, {n_actions - 1}]")
    edges = np.linspace(0.0, _TWO_PI, n_bins + 1)
    bins = np.clip(np.searchsorted(edges, star, side="right") - 1, 0, n_bins - 1)
    damaged = bool(samples["damaged"])
    if not damaged and (psi < 0.0).any():
        raise ConfigError("samples: a normal sensor never reads psi < 0")
    res: dict[str, Any] = {
        "n_bins": n_bins,
        "bin_edges_deg": np.degrees(edges).tolist(),
        "bin_centres_deg": np.degrees(0.5 * (edges[:-1] + edges[1:])).tolist(),
        "n_samples": int(len(psi)),
        "damaged": damaged,
        "action_names": action_names(n_actions),
    }
    for key in ("source", "seed", "n_rooms", "max_steps", "poses_per_room", "world", "params",
                "evaluation"):  # fmt: skip
        if key in samples:
            res[key] = samples[key]
    subsets = {"all": _subset(bins, action, trial, n_bins, n_actions)}
    if damaged:
        neg = psi < 0.0
        subsets["reading_nonneg"] = _subset(bins[~neg], action[~neg], trial[~neg], n_bins,
                                            n_actions)  # fmt: skip
        subsets["reading_neg"] = _subset(bins[neg], action[neg], trial[neg], n_bins, n_actions)
        res["reading_neg_share"] = _share(
            np.asarray(subsets["reading_neg"]["count"]), np.asarray(subsets["all"]["count"])
        )
    res["subsets"] = subsets
    return res


def angle_policy(
    world: RobotWorld,
    weights: np.ndarray,
    params: MLPParams,
    *,
    n_bins: int = 24,
    source: str = "greedy",
    n_rooms: int = 1000,
    poses_per_room: int = 50,
    max_steps: int | None = None,
    seed: int = 0,
) -> dict[str, Any]:
    """:func:`policy_by_angle` of :func:`angle_samples` (the arguments are theirs)."""
    samples = angle_samples(
        world, weights, params, source=source, n_rooms=n_rooms,
        poses_per_room=poses_per_room, max_steps=max_steps, seed=seed,
    )  # fmt: skip
    return policy_by_angle(samples, n_bins=n_bins)


# --------------------------------------------------------------------------------------------
# the figure

#: per action ``a = 3 m + k``: the turn's colour (left blue, straight grey, right orange),
#: the stay actions lighter and hatched
_TURN_COLOURS = ("#1f77b4", "#7f7f7f", "#ff7f0e")
_STAY_COLOURS = ("#aec7e8", "#c7c7c7", "#ffbb78")
_LEFT_SHADE = "#d6e6f4"
_RIGHT_SHADE = "#fde3cc"
_SUBSET_TITLES = {
    "all": "all readings",
    "reading_nonneg": "ψ ≥ 0 (ψ* = ψ)",
    "reading_neg": "ψ < 0 (ψ* = ψ + 2π)",
}


def _floats(values: Sequence[float | None]) -> np.ndarray:
    return np.array([np.nan if v is None else float(v) for v in values], dtype=float)


def _panels(results: Sequence[tuple[str, Mapping[str, Any]]]) -> list[tuple[str, Mapping, str]]:
    out = []
    for label, res in results:
        for key in SUBSETS:
            if key in res["subsets"]:
                out.append((label, res, key))
    return out


def policy_angle_figure(
    results: Mapping[str, Mapping[str, Any]] | Sequence[tuple[str, Mapping[str, Any]]],
    *,
    title: str | None = None,
    ncols: int = 2,
) -> Figure:
    """The greedy action shares against the true goal angle ``psi*`` of one or more
    :func:`policy_by_angle` results (e.g. ``{"normal": ..., "damaged": ...}``).

    One panel per result for all its samples and, for a damaged sensor, one each for the
    readings ``psi >= 0`` and ``psi < 0``, in a grid of ``ncols`` columns.  Each panel
    stacks, per bin, the shares of the actions (turn left blue, straight grey, right
    orange; the stay actions lighter and hatched, moving ones solid), with the bin's sample
    count on the right axis (dark line) and, in a strip above the bars, ``psi*`` in
    ``(0, pi)`` (the goal on the left) and ``(pi, 2 pi)`` (on the right); a damaged
    result's "all readings" panel adds the share of readings ``psi < 0`` (dashed black),
    where the damaged sensor codes the goal outside the range its coding was designed for
    (mostly, not only, the goal on the right: the module docstring).  ``title`` defaults
    to one naming the source of the samples.

    Returns the figure; ``fig.axes[i]`` for ``i`` below the number of panels is panel
    ``i`` (its ``containers`` the bar stacks, one per action), the count axes follow.
    """
    items = list(results.items()) if isinstance(results, Mapping) else list(results)
    if not items:
        raise ValueError("policy_angle_figure needs at least one result")
    if isinstance(ncols, bool) or not isinstance(ncols, int) or ncols < 1:
        raise ValueError(f"ncols must be a positive integer, got {ncols!r}")
    panels = _panels(items)
    ncols = min(ncols, len(panels))
    nrows = math.ceil(len(panels) / ncols)
    fig = Figure(figsize=(5.6 * ncols, 3.4 * nrows + 1.2), layout="constrained")
    axes = [fig.add_subplot(nrows, ncols, i + 1) for i in range(len(panels))]
    n_actions = max(len(res["action_names"]) for _, res, _ in panels)
    for ax, (label, res, key) in zip(axes, panels, strict=True):
        sub = res["subsets"][key]
        edges = np.asarray(res["bin_edges_deg"], dtype=float)
        left, width = edges[:-1], np.diff(edges)
        count = np.asarray(sub["count"], dtype=float)
        acts = np.asarray(sub["actions"], dtype=float).reshape(len(count), -1)
        with np.errstate(invalid="ignore", divide="ignore"):
            shares = np.where(count[:, None] > 0, acts / np.maximum(count[:, None], 1), 0.0)
        bottom = np.zeros(len(count))
        for a, name in enumerate(res["action_names"]):
            k, m = a % 3, a // 3
            ax.bar(left, shares[:, a], width, bottom=bottom, align="edge", label=name,
                   color=(_TURN_COLOURS if m == 0 else _STAY_COLOURS)[k],
                   hatch=None if m == 0 else "//", edgecolor="white", linewidth=0.4,
                   zorder=2)  # fmt: skip
            bottom += shares[:, a]
        if key == "all" and "reading_neg_share" in res:
            centres = np.asarray(res["bin_centres_deg"], dtype=float)
            ax.plot(centres, _floats(res["reading_neg_share"]), color="black", linestyle="--",
                    marker=".", linewidth=1.2, zorder=4, gid="reading_neg_share")  # fmt: skip
        # the sides above the bars: psi* in (0, pi) the goal on the left, (pi, 2 pi) the right
        for lo, hi, colour, text in (
            (0.0, 180.0, _LEFT_SHADE, "goal to the left"),
            (180.0, 360.0, _RIGHT_SHADE, "goal to the right"),
        ):
            ax.fill_between([lo, hi], 1.015, 1.085, color=colour, linewidth=0, gid=text)
            ax.text(0.5 * (lo + hi), 1.05, text, ha="center", va="center", fontsize="x-small")
        twin = ax.twinx()  # drawn over the bars
        twin.step(edges, np.append(count, count[-1]), where="post", color="0.1",
                  linewidth=1.1, gid="count")  # fmt: skip
        twin.set_ylim(0, max(1.0, 1.1 * float(count.max(initial=0))) * 1.085)
        twin.set_ylabel("samples per bin (line)", color="0.1", fontsize="small")
        twin.tick_params(axis="y", labelsize="small")
        ax.set_xlim(0.0, 360.0)
        ax.set_ylim(0.0, 1.085)
        ax.set_yticks(np.linspace(0.0, 1.0, 6))
        ax.set_xticks(np.arange(0, 361, 45))
        ax.set_xlabel("true goal angle ψ* (degrees; 90 left, 180 behind, 270 right)")
        ax.set_ylabel("share of greedy actions")
        total = sub["total"]
        set_title(ax, f"{label}, {_SUBSET_TITLES[key]}: n = {total['count']}")
    handles: list[Any] = [
        Patch(facecolor=(_TURN_COLOURS if a // 3 == 0 else _STAY_COLOURS)[a % 3],
              hatch=None if a // 3 == 0 else "//", edgecolor="white", label=name)
        for a, name in enumerate(action_names(n_actions))
    ]  # fmt: skip
    handles.append(Line2D([], [], color="0.1", linewidth=1.1,
                          label="samples per bin (right axis)"))  # fmt: skip
    if any("reading_neg_share" in res for _, res in items):
        handles.append(Line2D([], [], color="black", linestyle="--", marker=".",
                              label="share of readings ψ < 0 (damaged sensor)"))  # fmt: skip
    fig.legend(handles=handles, loc="outside lower center", ncols=min(5, len(handles)),
               fontsize="small", frameon=False)  # fmt: skip
    if title is None:
        first = items[0][1]
        if first.get("source") == "uniform":
            where = (f"{first.get('poses_per_room')} uniform free poses in each of "
                     f"{first.get('n_rooms')} new rooms")  # fmt: skip
        else:
            where = f"every state of greedy runs in {first.get('n_rooms')} new rooms"
        title = (f"Greedy action against the true goal angle ψ* ({where}; "
                 f"{360.0 / first['n_bins']:g}° bins)")  # fmt: skip
    set_title(fig, title)
    return fig
