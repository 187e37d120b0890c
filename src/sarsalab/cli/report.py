"""``sarsalab report EXPERIMENT``: figures, curves and a table from the store."""

from __future__ import annotations

import shlex
from pathlib import Path

from sarsalab.cli.common import (
    DEFAULT_OUT,
    add_scale,
    base_seed,
    chapter_scale,
    dump,
    same_options,
    scale_given,
    store_suffix,
)
from sarsalab.cli.report_html import report_html
from sarsalab.validation import ConfigError


def cmd_report(args) -> int:
    """Report the runs selected by the scale options, as ``run`` made them.

    With no scale option at all (``--scale``, ``--runs``, ``--epochs``, ``--trials``,
    ``--crash``, ``--seed``), report the store's only complete set of runs of the experiment
    and say which (a line before the tables; ``selected`` in each ``--json`` summary); with
    several, exit 2 listing a command for each; with none, the paper scale at seed 0 as
    before, whose error names the ``run`` to do.  See :func:`sarsalab.chapters.stored_sets`
    for which sets are found."""
    from sarsalab.chapters import resolve, select_set, set_options, stored_sets
    from sarsalab.experiments.store import MissingRuns, ResultStore

    if args.html:
        return report_html(args)
    if args.experiment == "all":
        raise ConfigError("`sarsalab report all` writes the HTML report of every experiment: "
                          "add --html (or name one experiment or chapter)")  # fmt: skip
    chapter, ids = resolve(args.experiment)
    mod, rep = chapter.experiments, chapter.report
    scale = chapter_scale(chapter, args)
    seed = base_seed(args)
    if not Path(args.store).exists():
        raise FileNotFoundError(
            f"no results store at {args.store}; run "
            f"`sarsalab run {args.experiment}{same_options(args)}` first"
        )
    results = []
    selected = None
    with ResultStore(args.store) as store:
        if not scale_given(args):
            tail = store_suffix(args)
            if str(args.out) != DEFAULT_OUT:
                tail += f" --out {shlex.quote(str(args.out))}"
            chosen = select_set(
                chapter, args.experiment, ids, store, where=str(args.store), tail=tail
            )
            if chosen is not None:
                seed = chosen["seed"]
                scale = {k: v for k, v in chosen.items() if k != "seed"}
                selected = {"options": set_options(chapter, chosen), **chosen}
        for i in ids:
            exp = mod.get_experiment(i)
            try:
                data = rep.collect(exp, store, base_seed=seed, **chapter.full_scale(scale))
            except MissingRuns as e:
                unfinished = [] if scale_given(args) else stored_sets(chapter, ids, store)[1]
                if not unfinished:
                    raise
                todo = "".join(
                    f"\n  sarsalab run {args.experiment} {set_options(chapter, o)}"
                    f"{store_suffix(args)}"
                    for o in unfinished
                )
                raise MissingRuns(
                    f"{e}\nthe store also holds unfinished sets of {args.experiment} runs; "
                    f"finish one with:{todo}"
                ) from None
            files = rep.write_report(exp, data, Path(args.out) / i)
            summ = rep.summary(exp, data)
            summ["files"] = [str(f) for f in files]
            if selected is not None:
                summ["selected"] = selected
            results.append(summ)
    if args.json:
        dump(results if len(results) > 1 else results[0])
    else:
        if selected is not None:
            print(
                f"report: the store {args.store} holds one complete set of {args.experiment} "
                f"runs: {selected['options']}; reporting it"
            )
        for summ in results:
            print(rep.format_table(summ))
            print("wrote: " + ", ".join(summ["files"]))
            print()
    return 0


def add_parser(sub) -> None:
    """The ``report`` command's parser."""
    p = sub.add_parser(
        "report",
        help="figures (PNG), curves (CSV) and a table from the store",
        description="Figures, curves and a table of the runs that `sarsalab run` stored with "
        "the same scale options.  With no scale option (--scale, --runs, --epochs, --trials, "
        "--crash, --seed), it reports the store's only complete set of runs of the experiment "
        "and says which; if the store holds several, it lists the options of each.  "
        "`sarsalab report all --html` writes one self-contained HTML page of every "
        "experiment in the store (of several sets, the one with today's default readings and "
        "the most runs), listing each missing one with the command that makes it.",
    )
    p.add_argument("experiment", help="experiment id (see `sarsalab list`), or `all` with --html")
    add_scale(p)
    p.add_argument(
        "--out",
        default=DEFAULT_OUT,
        help=f"output folder (default ./{DEFAULT_OUT}; one sub-folder per experiment)",
    )
    p.add_argument(
        "--html",
        action="store_true",
        help="also write one self-contained HTML page (OUT/report.html for `all`, else "
        "OUT/report-EXPERIMENT.html): figures inline, the thesis beside ours, provenance; "
        "an experiment missing from the store is listed with the command that makes it",
    )
    p.add_argument("--json", action="store_true", help="print the numbers as JSON")
    p.set_defaults(fn=cmd_report)
