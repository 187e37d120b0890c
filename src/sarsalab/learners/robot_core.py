"""What the robot learners of chapters 4 and 5 share: records, the exploration schedule,
the catcher, chunked runs, outcome counts and the trajectory driver.

Chapter 4's Q-learners (:mod:`sarsalab.learners.connectionist`) and chapter 5's
actor-critics (:mod:`sarsalab.learners.actor_critic`) differ in how they choose and learn
an action; everything around that lives here once, under public names.

Records (``typing.NamedTuple`` s of arrays, which numba passes into compiled loops without
reference counting; the world's own records are :class:`~sarsalab.envs.robot.World` and
:class:`~sarsalab.envs.robot.Body`)::

    Streams(rooms, agent, events)                    the random streams of a run or evaluation
    TrialLog(payoff, steps, outcome, updates, rooms) one row per training trial
    Target(world, body)                              the catcher's target robot (table 4.9)
    Outcomes(payoff, steps, outcome)                 one row per evaluation trial
    Recording(path, target_path, target_goals)       a trajectory, one row per step

Compiled helpers: :func:`temperature` (the schedule, constant within a trial),
:func:`select` (Boltzmann, or greedy at T = 0), :func:`log_trial_start` /
:func:`log_trial_end`, :func:`diverged`, and the catcher's :func:`place_target`,
:func:`begin_step`, :func:`target_moved`, :func:`record_pose`; :func:`start_pose` and
:func:`first_room` place a trajectory's robot.

The catcher (section 4.4.4, ``target_speed`` S): a target robot, driven by the same
controller, heads for its own goal (the room's goal first, then a new one from the events
stream whenever it arrives); its forward move is ``S d``; a target's crash leaves it where
it was.  Each step the catcher's goal is the target's position; the catcher moves first
(reaching the target is a catch), then the target; a target that moves to within the goal
radius of the catcher is caught too.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numba import njit

from sarsalab import _rng, criteria
from sarsalab.approx.mlp import all_within
from sarsalab.envs.robot import (
    AGENT,
    CRASH,
    EVAL_AGENT,
    EVAL_EVENTS,
    EVAL_ROOMS,
    EVENTS,
    FIXED,
    GOAL,
    M_GOAL_X,
    M_GOAL_Y,
    M_NCIRCS,
    M_NSEGS,
    M_NSTARTS,
    M_STARTS,
    META_LEN,
    OUTCOME_NAMES,
    ROOMS,
    RUNNING,
    TIMEOUT,
    W_D,
    W_GOAL_R,
    W_KIND,
    W_SIZE,
    Body,
    RobotWorld,
    World,
    final_payoff,
    free_place,
    generate_room,
    move,
    move_real,
    new_body,
    new_goal,
    room_polygons,
    world_of,
)
from sarsalab.policy import boltzmann, greedy
from sarsalab.validation import check_int, check_range

#: a run's status codes, as the compiled loops return them, and their names
OK, DIVERGED = 0, 1
STATUS_NAMES = ("ok", "diverged")
#: a weight beyond this saturates every unit it feeds for good (as the tabular guard)
BLOWUP = 1e15
#: trials per compiled call when a progress callback is given
CHUNK = 2000
_TWO_PI = 2.0 * math.pi


# --------------------------------------------------------------------------------------------
# records


class Streams(NamedTuple):
    """The random streams (uint64[2] each): ``rooms`` (rooms and start poses only, so every
    learner of a comparison sees the same rooms), ``agent`` (its choices), ``events``
    (in-trial world randomness: the jump, the catcher target's new goals)."""

    rooms: np.ndarray
    agent: np.ndarray
    events: np.ndarray


class TrialLog(NamedTuple):
    """Per training trial ``i``: ``payoff[i]`` the final payoff, ``steps[i]`` the length,
    ``outcome[i]`` GOAL / CRASH / TIMEOUT, ``updates[i]`` the updates so far at its end,
    ``rooms[i]`` the goal and start pose ``(goal_x, goal_y, x, y, heading)``."""

    payoff: np.ndarray
    steps: np.ndarray
    outcome: np.ndarray
    updates: np.ndarray
    rooms: np.ndarray


class Target(NamedTuple):
    """The catcher's target: a world sharing the room's obstacles, with its own ``wp``
    (its speed) and ``meta`` (its goal), and a body."""

    world: World
    body: Body


class Outcomes(NamedTuple):
    """Per evaluation trial: the final ``payoff``, the ``steps`` and the ``outcome``."""

    payoff: np.ndarray
    steps: np.ndarray
    outcome: np.ndarray


class Recording(NamedTuple):
    """A trajectory: the robot's poses ``path`` and the target's ``target_path``
    (``(max_steps + 1, 3)``), and the goal the target headed for ``target_goals``
    (``(max_steps + 1, 2)``), one row per step, the start and the end included."""

    path: np.ndarray
    target_path: np.ndarray
    target_goals: np.ndarray


def training_streams(seed: int) -> Streams:
    """ROOMS, AGENT and EVENTS of ``seed``."""
    return Streams(*(_rng.make_stream(seed, s) for s in (ROOMS, AGENT, EVENTS)))


def evaluation_streams(seed: int) -> Streams:
    """EVAL_ROOMS, EVAL_AGENT and EVAL_EVENTS of ``seed``: never a training run's draws."""
    return Streams(*(_rng.make_stream(seed, s) for s in (EVAL_ROOMS, EVAL_AGENT, EVAL_EVENTS)))


def new_log(n_trials: int) -> TrialLog:
    return TrialLog(
        np.zeros(n_trials),
        np.zeros(n_trials, dtype=np.int32),
        np.zeros(n_trials, dtype=np.uint8),
        np.zeros(n_trials, dtype=np.int64),
        np.zeros((n_trials, 5)),
    )


def new_outcomes(n: int) -> Outcomes:
    return Outcomes(np.zeros(n), np.zeros(n, dtype=np.int32), np.zeros(n, dtype=np.uint8))


def new_recording(max_steps: int) -> Recording:
    return Recording(np.zeros((max_steps + 1, 3)), np.zeros((max_steps + 1, 3)),
                     np.zeros((max_steps + 1, 2)))  # fmt: skip


def no_recording() -> Recording:
    """The arrays an episode that records nothing is given."""
    return Recording(np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 2)))


