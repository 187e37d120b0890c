"""Experiment ``gym-classic`` (issue 13 section 4): the classic-control table nobody
publishes, and ``gym-classic-search``, the small search that chose its settings.

Three of Gymnasium's classic-control tasks, through Gymnasium's own environments
(``gymnasium.make(ENV_ID)``, with their time limits: CartPole-v1 500 steps, MountainCar-v0
200, Acrobot-v1 500), each learned by three of the thesis's learners (:data:`LEARNERS`):

``modified-tiles``
    Modified Q-Learning (the thesis's name for SARSA(lambda), rule ``"modified"``) over tile
    coding with replacing traces.
``watkins-tiles``
    Watkins's Q(lambda) over the same tile coding: in the thesis this is *Standard
    Q-learning* (rule ``"standard"``, eqs. 2.22 and 2.24: the max target, the traces cut
    after an exploratory action).  The thesis's "Q(lambda)" (rule ``"q-lambda"``) is Peng and
    Williams's, not Watkins's, and is not run here.
``modified-mlp``
    Modified Q over chapter 3's MLP (:class:`sarsalab.agents.MLPAgent`: ``HIDDEN`` sigmoid
    hidden units, one separate network per action, sigmoid outputs, one accumulating trace
    per weight) fed the observation scaled to [0, 1] over :data:`BOUNDS`.

Every learner is epsilon-greedy with ``EPSILON`` = 0.01 (with epsilon = 0 Watkins's rule
never cuts a trace and is the same learner as Modified Q), ties broken at random by the
agent's stream.  Tile coding: ``N_TILINGS`` = 8 tilings with the usual asymmetric offsets
over :data:`BOUNDS` (:data:`TILES` tiles a dimension), weights starting at 0, step size
``alpha / 8`` per weight (``alpha`` below is alpha x tilings, as Sutton & Barto's);
CartPole-v1: gamma 0.99; MountainCar-v0 and Acrobot-v1: gamma 1 (-1 a step, so the zero
weights are optimistic).  A time-limit truncation bootstraps (it is not a terminal state).

Bounds.  CartPole's velocities are unbounded in its observation space; the bounds are
position +-2.4 and pole angle +-0.2095 rad (where an episode terminates), cart velocity +-3
and angular velocity +-3.5 (tiles clip values outside to the edge; the MLP's scaled inputs
are not clipped).  MountainCar-v0 and Acrobot-v1: their observation boxes.

The MLP's rewards (:func:`mlp_reward`).  Its outputs are sigmoids, so action values lie in
(0, 1) and the rewards it learns from are an affine map of the task's, chosen so returns
fit there: CartPole-v1 ``r' = 0.01 r`` (+0.01 a step; with gamma = 0.99 a return is below
1); MountainCar-v0 and Acrobot-v1 ``r' = 1`` on the step that reaches the goal
(``terminated``) and 0 on every other step, gamma = 0.99, so ``Q = 0.99 ** (steps to the
goal)``.  Without a time limit that is the same task as -1 a step (fewer steps, more
reward); with the limit it is the same ordering of the episodes that reach the goal and
ranks every episode that does not (-200 or -500 in the task's units) below them.  Returns
are always reported in the environment's own units.

Protocol (one run, :func:`run_config`, a pure function of its configuration)
------------------------------------------------------------------------------
* ``env = gymnasium.make(ENV_ID)``; the agent's stream is seeded with the run's ``seed``
  and the environment's first reset with ``seed`` too (later resets continue the
  environment's own stream).
* Train with :func:`sarsalab.agents.fit` for ``budget`` environment steps, fixed in
  advance per environment (:data:`BUDGET`: CartPole-v1 100,000, MountainCar-v0 300,000,
  Acrobot-v1 200,000); the episode under way at the last step is cut and not counted.
* *Steps to solved* (:func:`steps_to_solved`): the environment steps up to the end of the
  first episode at which the mean return of the last 100 episodes reaches Gymnasium's
  threshold (:data:`sarsalab.agents.SOLVED`: 475, -110, -100), on the training episodes
  themselves (epsilon-greedy, learning); None when it is not reached within the budget.
* *Final greedy return*: after the whole budget, :func:`sarsalab.agents.evaluate` runs
  ``eval_episodes`` (100) greedy episodes without learning, the first reset seeded with
  :data:`EVAL_SEED_OFFSET` + ``seed`` (training resets never use those seeds); the mean of
  their returns.
* A run whose TD error or reward stops being finite is *diverged* (no evaluation).
* Wall time per run (training plus evaluation) is the store's ``wall_time`` of the run.

Settings search (``gym-classic-search``)
----------------------------------------
Per (environment, learner) a grid of :data:`GRID`: tiles three step sizes x two lambdas,
the MLP four x three (eta 0.1 and lambda 0.9 added to its first 3 x 2 grid after the
first search's MLP learned nothing on CartPole; docs/gym_classic.md), on the search seeds
1000, 1001, 1002 (never an evaluation seed) with the shorter :data:`SEARCH_BUDGET`
(CartPole-v1 60,000 steps: a solve needs at least ~48,000; MountainCar-v0 100,000;
Acrobot-v1 60,000) and 20 evaluation episodes.  The pick is the
setting with the best median steps to solved over the seeds (a seed not solved counts as
infinitely many), ties broken by the best mean final greedy return; :data:`CHOSEN` records
the picks that ``gym-classic`` runs (the report of the search checks them against the
store).  ``gym-classic`` then runs each chosen setting on the evaluation seeds 0..9
(``--runs``) with the full budget.

Scales.  ``paper``: 10 evaluation seeds (the search: 3), every run at its environment's
budget.  ``quick``: 2 seeds, every run at most 2,000 steps and 5 evaluation episodes, for a
look in seconds.  ``--trials N`` caps every run's budget at N environment steps (each
environment at most its own budget); below 10,000 steps the evaluation is 5 episodes.
"""

