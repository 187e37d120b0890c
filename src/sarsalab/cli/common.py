"""What the commands share: the scale options and how they read, the printing of
``--json`` or text, and the one-line errors (exit 2)."""

from __future__ import annotations

import argparse
import json
import os
import sys

from sarsalab.experiments.readings import READINGS
from sarsalab.experiments.scales import store_option
from sarsalab.experiments.store import DEFAULT_STORE

EXIT_BAD_INPUT = 2


def chapter_scale(chapter, args) -> dict:
    """The chapter's scale dict from the scale options given (see Chapter.scale)."""
    return chapter.scale(
        args.scale, runs=args.runs, epochs=args.epochs, trials=args.trials,
        **{k: getattr(args, k, None) for k in READINGS},
    )  # fmt: skip


#: the robot's readings (``--crash``, ``--crash-radius``, ...), options of run and report
READING_NAMES = tuple(READINGS)
SCALE_OPTIONS = ("scale", "runs", "epochs", "trials", *READING_NAMES, "seed")
DEFAULT_OUT = "sarsalab-report"


def scale_given(args) -> bool:
    """True if any option that selects a set of runs (``--scale``, ``--runs``, ``--epochs``,
    ``--trials``, a robot reading such as ``--crash``, ``--seed``) was given; their
    defaults are None for this."""
    return any(getattr(args, opt, None) is not None for opt in SCALE_OPTIONS)


#: the base seed of a sweep when --seed is not given
BASE_SEED = 0


def base_seed(args) -> int:
    return BASE_SEED if args.seed is None else args.seed


def same_options(args) -> str:
    """The scale and store options the user gave, so that a printed next step selects
    exactly the same runs.  If that leaves no scale option (none given, or only the
    defaults), it says ``--scale paper``: a bare ``sarsalab report X`` picks the store's one
    complete set of runs, so a printed next step must not depend on what else is stored."""
    parts = []
    if args.scale not in (None, "paper"):
        parts.append(f"--scale {args.scale}")
    for opt in ("runs", "epochs", "trials", *READING_NAMES):
        val = getattr(args, opt, None)
        if val is not None:
            parts.append(f"--{opt.replace('_', '-')} {val}")
    if args.seed:
        parts.append(f"--seed {args.seed}")
    if not parts:
        parts.append("--scale paper")
    return "".join(" " + p for p in parts) + store_suffix(args)


def dump(obj) -> None:
    print(json.dumps(obj, indent=2, sort_keys=True, default=float))


def emit(args, obj, render) -> int:
    """Print ``obj`` as JSON with ``--json``, else the text ``render(obj)``."""
    if args.json:
        dump(obj)
    else:
        print(render(obj))
    return 0


def store_suffix(args) -> str:
    """`` --store PATH`` unless the store is the default one."""
    return store_option(args.store)


def add_scale(p: argparse.ArgumentParser) -> None:
    # --scale and --seed default to None, not paper and 0, so that `report` can tell "no
    # scale options" (report the store's one complete set) from options given (scale_given)
    p.add_argument(
        "--scale",
        default=None,
        help="paper (the thesis's scale) or quick (a short look); default paper",
    )
    p.add_argument("--runs", type=int, help="runs per curve (overrides the scale)")
    p.add_argument(
        "--epochs", type=int, help="race track: epochs of 20 trials (overrides the scale)"
    )
    p.add_argument(
        "--trials",
        type=int,
        help="robot: trials of a run the thesis trains for 30,000 (overrides the scale; "
        "schedule, window and the 50,000-trial runs scale with it)",
    )
    add_readings(p, "robot: ")
    p.add_argument(
        "--seed", type=int, default=None, help=f"base seed of the sweep (default {BASE_SEED})"
    )
    p.add_argument(
        "--store",
        default=DEFAULT_STORE,
        help=f"SQLite results store (default ./{DEFAULT_STORE})",
    )


def add_readings(p, prefix: str, default: str | None = None, *, learner: bool = True) -> None:
    """One option per reading of the robot that the thesis leaves open (``--crash``,
    ``--crash-radius``, ``--angle-coding``, ``--turn-order``, ``--range-r``, ``--centres``,
    ``--gradient``), made from :data:`sarsalab.experiments.readings.READING_OPTIONS` with
    each default read from ``READINGS`` (``default`` names it instead, for a command whose
    default is the controller's own); ``learner`` False leaves out the learner's readings
    (src/sarsalab/envs/robot/__init__.py defines the world's)."""
    from sarsalab.experiments.readings import LEARNER_READINGS, READING_OPTIONS, READINGS

    for name, (what, values) in READING_OPTIONS.items():
        if not learner and name in LEARNER_READINGS:
            continue
        shown = default if default is not None else f"{READINGS[name]:g}" if isinstance(
            READINGS[name], float) else READINGS[name]  # fmt: skip
        kind = {"choices": values} if isinstance(values[0], str) else {"type": float}
        p.add_argument("--" + name.replace("_", "-"), default=None,
                       help=f"{prefix}{what} (default {shown})", **kind)  # fmt: skip


