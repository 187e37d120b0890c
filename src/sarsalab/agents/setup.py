"""What an agent on a Gymnasium environment gets where its user gives nothing (issues 25, 26).

:func:`choose` makes every choice the user leaves open, from the environment's spaces, its
time limit and a short uniform-random rollout, and says each as a :class:`Choice` (what,
the value, the option of ``train gym`` that changes it, why).  ``train gym`` prints them
and :func:`~sarsalab.agents.spaces.agent_for` makes the same ones for a Python caller;
the command line, its help and the docs read the rules from here.

- **Approximator**: a lookup table for a Discrete observation, tile coding for a Box;
  chapter 5's actor-critics are made of MLPs.
- **Tile coding**: tilings a power of two at least 4 × the dimensions (tiles3's advice, so
  that its asymmetric offsets spread evenly) and at least :data:`MIN_TILINGS`; tiles per
  dimension so that one tiling has about :data:`TILES_PER_TILING` tiles, within
  :data:`TILES_RANGE`; an unhashed grid where it has at most :data:`UNHASHED_MAX` features,
  else hashed into :data:`HASHED_SIZE` (a large table costs memory, not time: issue 26 §5).
- **Step size**: :data:`STEP_PER_ACTIVE` shared among the features active at once (one
  tile per tiling), as Sutton & Barto's mountain car runs (§10.1, α = 0.5/8 over 8
  tilings): a state's value moves by about the same share of its error at each update
  however many tilings there are.
- **Trace**: replacing over binary features (tiles, tables, grids: Singh & Sutton 1996's
  remedy for accumulating traces' overshoot on revisits), accumulating over RBFs, whose
  features are not binary; the MLP keeps one accumulating trace per weight (chapter 3).
- **λ**: 0.9 over features that generalise; 0 over a table, where with ε = 0 an action
  once tried is tried again only if its value stays the highest: λ > 0 leaves it the return
  of the early policy that tried it, too low for ever (Taxi-v4 stops short of its optimum
  at λ = 0.9 and reaches it at λ = 0).
- **γ**: 1 under a time limit where the random rollout saw episodes end (the task ends),
  :data:`GAMMA_WITHOUT_LIMIT` without a time limit, or where every random step that did
  not end its episode paid exactly 0: there a state that leads back to itself keeps an
  optimistic start for ever when γ = 1 (its target is its own value), and the greedy
  policy loops (FrozenLake-v1 is never solved at γ = 1). Where no random episode ended,
  the task may never end (Pendulum-v1) and the time limit only cuts it; a cut step
  bootstraps, so with γ = 1 its values would sum costs without end: γ = 1 - 4 / the limit,
  a horizon of a quarter of it (Pendulum-v1 is not learnt at γ = 1). The same rule meets
  mountain car, acrobot and the continuous mountain car, whose random episodes never reach
  their goals either.
- **Exploration**: none (ε = 0); an optimistic start explores instead (S&B §2.6, §10.1):
  every action value starts at the time limit × the largest reward the random rollout got
  on a step that did not end its episode (CartPole-v1: 500 × 1), or 0 where that is below 0
  (a cost per step, as mountain car's and acrobot's: 0 is above every return already); or
  at the return the environment's registration calls solved where that is higher
  (MountainCarContinuous-v0's 90: no random policy reaches its goal, whose reward is the
  one that pays; Taxi-v4's 8).
- **Rewards of the sigmoid networks** (``approx="mlp"``, whose values lie in (0, 1)): a
  map into their range chosen from the random steps' rewards and the horizon
  (:mod:`sarsalab.agents.reward_map`); the agent learns from the mapped rewards, every
  return reported stays in the environment's units.
- **Budget**: :data:`TRAIN_EPISODES` episodes, or :data:`EPISODES_PER_STATE` per state of a
  Discrete observation where that is more.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from sarsalab.agents.agent import agent_default
from sarsalab.agents.linear_ac import LinearACParams
from sarsalab.learners.actor_critic import STEERING_LEARNERS
from sarsalab.params import default_of

#: episodes of training when neither episodes nor steps are given
TRAIN_EPISODES = 1000
#: ... or this many per state of a Discrete observation, where that is more
EPISODES_PER_STATE = 10
#: greedy episodes of the evaluation after training (a seed apart from training's)
EVAL_EPISODES = 100
#: the learning rate summed over the features active in one state
STEP_PER_ACTIVE = 0.5
#: ... for chapter 5's learners over linear features, whose traces accumulate (one per
#: weight): 0.5 diverged on MountainCarContinuous-v0 in its first episode, where the car sits in
#: the same tiles for tens of steps and each trace grows towards 1 / (1 - γλ) of a step
AC_STEP_PER_ACTIVE = 0.1
#: their λ: LinearACAgent's own default (its parameter record, the one home)
AC_LAM = default_of(LinearACParams, "lam")
#: the fewest tilings chosen
MIN_TILINGS = 16
#: about this many tiles in one tiling, spread over the dimensions ...
TILES_PER_TILING = 4096
#: ... with tiles per dimension within this range
TILES_RANGE = (4, 8)
#: an unhashed grid of tiles where it has at most this many features, else hashed ...
UNHASHED_MAX = 2**21
#: ... into this many
HASHED_SIZE = 2**20
#: λ over features that generalise (tiles, RBFs, grids) and over a table
LAM_BY_APPROX = {"tiles": 0.9, "rbf": 0.9, "grid": 0.9, "table": 0.0}
#: γ of an environment with no time limit
GAMMA_WITHOUT_LIMIT = 0.99
#: where no random episode ended, γ = 1 - HORIZON_SHARE / the time limit: a horizon
#: 1 / (1 - γ) of a quarter of the limit
HORIZON_SHARE = 4

#: the linear agent's options that `train gym` sets where the user gives none, but for
#: those chosen from the environment (:func:`choose`): the Agent's own defaults, read from
#: its signature, their one home
LINEAR_DEFAULTS: dict[str, object] = {k: agent_default(k) for k in ("rule", "policy")}

#: the trace each approximator gets (None: the agent's own, for the MLP one per weight)
TRACE_BY_APPROX: dict[str, str | None] = {
    "tiles": "replacing",
    "table": "replacing",
    "grid": "replacing",
    "rbf": "accumulating",
    "mlp": None,
}


@dataclass(frozen=True)
class Choice:
    """One thing the library chose because its user gave nothing: ``key`` (the agent's or
    the featuriser's keyword, or ``episodes``), ``value``, ``option`` (``train gym``'s flag
    that gives another) and ``why``."""

    key: str
    value: object
    option: str
    why: str

    def text(self) -> str:
        return f"{self.key} = {self.value!r}: {self.why} ({self.option} to change)"


class Chosen(NamedTuple):
    """:func:`choose`'s answer: the approximator, the agent's and the featuriser's options
    (given ones and chosen ones together), the training episodes, and what was chosen."""

    approx: str
    agent_options: dict
    feature_options: dict
    episodes: int
    choices: tuple[Choice, ...]


def default_approx(observation_space, learner: str = "q") -> str:
    """The approximator for ``observation_space`` (any ``learner``: the Q-learners' and
    chapter 5's run over the same features): a ``table`` for a Discrete observation,
    ``tiles`` for a Box."""
    from gymnasium import spaces

    discrete = isinstance(observation_space, spaces.Discrete) or (
        isinstance(observation_space, spaces.Tuple)
        and all(isinstance(d, spaces.Discrete) for d in observation_space.spaces)
    )
    return "table" if discrete else "tiles"


def default_eta(approx: str, n_tilings: int = 1) -> float:
    """:data:`STEP_PER_ACTIVE` over the features active at once: ``n_tilings`` for tiles,
    one for the others."""
    return STEP_PER_ACTIVE / (n_tilings if approx == "tiles" else 1)


def tile_shape(dims: int) -> tuple[int, int, int | None]:
    """``(tilings, tiles per dimension, hashed size or None)`` for a Box of ``dims``
    dimensions, by the rules of the module docstring."""
    tilings = max(MIN_TILINGS, 1 << max(0, math.ceil(math.log2(4 * dims))))
    lo, hi = TILES_RANGE
    tiles = min(hi, max(lo, round(TILES_PER_TILING ** (1.0 / dims))))
    grid = tilings * (tiles + 1) ** dims
    return tilings, tiles, None if grid <= UNHASHED_MAX else HASHED_SIZE


def time_limit(env) -> int | None:
    """The episodes' time limit of ``env``: its registration's, or that of a ``TimeLimit``
    wrapper around it (None where it has none)."""
    from gymnasium.wrappers import TimeLimit

    limit = getattr(getattr(env, "spec", None), "max_episode_steps", None)
    inner = env
    while not limit and inner is not None:
        if isinstance(inner, TimeLimit):
            limit = inner._max_episode_steps
        inner = getattr(inner, "env", None)
    return int(limit) if limit else None


def reward_threshold(env) -> float | None:
    """The return ``env``'s registration calls solved (``spec.reward_threshold``; None
    where it gives none)."""
    value = getattr(getattr(env, "spec", None), "reward_threshold", None)
    return None if value is None else float(value)


def optimistic_start(rollout, limit: int | None, gamma: float,
                     threshold: float | None = None) -> tuple[float, str]:  # fmt: skip
    """The initial action value of the module docstring's rule and why, from ``rollout``
    (:class:`~sarsalab.agents.bounds.Rollout`): the horizon (the time limit, or 1 / (1 -
    gamma)) × the largest reward on a step that did not end its episode, floored at 0, or
    the registration's solved ``threshold`` where that is higher (a return known to be
    reachable, which no random step may have shown)."""
    going = rollout.reward[~rollout.terminated]
    if limit is not None:
        horizon, what = float(limit), f"the time limit {limit}"
    else:
        horizon, what = 1.0 / (1.0 - gamma), f"the horizon 1/(1-γ) = {1.0 / (1.0 - gamma):g}"
    if going.size == 0:
        value, why = 0.0, "no random step went on: 0"
    elif (best := float(going.max())) <= 0.0:
        value, why = 0.0, (f"no random step that went on paid more than {best:g}, so 0 is "
                           "above every return: optimistic already")  # fmt: skip
    else:
        value, why = best * horizon, (f"optimistic: {what} × the largest reward of a random "
                                      f"step that went on ({best:g})")  # fmt: skip
    if threshold is not None and threshold > value:
        return threshold, (f"the registration's solved return {threshold:g}, above what the "
                           f"random steps give ({value:g}): optimistic")  # fmt: skip
    return value, why


def choose(env, approx: str | None = None, *, learner: str = "q", given: dict | None = None,
           features: dict | None = None, seed: int = 0) -> Chosen:  # fmt: skip
    """Every option of the Q-learners' agent on ``env`` that ``given`` (the agent's
    keywords) and ``features`` (the featuriser's) leave open (None or absent), by the rules
    of the module docstring; one random rollout (:func:`~sarsalab.agents.bounds.
    random_rollout`, of ``seed``) finds the unbounded observation bounds and the reward
    the optimistic start is made of, made only if one of them is needed.  The Q-learners'
    MLP (``approx="mlp"``) gets the same step size, λ, γ and ε (not a trace kind or an
    initial value: one accumulating trace per weight, values in (0, 1)); chapter 5's
    learners only the approximator and the bounds: their defaults are the thesis's."""
    from gymnasium import spaces

    from sarsalab.agents import bounds as B

    given = {k: v for k, v in (given or {}).items() if v is not None}
    feats = {k: v for k, v in (features or {}).items() if v is not None}
    choices: list[Choice] = []
    space = env.observation_space
    if approx is None:
        approx = default_approx(space, learner)
        choices.append(Choice("approx", approx, "--approx",
                              f"for a {type(space).__name__} observation"))  # fmt: skip
    rollout = None

    def survey():
        nonlocal rollout
        if rollout is None:
            rollout = B.random_rollout(env, seed=int(seed))
        return rollout

    box = isinstance(space, spaces.Box) and len(space.shape) == 1
    if box and "low" not in feats and "high" not in feats and B.unbounded_dims(space):
        lo, hi, found = B.observed_bounds(env, rollout=survey())
        feats["low"], feats["high"] = lo.tolist(), hi.tolist()
        choices.append(Choice("low/high", [[round(float(lo[i]), 3) for i in found],
                                           [round(float(hi[i]), 3) for i in found]],
                              "--low / --high", B.found_why(found)))  # fmt: skip
    n_states = int(space.n) if isinstance(space, spaces.Discrete) else None
    if isinstance(space, spaces.Tuple) and approx == "table":  # every combination a state
        n_states = int(np.prod([d.n for d in space.spaces]))
    episodes = max(TRAIN_EPISODES, EPISODES_PER_STATE * (n_states or 0))
    why = (f"{EPISODES_PER_STATE} per state of {n_states}" if episodes > TRAIN_EPISODES
           else "the library's budget")  # fmt: skip
    choices.append(Choice("episodes", episodes, "--episodes or --steps", why))
    ac = learner in STEERING_LEARNERS
    if ac and approx == "mlp":  # chapter 5's networks: the thesis's defaults, a reward map
        from sarsalab.learners.ac_records import ACParams

        gamma = given.get("gamma", default_of(ACParams, "gamma"))
        choices.append(_map_choice(survey(), time_limit(env), gamma))
        return Chosen(approx, given, feats, episodes, tuple(choices))

    def pick(store, key, value, option, why):
        if key not in store:
            store[key] = value
            choices.append(Choice(key, value, option, why))

    if approx == "tiles" and box:
        d = space.shape[0]
        tilings, tiles, _ = tile_shape(d)
        why = f"a power of two ≥ 4 × {d} dimensions, at least {MIN_TILINGS}"
        pick(feats, "n_tilings", tilings, "--tilings", why)
        lo, hi = TILES_RANGE
        why = f"about {TILES_PER_TILING} tiles a tiling, {lo} to {hi} a dimension"
        pick(feats, "tiles", tiles, "--tiles", why)
        n_grid = feats["n_tilings"] * (feats["tiles"] + 1) ** d
        why = (f"an unhashed grid up to {UNHASHED_MAX:,} features (here {n_grid:,}), else "
               f"hashed into {HASHED_SIZE:,}")  # fmt: skip
        pick(feats, "hashed_size", None if n_grid <= UNHASHED_MAX else HASHED_SIZE,
             "--hashed-size", why)  # fmt: skip
    n_active = feats.get("n_tilings", 1) if approx == "tiles" else 1
    if ac:  # accumulating traces, one per weight: a smaller step (module docstring)
        eta = AC_STEP_PER_ACTIVE / n_active
        why = f"{AC_STEP_PER_ACTIVE} shared among the {n_active} feature(s) active at once"
        pick(given, "eta", eta, "--eta", why)
        pick(given, "eta_actor", eta, "--eta-actor", "the critic's step")
        pick(given, "lam", AC_LAM, "--lam", "one trace per weight, as chapter 5's")
    else:
        why = f"{STEP_PER_ACTIVE} shared among the {n_active} feature(s) active at once"
        pick(given, "eta", default_eta(approx, n_active), "--eta", why)
    if not ac and approx != "mlp":  # the MLP keeps one accumulating trace per weight
        pick(given, "trace", TRACE_BY_APPROX[approx], "--trace", f"the trace over {approx}")
    why = ("with ε = 0 a table's tried actions keep the early policy's return when λ > 0"
           if approx == "table" else "traces over features that generalise")  # fmt: skip
    if not ac:
        pick(given, "lam", LAM_BY_APPROX.get(approx, 0.9), "--lam", why)
    limit = time_limit(env)
    if "gamma" not in given:
        roll = survey() if limit else None
        going = roll.reward[~roll.terminated] if limit else None
        if not limit:
            gamma, why = GAMMA_WITHOUT_LIMIT, "no time limit"
        elif going.size and not np.any(going):
            why = "every random step that went on paid 0: with γ = 1 a loop keeps its start"
            gamma = GAMMA_WITHOUT_LIMIT
        elif not roll.terminated.any():
            gamma = 1.0 - HORIZON_SHARE / limit
            horizon = limit / HORIZON_SHARE
            why = (f"no random episode ended, so the task may never end and the time limit "
                   f"{limit} only cuts it: a horizon of {horizon:g} steps")  # fmt: skip
        else:
            gamma, why = 1.0, f"the time limit {limit} ends every episode"
        pick(given, "gamma", gamma, "--gamma", why)
    if not ac or learner == "q-ahc":  # the option selector's
        pick(given, "epsilon", 0.0, "--epsilon", "the optimistic start explores")
    if approx == "mlp":  # the sigmoid networks' values lie in (0, 1)
        choices.append(_map_choice(survey(), limit, given["gamma"]))
    if approx != "mlp" and "initial_value" not in given:  # the MLP's values lie in (0, 1)
        value, why = optimistic_start(survey(), limit, given["gamma"], reward_threshold(env))
        if approx == "rbf" and feats.get("normalized") is False:  # no constant feature sum
            value, why = 0.0, "an unnormalised RBF lattice has no start weight: 0"
        pick(given, "initial_value", value, "--initial-value", why)
    for k, v in () if ac else LINEAR_DEFAULTS.items():
        given.setdefault(k, v)
    return Chosen(approx, given, feats, episodes, tuple(choices))


def horizon(limit: int | None, gamma: float) -> float:
    """The steps a return counts: the time limit, or 1 / (1 - gamma) where that is
    shorter (:data:`GAMMA_WITHOUT_LIMIT`'s where there is neither)."""
    candidates = [float(limit)] if limit else []
    if gamma < 1.0:
        candidates.append(1.0 / (1.0 - gamma))
    return min(candidates) if candidates else 1.0 / (1.0 - GAMMA_WITHOUT_LIMIT)


def _map_choice(rollout, limit: int | None, gamma: float) -> Choice:
    """The reward map of the sigmoid networks (:mod:`sarsalab.agents.reward_map`)."""
    from sarsalab.agents.reward_map import choose_map

    reward_map, why = choose_map(rollout, horizon(limit, gamma))
    return Choice("reward_map", reward_map.to_dict(), "--reward-scale", why)


def default_engine(env_id: str, approx: str, steps: int | None, learner: str = "q") -> str:
    """``twin`` (the compiled twin fused with the agent) where one exists and the run is
    counted in episodes with a linear Q-learner; ``gymnasium`` otherwise."""
    from sarsalab.envs.classic import TWINS

    if env_id in TWINS and steps is None and approx != "mlp" and learner == "q":
        return "twin"
    return "gymnasium"