from __future__ import annotations

import math
import statistics

import gymnasium
import numpy as np

from sarsalab import criteria
from sarsalab.agents import SOLVED, Agent, MLPAgent, ScaledInputs, Tiles, evaluate, fit, solved_at
from sarsalab.agents.reward_map import Mapped
from sarsalab.agents.reward_map import RewardMap as Map
from sarsalab.experiments import scales
from sarsalab.validation import ConfigError, check_choice, check_int

__all__ = [
    "BOUNDS",
    "BUDGET",
    "CHOSEN",
    "CONFIG_VERSION",
    "ENVS",
    "EPSILON",
    "EVAL_SEED_OFFSET",
    "EXPERIMENTS",
    "GRID",
    "HIDDEN",
    "LEARNERS",
    "N_TILINGS",
    "SCALES",
    "SEARCH_BUDGET",
    "SEARCH_SEED",
    "SOLVED",
    "Experiment",
    "RewardMap",
    "cell_configs",
    "cost",
    "eval_episodes",
    "experiment_configs",
    "get_experiment",
    "make_agent",
    "mlp_reward",
    "pick",
    "resolve_scale",
    "run_config",
    "run_configuration",
    "scale_text",
    "search_rank",
    "setting_label",
    "steps_to_solved",
]

ENVS = ("CartPole-v1", "MountainCar-v0", "Acrobot-v1")
#: learner id -> (rule, approximator, what the tables call it)
LEARNERS = {
    "modified-tiles": ("modified", "tiles", "Modified Q (SARSA(λ)), tile coding"),
    "watkins-tiles": ("standard", "tiles", "Watkins's Q(λ) (Standard Q), tile coding"),
    "modified-mlp": ("modified", "mlp", "Modified Q (SARSA(λ)), MLP"),
}
#: training budget of an evaluation run, environment steps, fixed in advance
BUDGET = {"CartPole-v1": 100_000, "MountainCar-v0": 300_000, "Acrobot-v1": 200_000}
#: training budget of a search run
SEARCH_BUDGET = {"CartPole-v1": 60_000, "MountainCar-v0": 100_000, "Acrobot-v1": 60_000}
#: the box the features cover (CartPole's velocities are unbounded in its space)
BOUNDS = {
    "CartPole-v1": ((-2.4, -3.0, -0.2095, -3.5), (2.4, 3.0, 0.2095, 3.5)),
    "MountainCar-v0": ((-1.2, -0.07), (0.6, 0.07)),
    "Acrobot-v1": (
        (-1.0, -1.0, -1.0, -1.0, -4.0 * math.pi, -9.0 * math.pi),
        (1.0, 1.0, 1.0, 1.0, 4.0 * math.pi, 9.0 * math.pi),
    ),
}
N_TILINGS = 8
#: tiles per dimension and the hashed index table's size (None: the unhashed grid)
TILES = {"CartPole-v1": (6, None), "MountainCar-v0": (8, None), "Acrobot-v1": (6, 65536)}
GAMMA_TILES = {"CartPole-v1": 0.99, "MountainCar-v0": 1.0, "Acrobot-v1": 1.0}
GAMMA_MLP = 0.99
EPSILON = 0.01
HIDDEN = 8
#: the MLP's reward map per environment (see :func:`mlp_reward`)
MLP_REWARD = {"CartPole-v1": "scaled-0.01", "MountainCar-v0": "goal", "Acrobot-v1": "goal"}
#: the search grid per approximator: (alphas, lambdas); tiles: alpha x tilings
GRID = {"tiles": ((0.2, 0.5, 1.0), (0.5, 0.9)), "mlp": ((0.1, 0.25, 1.0, 2.0), (0.25, 0.7, 0.9))}
SEARCH_SEED = 1000
SEARCH_SEEDS = 3
EVAL_EPISODES = 100
SEARCH_EVAL_EPISODES = 20
EVAL_SEED_OFFSET = 1_000_000_000
WINDOW = 100
SCALES = {"paper": {"runs": 10, "trials": 300_000}, "quick": {"runs": 2, "trials": 2_000}}
CONFIG_VERSION = 1  # bump when a change to the code changes what a stored run means

