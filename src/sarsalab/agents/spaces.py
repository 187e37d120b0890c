"""An agent for a Gymnasium environment's spaces, or one line saying why there is none
(issue 13 §1, "bad input").

The Q-learners (the linear agent, or chapter 3's MLP with ``approx="mlp"``) serve a
``Discrete`` action space and an observation space that is ``Discrete`` (a lookup table)
or a ``Box`` (tile coding, an RBF lattice, a grid table or the MLP over inputs scaled to
[0, 1], over the box's bounds or bounds the user gives).  Chapter 5's learners
(``learner="ahc"``, ``"srv"``, ``"q-ahc"``) serve a bounded ``Box`` action space: over the
same linear features (:class:`~sarsalab.agents.linear_ac.LinearACAgent`) or, with
``approx="mlp"``, as sigmoid networks fed the scaled inputs of a ``Box`` observation
(:class:`~sarsalab.agents.ac_agent.ACAgent`).  Everything else is refused before any
training, naming the space and what is supported.
"""

from __future__ import annotations

import numpy as np

from sarsalab.agents import setup
from sarsalab.agents.ac_agent import ACAgent
from sarsalab.agents.agent import Agent
from sarsalab.agents.features import RBF, DiscreteTable, GridTable, Tiles
from sarsalab.agents.mlp import ScaledInputs
from sarsalab.agents.mlp_agent import MLPAgent
from sarsalab.learners.actor_critic import STEERING_LEARNERS
from sarsalab.validation import ConfigError

__all__ = [
    "AC_LEARNERS", "APPROXIMATORS", "LEARNERS", "agent_for", "features_for",
]  # fmt: skip

APPROXIMATORS = ("tiles", "rbf", "table", "mlp")
#: the linear agent's options that an MLPAgent does not take (one trace per weight, the
#: thesis's accumulating kind)
_LINEAR_ONLY = ("trace", "clear_others", "trace_floor", "initial_value", "hold_updates")
#: chapter 5's learners, for a Box action space
AC_LEARNERS = STEERING_LEARNERS
#: ``learner``: "q" (the Q-learners, a Discrete action space) or one of AC_LEARNERS
LEARNERS = ("q", *AC_LEARNERS)


def _box_bounds(space, low, high, approx: str) -> tuple[np.ndarray, np.ndarray]:
    shape = space.shape
    if len(shape) != 1:
        raise ConfigError(
            f"observation space {space} has shape {shape}; the {approx} approximator "
            "takes a flat Box (one dimension)"
        )
    lo = np.asarray(space.low if low is None else low, dtype=np.float64).reshape(-1)
    hi = np.asarray(space.high if high is None else high, dtype=np.float64).reshape(-1)
    if lo.shape != shape or hi.shape != shape:
        raise ConfigError(f"low and high need {shape[0]} values each, one per observation")
    bad = [i for i in range(shape[0]) if not (np.isfinite(lo[i]) and np.isfinite(hi[i]))]
    if bad:
        raise ConfigError(
            f"observation space {space} is unbounded in dimension(s) {bad}; the {approx} "
            "approximator needs finite bounds: give --low and --high (or low=, high=)"
        )
    return lo, hi


def is_discrete_tuple(space) -> bool:
    """A Tuple of Discrete spaces (Blackjack-v1's observation): a table over every
    combination of them serves it (a grid of one cell per value)."""
    from gymnasium import spaces

    return isinstance(space, spaces.Tuple) and all(
        isinstance(d, spaces.Discrete) for d in space.spaces
    )


