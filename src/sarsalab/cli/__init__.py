"""The ``sarsalab`` command: a thin layer over the library.

The experiments that ``list``, ``run`` and ``report`` know, and how each chapter's scale
options and stored sets of runs read, are :data:`sarsalab.chapters.CHAPTERS`.  Every
command that prints a table also takes ``--json``.  Errors in the input (unknown
names, out-of-range parameters, bad files) print one line naming the problem and exit 2.
"""

from __future__ import annotations

import argparse

from sarsalab import __version__
from sarsalab.cli import bench, demo, evaluate, listing, readings, report, run, show, train
from sarsalab.cli.common import EXIT_BAD_INPUT, Parser, dispatch

__all__ = ["EXIT_BAD_INPUT", "build_parser", "main"]

#: the commands in the order ``sarsalab --help`` lists them
COMMANDS = (listing, run, report, readings, bench, demo, train, evaluate, show)


def build_parser() -> argparse.ArgumentParser:
    """The ``sarsalab`` parser: each command's own (its module's ``add_parser``)."""
    # allow_abbrev=False here and in every sub-command's parser (common.Parser): an option is
    # spelled out in full, so `readings crash --run` is refused, not read as `--runs`
    parser = Parser(
        prog="sarsalab",
        description="Rummery (1995), Problem Solving with Reinforcement Learning: the "
        "algorithms and the thesis's experiments.",
    )
    parser.add_argument("--version", action="version", version=f"sarsalab {__version__}")
    sub = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", parser_class=Parser
    )
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    # parse_args's refusal of what no option takes, unless the command names where those
    # options belong (``misplaced``: the worlds of `train`), then exit 2 as for bad input
    misplaced = getattr(args, "misplaced", None)
    refused = misplaced(extra) if extra and misplaced is not None else None
    if extra and refused is None:
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    return dispatch(args, refused)