class Parser(argparse.ArgumentParser):
    """The parser of the command and of each sub-command: options spelled out in full
    (``allow_abbrev=False``: `readings crash --run` is refused, not read as `--runs`), and
    ``default_command``, the sub-command meant when the words start with an option or are
    none (`sarsalab train --track small` is `sarsalab train racetrack --track small`); a
    lone ``-h`` or ``--help`` still lists the sub-commands."""

    def __init__(self, *args, default_command: str | None = None, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)
        self.default_command = default_command

    def parse_known_args(self, args=None, namespace=None):
        if self.default_command is not None:
            args = list(sys.argv[1:] if args is None else args)
            if not args or (args[0].startswith("-") and args[0] not in ("-h", "--help")):
                args.insert(0, self.default_command)
        return super().parse_known_args(args, namespace)


def add_record_options(p, record, names: tuple[str, ...], *, note: str = "") -> None:
    """One option per field ``names`` of a parameter record (:mod:`sarsalab.params`):
    ``--field-name`` and the field's aliases, its help with the allowed values and the
    default read from the record; the option's own default is None, so that
    :func:`record_values` passes on only what was given and the record decides the rest.
    ``note`` heads each help (for example "q: " for options of one learner only)."""
    from sarsalab.params import default_of, spec_of

    for name in names:
        spec, default = spec_of(record, name), default_of(record, name)
        flags = ["--" + name.replace("_", "-"), *spec.aliases]
        if spec.kind == "bool":
            if default:  # --field / --no-field, the record's True when neither is given
                p.add_argument(*flags, dest=name, action=argparse.BooleanOptionalAction,
                               default=None, help=f"{note}{spec.help} (default on)")  # fmt: skip
            else:
                p.add_argument(*flags, dest=name, action="store_true", default=None,
                               help=f"{note}{spec.help}")  # fmt: skip
            continue
        kind = {"float": float, "int": int, "choice": str}[spec.kind]
        shown = f"{default:g}" if spec.kind == "float" else f"{default}"
        p.add_argument(*flags, dest=name, type=kind, default=None,
                       help=f"{note}{spec.help}, {spec.allowed()} (default {shown})")  # fmt: skip


def default_arg(fn, name: str):
    """The default of the keyword ``name`` of the library function ``fn`` (a driver's own
    settings, such as a training run's trial count, live in its signature): the command
    line shows and uses that value instead of writing it again."""
    import inspect

    default = inspect.signature(fn).parameters[name].default
    if default is inspect.Parameter.empty:
        raise KeyError(f"{fn.__name__}'s {name} has no default")
    return default


def record_values(args, names: tuple[str, ...]) -> dict:
    """The record fields among ``names`` that were given on the command line."""
    return {n: getattr(args, n) for n in names if getattr(args, n, None) is not None}


def dispatch(args, refused: str | None = None) -> int:
    """Run the command ``args`` names (``args.fn``); an error in the input prints one line
    naming the problem and returns :data:`EXIT_BAD_INPUT`, as does ``refused`` (options the
    command does not take, named by where they belong) before anything runs."""
    from sarsalab.envs.racetrack import TrackError
    from sarsalab.envs.robot import RoomError
    from sarsalab.experiments.store import MissingRuns, StoreError
    from sarsalab.experiments.sweep import ExecutorUnavailable
    from sarsalab.validation import ConfigError

    try:
        if refused is not None:
            raise ConfigError(refused)
        return args.fn(args)
    except (
        ConfigError,
        TrackError,
        RoomError,
        StoreError,
        MissingRuns,
        FileNotFoundError,
        ExecutorUnavailable,
    ) as e:
        print(f"sarsalab: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # e.g. `sarsalab list --json | head`: stop quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except KeyboardInterrupt:
        print(
            "\nsarsalab: interrupted; finished runs are in the store, run the same command "
            "again to do the rest",
            file=sys.stderr,
        )
        return 130
