"""``sarsalab show FILE``: a saved agent's learning curve, a robot controller's trajectories
or replay, a race-track table's replay."""

from __future__ import annotations

from pathlib import Path

from sarsalab.cli.common import default_arg, emit
from sarsalab.cli.saved import (
    controller_and_world,
    describe_learner,
    is_table,
    refuse_robot_options,
    robot_view_options,
    saved_agent,
)
from sarsalab.report.replay import robot_replay
from sarsalab.report.track_replay import racetrack_replay
from sarsalab.validation import ConfigError

#: the picture's and the replay's start poses and the replay's rooms: the replay's own
STARTS, ROOMS = default_arg(robot_replay, "starts"), default_arg(robot_replay, "rooms")


def cmd_show(args) -> int:
    """`sarsalab show FILE`: a saved step-wise agent's learning curve (and mountain car's
    cost-to-go), a saved robot controller's trajectories in a room (--out PNG) or their
    replay (--html), or a race-track table's greedy runs (--html)."""
    from sarsalab.report import replay

    if is_table(args):
        return _show_table(args)
    p = Path(args.file)
    if args.html is not None and p.is_file():
        from sarsalab.agents.io import is_agent_file

        if is_agent_file(p):
            raise ConfigError(f"--html replays a robot controller or a race-track table; {p} "
                              "is an agent file (`sarsalab train gym --save`), which has no "
                              "replay: `sarsalab show AGENT` draws its learning curve")  # fmt: skip
    if saved_agent(args, "show"):
        return _show_agent(args)
    if args.out is None and args.html is None:
        raise ConfigError("`sarsalab show` of a robot controller needs --out PICTURE.png or "
                          "--html REPLAY.html")  # fmt: skip
    if args.rooms is not None and args.html is None:
        raise ConfigError("--rooms applies to --html (the picture of --out draws one room, "
                          "the one of --seed)")  # fmt: skip
    if args.starts is None:
        args.starts = STARTS
    ctrl, params, _, trajectories, extra, world = controller_and_world(args)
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
        n_rooms = args.rooms if args.rooms is not None else 1 if world.kind == "file" else ROOMS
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
    return emit(args, out, format_show)


def _replay_about(ctrl, world, args, n_rooms: int) -> str:
    """The line under a robot replay's title: the controller and the rooms."""
    p = ctrl.params
    seeds = ", ".join(str(args.seed + i) for i in range(n_rooms))
    return (
        f"{describe_learner(p)}, eta = {p.get('eta')}, lambda = {p.get('lam')}, trained "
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
    from sarsalab.report import replay, track_replay

    p = Path(args.file)
    # show's options that do not apply to a table (max-steps and starts do), and "not given"
    refuse_robot_options(args, ("max_steps", "starts"), (("out", None),),
                          "`sarsalab show TABLE --html REPLAY.html` takes --track, --starts, "
                          "--max-steps, --seed and --json")  # fmt: skip
    if args.html is None:
        raise ConfigError(f"{p} is a race-track table: `sarsalab show` replays it with "
                          "--html REPLAY.html")  # fmt: skip
    track, q, params = track_replay.load_table(p, args.track)
    max_steps = (default_arg(track_replay.racetrack_replay, "max_steps")
                 if args.max_steps is None else args.max_steps)  # fmt: skip
    about = (
        f"{params.get('rule', '?')}, lambda = {params.get('lam')}, alpha0 = "
        f"{params.get('alpha0')}; greedy runs (ties at random), slip {track.slip:g}, seed "
        f"{args.seed}; at most {max_steps:,} steps"
    )
    data = track_replay.racetrack_replay(track, q, seed=args.seed, starts=args.starts,
                                   max_steps=max_steps, title=f"{p.name}: race-track replay",
                                   about=about)  # fmt: skip
    out = {
        "table": str(p),
        "track": track.name,
        "replay": str(replay.write_replay(args.html, data)),
        "starts": len(data["rooms"][0]["runs"]),
        "rooms": replay.replay_summary(data),
    }
    return emit(args, out, format_show)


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
    return emit(args, out, lambda o: "\n".join(f"wrote: {f}" for f in o["files"]))


def add_parser(sub) -> None:
    """The ``show`` command's parser."""
    p = sub.add_parser(
        "show",
        help="draw a saved agent's learning curve (and mountain car's cost-to-go), a saved "
        "robot controller's trajectories in a room, or replay a controller or a race-track "
        "table (--html)",
    )
    robot = robot_view_options(p, default_arg(racetrack_replay, "max_steps"))
    robot.add_argument(
        "--starts", type=int, default=None,
        help=f"start poses to draw (default {STARTS}); a race-track table: start cells "
        "(default all)",
    )  # fmt: skip
    robot.add_argument(
        "--rooms", type=int, default=None,
        help="--html: rooms to replay, of seeds --seed, --seed + 1, ... (default "
        f"{ROOMS}; 1 with --room-file)",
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
