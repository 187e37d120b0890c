"""``RobotWorld``: the validated, JSON-able description of a robot world (training rooms,
circles, big, or a room file; the crash test, the sensor, the task), which builds the
kernels' records; and the Python helpers around them.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from sarsalab.envs.robot.layout import (
    ANGLE_CODINGS,
    ANGLE_DEFAULT,
    ANGLE_LEGACY,
    CENTRE_RANGES,
    CENTRES_DEFAULT,
    CRASH_DEFAULT,
    CRASH_LEGACY,
    CRASH_MODES,
    CRASH_RADIUS_DEFAULT,
    CRASH_RADIUS_LEGACY,
    D_MOVE,
    GOAL_RADIUS,
    KINDS,
    M_CAPPED,
    M_GOAL_X,
    M_GOAL_Y,
    M_GROUPS,
    M_NBOUNDS,
    M_NCIRCS,
    M_NGROUPS,
    M_NSEGS,
    M_NSTARTS,
    MAX_CIRCS,
    MAX_OBSTACLES,
    MAX_TRIES,
    N_MOVES,
    ORDER_DEFAULT,
    ORDERS,
    RANGE_R,
    TASKS,
    TURN_MAX,
    W_CENTRES,
    W_CODING,
    W_CRASH,
    W_CRASH_R,
    W_D,
    W_DAMAGED,
    W_GAP,
    W_GOAL_R,
    W_JUMP,
    W_KIND,
    W_MAXSTEPS,
    W_NOBST,
    W_NSTARTS,
    W_ORDER,
    W_RANGE_R,
    W_RMAX,
    W_RMIN,
    W_SIZE,
    W_TASK,
    W_TRIES,
    WP_LEN,
)
from sarsalab.envs.robot.records import World, new_room_arrays
from sarsalab.envs.robot.rooms import load_room
from sarsalab.validation import ConfigError, check_choice, check_int, check_range


def action_bounds(task: str) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` float64 arrays of a real-valued task's action: steering
    ``[turn]``, vector ``[turn, speed]`` (turn in radians within ``+-TURN_MAX``, speed in
    ``[0, d]``).  The discrete task has no bounds (ConfigError)."""
    check_choice("task", task, TASKS, "tasks")
    if task == "steering":
        return np.array([-TURN_MAX]), np.array([TURN_MAX])
    if task == "vector":
        return np.array([-TURN_MAX, 0.0]), np.array([TURN_MAX, D_MOVE])
    raise ConfigError("task 'discrete' has six discrete actions, not real-valued bounds")


# --------------------------------------------------------------------------------------------
# the world's parameters

#: per kind: size, gap, r_max, r_min, n_obstacles (A.2.1; 'big': see the package docstring)
KIND_DEFAULTS = {
    "training": (40.0, 2.0, 5.0, 2.5, 4),
    "circles": (100.0, 2.0, 10.0, 2.5, 29),
    "big": (100.0, 2.0, 5.0, 2.5, 40),
}
#: the gap of fixed rooms (the start rule and the free-place test)
FILE_GAP = 2.0


