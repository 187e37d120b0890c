"""What an agent on a Gymnasium environment gets where its user gives nothing.

``sarsalab train gym ENV_ID`` used to decide these in its own body (the step size from the
tilings, the trace from the approximator, the engine from the twins): library decisions a
Python caller could not reuse and the help text repeated by hand.  They live here, once;
the command line, its help and the docs read them from here (issue 25).

- The approximator follows the observation space: a lookup table for a Discrete one, tile
  coding for a Box; chapter 5's actor-critics are made of MLPs.
- The step size is shared among the features active at once (one tile per tiling):
  :data:`STEP_PER_ACTIVE` over the tilings, as Sutton & Barto's mountain car runs
  (§10.1, α = 0.5/8 over 8 tilings), so a state's value moves by about the same share of
  its error at each update however many tilings there are.
- The trace is replacing over binary features (tiles, tables, grids: Singh & Sutton 1996's
  remedy for accumulating traces' overshoot on revisits) and accumulating over RBFs, whose
  features are not binary; the MLP keeps one accumulating trace per weight (chapter 3).
- Exploration is none by default: with values 0 at the start and rewards of -1 a step
  (mountain car, acrobot), every untried action looks better than a tried one, which
  explores systematically (S&B §10.1); ``--epsilon`` and ``--initial-value`` change it.
"""

from __future__ import annotations

import inspect

from sarsalab.agents.agent import agent_default

#: episodes of training when neither episodes nor steps are given
TRAIN_EPISODES = 500
#: greedy episodes of the evaluation after training (a seed apart from training's)
EVAL_EPISODES = 100
#: the learning rate summed over the features active in one state
STEP_PER_ACTIVE = 0.5

#: the linear agent's options that `train gym` sets where the user gives none, beside the
#: step size and the trace (chosen per approximator below)
#: (the Agent's own defaults, read from its signature, their one home, but for epsilon:
#: none here, see the module docstring)
LINEAR_DEFAULTS: dict[str, object] = {
    **{k: agent_default(k) for k in ("rule", "policy", "lam", "gamma", "initial_value")},
    "epsilon": 0.0,
}

#: the trace each approximator gets (None: the agent's own, for the MLP one per weight)
TRACE_BY_APPROX: dict[str, str | None] = {
    "tiles": "replacing",
    "table": "replacing",
    "grid": "replacing",
    "rbf": "accumulating",
    "mlp": None,
}


def feature_default(name: str):
    """The default of one option of :func:`~sarsalab.agents.spaces.features_for` (tilings,
    tiles, hashed size, ...), read from its signature, which is that option's only home."""
    from sarsalab.agents.spaces import features_for

    return inspect.signature(features_for).parameters[name].default


def default_approx(observation_space, learner: str = "q") -> str:
    """The approximator for ``observation_space``: ``mlp`` for chapter 5's learners, a
    ``table`` for a Discrete observation, ``tiles`` for a Box."""
    from gymnasium import spaces

    from sarsalab.agents.spaces import AC_LEARNERS

    if learner in AC_LEARNERS:
        return "mlp"
    return "table" if isinstance(observation_space, spaces.Discrete) else "tiles"


def default_eta(approx: str, n_tilings: int | None = None) -> float:
    """:data:`STEP_PER_ACTIVE` over the features active at once: ``n_tilings`` (default
    :func:`feature_default`'s) for tiles, one for the others."""
    if approx != "tiles":
        return STEP_PER_ACTIVE
    return STEP_PER_ACTIVE / (feature_default("n_tilings") if n_tilings is None else n_tilings)


def linear_options(approx: str, given: dict, n_tilings: int | None = None) -> dict:
    """The linear (or MLP) Q-agent's options: ``given`` where not None, else the defaults
    above (the step size and trace for ``approx``)."""
    chosen = dict(LINEAR_DEFAULTS)
    chosen["eta"] = default_eta(approx, n_tilings)
    chosen["trace"] = TRACE_BY_APPROX.get(approx, "replacing")
    chosen.update({k: v for k, v in given.items() if v is not None})
    return chosen


def default_engine(env_id: str, approx: str, steps: int | None) -> str:
    """``twin`` (the compiled twin fused with the agent) where one exists and the run is
    counted in episodes with a linear agent; ``gymnasium`` otherwise."""
    from sarsalab.envs.classic import TWINS

    if env_id in TWINS and steps is None and approx != "mlp":
        return "twin"
    return "gymnasium"
