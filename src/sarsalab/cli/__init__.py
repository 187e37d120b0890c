"""The ``sarsalab`` command: a thin layer over the library.

The experiments that ``list``, ``run`` and ``report`` know, and how each chapter's scale
options and stored sets of runs read, are :data:`sarsalab.chapters.CHAPTERS`.  Every
command that prints a table also takes ``--json``.  Errors in the input (unknown
names, out-of-range parameters, bad files) print one line naming the problem and exit 2.
"""

from __future__ import annotations

import argparse
import functools

from sarsalab import __version__
from sarsalab.cli import bench, demo, evaluate, listing, readings, report, run, show, train
from sarsalab.cli.common import EXIT_BAD_INPUT, dispatch

__all__ = ["EXIT_BAD_INPUT", "build_parser", "main"]

#: the commands in the order ``sarsalab --help`` lists them
COMMANDS = (listing, run, report, readings, bench, demo, train, evaluate, show)


def build_parser() -> argparse.ArgumentParser:
    """The ``sarsalab`` parser: each command's own (its module's ``add_parser``)."""
    # allow_abbrev=False here and in every sub-command's parser (parser_class): an option is
    # spelled out in full, so `readings crash --run` is refused, not read as `--runs`
    parser = argparse.ArgumentParser(
        prog="sarsalab",
        allow_abbrev=False,
        description="Rummery (1995), Problem Solving with Reinforcement Learning: the "
        "algorithms and the thesis's experiments.",
    )
    parser.add_argument("--version", action="version", version=f"sarsalab {__version__}")
    sub = parser.add_subparsers(
        dest="command",
        required=True,
        metavar="COMMAND",
        parser_class=functools.partial(argparse.ArgumentParser, allow_abbrev=False),
    )
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    return dispatch(build_parser().parse_args(argv))
