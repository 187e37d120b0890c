"""The readings of the robot world that the thesis leaves open (issues 12 and 24): their
names, the values each takes, today's defaults and the legacy values at which a stored
run's configuration leaves a reading out.  One home for them: the experiments, the
command line's options (:data:`READING_OPTIONS`) and the reports read them from here.

The experiment layer does not import the compiled world to know these names, so the
world's own copies (:mod:`sarsalab.envs.robot.layout`) are held equal to these by
``tests/test_robot_readings.py``.
"""

from __future__ import annotations

from sarsalab.validation import ConfigError, check_choice, check_range

#: the crash test's readings (:data:`sarsalab.envs.robot.CRASH_MODES`)
CRASH_MODES = ("forward", "proximity", "obstacles", "swept", "rays", "moving-rays",
               "moving-swept")  # fmt: skip
#: the default crash test (:data:`sarsalab.envs.robot.layout.CRASH_DEFAULT`; the
#: experiment layer does not import the compiled world to know its names)
CRASH_DEFAULT = "rays"
#: the goal angle's codings (:data:`sarsalab.envs.robot.ANGLE_CODINGS`)
ANGLE_CODINGS = ("clamped", "branch", "unclamped", "literal")
#: the default angle coding (:data:`sarsalab.envs.robot.layout.ANGLE_DEFAULT`)
ANGLE_DEFAULT = "unclamped"
#: the default crash radius (:data:`sarsalab.envs.robot.layout.CRASH_RADIUS_DEFAULT`)
CRASH_RADIUS_DEFAULT = 0.5
#: the codings that give the normal sensor exactly clamped's inputs
SAME_AS_CLAMPED_WHEN_NORMAL = ("branch", "unclamped")
#: the turn orders, obstacle-centre ranges and gradient timings (issue 24;
#: :data:`sarsalab.envs.robot.ORDERS`, :data:`~sarsalab.envs.robot.CENTRE_RANGES`,
#: :data:`sarsalab.learners.connectionist.GRADIENT_TIMINGS`)
TURN_ORDERS = ("turn-first", "move-first")
CENTRE_RANGES = ("inside", "literal")
GRADIENT_TIMINGS = ("before", "after")
#: the readings of the simulation a robot sweep may change (issues 12 and 24), with their
#: defaults: the crash test and its radius, the goal angle's coding, the order of turn and
#: move, the range sensors' coding range r, the obstacle centres' range (the world's) and
#: when the uncorrected on-line update takes its gradient (the learner's)
READINGS = {"crash": CRASH_DEFAULT, "crash_radius": CRASH_RADIUS_DEFAULT,
            "angle_coding": ANGLE_DEFAULT,
            "turn_order": "turn-first", "range_r": 8.0, "centres": "inside",
            "gradient": "before"}  # fmt: skip
#: the values at which a run's configuration leaves a reading out: the only ones there
#: were before it existed, so every run stored before keeps its configuration and its key
#: whatever the defaults are now
LEGACY = {"crash_radius": 1.0, "angle_coding": "clamped", "turn_order": "turn-first",
          "range_r": 8.0, "centres": "inside", "gradient": "before"}  # fmt: skip
#: the readings a robot scale lists only when they are not the default (issues 12, 24),
#: so the sets recorded before they existed are still the same sets
OPTIONAL = tuple(LEGACY)
#: the readings that are the learner's (its params), not the world's
LEARNER_READINGS = ("gradient",)
#: what each reading is, in a few words, and the values it takes (a tuple of choices, or
#: the (low, high) range of a float): the command line's options are made from this
READING_OPTIONS = {
    "crash": ("the crash test", CRASH_MODES),
    "crash_radius": ("the crash test's radius (A.2's 'within 1 unit')", (0.0, 5.0)),
    "angle_coding": ("how the goal angle feeds its six inputs", ANGLE_CODINGS),
    "turn_order": ("whether an action turns before it moves or after", TURN_ORDERS),
    "range_r": ("the range sensors' coding range r (A.2: 8)", (1.0, 100.0)),
    "centres": ("where obstacle centres are drawn (A.2.1 as printed: literal)", CENTRE_RANGES),
    "gradient": ("when the uncorrected on-line update takes its gradient (fig. 3.2: after)",
                 GRADIENT_TIMINGS),
}  # fmt: skip


def world_readings(**readings) -> dict:
    """A sweep's readings (keywords of :data:`READINGS`; the rest at their defaults),
    validated, as its scale dict holds them: ``crash`` always, the others only when not the
    values of :data:`LEGACY`."""
    unknown = sorted(set(readings) - set(READINGS))
    if unknown:
        raise ConfigError(
            f"unknown reading {unknown[0]!r}; valid readings are: {', '.join(READINGS)}"
        )
    r = {**READINGS, **readings}
    check_choice("crash", r["crash"], CRASH_MODES, "crash modes")
    check_choice("angle_coding", r["angle_coding"], ANGLE_CODINGS, "angle codings")
    check_choice("turn_order", r["turn_order"], TURN_ORDERS, "turn orders")
    check_choice("centres", r["centres"], CENTRE_RANGES, "centre ranges")
    check_choice("gradient", r["gradient"], GRADIENT_TIMINGS, "gradient timings")
    r["crash_radius"] = float(check_range("crash_radius", r["crash_radius"], 0.0, 5.0,
                                          lo_open=True))  # fmt: skip
    r["range_r"] = float(check_range("range_r", r["range_r"], 1.0, 100.0))
    out = {"crash": r["crash"]}
    out.update({k: r[k] for k in OPTIONAL if r[k] != LEGACY[k]})
    return out


def split_readings(readings: dict, *, damaged: bool, learner: bool) -> tuple[dict, dict]:
    """``(world entries, params entries)`` of validated readings (:func:`world_readings`)
    for one run: the normal sensor's inputs are the same under ``clamped``, ``branch`` and
    ``unclamped`` (they differ only for the damaged sensor's negative angles), so its runs
    are stored as ``clamped`` (left out) and shared between those codings; the gradient
    timing only for a learner that takes it (``learner``: on-line and uncorrected)."""
    world = {k: v for k, v in readings.items() if k not in LEARNER_READINGS}
    if not damaged and world.get("angle_coding") in SAME_AS_CLAMPED_WHEN_NORMAL:
        del world["angle_coding"]
    params = {k: v for k, v in readings.items() if k in LEARNER_READINGS and learner}
    return world, params
