"""Experiment ``modern`` (issue 14 section 5): Stable-Baselines3's DQN and PPO on the
thesis's two tasks beside the thesis's on-line Modified Q, and ``modern-search``, the tiny
search that chose the one tuned setting of each.

It needs the optional extra ``sarsalab[modern]`` (Stable-Baselines3 and torch), imported
only inside :func:`run_config`; :func:`check_extra` is what ``sarsalab run`` calls first,
so that without the extra the experiment is refused in one line before any work.  The
report reads only the store and does not need the extra.

The tasks, through their Gymnasium faces
----------------------------------------
``robot``
    ``gymnasium.make("sarsalab/Robot-v0", world=...)`` with the world of table 4.6's
    training runs (chapter 4's training room, its default crash test and angle coding,
    200-step trials).  Its rooms are pinned (``RobotEnv.use_streams``) to the ROOMS stream
    of the run's seed, so every learner of a seed trains on the same sequence of rooms as
    the thesis's learner.  A *trial* is an episode; its *payoff* is the final payoff the
    episode's last step pays (goal 1, crash ``0.5 exp(-2 d/size)``, time-out that + 0.3;
    every other step pays 0), read from the episode's return.
``racetrack``
    ``gymnasium.make("sarsalab/RaceTrack-v0", track="small")`` (chapter 2's small track,
    -1 a step, the 0.1 slip, no time limit).

The learners (:data:`LEARNERS`)
-------------------------------
``modified-q``
    The thesis's.  Robot: on-line Modified Q with six 26-3-1 networks, eta 2.0, lambda
    0.25, the configuration of table 4.6's run (:func:`sarsalab.experiments.chapter4.
    run_config_for` of ``BEST_NORMAL``: T from 0.05 to 0.01 over the first 2/3 of the run,
    scaled with ``trials`` as chapter 4 scales it).  Race track: tabular Modified Q with
    lambda 0.75 (fig. 2.3) and the thesis's schedule (:class:`sarsalab.learners.tabular.
    TableParams`' defaults).  Like the others it trains until the step budget: its trial
    count is left open (``n_trials`` = budget / 10 is only an upper bound, cut at the
    budget), and its temperature stays at its last value once the schedule has run, as
    in the thesis after trial 20,000.
``dqn``, ``ppo``
    Stable-Baselines3's, ``"MlpPolicy"`` on the CPU, seeded with the run's seed (mod
    2**32), either with SB3's default settings (``default``: no keyword but the seed) or
    with the tuned setting of :data:`CHOSEN` (``tuned``), one of :data:`CANDIDATES` picked
    by ``modern-search`` on seeds that are never evaluation seeds.  SB3's schedules that
    are fractions of the run (DQN's exploration) are fractions of the step budget.

Protocol of one run (:func:`run_config`)
----------------------------------------
* Every learner trains for the step *budget* (:func:`budget`: 50 environment steps per
  trial of ``trials`` on the robot, 25 on the race track; paper: 1.5 million and 750,000
  steps).  Environment steps are counted over all trials.  PPO collects whole rollouts and
  may train up to ``n_steps - 1`` steps past the budget; the criterion counts only within
  the budget.
* *Robot criterion* (:func:`first_success`): the first trial at which the mean final
  payoff of the last ``window`` training trials exceeds ``SUCCESS`` = 0.98 (the thesis's
  'averaging greater than 0.98 over the last 5,000 training trials', chapter 4's
  ``successful``; ``window`` is 5,000 at the thesis's 30,000 trials and scales with
  ``trials``), on the training trials themselves (with the learner's own exploration).
  Recorded: the trials, the environment steps and the wall time at the end of that trial.
* *Race-track criterion* (:func:`within_floor`): every ``budget / 50`` environment steps
  (Modified Q: at the end of the trial that crosses the mark) the current greedy policy
  runs ``CHECK_TRIALS`` = 100 greedy trials (evaluation streams of the seed, the same
  trials for every learner; a trial is cut at 200 steps); the criterion holds when their
  mean length is within 10 % of the optimal floor (value iteration's expected optimal
  trial length from the start line, 13.32 steps on the small track).  SB3's greedy policy
  is tabulated over all 9,312 states (one batched forward pass) and run by the same
  compiled greedy evaluation as the tables of Modified Q (:func:`sarsalab.learners.
  tabular.evaluate_greedy`).
* *Final greedy result*, after the budget: robot, the greedy controller on the same 1,000
  new rooms as table 4.6 (the EVAL streams of the seed, 200-step trials, T = 0:
  :func:`sarsalab.learners.connectionist.evaluate_robot` for Modified Q,
  :func:`greedy_rooms`, which draws exactly those rooms, for SB3); race track, 1,000
  greedy trials.
* *Wall time*, on one core (torch limited to one thread): SB3 from the start of
  ``learn`` (the model built), Modified Q from the start of its compiled run (kernels
  loaded first); the race-track checks are not counted.  Modified Q's wall time to the
  criterion is that of a second, timed run of the same configuration stopped there (a run
  is a pure function of its configuration and seed, so its first k trials are the same),
  and so is each point of its race-track curve; its robot curve against wall time is
  interpolated by steps between the 2,000-trial chunks of its run.
* The stored result holds these timings (unlike the thesis's experiments, whose results
  are pure functions of their configuration): the run's wall time is what is measured.

Seeds.  Evaluation seeds ``run_seed(base_seed, i)``, i < ``runs``: chapter 4's, so seed i's
1,000 rooms are those of table 4.6's robot i (``sarsalab report table4.6 --runs 5``).
Search seeds ``run_seed(SEARCH_SEED + base_seed, i)``, i < :data:`SEARCH_SEEDS`.

Scales.  ``paper``: 5 seeds, ``trials`` 30,000 (the thesis's run; window 5,000; budgets
1.5 M and 750 k steps).  ``quick``: 5 seeds, ``trials`` 2,000 (window 333; budgets 100,000
and 50,000 steps), about an hour on one core.  ``--trials N`` sets the same scale.
"""