def features_for(
    observation_space,
    approx: str = "tiles",
    *,
    low=None,
    high=None,
    n_tilings: int = 8,
    tiles: int = 8,
    hashed_size: int | None = 4096,
    centers: int = 7,
    sigma: float = 1.0,
    normalized: bool = True,
    bins: int = 10,
):
    """The featuriser of ``approx`` (:data:`APPROXIMATORS`) for ``observation_space``."""
    from gymnasium import spaces

    if approx not in APPROXIMATORS:
        raise ConfigError(
            f"unknown approximator {approx!r}; valid approximators are: " + ", ".join(APPROXIMATORS)
        )
    if isinstance(observation_space, spaces.Discrete):
        if approx != "table":
            raise ConfigError(
                f"observation space {observation_space} is Discrete: use --approx table"
            )
        if observation_space.start != 0:
            raise ConfigError(f"observation space {observation_space} must start at 0")
        return DiscreteTable(int(observation_space.n))
    if is_discrete_tuple(observation_space):  # a table over every combination (Blackjack)
        if approx != "table":
            raise ConfigError(
                f"observation space {observation_space} is a Tuple of Discrete: use --approx table"
            )
        parts = observation_space.spaces
        starts = [int(d.start) for d in parts]
        sizes = [int(d.n) for d in parts]
        return GridTable(starts, [a + n for a, n in zip(starts, sizes, strict=True)], sizes)
    if isinstance(observation_space, spaces.Box):
        lo, hi = _box_bounds(observation_space, low, high, approx)
        d = lo.shape[0]
        if approx == "tiles":
            return Tiles(n_tilings, (tiles,) * d, lo, hi, hashed_size=hashed_size)
        if approx == "rbf":
            return RBF((centers,) * d, lo, hi, sigma=sigma, normalized=normalized)
        if approx == "mlp":
            return ScaledInputs(lo, hi)
        return GridTable(lo, hi, (bins,) * d)
    raise ConfigError(
        f"observation space {observation_space} is not supported: the agents take a "
        "Discrete, a Tuple of Discrete or a flat Box observation"
    )


def agent_for(env, approx: str | None = None, *, learner: str | None = None,
              feature_options: dict | None = None, **agent_options):  # fmt: skip
    """An agent for ``env``'s spaces: with ``learner="q"`` (the default for a Discrete
    action space) an :class:`Agent` (or, ``approx="mlp"``, an :class:`MLPAgent`) with the
    featuriser :func:`features_for` makes; with ``learner`` one of :data:`AC_LEARNERS`
    (``"ahc"`` the default for a bounded Box action space) chapter 5's learner: over linear
    features (``approx`` tiles, rbf or table) a
    :class:`~sarsalab.agents.linear_ac.LinearACAgent`, over ``approx="mlp"`` an
    :class:`ACAgent` of sigmoid networks fed :class:`ScaledInputs` of the observation box
    (or the ``low`` / ``high`` of ``feature_options``).  The other options go to the agent.
    What is not given (None or absent), :func:`sarsalab.agents.setup.choose` chooses from
    ``env`` (the learner, the approximator, the bounds, the tiles, the step size, the
    trace, λ, γ, ε and the initial value); the agent's ``choices`` says what it chose and
    why."""
    from gymnasium import spaces

    act = env.action_space
    chosen_learner = None
    if learner is None:
        learner = "ahc" if isinstance(act, spaces.Box) else "q"
        chosen_learner = setup.Choice("learner", learner, "--learner",
                                      f"for a {type(act).__name__} action space")  # fmt: skip
    if learner not in LEARNERS:
        raise ConfigError(
            f"unknown learner {learner!r}; valid learners are: " + ", ".join(LEARNERS)
        )
    if approx is not None and approx not in APPROXIMATORS:
        raise ConfigError(
            f"unknown approximator {approx!r}; valid approximators are: " + ", ".join(APPROXIMATORS)
        )
    if learner in AC_LEARNERS:
        _check_ac_spaces(env, approx, learner)
        from sarsalab.agents.linear_ac import LinearACAgent

        known, what = ((ACAgent.options(), "ACAgent") if approx == "mlp"
                       else (LinearACAgent.options(), "LinearACAgent"))  # fmt: skip
        _check_known(agent_options, known, learner, what)  # before any rollout
    else:
        if not isinstance(act, spaces.Discrete):
            raise ConfigError(
                f"action space {act} is not supported by the Q-learners: they take a Discrete "
                f"action space (the chapter-5 learners {', '.join(AC_LEARNERS)} take a Box: "
                "learner=, --learner)"
            )
        if act.start != 0:
            raise ConfigError(f"action space {act} must start at 0")
    _check_observation(env.observation_space, approx)
    seed = agent_options.get("seed") or 0
    chosen = setup.choose(env, approx, learner=learner, given=agent_options,
                          features=feature_options, seed=seed)  # fmt: skip
    opts = chosen.agent_options
    if learner in AC_LEARNERS and chosen.approx == "mlp":
        agent = _ac_agent_for(env, learner, chosen.feature_options, opts)
    elif learner in AC_LEARNERS:
        feats = features_for(env.observation_space, chosen.approx, **chosen.feature_options)
        agent = LinearACAgent(act.low, act.high, feats, learner=learner, **opts)
    else:
        feats = features_for(env.observation_space, chosen.approx, **chosen.feature_options)
        if chosen.approx == "mlp":
            bad = [k for k in _LINEAR_ONLY if opts.get(k) not in (None, False, 0.0)
                   and not (k == "trace" and opts[k] == "accumulating")]  # fmt: skip
            if bad:
                raise ConfigError(
                    f"{', '.join(bad)}: options of the linear agent; the MLP keeps one "
                    "accumulating trace per weight (chapter 3)"
                )
            mlp_opts = {k: v for k, v in opts.items() if k not in _LINEAR_ONLY}
            agent = MLPAgent(int(act.n), feats, **mlp_opts)
        else:
            agent = Agent(int(act.n), feats, **opts)
    agent.choices = ((chosen_learner,) if chosen_learner else ()) + chosen.choices
    return agent


