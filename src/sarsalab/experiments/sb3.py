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

import numpy as np

from sarsalab import criteria
from sarsalab.experiments import chapter4, scales
from sarsalab.experiments.chapter2 import run_seed
from sarsalab.experiments.sb3_run import (
    EVAL_MAX_STEPS,
    EXTRA_MISSING,
    MARGIN,
    N_ROOMS,
    SUCCESS,
    ExtraMissing,
    check_extra,
    first_success,
    first_within,
    greedy_rooms,
    run_one,
    window,
    within_floor,
)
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
CHECKS = 50  # race-track greedy checks per run: every budget / CHECKS steps
CHECK_TRIALS = 100
GREEDY_MAX_STEPS = 200  # a greedy race-track trial is cut here (15 x the floor)
FINAL_TRIALS = 1000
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


def run_config(config: dict) -> dict:
    """Carry out one run: ``{"status": "ok", "result": {...}}`` (the module docstring says
    what the result holds; :mod:`sarsalab.experiments.sb3_run` carries it out)."""
    return run_one(config)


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
