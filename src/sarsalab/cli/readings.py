"""``sarsalab readings crash|angle|screen|final``: the robot world's readings scored
against the thesis (docs/readings.md)."""

from __future__ import annotations

from pathlib import Path

from sarsalab.cli.common import BASE_SEED, DEFAULT_OUT, base_seed, emit, store_suffix
from sarsalab.experiments.readings import CRASH_DEFAULT, CRASH_MODES, LEGACY, READINGS
from sarsalab.experiments.store import DEFAULT_STORE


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
            base_seed=base_seed(args), crash=scale["crash"],
            crash_radius=scale.get("crash_radius", LEGACY["crash_radius"]),
        )  # fmt: skip
    out = Path(args.out) / f"readings-{args.which}"
    res["files"] = [str(write_json(out / f"readings-{args.which}.json", res))]
    return emit(args, res, format_readings)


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
    runs, trials, seed = scale["runs"], scale["trials"], base_seed(args)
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
                    f"`sarsalab readings screen --run{store_suffix(args)}` first"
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
    return emit(args, res, render)


def add_parser(sub) -> None:
    """The ``readings`` command's parser."""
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
    p.add_argument(
        "--seed", type=int, default=None, help=f"base seed of the sweeps (default {BASE_SEED})"
    )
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
        help=f"angle: the crash test's radius (default {READINGS['crash_radius']:g})",
    )
    p.add_argument("--store", default=DEFAULT_STORE, help="SQLite results store")
    p.add_argument("--out", default=DEFAULT_OUT, help=f"output folder (default ./{DEFAULT_OUT})")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(fn=cmd_readings)
