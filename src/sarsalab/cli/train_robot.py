"""``sarsalab train robot``: one robot controller (chapter 4's Q-learner or a
chapter-5 learner), saved with ``--save`` for ``evaluate`` and ``show``."""

from __future__ import annotations

import time

from sarsalab.cli.common import add_readings, add_record_options, emit, record_values
from sarsalab.cli.saved import describe_learner
from sarsalab.envs.robot import RobotWorld
from sarsalab.experiments.chapter4 import THESIS_TRIALS
from sarsalab.experiments.readings import LEARNER_READINGS, READINGS
from sarsalab.learners.ac_records import LEARNERS, ACParams
from sarsalab.learners.connectionist import MLPParams, NetParams
from sarsalab.params import default_of, specs

#: every field of the records is an option (a new field is a new option): the networks'
#: fields every robot learner shares, chapter 4's Q-learner's own (``--gradient`` is a
#: reading: its option comes with the others, add_readings) and chapter 5's own (its
#: ``learner`` is --learner)
NET_OPTIONS = tuple(specs(NetParams))
Q_OPTIONS = tuple(n for n in specs(MLPParams) if n not in NET_OPTIONS)
AC_OPTIONS = tuple(n for n in specs(ACParams) if n not in NET_OPTIONS and n != "learner")


def _ac():
    """The chapter-5 learners (imported on demand)."""
    from sarsalab.learners import actor_critic

    return actor_critic


def cmd_train_robot(args) -> int:
    from sarsalab.experiments.chapter4 import compact_result
    from sarsalab.experiments.progress import Progress
    from sarsalab.learners.connectionist import train_robot
    from sarsalab.learners.controller import save_controller
    from sarsalab.validation import ConfigError

    learner = args.learner or "q"
    task = args.task or ("discrete" if learner == "q" else ACParams(learner=learner).task)
    world = RobotWorld(
        kind=args.world_kind or "training",
        **{
            k: (READINGS[k] if getattr(args, k) is None else getattr(args, k))
            for k in READINGS
            if k not in LEARNER_READINGS
        },
        damaged=bool(args.damaged_sensor),
        **({} if args.max_steps is None else {"max_steps": args.max_steps}),
        jump=bool(args.jump),
        task=task,
    )
    # the records hold every default (sarsalab.params): only what was given is passed on
    common = record_values(args, NET_OPTIONS)
    if learner == "q":
        if task != "discrete":
            raise ConfigError(
                f"--learner q (chapter 4's Q-learner) takes --task discrete; the real-valued "
                f"task {task!r} takes --learner {', '.join(LEARNERS)}"
            )
        for name in record_values(args, AC_OPTIONS):
            raise ConfigError(
                f"--{name.replace('_', '-')} applies to the chapter-5 learners (--learner "
                f"{', '.join(LEARNERS)}), not to --learner q"
            )
        params = MLPParams(**record_values(args, Q_OPTIONS), **common)
    else:
        only_q = [("--" + n.replace("_", "-"), getattr(args, n)) for n in Q_OPTIONS]
        for opt, val in only_q:
            if val not in (None, False):
                raise ConfigError(f"{opt} applies to --learner q, not to {learner!r}")
        params = ACParams(learner=learner, **record_values(args, AC_OPTIONS), **common)
        if params.task != task:
            raise ConfigError(
                f"--learner {learner} acts on the {params.task} task, not on --task {task}"
            )
        train_robot = _ac().train_ac
    from sarsalab.validation import check_int

    n_trials = check_int("trials", THESIS_TRIALS if args.trials is None else args.trials, 1)
    t0 = time.perf_counter()
    with Progress(n_trials, desc="train robot", enabled=not args.json) as bar:
        res = train_robot(world, params, n_trials=n_trials, seed=args.seed, progress=bar.update)
    seconds = time.perf_counter() - t0
    r = compact_result(res, block=100, window=min(5_000, n_trials))
    out = {
        "learner": learner,
        "world": world.to_dict(),
        "params": {"learner": learner, **params.to_dict()},
        "trials": r["trials_done"],
        "seed": args.seed,
        "status": r["status"],
        "window": r["window"],
        "final_payoff": r["mean_payoff"],
        "successful": r["successful"],
        "goal": r["window_goal"],
        "crash": r["window_crash"],
        "timeout": r["window_timeout"],
        "updates": r["updates"],
        "mean_steps": r["mean_steps"],
        "seconds": seconds,
        "saved": str(args.save) if args.save else None,  # without --save, nothing is written
    }
    if args.save:
        save_controller(
            args.save,
            weights=res.weights,
            world=world.to_dict(),
            params=out["params"],
            n_trials=n_trials,
            seed=args.seed,
            summary=out,
        )
    return emit(args, out, format_robot_training)


