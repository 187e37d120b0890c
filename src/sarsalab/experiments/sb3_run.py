"""One run of the ``modern`` comparison (:mod:`sarsalab.experiments.sb3`): the thesis's
Modified Q or a Stable-Baselines3 learner on the robot or the race track, its criteria
(pure functions of the training sequences) and the greedy evaluation on table 4.6's rooms.
The experiments, their configurations and the settings search are in
:mod:`sarsalab.experiments.sb3`, which re-exports every name here."""

from __future__ import annotations

import time
from fractions import Fraction

import numpy as np

from sarsalab.criteria import ABOVE, AT_MOST, as_exact, first_window_meeting, mean_meets
from sarsalab.experiments import chapter4
from sarsalab.validation import ConfigError, check_int

GYM_IDS = {"robot": "sarsalab/Robot-v0", "racetrack": "sarsalab/RaceTrack-v0"}
SUCCESS = chapter4.SUCCESS  # the robot's criterion: window mean payoff > 0.98
MARGIN = 0.10  # the race track's criterion: greedy mean length <= (1 + MARGIN) x floor
N_ROOMS = 1000  # table 4.6's
EVAL_MAX_STEPS = 200

EXTRA_MISSING = (
    "experiment modern needs the optional extra: pip install 'sarsalab[modern]' (Stable-Baselines3)"
)


class ExtraMissing(ConfigError):
    """The optional extra ``sarsalab[modern]`` is not installed."""


def check_extra() -> None:
    """Refuse (:class:`ExtraMissing`, one line) unless Stable-Baselines3 and torch import."""
    try:
        import stable_baselines3  # noqa: F401
        import torch  # noqa: F401
    except ImportError:
        raise ExtraMissing(EXTRA_MISSING) from None


def window(trials: int) -> int:
    """The robot criterion's window: 5,000 trials at the thesis's 30,000, in proportion."""
    return chapter4.scaled(chapter4.THESIS_WINDOW, trials)


# --------------------------------------------------------------------------------------------
# the criteria (pure functions of the sequences, tested on hand-made ones)


def first_success(payoffs, window: int, success: float = SUCCESS) -> int | None:
    """The number of trials done when the mean of the last ``window`` payoffs first exceeds
    ``success`` (so at least ``window``), or None if it never does; compared exactly
    (:mod:`sarsalab.criteria`)."""
    return first_window_meeting(payoffs, window, ABOVE, success)


def within_floor(lengths, floor: float, margin: float = MARGIN) -> bool:
    """The race track's criterion: the greedy trials' mean length (``lengths``, one per
    trial) within ``margin`` of the optimal ``floor`` (a mean below the floor, by chance,
    counts too).  The mean is compared exactly with ``(1 + margin) x floor``: the margin as
    written (0.10 is 1/10), the floor as the float it is."""
    return mean_meets(lengths, AT_MOST, (1 + as_exact(margin)) * Fraction(float(floor)))


def first_within(within) -> int | None:
    """The index of the first greedy check that met the criterion (``within``: one flag per
    check, from :func:`within_floor`), or None."""
    for i, ok in enumerate(within):
        if ok:
            return i
    return None


# --------------------------------------------------------------------------------------------
# greedy evaluation of any policy on table 4.6's rooms


def greedy_rooms(world, act, *, n_rooms: int = N_ROOMS, seed: int = 0,
                 max_steps: int = EVAL_MAX_STEPS) -> dict:  # fmt: skip
    """A controller (no learning) on the ``n_rooms`` new rooms that
    :func:`sarsalab.learners.connectionist.evaluate_robot` with ``seed`` uses (the EVAL
    streams of ``seed``: table 4.6's rooms for a training seed), one trial each, all rooms
    stepped together so that ``act`` sees a batch: ``act(inputs)`` maps an ``(n, 26)``
    array of the robots' inputs to their ``n`` actions.  Returns what ``evaluate_robot``
    returns (:func:`sarsalab.learners.robot_core.evaluation_summary`)."""
    from sarsalab.envs.robot import RUNNING, TIMEOUT, new_body
    from sarsalab.envs.robot.kernels import final_payoff, generate_room, move, observe
    from sarsalab.learners.robot_core import evaluation_streams, evaluation_summary

    n_rooms = check_int("n_rooms", n_rooms, 1)
    max_steps = check_int("max_steps", max_steps, 1)
    streams = evaluation_streams(seed)
    worlds = [world.arrays() for _ in range(n_rooms)]
    bodies = [new_body() for _ in range(n_rooms)]
    for w, b in zip(worlds, bodies, strict=True):
        generate_room(w, streams.rooms, b)  # in order, from one stream, as evaluate_robot
    payoff = np.zeros(n_rooms)
    steps = np.zeros(n_rooms, dtype=np.int32)
    outcome = np.zeros(n_rooms, dtype=np.uint8)
    inputs = np.zeros((n_rooms, 26))
    active = list(range(n_rooms))
    for t in range(max_steps):
        for k in active:
            observe(worlds[k], bodies[k], inputs[k])
        actions = np.asarray(act(inputs[active])).reshape(-1)
        still = []
        for k, a in zip(active, actions, strict=True):
            out = move(worlds[k], bodies[k], int(a), streams.events)
            if out == RUNNING and t + 1 < max_steps:
                still.append(k)
                continue
            out = TIMEOUT if out == RUNNING else out
            payoff[k] = final_payoff(worlds[k], bodies[k], out)
            steps[k] = t + 1
            outcome[k] = out
        active = still
        if not active:
            break
    return evaluation_summary(payoff, steps, outcome, catcher=False)


