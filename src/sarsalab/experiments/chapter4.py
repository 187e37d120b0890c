"""Chapter 4's experiments (tables 4.1-4.9, figs. 4.2-4.15): which runs each needs, and one run.

A *run* is one robot trained from scratch: a plain JSON-able configuration (the world with
its crash test and sensor, every learning parameter, the trial count, the exploration
schedule, the seed) that :func:`run_config` turns into a compact result.  The store keys
runs by the hash of that configuration, so a run shared by several experiments (the
on-line Modified Q robot with eta = 2.0, lambda = 0.25 appears in table 4.2, fig. 4.3-4.5,
tables 4.6, 4.8, 4.9 and figs. 4.9-4.15) is trained once.

Evaluations (tables 4.6-4.9) and trajectory pictures (figs. 4.9-4.14) need no training of
their own: each names the training run(s) whose stored weights it uses, and the report
computes them from those weights (they are deterministic and take seconds).

Configurations state every parameter the thesis sets (room geometry, network, exploration
schedule) explicitly rather than through the world's and learner's defaults, so a stored
run always says what it was.

Scale.  ``paper``: one robot per (eta, lambda) cell, as the thesis, trained on its trial
counts (30,000 rooms; 50,000 with the damaged sensor), T falling from 0.05 to 0.01 over
the first 20,000 trials, success judged on the last 5,000 trials.  ``quick``: a tenth of
the trials with the schedule and the success window scaled in proportion.  ``trials``
overrides the length of a 30,000-trial run the same way (every count of the run scales by
trials / 30,000).  ``runs`` K gives K robots per cell, with seeds ``run_seed(base_seed,
i)``, the same for every cell so that all robots of a comparison see the same rooms.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sarsalab import criteria
from sarsalab.criteria import ABOVE
from sarsalab.experiments import scales
from sarsalab.experiments.chapter2 import run_seed
from sarsalab.experiments.readings import (  # noqa: F401 (importable from here as before)
    ANGLE_CODINGS,
    ANGLE_DEFAULT,
    CENTRE_RANGES,
    CRASH_DEFAULT,
    CRASH_MODES,
    CRASH_RADIUS_DEFAULT,
    GRADIENT_TIMINGS,
    LEARNER_READINGS,
    LEGACY,
    OPTIONAL,
    READING_OPTIONS,
    READINGS,
    SAME_AS_CLAMPED_WHEN_NORMAL,
    TURN_ORDERS,
    split_readings,
    world_readings,
)
from sarsalab.validation import check_choice

__all__ = [
    "BLOCK",
    "CONTOUR_LEVELS",
    "ETAS",
    "EXPERIMENTS",
    "LAMBDAS",
    "RULES",
    "SCALES",
    "SUCCESS",
    "EvalSpec",
    "Experiment",
    "Picture",
    "RunSpec",
    "compact_result",
    "cost",
    "experiment_configs",
    "get_experiment",
    "make_controller",
    "resolve_scale",
    "run_config",
    "run_config_for",
    "run_seed",
    "scaled",
]

CONFIG_VERSION = 1  # bump when a change to the code changes what a stored run means

ETAS = (0.1, 0.5, 1.0, 2.0, 3.0, 4.0)
LAMBDAS = (0.0, 0.25, 0.5, 0.75, 0.85, 1.0)
RULES = ("standard", "q-lambda", "modified")
#: the thesis's counts, which every scale divides in proportion
THESIS_TRIALS = 30_000
THESIS_DAMAGED_TRIALS = 50_000
THESIS_T_TRIALS = 20_000
THESIS_WINDOW = 5_000
#: table 4.9's time-out of the catcher's trials (section 4.4.4)
CATCHER_MAX_STEPS = 500
THESIS_UPDATES_MARK = 1_000_000  # fig. 4.4: contours after one million updates

SCALES = {"paper": {"runs": 1, "trials": THESIS_TRIALS}, "quick": {"runs": 1, "trials": 3_000}}
BLOCK = 100  # trials per stored block of the training curve
SUCCESS = 0.98  # a robot is successful when its mean payoff over the window exceeds this
#: the thesis's contour levels of the final payoff: they start at 0.95 (fig. 4.4: 'the
#: lowest contour plotted'); chapter 5 draws figs. 5.5 and 5.7 at them too
CONTOUR_LEVELS = (0.95, 0.96, 0.97, 0.98, 0.99, 1.0001)

#: the best controller of section 4.4.3 and the '+' of the contour plots (reading: the
#: thesis does not print where its + is; this is the cell it singles out everywhere else)
BEST = (2.0, 0.25)

#: the shipped rooms (sarsalab/data/rooms) of fig. 4.11 (hand-built, one of them a concave
#: enclosure as in its bottom right) and fig. 4.12 bottom (concave obstacles)
HAND_BUILT = ("corridor", "cluttered", "enclosure")
CONCAVE = ("enclosure", "u-trap")

#: room geometry of appendix A.2.1, stated in every configuration
TRAINING_ROOM = {"size": 40.0, "gap": 2.0, "r_max": 5.0, "r_min": 2.5, "n_obstacles": 4}
#: network and exploration of section 4.3, stated in every configuration.  Pinned here, not
#: read from the learner records' defaults (which are the same today): a stored run means
#: the thesis's set-up, so a changed library default must not change which runs a table
#: names (tests/test_params.py checks that the two agree now)
NETWORK = {"hidden": 3, "architecture": "separate", "init_scale": 0.1}
EXPLORATION = {"t_start": 0.05, "t_end": 0.01}


# --------------------------------------------------------------------------------------------
# specifications


@dataclass(frozen=True)
class RunSpec:
    """One training run (one robot per seed): a rule, an update method and a cell."""

    label: str
    group: str  # the table row / contour plot it belongs to
    rule: str
    method: str  # "online" | "replay"
    eta: float
    lam: float
    damaged: bool = False
    corrected: bool = False
    gamma: float = 0.99
    thesis_trials: int = THESIS_TRIALS


@dataclass(frozen=True)
class EvalSpec:
    """An evaluation of a trained controller on new rooms (tables 4.6-4.9).

    Every combination of ``max_steps`` x ``temperatures`` x ``target_speeds`` is one row;
    ``target_speeds`` is set for the catcher (table 4.9), whose trials time out at
    ``max_steps``."""

    run: str  # label of the training run whose weights are evaluated
    world: str = "training"  # "training" | "circles"
    max_steps: tuple[int, ...] = (200,)
    temperatures: tuple[float, ...] = (0.0, 0.01)
    target_speeds: tuple[float, ...] | None = None
    n_rooms: int = 1000


@dataclass(frozen=True)
class Picture:
    """One trajectory picture (one PNG): a controller in one room, from one or more starts."""

    name: str  # file-name suffix
    title: str
    run: str  # label of the controller's training run
    world: str = "training"  # "training" | "circles" | "big" | "file"
    rooms: tuple[str, ...] = ()  # for world "file": built-in room names (one PNG each)
    before: bool = False  # the initial weights of that run instead of the trained ones
    starts: int = 1
    target_speed: float | None = None  # catcher (fig. 4.14)
    room_index: int = 0  # which generated room; equal indices give the same room
    max_steps: int = 200
    #: take the first room from room_index on (of 50) whose first path lasts at least this
    #: many steps (the longest if none does), so that a catcher picture shows a chase
    min_steps: int = 0


@dataclass(frozen=True)
class Experiment:
    """A thesis table or figure: its training runs and what the thesis reports.

    kind: ``grid`` (success tables and contour plots over the 36 (eta, lambda) cells, one
    group per rule or sensor), ``curves`` (training curves of a few runs), ``evaluation``
    (tables 4.6-4.9 from stored weights) or ``pictures`` (trajectories from stored weights).
    ``thesis_table`` holds the thesis's numbers row by row, in ``thesis_columns`` order.
    """

    id: str
    title: str
    kind: str
    runs: tuple[RunSpec, ...]
    thesis: str
    groups: tuple[str, ...] = ()
    thesis_columns: tuple[str, ...] = ()
    thesis_table: tuple[tuple, ...] = ()
    evaluation: EvalSpec | None = None
    pictures: tuple[Picture, ...] = ()
    marked: tuple[float, float] = BEST
    contours: bool = False  # grid: draw the final-payoff contours
    curves_by_updates: bool = False  # grid/curves: curves against updates as well
    after_updates: int | None = None  # contours of the payoff after this many updates
    #: (group, robots above 0.95 after ``after_updates`` updates) as the thesis counts them
    thesis_after: tuple[tuple[str, int], ...] = ()
    #: curves: run labels per panel (a payoff and a steps panel each); empty: one panel per
    #: run with its payoff and (dashed) steps, as the thesis draws its training curves
    panels: tuple[tuple[str, ...], ...] = field(default=())
    #: run labels whose greedy action against the true goal angle the report gives
    #: (:mod:`sarsalab.report.policy`; fig. 4.10's "keep the goal slightly to the left")
    policy_runs: tuple[str, ...] = ()

    def run(self, label: str) -> RunSpec:
        for r in self.runs:
            if r.label == label:
                return r
        raise KeyError(label)

    def group_runs(self, group: str) -> tuple[RunSpec, ...]:
        return tuple(r for r in self.runs if r.group == group)


def _cell_label(group: str, eta: float, lam: float) -> str:
    return f"{group} eta={eta:g} lambda={lam:g}"


def _grid(method: str, groups: dict[str, dict], trials: int) -> tuple[RunSpec, ...]:
    """The 36 (eta, lambda) cells for each group (group name -> RunSpec options)."""
    return tuple(
        RunSpec(_cell_label(g, eta, lam), g, method=method, eta=eta, lam=lam,
                thesis_trials=opts.pop("trials", trials), **opts)
        for g, o in groups.items()
        for eta in ETAS
        for lam in LAMBDAS
        for opts in [dict(o)]
    )  # fmt: skip


def _rules_grid(method: str, damaged: bool, trials: int) -> tuple[RunSpec, ...]:
    return _grid(method, {r: {"rule": r, "damaged": damaged} for r in RULES}, trials)


SUCCESS_COLUMNS = (
    "successful robots (from 36)",
    "updates taken (millions)",
    "trial length (steps)",
)

BEST_NORMAL = RunSpec("normal", "normal", "modified", "online", *BEST)
BEST_DAMAGED = RunSpec(
    "damaged", "damaged", "modified", "online", *BEST, damaged=True,
    thesis_trials=THESIS_DAMAGED_TRIALS,
)  # fmt: skip

EVAL_COLUMNS = ("max steps", "T", "average payoff", "goal", "crash", "timed-out")

_REPLAY = _rules_grid("replay", False, THESIS_TRIALS)
_ONLINE = _rules_grid("online", False, THESIS_TRIALS)
_REPLAY_DAMAGED = _rules_grid("replay", True, THESIS_DAMAGED_TRIALS)
_ONLINE_DAMAGED = _rules_grid("online", True, THESIS_DAMAGED_TRIALS)
_CORRECTED = _grid(
    "online",
    {
        "normal": {"rule": "modified", "corrected": True},
        "damaged": {"rule": "modified", "corrected": True, "damaged": True,
                    "trials": THESIS_DAMAGED_TRIALS},
    },
    THESIS_TRIALS,
)  # fmt: skip
_FIG45 = tuple(r for r in _ONLINE if r.rule in ("modified", "q-lambda") and r.eta == 2.0)


def _grid_experiment(eid: str, title: str, runs, thesis: str, table=None, **kw) -> Experiment:
    groups = tuple(dict.fromkeys(r.group for r in runs))
    return Experiment(
        eid, title, "grid", runs, thesis, groups=groups,
        thesis_columns=SUCCESS_COLUMNS if table else (),
        thesis_table=tuple(table or ()), **kw,
    )  # fmt: skip


_T41 = (("standard", 22, 3.1, 53.1), ("q-lambda", 24, 2.1, 38.9), ("modified", 26, 1.3, 33.6))
_T42 = (("standard", 23, 3.1, 45.9), ("q-lambda", 26, 2.1, 36.1), ("modified", 28, 1.1, 30.5))
_T43 = (("standard", 0, None, None), ("q-lambda", 4, 3.1, 45.6), ("modified", 1, 2.8, 46.3))
_T44 = (("standard", 7, 4.9, 49.7), ("q-lambda", 9, 3.7, 45.7), ("modified", 11, 2.4, 46.1))
_T45 = (("normal", 27, 1.2, 31.1), ("damaged", 16, 2.4, 48.7))
_T46 = (
    (100, 0.0, 0.996, 991, 5, 4), (100, 0.01, 0.988, 972, 12, 16),
    (200, 0.0, 0.996, 991, 5, 4), (200, 0.01, 0.992, 988, 12, 0),
    (500, 0.0, 0.996, 991, 5, 4), (500, 0.01, 0.992, 988, 12, 0),
)  # fmt: skip
_T47 = (
    (100, 0.0, 0.984, 962, 5, 23), (100, 0.01, 0.981, 960, 9, 21),
    (200, 0.0, 0.991, 980, 5, 15), (200, 0.01, 0.993, 989, 9, 2),
    (500, 0.0, 0.991, 980, 5, 15), (500, 0.01, 0.993, 990, 9, 1),
)  # fmt: skip
_T48 = ((200, 0.0, 0.990, 985, 13, 2), (200, 0.01, 0.981, 969, 26, 5))
_T49 = ((1.0, 0.978, 963, 37, 0), (0.9, 0.981, 970, 30, 0), (0.7, 0.985, 974, 24, 2),
        (0.5, 0.992, 984, 13, 3))  # fmt: skip

_CURVES_NOTE = (
    " Sample training curves (payoff and steps/200 per block of 100 trials) are drawn for "
    "the cell marked + (eta = 2.0, lambda = 0.25: the thesis does not say where its + is)."
)

EXPERIMENTS: dict[str, Experiment] = {
    e.id: e
    for e in (
        _grid_experiment(
            "table4.1",
            "backward replay: successful robots from 36 (eta, lambda)",
            _REPLAY,
            "Backward-replay: Modified Q gives the most successful robots (26 of 36) in the "
            "fewest updates (1.3 M) with the shortest trials (33.6 steps); Q(lambda) second, "
            "standard Q just behind.",
            _T41,
        ),
        _grid_experiment(
            "fig4.2",
            "backward replay: final payoff over (eta, lambda), 30,000 trials",
            _REPLAY,
            "Contours of the average payoff over the last 5,000 of 30,000 trials: the "
            "performance of all three rules is very good over a wide range of eta and lambda."
            + _CURVES_NOTE,
            _T41,
            contours=True,
        ),
        _grid_experiment(
            "table4.2",
            "on-line: successful robots from 36 (eta, lambda)",
            _ONLINE,
            "On-line updates give slightly more successful robots than backward replay, "
            "reaching the goal in fewer steps; Modified Q is best in all three columns, "
            "Q(lambda) second, standard Q just behind.",
            _T42,
        ),
        _grid_experiment(
            "fig4.3",
            "on-line: final payoff over (eta, lambda), 30,000 trials",
            _ONLINE,
            "The on-line contours are very similar to backward replay's (fig. 4.2)." + _CURVES_NOTE,
            _T42,
            contours=True,
        ),
        _grid_experiment(
            "fig4.4",
            "on-line: curves against updates; payoff after 1 million updates",
            _ONLINE,
            "Against updates, Modified Q has converged in well under a million updates, "
            "Q(lambda) takes over 2 million and standard Q 4 million. After 1 million "
            "updates no standard-Q robot averages over 0.95 (its plot is blank) and only 14 "
            "Q(lambda) robots do, at lambda = 0.75 and 0.85.",
            _T42,
            curves_by_updates=True,
            after_updates=THESIS_UPDATES_MARK,
            thesis_after=(("standard", 0), ("q-lambda", 14)),
        ),
        Experiment(
            "fig4.5",
            "on-line Modified Q and Q(lambda), eta = 2.0, lambda varied",
            "curves",
            _FIG45,
            "The Q(lambda) curves change much more with lambda than Modified Q's: at low "
            "lambda they look like standard Q's, at high lambda like Modified Q's.",
            groups=("modified", "q-lambda"),
            panels=tuple(
                tuple(r.label for r in _FIG45 if r.group == g) for g in ("modified", "q-lambda")
            ),
        ),  # fmt: skip
        _grid_experiment(
            "table4.3",
            "backward replay, damaged sensor: successful robots (50,000 trials)",
            _REPLAY_DAMAGED,
            "With the damaged goal-angle sensor backward replay almost fails: standard Q has "
            "no successful robot, Q(lambda) 4 and Modified Q 1.",
            _T43,
        ),
        _grid_experiment(
            "fig4.6",
            "backward replay, damaged sensor: final payoff over (eta, lambda)",
            _REPLAY_DAMAGED,
            "Striking difference from fig. 4.2: very sensitive to eta and lambda; standard Q "
            "produces no truly successful robots." + _CURVES_NOTE,
            _T43,
            contours=True,
        ),
        _grid_experiment(
            "table4.4",
            "on-line, damaged sensor: successful robots (50,000 trials)",
            _ONLINE_DAMAGED,
            "On-line updates are far less sensitive than backward replay on the damaged "
            "sensor; Modified Q gives the most successful robots (11), then Q(lambda) (9) "
            "and standard Q (7).",
            _T44,
        ),
        _grid_experiment(
            "fig4.7",
            "on-line, damaged sensor: final payoff over (eta, lambda)",
            _ONLINE_DAMAGED,
            "Far less sensitivity to eta and lambda than backward replay (fig. 4.6); not as "
            "good as with the correct sensor (fig. 4.3)." + _CURVES_NOTE,
            _T44,
            contours=True,
        ),
        _grid_experiment(
            "table4.5",
            "on-line Modified Q with corrected output gradients",
            _CORRECTED,
            "Corrected gradients: no real difference with the normal sensor (27 successful); "
            "quite an improvement with the damaged one (16 against 11 in table 4.4), "
            "mainly at high eta.",
            _T45,
        ),
        _grid_experiment(
            "fig4.8",
            "corrected output gradients: final payoff over (eta, lambda)",
            _CORRECTED,
            "Contours for the normal (left) and damaged (right) sensor; the improvement is "
            "where eta is high. (The thesis notes a particularly bad result at eta = 2.0, "
            "lambda = 0.75 with the damaged sensor.)",
            _T45,
            contours=True,
        ),
        Experiment(
            "table4.6",
            "the best controller on 1000 new rooms",
            "evaluation",
            (BEST_NORMAL,),
            "The on-line Modified Q robot (eta 2.0, lambda 0.25, 30,000 trials) reaches the "
            "goal in 991 of 1000 new rooms greedily; exploration only adds crashes; a robot "
            "that does not reach the goal within 100 steps never does (it loops).",
            thesis_columns=EVAL_COLUMNS,
            thesis_table=_T46,
            evaluation=EvalSpec("normal", max_steps=(100, 200, 500)),
        ),  # fmt: skip
        Experiment(
            "table4.7",
            "the damaged-sensor controller on 1000 new rooms",
            "evaluation",
            (BEST_DAMAGED,),
            "The damaged-sensor robot (on-line Modified Q, eta 2.0, lambda 0.25, 50,000 "
            "trials) does benefit from exploration and from longer trials; with exploration "
            "it reaches the goal about as often as the normal robot, in about 40 steps "
            "against 25.",
            thesis_columns=EVAL_COLUMNS,
            thesis_table=_T47,
            evaluation=EvalSpec("damaged", max_steps=(100, 200, 500)),
        ),  # fmt: skip
        Experiment(
            "table4.8",
            "the best controller in 1000 circle worlds",
            "evaluation",
            (BEST_NORMAL,),
            "Circle worlds (100 x 100, 29 circles, time-out 200): nearly as good as the "
            "training rooms; exploration does not help.",
            thesis_columns=EVAL_COLUMNS,
            thesis_table=_T48,
            evaluation=EvalSpec("normal", world="circles"),
        ),  # fmt: skip
        Experiment(
            "table4.9",
            "catcher and target robots, target speed varied",
            "evaluation",
            (BEST_NORMAL,),
            "The catcher (the best controller, goal = the target robot, which drives the "
            "same controller to goals of its own) catches the target in 963-984 of 1000 "
            "trials; slower targets are caught more often; the moving goal causes more "
            "crashes. Time-out 500 steps.",
            thesis_columns=("target speed", "average payoff", "caught", "crash", "timed-out"),
            thesis_table=_T49,
            evaluation=EvalSpec(
                "normal",
                max_steps=(CATCHER_MAX_STEPS,),
                temperatures=(0.0,),
                target_speeds=(1.0, 0.9, 0.7, 0.5),
            ),
        ),  # fmt: skip
        Experiment(
            "fig4.9",
            "a training room before and after training",
            "pictures",
            (BEST_NORMAL,),
            "A typical training room, on-line Modified Q with lambda 0.25 and eta 2.0: left "
            "before training, right after training on 30,000 rooms. The large cross marks "
            "the goal.",
            pictures=(
                Picture("before", "before training", "normal", before=True),
                Picture("after", "after 30,000 training rooms", "normal"),
            ),
        ),
        Experiment(
            "fig4.10",
            "the same room: correct against damaged goal-angle sensor",
            "pictures",
            (BEST_NORMAL, BEST_DAMAGED),
            "The robot with the correct angle input turns around and finds the gap between "
            "the obstacles; the damaged-sensor robot takes the long way round, keeping the "
            "goal on its left.",
            pictures=(
                Picture("normal", "correct goal-angle sensor", "normal", room_index=1),
                Picture("damaged", "damaged goal-angle sensor", "damaged", room_index=1),
            ),
            policy_runs=("normal", "damaged"),
        ),
        Experiment(
            "fig4.11",
            "hand-built rooms, many starts",
            "pictures",
            (BEST_NORMAL,),
            "The robot copes with most hand-built layouts with surprising ease, including a "
            "concave enclosure; from one start in one room it loops and never finds the "
            "entrance leading to the goal. No training on these rooms.",
            pictures=(
                Picture(
                    "hand-built",
                    "hand-built room",
                    "normal",
                    world="file",
                    rooms=HAND_BUILT,
                    starts=6,
                ),
            ),
        ),  # fmt: skip
        Experiment(
            "fig4.12",
            "bigger, denser rooms and concave obstacles",
            "pictures",
            (BEST_NORMAL,),
            "Top: rooms with 2.5 times the perimeter and more obstacles give no trouble. "
            "Bottom: trained only on convex obstacles the robot copes with some concave "
            "situations but loops in concave corners from some starts.",
            pictures=(
                Picture(
                    "big-0",
                    "big room (2.5 x perimeter)",
                    "normal",
                    world="big",
                    starts=4,
                    max_steps=500,
                ),
                Picture(
                    "big-1",
                    "big room (2.5 x perimeter)",
                    "normal",
                    world="big",
                    starts=4,
                    room_index=1,
                    max_steps=500,
                ),
                Picture(
                    "concave",
                    "concave obstacles",
                    "normal",
                    world="file",
                    rooms=CONCAVE,
                    starts=6,
                ),
            ),
        ),  # fmt: skip
        Experiment(
            "fig4.13",
            "a circle world",
            "pictures",
            (BEST_NORMAL,),
            "Randomly placed circular obstacles in a room with 2.5 times the perimeter of "
            "the training rooms.",
            pictures=(
                Picture(
                    "circles", "circle world", "normal", world="circles", starts=4, max_steps=500
                ),
            ),
        ),  # fmt: skip
        Experiment(
            "fig4.14",
            "catcher and target trajectories",
            "pictures",
            (BEST_NORMAL,),
            "+++ the target robot, xxx the catcher. Left: the target at half the catcher's "
            "speed. Right: at 9/10 of its speed. The target gets a new goal on each arrival "
            "(several goal crosses).",
            pictures=(
                Picture(
                    "speed-0.5",
                    "target at 0.5 of the catcher's speed",
                    "normal",
                    target_speed=0.5,
                    max_steps=500,
                    min_steps=40,
                ),
                Picture(
                    "speed-0.9",
                    "target at 0.9 of the catcher's speed",
                    "normal",
                    target_speed=0.9,
                    room_index=1,
                    max_steps=500,
                    min_steps=40,
                ),
            ),
        ),  # fmt: skip
        Experiment(
            "fig4.15",
            "the discount factor: gamma = 1 against gamma = 0.99",
            "curves",
            (
                RunSpec("gamma=0.99", "gamma=0.99", "modified", "online", *BEST),
                RunSpec("gamma=1", "gamma=1", "modified", "online", *BEST, gamma=1.0),
            ),
            "On-line Modified Q, eta 2.0, lambda 0.25: the undiscounted robot does "
            "considerably worse, especially in the number of steps per trial.",
            groups=("gamma=0.99", "gamma=1"),
        ),  # fmt: skip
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
    """``(runs, trials)`` for a scale name with optional overrides, validated.

    ``runs``: robots per (eta, lambda) cell; ``trials``: the length of a run the thesis
    trains for 30,000 trials (every other count of a run scales in proportion)."""
    return scales.resolve(SCALES, scale, runs=runs, length="trials", value=trials, low=10,
                          high=10**7)  # fmt: skip


def scaled(count: int, trials: int) -> int:
    """A thesis count (trials, schedule length, window, updates) at a scale whose
    30,000-trial run lasts ``trials`` trials."""
    return max(1, round(count * trials / THESIS_TRIALS))


def run_config_for(spec: RunSpec, *, trials: int, seed: int, **readings) -> dict:
    """The full configuration of one run of ``spec`` (everything that can change it), with
    the readings (keywords of :data:`READINGS`)."""
    takes_gradient = spec.method == "online" and not spec.corrected
    world_r, params_r = split_readings(world_readings(**readings), damaged=spec.damaged,
                                       learner=takes_gradient)  # fmt: skip
    n = scaled(spec.thesis_trials, trials)
    world = {
        "kind": "training",
        **world_r,
        "damaged": bool(spec.damaged),
        "max_steps": 200,
        "jump": False,
        **TRAINING_ROOM,
    }
    params = {
        "rule": spec.rule,
        "method": spec.method,
        "eta": float(spec.eta),
        "lam": float(spec.lam),
        "gamma": float(spec.gamma),
        **NETWORK,
        **EXPLORATION,
        "t_trials": scaled(THESIS_T_TRIALS, trials),
        "corrected": bool(spec.corrected),
        **params_r,
    }
    return {
        "kind": "robot",
        "version": CONFIG_VERSION,
        "world": world,
        "params": params,
        "n_trials": n,
        "seed": int(seed),
        "block": BLOCK,
        "window": min(n, scaled(THESIS_WINDOW, trials)),
    }


def experiment_configs(
    exp: Experiment,
    *,
    runs: int,
    trials: int,
    base_seed: int = 0,
    **readings,
) -> dict[str, list[dict]]:
    """Run label -> the configurations of its ``runs`` robots (seed i is the same for
    every label) with the readings (keywords of :data:`READINGS`)."""
    seeds = [run_seed(base_seed, i) for i in range(runs)]
    return {r.label: [run_config_for(r, trials=trials, seed=s, **readings) for s in seeds]
            for r in exp.runs}  # fmt: skip


def cost(config: dict) -> float:
    """Relative run time, so the longest runs start first: trials x rough steps per trial
    (longer with the damaged sensor, standard Q or gamma = 1), times the work per step
    (backward replay passes every step twice; Q(lambda) keeps an extra gradient; corrected
    gradients add a forward pass)."""
    p, w = config["params"], config["world"]
    steps = 60.0 * (1.4 if w["damaged"] else 1.0) * (1.3 if p["gamma"] >= 1.0 else 1.0)
    steps *= {"standard": 1.3, "q-lambda": 1.1}.get(p["rule"], 1.0)
    work = (1.6 if p["method"] == "replay" else 1.0) * (1.3 if p["corrected"] else 1.0)
    work *= 1.15 if p["rule"] == "q-lambda" else 1.0
    return config["n_trials"] * steps * work


# --------------------------------------------------------------------------------------------
# one run


def make_controller(config: dict):
    """``(RobotWorld, MLPParams)`` of a stored configuration."""
    from sarsalab.envs.robot import RobotWorld
    from sarsalab.learners.connectionist import MLPParams

    return RobotWorld.from_dict(config["world"]), MLPParams(**config["params"])


def _block_sums(x: np.ndarray, block: int) -> np.ndarray:
    starts = np.arange(0, len(x), block)
    return np.add.reduceat(x, starts) if len(x) else np.zeros(0, x.dtype)


def compact_result(res, *, block: int, window: int) -> dict:
    """The stored part of a ``RobotTrainResult``: per-block curves, final weights, scalars.

    Per block of ``block`` trials (the last block may be shorter): ``block_payoff`` and
    ``block_steps`` (float32 means), ``block_updates`` (int64, cumulative at the block's
    end), ``block_goal``/``block_crash``/``block_timeout`` (uint8 counts, uint16 if blocks
    are larger than 255).  Scalars over the last ``window`` trials done: ``mean_payoff``,
    ``mean_steps``, ``window_goal``/``window_crash``/``window_timeout``; ``successful`` is
    mean_payoff > 0.98 (and the run did not diverge).

    No timing is kept here (the store's ``wall_time`` has it): a result is a pure function of
    its configuration, the same byte for byte whichever executor ran it."""
    from sarsalab.envs.robot import CRASH, GOAL, TIMEOUT

    n = int(res.trials_done)
    payoff = np.asarray(res.payoff[:n], dtype=np.float64)
    steps = np.asarray(res.steps[:n], dtype=np.float64)
    outcome = np.asarray(res.outcome[:n])
    updates = np.asarray(res.updates[:n], dtype=np.int64)
    counts = np.diff(np.append(np.arange(0, n, block), n))
    ends = np.minimum(np.arange(block, n + block, block), n) - 1
    ctype = np.uint8 if block <= 255 else np.uint16
    out = {
        "block_payoff": (_block_sums(payoff, block) / counts).astype(np.float32),
        "block_steps": (_block_sums(steps, block) / counts).astype(np.float32),
        "block_updates": updates[ends] if n else np.zeros(0, np.int64),
    }
    for name, code in (("goal", GOAL), ("crash", CRASH), ("timeout", TIMEOUT)):
        out[f"block_{name}"] = _block_sums((outcome == code).astype(np.int64), block).astype(ctype)
    out["weights"] = np.asarray(res.weights, dtype=np.float64)
    w = min(int(window), n)
    tail = slice(n - w, n)
    # exact means, compared exactly (sarsalab.criteria): the same on every processor
    mean_payoff = criteria.mean(payoff[tail])
    ok = res.status == "ok" and np.isfinite(mean_payoff)
    out.update(
        {
            "trials_done": n,
            "window": w,
            "mean_payoff": mean_payoff if np.isfinite(mean_payoff) else None,
            "mean_steps": criteria.mean(steps[tail]) if w else None,
            "window_goal": int((outcome[tail] == GOAL).sum()),
            "window_crash": int((outcome[tail] == CRASH).sum()),
            "window_timeout": int((outcome[tail] == TIMEOUT).sum()),
            "updates": int(updates[-1]) if n else 0,
            "successful": bool(ok and criteria.mean_meets(payoff[tail], ABOVE, SUCCESS)),
            "status": "ok" if res.status == "ok" else "diverged",
        }
    )
    return out


def run_config(config: dict) -> dict:
    """Carry out one run (a top-level function, so worker processes can be given it)."""
    from sarsalab.learners.connectionist import train_robot

    world, params = make_controller(config)
    res = train_robot(world, params, n_trials=config["n_trials"], seed=config["seed"])
    result = compact_result(res, block=config["block"], window=config["window"])
    return {"status": result["status"], "result": result}
