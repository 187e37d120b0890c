"""``sarsalab demo``: the README's main job, Modified Q on the small track."""

from __future__ import annotations

from sarsalab.cli.common import default_arg, emit


def cmd_demo(args) -> int:
    from sarsalab.demo import format_demo, run_demo

    s = run_demo(args.out, n_trials=args.trials, seed=args.seed)
    return emit(args, s, format_demo)


def add_parser(sub) -> None:
    """The ``demo`` command's parser."""
    p = sub.add_parser("demo", help="the README's main job: Modified Q on the small track")
    from sarsalab.demo import run_demo

    # the demo's defaults are run_demo's
    out, trials, seed = (default_arg(run_demo, k) for k in ("out", "n_trials", "seed"))
    p.add_argument("--out", default=out, help=f"output folder (default ./{out})")
    p.add_argument(
        "--trials", type=int, default=trials, help=f"race-track training trials (default {trials})"
    )
    p.add_argument("--seed", type=int, default=seed, help=f"seed (default {seed})")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(fn=cmd_demo)