def _robot_final(d: dict) -> dict:
    return {
        "final_payoff": float(d["payoff"]),
        "final_goal": int(d["goal"]),
        "final_crash": int(d["crash"]),
        "final_timeout": int(d["timeout"]),
        "final_mean_steps": float(d["mean_steps"]),
    }


# --------------------------------------------------------------------------------------------
# one run


def run_one(config: dict) -> dict:
    """Carry out one run (:func:`sarsalab.experiments.sb3.run_config`):
    ``{"status": "ok", "result": {...}}`` (:mod:`sarsalab.experiments.sb3`'s docstring says
    what the result holds; :mod:`sarsalab.report.sb3` reads it)."""
    if config.get("kind") != "modern":
        raise ConfigError(f"not a modern run: kind {config.get('kind')!r}")
    if config["learner"] == "modified-q":
        result = (_robot_mq if config["env"] == "robot" else _race_mq)(config)
    else:
        check_extra()
        result = (_robot_sb3 if config["env"] == "robot" else _race_sb3)(config)
    return {"status": "ok", "result": result}


def _summary_scalars(steps_done: int, wall: float) -> dict:
    return {
        "steps_done": int(steps_done),
        "train_wall": float(wall),
        "steps_per_second": float(steps_done / wall) if wall > 0 else None,
    }


# the robot ------------------------------------------------------------------------------


def _robot_world(config: dict):
    from sarsalab.envs.robot import RobotWorld

    return RobotWorld.from_dict(config["world"])


def _robot_criterion(payoff, length, wall, config) -> dict:
    """The criterion's trial, steps and wall time from the per-trial logs (only trials
    that ended within the budget count)."""
    cum = np.cumsum(np.asarray(length, dtype=np.int64))
    inside = int(np.searchsorted(cum, config["budget"], side="right"))
    k = first_success(payoff[:inside], config["window"], config["success"])
    return {
        "reached": k is not None,
        "trials_to_success": k,
        "steps_to_success": None if k is None else int(cum[k - 1]),
        "wall_to_success": None if k is None else float(wall[k - 1]),
    }


def _robot_mq(config: dict) -> dict:
    from sarsalab.learners.connectionist import MLPParams, evaluate_robot, train_robot

    world = _robot_world(config)
    params = MLPParams(**config["params"])
    seed = config["seed"]
    train_robot(world, params, n_trials=1, seed=seed)  # load the compiled kernels first
    stamps = [(0, time.perf_counter())]

    def progress(n: int) -> None:
        stamps.append((stamps[-1][0] + n, time.perf_counter()))

    t0 = stamps[0][1]
    res = train_robot(world, params, n_trials=config["n_trials"], seed=seed, progress=progress)
    cum = np.cumsum(np.asarray(res.steps, dtype=np.int64))
    n = int(np.searchsorted(cum, config["budget"], side="right"))  # trials within the budget
    weights = res.weights
    if n < len(res.steps):  # cut at the budget: the weights after the last whole trial
        weights = train_robot(world, params, n_trials=max(n, 1), seed=seed).weights
    # the wall time at each trial's end, interpolated by steps between the chunks' stamps
    at = np.array([cum[k - 1] if k else 0 for k, _ in stamps], dtype=np.float64)
    wall = np.interp(cum[:n], at, [s - t0 for _, s in stamps])
    payoff = np.asarray(res.payoff[:n], dtype=np.float64)
    crit = _robot_criterion(payoff, res.steps[:n], wall, config)
    if crit["reached"]:  # measured: a run of the same configuration stopped there
        t1 = time.perf_counter()
        again = train_robot(world, params, n_trials=crit["trials_to_success"], seed=seed)
        crit["wall_to_success"] = time.perf_counter() - t1
        if not np.array_equal(again.payoff, res.payoff[: crit["trials_to_success"]]):
            raise RuntimeError("train_robot's first trials differ between two runs")
    d = evaluate_robot(world, weights, params, n_rooms=config["n_rooms"],
                       max_steps=config["eval_max_steps"], temperature=0.0, seed=seed)  # fmt: skip
    total_wall = float(wall[-1]) if n else 0.0
    return {
        "payoff": payoff.astype(np.float32),
        "length": np.asarray(res.steps[:n], dtype=np.int32),
        "wall": wall.astype(np.float32),
        "trials_done": n,
        **crit,
        **_summary_scalars(int(cum[n - 1]) if n else 0, total_wall),
        **_robot_final(d),
    }


