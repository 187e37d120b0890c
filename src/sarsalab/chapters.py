"""The experiment families in one registry: what ``sarsalab list``, ``run`` and ``report``
(also ``report --html``) read.

A family is one registered :class:`Chapter`: the thesis's chapter 2 (the race track),
chapter 4 (the robot's six fixed actions, MLP Q-learners), chapter 5 (real-valued actions)
and, beyond the thesis, Sutton & Barto's mountain car (``suttonbarto``: figs 10.1, 10.2,
12.10, 12.11 of their 2nd edition), the classic-control table (``gymclassic``) and today's
agents beside the thesis's (``sb3``: ``modern``).  Each has an experiments module
(:data:`EXPERIMENTS_INTERFACE`: its experiments, their runs, one run, their cost, its named
scales) and a report module (:data:`REPORT_INTERFACE`: the stored runs of a set, its
summary, its files and text table, and its summary's tables on the HTML page), both
checked when the chapter is made.  A :class:`Chapter` names both, with what differs
between the families on the command line and the page: the option that sets a run's length
(``--epochs`` of 20 race-track trials, ``--trials`` of a run the thesis trains for 30,000
trials, or, for the book's mountain car, ``--trials`` as the most episodes of a run),
whether runs take a crash test (``--crash``, the robot's), how messages name its
experiments, the heading of its part of the HTML page and whether it is one of the
thesis's chapters.  An experiments module may say how its scale reads in words
(``scale_text``) and check what its runs need before any is run (``check_extra``).  Adding
a family is an experiments module, a report module and one row of :data:`CHAPTERS`.

A *scale* is the dict of a chapter's scale options as ``run`` and ``report`` pass them on
(:meth:`Chapter.scale`): ``{"runs", "epochs"}`` for chapter 2, ``{"runs", "trials",
"crash"}`` for chapters 4 and 5, ``{"runs", "trials"}`` for the book's mountain car; the
base seed is kept apart.  A *set* of runs is a scale plus ``"seed"``: what ``sarsalab run``
records in the store (``ResultStore.add_sweep``) and what :func:`stored_sets` finds there,
so that ``sarsalab report`` without options can report the store's one complete set.

Imports run down only: this module reads ``experiments/`` and ``report/``, and is read by
the command line alone.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from types import ModuleType

from sarsalab.experiments import chapter2, chapter4, chapter5, gymclassic, sb3, suttonbarto
from sarsalab.experiments.readings import LEGACY, OPTIONAL, READINGS
from sarsalab.experiments.scales import scale_options
from sarsalab.experiments.store import ResultStore, config_key
from sarsalab.report import chapter2 as report2
from sarsalab.report import chapter4 as report4
from sarsalab.report import chapter5 as report5
from sarsalab.report import gymclassic as report_gym
from sarsalab.report import sb3 as report_sb3
from sarsalab.report import suttonbarto as report_sb
from sarsalab.validation import ConfigError

__all__ = [
    "CHAPTERS",
    "EXPERIMENTS_INTERFACE",
    "REPORT_INTERFACE",
    "Chapter",
    "resolve",
    "select_set",
    "set_options",
    "set_scale",
    "stored_sets",
]

#: what a family's experiments module provides: ``EXPERIMENTS`` (id -> experiment, each
#: with its ``title``), ``SCALES`` (the named scales), ``get_experiment(id)``,
#: ``resolve_scale(name, runs, length)``, ``experiment_configs(exp, base_seed=, **scale)``
#: (its runs' configurations), ``run_config(config)`` (one run, a pure function of its
#: configuration) and ``cost(config)`` (for the order runs are started in)
EXPERIMENTS_INTERFACE = ("EXPERIMENTS", "SCALES", "get_experiment", "resolve_scale",
                         "experiment_configs", "run_config", "cost")  # fmt: skip
#: what a family's report module provides: ``collect(exp, store, base_seed=, **scale)``
#: (the stored runs of a set, or MissingRuns naming the command that makes them),
#: ``summary(exp, data)`` (its numbers, a JSON-able dict), ``write_report(exp, data, out)``
#: (its files), ``format_table(summary)`` (the text ``sarsalab report`` prints),
#: ``html_tables(summary)`` (its numbers as the HTML page's tables,
#: :class:`sarsalab.report.tables.Table`) and ``statement(summary)`` (the ``(label, text)``
#: line the page heads them with: the thesis's words, the book's figure, the protocol)
REPORT_INTERFACE = ("collect", "summary", "write_report", "format_table", "html_tables",
                    "statement")  # fmt: skip


@dataclass(frozen=True)
class Chapter:
    """One experiment family (a chapter of the thesis, or one beyond it) as the command
    line sees it.

    ``group`` is the id that names all its experiments at once (``chapter2``, ...);
    ``experiments`` and ``report`` its two modules (:data:`EXPERIMENTS_INTERFACE`,
    :data:`REPORT_INTERFACE`; a module lacking any of it is refused here); ``length`` the
    scale option that sets a run's length (``epochs`` or ``trials``); ``crash`` whether its
    runs take a crash test; ``what`` how messages name its experiments; ``title`` the
    heading of its part of the HTML page; ``thesis`` whether it is one of the thesis's
    chapters (its paper scale is the thesis's)."""

    group: str
    experiments: ModuleType
    report: ModuleType
    length: str
    crash: bool
    what: str
    title: str
    thesis: bool

    def __post_init__(self):
        for mod, names in ((self.experiments, EXPERIMENTS_INTERFACE),
                           (self.report, REPORT_INTERFACE)):  # fmt: skip
            lacking = [n for n in names if not hasattr(mod, n)]
            if lacking:
                raise TypeError(
                    f"{self.group}: the module {mod.__name__} lacks {', '.join(lacking)}"
                )
        if self.length not in ("epochs", "trials"):
            raise ValueError(f"{self.group}: length must be epochs or trials, not {self.length!r}")
        if not self.title:
            raise ValueError(f"{self.group}: a chapter needs a title")

    @property
    def ids(self) -> tuple[str, ...]:
        """Its experiment ids, in the thesis's order."""
        return tuple(self.experiments.EXPERIMENTS)

    @property
    def options(self) -> tuple[str, ...]:
        """The keys every one of its scale dicts has (the robot's may add :data:`OPTIONAL`
        readings that are not the default)."""
        return ("runs", self.length, "crash") if self.crash else ("runs", self.length)

    def scale(
        self,
        name: str | None = None,
        *,
        runs: int | None = None,
        epochs: int | None = None,
        trials: int | None = None,
        **readings,
    ) -> dict:
        """The scale dict of the named scale (None: paper) with the options given (the
        robot's readings as keywords of :data:`sarsalab.experiments.readings.READINGS`, None
        for the default), validated; an option of another chapter (``--trials`` for the race
        track, ``--epochs`` or ``--crash`` ... for the robot) is refused with a ConfigError
        saying which option this chapter takes.  The robot's readings other than ``crash``
        are in the dict only when they are not the legacy values."""
        unknown = sorted(set(readings) - set(READINGS))
        if unknown:
            raise ConfigError(
                f"unknown reading {unknown[0]!r}; valid readings are: {', '.join(READINGS)}"
            )
        given = (("epochs", epochs), ("trials", trials), *readings.items())
        for opt, val in given:
            if val is not None and opt not in self.options and not (self.crash and opt in OPTIONAL):
                flag = "--" + opt.replace("_", "-")
                raise ConfigError(
                    f"{flag} applies to {_owners(opt)}; {self.what} take --{self.length}"
                )
        length = epochs if self.length == "epochs" else trials
        r, n = self.experiments.resolve_scale(name or "paper", runs, length)
        out = {"runs": r, self.length: n}
        if self.crash:
            chosen = {k: v for k, v in readings.items() if v is not None}
            out.update(self.experiments.world_readings(**{**READINGS, **chosen}))
        return out

    def scale_text(self, scale: dict) -> str:
        """A scale dict in words (``sarsalab run``'s summary line): the experiments
        module's ``scale_text`` if it has one."""
        describe = getattr(self.experiments, "scale_text", None)
        if describe is not None:
            return describe(scale)
        if self.length == "epochs":
            return f"{scale['runs']} per curve, {scale['epochs']} epochs of 20 trials"
        extra = "".join(f", {k.replace('_', ' ')} {scale[k]}" for k in OPTIONAL if k in scale)
        return (
            f"{scale['runs']} per cell, {scale['trials']:,} trials per 30,000-trial run, "
            f"crash test {scale['crash']}{extra}"
        )

    def full_scale(self, scale: dict) -> dict:
        """``scale`` with every reading it leaves out at its legacy value: a scale dict, like
        a run's world, lists the optional readings only when they are not the legacy ones
        (:data:`sarsalab.experiments.readings.LEGACY`), which need not be today's defaults."""
        if not self.crash:
            return dict(scale)
        return {**{k: LEGACY[k] for k in OPTIONAL}, **scale}

    def configs(self, ids: Sequence[str], base_seed: int, scale: dict) -> dict[str, list[dict]]:
        """Experiment id -> the configurations of all its runs at ``scale``."""
        mod = self.experiments
        per_exp = {}
        for i in ids:
            exp = mod.get_experiment(i)
            cfgs = mod.experiment_configs(exp, base_seed=base_seed, **self.full_scale(scale))
            per_exp[i] = [c for cs in cfgs.values() for c in cs]
        return per_exp


CHAPTERS: dict[str, Chapter] = {
    c.group: c
    for c in (
        Chapter("chapter2", chapter2, report2, "epochs", False,
                "the race-track experiments (chapter 2)",
                title="Chapter 2: Q-learning rules on the race track", thesis=True),
        Chapter("chapter4", chapter4, report4, "trials", True,
                "the robot experiments (chapters 4-5)",
                title="Chapters 3-4: on-line MLP Q-learners on the robot", thesis=True),
        Chapter("chapter5", chapter5, report5, "trials", True,
                "the robot experiments (chapters 4-5)",
                title="Chapter 5: real-valued actions (AHC, Q-AHC)", thesis=True),
        Chapter("suttonbarto", suttonbarto, report_sb, "trials", False,
                "Sutton & Barto's mountain-car experiments",
                title="Sutton & Barto: mountain car (2nd edition, chapters 10 and 12)",
                thesis=False),
        Chapter("gymclassic", gymclassic, report_gym, "trials", False,
                "the gym-classic experiments",
                title="Gymnasium classic control (beyond the thesis)", thesis=False),
        Chapter("sb3", sb3, report_sb3, "trials", False, "the modern experiments",
                title="Today's agents beside the thesis's: DQN and PPO against Modified Q "
                "(beyond the thesis)", thesis=False),
    )
}  # fmt: skip


def _owners(opt: str) -> str:
    """The families a length or crash-test option belongs to, in the words of their
    ``what`` (for the message that refuses it elsewhere)."""
    whats = dict.fromkeys(
        c.what for c in CHAPTERS.values() if opt == c.length or (c.crash and opt in READINGS)
    )
    names = list(whats)
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def resolve(eid: str) -> tuple[Chapter, tuple[str, ...]]:
    """``(chapter, experiment ids)`` of an experiment id or a chapter's group id, or a
    ConfigError listing every valid id."""
    if eid in CHAPTERS:
        return CHAPTERS[eid], CHAPTERS[eid].ids
    for chapter in CHAPTERS.values():
        if eid in chapter.experiments.EXPERIMENTS:
            return chapter, (eid,)
    valid = [i for c in CHAPTERS.values() for i in c.ids] + list(CHAPTERS)
    raise ConfigError(f"unknown experiment {eid!r}; valid experiments are: {', '.join(valid)}")


# --------------------------------------------------------------------------------------------
# sets of runs in a store


def set_scale(chapter: Chapter, opts) -> dict | None:
    """The scale dict of a recorded set (a scale dict plus ``seed``), or None if the record
    is not one of this chapter's (other keys, or values the options refuse)."""
    if not isinstance(opts, dict):
        return None
    names = set(chapter.options) | {"seed"}
    seed = opts.get("seed")
    extra = set(opts) - names
    if (
        not names <= set(opts)
        or (extra and not (chapter.crash and extra <= set(OPTIONAL)))
        or not isinstance(seed, int)
        or isinstance(seed, bool)
    ):
        return None
    given = {k: v for k, v in opts.items() if k != "seed"}
    # a reading the record leaves out is the legacy value, as in a run's world
    try:
        scale = chapter.scale("paper", **chapter.full_scale(given))
    except (ConfigError, TypeError):
        return None
    return scale if scale == given else None


def set_options(chapter: Chapter, opts: dict) -> str:
    """The options that select exactly the set ``opts`` (a scale dict plus ``seed``) of
    one of the chapter's experiments (:func:`sarsalab.experiments.scales.scale_options`):
    they always start with ``--scale``, so they are never the bare form that picks a set by
    itself."""
    readings = {"readings": READINGS, "legacy": LEGACY} if chapter.crash else {}
    return scale_options(chapter.experiments.SCALES, chapter.length, opts, **readings)


def stored_sets(
    chapter: Chapter, ids: Sequence[str], store: ResultStore
) -> tuple[list[dict], list[dict]]:
    """``(complete, unfinished)`` sets of runs of the experiments ``ids`` in ``store``, each
    a scale dict plus ``seed``, in a fixed order.

    The candidates are the option sets ``sarsalab run`` recorded (``ResultStore.sweeps``)
    for any of ``ids`` or their chapter group, and the named scales (paper, quick) at seed 0,
    which also finds the sets of stores written before runs were recorded.  A candidate is
    complete when every configuration ``experiment_configs`` gives for it, for every one of
    ``ids``, is stored.  A named scale that was never recorded and whose runs all belong to
    a larger complete set (say quick's 5 runs inside a recorded ``--runs 10 --epochs 50``)
    is part of that set, not one of its own.  ``unfinished`` are the recorded candidates that
    are not complete.
    """
    cands: dict[str, tuple[dict, bool]] = {}
    for opts in store.sweeps([chapter.group, *ids]):
        if set_scale(chapter, opts) is not None:
            cands.setdefault(json.dumps(opts, sort_keys=True), (opts, True))
    for name in chapter.experiments.SCALES:
        opts = {**chapter.scale(name), "seed": 0}
        cands.setdefault(json.dumps(opts, sort_keys=True), (opts, False))
    complete, unfinished = [], []
    for opts, recorded in cands.values():
        scale = {k: v for k, v in opts.items() if k != "seed"}
        per_exp = chapter.configs(ids, opts["seed"], scale)
        keys = frozenset(config_key(c) for cs in per_exp.values() for c in cs)
        if len(store.done_keys(keys)) == len(keys):
            complete.append((opts, recorded, keys))
        elif recorded:
            unfinished.append(opts)
    sets = [
        opts
        for opts, recorded, keys in complete
        if recorded or not any(keys < other for _, _, other in complete)
    ]

    def order(o: dict):
        readings = tuple(str(o.get(k, LEGACY.get(k, ""))) for k in READINGS)
        return (o["seed"], *readings, o["runs"], o.get("epochs", o.get("trials")))

    return sorted(sets, key=order), sorted(unfinished, key=order)


def select_set(
    chapter: Chapter, eid: str, ids: Sequence[str], store: ResultStore, *, where: str, tail: str
) -> dict | None:
    """The set of runs ``report`` without scale options reports: the store's only complete
    set (see :func:`stored_sets`), None if there is none (the caller reports paper at seed
    0, as before, and its MissingRuns says what to run); several are refused with a
    ConfigError listing a ``sarsalab report eid ...`` command that selects each (``where``
    names the store as the user gave it, ``tail`` ends each command: the store and output
    options that are not the defaults)."""
    sets, _ = stored_sets(chapter, ids, store)
    if len(sets) <= 1:
        return sets[0] if sets else None
    cmds = [f"  sarsalab report {eid} {set_options(chapter, o)}{tail}" for o in sets]
    raise ConfigError(
        f"the store {where} holds {len(sets)} complete sets of {eid} runs; "
        "say which to report:\n" + "\n".join(cmds)
    )
