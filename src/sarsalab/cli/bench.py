"""``sarsalab bench racetrack|robot|gym``: steps per second, compiled vs plain Python."""

from __future__ import annotations

from sarsalab.cli.common import emit
from sarsalab.experiments.chapter4 import CRASH_DEFAULT, CRASH_MODES
from sarsalab.validation import ConfigError


def cmd_bench(args) -> int:
    from sarsalab.bench import bench_racetrack, format_bench
    from sarsalab.validation import check_int

    if args.target != "robot" and args.crash is not None:
        raise ConfigError("--crash applies to the robot only (bench robot --crash ...)")
    if args.target != "gym" and args.steps is not None:
        raise ConfigError("--steps applies to `sarsalab bench gym`")
    if args.target == "gym":
        from sarsalab.bench import bench_gym, format_bench_gym

        b = bench_gym(
            steps=check_int("steps", 50_000 if args.steps is None else args.steps, 1),
            numpy_steps=check_int(
                "python-steps", 10_000 if args.python_steps is None else args.python_steps, 1
            ),
            repeats=check_int("repeats", args.repeats, 1),
        )
        return emit(args, b, format_bench_gym)
    if args.target == "robot":
        from sarsalab.bench import bench_robot, format_bench_robot

        b = bench_robot(
            n_trials=check_int("trials", 2_000 if args.trials is None else args.trials, 1),
            numpy_steps=check_int(
                "python-steps", 20_000 if args.python_steps is None else args.python_steps, 1
            ),
            repeats=check_int("repeats", args.repeats, 1),
            crash=args.crash,
        )
        return emit(args, b, format_bench_robot)
    b = bench_racetrack(
        n_trials=check_int("trials", 100 if args.trials is None else args.trials, 1),
        python_steps=check_int(
            "python-steps", 100_000 if args.python_steps is None else args.python_steps, 1
        ),
        repeats=check_int("repeats", args.repeats, 1),
    )
    return emit(args, b, format_bench)


def add_parser(sub) -> None:
    """The ``bench`` command's parser."""
    p = sub.add_parser("bench", help="steps per second, compiled vs plain Python")
    p.add_argument(
        "target", choices=["racetrack", "robot", "gym"],
        help="what to measure (gym: SARSA(lambda) with tile coding on mountain car, fused, "
        "step-wise over the compiled twin and over Gymnasium)",
    )  # fmt: skip
    p.add_argument("--steps", type=int, default=None, help="gym: agent steps (default 50000)")
    p.add_argument(
        "--trials", type=int, default=None,
        help="trials per method (default 100 race track, 2000 robot)",
    )  # fmt: skip
    p.add_argument(
        "--python-steps", type=int, default=None,
        help="steps of the plain-Python / plain-NumPy reference (default 100000 race track, "
        "20000 robot)",
    )  # fmt: skip
    p.add_argument(
        "--repeats",
        type=int,
        default=3,
        help="time each method this many times and keep the best (default 3)",
    )
    p.add_argument(
        "--crash", choices=CRASH_MODES, default=None,
        help=f"robot: the worlds' crash test (default {CRASH_DEFAULT}; forward measures the "
        "work of the releases before issue 12)",
    )  # fmt: skip
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(fn=cmd_bench)