def _torch_one_thread():
    import torch

    torch.set_num_threads(1)
    return torch


def _sb3_model(config: dict, env):
    import stable_baselines3 as sb3
    from stable_baselines3.common.logger import Logger

    cls = {"dqn": sb3.DQN, "ppo": sb3.PPO}[config["learner"]]
    model = cls("MlpPolicy", env, seed=int(config["seed"]) % 2**32, device="cpu", verbose=0,
                **config["hyper"])  # fmt: skip
    # a logger that writes nowhere: SB3's own default makes an empty SB3-<date> directory
    # in the temporary directory at every learn(); logging draws no random number
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def _versions() -> dict:
    import stable_baselines3
    import torch

    return {"sb3_version": stable_baselines3.__version__, "torch_version": torch.__version__}


def _callback(on_episode, on_step=None):
    """An SB3 callback: ``on_episode(callback, last reward, length)`` at every episode's end
    (the last step's reward, which on the robot is the trial's final payoff, exactly: the
    Monitor wrapper's return is rounded to 6 digits; the length from ``info["episode"]``)
    and ``on_step(callback)`` after every step; ``elapsed()`` is the wall time since
    ``learn`` started, less ``paused``."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Watch(BaseCallback):
        def _on_training_start(self) -> None:
            self.t0 = time.perf_counter()
            self.paused = 0.0

        def elapsed(self) -> float:
            return time.perf_counter() - self.t0 - self.paused

        def _on_step(self) -> bool:
            loc = self.locals
            for info, done, r in zip(loc["infos"], loc["dones"], loc["rewards"], strict=True):
                if done and "episode" in info:
                    on_episode(self, float(r), int(info["episode"]["l"]))
            if on_step is not None:
                on_step(self)
            return True

    return Watch()


def _robot_sb3(config: dict) -> dict:
    import gymnasium

    _torch_one_thread()
    import sarsalab.envs  # noqa: F401  (registers the environments)

    world = _robot_world(config)
    env = gymnasium.make(GYM_IDS["robot"], world=world)
    env.unwrapped.use_streams(config["seed"])  # the training rooms of Modified Q's seed
    model = _sb3_model(config, env)
    payoff, length, wall = [], [], []

    def on_episode(cb, last: float, steps: int) -> None:
        payoff.append(last)
        length.append(steps)
        wall.append(cb.elapsed())

    cb = _callback(on_episode)
    model.learn(total_timesteps=int(config["budget"]), callback=cb)
    total_wall = cb.elapsed()
    steps_done = int(model.num_timesteps)
    env.close()
    payoff = np.asarray(payoff, dtype=np.float64)
    wall_a = np.asarray(wall, dtype=np.float64)
    crit = _robot_criterion(payoff, length, wall_a, config)

    def act(inputs: np.ndarray) -> np.ndarray:
        actions, _ = model.predict(inputs, deterministic=True)
        return actions

    d = greedy_rooms(world, act, n_rooms=config["n_rooms"], seed=config["seed"],
                     max_steps=config["eval_max_steps"])  # fmt: skip
    return {
        "payoff": payoff.astype(np.float32),
        "length": np.asarray(length, dtype=np.int32),
        "wall": wall_a.astype(np.float32),
        "trials_done": len(payoff),
        **crit,
        **_summary_scalars(steps_done, total_wall),
        **_robot_final(d),
        **_versions(),
    }


# the race track -----------------------------------------------------------------------


def _greedy_check(track, q: np.ndarray, config: dict, n_trials: int):
    from sarsalab.learners.tabular import evaluate_greedy

    return evaluate_greedy(track, q, n_trials=n_trials, seed=config["seed"],
                           max_steps=config["greedy_max_steps"])  # fmt: skip


def _race_result(config, floor, checks, final, trials_done, steps_done, wall) -> dict:
    steps_c = np.array([c[0] for c in checks], dtype=np.int64)
    wall_c = np.array([c[1] for c in checks], dtype=np.float64)
    mean_c = np.array([c[2] for c in checks], dtype=np.float64)
    i = first_within([c[4] for c in checks])
    return {
        "floor": float(floor),
        "check_steps": steps_c,
        "check_wall": wall_c.astype(np.float32),
        "check_mean": mean_c.astype(np.float32),
        "check_capped": np.array([c[3] for c in checks], dtype=np.int32),
        "reached": i is not None,
        "steps_to_success": None if i is None else int(steps_c[i]),
        "wall_to_success": None if i is None else float(wall_c[i]),
        "trials_done": int(trials_done),
        **_summary_scalars(steps_done, wall),
        "final_mean_steps": float(final.mean_steps),
        "final_capped": int(final.capped),
        "final_ratio": float(final.mean_steps / floor),
    }


def _race_mq(config: dict) -> dict:
    from sarsalab.learners.tabular import train
    from sarsalab.solvers import optimal_expected_steps

    track, seed, params = config["track"], config["seed"], dict(config["params"])
    params.pop("rule")
    floor = optimal_expected_steps(track)
    bud = config["budget"]

    def run(n: int):
        return train(track, "modified", n_trials=n, seed=seed, **params)

    run(1)  # load the compiled kernel first
    # the trials that fit in the budget: runs of doubling length (each a prefix of the next)
    n = 16
    while True:
        res = run(min(n, config["n_trials"]))
        cum = np.cumsum(res.steps)
        if cum[-1] >= bud or len(cum) >= config["n_trials"]:
            break
        n *= 2
    k_b = int(np.searchsorted(cum, bud, side="right"))  # whole trials within the budget
    checks = []
    k_prev = 0
    for j in range(1, bud // config["check_every"] + 1):
        k = int(np.searchsorted(cum, j * config["check_every"], side="left")) + 1
        if k > k_b or k == k_prev:
            continue
        k_prev = k
        t0 = time.perf_counter()
        r = run(k)
        wall = time.perf_counter() - t0
        if not np.array_equal(r.steps, res.steps[:k]):
            raise RuntimeError("train's first trials differ between two runs")
        g = _greedy_check(track, r.q, config, config["check_trials"])
        ok = within_floor(g.steps, floor, config["margin"])
        checks.append((int(cum[k - 1]), wall, g.mean_steps, g.capped, ok))
        if ok:
            break  # the first check that holds is the criterion's
    t0 = time.perf_counter()
    q = run(k_b).q if k_b else np.zeros((res.q.shape[0], 9))
    wall = time.perf_counter() - t0 if k_b else 0.0
    final = _greedy_check(track, q, config, config["final_trials"])
    out = _race_result(config, floor, checks, final, k_b, int(cum[k_b - 1]) if k_b else 0, wall)
    out["length"] = np.asarray(res.steps[:k_b], dtype=np.int64)
    return out


def _race_sb3(config: dict) -> dict:
    import gymnasium

    torch = _torch_one_thread()
    import sarsalab.envs  # noqa: F401  (registers the environments)
    from sarsalab.envs.racetrack import load_track
    from sarsalab.solvers import optimal_expected_steps

    track = load_track(config["track"])
    floor = optimal_expected_steps(track)
    states = track.decode_all().astype(np.int64)
    env = gymnasium.make(GYM_IDS["racetrack"], track=config["track"])
    model = _sb3_model(config, env)
    checks, lengths = [], []
    every, bud = config["check_every"], config["budget"]
    state = {"next": every, "done": False}

    def table() -> np.ndarray:
        with torch.no_grad():
            actions, _ = model.predict(states, deterministic=True)
        q = np.zeros((len(states), 9))
        q[np.arange(len(states)), np.asarray(actions).reshape(-1)] = 1.0
        return q

    def on_episode(cb, last: float, steps: int) -> None:
        lengths.append(steps)

    def on_step(cb) -> None:
        n = cb.num_timesteps
        if state["done"] or n < state["next"] or n > bud:
            return
        state["next"] += every
        t0 = time.perf_counter()
        g = _greedy_check(track, table(), config, config["check_trials"])
        state["done"] = within_floor(g.steps, floor, config["margin"])
        checks.append((int(n), cb.elapsed(), g.mean_steps, g.capped, state["done"]))
        cb.paused += time.perf_counter() - t0

    cb = _callback(on_episode, on_step)
    model.learn(total_timesteps=int(bud), callback=cb)
    total_wall = cb.elapsed()
    env.close()
    final = _greedy_check(track, table(), config, config["final_trials"])
    out = _race_result(config, floor, checks, final, len(lengths), int(model.num_timesteps),
                       total_wall)  # fmt: skip
    out["length"] = np.asarray(lengths, dtype=np.int64)
    out.update(_versions())
    return out
