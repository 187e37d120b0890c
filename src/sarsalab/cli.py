"""The ``sarsalab`` command: a thin layer over the library.

The experiments that ``list``, ``run`` and ``report`` know, and how each chapter's scale
options and stored sets of runs read, are :data:`sarsalab.chapters.CHAPTERS`.  Every
command that prints a table also takes ``--json``.  Errors in the input (unknown
names, out-of-range parameters, bad files) print one line naming the problem and exit 2.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import shlex
import sys
import time
from pathlib import Path

from sarsalab import __version__
from sarsalab.experiments.chapter4 import (
    ANGLE_DEFAULT,
    CRASH_DEFAULT,
    CRASH_MODES,
    LEARNER_READINGS,
    READINGS,
)
from sarsalab.experiments.scales import store_option
from sarsalab.experiments.store import DEFAULT_STORE
from sarsalab.validation import ConfigError

EXIT_BAD_INPUT = 2


def _scale(chapter, args) -> dict:
    """The chapter's scale dict from the scale options given (see Chapter.scale)."""
    return chapter.scale(
        args.scale, runs=args.runs, epochs=args.epochs, trials=args.trials,
        **{k: getattr(args, k, None) for k in READINGS},
    )  # fmt: skip


#: the robot's readings (``--crash``, ``--crash-radius``, ...), options of run and report
_READING_OPTIONS = tuple(READINGS)
_SCALE_OPTIONS = ("scale", "runs", "epochs", "trials", *_READING_OPTIONS, "seed")
_DEFAULT_OUT = "sarsalab-report"


def _scale_given(args) -> bool:
    """True if any option that selects a set of runs (``--scale``, ``--runs``, ``--epochs``,
    ``--trials``, a robot reading such as ``--crash``, ``--seed``) was given; their
    defaults are None for this."""
    return any(getattr(args, opt, None) is not None for opt in _SCALE_OPTIONS)


def _base_seed(args) -> int:
    return 0 if args.seed is None else args.seed


def _same_options(args) -> str:
    """The scale and store options the user gave, so that a printed next step selects
    exactly the same runs.  If that leaves no scale option (none given, or only the
    defaults), it says ``--scale paper``: a bare ``sarsalab report X`` picks the store's one
    complete set of runs, so a printed next step must not depend on what else is stored."""
    parts = []
    if args.scale not in (None, "paper"):
        parts.append(f"--scale {args.scale}")
    for opt in ("runs", "epochs", "trials", *_READING_OPTIONS):
        val = getattr(args, opt, None)
        if val is not None:
            parts.append(f"--{opt.replace('_', '-')} {val}")
    if args.seed:
        parts.append(f"--seed {args.seed}")
    if not parts:
        parts.append("--scale paper")
    return "".join(" " + p for p in parts) + _store_option(args)


def _dump(obj) -> None:
    print(json.dumps(obj, indent=2, sort_keys=True, default=float))


def _emit(args, obj, render) -> int:
    """Print ``obj`` as JSON with ``--json``, else the text ``render(obj)``."""
    if args.json:
        _dump(obj)
    else:
        print(render(obj))
    return 0


# --------------------------------------------------------------------------------------------
# commands


def cmd_list(args) -> int:
    from sarsalab.chapters import CHAPTERS

    rows = [
        {"id": e.id, "what": e.title, "chapter": g}
        for g, ch in CHAPTERS.items()
        for e in ch.experiments.EXPERIMENTS.values()
    ]
    rows += [{"id": g, "what": "all of " + ", ".join(ch.ids)} for g, ch in CHAPTERS.items()]
    if args.json:
        _dump(rows)
    else:
        w = max(len(r["id"]) for r in rows)
        for r in rows:
            print(f"{r['id']:<{w}}  {r['what']}")
    return 0


def cmd_run(args) -> int:
    from sarsalab.chapters import resolve
    from sarsalab.experiments.store import ResultStore, config_key
    from sarsalab.experiments.sweep import check_executor, run_sweep

    check_executor(args.executor, args.address)  # before the store is opened or made
    chapter, ids = resolve(args.experiment)
    check_extra = getattr(chapter.experiments, "check_extra", None)
    if check_extra is not None:  # an optional extra the runs need (modern: SB3), before any work
        check_extra()
    scale = _scale(chapter, args)
    seed = _base_seed(args)
    per_exp = chapter.configs(ids, seed, scale)
    unique = {config_key(c): c for cs in per_exp.values() for c in cs}
    configs = sorted(unique.values(), key=chapter.experiments.cost, reverse=True)
    t0 = time.perf_counter()
    with ResultStore(args.store) as store:
        summary = run_sweep(
            configs,
            chapter.experiments.run_config,
            store,
            workers=args.workers,
            executor=args.executor,
            address=args.address,
            experiment=args.experiment,
            progress=not args.no_progress,
            desc=args.experiment,
        )
        for i, cs in per_exp.items():
            store.tag_many([config_key(c) for c in cs], i)
        # what `report` without options looks for (chapters.select_set); written once the sweep
        # is done, like the tags, and checked for completeness when it is read
        store.add_sweep([args.experiment, *ids], {**scale, "seed": seed})
    out = {
        "experiment": args.experiment,
        **scale,
        "store": str(args.store),
        "distinct_runs": summary.total,
        "already_done": summary.already_done,
        "ran": summary.ran,
        "diverged": summary.diverged,
        "wall_seconds": time.perf_counter() - t0,
        "executor": args.executor,
        "next": f"sarsalab report {args.experiment}{_same_options(args)}",
        "next_html": f"sarsalab report all --html{_store_option(args)}",
    }
    if args.json:
        _dump(out)
    else:
        print(
            f"{args.experiment}: {summary.total} distinct runs ({chapter.scale_text(scale)}): "
            f"{summary.already_done} already in {args.store}, {summary.ran} run now "
            f"({summary.diverged} diverged) in {out['wall_seconds']:.1f} s"
            + (" on Ray" if args.executor == "ray" else "")
        )
        print(f"next: {out['next']}")
        print(f"  or, one web page of everything in the store: {out['next_html']}")
    return 0


def _store_option(args) -> str:
    """`` --store PATH`` unless the store is the default one."""
    return store_option(args.store)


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
        return _report_html(args)
    if args.experiment == "all":
        raise ConfigError("`sarsalab report all` writes the HTML report of every experiment: "
                          "add --html (or name one experiment or chapter)")  # fmt: skip
    chapter, ids = resolve(args.experiment)
    mod, rep = chapter.experiments, chapter.report
    scale = _scale(chapter, args)
    seed = _base_seed(args)
    if not Path(args.store).exists():
        raise FileNotFoundError(
            f"no results store at {args.store}; run "
            f"`sarsalab run {args.experiment}{_same_options(args)}` first"
        )
    results = []
    selected = None
    with ResultStore(args.store) as store:
        if not _scale_given(args):
            tail = _store_option(args)
            if str(args.out) != _DEFAULT_OUT:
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
                unfinished = [] if _scale_given(args) else stored_sets(chapter, ids, store)[1]
                if not unfinished:
                    raise
                todo = "".join(
                    f"\n  sarsalab run {args.experiment} {set_options(chapter, o)}"
                    f"{_store_option(args)}"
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
        _dump(results if len(results) > 1 else results[0])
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


#: how `report --html` picks one of several complete sets of an experiment's runs
HTML_SET_RULE = (
    "the store holds several complete sets of these runs; the page reports one: the "
    "readings of the robot world that are today's defaults first, then the most runs per "
    "curve or cell, then the longest runs, then the lowest base seed"
)


def _html_pick(chapter, sets: list[dict]) -> dict:
    """The set of runs the HTML report shows of several (:data:`HTML_SET_RULE`)."""
    from sarsalab.chapters import OPTIONAL
    from sarsalab.experiments.chapter4 import READINGS

    def rank(o: dict):
        full = chapter.full_scale({k: v for k, v in o.items() if k != "seed"})
        readings = ("crash", *OPTIONAL) if chapter.crash else ()
        default = all(full[k] == READINGS[k] for k in readings)
        return (not default, -o["runs"], -o[chapter.length], o["seed"])

    return min(sets, key=rank)


def _html_command(args) -> str:
    """The `sarsalab report ... --html` command as given (for the page's provenance)."""
    parts = ["sarsalab", "report", args.experiment]
    for opt in _SCALE_OPTIONS:
        val = getattr(args, opt, None)
        if val is not None:
            parts += [f"--{opt.replace('_', '-')}", str(val)]
    if str(args.store) != DEFAULT_STORE:
        parts += ["--store", str(args.store)]
    if str(args.out) != _DEFAULT_OUT:
        parts += ["--out", str(args.out)]
    return shlex.join([*parts, "--html"])


def _scale_commands(chapter, eid: str, store_opt: str) -> list[dict]:
    """The `sarsalab run` command of each named scale of ``eid``, the paper's first."""
    thesis = chapter.group in ("chapter2", "chapter4", "chapter5")
    what = {"paper": "the thesis's scale" if thesis else "the full scale", "quick": "a quick look"}
    return [{"command": f"sarsalab run {eid} --scale {name}{store_opt}",
             "what": what.get(name, f"scale {name}")}
            for name in chapter.experiments.SCALES]  # fmt: skip


def _report_html(args) -> int:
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
            f"{_store_option(args)}` first"
        )
    out = Path(args.out)
    name = "report.html" if args.experiment == "all" else f"report-{args.experiment}.html"
    store_opt = _store_option(args)
    out_opt = "" if str(args.out) == _DEFAULT_OUT else f" --out {shlex.quote(str(args.out))}"
    given = _scale_given(args)
    entries, all_keys = [], set()
    with ResultStore(args.store) as store:
        for chapter, ids in targets:
            scale = _scale(chapter, args) if given else None
            for i in ids:
                exp = chapter.experiments.get_experiment(i)
                entry = Entry(i, chapter.group, exp.title)
                why, others = None, []
                if given:
                    opts = {**scale, "seed": _base_seed(args)}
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
    path = write_page(out / name, entries, meta)
    summ = page_summary(entries, meta, path)
    if args.json:
        _dump(summ)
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


