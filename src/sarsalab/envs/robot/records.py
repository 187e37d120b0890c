"""The records the robot world's kernels take: a room (``World``) and a robot in it
(``Body``).

They are ``typing.NamedTuple`` s of NumPy arrays, because numba passes named tuples of
arrays into compiled code (and through ``inline="always"`` helpers) without reference
counting, so a learner's loop compiled with ``_nrt=False`` can take them; a jitclass or a
structref would need numba's runtime.  A record only groups arrays that travel together:
the kernels read and write the arrays in place, and the records themselves never change.

A catcher and its target (table 4.9) are two bodies in two worlds that share the room's
obstacles: the target's ``World`` has its own ``wp`` (its speed) and ``meta`` (its goal)
and the same ``segs``, ``circs`` and ``bounds``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from sarsalab.envs.robot.layout import MAX_BOUNDS, MAX_CIRCS, MAX_SEGS, META_LEN, N_RAW


class World(NamedTuple):
    """One room of the robot world, as the kernels see it.

    ``wp``: the world's parameters (float64[WP_LEN], indices ``W_*``); ``meta``: the goal,
    counts, fixed-room starts and polygon groups (float64[META_LEN], indices ``M_*``);
    ``segs``: polygon edges ``(MAX_SEGS, 4)``; ``circs``: circular obstacles
    ``(MAX_CIRCS, 3)``; ``bounds``: the circles of the start rule ``(MAX_BOUNDS, 3)``.
    """

    wp: np.ndarray
    meta: np.ndarray
    segs: np.ndarray
    circs: np.ndarray
    bounds: np.ndarray


class Body(NamedTuple):
    """A robot in a world: ``pose = [x, y, heading]`` (float64[3]) and ``raw``, its seven
    raw sensor values (float64[N_RAW]: five ranges, goal distance, goal angle psi)."""

    pose: np.ndarray
    raw: np.ndarray


def new_room_arrays() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Empty room arrays ``(meta, segs, circs, bounds)``; allocate once per run."""
    return (
        np.zeros(META_LEN),
        np.zeros((MAX_SEGS, 4)),
        np.zeros((MAX_CIRCS, 3)),
        np.zeros((MAX_BOUNDS, 3)),
    )


def new_body() -> Body:
    """A body at the origin (``generate_room`` or ``free_place`` puts it somewhere)."""
    return Body(np.zeros(3), np.zeros(N_RAW))


def world_of(wp: np.ndarray, room: tuple) -> World:
    """A World from a parameter vector and room arrays ``(meta, segs, circs, bounds)``,
    as contiguous float64 arrays (so every caller compiles the same kernel types)."""
    meta, segs, circs, bounds = (np.ascontiguousarray(a, dtype=np.float64) for a in room)
    return World(np.ascontiguousarray(wp, dtype=np.float64), meta, segs, circs, bounds)