def _check_known(options: dict, known, learner: str, what: str) -> None:
    unknown = sorted(k for k in options if k not in known)
    if unknown:
        raise ConfigError(
            f"{', '.join(unknown)}: not options of learner {learner!r} ({what} takes "
            f"{', '.join(k for k in known if k != 'learner')})"
        )


def _check_observation(space, approx: str | None) -> None:
    """Refuse, before any rollout, an observation space no approximator here serves."""
    from gymnasium import spaces

    if isinstance(space, spaces.Discrete) or is_discrete_tuple(space):
        if approx not in (None, "table"):
            raise ConfigError(f"observation space {space} is Discrete: use --approx table")
        return
    if not isinstance(space, spaces.Box):
        raise ConfigError(
            f"observation space {space} is not supported: the agents take a "
            "Discrete, a Tuple of Discrete or a flat Box observation"
        )
    if len(space.shape) != 1:
        raise ConfigError(
            f"observation space {space} has shape {space.shape}; the {approx or 'tiles'} "
            "approximator takes a flat Box (one dimension)"
        )


def _check_ac_spaces(env, approx, learner) -> None:
    """Refuse, before any rollout, spaces chapter 5's learners do not serve."""
    from gymnasium import spaces

    act = env.action_space
    if not isinstance(act, spaces.Box):
        raise ConfigError(
            f"action space {act} is not supported by learner {learner!r}: the chapter-5 "
            "learners take a bounded Box action space (the Q-learners, learner 'q', take a "
            "Discrete one)"
        )
    if len(act.shape) != 1:
        raise ConfigError(f"action space {act} has shape {act.shape}; {learner} takes a flat Box")
    lo = np.asarray(act.low, dtype=np.float64)
    hi = np.asarray(act.high, dtype=np.float64)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ConfigError(
            f"action space {act} is unbounded; learner {learner!r} scales its actions to the "
            "bounds, so it needs a Box with finite low and high"
        )
    obs = env.observation_space
    if approx == "mlp" and not isinstance(obs, spaces.Box):
        raise ConfigError(
            f"observation space {obs} is not supported by learner {learner!r} over the MLP: "
            "it takes a flat Box observation"
        )


def _ac_agent_for(env, learner, feature_options, agent_options) -> ACAgent:
    act, obs = env.action_space, env.observation_space
    lo = np.asarray(act.low, dtype=np.float64)
    hi = np.asarray(act.high, dtype=np.float64)
    fo = feature_options
    extra = sorted(set(fo) - {"low", "high"})
    if extra:
        raise ConfigError(f"{', '.join(extra)}: the scaled inputs take only low and high")
    olo, ohi = _box_bounds(obs, fo.get("low"), fo.get("high"), "mlp")
    return ACAgent(lo, hi, ScaledInputs(olo, ohi), learner=learner, **agent_options)
