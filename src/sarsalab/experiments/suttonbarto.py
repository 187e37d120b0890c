"""Sutton & Barto's mountain car (Reinforcement Learning: An Introduction, 2nd ed., 2018):
Example 10.1 and figures 10.1, 10.2, 12.10 and 12.11 as experiments ``sb10.1`` ...
``sb12.11`` (issue 13 section 3), run and reported like the thesis's.

The task and the learner, as in the book
----------------------------------------
* Mountain car: Gymnasium's ``MountainCar-v0`` dynamics (the compiled twin of
  :mod:`sarsalab.envs.classic`) without its 200-step limit: a start position uniform in
  [-0.6, -0.4), velocity 0, reward -1 a step, gamma = 1.
* Action values: 8 tilings of 8 x 8 tiles over position x velocity with the asymmetric
  offsets, hashed into 4,096 indices (Sutton's tiles3 index table), weights starting at 0;
  each tile covers 1/8 of the *bounded* range of each variable, the book's [-1.2, 0.5] x
  [-0.07, 0.07] (its bound on x is the goal, 0.5; Gymnasium's observation box reaches 0.6).
  The index table is shared by the three actions, each with its own weights; the box has
  at most 8 x 10 x 11 tiles, so the table never fills, no two tiles share a weight, and
  this is the same function as the book's one table of 4,096 with the action among the
  hashed integers.
* SARSA(lambda) (``rule="modified"``: the thesis's Modified Q is SARSA) with
  epsilon = 0, the optimistic zero weights doing the exploring, and step size alpha / 8 per
  weight.  ``alpha`` in a configuration is the book's ``alpha x number of tilings``: the x
  axis of figs 12.10 and 12.11, and the "0.5" of fig 10.2's "alpha = 0.5/8".

A run is the pure function :func:`run_config` of its configuration: episode ``e`` starts
from the world stream of :func:`episode_seed` ``(seed, e)``, ties between equal action
values are broken by the agent's stream of ``seed``.  Episodes run fused with the agent
(:func:`sarsalab.agents.fused.fit_twin`), one compiled call each, so that a run stops at
the first episode that reaches :data:`STEP_CAP` steps: that run is *diverged*, as is one
whose TD error stops being finite (the book's curves stop where alpha is too large).

Scale.  ``paper``: 100 runs per point, as the book, and each experiment at its book's
length (``--trials`` caps the episodes of every run: 9,000 for fig 10.1, 500 for 10.2, 50
for 12.10, 20 for 12.11 at the paper scale's 9,000).  ``quick``: 3 runs of at most 20
episodes, every alpha, for a look in seconds.  Fig 10.1 is one run whatever ``--runs``
(the book's figure is one run).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sarsalab.agents import Agent, Tiles
from sarsalab.agents.fused import fit_twin
from sarsalab.experiments import scales
from sarsalab.experiments.chapter2 import run_seed
from sarsalab.validation import ConfigError, check_choice

__all__ = [
    "CONFIG_VERSION",
    "ENV_ID",
    "EXPERIMENTS",
    "GRID",
    "HASHED_SIZE",
    "HIGH",
    "LOW",
    "N_TILINGS",
    "SCALES",
    "STEP_CAP",
    "TILES",
    "TRACES",
    "CurveSpec",
    "Experiment",
    "agent_for",
    "cost",
    "cost_to_go",
    "episode_seed",
    "experiment_configs",
    "get_experiment",
    "grid_axes",
    "point_label",
    "resolve_scale",
    "run_config",
    "run_configuration",
    "run_seed",
    "scale_text",
]

ENV_ID = "MountainCar-v0"
N_TILINGS = 8
TILES = (8, 8)
#: the book's bounds: -1.2 <= x <= 0.5, -0.07 <= xdot <= 0.07 (section 10.1)
LOW = (-1.2, -0.07)
HIGH = (0.5, 0.07)
HASHED_SIZE = 4096
#: an episode that reaches this many steps ends its run as diverged
STEP_CAP = 100_000
#: fig 10.1's cost-to-go grid: positions x velocities over the book's bounds
GRID = (51, 51)
#: a figure's trace kinds: name -> (the agent's trace, clear the other actions' traces)
TRACES = {
    "accumulating": ("accumulating", False),
    "replacing": ("replacing", False),
    "replacing-clearing": ("replacing", True),
    "true-online": ("true-online", False),
}
SCALES = {"paper": {"runs": 100, "trials": 9000}, "quick": {"runs": 3, "trials": 20}}
CONFIG_VERSION = 1  # bump when a change to the code changes what a stored run means

#: the alphas (x number of tilings) of figs 12.10 and 12.11
_ALPHAS_12_10 = (0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8)
_ALPHAS_12_11 = (0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0)


@dataclass(frozen=True)
class CurveSpec:
    """One curve of a figure: a trace kind (:data:`TRACES`) and a lambda, at each of the
    figure's alphas (fig 10.2: one alpha per curve)."""

    label: str
    trace: str
    lam: float
    alphas: tuple[float, ...]


