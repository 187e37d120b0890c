"""``sarsalab train [racetrack]``: a lookup table trained on a race track (chapter 2), saved
with ``--save`` for ``evaluate`` and ``show --html``."""

from __future__ import annotations

import time

from sarsalab.cli.common import emit


def cmd_train_racetrack(args) -> int:
    import numpy as np

    from sarsalab.envs.racetrack import load_track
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
        from sarsalab.report.replay import save_table

        save_table(args.save, track, res.q, res.steps, res.params)
        out["saved"] = str(args.save)
    return emit(args, out, lambda o: "\n".join(f"{k:<26} {v}" for k, v in o.items()))


def add_parser(worlds):
    """The ``train racetrack`` parser (``train`` without a world word)."""
    from sarsalab.rules import ALL_METHODS

    p = worlds.add_parser(
        "racetrack",
        help="a lookup table on a race track (the default: `sarsalab train --track small ...`)",
        description="`sarsalab train [racetrack]` trains a lookup table on a race track "
        "(chapter 2; the world when none is named), and with --save FILE saves it for "
        "`evaluate` and `show --html`.",
    )
    p.add_argument("--rule", default="modified", help=f"one of: {', '.join(ALL_METHODS)}")
    p.add_argument(
        "--lam", "--lambda", dest="lam", type=float, default=None,
        help="lambda in [0, 1] (default 0.75)",
    )  # fmt: skip
    p.add_argument(
        "--eta", "--alpha0", dest="eta", type=float, default=None,
        help="learning rate > 0: alpha0 of eq. A.3 (default 0.5)",
    )  # fmt: skip
    p.add_argument("--trials", type=int, default=None, help="training trials (default 200)")
    p.add_argument(
        "--corrected", action="store_true",
        help="corrected outputs (fig. 3.2 step 5b): read Q afresh after each update",
    )  # fmt: skip
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument(
        "--save",
        help="write Q, the steps and the track to this .npz (for `evaluate` and `show "
        "--html`); without it nothing is written",
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--track", default=None, help="small (default), large or a track file")
    p.add_argument("--tau", type=float, default=None, help="tau of eq. A.3 (default 300)")
    p.add_argument(
        "--threshold", type=float, default=None,
        help="eligibility-buffer threshold in [0, 1) (default 0.1)",
    )  # fmt: skip
    p.add_argument("--policy", default=None, help="boltzmann (default), greedy or uniform")
    p.set_defaults(fn=cmd_train_racetrack)
    return p
