"""``sarsalab train [racetrack]``: a lookup table trained on a race track (chapter 2), saved
with ``--save`` for ``evaluate`` and ``show --html``."""

from __future__ import annotations

import time

from sarsalab.cli.common import add_record_options, default_arg, emit, record_values
from sarsalab.learners.tabular import TableParams, train
from sarsalab.params import specs

#: every :class:`TableParams` field with a :func:`~sarsalab.params.param` is an option of
#: ``train [racetrack]``: a new field is a new option
OPTIONS = tuple(specs(TableParams))


def cmd_train_racetrack(args) -> int:
    import numpy as np

    from sarsalab.envs.racetrack import load_track
    from sarsalab.learners.tabular import evaluate_greedy
    from sarsalab.solvers import optimal_expected_steps

    track = load_track(args.track or default_arg(train, "track"))
    trials = default_arg(train, "n_trials") if args.trials is None else args.trials
    t0 = time.perf_counter()
    res = train(track, n_trials=trials, seed=args.seed, **record_values(args, OPTIONS))
    ev = evaluate_greedy(track, res.q, n_trials=100, seed=args.seed)
    out = {
        "track": track.name,
        "rule": res.params["rule"],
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
        from sarsalab.report.track_replay import save_table

        save_table(args.save, track, res.q, res.steps, res.params)
        out["saved"] = str(args.save)
    return emit(args, out, lambda o: "\n".join(f"{k:<26} {v}" for k, v in o.items()))


def add_parser(worlds):
    """The ``train racetrack`` parser (``train`` without a world word)."""
    p = worlds.add_parser(
        "racetrack",
        help="a lookup table on a race track (the default: `sarsalab train --track small ...`)",
        description="`sarsalab train [racetrack]` trains a lookup table on a race track "
        "(chapter 2; the world when none is named), and with --save FILE saves it for "
        "`evaluate` and `show --html`.",
    )
    add_record_options(p, TableParams, OPTIONS)
    p.add_argument("--trials", type=int, default=None,
                   help=f"training trials (default {default_arg(train, 'n_trials')})")  # fmt: skip
    p.add_argument("--seed", type=int, default=0, help="seed (default %(default)s)")
    p.add_argument(
        "--save",
        help="write Q, the steps and the track to this .npz (for `evaluate` and `show "
        "--html`); without it nothing is written",
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    track = default_arg(train, "track")
    p.add_argument("--track", default=None, help=f"small, large or a track file (default {track})")
    p.set_defaults(fn=cmd_train_racetrack)
    return p
