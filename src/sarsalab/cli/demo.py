"""``sarsalab demo``: the README's main job, Modified Q on the small track."""

from __future__ import annotations

from sarsalab.cli.common import emit


def cmd_demo(args) -> int:
    from sarsalab.demo import format_demo, run_demo

    s = run_demo(args.out, n_trials=args.trials, seed=args.seed)
    return emit(args, s, format_demo)


def add_parser(sub) -> None:
    """The ``demo`` command's parser."""
    p = sub.add_parser("demo", help="the README's main job: Modified Q on the small track")
    p.add_argument("--out", default="sarsalab-demo", help="output folder (default ./sarsalab-demo)")
    p.add_argument(
        "--trials", type=int, default=10_000, help="race-track training trials (default 10000)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(fn=cmd_demo)
