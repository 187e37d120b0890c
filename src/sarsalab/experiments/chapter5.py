"""Chapter 5's experiments (fig. 5.4, table 5.1, figs. 5.5-5.7) and the remedies of 5.5.1.

Same shape as :mod:`sarsalab.experiments.chapter4` (EXPERIMENTS, get_experiment,
resolve_scale, experiment_configs, run_config, cost), whose scale rules, seeds
(``run_seed``), room geometry, exploration schedule and ``compact_result`` are reused.

A run is one of:

``kind "robot-ac"``
    a chapter-5 learner (:mod:`sarsalab.learners.actor_critic`): the world (with its
    ``task``, steering or vector) and every :class:`ACParams` field written out, so a
    stored run says what it was.
``kind "robot"``
    chapter 4's on-line Modified Q with its six fixed actions (the reference of the vector
    task: its actions are the discrete subset {-15, 0, +15 deg} x {d, 0} of the vector
    task's range).  The configuration is *exactly* chapter 4's
    (:func:`sarsalab.experiments.chapter4.run_config_for`), so these are table 4.2's stored
    runs and are not trained again.
``kind "robot-fixed"``
    Modified Q with the three steering actions at speed d (fig. 5.4's Q-learner, the
    reference of the steering task): chapter 4's on-line learner in a steering
    ``RobotWorld``, whose ``n_actions`` are the three forward moves 0-2.

Groups whose learner option is missing (the restart remedy, while ACParams has no
``restart`` field) are treated the same way.

Readings (the thesis does not say): the success threshold (0.98 over the last 5,000
trials) and the 36 cells are chapter 4's; the '+' of fig. 5.7 is the cell the thesis names
(eta 2.0, lambda 0.25), that of figs. 5.4 and the remedies the same cell, that of fig. 5.5
the best vector-AHC cell (the thesis's curve is 'one of the few' that rise) and that of
fig. 5.6 the best cell at another eta; the lower contour levels of figs. 5.4 and 5.6 are
not printed (text extraction) and are taken as :data:`LOW_LEVELS`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from sarsalab.experiments import chapter4 as ch4
from sarsalab.experiments.chapter4 import (
    BEST,
    BLOCK,
    CONTOUR_LEVELS,
    ETAS,
    EXPLORATION,
    LAMBDAS,
    SCALES,
    SUCCESS,
    SUCCESS_COLUMNS,
    THESIS_T_TRIALS,
    THESIS_TRIALS,
    THESIS_WINDOW,
    TRAINING_ROOM,
    compact_result,
    resolve_scale,
    run_seed,
    scaled,
)
from sarsalab.experiments.readings import split_readings, world_readings
from sarsalab.validation import ConfigError, check_choice

__all__ = [
    "BLOCK",
    "CONTOUR_LEVELS",
    "ETAS",
    "EXPERIMENTS",
    "FIXED",
    "FIXED3",
    "LAMBDAS",
    "LOW_LEVELS",
    "SCALES",
    "SELECTION_BLOCK",
    "SUCCESS",
    "AC_DEFAULTS",
    "Experiment5",
    "RunSpec5",
    "cost",
    "experiment_configs",
    "get_experiment",
    "policy_fields",
    "resolve_scale",
    "run_config",
    "run_config_for",
    "run_seed",
    "scaled",
    "unavailable",
]

CONFIG_VERSION = 1  # bump when a change to the code changes what a stored run means

STEERING_LEARNERS = ("ahc", "srv", "q-ahc")
VECTOR_LEARNERS = ("vector-ahc", "separate-q-ahc", "combined-q-ahc", "grouped-q-ahc")
FIXED = "modified-q"  # chapter 4's six fixed actions (vector task's reference)
FIXED3 = "modified-q3"  # three steering actions at speed d (steering task's reference)
FIXED_LEARNERS = (FIXED, FIXED3)

#: the 'considerably lower' levels of figs. 5.4 and 5.6 (reading: not printed; they span
#: the thesis's real-valued AHC plateau of about 0.88 up to Q-learning's 0.95)
LOW_LEVELS = (0.80, 0.84, 0.88, 0.91, 0.93, 0.95, 1.0001)
#: trials per block of the stored selection frequencies and element actions (thesis scale)
SELECTION_BLOCK = 1000

#: every ACParams option a run states (the thesis's values where it gives them: 3 hidden
#: units, eta_mu = eta_sigma = eta, 3 elements, 3 angle x 2 speed elements for combined,
#: boosted rates, chapter 4's exploration and initial weights; the sigma range and the
#: bounding are the learner's documented choices)
AC_DEFAULTS = {
    "gamma": 0.99,
    "hidden": 3,
    "elements": 3,
    "speed_elements": 2,
    "sigma_min": 0.02,
    "sigma_max": 0.5,
    "bound": "clip",
    "boosted": True,
    "init_scale": 0.1,
    **EXPLORATION,
    "spread": False,
    "partition": False,
    # the restart remedy (5.5.1; learners/actor_critic.py documents the rule): off, and the
    # learner's values when on
    "restart": False,
    "restart_after": 5000,
    "bonus": 0.1,
    "bonus_decay": 0.995,
}


# --------------------------------------------------------------------------------------------
# specifications


@dataclass(frozen=True)
class RunSpec5:
    """One training run of chapter 5: a learner on a task at one (eta, lambda) cell, with
    extra learner options (the remedies).  ``label``, ``group``, ``eta`` and ``lam`` are
    what the shared robot report reads (:class:`sarsalab.report.robot_runs.RobotRun`)."""

    label: str
    group: str
    learner: str
    eta: float
    lam: float
    options: tuple[tuple[str, object], ...] = ()
    gamma: float = 0.99
    thesis_trials: int = THESIS_TRIALS

    @property
    def task(self) -> str:
        return "steering" if self.learner in STEERING_LEARNERS + (FIXED3,) else "vector"


@dataclass(frozen=True)
class Experiment5:
    """A chapter-5 figure or table: a grid of groups (36 cells each); ``thesis_table`` rows
    are ``(group, successful, updates (millions), trial length)``, as the shared robot
    report reads them (:class:`sarsalab.report.robot_runs.RobotExperiment`).

    ``levels``: the contour levels (None: no contours); ``marked``: the '+' cell, or
    "best" / "best-other-eta" (chosen from the data, see the module docstring);
    ``compare``: (group, reference group) pairs for the remedies' verdicts;
    ``thesis_best``: group -> the best final payoff the thesis quotes (section 5.5.1)."""

    id: str
    title: str
    runs: tuple[RunSpec5, ...]
    thesis: str
    groups: tuple[str, ...] = ()
    thesis_columns: tuple[str, ...] = ()
    thesis_table: tuple[tuple, ...] = ()
    levels: tuple[float, ...] | None = CONTOUR_LEVELS
    marked: tuple[float, float] | str = BEST
    compare: tuple[tuple[str, str], ...] = ()
    thesis_best: tuple[tuple[str, float], ...] = ()
    kind: str = "grid"

    def run(self, label: str) -> RunSpec5:
        for r in self.runs:
            if r.label == label:
                return r
        raise KeyError(label)

    def group_runs(self, group: str) -> tuple[RunSpec5, ...]:
        return tuple(r for r in self.runs if r.group == group)


def _grid(groups: dict[str, tuple[str, dict]]) -> tuple[RunSpec5, ...]:
    """The 36 cells of each group (group -> (learner, options))."""
    return tuple(
        RunSpec5(f"{g} eta={eta:g} lambda={lam:g}", g, learner, eta, lam,
                 tuple(sorted(opts.items())))
        for g, (learner, opts) in groups.items()
        for eta in ETAS
        for lam in LAMBDAS
    )  # fmt: skip


def _exp(eid, title, groups, thesis, table=(), **kw) -> Experiment5:
    runs = _grid(groups)
    return Experiment5(
        eid, title, runs, thesis, groups=tuple(groups),
        thesis_columns=SUCCESS_COLUMNS if table else (), thesis_table=tuple(table), **kw,
    )  # fmt: skip


_T51 = (
    ("vector-ahc", 3, 1.0, 30.8),
    ("separate-q-ahc", 10, 1.1, 30.8),
    ("combined-q-ahc", 5, 1.1, 31.3),
    ("grouped-q-ahc", 16, 1.1, 31.5),
)
_STEER = {FIXED3: (FIXED3, {}), "ahc": ("ahc", {}), "q-ahc": ("q-ahc", {})}
_VECTOR_Q = {g: (g, {}) for g in VECTOR_LEARNERS[1:]}
_POLICY_NOTE = (
    " Policy analysis: Q-AHC either selects one element almost exclusively (the others "
    "pushed to one end of the range) or its elements sit at opposite ends of the range and "
    "are selected between as a fixed-action Q-learner's."
)

#: the remedies of section 5.5.1: id -> (learner options, what the thesis says)
REMEDIES = {
    "spread": (
        {"spread": True},
        "Action function initialisation: the elements start in different parts of the "
        "action space (output bias). Tested on Combined Q-AHC, the systems learnt to select "
        "between action pairs rather than one pair, and reached a higher average payoff.",
    ),
    "restart": (
        {"restart": True},
        "Action function restarting: an element not selected as the greedy action for N "
        "successive steps is restarted elsewhere, with a decaying selection bonus on its "
        "Q-value (proposed, not tested in the thesis).",
    ),
    "partition": (
        {"partition": True},
        "Action range restrictions: each element confined to its own part of the range, "
        "like a fixed action set whose actions can shift within their regions (proposed, "
        "not tested in the thesis).",
    ),
}
#: (remedied learner, its reference) on each task
REMEDY_GROUPS = (("q-ahc", FIXED3), ("grouped-q-ahc", FIXED), ("combined-q-ahc", FIXED))


def _remedy(name: str) -> Experiment5:
    opts, text = REMEDIES[name]
    groups: dict[str, tuple[str, dict]] = {}
    compare = []
    for learner, ref in REMEDY_GROUPS:
        groups[f"{learner} {name}"] = (learner, opts)
        groups[learner] = (learner, {})
        groups[ref] = (ref, {})
        compare += [(f"{learner} {name}", ref), (f"{learner} {name}", learner)]
    return _exp(
        f"rem5.{name}",
        f"remedy '{name}' (5.5.1): Q-AHC with it against the fixed-action Modified Q",
        groups,
        text + " Each remedied Q-AHC is compared with the fixed-action Modified Q on the same "
        "task (steering: 3 steering actions at speed d; vector: chapter 4's 6 actions, the "
        "same runs as table 4.2) and with the plain Q-AHC (fig. 5.4, fig. 5.7 runs).",
        levels=LOW_LEVELS,
        compare=tuple(compare),
    )


EXPERIMENTS: dict[str, Experiment5] = {
    e.id: e
    for e in (
        _exp(
            "fig5.4",
            "steering only: Modified Q (3 actions) vs real-valued AHC vs Q-AHC (3 elements)",
            _STEER,
            "Average payoff over the last 5,000 of 30,000 trials, at contour levels far lower "
            "than chapter 4's: by far the best is Modified Q with a fixed action set; AHC "
            "does badly (its best robots reach about 0.88, Q-learning 0.95: section 5.5.1); "
            "Q-AHC, which could act exactly as the Q-learner, does not do better." + _POLICY_NOTE,
            levels=LOW_LEVELS,
            thesis_best=((FIXED3, 0.95), ("ahc", 0.88)),
        ),
        _exp(
            "table5.1",
            "vector actions: successful robots from 36 (eta, lambda)",
            {"vector-ahc": ("vector-ahc", {}), **_VECTOR_Q},
            "Successful robots (over 0.98 over the last 5,000 trials) of 36: vector AHC 3, "
            "separate Q-AHC 10, combined 5, grouped 16, all in about 1.0-1.1 million updates "
            "with trials of 30.8-31.5 steps.",
            _T51,
            levels=None,
        ),
        _exp(
            "fig5.5",
            "vector AHC: final payoff over (eta, lambda), chapter 4's contour levels",
            {"vector-ahc": ("vector-ahc", {})},
            "Vector AHC at chapter 4's contour levels: the example robot has a noisy start and "
            "rises at about 15,000 trials to a respectable level, but it is one of the few.",
            _T51[:1],
            marked="best",
        ),
        _exp(
            "fig5.6",
            "vector AHC: the same data at the lower contour levels",
            {"vector-ahc": ("vector-ahc", {})},
            "At the lower levels of fig. 5.4; the example at another eta is still rising "
            "slowly at the end. The steering-only Q-learning and Q-AHC robots did better over "
            "a wider range than vector AHC.",
            _T51[:1],
            levels=LOW_LEVELS,
            marked="best-other-eta",
        ),
        _exp(
            "fig5.7",
            "vector Q-AHC architectures: separate, combined, grouped",
            _VECTOR_Q,
            "Grouped Q-AHC works over the widest range, then separate, then combined; all beat "
            "vector AHC. Separate's elements end at the limits of the ranges; combined tends "
            "to select one pair at all times; grouped at lambda 0.25, eta 2.0 ends with the "
            "three vector actions (-theta, d), (+theta, d), (+theta, 0).",
            _T51[1:],
        ),
        _remedy("spread"),
        _remedy("restart"),
        _remedy("partition"),
    )
}


def get_experiment(eid: str) -> Experiment5:
    """The experiment ``eid``, or a ConfigError listing the valid ids."""
    return EXPERIMENTS[check_choice("experiment", eid, EXPERIMENTS)]


# --------------------------------------------------------------------------------------------
# availability


def _ac_fields() -> set[str]:
    from sarsalab.learners.actor_critic import ACParams

    return {f.name for f in fields(ACParams)}


def unavailable(spec: RunSpec5) -> str | None:
    """Why ``spec`` cannot be run with the learners as they are (None: it can)."""
    if spec.learner in FIXED_LEARNERS:
        return None
    missing = sorted({k for k, _ in spec.options} - _ac_fields())
    if missing:
        return f"the learner has no option {', '.join(missing)} (ACParams)"
    return None


# --------------------------------------------------------------------------------------------
# run configurations


def _world(task: str, readings: dict) -> dict:
    return {
        "kind": "training",
        **readings,
        "damaged": False,
        "max_steps": 200,
        "jump": False,
        **TRAINING_ROOM,
        "task": task,
    }


def run_config_for(spec: RunSpec5, *, trials: int, seed: int, **kw) -> dict:
    """The full configuration of one run of ``spec`` (everything that can change it), with
    the readings (keywords of :data:`sarsalab.experiments.readings.READINGS`; the learner's
    own, the gradient timing, applies to the Modified-Q references only)."""
    readings, _ = split_readings(world_readings(**kw), damaged=False, learner=False)
    if spec.learner == FIXED:
        return ch4.run_config_for(
            ch4.RunSpec(spec.label, spec.group, "modified", "online", spec.eta, spec.lam),
            trials=trials, seed=seed, **kw,
        )  # fmt: skip
    n = scaled(spec.thesis_trials, trials)
    common = {
        "n_trials": n,
        "seed": int(seed),
        "block": BLOCK,
        "window": min(n, scaled(THESIS_WINDOW, trials)),
    }
    if spec.learner == FIXED3:
        four = ch4.run_config_for(
            ch4.RunSpec(spec.label, spec.group, "modified", "online", spec.eta, spec.lam),
            trials=trials, seed=seed, **kw,
        )  # fmt: skip
        return {
            "kind": "robot-fixed",
            "version": CONFIG_VERSION,
            "learner": FIXED3,
            "world": _world("steering", readings),
            "params": four["params"],
            "actions": [0, 1, 2],  # chapter 4's moves 0-2: -15, 0, +15 deg at speed d
            **common,
        }
    params = {
        "learner": spec.learner,
        "eta": float(spec.eta),
        "lam": float(spec.lam),
        **AC_DEFAULTS,
        "gamma": float(spec.gamma),
        "t_trials": scaled(THESIS_T_TRIALS, trials),
        **dict(spec.options),
    }
    return {
        "kind": "robot-ac",
        "version": CONFIG_VERSION,
        "learner": spec.learner,
        "world": _world(spec.task, readings),
        "params": params,
        **common,
        "selection_block": scaled(SELECTION_BLOCK, trials),
    }


def experiment_configs(
    exp: Experiment5,
    *,
    runs: int,
    trials: int,
    base_seed: int = 0,
    include_unavailable: bool = False,
    **kw,
) -> dict[str, list[dict]]:
    """Run label -> the configurations of its ``runs`` robots (seed i is the same for
    every label) with the readings ``kw``; runs that :func:`unavailable` refuses are left
    out unless ``include_unavailable``."""
    seeds = [run_seed(base_seed, i) for i in range(runs)]
    return {
        r.label: [run_config_for(r, trials=trials, seed=s, **kw) for s in seeds]
        for r in exp.runs
        if include_unavailable or unavailable(r) is None
    }


def _n_nets(p: dict) -> int:
    k, ks = p.get("elements", 3), p.get("speed_elements", 2)
    return {
        "ahc": 3, "srv": 2, "q-ahc": 3 * k, "vector-ahc": 5, "separate-q-ahc": 6 * k,
        "combined-q-ahc": k * ks + 2 * (k + ks), "grouped-q-ahc": 5 * k,
    }[p["learner"]]  # fmt: skip


def cost(config: dict) -> float:
    """Relative run time (chapter 4's scale: its on-line Modified Q forwards 6 networks a
    step over about 60 steps a trial); a chapter-5 run forwards all its networks."""
    if config["kind"] == "robot":
        return ch4.cost(config)
    if config["kind"] == "robot-fixed":
        return config["n_trials"] * 60.0 * 0.5
    return config["n_trials"] * 60.0 * _n_nets(config["params"]) / 6.0


# --------------------------------------------------------------------------------------------
# one run


def _block_rows(x: np.ndarray, block: int) -> np.ndarray:
    """Row means of ``x`` (trials x k) per block of ``block`` trials (last may be partial)."""
    n = len(x)
    if not n:
        return np.zeros((0, x.shape[1]), np.float32)
    starts = np.arange(0, n, block)
    counts = np.diff(np.append(starts, n))[:, None]
    return (np.add.reduceat(np.asarray(x, np.float64), starts, axis=0) / counts).astype(np.float32)


def policy_fields(res, config: dict) -> dict:
    """The stored policy analysis of a chapter-5 run (``res`` an ACTrainResult):

    ``selection_blocks`` (blocks x options, float32): the fraction of steps on which each
    option (Q-value: an element, or for combined an angle-speed pair) was selected, per
    block of ``selection_block`` trials; ``window_selection`` (options): the same over the
    success window; ``action_blocks`` / ``sigma_blocks`` (blocks x elements, float32): each
    element's bounded mean action and sigma at the first state of each trial (world units:
    radians, distance), block means; ``mean_actions`` (elements): the mean action over the
    last 100 trials, and ``mean_action_fractions`` the same as a fraction of the
    component's range (0 = -15 deg / speed 0, 1 = +15 deg / speed d); ``element_component``
    and ``option_elements`` from the architecture; ``networks``."""
    from sarsalab.envs.robot import action_bounds

    n = int(res.trials_done)
    sel = np.asarray(res.selected[:n], dtype=np.float64)
    sb = int(config["selection_block"])
    arch = dict(res.architecture)
    # step-weighted block fractions (steps of the block on which each option was chosen)
    starts = np.arange(0, n, sb)
    if n:
        ssum = np.add.reduceat(sel, starts, axis=0)
        sel_blocks = (ssum / np.maximum(ssum.sum(1, keepdims=True), 1.0)).astype(np.float32)
    else:
        sel_blocks = np.zeros((0, sel.shape[1]), np.float32)
    w = min(int(config["window"]), n)
    wsum = sel[n - w : n].sum(0)
    lo, hi = action_bounds(config["world"]["task"])
    comp = np.asarray(arch["element_component"], dtype=np.int64)
    mean_actions = np.asarray(res.mean_actions, dtype=np.float64)
    fr = (mean_actions - lo[comp]) / (hi[comp] - lo[comp])
    return {
        "selection_block": sb,
        "selection_blocks": sel_blocks,
        "window_selection": [float(v) for v in wsum / max(float(wsum.sum()), 1.0)],
        "action_blocks": _block_rows(np.asarray(res.start_actions[:n]), sb),
        "sigma_blocks": _block_rows(np.asarray(res.start_sigmas[:n]), sb),
        "mean_actions": [None if not math.isfinite(v) else float(v) for v in mean_actions],
        "mean_action_fractions": [None if not math.isfinite(v) else float(v) for v in fr],
        "element_component": [int(c) for c in comp],
        "option_elements": [[int(e) for e in o] for o in arch["option_elements"]],
        "networks": int(arch["networks"]),
    }


def _run_ac(config: dict) -> dict:
    from sarsalab.envs.robot import RobotWorld
    from sarsalab.learners.actor_critic import ACParams, train_ac

    world = RobotWorld.from_dict(config["world"])
    params = ACParams(**config["params"])
    res = train_ac(world, params, n_trials=config["n_trials"], seed=config["seed"])
    result = compact_result(res, block=config["block"], window=config["window"])
    result.update(policy_fields(res, config))
    return {"status": result["status"], "result": result}


def _run_fixed3(config: dict) -> dict:
    """Chapter 4's on-line Modified Q on the steering task: a steering RobotWorld offers a
    Q-learner the three forward moves 0-2 (RobotWorld.n_actions), i.e. the actions
    ``config["actions"]``."""
    from sarsalab.envs.robot import RobotWorld
    from sarsalab.learners.connectionist import MLPParams, train_robot

    world = RobotWorld.from_dict(config["world"])
    if list(config["actions"]) != list(range(world.n_actions)):
        raise ConfigError(f"a steering Q-learner has the actions 0-2, not {config['actions']}")
    params = MLPParams(**config["params"])
    res = train_robot(world, params, n_trials=config["n_trials"], seed=config["seed"])
    result = compact_result(res, block=config["block"], window=config["window"])
    return {"status": result["status"], "result": result}


def run_config(config: dict) -> dict:
    """Carry out one run (a top-level function, so worker processes can be given it)."""
    kind = config.get("kind")
    if kind == "robot":
        return ch4.run_config(config)
    if kind == "robot-ac":
        return _run_ac(config)
    if kind == "robot-fixed":
        return _run_fixed3(config)
    raise ConfigError(f"not a chapter-5 run configuration (kind {kind!r})")