from __future__ import annotations

import math
import time
from fractions import Fraction

import numpy as np

from sarsalab import criteria
from sarsalab.criteria import ABOVE, AT_MOST, as_exact, first_window_meeting, mean_meets
from sarsalab.experiments import chapter4, scales
from sarsalab.experiments.chapter2 import run_seed
from sarsalab.validation import ConfigError, check_choice, check_int

__all__ = [
    "ALGOS",
    "CANDIDATES",
    "CHECKS",
    "CHECK_TRIALS",
    "CHOSEN",
    "CONFIG_VERSION",
    "ENVS",
    "EXPERIMENTS",
    "EXTRA_MISSING",
    "ExtraMissing",
    "FINAL_TRIALS",
    "LEARNERS",
    "MARGIN",
    "SCALES",
    "SEARCH_SEED",
    "SEARCH_SEEDS",
    "SUCCESS",
    "Experiment",
    "budget",
    "cell_configs",
    "check_extra",
    "cost",
    "experiment_configs",
    "first_success",
    "first_within",
    "get_experiment",
    "greedy_rooms",
    "pick",
    "resolve_scale",
    "run_config",
    "run_configuration",
    "scale_text",
    "search_rank",
    "window",
    "within_floor",
]

CONFIG_VERSION = 1  # bump when a change to the code changes what a stored run means