@dataclass(frozen=True)
class Experiment:
    """A figure of the book: its curves, how a run is measured and how long it lasts.

    ``kind`` is ``"cost-to-go"`` (fig 10.1: one run, the cost-to-go after the episodes in
    ``snapshots``), ``"learning-curve"`` (fig 10.2: steps per episode against episode) or
    ``"alpha-sweep"`` (figs 12.10, 12.11: a run's mean over its ``episodes`` episodes,
    against alpha); ``measure`` is ``"steps"`` or ``"reward"`` (-steps: gamma = 1, -1 a
    step); ``book`` what the book's figure shows, in words."""

    id: str
    title: str
    kind: str
    curves: tuple[CurveSpec, ...]
    episodes: int
    book: str
    measure: str = "steps"
    snapshots: tuple[int, ...] = ()
    step_cap: int = STEP_CAP

    def episodes_at(self, trials: int) -> int:
        """Episodes per run at a scale whose runs last at most ``trials`` episodes."""
        return min(self.episodes, trials)

    def snapshots_at(self, trials: int) -> tuple[int, ...]:
        """The cost-to-go snapshots of a run of :meth:`episodes_at` episodes: the book's
        that fit, and the run's last episode."""
        n = self.episodes_at(trials)
        return tuple(sorted({s for s in self.snapshots if s <= n} | {n})) if self.snapshots else ()


def _lam(x: float) -> str:
    return f"{x:g}".lstrip("0") if 0 < x < 1 else f"{x:g}"


EXPERIMENTS: dict[str, Experiment] = {
    e.id: e
    for e in (
        Experiment(
            "sb10.1",
            "mountain car: the cost-to-go -max_a q(s, a) during one run of one-step SARSA",
            "cost-to-go",
            (CurveSpec("alpha = 0.5/8", "accumulating", 0.0, (0.5,)),),
            9000,
            "Figure 10.1 (Example 10.1): the cost-to-go function learned during one run of "
            "semi-gradient SARSA with 8 tilings, epsilon = 0 and zero initial weights, shown "
            "at step 428 of the first episode and after episodes 12, 104, 1000 and 9000. "
            "The optimistic zero values make the car explore: at step 428 it has circled in "
            "the valley without finishing an episode. (Here: after episodes 1, 12, 104, "
            "1000 and 9000; not within episode 1.)",
            snapshots=(1, 12, 104, 1000, 9000),
        ),
        Experiment(
            "sb10.2",
            "mountain car: one-step semi-gradient SARSA, steps per episode, three step sizes",
            "learning-curve",
            tuple(
                CurveSpec(f"alpha = {a:g}/8", "accumulating", 0.0, (a,)) for a in (0.1, 0.2, 0.5)
            ),
            500,
            "Figure 10.2: learning curves of semi-gradient SARSA with tile coding on mountain "
            "car, steps per episode (log scale) averaged over 100 runs, for alpha = 0.1/8, "
            "0.2/8 and 0.5/8 over 500 episodes.",
        ),
        Experiment(
            "sb12.10",
            "mountain car: SARSA(lambda) with replacing traces, early performance against alpha",
            "alpha-sweep",
            tuple(
                CurveSpec(f"lambda = {_lam(lam)}", "replacing", lam, _ALPHAS_12_10)
                for lam in (0.0, 0.68, 0.84, 0.92, 0.96, 0.98, 0.99)
            ),
            50,
            "Figure 12.10: early performance of SARSA(lambda) with replacing traces, steps per "
            "episode averaged over the first 50 episodes and 100 runs, against alpha x number "
            "of tilings (8), one curve per lambda in {0, .68, .84, .92, .96, .98, .99} (the "
            "book's right panel, n-step SARSA, is not reproduced); intermediate lambdas do "
            "best and each curve stops where its alpha is too large.",
        ),
        Experiment(
            "sb12.11",
            "mountain car: SARSA(0.9) with four traces, early reward against alpha",
            "alpha-sweep",
            tuple(
                CurveSpec(name, name, 0.9, _ALPHAS_12_11)
                for name in ("true-online", "replacing", "replacing-clearing", "accumulating")
            ),
            20,
            "Figure 12.11: SARSA(lambda = 0.9) on mountain car with accumulating traces, "
            "replacing traces, replacing traces that clear the other actions' traces, and true "
            "online SARSA(lambda), reward per episode averaged over the first 20 episodes and "
            "100 runs, against alpha x number of tilings. True online SARSA(lambda) does "
            "better than SARSA(lambda) with accumulating or replacing traces; accumulating "
            "traces stop at the smallest alphas.",
            measure="reward",
        ),
    )
}