def format_robot_training(o: dict) -> str:
    w = o["window"]
    return "\n".join(
        [
            f"robot, {describe_learner(o['params'])}, eta = {o['params']['eta']}, "
            f"lambda = {o['params']['lam']}, gamma = {o['params']['gamma']}, "
            f"{o['trials']:,} trials (seed {o['seed']}), {o['seconds']:.1f} s, "
            f"status {o['status']}",
            f"  average final payoff, last {w:,} trials: {o['final_payoff']:.4f}"
            f"  (successful: {'yes' if o['successful'] else 'no'}, threshold 0.98)",
            f"  goal / crash / time-out, last {w:,} trials: {o['goal']} / {o['crash']} / "
            f"{o['timeout']}",
            f"  updates taken: {o['updates']:,}",
            f"  mean trial length, last {w:,} trials: {o['mean_steps']:.1f} steps",
            f"  saved: {o['saved']}"
            if o["saved"]
            else "  not saved (--save FILE keeps the controller for evaluate and show)",
        ]
    )


def add_parser(worlds):
    """The ``train robot`` parser."""
    p = worlds.add_parser(
        "robot",
        help="a robot controller (chapter 4's Q-learner or a chapter-5 learner)",
        description="`sarsalab train robot` trains a robot controller (chapter 4's Q-learner "
        "or, with --learner, a chapter-5 learner), and with --save FILE saves it for "
        "`evaluate` and `show`.",
    )
    add_record_options(p, MLPParams, ("rule",), note="q: ")
    add_record_options(p, NetParams, ("lam", "eta"))
    p.add_argument(
        "--trials", type=int, default=None, help=f"training trials (default {THESIS_TRIALS})"
    )
    add_record_options(p, MLPParams, ("corrected",), note="q: ")
    p.add_argument("--seed", type=int, default=0, help="seed (default %(default)s)")
    p.add_argument(
        "--save",
        help="write the controller file (for `evaluate` and `show`); without it nothing is written",
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument(
        "--learner", default=None,
        help="q (chapter 4's Q-learner, default), or a chapter-5 learner: "
        + ", ".join(LEARNERS),
    )  # fmt: skip
    p.add_argument(
        "--task", default=None,
        help="discrete (six actions, default for q), steering (angle only, speed d) or "
        "vector (angle and speed); default: the learner's",
    )  # fmt: skip
    add_record_options(p, MLPParams, ("method",), note="q: ")
    add_record_options(p, NetParams, ("gamma",))
    p.add_argument(
        "--damaged-sensor", action="store_true",
        help="goal angle without the mod (section 4.4.1)",
    )  # fmt: skip
    add_readings(p, "")
    p.add_argument("--jump", action="store_true", help="a 7th action: jump to a random free place")
    add_record_options(p, NetParams, ("hidden",))
    add_record_options(p, MLPParams, ("architecture",), note="q: ")
    p.add_argument(
        "--max-steps",
        type=int,
        default=None,
        help=f"steps before a time-out (default {default_of(RobotWorld, 'max_steps')})",
    )
    p.add_argument(
        "--world", dest="world_kind", default=None,
        help="rooms to train in: training (default), circles or big",
    )  # fmt: skip
    # the records' other fields after those above (which keep their place in the help)
    shown = {a.dest for a in p._actions}
    add_record_options(p, NetParams, tuple(n for n in NET_OPTIONS if n not in shown))
    add_record_options(p, ACParams, AC_OPTIONS, note="chapter 5: ")
    p.set_defaults(fn=cmd_train_robot)
    return p