@dataclass(frozen=True)
class RobotWorld:
    """The robot world's options, validated; ``params_array()`` gives the kernels' ``wp``.

    ``size``, ``gap``, ``r_max``, ``r_min`` and ``n_obstacles`` default (``None``) to the
    kind's values (:data:`KIND_DEFAULTS`); for ``kind="file"`` the size is the room file's
    and only ``gap`` may be set (the obstacles are the file's).  ``room_file`` is a path or
    the name of a built-in room (:data:`sarsalab.envs.robot.rooms.BUILTIN_ROOMS`).

    ``task`` is the action set (:data:`TASKS`, package docstring): ``"discrete"`` (chapter
    4), ``"steering"`` or ``"vector"`` (chapter 5, :func:`move_real`, :func:`action_bounds`);
    the jump is a discrete action, so ``jump`` needs the discrete task.  ``to_dict()``
    always lists ``task``: the stored runs' configuration hashes do not come from
    ``to_dict()`` (:mod:`sarsalab.experiments.chapter4` writes each run's world out
    explicitly), and older saved controllers without it load as ``"discrete"``.

    ``crash`` is the crash test (:data:`CRASH_MODES`: forward, proximity, obstacles,
    swept, rays, moving-rays, moving-swept) and ``crash_radius`` its radius (A.2's "within
    1 unit"; :data:`CRASH_RADIUS_DEFAULT`, 0.5, by default); ``damaged`` the
    goal-angle sensor without the mod (section 4.4.1) and ``angle_coding`` how the angle
    feeds its six inputs (:data:`ANGLE_CODINGS`: clamped, branch, unclamped, literal); the
    package docstring defines each; ``crash`` defaults to :data:`CRASH_DEFAULT`,
    ``crash_radius`` to :data:`CRASH_RADIUS_DEFAULT` and ``angle_coding`` to
    :data:`ANGLE_DEFAULT`, the readings that the scored experiments of docs/readings.md
    chose (issues 12 and 24).  Files and stored runs made
    before these options existed load as they were made (:meth:`from_dict`).

    Issue 24's readings: ``turn_order`` (:data:`ORDERS`), whether an action turns before it
    moves (``turn-first``, NOTES.md's) or moves along the old heading and then turns;
    ``range_r``, the range sensors' coding range r of eqs. A.5-A.6 (A.2: 8; section 4.2
    says the coding is "sensitive to ranges of around half the width of the room");
    ``centres`` (:data:`CENTRE_RANGES`), the obstacle centres' range (NOTES.md's
    ``inside`` or A.2.1's formula as printed, ``literal``).  Their defaults are the values
    every earlier run was made with.
    """

    kind: str = "training"
    crash: str = CRASH_DEFAULT
    damaged: bool = False
    max_steps: int = 200
    jump: bool = False
    room_file: str | None = None
    size: float | None = None
    gap: float | None = None
    r_max: float | None = None
    r_min: float | None = None
    n_obstacles: int | None = None
    task: str = "discrete"
    crash_radius: float = CRASH_RADIUS_DEFAULT
    angle_coding: str = ANGLE_DEFAULT
    turn_order: str = ORDER_DEFAULT
    range_r: float = RANGE_R
    centres: str = CENTRES_DEFAULT
    _room: object = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        check_choice("kind", self.kind, KINDS, "world kinds")
        check_choice("crash", self.crash, CRASH_MODES, "crash modes")
        check_choice("angle_coding", self.angle_coding, ANGLE_CODINGS, "angle codings")
        check_choice("turn_order", self.turn_order, ORDERS, "turn orders")
        check_choice("centres", self.centres, CENTRE_RANGES, "centre ranges")
        set_(self, "range_r", check_range("range_r", self.range_r, 1.0, 100.0))
        set_(self, "crash_radius", check_range("crash_radius", self.crash_radius, 0.0, 5.0,
                                               lo_open=True))  # fmt: skip
        check_choice("task", self.task, TASKS, "tasks")
        for name in ("damaged", "jump"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ConfigError(f"{name} must be true or false, got {getattr(self, name)!r}")
            set_(self, name, bool(getattr(self, name)))
        set_(self, "max_steps", check_int("max_steps", self.max_steps, 1, 10_000_000))
        if self.jump and self.task != "discrete":
            raise ConfigError(
                f"jump is a discrete action: it needs task 'discrete', not {self.task!r}"
            )
        if self.kind == "file":
            if self.room_file is None:
                raise ConfigError("room_file is required for kind 'file' (a path or a name)")
            for name in ("r_max", "r_min", "n_obstacles"):
                if getattr(self, name) is not None:
                    raise ConfigError(
                        f"{name} cannot be set for kind 'file': the obstacles are the file's"
                    )
            room = load_room(self.room_file)
            if self.size is not None and float(self.size) != room.size:
                raise ConfigError(
                    f"size = {self.size!r} conflicts with the room file's size {room.size:g}"
                )
            set_(self, "_room", room)
            set_(self, "room_file", str(self.room_file))
            set_(self, "size", float(room.size))
            gap = FILE_GAP if self.gap is None else self.gap
            set_(self, "gap", check_range("gap", gap, 0.0, room.size / 4, lo_open=True))
            room.fill(self.gap, *new_room_arrays())  # refuses a room the gap leaves no place in
            return
        if self.room_file is not None:
            raise ConfigError(f"room_file is only for kind 'file', not {self.kind!r}")
        size0, gap0, rmax0, rmin0, n0 = KIND_DEFAULTS[self.kind]
        size = check_range("size", size0 if self.size is None else self.size, 5.0, 1000.0)
        gap = check_range(
            "gap", gap0 if self.gap is None else self.gap, 0.0, size / 4, lo_open=True
        )
        r_max = check_range(
            "r_max", rmax0 if self.r_max is None else self.r_max, 0.0, size / 2 - gap,
            lo_open=True, hi_open=True,
        )  # fmt: skip
        r_min = check_range(
            "r_min", rmin0 if self.r_min is None else self.r_min, 0.0, r_max, lo_open=True
        )
        hi = MAX_OBSTACLES if self.kind != "circles" else MAX_CIRCS
        n = check_int("n_obstacles", n0 if self.n_obstacles is None else self.n_obstacles, 0, hi)
        for name, value in (
            ("size", size), ("gap", gap), ("r_max", r_max), ("r_min", r_min), ("n_obstacles", n)
        ):  # fmt: skip
            set_(self, name, value)

    @property
    def n_actions(self) -> int:
        """The discrete actions a Q-learner chooses from: the six moves (7 with the jump);
        on the steering task the three forward moves 0-2 (turn +15, 0, -15 degrees, then
        move d), fig. 5.4's fixed-action reference."""
        if self.task == "steering":
            return 3
        return N_MOVES + 1 if self.jump else N_MOVES

    @property
    def action_dim(self) -> int:
        """The components of a real-valued action: 0 (discrete), 1 (steering), 2 (vector)."""
        return TASKS.index(self.task)

    @property
    def room(self):
        """The fixed room (:class:`sarsalab.envs.robot.rooms.Room`), or None."""
        return self._room

    @classmethod
    def from_dict(cls, d: dict) -> RobotWorld:
        """The world of a stored run's or a saved controller's world dict.  A dict without a
        ``crash`` entry was written before the crash test was an option, with
        :data:`CRASH_LEGACY`, one without ``angle_coding`` with :data:`ANGLE_LEGACY` and
        one without ``crash_radius`` with :data:`CRASH_RADIUS_LEGACY` (none of them
        today's default; stored runs leave the coding and the radius out exactly when they
        are the legacy ones); every other missing entry loads with its default, which is
        also the value those files were made with."""
        legacy = {"crash": CRASH_LEGACY, "angle_coding": ANGLE_LEGACY,
                  "crash_radius": CRASH_RADIUS_LEGACY}  # fmt: skip
        return cls(**{**legacy, **d})

    def to_dict(self) -> dict:
        """Every option, JSON-able; ``RobotWorld(**d)`` rebuilds the world."""
        d = asdict(self)
        d.pop("_room")
        return d

    def params_array(self) -> np.ndarray:
        """The kernels' world parameters ``wp`` (float64[WP_LEN], index constants W_*)."""
        wp = np.zeros(WP_LEN)
        wp[W_SIZE] = self.size
        wp[W_GAP] = self.gap
        wp[W_RMAX] = self.r_max if self.r_max is not None else 0.0
        wp[W_RMIN] = self.r_min if self.r_min is not None else 0.0
        wp[W_NOBST] = self.n_obstacles if self.n_obstacles is not None else 0
        wp[W_KIND] = KINDS.index(self.kind)
        wp[W_CRASH] = CRASH_MODES.index(self.crash)
        wp[W_DAMAGED] = float(self.damaged)
        wp[W_D] = D_MOVE
        wp[W_GOAL_R] = GOAL_RADIUS
        wp[W_CRASH_R] = self.crash_radius
        wp[W_JUMP] = float(self.jump)
        wp[W_NSTARTS] = 0 if self._room is None else len(self._room.starts)
        wp[W_MAXSTEPS] = self.max_steps
        wp[W_TRIES] = MAX_TRIES
        wp[W_TASK] = TASKS.index(self.task)
        wp[W_CODING] = ANGLE_CODINGS.index(self.angle_coding)
        wp[W_ORDER] = ORDERS.index(self.turn_order)
        wp[W_RANGE_R] = self.range_r
        wp[W_CENTRES] = CENTRE_RANGES.index(self.centres)
        return wp

    def arrays(self) -> World:
        """A new ``World`` record (:mod:`sarsalab.envs.robot.records`) for the kernels:
        ``params_array()`` and ``new_room()``."""
        return World(self.params_array(), *self.new_room())

    def new_room(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The room arrays ``(meta, segs, circs, bounds)``: empty for generated kinds
        (``generate_room`` fills them), filled from the room file for kind 'file'."""
        arrays = new_room_arrays()
        if self._room is not None:
            self._room.fill(self.gap, *arrays)
        return arrays


def room_arrays_summary(meta: np.ndarray) -> dict:
    """The counts stored in ``meta`` (for messages and tests)."""
    return {
        "goal": (float(meta[M_GOAL_X]), float(meta[M_GOAL_Y])),
        "n_segs": int(meta[M_NSEGS]),
        "n_circs": int(meta[M_NCIRCS]),
        "n_bounds": int(meta[M_NBOUNDS]),
        "n_groups": int(meta[M_NGROUPS]),
        "n_starts": int(meta[M_NSTARTS]),
        "capped": int(meta[M_CAPPED]),
    }


def room_polygons(meta: np.ndarray, segs: np.ndarray) -> list[np.ndarray]:
    """The obstacle polygons of room arrays as ``(k, 2)`` vertex arrays: group ``g`` of
    ``meta`` ends one past its last edge, and edge ``i`` of a polygon runs from its vertex
    ``i`` to vertex ``i + 1``, so the vertices are the edges' first points."""
    polys, start = [], 0
    for g in range(int(meta[M_NGROUPS])):
        end = int(meta[M_GROUPS + 4 * g + 3])
        if end > start:
            polys.append(np.asarray(segs[start:end, :2], dtype=np.float64).copy())
        start = end
    return polys
