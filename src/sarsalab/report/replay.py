"""The replay viewer: ``sarsalab show FILE --html replay.html`` (issue 14 §2).

One self-contained HTML page (no network access; it opens from disk) that replays, on a
canvas, what a saved controller does:

* a robot controller of chapter 4 or 5 (``sarsalab train robot --save``): greedy runs in
  a choice of rooms (room ``i`` is the first room of the evaluation stream of seed
  ``seed + i``, the room ``sarsalab show FILE --seed seed+i --out x.png`` draws) from a
  choice of start poses, each step's pose, the five range rays and what they read, the
  goal distance and angle, the step's turn and move, and the outcome; for the catcher
  (``--target-speed``) both robots and the goal the target heads for;
* a race-track table (``sarsalab train --save``): greedy runs (slip on) from a choice of
  start cells on the track grid, each step's position and velocity, the acceleration
  chosen and the one applied, restarts and the finish (their data, and the table's file,
  are :mod:`sarsalab.report.track_replay`'s).

The poses come from the trajectories the existing path computes
(:func:`sarsalab.learners.connectionist.trajectories`,
:func:`sarsalab.learners.actor_critic.trajectories_ac`); the sensor readings from the
world's own compiled :func:`~sarsalab.envs.robot.sense` at each recorded pose; the actions
from consecutive poses (the step kernels record poses, not actions; fed back to
:func:`~sarsalab.envs.robot.move` they give the same poses, which the tests check).  The
race-track runs call the compiled ``step_kernel`` and the greedy selection of the
training code, step by step.

The data go into the page as JSON; the viewer is ``assets/replay.js`` (no framework),
inlined with a little CSS.  ``window.sarsalabReplay.state()`` tells a test what the page
drew (room, start, frame, pose).
"""

from __future__ import annotations

import html
import json
import math
import os
from collections.abc import Callable
from importlib import resources
from pathlib import Path

import numpy as np

from sarsalab.io import atomic_write_text
from sarsalab.validation import check_int

#: the version of the page's JSON (``data.format``)
FORMAT = "sarsalab-replay/1"
#: the discrete actions (``envs/robot`` package docstring: a = 3 m + k)
ACTION_NAMES = (
    "turn left 15°, move",
    "straight on, move",
    "turn right 15°, move",
    "turn left 15° on the spot",
    "stay",
    "turn right 15° on the spot",
    "jump",
)


# --------------------------------------------------------------------------------------------
# the robot


