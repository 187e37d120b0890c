"""``sarsalab run EXPERIMENT``: an experiment's sweep into the results store."""

from __future__ import annotations

import time

from sarsalab.cli.common import (
    add_scale,
    base_seed,
    chapter_scale,
    dump,
    same_options,
    store_suffix,
)


def cmd_run(args) -> int:
    from sarsalab.chapters import resolve
    from sarsalab.experiments.store import ResultStore, config_key
    from sarsalab.experiments.sweep import check_executor, run_sweep

    check_executor(args.executor, args.address)  # before the store is opened or made
    chapter, ids = resolve(args.experiment)
    check_extra = getattr(chapter.experiments, "check_extra", None)
    if check_extra is not None:  # an optional extra the runs need (modern: SB3), before any work
        check_extra()
    scale = chapter_scale(chapter, args)
    seed = base_seed(args)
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
        "next": f"sarsalab report {args.experiment}{same_options(args)}",
        "next_html": f"sarsalab report all --html{store_suffix(args)}",
    }
    if args.json:
        dump(out)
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


def add_parser(sub) -> None:
    """The ``run`` command's parser."""
    p = sub.add_parser("run", help="run an experiment's sweep into the results store")
    p.add_argument("experiment", help="experiment id (see `sarsalab list`)")
    add_scale(p)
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