def _run_missing(configs: list[dict], store, args, desc: str) -> None:
    """Run (the sweep: every core, resumable) whichever of ``configs`` the store lacks."""
    from sarsalab.experiments.chapter4 import cost, run_config
    from sarsalab.experiments.store import config_key
    from sarsalab.experiments.sweep import run_sweep

    unique = {config_key(c): c for c in configs}
    todo = sorted(unique.values(), key=cost, reverse=True)
    run_sweep(todo, run_config, store, workers=args.workers, progress=not args.json, desc=desc)


def cmd_readings(args) -> int:
    """The robot world's readings scored against the thesis from the stored sweeps of each
    (docs/readings.md): issue 12's crash and angle, issue 24's screen and final score;
    the missing runs' commands, or with ``--run`` the missing runs made first."""
    from sarsalab.chapters import CHAPTERS
    from sarsalab.experiments.store import ResultStore
    from sarsalab.io import write_json
    from sarsalab.report.readings import format_readings, score_readings
    from sarsalab.validation import ConfigError

    if args.which in ("screen", "final"):
        return _readings_24(args)
    if args.run:
        raise ConfigError("--run applies to `readings screen` and `readings final`")
    if args.screen is not None or args.from_ is not None:
        raise ConfigError("--screen and --from apply to `readings final`")
    if args.which == "crash" and (args.crash is not None or args.crash_radius is not None):
        raise ConfigError("--crash and --crash-radius choose the crash test of `readings angle`")
    scale = CHAPTERS["chapter4"].scale(
        args.scale, runs=args.runs, trials=args.trials, crash=args.crash,
        crash_radius=args.crash_radius,
    )  # fmt: skip
    if not Path(args.store).exists():
        raise FileNotFoundError(f"no results store at {args.store}")
    with ResultStore(args.store) as store:
        res = score_readings(
            args.which, store, runs=scale["runs"], trials=scale["trials"],
            base_seed=_base_seed(args), crash=scale["crash"],
            crash_radius=scale.get("crash_radius", 1.0),
        )  # fmt: skip
    out = Path(args.out) / f"readings-{args.which}"
    res["files"] = [str(write_json(out / f"readings-{args.which}.json", res))]
    return _emit(args, res, format_readings)


def _readings_24(args) -> int:
    """``readings screen`` and ``readings final`` (issue 24, docs/readings.md)."""
    from sarsalab.chapters import CHAPTERS
    from sarsalab.experiments.store import ResultStore
    from sarsalab.io import write_json
    from sarsalab.report import readings as R
    from sarsalab.validation import ConfigError, check_int

    if args.crash is not None or args.crash_radius is not None:
        raise ConfigError(f"`readings {args.which}` sets its own readings (docs/readings.md)")
    if args.which == "screen" and (
        args.finalists is not None or args.screen is not None or args.from_ is not None
    ):
        raise ConfigError("--finalists, --screen and --from apply to `readings final`")
    chapter = CHAPTERS["chapter4"]
    scale = chapter.scale(args.scale, runs=args.runs, trials=args.trials)
    runs, trials, seed = scale["runs"], scale["trials"], _base_seed(args)
    # the files of earlier scores are read (and refused) before any store is opened
    screen = None
    if args.which == "final" and args.screen is not None:
        screen = R.screen_from_file(args.screen, trials=trials, base_seed=seed)
    if not args.run and not Path(args.store).exists():
        raise FileNotFoundError(f"no results store at {args.store}")
    with ResultStore(args.store) as store:
        if args.which == "screen":
            if args.run:
                _run_missing(R.screen_runs(runs=runs, trials=trials, base_seed=seed), store,
                             args, "readings screen")  # fmt: skip
            res = R.score_screen(store, runs=runs, trials=trials, base_seed=seed)
            render = R.format_screen
        else:
            if screen is None:
                screen = R.score_screen(store, runs=1, trials=trials, base_seed=seed)
            if any(r["missing"] for r in screen["readings"]):
                raise ConfigError(
                    "the final candidates come from the screen: run "
                    f"`sarsalab readings screen --run{_store_option(args)}` first"
                )
            cands = R.final_candidates(screen)
            scored = {}
            if args.finalists is not None:
                k = check_int("finalists", args.finalists, 1, len(cands))
                first = R.score_final(
                    cands, store, runs=1, trials=trials, base_seed=seed,
                    scored=args.from_ and R.final_from_file(
                        args.from_, cands, runs=1, trials=trials, base_seed=seed),
                )  # fmt: skip
                if first["best"] is None or any(c["missing"] for c in first["candidates"]):
                    raise ConfigError(
                        "--finalists needs every candidate at 1 robot per cell: "
                        "run `sarsalab readings final --runs 1 --run` first"
                    )
                ranked = sorted(first["candidates"], key=lambda c: c["score"])[:k]
                cands = {c["candidate"]: c["readings"] for c in ranked}
            elif args.from_ is not None:
                scored = R.final_from_file(args.from_, cands, runs=runs, trials=trials,
                                           base_seed=seed)  # fmt: skip
            if args.run:
                for name, readings in cands.items():
                    if name in scored:
                        continue
                    sc = chapter.scale("paper", runs=runs, trials=trials, **readings)
                    ids = ("table4.2", "table4.4", "table4.5")
                    per = chapter.configs(ids, seed, sc)
                    _run_missing([c for cs in per.values() for c in cs], store, args, name)
                    for i in ids:
                        store.add_sweep([i], {**sc, "seed": seed})
            res = R.score_final(cands, store, runs=runs, trials=trials, base_seed=seed,
                                scored=scored)  # fmt: skip
            res["finalists"] = args.finalists
            render = R.format_final
    out = Path(args.out) / f"readings-{args.which}"
    res["files"] = [str(write_json(out / f"readings-{args.which}.json", res))]
    return _emit(args, res, render)


def cmd_bench(args) -> int:
    from sarsalab.bench import bench_racetrack, format_bench
    from sarsalab.validation import check_int

    if args.target != "robot" and args.crash is not None:
        raise ConfigError("--crash applies to the robot only (bench robot --crash ...)")
    if args.target != "gym" and args.steps is not None:
        raise ConfigError("--steps applies to `sarsalab bench gym`")
    if args.target == "gym":
        from sarsalab.bench import bench_gym, format_bench_gym

        b = bench_gym(
            steps=check_int("steps", 50_000 if args.steps is None else args.steps, 1),
            numpy_steps=check_int(
                "python-steps", 10_000 if args.python_steps is None else args.python_steps, 1
            ),
            repeats=check_int("repeats", args.repeats, 1),
        )
        return _emit(args, b, format_bench_gym)
    if args.target == "robot":
        from sarsalab.bench import bench_robot, format_bench_robot

        b = bench_robot(
            n_trials=check_int("trials", 2_000 if args.trials is None else args.trials, 1),
            numpy_steps=check_int(
                "python-steps", 20_000 if args.python_steps is None else args.python_steps, 1
            ),
            repeats=check_int("repeats", args.repeats, 1),
            crash=args.crash,
        )
        return _emit(args, b, format_bench_robot)
    b = bench_racetrack(
        n_trials=check_int("trials", 100 if args.trials is None else args.trials, 1),
        python_steps=check_int(
            "python-steps", 100_000 if args.python_steps is None else args.python_steps, 1
        ),
        repeats=check_int("repeats", args.repeats, 1),
    )
    return _emit(args, b, format_bench)


def cmd_demo(args) -> int:
    from sarsalab.demo import format_demo, run_demo

    s = run_demo(args.out, n_trials=args.trials, seed=args.seed)
    return _emit(args, s, format_demo)


_RACETRACK_ONLY = ("track", "tau", "threshold", "policy")
_ROBOT_ONLY = ("method", "gamma", "damaged_sensor", *READINGS, "jump", "hidden",
               "architecture", "max_steps", "world_kind", "learner", "task")  # fmt: skip
_GYM_ONLY = ("approx", "trace", "epsilon", "episodes", "steps", "tilings", "tiles",
             "hashed_size", "low", "high", "initial_value", "engine", "reward_scale")  # fmt: skip
_TRACK_ONLY = ("track", "tau", "threshold")