def sensor_readings(world, poses: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """The seven raw sensor values (five ranges, goal distance, goal angle) of each pose
    ``(x, y, heading)`` of ``poses`` in ``world`` (a :class:`~sarsalab.envs.robot.World`),
    with the goal at ``goals[t]`` (one row per pose, or one row for all), by the world's
    compiled :func:`~sarsalab.envs.robot.sense`.  ``world.meta``'s goal is restored."""
    from sarsalab.envs.robot import M_GOAL_X, M_GOAL_Y, N_RAW, sense

    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    goals = np.broadcast_to(np.asarray(goals, dtype=np.float64).reshape(-1, 2), (len(poses), 2))
    meta = world.meta
    kept = (meta[M_GOAL_X], meta[M_GOAL_Y])
    raw = np.zeros(N_RAW)
    out = np.empty((len(poses), N_RAW))
    try:
        for t in range(len(poses)):
            meta[M_GOAL_X], meta[M_GOAL_Y] = goals[t]
            sense(world, poses[t, 0], poses[t, 1], poses[t, 2], raw)
            out[t] = raw
    finally:
        meta[M_GOAL_X], meta[M_GOAL_Y] = kept
    return out


def step_actions(poses: np.ndarray, *, task: str, d: float, blocked_last: bool) -> dict:
    """What each step of a path did, read from consecutive poses: ``turn`` (degrees,
    counter-clockwise positive), ``move`` (the distance moved; None for a last step that
    the forward crash test stopped, ``blocked_last``, where the robot keeps its place) and,
    for the discrete task, ``action`` (the index of :data:`ACTION_NAMES`, the one action
    that turns and moves so; None if none does)."""
    from sarsalab.envs.robot import JUMP, TURN

    p = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    turn = np.diff(p[:, 2])
    turn = (turn + math.pi) % (2.0 * math.pi) - math.pi
    move = np.hypot(np.diff(p[:, 0]), np.diff(p[:, 1]))
    n = len(turn)
    moves: list[float | None] = [float(m) for m in move]
    if blocked_last and n:
        moves[-1] = None
    out: dict = {"turn": [math.degrees(t) for t in turn], "move": moves}
    if task != "discrete":
        return out
    actions: list[int | None] = []
    for t in range(n):
        k = round(turn[t] / TURN)
        if abs(turn[t] - k * TURN) > 1e-9 or abs(k) > 1:
            actions.append(None)
        elif blocked_last and t == n - 1:
            actions.append(1 - k)  # only a move crashes under the forward test
        elif move[t] <= 1e-12:
            actions.append(4 - k)
        elif abs(move[t] - d) <= 1e-9:
            actions.append(1 - k)
        else:
            actions.append(JUMP if k == 0 else None)
    out["action"] = actions
    return out


def _rows(a) -> list:
    return np.asarray(a, dtype=np.float64).tolist()


def _robot_room(world, tr: dict, seed: int, label: str, catcher: bool) -> dict:
    """One room of a :func:`robot_replay`: its geometry and every run from its starts."""
    from sarsalab.envs.robot import W_D, world_of

    wp = world.params_array()
    w = world_of(wp, tr["room"])
    blocked = world.crash == "forward"
    d = float(wp[W_D])
    runs = []
    for k, path in enumerate(tr["paths"]):
        outcome = tr["outcomes"][k]
        goals = tr["targets"][k][:, :2] if catcher else np.asarray(tr["goal"])
        raw = sensor_readings(w, path, goals)
        run = {
            "label": f"start {k + 1}",
            "outcome": outcome,
            "steps": int(tr["steps"][k]),
            "poses": _rows(path),
            "ranges": _rows(raw[:, :5]),
            "goal_distance": raw[:, 5].tolist(),
            "goal_angle": raw[:, 6].tolist(),
            **step_actions(path, task=world.task, d=d, blocked_last=blocked and outcome == "crash"),
        }
        if catcher:
            target = tr["targets"][k]
            tgoals = tr["target_goal_steps"][k]
            run["target"] = _rows(target)
            run["target_goal"] = _rows(tgoals)
            run["target_ranges"] = _rows(sensor_readings(w, target, tgoals)[:, :5])
        runs.append(run)
    return {
        "label": label,
        "seed": int(seed),
        "size": float(tr["size"]),
        "goal": [float(v) for v in tr["goal"]],
        "polygons": [_rows(p) for p in tr["polygons"]],
        "circles": _rows(tr["circles"]),
        "runs": runs,
    }


def robot_replay(
    world,
    weights: np.ndarray,
    params,
    trajectories: Callable[..., dict],
    *,
    seed: int = 0,
    rooms: int = 3,
    starts: int = 4,
    temperature: float = 0.0,
    target_speed: float | None = None,
    title: str = "",
    about: str = "",
) -> dict:
    """The page's data for a robot controller: ``rooms`` rooms (room ``i`` the one
    ``trajectories(world, weights, params, seed=seed + i, starts=starts, ...)`` drives in)
    with ``starts`` runs each.  ``trajectories`` is the controller's
    (:func:`sarsalab.learners.controller.learner_of`); ``target_speed`` the catcher."""
    from sarsalab.envs.robot import RANGE_ANGLES, W_CRASH_R, W_D, W_GOAL_R

    rooms = check_int("rooms", rooms, 1, 100)
    starts = check_int("starts", starts, 1, 100)
    catcher = target_speed is not None
    fixed = world.kind == "file"
    out = []
    for i in range(rooms):
        s = seed + i
        tr = trajectories(world, weights, params, seed=s, starts=starts,
                          max_steps=world.max_steps, temperature=temperature,
                          target_speed=target_speed)  # fmt: skip
        name = Path(world.room_file).stem if fixed and world.room_file else f"room {i + 1}"
        out.append(_robot_room(world, tr, s, f"{name} (seed {s})", catcher))
    wp = world.params_array()
    return {
        "format": FORMAT,
        "kind": "robot",
        "title": title,
        "about": about,
        "task": world.task,
        "catcher": catcher,
        "target_speed": target_speed,
        "world": world.kind,
        "crash": world.crash,
        "max_steps": int(world.max_steps),
        "ray_angles": [float(a) for a in RANGE_ANGLES],
        "goal_radius": float(wp[W_GOAL_R]),
        "crash_radius": float(wp[W_CRASH_R]),
        "d": float(wp[W_D]),
        "action_names": list(ACTION_NAMES),
        "rooms": out,
    }


# --------------------------------------------------------------------------------------------
# the page

_CSS = """
body { font: 14px/1.4 system-ui, sans-serif; margin: 16px; color: #222; background: #fff; }
h1 { font-size: 18px; margin: 0 0 4px; }
p.about { margin: 0 0 10px; color: #555; }
.controls { display: flex; flex-wrap: wrap; gap: 8px; align-items: center; margin-bottom: 10px; }
.controls button { min-width: 64px; }
.main { display: flex; gap: 16px; align-items: flex-start; }
canvas { border: 1px solid #999; background: #fff; }
#info { min-width: 260px; font-variant-numeric: tabular-nums; }
#info table { border-collapse: collapse; }
#info td { padding: 1px 8px 1px 0; vertical-align: top; }
#outcome { font-weight: bold; }
.goal { color: #1b7a1b; } .crash { color: #b01c1c; } .timeout, .capped { color: #a66a00; }
.finish { color: #1b7a1b; }
.key { display: inline-block; width: 12px; height: 12px; margin: 0 4px 0 10px; }
"""


def _asset(name: str) -> str:
    return resources.files("sarsalab").joinpath(f"report/assets/{name}").read_text("utf-8")


def replay_page(data: dict) -> str:
    """The self-contained page for the data of :func:`robot_replay` or
    :func:`racetrack_replay`."""
    # "</" inside a script element would end it; "<\\/" is the same string to JSON
    blob = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    title = html.escape(data.get("title") or "sarsalab replay")
    about = html.escape(data.get("about") or "")
    return f"""<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<link rel="icon" href="data:,">
<title>{title}</title>
<style>{_CSS}</style>
</head>
<body>
<h1>{title}</h1>
<p class="about">{about}</p>
<div class="controls">
<label>{"track" if data.get("kind") == "racetrack" else "room"} <select id="room"></select></label>
<label>start <select id="start"></select></label>
<button id="back" type="button" title="one step back (left arrow)">back</button>
<button id="play" type="button" title="play or pause (space)">play</button>
<button id="step" type="button" title="one step forward (right arrow)">step</button>
<label>speed <select id="speed">
<option value="1">1 step/s</option><option value="2">2 steps/s</option>
<option value="5">5 steps/s</option><option value="10" selected>10 steps/s</option>
<option value="25">25 steps/s</option><option value="60">60 steps/s</option>
</select></label>
<input id="frame" type="range" min="0" max="0" value="0" aria-label="frame">
<span id="counter"></span>
<span id="outcome"></span>
</div>
<div class="main">
<canvas id="view" width="640" height="640"></canvas>
<div id="info"></div>
</div>
<p id="legend"></p>
<script type="application/json" id="replay-data">{blob}</script>
<script>
{_asset("replay.js")}
</script>
</body>
</html>
"""


def write_replay(path: str | os.PathLike[str], data: dict) -> Path:
    """Write the page of ``data`` to ``path`` (a temporary name, then a rename)."""
    return atomic_write_text(path, replay_page(data))


def replay_summary(data: dict) -> list[dict]:
    """Per room: its label, seed and each run's outcome and length (what ``--json``
    prints)."""
    return [
        {
            "label": r["label"],
            "seed": r["seed"],
            "outcomes": [run["outcome"] for run in r["runs"]],
            "steps": [run["steps"] for run in r["runs"]],
        }
        for r in data["rooms"]
    ]
