"""``sarsalab report all|EXPERIMENT --html``: one self-contained HTML page of the
stored runs."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path

from sarsalab.cli.common import (
    DEFAULT_OUT,
    SCALE_OPTIONS,
    base_seed,
    chapter_scale,
    dump,
    scale_given,
    store_suffix,
)
from sarsalab.experiments.store import DEFAULT_STORE

#: how `report --html` picks one of several complete sets of an experiment's runs
HTML_SET_RULE = (
    "the store holds several complete sets of these runs; the page reports one: the "
    "readings of the robot world that are today's defaults first, then the most runs per "
    "curve or cell, then the longest runs, then the lowest base seed"
)


def _html_pick(chapter, sets: list[dict]) -> dict:
    """The set of runs the HTML report shows of several (:data:`HTML_SET_RULE`)."""
    from sarsalab.chapters import OPTIONAL
    from sarsalab.experiments.readings import READINGS

    def rank(o: dict):
        full = chapter.full_scale({k: v for k, v in o.items() if k != "seed"})
        readings = ("crash", *OPTIONAL) if chapter.crash else ()
        default = all(full[k] == READINGS[k] for k in readings)
        return (not default, -o["runs"], -o[chapter.length], o["seed"])

    return min(sets, key=rank)


def _html_command(args) -> str:
    """The `sarsalab report ... --html` command as given (for the page's provenance)."""
    parts = ["sarsalab", "report", args.experiment]
    for opt in SCALE_OPTIONS:
        val = getattr(args, opt, None)
        if val is not None:
            parts += [f"--{opt.replace('_', '-')}", str(val)]
    if str(args.store) != DEFAULT_STORE:
        parts += ["--store", str(args.store)]
    if str(args.out) != DEFAULT_OUT:
        parts += ["--out", str(args.out)]
    return shlex.join([*parts, "--html"])


def _scale_commands(chapter, eid: str, store_opt: str) -> list[dict]:
    """The `sarsalab run` command of each named scale of ``eid``, the paper's first."""
    what = {"paper": "the thesis's scale" if chapter.thesis else "the full scale",
            "quick": "a quick look"}  # fmt: skip
    return [{"command": f"sarsalab run {eid} --scale {name}{store_opt}",
             "what": what.get(name, f"scale {name}")}
            for name in chapter.experiments.SCALES]  # fmt: skip


def report_html(args) -> int:
    """`sarsalab report all|EXPERIMENT --html`: one self-contained HTML page
    (:mod:`sarsalab.report.html`) of every experiment named, each from the store's set of
    its runs (the scale options' set if given, else the one complete set, or of several the
    one :data:`HTML_SET_RULE` picks); an experiment without a complete set is listed with
    the `sarsalab run` command that makes it.  Each experiment's files go to
    ``--out/ID/`` as with `report`; the page is ``--out/report.html`` (``report-ID.html``
    for one experiment or chapter)."""
    from sarsalab.chapters import CHAPTERS, resolve, set_options, stored_sets
    from sarsalab.experiments.store import ResultStore, config_key
    from sarsalab.report.html import Entry, page_meta, page_summary, write_page

    if args.experiment == "all":
        targets = [(ch, ch.ids) for ch in CHAPTERS.values()]
    else:
        targets = [resolve(args.experiment)]
    if not Path(args.store).exists():
        first = "chapter2 --scale quick" if args.experiment == "all" else args.experiment
        raise FileNotFoundError(
            f"no results store at {args.store}; run `sarsalab run {first}"
            f"{store_suffix(args)}` first"
        )
    out = Path(args.out)
    name = "report.html" if args.experiment == "all" else f"report-{args.experiment}.html"
    store_opt = store_suffix(args)
    out_opt = "" if str(args.out) == DEFAULT_OUT else f" --out {shlex.quote(str(args.out))}"
    given = scale_given(args)
    entries, all_keys = [], set()
    with ResultStore(args.store) as store:
        for chapter, ids in targets:
            scale = chapter_scale(chapter, args) if given else None
            for i in ids:
                exp = chapter.experiments.get_experiment(i)
                entry = Entry(i, chapter.group, exp.title)
                why, others = None, []
                if given:
                    opts = {**scale, "seed": base_seed(args)}
                    keys = {config_key(c) for c in chapter.configs((i,), opts["seed"], scale)[i]}
                    lacking = len(keys) - len(store.done_keys(keys))
                    chosen = None if lacking else opts
                    if lacking:
                        entry.missing = (
                            f"{lacking} of the {len(keys)} runs of this set "
                            f"({set_options(chapter, opts)}) are not stored."
                        )
                        entry.todo = [
                            {"command": f"sarsalab run {i} {set_options(chapter, opts)}{store_opt}"}
                        ]
                else:
                    sets, unfinished = stored_sets(chapter, (i,), store)
                    chosen = _html_pick(chapter, sets) if sets else None
                    if len(sets) > 1:
                        why = HTML_SET_RULE + "."
                        others = [
                            f"sarsalab report {i} {set_options(chapter, o)}{store_opt}"
                            for o in sets
                            if o is not chosen
                        ]
                    if chosen is None and unfinished:
                        entry.missing = (
                            "The store holds unfinished sets of its runs; finish "
                            "one (only the missing runs are run)."
                        )
                        entry.todo = [
                            {"command": f"sarsalab run {i} {set_options(chapter, o)}{store_opt}"}
                            for o in unfinished
                        ]
                    elif chosen is None:
                        entry.missing = "The store holds no complete set of its runs."
                        entry.todo = _scale_commands(chapter, i, store_opt)
                if chosen is None:
                    entries.append(entry)
                    continue
                seed = chosen["seed"]
                sc = {k: v for k, v in chosen.items() if k != "seed"}
                print(f"report: {i} ({set_options(chapter, chosen)})", file=sys.stderr)
                rep = chapter.report
                data = rep.collect(exp, store, base_seed=seed, **chapter.full_scale(sc))
                entry.files = rep.write_report(exp, data, out / i)
                entry.summary = rep.summary(exp, data)
                entry.text = rep.format_table(entry.summary)
                entry.tables = rep.html_tables(entry.summary)
                entry.statement = rep.statement(entry.summary)
                entry.options = set_options(chapter, chosen)
                entry.made_by = f"sarsalab run {i} {entry.options}{store_opt}"
                entry.report_command = f"sarsalab report {i} {entry.options}{store_opt}{out_opt}"
                keys = {config_key(c) for c in chapter.configs((i,), seed, sc)[i]}
                entry.cost = store.run_times(keys)
                all_keys |= keys
                entry.why, entry.other_sets = why, others
                entries.append(entry)
        runs = store.run_times(all_keys)
    meta = page_meta(args.store, _html_command(args))
    meta["runs"] = runs
    if not given:  # a part with nothing in the store: the one command that makes all of it
        meta["chapter_todo"] = {ch.group: _scale_commands(ch, ch.group, store_opt)
                                for ch, ids in targets if len(ids) > 1}  # fmt: skip
    path = write_page(out / name, entries, meta, titles={ch.group: ch.title for ch, _ in targets})
    summ = page_summary(entries, meta, path)
    if args.json:
        dump(summ)
    else:
        missing = [e.id for e in entries if not e.reported]
        print(
            f"report: {summ['reported']} of {len(entries)} experiments reported from "
            f"{args.store}"
            + (f"; {len(missing)} not in the store (the page lists the command that makes "
               "each)" if missing else "")
        )  # fmt: skip
        print(f"wrote: {path} ({summ['bytes']:,} bytes)")
    return 0