def _refuse_other_world(args, names: tuple[str, ...], world: str, other: str) -> None:
    from sarsalab.validation import ConfigError

    for name in names:
        if getattr(args, name) not in (None, False):
            opt = "--" + ("world" if name == "world_kind" else name.replace("_", "-"))
            raise ConfigError(f"{opt} applies to `sarsalab train {other}`, not to {world}")


def cmd_train(args) -> int:
    if args.world == "gym":
        not_gym = _TRACK_ONLY + tuple(
            n for n in _ROBOT_ONLY if n not in ("gamma", "learner", "hidden")
        )
        _refuse_other_world(args, not_gym, "gym", "racetrack|robot")
        return cmd_train_gym(args)
    if args.env_id is not None:
        raise ConfigError(f"an environment id is for `sarsalab train gym ENV_ID`, not {args.world}")
    _refuse_other_world(args, _GYM_ONLY, args.world, "gym ENV_ID")
    if args.world == "robot":
        return cmd_train_robot(args)
    _refuse_other_world(args, _ROBOT_ONLY, "the race track", "robot")
    import numpy as np

    from sarsalab.envs.racetrack import BUILTIN_TRACKS, load_track
    from sarsalab.learners.tabular import evaluate_greedy, train
    from sarsalab.solvers import optimal_expected_steps

    track = load_track(args.track or "small")
    t0 = time.perf_counter()
    res = train(
        track, args.rule, n_trials=200 if args.trials is None else args.trials, seed=args.seed,
        lam=0.75 if args.lam is None else args.lam,
        alpha0=0.5 if args.eta is None else args.eta, tau=args.tau or 300.0,
        threshold=0.1 if args.threshold is None else args.threshold,
        policy=args.policy or "boltzmann", corrected=args.corrected,
    )  # fmt: skip
    ev = evaluate_greedy(track, res.q, n_trials=100, seed=args.seed)
    out = {
        "track": track.name,
        "rule": args.rule,
        "params": res.params,
        "trials": res.trials_done,
        "status": res.status,
        "first_trial_steps": int(res.steps[0]),
        "last_20_trials_mean_steps": float(np.mean(res.steps[-20:])),
        "greedy_median_steps": ev.median_steps,
        "greedy_capped_trials": ev.capped,
        "optimal_expected_steps": optimal_expected_steps(track),
        "seconds": time.perf_counter() - t0,
    }
    if args.save:
        import io

        from sarsalab.io import atomic_write_bytes

        buf = io.BytesIO()
        # the track too (`sarsalab show q.npz --html`): a built-in's name or the file's path
        named = track.name if track.name in BUILTIN_TRACKS else str(Path(track.name).resolve())
        np.savez_compressed(buf, q=res.q, steps=res.steps, params=np.array(json.dumps(res.params)),
                            track=np.array(named))  # fmt: skip
        atomic_write_bytes(args.save, buf.getvalue())
        out["saved"] = str(args.save)
    return _emit(args, out, lambda o: "\n".join(f"{k:<26} {v}" for k, v in o.items()))


def cmd_train_gym(args) -> int:
    """`sarsalab train gym ENV_ID`: the step-wise agent on a Gymnasium environment (the
    Q-learners for a Discrete action space; with --learner ahc|srv|q-ahc chapter 5's
    ACAgent for a Box, through Gymnasium's environment over the MLP's scaled inputs)."""
    import math

    import gymnasium
    import numpy as np

    import sarsalab.envs  # noqa: F401 (registers sarsalab's own ids)
    from sarsalab.agents import SOLVED, evaluate, fit, solved_at
    from sarsalab.agents.io import save_agent
    from sarsalab.agents.spaces import AC_LEARNERS, LEARNERS, agent_for

    learner = args.learner or "q"
    if learner not in LEARNERS:
        raise ConfigError(
            f"--learner {learner!r}: `train gym` takes one of {', '.join(LEARNERS)} (q: the "
            "Q-learners for a Discrete action space; the others chapter 5's for a Box)"
        )
    ac = learner in AC_LEARNERS
    if ac:
        for name, given in (("--rule", args.rule != "modified"), ("--trace", args.trace),
                            ("--policy", args.policy), ("--epsilon", args.epsilon is not None),
                            ("--initial-value", args.initial_value is not None),
                            ("--tilings", args.tilings), ("--tiles", args.tiles),
                            ("--hashed-size", args.hashed_size is not None)):  # fmt: skip
            if given:
                raise ConfigError(f"{name} applies to --learner q, not to {learner!r}")
        if args.approx not in (None, "mlp"):
            raise ConfigError(
                f"--learner {learner} is made of MLPs: --approx mlp, not {args.approx}"
            )
        if args.engine == "twin":
            raise ConfigError(f"--learner {learner} runs through Gymnasium: --engine gymnasium")
    if args.env_id is None:
        raise ConfigError("`sarsalab train gym` needs an environment id, e.g. CartPole-v1")
    if args.episodes is not None and args.steps is not None:
        raise ConfigError("give one of --episodes and --steps, not both")
    try:
        env = gymnasium.make(args.env_id)
    except gymnasium.error.Error as e:
        raise ConfigError(f"unknown or unusable environment {args.env_id!r}: {e}") from None
    approx = args.approx or ("mlp" if ac else None)
    scale = 1.0 if args.reward_scale is None else float(args.reward_scale)
    raw_env = env
    if args.reward_scale is not None:
        if approx != "mlp":
            raise ConfigError(
                "--reward-scale is for the sigmoid networks (--approx mlp or --learner "
                "ahc|srv|q-ahc), whose values lie in (0, 1)"
            )
        if not (math.isfinite(scale) and scale > 0.0):
            raise ConfigError(f"--reward-scale must be a finite number > 0, got {scale}")
        # the agent learns from scaled rewards; every return printed or saved is in the
        # environment's own units (training returns divided back, greedy episodes run on
        # the unscaled environment), so the solved threshold and `evaluate` compare alike
        env = gymnasium.wrappers.TransformReward(raw_env, lambda r: scale * r)
    feature_options = {}
    for opt in ("low", "high"):
        if getattr(args, opt) is not None:
            feature_options[opt] = [float(x) for x in getattr(args, opt).split(",")]
    if args.tilings is not None:
        feature_options["n_tilings"] = args.tilings
    if args.tiles is not None:
        feature_options["tiles"] = args.tiles
    if args.hashed_size is not None:
        feature_options["hashed_size"] = args.hashed_size or None
    discrete_obs = isinstance(env.observation_space, gymnasium.spaces.Discrete)
    approx = approx or ("table" if discrete_obs else "tiles")
    n_tilings = feature_options.get("n_tilings", 8) if approx == "tiles" else 1
    eta = (0.5 / n_tilings) if args.eta is None else args.eta
    if approx == "mlp":  # the MLP takes only the input bounds
        feature_options = {k: v for k, v in feature_options.items() if k in ("low", "high")}
    hidden = {} if args.hidden is None else {"hidden": args.hidden}
    if ac:  # chapter 5's defaults (the robot's) unless given
        ac_opts = {k: v for k, v in (("eta", args.eta), ("lam", args.lam),
                                      ("gamma", args.gamma)) if v is not None}  # fmt: skip
        agent = agent_for(env, "mlp", learner=learner, feature_options=feature_options,
                          seed=args.seed, **ac_opts, **hidden)  # fmt: skip
    elif hidden and approx != "mlp":
        raise ConfigError("--hidden applies to --approx mlp (the networks' hidden units)")
    else:
        agent = agent_for(
        env, approx, feature_options=feature_options, rule=args.rule,
        trace=args.trace or {"rbf": "accumulating", "mlp": None}.get(approx, "replacing"),
        policy=args.policy or "epsilon-greedy", eta=eta,
        lam=0.9 if args.lam is None else args.lam, gamma=1.0 if args.gamma is None else args.gamma,
        epsilon=0.0 if args.epsilon is None else args.epsilon, seed=args.seed,
        initial_value=args.initial_value or 0.0, **hidden,
    )  # fmt: skip
    episodes = args.episodes if args.steps is None else None
    if episodes is None and args.steps is None:
        episodes = 500
    from sarsalab.envs.classic import TWINS

    engine = args.engine or ("twin" if args.env_id in TWINS and args.steps is None
                             and approx != "mlp" else "gymnasium")  # fmt: skip
    if engine == "twin" and approx == "mlp":
        raise ConfigError("the fused twin loop takes the linear agents so far: use "
                          "--engine gymnasium with --approx mlp")  # fmt: skip
    if engine == "twin" and args.env_id not in TWINS:
        raise ConfigError(f"no compiled twin of {args.env_id}; twins: {', '.join(TWINS)}")
    if engine == "twin" and args.steps is not None:
        raise ConfigError("--steps runs through Gymnasium's environment: add --engine gymnasium")
    t0 = time.perf_counter()
    if engine == "twin":
        from sarsalab.agents.fused import fit_twin

        res = fit_twin(args.env_id, agent, episodes=episodes, seed=args.seed)
    else:
        res = fit(env, agent, episodes=episodes, steps=args.steps, seed=args.seed)
    seconds = time.perf_counter() - t0
    ev = (
        evaluate(raw_env, agent, episodes=100, seed=args.seed + 1) if res.diverged is None else None
    )
    returns = res.returns if scale == 1.0 else [r / scale for r in res.returns]
    threshold = SOLVED.get(args.env_id)
    solved = solved_at(returns, threshold) if threshold is not None else None
    out = {
        "env_id": args.env_id,
        "engine": engine,
        "learner": learner,
        "reward_scale": scale,
        "agent": agent.config,
        "features": agent.inputs.spec()
        if approx == "mlp"
        else agent.features.spec() | {"size": agent.features.size},
        "episodes": len(returns),
        "steps": int(sum(res.lengths)),
        "diverged": res.diverged,
        "mean_return_last_100": float(np.mean(returns[-100:])) if returns else None,
        "solved_threshold": threshold,
        "solved_after_episodes": solved,
        "solved_after_steps": int(sum(res.lengths[:solved])) if solved else None,
        "greedy_mean_return": float(np.mean(ev.returns)) if ev else None,
        "seconds": seconds,
        "steps_per_second": sum(res.lengths) / seconds if seconds > 0 else None,
        "saved": None,
    }
    if args.save:
        summary = {k: out[k] for k in ("episodes", "steps", "diverged", "mean_return_last_100",
                                       "greedy_mean_return")}  # fmt: skip
        summary["returns"] = [float(r) for r in returns]
        out["saved"] = str(save_agent(args.save, agent, env_id=args.env_id, summary=summary))
    return _emit(args, out, lambda o: "\n".join(
        f"{k:<22} {v}" for k, v in o.items() if k not in ("agent", "features")
    ))  # fmt: skip


