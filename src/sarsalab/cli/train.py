"""``sarsalab train``: train one run, in one of three worlds, each a sub-command with its own
options (its module's ``add_parser``): ``train [racetrack]`` a race-track table (the
default, without a world word), ``train robot`` a robot controller, ``train gym ENV_ID``
the step-wise agent on a Gymnasium environment.  An option of another world is refused
naming the world it belongs to, from the worlds' own parsers."""

from __future__ import annotations

import functools

from sarsalab.cli import train_gym, train_racetrack, train_robot

#: each world's module and the command an error names it by
WORLDS = {
    "racetrack": (train_racetrack, "`sarsalab train [racetrack]`"),
    "robot": (train_robot, "`sarsalab train robot`"),
    "gym": (train_gym, "`sarsalab train gym ENV_ID`"),
}

_USAGE = """sarsalab train [racetrack] [options]
       sarsalab train robot [options]
       sarsalab train gym ENV_ID [options]"""


def add_parser(sub) -> None:
    """The ``train`` command's parser: one sub-parser per world."""
    p = sub.add_parser(
        "train",
        default_command="racetrack",
        usage=_USAGE,
        help="train one run: a race-track table (default), a robot controller or an agent on a "
        "Gymnasium environment",
        description="`sarsalab train [racetrack] --track small ...` trains a lookup table on a "
        "race track (the world when none is named); `sarsalab train robot ...` trains a robot "
        "controller (chapter 4's Q-learner or, with --learner, a chapter-5 learner); "
        "`sarsalab train gym ENV_ID ...` trains the step-wise agent on a Gymnasium "
        "environment.  With --save FILE each saves what it trained for `evaluate` and `show`.  "
        "Each world takes its own options: `sarsalab train WORLD --help` lists them.",
    )
    worlds = p.add_subparsers(
        dest="world", required=True, metavar="WORLD", title="worlds", prog=p.prog
    )
    parsers = {name: module.add_parser(worlds) for name, (module, _) in WORLDS.items()}
    taken = {name: {s for a in w._actions for s in a.option_strings} for name, w in parsers.items()}
    for name, w in parsers.items():
        w.set_defaults(misplaced=functools.partial(_misplaced, name, taken))


def _misplaced(world: str, taken: dict[str, set[str]], extra: list[str]) -> str | None:
    """The error for the words ``world``'s parser did not know (``extra``) if they are
    another world's options (with their values), a world's name or an environment id,
    naming where they belong; None (argparse's own error) if one is an option that no
    world takes."""
    opts = [w.split("=", 1)[0] for w in extra if w.startswith("-")]
    if not all(any(o in options for options in taken.values()) for o in opts):
        return None
    if world != "gym" and not extra[0].startswith("-") and extra[0] not in WORLDS:
        return f"an environment id is for `sarsalab train gym ENV_ID`, not {WORLDS[world][1]}"
    for word in extra:
        if word in WORLDS:
            return f"{word!r} names a world: it comes first, `sarsalab train {word} ...`"
        opt = word.split("=", 1)[0]
        where = [form for name, (_, form) in WORLDS.items() if opt in taken[name]]
        if opt.startswith("-") and where:
            return f"{opt} applies to {' and '.join(where)}, not to {WORLDS[world][1]}"
    return None
