"""The saved files that ``evaluate`` and ``show`` read: which kind a file is (an agent,
a robot controller or a race-track table), the options refused for another kind, a
controller and the world to put it in, and the options both commands take."""

from __future__ import annotations

import argparse
from pathlib import Path

from sarsalab.cli.common import add_readings
from sarsalab.envs.robot import RobotWorld
from sarsalab.experiments.chapter4 import CATCHER_MAX_STEPS
from sarsalab.experiments.readings import LEARNER_READINGS, READINGS
from sarsalab.params import default_of
from sarsalab.validation import ConfigError


def describe_learner(p: dict) -> str:
    if p.get("learner", "q") == "q":
        return f"{p['method']} {p['rule']}"
    return f"{p['learner']} (on-line, modified TD error)"


def _world_for_evaluation(ctrl, args):
    """The controller's world, with the sensor it was trained with, in the room kind the
    user asks for."""
    from sarsalab.envs.robot import RobotWorld

    w = RobotWorld.from_dict(dict(ctrl.world)).to_dict()
    kind = args.world_kind or "training"
    if args.room_file:
        kind = "file"
    defaults = RobotWorld(kind=kind, room_file=args.room_file).to_dict()
    # the robot's make-up; the room is `kind`'s
    world_readings = [k for k in READINGS if k not in LEARNER_READINGS]
    keep = {*world_readings, "damaged", "jump", "task"}
    w = {**defaults, **{k: v for k, v in w.items() if k in keep}}
    for name in world_readings:
        if getattr(args, name) is not None:
            w[name] = getattr(args, name)
    if args.max_steps is not None:
        w["max_steps"] = args.max_steps
    return RobotWorld(**w)


def controller_and_world(args):
    """The saved controller, its parameters, the functions that evaluate and draw it, and
    the world to put it in (evaluate, show)."""
    from sarsalab.learners.controller import learner_of, load_controller

    ctrl = load_controller(args.file)
    params, evaluate, trajectories = learner_of(ctrl.params)
    extra = {}
    if args.target_speed is not None:
        extra["target_speed"] = args.target_speed
        if args.max_steps is None:
            args.max_steps = CATCHER_MAX_STEPS  # table 4.9's time-out
    return ctrl, params, evaluate, trajectories, extra, _world_for_evaluation(ctrl, args)


def is_table(args) -> bool:
    """True if ``args.file`` is a race-track table (`sarsalab train --save`); otherwise
    refuse --track, which only a table takes."""
    from sarsalab.report import track_replay

    p = Path(args.file)
    if p.is_file() and track_replay.is_table_file(p):
        return True
    if args.track is not None:
        raise ConfigError(f"--track applies to a race-track table (`sarsalab train --save`); "
                          f"{p} is not one")  # fmt: skip
    return False


def refuse_robot_options(args, keep: tuple, more: tuple, usage: str) -> None:
    """Refuse, for a race-track table, the robot options given (:data:`ROBOT_VIEW_ONLY`
    but ``keep``, and the ``(option, unset)`` pairs of ``more``), naming ``usage``."""
    for name, unset in (*[(n, u) for n, u in ROBOT_VIEW_ONLY if n not in keep], *more):
        if getattr(args, name, unset) != unset:
            opt = "--world" if name == "world_kind" else "--" + name.replace("_", "-")
            raise ConfigError(f"{opt} applies to a robot controller; {args.file} is a "
                              f"race-track table ({usage})")  # fmt: skip


# the saved step-wise agents (`sarsalab train gym ENV_ID --save`) in evaluate and show

#: (option, what it is when not given) of evaluate's and show's robot-only options
ROBOT_VIEW_ONLY = (("world_kind", None), ("room_file", None), ("max_steps", None),
                    ("target_speed", None),
                    *((k, None) for k in READINGS if k not in LEARNER_READINGS),
                    ("temperature", 0.0), ("rooms", None), ("starts", None))  # fmt: skip


def saved_agent(args, command: str) -> bool:
    """True if ``args.file`` is an agent file (refusing the robot-only options then), False
    if it is a robot controller; a one-line error naming the file if it is neither."""
    from sarsalab.agents.io import is_agent_file
    from sarsalab.learners.controller import load_controller

    p = Path(args.file)
    if not p.is_file():
        raise FileNotFoundError(f"no controller, agent or race-track table file at {p}")
    if is_agent_file(p):
        for name, unset in ROBOT_VIEW_ONLY:
            if getattr(args, name, unset) != unset:
                opt = "--world" if name == "world_kind" else "--" + name.replace("_", "-")
                raise ConfigError(f"{opt} applies to a robot controller; {p} is an agent file "
                                  f"(`sarsalab {command} AGENT` takes --seed"
                                  + (", --episodes" if command == "evaluate" else ", --out")
                                  + " and --json)")  # fmt: skip
        return True
    try:
        load_controller(p)
    except ConfigError as e:
        raise ConfigError(
            f"{e}; nor is it an agent file (`sarsalab train gym --save`) or a "
            "race-track table (`sarsalab train --save`)"
        ) from None
    return False


def robot_view_options(p: argparse.ArgumentParser, table_max_steps: int) -> argparse._ArgumentGroup:
    """The options `evaluate` and `show` share: the saved file (an agent, a controller or,
    for those commands, a race-track table), --seed and --json, then the group of the
    robot controllers' own (rooms, time-out, temperature, the catcher, the world's
    readings, default the controller's); returns that group for the command's own.
    ``table_max_steps`` is the command's time-out for a race-track table's trials (its
    library function's default), which --max-steps also sets."""
    p.add_argument(
        "file", help="an agent file written by `sarsalab train gym ENV_ID --save`, or a "
        "controller file written by `sarsalab train robot --save`",
    )  # fmt: skip
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seed of the rooms, or of an agent's first reset (default %(default)s)",
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p = p.add_argument_group("robot controllers only")
    p.add_argument(
        "--world", dest="world_kind", default=None,
        help="training (default), circles or big rooms",
    )  # fmt: skip
    p.add_argument("--room-file", default=None, help="a JSON room file or a built-in room")
    p.add_argument(
        "--max-steps", type=int, default=None,
        help=f"steps before a time-out (default {default_of(RobotWorld, 'max_steps')}; "
        f"{CATCHER_MAX_STEPS} with --target-speed; a race-track table's trials "
        f"{table_max_steps:,})",
    )  # fmt: skip
    p.add_argument(
        "--temperature", type=float, default=0.0,
        help="Boltzmann temperature; 0 (default) is greedy, ties at random",
    )  # fmt: skip
    p.add_argument(
        "--target-speed", type=float, default=None,
        help="catcher task: the target robot's speed as a fraction of d",
    )  # fmt: skip
    add_readings(p, "", "the controller's", learner=False)
    return p