def _ac():
    """The chapter-5 learners (imported on demand)."""
    from sarsalab.learners import actor_critic

    return actor_critic


def cmd_train_robot(args) -> int:
    from sarsalab.validation import ConfigError

    _refuse_other_world(args, _RACETRACK_ONLY, "the robot", "racetrack")
    from sarsalab.envs.robot import RobotWorld
    from sarsalab.experiments.chapter4 import compact_result
    from sarsalab.experiments.progress import Progress
    from sarsalab.learners.connectionist import MLPParams, train_robot
    from sarsalab.learners.controller import save_controller

    learner = args.learner or "q"
    task = args.task or ("discrete" if learner == "q" else _ac().ACParams(learner=learner).task)
    world = RobotWorld(
        kind=args.world_kind or "training",
        **{
            k: (READINGS[k] if getattr(args, k) is None else getattr(args, k))
            for k in READINGS
            if k not in LEARNER_READINGS
        },
        damaged=bool(args.damaged_sensor),
        max_steps=200 if args.max_steps is None else args.max_steps,
        jump=bool(args.jump),
        task=task,
    )
    common = {
        "eta": 2.0 if args.eta is None else args.eta,
        "lam": 0.25 if args.lam is None else args.lam,
        "gamma": 0.99 if args.gamma is None else args.gamma,
        "hidden": 3 if args.hidden is None else args.hidden,
    }
    if learner == "q":
        if task != "discrete":
            raise ConfigError(
                f"--learner q (chapter 4's Q-learner) takes --task discrete; the real-valued "
                f"task {task!r} takes --learner {', '.join(_ac().LEARNERS)}"
            )
        params = MLPParams(
            rule=args.rule,
            method=args.method or "online",
            architecture=args.architecture or "separate",
            corrected=args.corrected,
            gradient=args.gradient or READINGS["gradient"],
            **common,
        )
    else:
        only_q = (("--method", args.method), ("--architecture", args.architecture),
                  ("--corrected", args.corrected), ("--gradient", args.gradient))  # fmt: skip
        for opt, val in only_q:
            if val not in (None, False):
                raise ConfigError(f"{opt} applies to --learner q, not to {learner!r}")
        params = _ac().ACParams(learner=learner, **common)
        if params.task != task:
            raise ConfigError(
                f"--learner {learner} acts on the {params.task} task, not on --task {task}"
            )
        train_robot = _ac().train_ac
    from sarsalab.validation import check_int

    n_trials = check_int("trials", 30_000 if args.trials is None else args.trials, 1)
    t0 = time.perf_counter()
    with Progress(n_trials, desc="train robot", enabled=not args.json) as bar:
        res = train_robot(world, params, n_trials=n_trials, seed=args.seed, progress=bar.update)
    seconds = time.perf_counter() - t0
    r = compact_result(res, block=100, window=min(5_000, n_trials))
    out = {
        "learner": learner,
        "world": world.to_dict(),
        "params": {"learner": learner, **params.to_dict()},
        "trials": r["trials_done"],
        "seed": args.seed,
        "status": r["status"],
        "window": r["window"],
        "final_payoff": r["mean_payoff"],
        "successful": r["successful"],
        "goal": r["window_goal"],
        "crash": r["window_crash"],
        "timeout": r["window_timeout"],
        "updates": r["updates"],
        "mean_steps": r["mean_steps"],
        "seconds": seconds,
        "saved": str(args.save) if args.save else None,  # without --save, nothing is written
    }
    if args.save:
        save_controller(
            args.save,
            weights=res.weights,
            world=world.to_dict(),
            params=out["params"],
            n_trials=n_trials,
            seed=args.seed,
            summary=out,
        )
    return _emit(args, out, format_robot_training)


def _describe_learner(p: dict) -> str:
    if p.get("learner", "q") == "q":
        return f"{p['method']} {p['rule']}"
    return f"{p['learner']} (on-line, modified TD error)"


def format_robot_training(o: dict) -> str:
    w = o["window"]
    return "\n".join(
        [
            f"robot, {_describe_learner(o['params'])}, eta = {o['params']['eta']}, "
            f"lambda = {o['params']['lam']}, gamma = {o['params']['gamma']}, "
            f"{o['trials']:,} trials (seed {o['seed']}), {o['seconds']:.1f} s, "
            f"status {o['status']}",
            f"  average final payoff, last {w:,} trials: {o['final_payoff']:.4f}"
            f"  (successful: {'yes' if o['successful'] else 'no'}, threshold 0.98)",
            f"  goal / crash / time-out, last {w:,} trials: {o['goal']} / {o['crash']} / "
            f"{o['timeout']}",
            f"  updates taken: {o['updates']:,}",
            f"  mean trial length, last {w:,} trials: {o['mean_steps']:.1f} steps",
            f"  saved: {o['saved']}"
            if o["saved"]
            else "  not saved (--save FILE keeps the controller for evaluate and show)",
        ]
    )


def _world_for_evaluation(ctrl, args):
    """The controller's world, with the sensor it was trained with, in the room kind the
    user asks for."""
    from sarsalab.envs.robot import RobotWorld

    w = RobotWorld.from_dict(dict(ctrl.world)).to_dict()
    kind = args.world_kind or "training"
    if args.room_file:
        kind = "file"
    defaults = RobotWorld(kind=kind, room_file=args.room_file).to_dict()
    # the robot's make-up; the room is `kind`'s
    world_readings = [k for k in READINGS if k not in LEARNER_READINGS]
    keep = {*world_readings, "damaged", "jump", "task"}
    w = {**defaults, **{k: v for k, v in w.items() if k in keep}}
    for name in world_readings:
        if getattr(args, name) is not None:
            w[name] = getattr(args, name)
    if args.max_steps is not None:
        w["max_steps"] = args.max_steps
    return RobotWorld(**w)


def _controller_and_world(args):
    """The saved controller, its parameters, the functions that evaluate and draw it, and
    the world to put it in (evaluate, show)."""
    from sarsalab.learners.controller import learner_of, load_controller

    ctrl = load_controller(args.file)
    params, evaluate, trajectories = learner_of(ctrl.params)
    extra = {}
    if args.target_speed is not None:
        extra["target_speed"] = args.target_speed
        if args.max_steps is None:
            args.max_steps = 500  # table 4.9's time-out
    return ctrl, params, evaluate, trajectories, extra, _world_for_evaluation(ctrl, args)


def _is_table(args) -> bool:
    """True if ``args.file`` is a race-track table (`sarsalab train --save`); otherwise
    refuse --track, which only a table takes."""
    from sarsalab.report import replay

    p = Path(args.file)
    if p.is_file() and replay.is_table_file(p):
        return True
    if args.track is not None:
        raise ConfigError(f"--track applies to a race-track table (`sarsalab train --save`); "
                          f"{p} is not one")  # fmt: skip
    return False


def _refuse_robot_options(args, keep: tuple, more: tuple, usage: str) -> None:
    """Refuse, for a race-track table, the robot options given (:data:`_ROBOT_VIEW_ONLY`
    but ``keep``, and the ``(option, unset)`` pairs of ``more``), naming ``usage``."""
    for name, unset in (*[(n, u) for n, u in _ROBOT_VIEW_ONLY if n not in keep], *more):
        if getattr(args, name, unset) != unset:
            opt = "--world" if name == "world_kind" else "--" + name.replace("_", "-")
            raise ConfigError(f"{opt} applies to a robot controller; {args.file} is a "
                              f"race-track table ({usage})")  # fmt: skip


