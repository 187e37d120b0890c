"""The ``sarsalab`` command: a thin layer over the library.

Every command that prints a table also takes ``--json``.  Errors in the input (unknown
names, out-of-range parameters, bad files) print one line naming the problem and exit 2.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from sarsalab import __version__

EXIT_BAD_INPUT = 2


def _experiments():
    from sarsalab.experiments import racetrack

    return racetrack


def _groups() -> dict[str, tuple[str, ...]]:
    """Ids that name several experiments at once."""
    ids = tuple(_experiments().EXPERIMENTS)
    return {"chapter2": tuple(i for i in ids if i.startswith("fig2."))}


def _resolve_ids(eid: str) -> tuple[str, ...]:
    ex = _experiments()
    groups = _groups()
    if eid in groups:
        return groups[eid]
    ex.get_experiment(eid)
    return (eid,)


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
    ex = _experiments()
    rows = [{"id": e.id, "what": e.title} for e in ex.EXPERIMENTS.values()]
    rows += [{"id": g, "what": "all of " + ", ".join(ids)} for g, ids in _groups().items()]
    if args.json:
        _dump(rows)
    else:
        w = max(len(r["id"]) for r in rows)
        for r in rows:
            print(f"{r['id']:<{w}}  {r['what']}")
    return 0


def _configs_for(ids, args):
    ex = _experiments()
    runs, epochs = ex.resolve_scale(args.scale, args.runs, args.epochs)
    per_exp = {}
    for i in ids:
        cfgs = ex.experiment_configs(
            ex.get_experiment(i), runs=runs, epochs=epochs, base_seed=args.seed
        )
        per_exp[i] = [c for cs in cfgs.values() for c in cs]
    return runs, epochs, per_exp


def _cost(config: dict) -> float:
    """A rough relative cost, so the longest runs start first and the cores stay busy."""
    rule = config["params"]["rule"]
    per_rule = {
        "rtdp": 0.2,
        "modified": 0.5,
        "fixed": 0.5,
        "fixed-summation": 0.6,
        "q-lambda": 0.6,
        "summation-q-lambda": 0.6,
    }
    return (3.0 if config["track"] == "large" else 1.0) * per_rule.get(rule, 1.0)


def cmd_run(args) -> int:
    from sarsalab.experiments.racetrack import run_config
    from sarsalab.experiments.store import ResultStore, config_key
    from sarsalab.experiments.sweep import run_sweep

    ids = _resolve_ids(args.experiment)
    runs, epochs, per_exp = _configs_for(ids, args)
    unique = {config_key(c): c for cs in per_exp.values() for c in cs}
    configs = sorted(unique.values(), key=_cost, reverse=True)
    t0 = time.perf_counter()
    with ResultStore(args.store) as store:
        summary = run_sweep(
            configs,
            run_config,
            store,
            workers=args.workers,
            experiment=args.experiment,
            progress=not args.no_progress,
            desc=args.experiment,
        )
        for i, cs in per_exp.items():
            store.tag_many([config_key(c) for c in cs], i)
    out = {
        "experiment": args.experiment,
        "runs_per_curve": runs,
        "epochs": epochs,
        "store": str(args.store),
        "distinct_runs": summary.total,
        "already_done": summary.already_done,
        "ran": summary.ran,
        "diverged": summary.diverged,
        "wall_seconds": time.perf_counter() - t0,
    }
    if args.json:
        _dump(out)
    else:
        print(
            f"{args.experiment}: {summary.total} distinct runs ({runs} per curve, {epochs} "
            f"epochs of 20 trials): {summary.already_done} already in {args.store}, "
            f"{summary.ran} run now ({summary.diverged} diverged) in "
            f"{out['wall_seconds']:.1f} s"
        )
        print(
            f"next: sarsalab report {args.experiment}"
            + (f" --store {args.store}" if str(args.store) != "sarsalab-results.db" else "")
        )
    return 0


def cmd_report(args) -> int:
    from sarsalab.experiments.store import ResultStore
    from sarsalab.report.racetrack import collect, format_table, summary, write_report

    ex = _experiments()
    ids = _resolve_ids(args.experiment)
    runs, epochs = ex.resolve_scale(args.scale, args.runs, args.epochs)
    if not Path(args.store).exists():
        raise FileNotFoundError(
            f"no results store at {args.store}; run `sarsalab run {args.experiment}` first"
        )
    results = []
    with ResultStore(args.store) as store:
        for i in ids:
            exp = ex.get_experiment(i)
            data = collect(exp, store, runs=runs, epochs=epochs, base_seed=args.seed)
            files = write_report(exp, data, Path(args.out) / i)
            summ = summary(exp, data)
            summ["files"] = [str(f) for f in files]
            results.append(summ)
    if args.json:
        _dump(results if len(results) > 1 else results[0])
    else:
        for summ in results:
            print(format_table(summ))
            print("wrote: " + ", ".join(summ["files"]))
            print()
    return 0


def cmd_bench(args) -> int:
    from sarsalab.bench import bench_racetrack, format_bench
    from sarsalab.validation import check_int

    b = bench_racetrack(
        n_trials=check_int("trials", args.trials, 1),
        python_steps=check_int("python-steps", args.python_steps, 1),
        repeats=check_int("repeats", args.repeats, 1),
    )
    return _emit(args, b, format_bench)


def cmd_demo(args) -> int:
    from sarsalab.demo import format_demo, run_demo

    s = run_demo(args.out, n_trials=args.trials, seed=args.seed)
    return _emit(args, s, format_demo)


def cmd_train(args) -> int:
    import numpy as np

    from sarsalab.envs.racetrack import load_track
    from sarsalab.learners.tabular import evaluate_greedy, train
    from sarsalab.solvers import optimal_expected_steps

    track = load_track(args.track)
    t0 = time.perf_counter()
    res = train(
        track, args.rule, n_trials=args.trials, seed=args.seed, lam=args.lam,
        alpha0=args.alpha0, tau=args.tau, threshold=args.threshold, policy=args.policy,
        corrected=args.corrected,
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
        np.savez_compressed(buf, q=res.q, steps=res.steps, params=np.array(json.dumps(res.params)))
        atomic_write_bytes(args.save, buf.getvalue())
        out["saved"] = str(args.save)
    return _emit(args, out, lambda o: "\n".join(f"{k:<26} {v}" for k, v in o.items()))


# --------------------------------------------------------------------------------------------
# parser


def _add_scale(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--scale",
        default="paper",
        help="paper (25 runs, 500 epochs) or quick (5 runs, 50 epochs); default paper",
    )
    p.add_argument("--runs", type=int, help="runs per curve (overrides the scale)")
    p.add_argument("--epochs", type=int, help="epochs of 20 trials (overrides the scale)")
    p.add_argument("--seed", type=int, default=0, help="base seed of the sweep (default 0)")
    p.add_argument(
        "--store",
        default="sarsalab-results.db",
        help="SQLite results store (default ./sarsalab-results.db)",
    )


def build_parser() -> argparse.ArgumentParser:
    from sarsalab.rules import ALL_METHODS

    parser = argparse.ArgumentParser(
        prog="sarsalab",
        description="Rummery (1995), Problem Solving with Reinforcement Learning: the "
        "algorithms and the thesis's experiments.",
    )
    parser.add_argument("--version", action="version", version=f"sarsalab {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("list", help="every experiment id and what it reproduces")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(fn=cmd_list)

    p = sub.add_parser("run", help="run an experiment's sweep into the results store")
    p.add_argument("experiment", help="experiment id (see `sarsalab list`)")
    _add_scale(p)
    p.add_argument(
        "--workers", type=int, default=None, help="worker processes (default: every core)"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(fn=cmd_run)

    p = sub.add_parser("report", help="figures (PNG), curves (CSV) and a table from the store")
    p.add_argument("experiment", help="experiment id (see `sarsalab list`)")
    _add_scale(p)
    p.add_argument(
        "--out",
        default="sarsalab-report",
        help="output folder (default ./sarsalab-report; one sub-folder per experiment)",
    )
    p.add_argument("--json", action="store_true", help="print the numbers as JSON")
    p.set_defaults(fn=cmd_report)

    p = sub.add_parser("bench", help="steps per second, compiled vs plain Python")
    p.add_argument("target", choices=["racetrack"], help="what to measure")
    p.add_argument("--trials", type=int, default=100, help="trials per method (default 100)")
    p.add_argument(
        "--python-steps",
        type=int,
        default=100_000,
        help="steps of the plain-Python reference (default 100000)",
    )
    p.add_argument(
        "--repeats",
        type=int,
        default=3,
        help="time each method this many times and keep the best (default 3)",
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(fn=cmd_bench)

    p = sub.add_parser("demo", help="the README's main job: Modified Q on the small track")
    p.add_argument("--out", default="sarsalab-demo", help="output folder (default ./sarsalab-demo)")
    p.add_argument("--trials", type=int, default=500, help="training trials (default 500)")
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(fn=cmd_demo)

    p = sub.add_parser("train", help="train one run of any rule on a track and summarise it")
    p.add_argument("--track", default="small", help="small, large or a track file")
    p.add_argument("--rule", default="modified", help=f"one of: {', '.join(ALL_METHODS)}")
    p.add_argument(
        "--lam",
        "--lambda",
        dest="lam",
        type=float,
        default=0.75,
        help="lambda in [0, 1] (default 0.75)",
    )
    p.add_argument(
        "--alpha0",
        "--eta",
        dest="alpha0",
        type=float,
        default=0.5,
        help="initial learning rate alpha0 (eta) > 0, eq. A.3 (default 0.5)",
    )
    p.add_argument("--tau", type=float, default=300.0, help="tau of eq. A.3 (default 300)")
    p.add_argument(
        "--threshold",
        type=float,
        default=0.1,
        help="eligibility-buffer threshold in [0, 1) (default 0.1)",
    )
    p.add_argument("--policy", default="boltzmann", help="boltzmann, greedy or uniform")
    p.add_argument(
        "--corrected", action="store_true", help="read Q afresh at update time (fig. 3.2 step 5b)"
    )
    p.add_argument("--trials", type=int, default=200, help="training trials (default 200)")
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument("--save", help="write the final Q table and steps to this .npz file")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(fn=cmd_train)
    return parser


def main(argv: list[str] | None = None) -> int:
    from sarsalab.envs.racetrack import TrackError
    from sarsalab.experiments.store import StoreError
    from sarsalab.report.racetrack import MissingRuns
    from sarsalab.validation import ConfigError

    args = build_parser().parse_args(argv)
    try:
        return args.fn(args)
    except (ConfigError, TrackError, StoreError, MissingRuns, FileNotFoundError) as e:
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