def target_for(world: World, target_speed: float | None) -> Target:
    """The catcher's target for ``world`` (its forward move ``target_speed`` times ``d``);
    for no catcher (``None``) a target that is never moved."""
    wp_t = world.wp.copy()
    if target_speed is not None:
        check_range("target_speed", target_speed, 0.0, 10.0)
        wp_t[W_D] = world.wp[W_D] * float(target_speed)
    twin = World(wp_t, np.zeros(META_LEN), world.segs, world.circs, world.bounds)
    return Target(twin, new_body())


def check_seed(seed: int) -> int:
    return check_int("seed", seed, 0, 2**63 - 1)


# --------------------------------------------------------------------------------------------
# compiled helpers


@njit(cache=True, inline="always", error_model="numpy")
def temperature(trial, t_start, t_end, t_trials):
    """T of trial ``trial`` (0-based): linear from t_start to t_end over t_trials trials."""
    if trial >= t_trials:
        return t_end
    return t_start + (t_end - t_start) * (trial / t_trials)


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def select(temp, q, rng, p, n):
    """Boltzmann at ``temp > 0`` (P ∝ exp(+Q/T)), else greedy with ties at random."""
    if temp > 0.0:
        return boltzmann(q, temp, rng, p, n)
    return greedy(q, rng, p, n)


@njit(cache=True, inline="always", error_model="numpy")
def log_trial_start(log, trial, world, body):
    """The room's goal and the start pose into ``log.rooms[trial]``."""
    row = log.rooms
    row[trial, 0] = world.meta[M_GOAL_X]
    row[trial, 1] = world.meta[M_GOAL_Y]
    row[trial, 2] = body.pose[0]
    row[trial, 3] = body.pose[1]
    row[trial, 4] = body.pose[2]


@njit(cache=True, inline="always", error_model="numpy")
def log_trial_end(log, trial, r, steps, outcome, updates):
    log.payoff[trial] = r
    log.steps[trial] = steps
    log.outcome[trial] = outcome
    log.updates[trial] = updates


@njit(cache=True, inline="always", error_model="numpy")
def diverged(ok, w):
    """A run diverges when an error stopped being finite (``not ok``) or a weight is not
    finite or beyond :data:`BLOWUP` (checked at the end of each trial: sigmoid units
    saturate rather than overflow, so a far too large eta shows as huge weights first)."""
    return not ok or not all_within(w, BLOWUP)