def cmd_evaluate(args) -> int:
    """`sarsalab evaluate FILE`: a saved step-wise agent (`train gym --save`) on its
    environment, a saved robot controller (`train robot --save`) on new rooms, or a saved
    race-track table (`train --save`) in greedy trials beside the track's optimal floor."""
    if _is_table(args):
        return _evaluate_table(args)
    if _saved_agent(args, "evaluate"):
        return _evaluate_agent(args)
    if args.episodes is not None:
        raise ConfigError("--episodes applies to an agent file (`sarsalab train gym --save`); "
                          "a robot controller is evaluated on --rooms")  # fmt: skip
    ctrl, params, evaluate, _, extra, world = _controller_and_world(args)
    t0 = time.perf_counter()
    ev = evaluate(
        world,
        ctrl.weights,
        params,
        n_rooms=1000 if args.rooms is None else args.rooms,
        max_steps=world.max_steps,
        temperature=args.temperature,
        seed=args.seed,
        **extra,
    )
    # one name per figure, named here rather than passed on from the library's dict (which
    # also holds the per-room arrays, and for the catcher counts catches as "goal" and again
    # as "caught")
    out = {
        "controller": ctrl.path,
        "world": world.to_dict(),
        "n_rooms": ev["n_rooms"],
        "temperature": args.temperature,
        "target_speed": args.target_speed,
        "seed": args.seed,
        "payoff": ev["payoff"],
        "goal": ev["goal"],
        "crash": ev["crash"],
        "timeout": ev["timeout"],
        "mean_steps": ev["mean_steps"],
        "seconds": time.perf_counter() - t0,
    }
    return _emit(args, out, format_evaluation)


def _evaluate_table(args) -> int:
    """`sarsalab evaluate TABLE`: greedy trials of a race-track table (slip on, no learning,
    ties at random; :func:`sarsalab.learners.tabular.evaluate_greedy`) beside the optimal
    floor, value iteration's expected trial length from the start line."""
    import numpy as np

    from sarsalab.learners.tabular import evaluate_greedy
    from sarsalab.report import replay
    from sarsalab.solvers import optimal_expected_steps

    p = Path(args.file)
    _refuse_robot_options(args, ("max_steps",), (), "`sarsalab evaluate TABLE` takes --track, "
                          "--episodes, --max-steps, --seed and --json")  # fmt: skip
    trials = 1000 if args.episodes is None else args.episodes
    if trials < 1:
        raise ConfigError(f"--episodes must be at least 1, got {trials}")
    max_steps = 1000 if args.max_steps is None else args.max_steps
    if max_steps < 1:
        raise ConfigError(f"--max-steps must be at least 1, got {max_steps}")
    track, q, params = replay.load_table(p, args.track)
    t0 = time.perf_counter()
    ev = evaluate_greedy(track, q, n_trials=trials, seed=args.seed, max_steps=max_steps)
    seconds = time.perf_counter() - t0
    floor = optimal_expected_steps(track)
    steps = np.asarray(ev.steps, dtype=np.float64)
    out = {
        "table": str(p),
        "track": track.name,
        "rule": params.get("rule"),
        "lam": params.get("lam"),
        "trials": trials,
        "max_steps": max_steps,
        "seed": args.seed,
        "mean_steps": float(steps.mean()),
        "std_steps": float(steps.std(ddof=1)) if steps.size > 1 else 0.0,
        "capped": int(ev.capped),
        "stuck_at_rest": int(ev.stuck_at_rest),
        "optimal_floor": float(floor),
        "ratio_to_floor": float(steps.mean() / floor),
        "seconds": seconds,
    }
    return _emit(args, out, format_table_evaluation)


def format_table_evaluation(o: dict) -> str:
    head = (
        f"{o['table']}: {o['rule']}, lambda = {o['lam']}; {o['track']} track, greedy "
        f"(ties at random), slip on, no learning, seed {o['seed']}, at most "
        f"{o['max_steps']:,} steps a trial"
    )
    cols = f"{'trials':>8}{'mean steps':>12}{'sd':>8}{'capped':>8}{'floor':>8}{'x floor':>9}"
    row = (
        f"{o['trials']:>8}{o['mean_steps']:>12.2f}{o['std_steps']:>8.2f}{o['capped']:>8}"
        f"{o['optimal_floor']:>8.2f}{o['ratio_to_floor']:>9.3f}"
    )
    lines = [head, cols, row]
    if o["capped"]:
        lines.append(f"{o['capped']} trial(s) cut at {o['max_steps']:,} steps (counted at that "
                     f"length), {o['stuck_at_rest']} of them stuck at rest")  # fmt: skip
    return "\n".join(lines)


def format_evaluation(o: dict) -> str:
    w = o["world"]
    reached = "caught" if o["target_speed"] is not None else "goal"
    head = (
        f"{o['controller']}: {o['n_rooms']} new {w['kind']} rooms, max {w['max_steps']} steps, "
        f"T = {o['temperature']}, crash test {w['crash']}"
        + (f" (radius {w['crash_radius']:g})" if w.get("crash_radius", 1.0) != 1.0 else "")
        + (
            f", angle coding {w['angle_coding']}"
            if w.get("angle_coding", ANGLE_DEFAULT) != ANGLE_DEFAULT
            else ""
        )
        + (", damaged goal-angle sensor" if w["damaged"] else "")
        + (f", target speed {o['target_speed']}" if o["target_speed"] is not None else "")
    )
    return "\n".join(
        [
            head,
            f"{'average payoff':>16}{reached:>8}{'crash':>8}{'timed-out':>11}{'mean steps':>12}",
            f"{o['payoff']:>16.3f}{o['goal']:>8}{o['crash']:>8}{o['timeout']:>11}"
            f"{o['mean_steps']:>12.1f}",
        ]
    )


def cmd_show(args) -> int:
    """`sarsalab show FILE`: a saved step-wise agent's learning curve (and mountain car's
    cost-to-go), a saved robot controller's trajectories in a room (--out PNG) or their
    replay (--html), or a race-track table's greedy runs (--html)."""
    from sarsalab.report import replay

    if _is_table(args):
        return _show_table(args)
    p = Path(args.file)
    if args.html is not None and p.is_file():
        from sarsalab.agents.io import is_agent_file

        if is_agent_file(p):
            raise ConfigError(f"--html replays a robot controller or a race-track table; {p} "
                              "is an agent file (`sarsalab train gym --save`), which has no "
                              "replay: `sarsalab show AGENT` draws its learning curve")  # fmt: skip
    if _saved_agent(args, "show"):
        return _show_agent(args)
    if args.out is None and args.html is None:
        raise ConfigError("`sarsalab show` of a robot controller needs --out PICTURE.png or "
                          "--html REPLAY.html")  # fmt: skip
    if args.rooms is not None and args.html is None:
        raise ConfigError("--rooms applies to --html (the picture of --out draws one room, "
                          "the one of --seed)")  # fmt: skip
    if args.starts is None:
        args.starts = 4
    ctrl, params, _, trajectories, extra, world = _controller_and_world(args)
    out = {"controller": ctrl.path, "picture": None, "replay": None, "starts": args.starts}
    if args.out is not None:
        from sarsalab.io import save_figure
        from sarsalab.report.robot_runs import trajectory_figure

        paths = trajectories(
            world,
            ctrl.weights,
            params,
            seed=args.seed,
            starts=args.starts,
            max_steps=world.max_steps,
            temperature=args.temperature,
            **extra,
        )
        title = f"{Path(ctrl.path).name}: {world.kind} room" + (
            f" {Path(args.room_file).stem}" if args.room_file else f", seed {args.seed}"
        )
        out["picture"] = str(save_figure(trajectory_figure(paths, title=title), args.out))
    if args.html is not None:
        n_rooms = args.rooms if args.rooms is not None else 1 if world.kind == "file" else 3
        data = replay.robot_replay(
            world, ctrl.weights, params, trajectories, seed=args.seed, rooms=n_rooms,
            starts=args.starts, temperature=args.temperature,
            target_speed=extra.get("target_speed"),
            title=f"{Path(ctrl.path).name}: " + ("catcher replay" if extra else "replay"),
            about=_replay_about(ctrl, world, args, n_rooms),
        )  # fmt: skip
        out["replay"] = str(replay.write_replay(args.html, data))
        out["catcher"] = data["catcher"]
        out["rooms"] = replay.replay_summary(data)
    return _emit(args, out, format_show)


def _replay_about(ctrl, world, args, n_rooms: int) -> str:
    """The line under a robot replay's title: the controller and the rooms."""
    p = ctrl.params
    seeds = ", ".join(str(args.seed + i) for i in range(n_rooms))
    return (
        f"{_describe_learner(p)}, eta = {p.get('eta')}, lambda = {p.get('lam')}, trained "
        f"{ctrl.n_trials:,} trials (seed {ctrl.seed}); {world.kind} rooms"
        + (f" ({Path(world.room_file).stem})" if world.room_file else "")
        + f", {world.task} task, crash test {world.crash}; "
        + (f"T = {args.temperature}" if args.temperature else "greedy")
        + (f"; catcher, target speed {args.target_speed} d" if args.target_speed is not None
           else "")
        + f"; at most {world.max_steps} steps; rooms of seeds {seeds} "
        f"(`sarsalab show {Path(ctrl.path).name} --seed S --out x.png` draws room S)"
    )  # fmt: skip


