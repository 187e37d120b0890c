"""``sarsalab train [racetrack|robot|gym ENV_ID]``: train one run (a race-track table,
a robot controller or a step-wise agent on a Gymnasium environment)."""

from __future__ import annotations

import json
import time
from pathlib import Path

from sarsalab.cli.common import add_readings, emit
from sarsalab.cli.train_gym import cmd_train_gym
from sarsalab.cli.train_robot import cmd_train_robot
from sarsalab.experiments.chapter4 import READINGS
from sarsalab.validation import ConfigError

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
        _refuse_other_world(args, _RACETRACK_ONLY, "the robot", "racetrack")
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
    return emit(args, out, lambda o: "\n".join(f"{k:<26} {v}" for k, v in o.items()))


def add_parser(sub) -> None:
    """The ``train`` command's parser (all three worlds)."""
    from sarsalab.rules import ALL_METHODS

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
    add_readings(g, "")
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