#: the settings gym-classic runs, (alpha, lambda) per (env, learner): the picks of
#: ``sarsalab report gym-classic-search`` at the paper scale, base seed 0 (search seeds
#: 1000-1002; docs/gym_classic.md lists the whole search)
CHOSEN: dict[tuple[str, str], tuple[float, float] | None] = {
    ("CartPole-v1", "modified-tiles"): (0.5, 0.9),
    ("CartPole-v1", "watkins-tiles"): (1.0, 0.9),
    ("CartPole-v1", "modified-mlp"): (0.1, 0.9),
    ("MountainCar-v0", "modified-tiles"): (0.2, 0.9),
    ("MountainCar-v0", "watkins-tiles"): (0.2, 0.9),
    ("MountainCar-v0", "modified-mlp"): (0.1, 0.25),
    ("Acrobot-v1", "modified-tiles"): (1.0, 0.9),
    ("Acrobot-v1", "watkins-tiles"): (0.5, 0.9),
    ("Acrobot-v1", "modified-mlp"): (0.1, 0.25),
}


class Experiment:
    """``gym-classic`` (``kind`` "evaluation") or ``gym-classic-search`` ("search")."""

    def __init__(self, eid: str, title: str, kind: str) -> None:
        self.id, self.title, self.kind = eid, title, kind

    def __repr__(self) -> str:
        return f"Experiment({self.id!r})"