def get_experiment(eid: str) -> Experiment:
    """The experiment ``eid``, or a ConfigError listing the valid ids."""
    return EXPERIMENTS[check_choice("experiment", eid, EXPERIMENTS)]


# --------------------------------------------------------------------------------------------
# run configurations


def resolve_scale(
    scale: str = "paper", runs: int | None = None, trials: int | None = None
) -> tuple[int, int]:
    """``(runs, trials)`` for a scale name with optional overrides, validated: ``runs`` per
    point (per alpha of a curve), ``trials`` the most episodes of any run (each experiment
    stops at its book's count)."""
    return scales.resolve(SCALES, scale, runs=runs, length="trials", value=trials, low=1,
                          high=10**6)  # fmt: skip


def scale_text(scale: dict) -> str:
    """A scale dict in words (``sarsalab run``'s summary line)."""
    return (
        f"{scale['runs']} runs per point, at most {scale['trials']:,} episodes per run "
        "(each figure at most its book's count)"
    )


def run_configuration(
    curve: CurveSpec, alpha: float, *, episodes: int, seed: int, snapshots: tuple[int, ...] = (),
    step_cap: int = STEP_CAP,
) -> dict:  # fmt: skip
    """The full configuration of one run (everything that can change it; plain JSON)."""
    check_choice("trace", curve.trace, TRACES, "traces")
    trace, clear = TRACES[curve.trace]
    config = {
        "kind": "sb-mountain-car",
        "version": CONFIG_VERSION,
        "env": ENV_ID,
        "time_limit": None,
        "gamma": 1.0,
        "features": {
            "kind": "tiles",
            "n_tilings": N_TILINGS,
            "tiles": list(TILES),
            "low": list(LOW),
            "high": list(HIGH),
            "hashed_size": HASHED_SIZE,
        },
        "rule": "modified",
        "trace": trace,
        "clear_others": clear,
        "lam": float(curve.lam),
        "alpha": float(alpha),
        "eta": float(alpha) / N_TILINGS,
        "epsilon": 0.0,
        "initial_value": 0.0,
        "trace_floor": 0.0,
        "episodes": int(episodes),
        "step_cap": int(step_cap),
        "seed": int(seed),
    }
    if snapshots:
        config["snapshots"] = [int(s) for s in snapshots]
        config["grid"] = list(GRID)
    return config


def experiment_configs(
    exp: Experiment, *, runs: int, trials: int, base_seed: int = 0
) -> dict[str, list[dict]]:
    """Point label (``"<curve label> @ alpha"``) -> the configurations of its runs; run i
    has the seed :func:`run_seed` ``(base_seed, i)`` at every point (common random
    numbers).  Fig 10.1 is one run."""
    n = 1 if exp.kind == "cost-to-go" else runs
    episodes = exp.episodes_at(trials)
    snaps = exp.snapshots_at(trials)
    seeds = [run_seed(base_seed, i) for i in range(n)]
    return {
        point_label(c, a): [
            run_configuration(
                c, a, episodes=episodes, seed=s, snapshots=snaps, step_cap=exp.step_cap
            )  # fmt: skip
            for s in seeds
        ]
        for c in exp.curves
        for a in c.alphas
    }


def point_label(curve: CurveSpec, alpha: float) -> str:
    """The label of one point of a figure: a curve at one alpha."""
    return f"{curve.label} @ {alpha:g}"


def cost(config: dict) -> float:
    """A rough relative cost of a run (so the longest start first): about 150 steps an
    episode after a first one of about 1,000, more for the large alphas and lambdas that
    may run to the step cap, and the cost-to-go grids."""
    n = config["episodes"]
    base = 1000.0 + 150.0 * (n - 1)
    risk = config["alpha"] * (1.0 + 4.0 * config["lam"])
    if config["trace"] == "accumulating" and config["lam"] > 0:
        risk *= 4.0
    grids = len(config.get("snapshots", ())) * math.prod(config.get("grid", (0, 0)))
    return base * (1.0 + risk) + 3.0 * grids