def format_show(o: dict) -> str:
    lines = [f"wrote: {o['picture']}"] if o.get("picture") else []
    if o.get("replay"):
        caught = o.get("catcher", False)
        runs = [r for room in o["rooms"] for r in room["outcomes"]]
        runs = [("caught" if caught and r == "goal" else r) for r in runs]
        counts = ", ".join(f"{k} {runs.count(k)}" for k in dict.fromkeys(runs))
        if "track" in o:
            what = f"{o['track']} track, {len(runs)} start cell(s)"
        else:
            what = f"{len(o['rooms'])} room(s) x {o['starts']} start(s)"
        lines.append(f"wrote: {o['replay']} ({what}: {counts})")
    return "\n".join(lines)


def _show_table(args) -> int:
    """`sarsalab show TABLE --html REPLAY.html`: greedy runs of a race-track table (saved
    by `sarsalab train --save`) from the start cells, as a replay page."""
    from sarsalab.report import replay

    p = Path(args.file)
    # show's options that do not apply to a table (max-steps and starts do), and "not given"
    _refuse_robot_options(args, ("max_steps", "starts"), (("out", None),),
                          "`sarsalab show TABLE --html REPLAY.html` takes --track, --starts, "
                          "--max-steps, --seed and --json")  # fmt: skip
    if args.html is None:
        raise ConfigError(f"{p} is a race-track table: `sarsalab show` replays it with "
                          "--html REPLAY.html")  # fmt: skip
    track, q, params = replay.load_table(p, args.track)
    max_steps = 500 if args.max_steps is None else args.max_steps
    about = (
        f"{params.get('rule', '?')}, lambda = {params.get('lam')}, alpha0 = "
        f"{params.get('alpha0')}; greedy runs (ties at random), slip {track.slip:g}, seed "
        f"{args.seed}; at most {max_steps:,} steps"
    )
    data = replay.racetrack_replay(track, q, seed=args.seed, starts=args.starts,
                                   max_steps=max_steps, title=f"{p.name}: race-track replay",
                                   about=about)  # fmt: skip
    out = {
        "table": str(p),
        "track": track.name,
        "replay": str(replay.write_replay(args.html, data)),
        "starts": len(data["rooms"][0]["runs"]),
        "rooms": replay.replay_summary(data),
    }
    return _emit(args, out, format_show)


# the saved step-wise agents (`sarsalab train gym ENV_ID --save`) in evaluate and show

#: (option, what it is when not given) of evaluate's and show's robot-only options
_ROBOT_VIEW_ONLY = (("world_kind", None), ("room_file", None), ("max_steps", None),
                    ("target_speed", None),
                    *((k, None) for k in READINGS if k not in LEARNER_READINGS),
                    ("temperature", 0.0), ("rooms", None), ("starts", None))  # fmt: skip


def _saved_agent(args, command: str) -> bool:
    """True if ``args.file`` is an agent file (refusing the robot-only options then), False
    if it is a robot controller; a one-line error naming the file if it is neither."""
    from sarsalab.agents.io import is_agent_file
    from sarsalab.learners.controller import load_controller

    p = Path(args.file)
    if not p.is_file():
        raise FileNotFoundError(f"no controller, agent or race-track table file at {p}")
    if is_agent_file(p):
        for name, unset in _ROBOT_VIEW_ONLY:
            if getattr(args, name, unset) != unset:
                opt = "--world" if name == "world_kind" else "--" + name.replace("_", "-")
                raise ConfigError(f"{opt} applies to a robot controller; {p} is an agent file "
                                  f"(`sarsalab {command} AGENT` takes --seed"
                                  + (", --episodes" if command == "evaluate" else ", --out")
                                  + " and --json)")  # fmt: skip
        return True
    try:
        load_controller(p)
    except ConfigError as e:
        raise ConfigError(
            f"{e}; nor is it an agent file (`sarsalab train gym --save`) or a "
            "race-track table (`sarsalab train --save`)"
        ) from None
    return False


def _agent_and_env(path):
    """The saved agent, its file's config and its environment, made afresh."""
    import gymnasium

    import sarsalab.envs  # noqa: F401 (registers sarsalab's own ids)
    from sarsalab.agents.io import load_agent

    agent, config = load_agent(path)
    env_id = config["env_id"]
    try:
        env = gymnasium.make(env_id)
    except gymnasium.error.Error as e:
        raise ConfigError(f"{path}: its environment {env_id!r} cannot be made: {e}") from None
    space = env.action_space
    if hasattr(agent, "action_dim"):  # a chapter-5 agent over a Box
        shape = getattr(space, "shape", None)
        if getattr(space, "n", None) is not None or shape != (agent.action_dim,):
            raise ConfigError(f"{path}: the agent acts in {agent.action_dim} real components, "
                              f"{env_id}'s action space is {space}")  # fmt: skip
    else:
        n = getattr(space, "n", None)
        if n is None or int(n) != agent.n_actions:
            raise ConfigError(f"{path}: the agent has {agent.n_actions} actions, {env_id}'s "
                              f"action space is {space}")  # fmt: skip
    return agent, config, env


def _evaluate_agent(args) -> int:
    """`sarsalab evaluate AGENT`: greedy episodes of the saved agent, no learning."""
    import numpy as np

    from sarsalab.agents import SOLVED, evaluate
    from sarsalab.report.agents import describe_agent

    episodes = 100 if args.episodes is None else args.episodes
    if episodes < 1:
        raise ConfigError(f"--episodes must be at least 1, got {episodes}")
    agent, config, env = _agent_and_env(args.file)
    env_id = config["env_id"]
    t0 = time.perf_counter()
    ev = evaluate(env, agent, episodes=episodes, seed=args.seed)
    seconds = time.perf_counter() - t0
    r = np.asarray(ev.returns, dtype=np.float64)
    threshold = SOLVED.get(env_id)
    out = {
        "agent_file": str(args.file),
        "env_id": env_id,
        "learner": config.get("learner", "linear"),
        "agent": describe_agent(config),
        "episodes": episodes,
        "seed": args.seed,
        "mean_return": float(r.mean()),
        "std_return": float(r.std(ddof=1)) if r.size > 1 else 0.0,
        "min_return": float(r.min()),
        "max_return": float(r.max()),
        "mean_length": float(np.mean(ev.lengths)),
        "solved_threshold": threshold,
        "seconds": seconds,
    }
    return _emit(args, out, format_agent_evaluation)


def format_agent_evaluation(o: dict) -> str:
    t = o["solved_threshold"]
    head = (
        f"{o['agent_file']}: {o['agent']}; greedy, no learning, first reset seeded "
        f"{o['seed']}" + (f"; solved at a mean return >= {t:g}" if t is not None else "")
    )
    cols = f"{'env id':<18}{'episodes':>9}{'mean return':>13}{'sd':>9}{'min':>9}{'max':>9}"
    return "\n".join([
        head,
        cols + f"{'mean length':>13}",
        f"{o['env_id']:<18}{o['episodes']:>9}{o['mean_return']:>13.2f}{o['std_return']:>9.2f}"
        f"{o['min_return']:>9.1f}{o['max_return']:>9.1f}{o['mean_length']:>13.1f}",
    ])  # fmt: skip


def _agent_picture_paths(args) -> tuple[Path, Path]:
    """The learning curve's and the cost-to-go's pictures: ``--out`` and, beside it, its
    name with ``-value`` for a trailing ``-curve`` (or added); by default
    ``<agent stem>-curve.png`` and ``<agent stem>-value.png`` in the current folder."""
    if args.out is None:
        stem = Path(args.file).stem
        return Path(f"{stem}-curve.png"), Path(f"{stem}-value.png")
    curve = Path(args.out)
    base = curve.stem.removesuffix("-curve")
    return curve, curve.with_name(f"{base}-value{curve.suffix or '.png'}")