EXPERIMENTS = {
    e.id: e
    for e in (
        Experiment(
            "gym-classic-search",
            "classic control: the settings search (tiles 3 alphas x 2 lambdas, MLP 4 x 3, per "
            "env, search seeds 1000-1002, shorter budgets)",
            "search",
        ),
        Experiment(
            "gym-classic",
            "classic control (CartPole-v1, MountainCar-v0, Acrobot-v1): steps to solved and "
            "final greedy return, Modified Q and Watkins's Q(λ) with tiles, Modified Q with "
            "the MLP",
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
    """``(runs, trials)``: evaluation seeds and the most environment steps of any run."""
    return scales.resolve(SCALES, scale, runs=runs, length="trials", value=trials, low=1,
                          high=10**8)  # fmt: skip


def scale_text(scale: dict) -> str:
    """A scale dict in words (``sarsalab run``'s summary line)."""
    return (
        f"{scale['runs']} evaluation seeds (search: {min(scale['runs'], SEARCH_SEEDS)}), at "
        f"most {scale['trials']:,} environment steps per run (each env at most its budget)"
    )


def eval_episodes(trials: int, search: bool) -> int:
    """Greedy evaluation episodes of a run at a scale capped at ``trials`` steps."""
    if trials < 10_000:
        return 5
    return SEARCH_EVAL_EPISODES if search else EVAL_EPISODES


def setting_label(alpha: float, lam: float) -> str:
    return f"alpha {alpha:g}, lambda {lam:g}"


# --------------------------------------------------------------------------------------------
# configurations


def run_configuration(env: str, learner: str, alpha: float, lam: float, *, budget: int,
                      seed: int, episodes: int = EVAL_EPISODES) -> dict:  # fmt: skip
    """The full configuration of one run (plain JSON), validated: an unknown environment
    or learner is refused naming the valid ones."""
    check_choice("environment", env, ENVS)
    check_choice("learner", learner, LEARNERS)
    check_int("budget", budget, 1)
    check_int("seed", seed, 0)
    rule, approx, _ = LEARNERS[learner]
    lo, hi = BOUNDS[env]
    config = {
        "kind": "gym-classic",
        "version": CONFIG_VERSION,
        "env": env,
        "learner": learner,
        "rule": rule,
        "alpha": float(alpha),
        "lam": float(lam),
        "epsilon": EPSILON,
        "budget": int(budget),
        "eval_episodes": int(episodes),
        "threshold": SOLVED[env],
        "window": WINDOW,
        "seed": int(seed),
    }
    if approx == "tiles":
        tiles, hashed = TILES[env]
        config.update({
            "features": {"kind": "tiles", "n_tilings": N_TILINGS, "tiles": [tiles] * len(lo),
                         "low": list(lo), "high": list(hi), "hashed_size": hashed},
            "trace": "replacing",
            "eta": float(alpha) / N_TILINGS,
            "gamma": GAMMA_TILES[env],
            "initial_value": 0.0,
            "reward": "env",
        })  # fmt: skip
    else:
        config.update({
            "features": {"kind": "scaled", "low": list(lo), "high": list(hi)},
            "hidden": HIDDEN,
            "architecture": "separate",
            "init_scale": 0.1,
            "eta": float(alpha),
            "gamma": GAMMA_MLP,
            "reward": MLP_REWARD[env],
        })  # fmt: skip
    return config


def cell_configs(exp: Experiment, *, runs: int, trials: int, base_seed: int = 0) -> dict:
    """``(env, learner) -> {(alpha, lambda): [configs over the seeds]}``."""
    search = exp.kind == "search"
    n = min(runs, SEARCH_SEEDS) if search else runs
    seeds = [(SEARCH_SEED if search else 0) + base_seed + i for i in range(n)]
    episodes = eval_episodes(trials, search)
    out: dict = {}
    for env in ENVS:
        budget = min(trials, (SEARCH_BUDGET if search else BUDGET)[env])
        for learner in LEARNERS:
            approx = LEARNERS[learner][1]
            if search:
                alphas, lams = GRID[approx]
                settings = [(a, lam) for a in alphas for lam in lams]
            else:
                chosen = CHOSEN[(env, learner)]
                if chosen is None:
                    raise ConfigError(
                        f"no setting chosen yet for {env} x {learner}: run and report "
                        "gym-classic-search, then record its picks in CHOSEN"
                    )
                settings = [chosen]
            out[(env, learner)] = {
                s: [run_configuration(env, learner, s[0], s[1], budget=budget, seed=sd,
                                      episodes=episodes) for sd in seeds]
                for s in settings
            }  # fmt: skip
    return out


def experiment_configs(
    exp: Experiment, *, runs: int, trials: int, base_seed: int = 0
) -> dict[str, list[dict]]:
    """Point label (``"env / learner / setting"``) -> the configurations of its runs."""
    cells = cell_configs(exp, runs=runs, trials=trials, base_seed=base_seed)
    return {
        f"{env} / {learner} / {setting_label(*s)}": cfgs
        for (env, learner), per in cells.items()
        for s, cfgs in per.items()
    }


_STEP_COST = {"CartPole-v1": 1.0, "MountainCar-v0": 2.5, "Acrobot-v1": 5.0}


def cost(config: dict) -> float:
    """A rough relative cost of a run (the longest start first)."""
    return config["budget"] * _STEP_COST[config["env"]] * (1.5 if "hidden" in config else 1.0)


# --------------------------------------------------------------------------------------------
# one run


#: the experiment's names of the MLP's reward maps (:mod:`sarsalab.agents.reward_map`'s)
_MAPS = {"env": Map("affine"), "scaled-0.01": Map("affine", 0.01), "goal": Map("goal")}


def _reward_map(kind: str) -> Map:
    if kind not in _MAPS:
        raise ConfigError(f"unknown reward map {kind!r}; valid maps are: " + ", ".join(_MAPS))
    return _MAPS[kind]


def mlp_reward(kind: str, reward: float, terminated: bool) -> float:
    """The MLP's reward for the environment's ``reward`` on a step (see the module
    docstring): ``"scaled-0.01"`` 0.01 x reward; ``"goal"`` 1 on a terminating step
    (the goal), else 0; ``"env"`` the reward itself."""
    return _reward_map(kind)(reward, terminated)


class RewardMap(Mapped):
    """The environment with the rewards :func:`mlp_reward` maps, keeping the returns of
    its finished episodes in the environment's own units (``env_returns``)."""

    def __init__(self, env, kind: str) -> None:
        super().__init__(env, _reward_map(kind))
        self.kind = kind


def make_agent(config: dict, n_actions: int):
    """The run's agent before learning (its stream seeded with ``seed``)."""
    f = config["features"]
    common = {"rule": config["rule"], "policy": "epsilon-greedy", "eta": config["eta"],
              "lam": config["lam"], "gamma": config["gamma"], "epsilon": config["epsilon"],
              "seed": config["seed"]}  # fmt: skip
    if f["kind"] == "tiles":
        feats = Tiles(f["n_tilings"], f["tiles"], f["low"], f["high"], hashed_size=f["hashed_size"])
        return Agent(n_actions, feats, trace=config["trace"],
                     initial_value=config["initial_value"], **common)  # fmt: skip
    if f["kind"] == "scaled":
        return MLPAgent(n_actions, ScaledInputs(f["low"], f["high"]), hidden=config["hidden"],
                        architecture=config["architecture"], init_scale=config["init_scale"],
                        **common)  # fmt: skip
    raise ConfigError(f"features kind must be 'tiles' or 'scaled', got {f['kind']!r}")


def steps_to_solved(returns, lengths, threshold: float, window: int = WINDOW) -> int | None:
    """The environment steps up to the end of the first episode at which the mean return
    of the last ``window`` episodes reaches ``threshold`` (None if none does)."""
    k = solved_at(returns, threshold, window)
    if k is None:
        return None
    return int(np.sum(np.asarray(lengths, dtype=np.int64)[:k]))


def run_config(config: dict) -> dict:
    """Carry out one run: ``{"status": "ok" | "diverged", "result": {...}}`` with the
    training episodes' ``returns`` (environment units) and ``lengths``, ``solved_episode``
    and ``steps_to_solved`` (None: not within the budget), the greedy evaluation's
    ``eval_returns`` and ``eval_lengths`` and their mean ``final_return`` (None for a
    diverged run), and ``reason`` (why a run diverged, else None)."""
    if config.get("kind") != "gym-classic":
        raise ConfigError(f"not a gym-classic run: kind {config.get('kind')!r}")
    env = gymnasium.make(config["env"])
    try:
        agent = make_agent(config, int(env.action_space.n))
        wrapped = RewardMap(env, config["reward"])
        res = fit(wrapped, agent, steps=int(config["budget"]), seed=int(config["seed"]))
        returns = np.array(wrapped.env_returns[: len(res.returns)], dtype=np.float64)
        lengths = np.array(res.lengths, dtype=np.int64)
        k = solved_at(returns, config["threshold"], config["window"])
        result = {
            "returns": returns,
            "lengths": lengths,
            "solved_episode": k,
            "steps_to_solved": steps_to_solved(
                returns, lengths, config["threshold"], config["window"]
            ),  # fmt: skip
            "reason": res.diverged,
        }
        if res.diverged is not None:
            result.update(eval_returns=np.zeros(0), eval_lengths=np.zeros(0, dtype=np.int64),
                          final_return=None)  # fmt: skip
            return {"status": "diverged", "result": result}
        ev = evaluate(env, agent, episodes=int(config["eval_episodes"]),
                      seed=EVAL_SEED_OFFSET + int(config["seed"]))  # fmt: skip
        result.update(
            eval_returns=np.array(ev.returns, dtype=np.float64),
            eval_lengths=np.array(ev.lengths, dtype=np.int64),
            final_return=criteria.mean(ev.returns),
        )
        return {"status": "ok", "result": result}
    finally:
        env.close()


# --------------------------------------------------------------------------------------------
# the search's pick


def search_rank(steps: list, finals: list) -> tuple[float, float]:
    """The sort key of a setting (smaller is better): the median steps to solved over its
    seeds (None counts as infinite), then minus the mean final return (None: -inf)."""
    med = statistics.median(math.inf if s is None else s for s in steps) if steps else math.inf
    ok = [f for f in finals if f is not None]
    return med, -criteria.mean(ok) if ok else math.inf


def pick(results: dict) -> tuple[float, float]:
    """The best setting of ``{setting: (steps list, finals list)}`` by :func:`search_rank`
    (on an exact tie, the first in the grid's order)."""
    return min(results, key=lambda s: search_rank(*results[s]))