ENVS = ("robot", "racetrack")
GYM_IDS = {"robot": "sarsalab/Robot-v0", "racetrack": "sarsalab/RaceTrack-v0"}
TRACK = "small"
#: learner id -> what the tables call it
LEARNERS = {
    "modified-q": "Modified Q (the thesis's; robot: on-line, six 26-3-1 MLPs; race track: "
    "tabular, lambda 0.75)",
    "dqn": "Stable-Baselines3 DQN, MlpPolicy",
    "ppo": "Stable-Baselines3 PPO, MlpPolicy",
}
ALGOS = ("dqn", "ppo")
#: environment steps of budget per trial of ``trials`` (paper: 30,000 trials)
STEPS_PER_TRIAL = {"robot": 50, "racetrack": 25}
SUCCESS = chapter4.SUCCESS  # the robot's criterion: window mean payoff > 0.98
MARGIN = 0.10  # the race track's criterion: greedy mean length <= (1 + MARGIN) x floor
CHECKS = 50  # race-track greedy checks per run: every budget / CHECKS steps
CHECK_TRIALS = 100
GREEDY_MAX_STEPS = 200  # a greedy race-track trial is cut here (15 x the floor)
FINAL_TRIALS = 1000
N_ROOMS = 1000  # table 4.6's
EVAL_MAX_STEPS = 200
RACE_LAMBDA = 0.75
SEARCH_SEED = 1000
SEARCH_SEEDS = 1
SCALES = {"paper": {"runs": 5, "trials": 30_000}, "quick": {"runs": 5, "trials": 2_000}}

#: the tuned candidates of the search, SB3 keyword arguments (plain JSON), per algorithm
CANDIDATES: dict[str, dict[str, dict]] = {
    "dqn": {
        # faster learning and target updates, a shorter exploration phase ending at 1 %:
        # the payoff comes once a trial, and the 0.98 criterion is judged on the training
        # trials, where SB3's final 5 % of random actions costs crashes
        "a": {
            "learning_rate": 1e-3,
            "buffer_size": 100_000,
            "learning_starts": 1_000,
            "batch_size": 64,
            "target_update_interval": 1_000,
            "exploration_fraction": 0.2,
            "exploration_final_eps": 0.01,
        },
        # the same with a small network (one hidden layer of 32, nearer the thesis's
        # 3 hidden units per action), a smaller step and faster target updates
        "b": {
            "learning_rate": 5e-4,
            "buffer_size": 100_000,
            "learning_starts": 1_000,
            "batch_size": 64,
            "target_update_interval": 500,
            "exploration_fraction": 0.2,
            "exploration_final_eps": 0.01,
            "policy_kwargs": {"net_arch": [32]},
        },
    },
    "ppo": {
        # more, smaller updates within a short budget (SB3's 2,048-step rollouts give
        # only 49 updates in 100,000 steps) and a larger step
        "a": {"n_steps": 512, "batch_size": 64, "learning_rate": 1e-3},
        # shorter rollouts still, fewer epochs, a small network
        "b": {
            "n_steps": 256,
            "batch_size": 64,
            "n_epochs": 4,
            "learning_rate": 1e-3,
            "policy_kwargs": {"net_arch": [32]},
        },
    },
}
#: the tuned setting ``modern`` runs per (algorithm, env): the picks of ``sarsalab report
#: modern-search`` at the quick scale, base seed 0 (docs/modern.md).  On the race track no
#: candidate finished one training trial within the search's 50,000 steps, so every
#: candidate tied and the rule took the first, ``a``.
CHOSEN: dict[tuple[str, str], str | None] = {
    ("dqn", "robot"): "b",
    ("dqn", "racetrack"): "a",
    ("ppo", "robot"): "a",
    ("ppo", "racetrack"): "a",
}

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


class Experiment:
    """``modern`` (``kind`` "evaluation") or ``modern-search`` ("search")."""

    def __init__(self, eid: str, title: str, kind: str) -> None:
        self.id, self.title, self.kind = eid, title, kind

    def __repr__(self) -> str:
        return f"Experiment({self.id!r})"


EXPERIMENTS = {
    e.id: e
    for e in (
        Experiment(
            "modern-search",
            "today's agents: the tiny search for DQN's and PPO's tuned settings (2 "
            "candidates each, per task, on a search seed)",
            "search",
        ),
        Experiment(
            "modern",
            "today's agents on the thesis's tasks: Stable-Baselines3 DQN and PPO (default "
            "and tuned) beside on-line Modified Q, steps and wall time to the thesis's "
            "criterion, greedy on table 4.6's 1,000 rooms",
            "evaluation",
        ),
    )
}