def _show_agent(args) -> int:
    """`sarsalab show AGENT`: the learning curve from the file's training returns (PNG and
    CSV) and, for MountainCar-v0, the greedy cost-to-go over a 60 x 60 grid (PNG, CSV)."""
    import numpy as np

    from sarsalab.agents import SOLVED
    from sarsalab.agents.io import load_agent
    from sarsalab.io import save_figure, write_csv
    from sarsalab.report.agents import (
        cost_to_go_figure,
        cost_to_go_grid,
        describe_agent,
        learning_curve_figure,
        moving_mean,
    )

    agent, config = load_agent(args.file)
    env_id, name = config["env_id"], Path(args.file).name
    summary = config.get("summary") or {}
    try:
        returns = np.asarray(summary.get("returns") or [], dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ConfigError(f"{args.file}: summary.returns is not a list of numbers") from None
    if not np.all(np.isfinite(returns)):
        raise ConfigError(f"{args.file}: summary.returns holds a non-finite number")
    value = env_id == "MountainCar-v0"
    if returns.size == 0 and not value:
        raise ConfigError(f"{args.file}: nothing to draw: the file holds no training returns "
                          f"and a value picture is drawn for MountainCar-v0 only")  # fmt: skip
    curve_png, value_png = _agent_picture_paths(args)
    what = describe_agent(config)
    out = {"agent_file": str(args.file), "env_id": env_id, "curve": None, "value": None,
           "files": []}  # fmt: skip
    if returns.size:
        fig = learning_curve_figure(
            returns, threshold=SOLVED.get(env_id),
            title=f"{env_id}: {what} ({name}, {returns.size:,} training episodes)",
        )  # fmt: skip
        out["curve"] = str(save_figure(fig, curve_png))
        mean = moving_mean(returns)
        rows = [[e + 1, float(r), float(m)]
                for e, (r, m) in enumerate(zip(returns, mean, strict=True))]  # fmt: skip
        csv = write_csv(curve_png.with_suffix(".csv"), ["episode", "return", "mean_last_100"],
                        rows)  # fmt: skip
        out["files"] += [out["curve"], str(csv)]
    if value:
        xs, vs, cost = cost_to_go_grid(agent)
        after = f"after {returns.size:,} training episodes" if returns.size else "as saved"
        fig = cost_to_go_figure(
            xs, vs, cost,
            title=f"{env_id}: cost-to-go −max_a Q(x, a) {after} ({name}); {what}",
        )  # fmt: skip
        out["value"] = str(save_figure(fig, value_png))
        rows = [[float(x), float(v), float(cost[i, j])]
                for i, x in enumerate(xs) for j, v in enumerate(vs)]  # fmt: skip
        csv = write_csv(value_png.with_suffix(".csv"), ["position", "velocity", "cost_to_go"],
                        rows)  # fmt: skip
        out["files"] += [out["value"], str(csv)]
    return _emit(args, out, lambda o: "\n".join(f"wrote: {f}" for f in o["files"]))


# --------------------------------------------------------------------------------------------
# parser


def _add_scale(p: argparse.ArgumentParser) -> None:
    # --scale and --seed default to None, not paper and 0, so that `report` can tell "no
    # scale options" (report the store's one complete set) from options given (_scale_given)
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
    _add_readings(p, "robot: ")
    p.add_argument("--seed", type=int, default=None, help="base seed of the sweep (default 0)")
    p.add_argument(
        "--store",
        default=DEFAULT_STORE,
        help="SQLite results store (default ./sarsalab-results.db)",
    )


def _add_readings(p, prefix: str, default: str | None = None, *, learner: bool = True) -> None:
    """One option per reading of the robot that the thesis leaves open (``--crash``,
    ``--crash-radius``, ``--angle-coding``, ``--turn-order``, ``--range-r``, ``--centres``,
    ``--gradient``), made from :data:`sarsalab.experiments.chapter4.READING_OPTIONS` with
    each default read from ``READINGS`` (``default`` names it instead, for a command whose
    default is the controller's own); ``learner`` False leaves out the learner's readings
    (src/sarsalab/envs/robot/__init__.py defines the world's)."""
    from sarsalab.experiments.chapter4 import LEARNER_READINGS, READING_OPTIONS, READINGS

    for name, (what, values) in READING_OPTIONS.items():
        if not learner and name in LEARNER_READINGS:
            continue
        shown = default if default is not None else f"{READINGS[name]:g}" if isinstance(
            READINGS[name], float) else READINGS[name]  # fmt: skip
        kind = {"choices": values} if isinstance(values[0], str) else {"type": float}
        p.add_argument("--" + name.replace("_", "-"), default=None,
                       help=f"{prefix}{what} (default {shown})", **kind)  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    from sarsalab.rules import ALL_METHODS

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

    p = sub.add_parser("list", help="every experiment id and what it reproduces")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(fn=cmd_list)

    p = sub.add_parser("run", help="run an experiment's sweep into the results store")
    p.add_argument("experiment", help="experiment id (see `sarsalab list`)")
    _add_scale(p)
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="runs at once (default: every core); with --executor ray, runs submitted at "
        "once (default: two per CPU of the cluster)",
    )
    p.add_argument(
        "--executor",
        choices=["local", "ray"],
        default="local",
        help="local: a process pool on this machine (default); ray: one Ray task per run, "
        "on the cluster at --address or on a local Ray instance (needs sarsalab[ray])",
    )
    p.add_argument(
        "--address",
        default=None,
        help="with --executor ray: the Ray cluster to use, e.g. 10.0.0.5:6379 or auto "
        "(default: start a local Ray instance)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(fn=cmd_run)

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
    _add_scale(p)
    p.add_argument(
        "--out",
        default=_DEFAULT_OUT,
        help="output folder (default ./sarsalab-report; one sub-folder per experiment)",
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

    p = sub.add_parser(
        "readings",
        help="the robot world's readings scored against the thesis",
        description="Each reading's tables from the store, scored against the thesis as "
        "docs/readings.md fixes (crash: 4.2, 4.6, 4.8, 4.9; angle: 4.4, 4.7 and, for the "
        "literal coding, 4.2; screen: 12 cells of 4.2 and 4.4; final: 4.2, 4.4-4.9); the runs "
        "a reading lacks are listed with the command that makes them (screen, final: --run "
        "makes them first).",
    )
    p.add_argument(
        "which", choices=["crash", "angle", "screen", "final"],
        help="crash, angle: issue 12's; screen: issue 24's readings on 12 cells of tables "
        "4.2 and 4.4; final: the candidates on every table (docs/readings.md)",
    )  # fmt: skip
    p.add_argument(
        "--run", action="store_true",
        help="screen, final: run the missing runs first (every core; resumable)",
    )  # fmt: skip
    p.add_argument(
        "--finalists", type=int, default=None,
        help="final: score only the K best candidates at one robot per cell (at --runs)",
    )  # fmt: skip
    p.add_argument(
        "--screen", default=None, metavar="JSON",
        help="final: the screen's scores from this file (as `readings screen` wrote it, "
        "for example docs/results/readings-screen.json) instead of the store",
    )  # fmt: skip
    p.add_argument(
        "--from", dest="from_", default=None, metavar="JSON",
        help="final: the candidates complete in this earlier final's JSON are taken from "
        "it, not from the store or --run (with --finalists: the 1-robot final's JSON)",
    )  # fmt: skip
    p.add_argument("--workers", type=int, default=None, help="with --run: worker processes")
    p.add_argument("--scale", default=None, help="paper (default) or quick")
    p.add_argument("--runs", type=int, help="robots per cell (default the scale's)")
    p.add_argument("--trials", type=int, help="trials of a 30,000-trial run (default the scale's)")
    p.add_argument("--seed", type=int, default=None, help="base seed of the sweeps (default 0)")
    p.add_argument(
        "--crash",
        default=None,
        choices=CRASH_MODES,
        help=f"angle: the crash test to compare the codings with (default {CRASH_DEFAULT})",
    )
    p.add_argument(
        "--crash-radius",
        type=float,
        default=None,
        help="angle: the crash test's radius (default 1)",
    )
    p.add_argument("--store", default=DEFAULT_STORE, help="SQLite results store")
    p.add_argument("--out", default=_DEFAULT_OUT, help="output folder (default ./sarsalab-report)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(fn=cmd_readings)

    p = sub.add_parser("bench", help="steps per second, compiled vs plain Python")
    p.add_argument(
        "target", choices=["racetrack", "robot", "gym"],
        help="what to measure (gym: SARSA(lambda) with tile coding on mountain car, fused, "
        "step-wise over the compiled twin and over Gymnasium)",
    )  # fmt: skip
    p.add_argument("--steps", type=int, default=None, help="gym: agent steps (default 50000)")
    p.add_argument(
        "--trials", type=int, default=None,
        help="trials per method (default 100 race track, 2000 robot)",
    )  # fmt: skip
    p.add_argument(
        "--python-steps", type=int, default=None,
        help="steps of the plain-Python / plain-NumPy reference (default 100000 race track, "
        "20000 robot)",
    )  # fmt: skip
    p.add_argument(
        "--repeats",
        type=int,
        default=3,
        help="time each method this many times and keep the best (default 3)",
    )
    p.add_argument(
        "--crash", choices=CRASH_MODES, default=None,
        help=f"robot: the worlds' crash test (default {CRASH_DEFAULT}; forward measures the "
        "work of the releases before issue 12)",
    )  # fmt: skip
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(fn=cmd_bench)

    p = sub.add_parser("demo", help="the README's main job: Modified Q on the small track")
    p.add_argument("--out", default="sarsalab-demo", help="output folder (default ./sarsalab-demo)")
    p.add_argument(
        "--trials", type=int, default=10_000, help="race-track training trials (default 10000)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(fn=cmd_demo)

    p = sub.add_parser(
        "train",
        help="train one run: a race-track table (default) or a robot controller",
        description="`sarsalab train [racetrack] --track small ...` trains a lookup table on a "
        "race track; `sarsalab train robot ...` trains a robot controller (chapter 4's "
        "Q-learner or, with --learner, a chapter-5 learner), and with --save FILE saves it "
        "for `evaluate` and `show`.",
    )
    p.add_argument(
        "world", nargs="?", default="racetrack", choices=["racetrack", "robot", "gym"],
        help="racetrack (default), robot, or gym ENV_ID (any Gymnasium environment with a "
        "Discrete action space, or a bounded Box one with --learner ahc|srv|q-ahc)",
    )  # fmt: skip
    p.add_argument("env_id", nargs="?", default=None, help="gym: the environment id")
    p.add_argument("--rule", default="modified", help=f"one of: {', '.join(ALL_METHODS)}")
    p.add_argument(
        "--lam", "--lambda", dest="lam", type=float, default=None,
        help="lambda in [0, 1] (default 0.75 race track, 0.25 robot)",
    )  # fmt: skip
    p.add_argument(
        "--eta", "--alpha0", dest="eta", type=float, default=None,
        help="learning rate > 0: the race track's alpha0 of eq. A.3 (default 0.5), the "
        "robot's eta (default 2.0)",
    )  # fmt: skip
    p.add_argument(
        "--trials", type=int, default=None,
        help="training trials (default 200 race track, 30000 robot)",
    )  # fmt: skip
    p.add_argument(
        "--corrected", action="store_true",
        help="corrected outputs (fig. 3.2 step 5b): read Q afresh after each update",
    )  # fmt: skip
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument(
        "--save",
        help="race track: write Q, the steps and the track to this .npz (for `show --html`); "
        "robot: write the controller file (for `evaluate` and `show`); without it nothing is "
        "written",
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    g = p.add_argument_group("race track only")
    g.add_argument("--track", default=None, help="small (default), large or a track file")
    g.add_argument("--tau", type=float, default=None, help="tau of eq. A.3 (default 300)")
    g.add_argument(
        "--threshold", type=float, default=None,
        help="eligibility-buffer threshold in [0, 1) (default 0.1)",
    )  # fmt: skip
    g.add_argument("--policy", default=None, help="boltzmann (default), greedy or uniform")
    g = p.add_argument_group("gym only (the step-wise agent, sarsalab.agents)")
    g.add_argument(
        "--approx",
        default=None,
        help="tiles (default for a Box), rbf or table (default for Discrete)",
    )
    g.add_argument(
        "--trace", default=None, help="accumulating, replacing (default), dutch or true-online"
    )
    g.add_argument("--epsilon", type=float, default=None, help="epsilon-greedy's (default 0)")
    g.add_argument("--episodes", type=int, default=None, help="episodes (default 500)")
    g.add_argument("--steps", type=int, default=None, help="environment steps instead")
    g.add_argument("--tilings", type=int, default=None, help="tilings (default 8)")
    g.add_argument("--tiles", type=int, default=None, help="tiles per dimension (default 8)")
    g.add_argument(
        "--hashed-size",
        type=int,
        default=None,
        help="tiles3 index table size (default 4096; 0: an unhashed grid)",
    )
    g.add_argument(
        "--initial-value",
        type=float,
        default=None,
        help="every action value's start (default 0; optimism explores)",
    )
    g.add_argument(
        "--engine",
        default=None,
        choices=["twin", "gymnasium"],
        help="twin: the compiled twin fused with the agent (default where one "
        "exists: MountainCar-v0, CartPole-v1, Acrobot-v1); gymnasium: "
        "Gymnasium's own environment, step by step",
    )
    g.add_argument("--low", default=None, help="observation bounds, comma-separated")
    g.add_argument("--high", default=None, help="observation bounds, comma-separated")
    g.add_argument(
        "--reward-scale", type=float, default=None,
        help="multiply every reward by this (default 1; --approx mlp and --learner "
        "ahc|srv|q-ahc only: their sigmoid values lie in (0, 1)); the returns reported are "
        "of the scaled rewards",
    )  # fmt: skip
    g = p.add_argument_group("robot only")
    g.add_argument(
        "--learner", default=None,
        help="q (chapter 4's Q-learner, default), or a chapter-5 learner: ahc, srv, q-ahc, "
        "vector-ahc, separate-q-ahc, combined-q-ahc, grouped-q-ahc; gym: q (the Q-learners, "
        "Discrete actions) or ahc, srv, q-ahc (a bounded Box of actions, the MLP's inputs, "
        "the gymnasium engine)",
    )  # fmt: skip
    g.add_argument(
        "--task", default=None,
        help="discrete (six actions, default for q), steering (angle only, speed d) or "
        "vector (angle and speed); default: the learner's",
    )  # fmt: skip
    g.add_argument("--method", default=None, help="q: online (default) or replay")
    g.add_argument("--gamma", type=float, default=None, help="discount in [0, 1] (default 0.99)")
    g.add_argument(
        "--damaged-sensor", action="store_true",
        help="goal angle without the mod (section 4.4.1)",
    )  # fmt: skip
    _add_readings(g, "")
    g.add_argument("--jump", action="store_true", help="a 7th action: jump to a random free place")
    g.add_argument("--hidden", type=int, default=None, help="hidden units per network (default 3)")
    g.add_argument(
        "--architecture", default=None,
        help="separate (one network per action, default) or multi (one network)",
    )  # fmt: skip
    g.add_argument(
        "--max-steps", type=int, default=None, help="steps before a time-out (default 200)"
    )
    g.add_argument(
        "--world", dest="world_kind", default=None,
        help="rooms to train in: training (default), circles or big",
    )  # fmt: skip
    p.set_defaults(fn=cmd_train)

    def robot_view_options(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "file", help="an agent file written by `sarsalab train gym ENV_ID --save`, or a "
            "controller file written by `sarsalab train robot --save`",
        )  # fmt: skip
        p.add_argument(
            "--seed",
            type=int,
            default=0,
            help="seed of the rooms, or of an agent's first reset (default 0)",
        )
        p.add_argument("--json", action="store_true", help="print JSON")
        p = p.add_argument_group("robot controllers only")
        p.add_argument(
            "--world", dest="world_kind", default=None,
            help="training (default), circles or big rooms",
        )  # fmt: skip
        p.add_argument("--room-file", default=None, help="a JSON room file or a built-in room")
        p.add_argument(
            "--max-steps", type=int, default=None,
            help="steps before a time-out (default 200; 500 with --target-speed)",
        )  # fmt: skip
        p.add_argument(
            "--temperature", type=float, default=0.0,
            help="Boltzmann temperature; 0 (default) is greedy, ties at random",
        )  # fmt: skip
        p.add_argument(
            "--target-speed", type=float, default=None,
            help="catcher task: the target robot's speed as a fraction of d",
        )  # fmt: skip
        _add_readings(p, "", "the controller's", learner=False)
        return p

    p = sub.add_parser(
        "evaluate",
        help="a saved agent's greedy return on its environment, a saved robot controller "
        "on new rooms (payoff, goal, crash, time-out), or a race-track table's greedy trials "
        "beside the optimal floor",
    )
    robot = robot_view_options(p)
    robot.add_argument("--rooms", type=int, default=None, help="rooms (trials), default 1000")
    p.add_argument(
        "--episodes", type=int, default=None,
        help="agent files: greedy episodes, no learning (default 100); race-track tables: "
        "greedy trials (default 1000)",
    )  # fmt: skip
    p.add_argument(
        "--track", default=None,
        help="a race-track table: its track (default: the one the file names, else the "
        "built-in track with as many states)",
    )  # fmt: skip
    p.set_defaults(fn=cmd_evaluate)

    p = sub.add_parser(
        "show",
        help="draw a saved agent's learning curve (and mountain car's cost-to-go), a saved "
        "robot controller's trajectories in a room, or replay a controller or a race-track "
        "table (--html)",
    )
    robot = robot_view_options(p)
    robot.add_argument(
        "--starts", type=int, default=None,
        help="start poses to draw (default 4); a race-track table: start cells (default all)",
    )  # fmt: skip
    robot.add_argument(
        "--rooms", type=int, default=None,
        help="--html: rooms to replay, of seeds --seed, --seed + 1, ... (default 3; 1 with "
        "--room-file)",
    )  # fmt: skip
    p.add_argument(
        "--out", default=None,
        help="the picture to write (.png); robot controllers: this or --html; agent files: "
        "the learning curve (default ./<agent stem>-curve.png), its numbers beside it (.csv), "
        "and for MountainCar-v0 the cost-to-go as <name without -curve>-value.png and .csv",
    )  # fmt: skip
    p.add_argument(
        "--html", default=None, metavar="REPLAY.html",
        help="a robot controller or a race-track table (`sarsalab train --save`): write an "
        "animated replay, one self-contained page (play, pause, step, speed, room, start)",
    )  # fmt: skip
    p.add_argument(
        "--track", default=None,
        help="a race-track table: its track (default: the one the file names, else the "
        "built-in track with as many states)",
    )  # fmt: skip
    p.set_defaults(fn=cmd_show)
    return parser


def main(argv: list[str] | None = None) -> int:
    from sarsalab.envs.racetrack import TrackError
    from sarsalab.envs.robot import RoomError
    from sarsalab.experiments.store import MissingRuns, StoreError
    from sarsalab.experiments.sweep import ExecutorUnavailable
    from sarsalab.validation import ConfigError

    args = build_parser().parse_args(argv)
    try:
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


if __name__ == "__main__":  # pragma: no cover
    os.environ.setdefault("PYTHONHASHSEED", "0")
    sys.exit(main())
