"""``sarsalab train gym ENV_ID``: the step-wise agent on a Gymnasium environment."""

from __future__ import annotations

import dataclasses
import time

from sarsalab.cli.common import emit
from sarsalab.validation import ConfigError


def cmd_train_gym(args) -> int:
    """`sarsalab train gym ENV_ID`: the step-wise agent on a Gymnasium environment (the
    Q-learners for a Discrete action space; with --learner ahc|srv|q-ahc chapter 5's
    ACAgent for a Box, through Gymnasium's environment over the MLP's scaled inputs)."""
    import math

    import gymnasium
    import numpy as np

    import sarsalab.envs  # noqa: F401 (registers sarsalab's own ids)
    from sarsalab.agents import evaluate, fit, setup, solved_at
    from sarsalab.agents.io import save_agent
    from sarsalab.agents.spaces import AC_LEARNERS, LEARNERS, agent_for

    if args.learner is not None and args.learner not in LEARNERS:
        raise ConfigError(
            f"--learner {args.learner!r}: `train gym` takes one of {', '.join(LEARNERS)} (q: "
            "the Q-learners for a Discrete action space; the others chapter 5's for a Box)"
        )
    if args.env_id is None:
        raise ConfigError("`sarsalab train gym` needs an environment id, e.g. CartPole-v1")
    if args.episodes is not None and args.steps is not None:
        raise ConfigError("give one of --episodes and --steps, not both")
    try:
        env = gymnasium.make(args.env_id)
    except gymnasium.error.Error as e:
        raise ConfigError(f"unknown or unusable environment {args.env_id!r}: {e}") from None
    # the learner the library picks where none is given: chapter 5's AHC for a Box of actions
    box_actions = isinstance(env.action_space, gymnasium.spaces.Box)
    learner = args.learner or ("ahc" if box_actions else "q")
    ac = learner in AC_LEARNERS
    if ac:
        networks = args.approx == "mlp"
        only_q = [("--rule", args.rule), ("--trace", args.trace), ("--policy", args.policy)]
        if networks:  # chapter 5's sigmoid networks: no tiles, no start value
            only_q += [("--epsilon", args.epsilon is not None),
                       ("--initial-value", args.initial_value is not None),
                       ("--tilings", args.tilings), ("--tiles", args.tiles),
                       ("--hashed-size", args.hashed_size is not None)]  # fmt: skip
        for name, given in only_q:
            if given:
                raise ConfigError(f"{name} applies to --learner q, not to {learner!r}"
                                  + (" over --approx mlp" if networks else ""))  # fmt: skip
        if args.engine == "twin":
            raise ConfigError(f"--learner {learner} runs through Gymnasium: --engine gymnasium")
    if args.eta_actor is not None and not (ac and args.approx != "mlp"):
        raise ConfigError("--eta-actor is the step of chapter 5's actors over linear features "
                          "(--learner ahc|srv|q-ahc, --approx tiles|rbf|table)")  # fmt: skip
    approx = args.approx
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
    if args.hidden is not None and approx != "mlp":
        raise ConfigError("--hidden applies to --approx mlp (the networks' hidden units)")
    if approx == "mlp":  # the MLP takes only the input bounds
        extra = [k for k in feature_options if k not in ("low", "high")]
        if extra:
            raise ConfigError(f"{', '.join(extra)}: tile options; --approx mlp takes only "
                              "--low / --high")  # fmt: skip
    hidden = {} if args.hidden is None else {"hidden": args.hidden}
    if ac and approx == "mlp":  # chapter 5's networks: the robot's defaults unless given
        given = {"eta": args.eta, "lam": args.lam, "gamma": args.gamma}
    elif ac:
        given = {"eta": args.eta, "eta_actor": args.eta_actor, "lam": args.lam,
                 "gamma": args.gamma, "epsilon": args.epsilon,
                 "initial_value": args.initial_value}  # fmt: skip
    else:
        given = {"rule": args.rule, "trace": args.trace, "policy": args.policy,
                 "eta": args.eta, "lam": args.lam, "gamma": args.gamma,
                 "epsilon": args.epsilon, "initial_value": args.initial_value}  # fmt: skip
    given = {k: v for k, v in given.items() if v is not None}
    # the library chooses what is not given (sarsalab.agents.setup.choose) and says why
    agent = agent_for(env, approx, learner=args.learner, feature_options=feature_options,
                      seed=args.seed, **given, **hidden)  # fmt: skip
    choices = {c.key: c for c in agent.choices}
    approx = approx or choices["approx"].value
    spec = agent.inputs.spec() if approx == "mlp" else agent.features.spec()
    found = None  # the bounds the library found, said in the output (issue 26)
    if "low/high" in choices:
        from sarsalab.agents.bounds import found_text, unbounded_dims

        found = found_text(spec["low"], spec["high"], unbounded_dims(env.observation_space))
    reward_map = None
    if approx == "mlp":
        # the sigmoid networks learn from mapped rewards (agents.reward_map); every return
        # printed or saved is in the environment's own units (the wrapper's env_returns,
        # greedy episodes on the plain environment), so the threshold and `evaluate` agree
        from sarsalab.agents.reward_map import Mapped, RewardMap

        if args.reward_scale is not None:
            reward_map = RewardMap("affine", scale)
            choices.pop("reward_map", None)
        else:
            reward_map = RewardMap(**choices["reward_map"].value)
        env = Mapped(raw_env, reward_map)
    episodes = args.episodes if args.steps is None else None
    if episodes is None and args.steps is None:
        episodes = choices["episodes"].value
    else:  # the budget was given
        del choices["episodes"]
    from sarsalab.envs.classic import TWINS

    engine = args.engine or setup.default_engine(args.env_id, approx, args.steps, learner)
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
    ev = None
    if res.diverged is None:
        ev = evaluate(raw_env, agent, episodes=setup.EVAL_EPISODES, seed=args.seed + 1)
    returns = res.returns if reward_map is None else env.env_returns[: len(res.returns)]
    # Gymnasium's own threshold (its registration's), where it gives one
    threshold = setup.reward_threshold(raw_env)
    solved = solved_at(returns, threshold) if threshold is not None else None
    out = {
        "env_id": args.env_id,
        "engine": engine,
        "learner": learner,
        "reward_scale": scale,
        "reward_map": None if reward_map is None else reward_map.to_dict(),
        "agent": agent.config,
        "features": spec if approx == "mlp" else spec | {"size": agent.features.size},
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
        "bounds_found": found,
        "chosen": [dataclasses.asdict(c) for c in choices.values()],
    }
    if args.save:
        summary = {k: out[k] for k in ("episodes", "steps", "diverged", "mean_return_last_100",
                                       "greedy_mean_return")}  # fmt: skip
        summary["returns"] = [float(r) for r in returns]
        summary["chosen"] = out["chosen"]
        out["saved"] = str(save_agent(args.save, agent, env_id=args.env_id, summary=summary))
    return emit(args, out, _text)