# --------------------------------------------------------------------------------------------
# one run


def episode_seed(seed: int, episode: int) -> int:
    """The world seed of episode ``episode`` (0-based) of the run of ``seed``."""
    state = np.random.SeedSequence([int(seed), int(episode)]).generate_state(2, np.uint32)
    return int(state[0]) << 31 | int(state[1]) >> 1


def agent_for(config: dict) -> Agent:
    """The run's agent, before learning (weights 0, its stream seeded by ``seed``)."""
    f = config["features"]
    if f["kind"] != "tiles":
        raise ConfigError(f"features kind must be 'tiles', got {f['kind']!r}")
    features = Tiles(f["n_tilings"], f["tiles"], f["low"], f["high"], hashed_size=f["hashed_size"])
    return Agent(
        3,
        features,
        rule=config["rule"],
        trace=config["trace"],
        policy="epsilon-greedy",
        eta=config["eta"],
        lam=config["lam"],
        gamma=config["gamma"],
        epsilon=config["epsilon"],
        clear_others=config["clear_others"],
        trace_floor=config["trace_floor"],
        initial_value=config["initial_value"],
        seed=config["seed"],
    )


def grid_axes(grid: tuple[int, int] | list[int] = GRID) -> tuple[np.ndarray, np.ndarray]:
    """The positions and velocities of the cost-to-go grid (the book's bounds, ends
    included)."""
    return np.linspace(LOW[0], HIGH[0], grid[0]), np.linspace(LOW[1], HIGH[1], grid[1])


def cost_to_go(agent: Agent, grid: tuple[int, int] | list[int] = GRID) -> np.ndarray:
    """``-max_a q(x, xdot, a)`` over :func:`grid_axes`, shaped ``(positions,
    velocities)``.  (Looking up a tile never seen stores it in the index table; the table
    cannot fill, see the module docstring, so this changes no later value.)"""
    xs, vs = grid_axes(grid)
    out = np.empty((xs.size, vs.size))
    for i, x in enumerate(xs):
        for j, v in enumerate(vs):
            out[i, j] = -agent.values((x, v)).max()
    return out


def run_config(config: dict) -> dict:
    """Carry out one run (a top-level function, so worker processes can be given it):
    ``{"status": "ok" | "diverged", "result": {...}}`` with the steps of every episode
    done (``lengths``; a diverged run's last is the capped one, or missing when a TD error
    stopped being finite), ``diverged_episode`` (1-based; 0 if none), ``reason`` and, for
    fig 10.1, the cost-to-go after each snapshot episode (``cost_to_go``, shaped
    ``(snapshots, positions, velocities)``, and ``snapshot_episodes``)."""
    if config.get("kind") != "sb-mountain-car":
        raise ConfigError(f"not a Sutton & Barto mountain-car run: kind {config.get('kind')!r}")
    agent = agent_for(config)
    cap = int(config["step_cap"])
    snaps = set(config.get("snapshots", ()))
    lengths: list[int] = []
    grids: list[np.ndarray] = []
    at: list[int] = []
    reason = None
    diverged_at = 0
    for e in range(int(config["episodes"])):
        res = fit_twin(ENV_ID, agent, episodes=1, seed=episode_seed(config["seed"], e),
                       max_steps=cap)  # fmt: skip
        if res.diverged is not None:
            diverged_at, reason = e + 1, f"episode {e + 1}: {res.diverged}"
            break
        lengths.append(int(res.lengths[0]))
        if lengths[-1] >= cap:
            diverged_at, reason = e + 1, f"episode {e + 1} reached the step cap ({cap:,} steps)"
            break
        if e + 1 in snaps:
            grids.append(cost_to_go(agent, config["grid"]))
            at.append(e + 1)
    result = {
        "lengths": np.array(lengths, dtype=np.int64),
        "diverged_episode": diverged_at,
        "reason": reason,
    }
    if snaps:
        g = config["grid"]
        result["cost_to_go"] = np.array(grids, dtype=np.float64).reshape(len(grids), g[0], g[1])
        result["snapshot_episodes"] = np.array(at, dtype=np.int64)
    return {"status": "diverged" if diverged_at else "ok", "result": result}
