"""``sarsalab bench racetrack|robot|gym``: steps per second, compiled vs plain Python."""

from __future__ import annotations

from sarsalab.cli.common import default_arg, emit
from sarsalab.experiments.readings import CRASH_DEFAULT, CRASH_MODES
from sarsalab.validation import ConfigError

#: each target's bench function and the options it takes -> its keyword
_OPTIONS = {
    "racetrack": ("bench_racetrack", {"trials": "n_trials", "python_steps": "python_steps"}),
    "robot": ("bench_robot", {"trials": "n_trials", "python_steps": "numpy_steps"}),
    "gym": ("bench_gym", {"steps": "steps", "python_steps": "numpy_steps"}),
}


def cmd_bench(args) -> int:
    import sarsalab.bench as B
    from sarsalab.validation import check_int

    if args.target != "robot" and args.crash is not None:
        raise ConfigError("--crash applies to the robot only (bench robot --crash ...)")
    if args.target != "gym" and args.steps is not None:
        raise ConfigError("--steps applies to `sarsalab bench gym`")
    if args.target == "gym" and args.trials is not None:
        raise ConfigError("--trials applies to `sarsalab bench racetrack|robot`")
    name, keywords = _OPTIONS[args.target]
    # only what was given is passed on: the bench functions hold the defaults
    given = {kw: check_int(opt.replace("_", "-"), getattr(args, opt), 1)
             for opt, kw in keywords.items() if getattr(args, opt) is not None}  # fmt: skip
    if args.repeats is not None:
        given["repeats"] = check_int("repeats", args.repeats, 1)
    if args.target == "robot":
        given["crash"] = args.crash
    b = getattr(B, name)(**given)
    fmt = {"racetrack": B.format_bench, "robot": B.format_bench_robot, "gym": B.format_bench_gym}
    return emit(args, b, fmt[args.target])


def _defaults(option: str) -> str:
    """The defaults of ``option`` per target, read from the bench functions."""
    import sarsalab.bench as B

    return ", ".join(f"{default_arg(getattr(B, name), kws[option]):,} {target}"
                     for target, (name, kws) in _OPTIONS.items() if option in kws)  # fmt: skip


def add_parser(sub) -> None:
    """The ``bench`` command's parser."""
    p = sub.add_parser("bench", help="steps per second, compiled vs plain Python")
    p.add_argument(
        "target", choices=["racetrack", "robot", "gym"],
        help="what to measure (gym: SARSA(lambda) with tile coding on mountain car, fused, "
        "step-wise over the compiled twin and over Gymnasium)",
    )  # fmt: skip
    p.add_argument(
        "--steps", type=int, default=None, help=f"gym: agent steps (default {_defaults('steps')})"
    )
    p.add_argument(
        "--trials", type=int, default=None,
        help=f"trials per method (default {_defaults('trials')})",
    )  # fmt: skip
    p.add_argument(
        "--python-steps", type=int, default=None,
        help="steps of the plain-Python / plain-NumPy reference (default "
        f"{_defaults('python_steps')})",
    )  # fmt: skip
    import sarsalab.bench as B

    repeats = default_arg(B.bench_robot, "repeats")
    p.add_argument(
        "--repeats", type=int, default=None,
        help=f"time each method this many times and keep the best (default {repeats})",
    )  # fmt: skip
    p.add_argument(
        "--crash", choices=CRASH_MODES, default=None,
        help=f"robot: the worlds' crash test (default {CRASH_DEFAULT}; forward measures the "
        "work of the releases before issue 12)",
    )  # fmt: skip
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(fn=cmd_bench)