def get_experiment(eid: str) -> Experiment:
    """The experiment ``eid``, or a ConfigError listing the valid ids."""
    return EXPERIMENTS[check_choice("experiment", eid, EXPERIMENTS)]


def resolve_scale(
    scale: str = "paper", runs: int | None = None, trials: int | None = None
) -> tuple[int, int]:
    """``(runs, trials)``: evaluation seeds, and the length of the thesis's 30,000-trial
    run, which sets the budgets and the robot's window."""
    return scales.resolve(SCALES, scale, runs=runs, length="trials", value=trials, low=100,
                          high=10**7)  # fmt: skip


def budget(env: str, trials: int) -> int:
    """The step budget of a run on ``env`` at ``trials``."""
    return STEPS_PER_TRIAL[check_choice("environment", env, ENVS)] * int(trials)


def window(trials: int) -> int:
    """The robot criterion's window: 5,000 trials at the thesis's 30,000, in proportion."""
    return chapter4.scaled(chapter4.THESIS_WINDOW, trials)


def scale_text(scale: dict) -> str:
    """A scale dict in words (``sarsalab run``'s summary line)."""
    t = scale["trials"]
    return (
        f"{scale['runs']} seeds (search: {min(scale['runs'], SEARCH_SEEDS)}), budgets "
        f"{budget('robot', t):,} robot / {budget('racetrack', t):,} race-track steps, "
        f"robot window {window(t):,} trials"
    )


# --------------------------------------------------------------------------------------------
# configurations


def _sb3_settings(algo: str, env: str, setting: str) -> dict:
    if setting == "default":
        return {}
    if setting == "tuned":
        name = CHOSEN[(algo, env)]
        if name is None:
            raise ConfigError(
                f"no tuned setting chosen yet for {algo} on {env}: run and report "
                "modern-search, then record its picks in CHOSEN"
            )
        return dict(CANDIDATES[algo][name])
    check_choice("setting", setting, CANDIDATES[algo], "candidates")
    return dict(CANDIDATES[algo][setting])


def _mq_trials(env: str, trials: int) -> int:
    """Modified Q's most trials: more than fit in the budget (a trial averaging 10 steps or
    more), so that the budget, not the count, ends its run."""
    return budget(env, trials) // 10


