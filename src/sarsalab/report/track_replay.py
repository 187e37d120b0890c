"""The race-track table's file (``sarsalab train --save``: save, load, recognise) and the
replay viewer's data for it: greedy runs (slip on) from a choice of start cells, each
step's position and velocity, the acceleration chosen and the one applied, restarts and
the finish (:mod:`sarsalab.report.replay` draws them on the same page as a robot's)."""

from __future__ import annotations

import io
import json
import os
import zipfile
from pathlib import Path

import numpy as np

from sarsalab.io import atomic_write_bytes
from sarsalab.report.replay import FORMAT
from sarsalab.validation import ConfigError, check_int

#: what a race-track table file holds (``sarsalab train --save``)
TABLE_KEYS = ("q", "steps", "params")


# --------------------------------------------------------------------------------------------
# the race track


def is_table_file(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a race-track table file written by ``sarsalab train --save``."""
    try:
        with np.load(path, allow_pickle=False) as z:
            names = set(z.files)
    except (OSError, ValueError, zipfile.BadZipFile, EOFError):
        return False
    return set(TABLE_KEYS) <= names and "config" not in names


def save_table(
    path: str | os.PathLike[str], track, q: np.ndarray, steps: np.ndarray, params: dict
) -> Path:
    """Write a race-track table file (``sarsalab train --save``; what :func:`load_table`
    reads), atomically: ``q``, the trial lengths ``steps``, the training ``params`` as JSON,
    and the track, a built-in's name or the track file's absolute path."""
    from sarsalab.envs.racetrack import BUILTIN_TRACKS

    buf = io.BytesIO()
    named = track.name if track.name in BUILTIN_TRACKS else str(Path(track.name).resolve())
    np.savez_compressed(buf, q=q, steps=steps, params=np.array(json.dumps(params)),
                        track=np.array(named))  # fmt: skip
    return atomic_write_bytes(path, buf.getvalue())


def load_table(path: str | os.PathLike[str], track: str | None = None):
    """``(track, q, params)`` of a race-track table file.  The track is ``track`` if
    given, else the one the file names (files since the replay viewer), else the
    built-in track with as many states as ``q`` has rows.  ConfigError naming the part
    that is wrong."""
    from sarsalab.envs.racetrack import BUILTIN_TRACKS, load_track

    p = Path(path)
    try:
        with np.load(p, allow_pickle=False) as z:
            q = np.array(z["q"], dtype=np.float64)
            params = json.loads(str(z["params"][()]))
            named = str(z["track"][()]) if "track" in z.files else None
    except (KeyError, OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
        raise ConfigError(f"{p}: not a race-track table file ({e})") from None
    if q.ndim != 2 or q.shape[1] != 9 or not np.isfinite(q).all():
        raise ConfigError(f"{p}: q must be a (states, 9) array of finite numbers, got "
                          f"shape {q.shape}")  # fmt: skip
    if not isinstance(params, dict):
        raise ConfigError(f"{p}: params is not a JSON object")
    if track is None and named is not None:
        track = named
    if track is None:
        fits = [t for t in BUILTIN_TRACKS if load_track(t).n_states == q.shape[0]]
        if not fits:
            raise ConfigError(f"{p}: q has {q.shape[0]} states, which no built-in track "
                              "has; name its track with --track FILE")  # fmt: skip
        track = fits[0]
    tr = load_track(track)
    if tr.n_states != q.shape[0]:
        raise ConfigError(f"{p}: q has {q.shape[0]} states, the track {tr.name!r} has "
                          f"{tr.n_states}")  # fmt: skip
    return tr, q, params


def greedy_run(track, q: np.ndarray, s0: int, *, seed: int, max_steps: int) -> dict:
    """One greedy run (slip on, no learning) from state ``s0``: the compiled
    ``step_kernel`` and the training code's greedy selection (ties at random), with the
    world and agent streams of ``seed`` that :func:`~sarsalab.learners.tabular.
    evaluate_greedy` uses.  Per step the chosen and the applied acceleration, whether it
    slipped, and what happened (``move``, ``restart`` with the first cell off the track,
    ``finish`` with the finish cell); ``cells`` holds ``(x, y, vx, vy)`` per frame, the
    last one the finish cell (with the velocity that reached it)."""
    from sarsalab import _rng
    from sarsalab.envs.racetrack import ACTIONS, FINISHED, NO_ACCEL, RESTARTED, step_kernel
    from sarsalab.policy import greedy

    arr = track.arrays()
    world = _rng.make_stream(seed, 2)
    agent = _rng.make_stream(seed, 3)
    row = np.empty(9)
    p = np.empty(9)
    peek = np.empty(2, dtype=np.uint64)
    v = track.max_speed
    s = int(s0)
    cells = [list(track.decode(s))]
    chosen, applied, slipped, events, crashes = [], [], [], [], []
    outcome = "capped"
    for _ in range(max_steps):
        row[:] = q[s]
        a = int(greedy(row, agent, p, 9))
        peek[:] = world
        slip = bool(_rng.uniform(peek) < arr.slip)
        b = NO_ACCEL if slip else a
        px, py, vx, vy = track.decode(s)
        nvx = min(max(vx + int(ACTIONS[b, 0]), -v), v)
        nvy = min(max(vy + int(ACTIONS[b, 1]), -v), v)
        s2, happened = step_kernel(arr, s, a, world)
        kind, x, y = track.move_end(px, py, nvx, nvy)
        chosen.append([int(ACTIONS[a, 0]), int(ACTIONS[a, 1])])
        applied.append([int(ACTIONS[b, 0]), int(ACTIONS[b, 1])])
        slipped.append(slip)
        if happened == FINISHED:
            events.append("finish")
            crashes.append(None)
            cells.append([x, y, nvx, nvy])
            outcome = "finish"
            break
        if happened == RESTARTED:
            events.append("restart")
            crashes.append([x, y])
        else:
            events.append("move")
            crashes.append(None)
        s = int(s2)
        cells.append(list(track.decode(s)))
    return {
        "outcome": outcome,
        "steps": len(events),
        "restarts": events.count("restart"),
        "cells": cells,
        "chosen": chosen,
        "applied": applied,
        "slipped": slipped,
        "events": events,
        "crash": crashes,
    }


def start_cells(track, starts: int | None) -> list[int]:
    """The start states to run from: every start cell (``starts`` None or at least their
    number), else ``starts`` of them spread evenly along the start line."""
    n = len(track.start_states)
    if starts is None or starts >= n:
        pick = range(n)
    else:
        starts = check_int("starts", starts, 1)
        pick = sorted({int(round(i)) for i in np.linspace(0, n - 1, starts)})
    return [int(track.start_states[i]) for i in pick]


def racetrack_replay(track, q: np.ndarray, *, seed: int = 0, starts: int | None = None,
                     max_steps: int = 500, title: str = "", about: str = "") -> dict:  # fmt: skip
    """The page's data for a race-track table: one greedy run from each start cell of
    :func:`start_cells` (seed ``seed``)."""
    check_int("max_steps", max_steps, 1, 100_000)
    seed = check_int("seed", seed, 0, 2**63 - 1)
    runs = []
    for s0 in start_cells(track, starts):
        x, y, _, _ = track.decode(s0)
        runs.append({"label": f"start cell ({x}, {y})",
                     **greedy_run(track, q, s0, seed=seed, max_steps=max_steps)})  # fmt: skip
    chars = {0: "#", 1: ".", 2: "S", 3: "F"}
    return {
        "format": FORMAT,
        "kind": "racetrack",
        "title": title,
        "about": about,
        "track": track.name,
        "rows": ["".join(chars[int(c)] for c in r) for r in track.grid],
        "max_speed": int(track.max_speed),
        "slip": float(track.slip),
        "max_steps": int(max_steps),
        "rooms": [
            {"label": f"{Path(track.name).stem} track (seed {seed})", "seed": seed, "runs": runs}
        ],
    }