def _text(out: dict) -> str:
    """The result a line a field, and each choice the library made on a line of its own."""
    from sarsalab.agents.setup import Choice

    lines = [f"{k:<22} {v}" for k, v in out.items() if k not in ("agent", "features", "chosen")]
    lines += [f"{'chosen':<22} {Choice(**c).text()}" for c in out["chosen"]]
    return "\n".join(lines)


#: the tile coding's options: flag, features_for's keyword, what it is
_TILE_OPTIONS = (
    ("--tilings", "n_tilings", "tilings"),
    ("--tiles", "tiles", "tiles per dimension"),
    ("--hashed-size", "hashed_size", "tiles3 index table size"),
)


def add_parser(worlds):
    """The ``train gym ENV_ID`` parser."""
    from sarsalab.agents import setup
    from sarsalab.rules import ALL_METHODS

    d = setup.LINEAR_DEFAULTS

    p = worlds.add_parser(
        "gym",
        help="the step-wise agent (sarsalab.agents) on a Gymnasium environment",
        description="`sarsalab train gym ENV_ID` trains the step-wise agent (sarsalab.agents) "
        "on a Gymnasium environment: the Q-learners for a Discrete action space, or with "
        "--learner ahc|srv|q-ahc chapter 5's for a bounded Box; with --save FILE it saves "
        "the agent for `evaluate` and `show`.",
    )
    p.add_argument(
        "env_id", nargs="?", default=None, metavar="ENV_ID",
        help="the environment id (any Gymnasium environment with a Discrete action space, or "
        "a bounded Box one with --learner ahc|srv|q-ahc)",
    )  # fmt: skip
    p.add_argument(
        "--rule", default=None,
        help=f"--learner q: one of: {', '.join(ALL_METHODS)} (default {d['rule']})",
    )  # fmt: skip
    p.add_argument(
        "--lam", "--lambda", dest="lam", type=float, default=None,
        help="lambda in [0, 1] (default " + ", ".join(f"{v:g} over {a}" for a, v in
             setup.LAM_BY_APPROX.items()) + "; chapter 5's with --learner ahc|srv|q-ahc)",
    )  # fmt: skip
    p.add_argument(
        "--eta", "--alpha0", dest="eta", type=float, default=None,
        help=f"learning rate > 0 (default {setup.STEP_PER_ACTIVE} / the tilings with tiles, "
        f"else {setup.STEP_PER_ACTIVE}; chapter 5's with --learner ahc|srv|q-ahc)",
    )  # fmt: skip
    p.add_argument(
        "--eta-actor", dest="eta_actor", type=float, default=None,
        help=f"--learner ahc|srv|q-ahc over linear features: the actors' step size > 0 "
        f"(default the critic's, {setup.AC_STEP_PER_ACTIVE} / the tilings with tiles)",
    )  # fmt: skip
    p.add_argument(
        "--gamma", type=float, default=None,
        help=f"discount in [0, 1] (default 1 under a time limit, else "
        f"{setup.GAMMA_WITHOUT_LIMIT:g}; chapter 5's with --learner ahc|srv|q-ahc)",
    )  # fmt: skip
    p.add_argument("--seed", type=int, default=0, help="seed (default %(default)s)")
    p.add_argument(
        "--save",
        help="write the agent file (for `evaluate` and `show`); without it nothing is written",
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument(
        "--learner", default=None,
        help="q (the Q-learners, Discrete actions; default) or ahc, srv, q-ahc (a bounded "
        "Box of actions, the MLP's inputs, the gymnasium engine)",
    )  # fmt: skip
    p.add_argument(
        "--approx",
        default=None,
        help="tiles (default for a Box), rbf, table (default for Discrete) or mlp",
    )
    p.add_argument(
        "--trace", default=None,
        help="accumulating, replacing, dutch or true-online (default: "
        + ", ".join(f"{t} with {a}" for a, t in setup.TRACE_BY_APPROX.items() if t) + ")",
    )  # fmt: skip
    p.add_argument(
        "--policy", default=None,
        help=f"epsilon-greedy, greedy or boltzmann (default {d['policy']})",
    )  # fmt: skip
    p.add_argument(
        "--epsilon", type=float, default=None,
        help="epsilon-greedy's (default 0: the optimistic start explores)",
    )  # fmt: skip
    p.add_argument(
        "--episodes", type=int, default=None,
        help=f"episodes (default {setup.TRAIN_EPISODES}, or {setup.EPISODES_PER_STATE} per "
        "state of a Discrete observation where that is more)",
    )  # fmt: skip
    p.add_argument("--steps", type=int, default=None, help="environment steps instead")
    # the tile coding's options, each with the rule that chooses it (agents.setup)
    lo, hi = setup.TILES_RANGE
    rules = {
        "n_tilings": f"a power of two >= 4 x the dimensions, at least {setup.MIN_TILINGS}",
        "tiles": f"about {setup.TILES_PER_TILING} tiles a tiling, {lo} to {hi} a dimension",
        "hashed_size": f"an unhashed grid up to {setup.UNHASHED_MAX:,} features, else "
        f"{setup.HASHED_SIZE:,}; 0: an unhashed grid",
    }
    for flag, name, what in _TILE_OPTIONS:
        p.add_argument(flag, type=int, default=None, help=f"{what} (default {rules[name]})")
    p.add_argument(
        "--initial-value", type=float, default=None,
        help="every action value's start (default: the time limit x the largest reward of "
        "a random step that did not end its episode, or 0 where that is below 0; optimism "
        "explores)",
    )  # fmt: skip
    p.add_argument(
        "--engine",
        default=None,
        choices=["twin", "gymnasium"],
        help="twin: the compiled twin fused with the agent (default where one "
        "exists: MountainCar-v0, CartPole-v1, Acrobot-v1); gymnasium: "
        "Gymnasium's own environment, step by step",
    )
    p.add_argument("--low", default=None, help="observation bounds, comma-separated")
    p.add_argument("--high", default=None, help="observation bounds, comma-separated")
    p.add_argument(
        "--reward-scale", type=float, default=None,
        help="--approx mlp only (the sigmoid networks, whose values lie in (0, 1)): the "
        "agent learns from every reward times this (default: a map the library chooses "
        "from the random steps' rewards and the horizon); the returns reported stay in the "
        "environment's units",
    )  # fmt: skip
    p.add_argument(
        "--hidden", type=int, default=None,
        help="hidden units per network (--approx mlp, --learner ahc|srv|q-ahc)",
    )  # fmt: skip
    p.set_defaults(fn=cmd_train_gym)
    return p