@njit(cache=True, inline="always", error_model="numpy")
def place_target(world, rng, target):
    """The catcher's target: a copy of the room whose goal is the room's, at a free place
    with a uniform heading (drawn from ``rng``, the rooms stream)."""
    meta = world.meta
    meta_t = target.world.meta
    for i in range(meta.shape[0]):
        meta_t[i] = meta[i]
    pose_t = target.body.pose
    free_place(target.world, rng, pose_t)
    pose_t[2] = _TWO_PI * _rng.uniform(rng)


@njit(cache=True, inline="always", error_model="numpy")
def record_pose(rec, t, body, target):
    for i in range(3):
        rec.path[t, i] = body.pose[i]
        rec.target_path[t, i] = target.body.pose[i]
    rec.target_goals[t, 0] = target.world.meta[M_GOAL_X]
    rec.target_goals[t, 1] = target.world.meta[M_GOAL_Y]


@njit(cache=True, inline="always", error_model="numpy")
def begin_step(world, body, target, catcher, record, rec, t):
    """Before step ``t`` of an episode: the catcher's goal is where the target is; with
    ``record`` the poses go to row ``t``."""
    if catcher:
        world.meta[M_GOAL_X] = target.body.pose[0]
        world.meta[M_GOAL_Y] = target.body.pose[1]
    if record:
        record_pose(rec, t, body, target)


@njit(cache=True, inline="always", error_model="numpy")
def target_moved(world, body, target, outcome, x_before, y_before, events):
    """After the target's move (``outcome``, from ``(x_before, y_before)``): at its goal it
    draws a new one (events stream), a crash puts it back; the catcher's goal follows it.
    Returns GOAL if the target is now within the goal radius of the catcher, else
    RUNNING."""
    pose_t = target.body.pose
    if outcome == GOAL:
        new_goal(target.world, events)
    elif outcome == CRASH:
        pose_t[0] = x_before
        pose_t[1] = y_before
    world.meta[M_GOAL_X] = pose_t[0]
    world.meta[M_GOAL_Y] = pose_t[1]
    vx = body.pose[0] - pose_t[0]
    vy = body.pose[1] - pose_t[1]
    gr = world.wp[W_GOAL_R]
    if vx * vx + vy * vy <= gr * gr:
        return GOAL
    return RUNNING


@njit(cache=True, inline="always", error_model="numpy")
def target_step(world, body, target, action, turn, speed, events):
    """The catcher's target takes its step (after the catcher's, which left it RUNNING):
    the discrete ``action`` if it is not negative, else the real-valued ``(turn, speed)``;
    then :func:`target_moved`.  Returns GOAL on a catch, else RUNNING."""
    pose_t = target.body.pose
    sx = pose_t[0]
    sy = pose_t[1]
    if action >= 0:
        ot = move(target.world, target.body, action, events)
    else:
        ot = move_real(target.world, target.body, turn, speed, events)
    return target_moved(world, body, target, ot, sx, sy, events)


@njit(cache=True, inline="always", error_model="numpy")
def end_episode(rec, record, steps, body, target, outcome):
    """An episode's last pose into row ``steps`` of ``rec`` (with ``record``); returns
    ``(outcome, steps)``."""
    if record:
        record_pose(rec, steps, body, target)
    return outcome, steps


@njit(cache=True, inline="always", error_model="numpy")
def log_outcome(out, k, world, body, outcome, steps):
    """Evaluation trial ``k``'s final payoff, length and outcome into ``out``."""
    out.payoff[k] = final_payoff(world, body, outcome)
    out.steps[k] = steps
    out.outcome[k] = outcome


@njit(cache=True, error_model="numpy", _nrt=False)
def start_pose(world, rng, body, catcher, target):
    """A further start in the same room: a fixed room's start rule (generate_room draws
    only the start there), else a free place with a uniform heading; with ``catcher`` the
    target is placed too."""
    if world.wp[W_KIND] == FIXED:
        generate_room(world, rng, body)
    else:
        free_place(world, rng, body.pose)
        body.pose[2] = _TWO_PI * _rng.uniform(rng)
    if catcher:
        place_target(world, rng, target)


@njit(cache=True, error_model="numpy", _nrt=False)
def first_room(world, rng, body, catcher, target):
    """A new room and start pose (and, with ``catcher``, the target)."""
    generate_room(world, rng, body)
    if catcher:
        place_target(world, rng, target)


# --------------------------------------------------------------------------------------------
# the evaluation and trajectory driver (chapters 4 and 5)