def run_configuration(env: str, learner: str, setting: str, *, trials: int, seed: int) -> dict:
    """The full configuration of one run (plain JSON), validated.  ``setting``:
    ``thesis`` for Modified Q; ``default``, ``tuned`` or a candidate's name for SB3."""
    check_choice("environment", env, ENVS)
    check_choice("learner", learner, LEARNERS)
    check_int("trials", trials, 100)
    check_int("seed", seed, 0)
    if learner == "modified-q":
        if setting != "thesis":
            raise ConfigError(f"modified-q runs the thesis's setting only, not {setting!r}")
    elif setting not in ("default", "tuned", *CANDIDATES[learner]):
        valid = ", ".join(("default", "tuned", *CANDIDATES[learner]))
        raise ConfigError(f"unknown setting {setting!r} for {learner}; valid settings: {valid}")
    config = {
        "kind": "modern",
        "version": CONFIG_VERSION,
        "env": env,
        "learner": learner,
        "setting": setting,
        "budget": budget(env, trials),
        "seed": int(seed),
    }
    if env == "robot":
        base = chapter4.run_config_for(chapter4.BEST_NORMAL, trials=trials, seed=seed)
        config.update({
            "world": base["world"],
            "window": window(trials),
            "success": SUCCESS,
            "n_rooms": N_ROOMS,
            "eval_max_steps": EVAL_MAX_STEPS,
        })  # fmt: skip
        if learner == "modified-q":
            config.update(params=base["params"], n_trials=_mq_trials(env, trials))
    else:
        config.update({
            "track": TRACK,
            "margin": MARGIN,
            "check_every": max(1, budget(env, trials) // CHECKS),
            "check_trials": CHECK_TRIALS,
            "greedy_max_steps": GREEDY_MAX_STEPS,
            "final_trials": FINAL_TRIALS,
        })  # fmt: skip
        if learner == "modified-q":
            from sarsalab.learners.tabular import TableParams

            config.update(params=TableParams(rule="modified", lam=RACE_LAMBDA).to_dict(),
                          n_trials=_mq_trials(env, trials))  # fmt: skip
    if learner in ALGOS:
        name = CHOSEN.get((learner, env)) if setting == "tuned" else setting
        config["hyper"] = _sb3_settings(learner, env, setting)
        config["candidate"] = name
    return config


def _settings(exp: Experiment, learner: str, env: str) -> list[str]:
    if exp.kind == "search":
        return list(CANDIDATES[learner]) if learner in ALGOS else []
    return ["thesis"] if learner == "modified-q" else ["default", "tuned"]


def cell_configs(exp: Experiment, *, runs: int, trials: int, base_seed: int = 0) -> dict:
    """``(env, learner) -> {setting: [configs over the seeds]}``."""
    search = exp.kind == "search"
    n = min(runs, SEARCH_SEEDS) if search else runs
    seeds = [run_seed((SEARCH_SEED if search else 0) + base_seed, i) for i in range(n)]
    out: dict = {}
    for env in ENVS:
        for learner in LEARNERS:
            settings = _settings(exp, learner, env)
            if settings:
                out[(env, learner)] = {
                    s: [run_configuration(env, learner, s, trials=trials, seed=sd)
                        for sd in seeds]
                    for s in settings
                }  # fmt: skip
    return out


def experiment_configs(
    exp: Experiment, *, runs: int, trials: int, base_seed: int = 0
) -> dict[str, list[dict]]:
    """Point label (``"env / learner / setting"``) -> the configurations of its runs."""
    cells = cell_configs(exp, runs=runs, trials=trials, base_seed=base_seed)
    return {
        f"{env} / {learner} / {s}": cfgs
        for (env, learner), per in cells.items()
        for s, cfgs in per.items()
    }


def cost(config: dict) -> float:
    """A rough relative cost of a run (the longest start first): SB3 steps cost about a
    thousand times the thesis's compiled steps."""
    per_step = 1.0 if config["learner"] in ALGOS else 1e-3
    return config["budget"] * per_step * (1.5 if config["env"] == "robot" else 1.0)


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


def run_config(config: dict) -> dict:
    """Carry out one run: ``{"status": "ok", "result": {...}}`` (see the module docstring;
    :mod:`sarsalab.report.sb3` reads it)."""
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


# --------------------------------------------------------------------------------------------
# the search's pick


def search_rank(env: str, results: list[dict]) -> tuple[float, float]:
    """The sort key of a candidate over its search seeds (smaller is better): the median
    steps to the criterion (not reached: infinite), then on the robot minus the mean
    payoff of the last ``window`` training trials, on the race track the mean final greedy
    length.  ``results``: each a run's result with its configuration's ``window`` added
    (the robot's)."""
    steps = sorted(math.inf if r["steps_to_success"] is None else r["steps_to_success"]
                   for r in results)  # fmt: skip
    med = float(np.median(steps)) if steps else math.inf
    if env == "robot":
        tails = [criteria.mean(r["payoff"][-r["window"]:]) if len(r["payoff"]) else 0.0
                 for r in results]  # fmt: skip
        return med, -criteria.mean(tails) if tails else math.inf
    return med, criteria.mean([r["final_mean_steps"] for r in results])


def pick(env: str, results: dict[str, list[dict]]) -> str:
    """The best candidate of ``{name: [results over the search seeds]}`` by
    :func:`search_rank` (on an exact tie, the first)."""
    return min(results, key=lambda name: search_rank(env, results[name]))
