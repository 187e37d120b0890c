"""``sarsalab evaluate FILE``: a saved agent, robot controller or race-track table, tried
without learning."""

from __future__ import annotations

import time
from pathlib import Path

from sarsalab.agents.agent import evaluate as evaluate_agent
from sarsalab.cli.common import default_arg, emit
from sarsalab.cli.saved import (
    controller_and_world,
    is_table,
    refuse_robot_options,
    robot_view_options,
    saved_agent,
)
from sarsalab.experiments.readings import ANGLE_DEFAULT, LEGACY
from sarsalab.learners.connectionist import evaluate_robot
from sarsalab.learners.tabular import evaluate_greedy
from sarsalab.validation import ConfigError

#: a world without a crash radius (a file from before it was a reading) has the legacy one;
#: the radius is printed only when it is another
_R1 = LEGACY["crash_radius"]

#: ``evaluate TABLE``'s greedy trials: ten times :func:`evaluate_greedy`'s quick look, so
#: the mean trial length beside the optimal floor is good to about 1 %
TABLE_TRIALS = 1_000


def cmd_evaluate(args) -> int:
    """`sarsalab evaluate FILE`: a saved step-wise agent (`train gym --save`) on its
    environment, a saved robot controller (`train robot --save`) on new rooms, or a saved
    race-track table (`train --save`) in greedy trials beside the track's optimal floor."""
    if is_table(args):
        return _evaluate_table(args)
    if saved_agent(args, "evaluate"):
        return _evaluate_agent(args)
    if args.episodes is not None:
        raise ConfigError("--episodes applies to an agent file (`sarsalab train gym --save`); "
                          "a robot controller is evaluated on --rooms")  # fmt: skip
    ctrl, params, evaluate, _, extra, world = controller_and_world(args)
    t0 = time.perf_counter()
    ev = evaluate(
        world,
        ctrl.weights,
        params,
        **({} if args.rooms is None else {"n_rooms": args.rooms}),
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
    return emit(args, out, format_evaluation)


def _evaluate_table(args) -> int:
    """`sarsalab evaluate TABLE`: greedy trials of a race-track table (slip on, no learning,
    ties at random; :func:`sarsalab.learners.tabular.evaluate_greedy`) beside the optimal
    floor, value iteration's expected trial length from the start line."""
    import numpy as np

    from sarsalab.report import track_replay
    from sarsalab.solvers import optimal_expected_steps

    p = Path(args.file)
    refuse_robot_options(args, ("max_steps",), (), "`sarsalab evaluate TABLE` takes --track, "
                          "--episodes, --max-steps, --seed and --json")  # fmt: skip
    trials = TABLE_TRIALS if args.episodes is None else args.episodes
    if trials < 1:
        raise ConfigError(f"--episodes must be at least 1, got {trials}")
    max_steps = (
        default_arg(evaluate_greedy, "max_steps") if args.max_steps is None else (args.max_steps)
    )
    if max_steps < 1:
        raise ConfigError(f"--max-steps must be at least 1, got {max_steps}")
    track, q, params = track_replay.load_table(p, args.track)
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
    return emit(args, out, format_table_evaluation)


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
        + (f" (radius {w['crash_radius']:g})" if w.get("crash_radius", _R1) != _R1 else "")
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

    episodes = default_arg(evaluate_agent, "episodes") if args.episodes is None else (args.episodes)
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
    return emit(args, out, format_agent_evaluation)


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


def add_parser(sub) -> None:
    """The ``evaluate`` command's parser."""
    p = sub.add_parser(
        "evaluate",
        help="a saved agent's greedy return on its environment, a saved robot controller "
        "on new rooms (payoff, goal, crash, time-out), or a race-track table's greedy trials "
        "beside the optimal floor",
    )
    robot = robot_view_options(p, default_arg(evaluate_greedy, "max_steps"))
    robot.add_argument("--rooms", type=int, default=None, help="rooms (trials) (default "
                       f"{default_arg(evaluate_robot, 'n_rooms'):,})")  # fmt: skip
    p.add_argument(
        "--episodes", type=int, default=None,
        help="agent files: greedy episodes, no learning (default "
        f"{default_arg(evaluate_agent, 'episodes')}); race-track tables: greedy trials "
        f"(default {TABLE_TRIALS:,})",
    )  # fmt: skip
    p.add_argument(
        "--track", default=None,
        help="a race-track table: its track (default: the one the file names, else the "
        "built-in track with as many states)",
    )  # fmt: skip
    p.set_defaults(fn=cmd_evaluate)