def controller_step(world, body, target, streams, policy, scratch, catcher):
    """One step of a trained controller without learning: its action at ``body``'s pose
    (draws from ``streams.agent``), the move (``streams.events``) and, with ``catcher``, the
    target's action and move; returns the outcome (RUNNING, GOAL, CRASH).

    Each learner family implements this for its own policy record with numba's
    ``@overload`` (``connectionist.Policy``: six fixed actions; ``actor_critic.ACPolicy``:
    real-valued actions), so that the driver below is written once, knows no learner, and
    is compiled once per family and cached on disk (a driver that took its step as a
    function argument or closed over it would be compiled again in every process)."""
    raise NotImplementedError("controller_step runs only inside compiled code")


# Copied into its two callers (evaluate_rooms, record_episode) rather than compiled on its
# own: numba re-optimises and re-emits every compiled callee inside each caller's module,
# so a kernel of its own here was a third compile of the whole controller step.
@njit(cache=True, inline="always", error_model="numpy")
def episode(world, body, target, streams, policy, scratch, max_steps, catcher, record, rec):
    """One trial without learning from ``body``'s pose; returns ``(outcome, steps)``.
    ``catcher``: the goal is the target robot's position (module docstring).  With
    ``record`` the poses (and the target's, and the target's goal) go to ``rec``."""
    for t in range(max_steps):
        begin_step(world, body, target, catcher, record, rec, t)
        o = controller_step(world, body, target, streams, policy, scratch, catcher)
        if o != RUNNING:
            return end_episode(rec, record, t + 1, body, target, o)
    return end_episode(rec, record, max_steps, body, target, TIMEOUT)


@njit(cache=True, error_model="numpy", _nrt=False)
def evaluate_rooms(world, body, target, streams, policy, scratch, max_steps, catcher, out, rec):
    """One trial in each of ``len(out.payoff)`` new rooms (rooms stream), into ``out``
    (``rec``: the arrays of a recording that is not made)."""
    for k in range(out.payoff.shape[0]):
        first_room(world, streams.rooms, body, catcher, target)
        o, steps = episode(world, body, target, streams, policy, scratch, max_steps, catcher,
                           False, rec)  # fmt: skip
        log_outcome(out, k, world, body, o, steps)


@njit(cache=True, error_model="numpy", _nrt=False)
def record_episode(world, body, target, streams, policy, scratch, max_steps, catcher, rec):
    """One recorded trial from ``body``'s pose; returns ``(outcome, steps)``."""
    return episode(world, body, target, streams, policy, scratch, max_steps, catcher, True,
                   rec)  # fmt: skip


# --------------------------------------------------------------------------------------------
# Python drivers


def run_in_chunks(run: Callable[[int, int, int], tuple], n_trials: int, progress=None):
    """Call the compiled loop ``run(first, stop, updates) -> (status, done, updates)`` over
    trials ``0 .. n_trials - 1``: in one call, or in chunks of :data:`CHUNK` trials with
    ``progress(n)`` after each (``n`` the trials that chunk finished).  Returns
    ``(status, trials_done)``."""
    run(0, 0, 0)  # no trials: compiles or loads the kernel first
    chunk = max(n_trials, 1) if progress is None else CHUNK
    status, done, total = OK, 0, 0
    while done < n_trials and status == OK:
        before = done
        status, done, total = run(done, min(n_trials, done + chunk), total)
        if progress is not None:
            progress(done - before)
    return status, done


def evaluation_summary(payoff: np.ndarray, steps: np.ndarray, outcome: np.ndarray,
                       catcher: bool) -> dict:  # fmt: skip
    """What an evaluation returns: ``payoff`` (mean final payoff), ``goal`` (and, for the
    catcher, ``caught``: the same count), ``crash``, ``timeout`` (counts), ``mean_steps``
    (mean trial length), ``n_rooms`` and the per-room arrays ``payoffs``, ``lengths``,
    ``outcomes``."""
    res = {
        "payoff": criteria.mean(payoff),
        "goal": int((outcome == GOAL).sum()),
        "crash": int((outcome == CRASH).sum()),
        "timeout": int((outcome == TIMEOUT).sum()),
        "mean_steps": criteria.mean(steps),
        "n_rooms": int(len(payoff)),
        "payoffs": payoff,
        "lengths": steps,
        "outcomes": outcome,
    }
    if catcher:
        res["caught"] = res["goal"]
    return res


def run_evaluation(world: RobotWorld, policy, scratch, *, max_steps: int, n_rooms: int,
                   seed: int, target_speed: float | None) -> dict:  # fmt: skip
    """An evaluation of the controller ``policy`` (its family's policy record, with its
    ``scratch``) on ``n_rooms`` new rooms of the EVAL_* streams of ``seed``, by the compiled
    :func:`evaluate_rooms`; returns :func:`evaluation_summary`."""
    n_rooms = check_int("n_rooms", n_rooms, 1)
    seed = check_seed(seed)
    w = world.arrays()
    out = new_outcomes(n_rooms)
    catcher = target_speed is not None
    evaluate_rooms(w, new_body(), target_for(w, target_speed), evaluation_streams(seed),
                   policy, scratch, int(max_steps), catcher, out, no_recording())  # fmt: skip
    return evaluation_summary(*out, catcher=catcher)


def drive_trajectories(
    world: RobotWorld,
    policy,
    scratch,
    *,
    seed: int,
    room: tuple | None,
    starts: int,
    max_steps: int,
    target_speed: float | None,
) -> dict:
    """Paths of the controller ``policy`` (with its ``scratch``; no learning) from
    ``starts`` start poses in one room, each trial run and recorded by the compiled
    :func:`record_episode`.

    The room is ``room`` (the arrays ``(meta, segs, circs, bounds)``, copied) or else the
    first room of the EVAL_ROOMS stream of ``seed`` (for kind 'file': the file's room).
    The first start is the room's own start pose (a given room: drawn like the others),
    the others are drawn by the start rule; a room file's listed start poses are taken in
    their order instead.  Returns ``paths`` (one ``(n, 3)`` array of poses x, y, heading
    per start, start and end included), ``outcomes``, ``steps``, ``size``, ``goal``,
    ``segments``, ``polygons`` (vertex arrays) and ``circles`` of the room, ``room`` (its
    arrays) and, for the catcher, ``targets`` (the target's paths), ``target_goals``
    (per start, the ``(m, 2)`` goals the target headed for in turn; the room's goal is the
    first) and ``target_goal_steps`` (per start, the ``(n, 2)`` goal the target headed for
    at each row of its path).
    """
    starts = check_int("starts", starts, 1, 10_000)
    seed = check_seed(seed)
    catcher = target_speed is not None
    streams = evaluation_streams(seed)
    body = new_body()
    if room is None:
        w = world.arrays()
        target = target_for(w, target_speed)
        first_room(w, streams.rooms, body, catcher, target)
    else:
        w = world_of(world.params_array(), tuple(np.array(a, dtype=np.float64) for a in room))
        target = target_for(w, target_speed)
        start_pose(w, streams.rooms, body, catcher, target)
    meta, segs, circs = w.meta, w.segs, w.circs
    goal = (float(meta[M_GOAL_X]), float(meta[M_GOAL_Y]))
    room_arrays = tuple(a.copy() for a in (meta, segs, circs, w.bounds))
    # a room file's own start poses are taken in their order (then again from the first),
    # so that `show --starts K` shows each of them, as figs. 4.11-4.12 do
    listed = int(meta[M_NSTARTS]) if w.wp[W_KIND] == FIXED else 0
    paths, targets, target_goals, goal_steps, outcomes, lengths = [], [], [], [], [], []
    for k in range(starts):
        if k > 0:
            meta[M_GOAL_X], meta[M_GOAL_Y] = goal
            start_pose(w, streams.rooms, body, catcher, target)
        if listed:
            i = M_STARTS + 3 * (k % listed)
            body.pose[:] = meta[i : i + 3]
        rec = new_recording(max_steps)
        out, n = record_episode(w, body, target, streams, policy, scratch, int(max_steps),
                                catcher, rec)  # fmt: skip
        paths.append(rec.path[: n + 1].copy())
        targets.append(rec.target_path[: n + 1].copy())
        g = rec.target_goals[: n + 1]
        goal_steps.append(g.copy())
        keep = np.ones(len(g), dtype=bool)
        keep[1:] = (g[1:] != g[:-1]).any(axis=1)
        target_goals.append(g[keep].copy())
        outcomes.append(OUTCOME_NAMES[out])
        lengths.append(int(n))
    meta[M_GOAL_X], meta[M_GOAL_Y] = goal
    res = {
        "paths": paths,
        "outcomes": outcomes,
        "steps": lengths,
        "size": float(w.wp[W_SIZE]),
        "goal": goal,
        "segments": segs[: int(meta[M_NSEGS])].copy(),
        "polygons": room_polygons(meta, segs),
        "circles": circs[: int(meta[M_NCIRCS])].copy(),
        "room": room_arrays,
    }
    if catcher:
        res["targets"] = targets
        res["target_goals"] = target_goals
        res["target_goal_steps"] = goal_steps
    return res
