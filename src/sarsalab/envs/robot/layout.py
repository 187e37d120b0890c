"""The robot world's layout: random stream ids, sensor and input sizes, actions, outcomes,
and the index constants of the kernels' flat arrays (``wp`` and ``meta``).

Everything here is a plain constant, read by the compiled kernels
(:mod:`sarsalab.envs.robot.kernels`) as a compile-time value; nothing here is compiled.
The meaning of each array is in the package docstring (:mod:`sarsalab.envs.robot`).
"""

from __future__ import annotations

import math

import numpy as np

from sarsalab import _rng

# --------------------------------------------------------------------------------------------
# random streams (ids mixed into the run's seed, see _rng.make_stream)

ROOMS = _rng.WORLD  # 0: goals, obstacles and start poses only
AGENT = _rng.AGENT  # 1: action selection only
EVAL_ROOMS = 2
EVAL_AGENT = 3
EVENTS = 5  # in-trial world randomness: the jump, the catcher target's new goals
INIT = 6  # initial weights
EVAL_EVENTS = 7

# --------------------------------------------------------------------------------------------
# sensors, inputs, actions, outcomes

N_RANGES = 5
RANGE_ANGLES = np.radians(np.array([-30.0, -15.0, 0.0, 15.0, 30.0]))
N_RAW = 7  # ranges[0:5], goal distance [5], goal angle psi [6]
R_GOAL_DIST, R_GOAL_ANGLE = 5, 6
N_INPUTS = 26
N_MOVES = 6
JUMP = 6
TURN = math.radians(15.0)
TURN_MAX = TURN  # real-valued steering: the angle lies in [-TURN_MAX, TURN_MAX]

RUNNING, GOAL, CRASH, TIMEOUT = 0, 1, 2, 3
OUTCOME_NAMES = ("running", "goal", "crash", "timeout")
CRASH_FORWARD, CRASH_PROXIMITY, CRASH_OBSTACLES, CRASH_SWEPT, CRASH_RAYS = 0, 1, 2, 3, 4
#: issue 24: ``rays`` and ``swept`` applied only to steps that move (a turn or a stay on
#: the spot never crashes)
CRASH_MOVING_RAYS, CRASH_MOVING_SWEPT = 5, 6
#: the readings of "crashed if within 1 unit of an obstacle" (A.2; the package docstring)
CRASH_MODES = ("forward", "proximity", "obstacles", "swept", "rays", "moving-rays", "moving-swept")
#: the default crash test, chosen by the scored experiments of docs/readings.md: "rays"
#: (issue 12, on tables 4.2, 4.6, 4.8 and 4.9), at radius :data:`CRASH_RADIUS_DEFAULT`
#: (issue 24's final, every table of chapter 4 scored, the damaged sensor's included)
CRASH_DEFAULT = "rays"
#: the crash test of every run and file made before issue 12 (a world dict without a
#: ``crash`` entry was made with it)
CRASH_LEGACY = "forward"
ANGLE_CLAMPED, ANGLE_BRANCH, ANGLE_UNCLAMPED, ANGLE_LITERAL = 0, 1, 2, 3
#: the readings of the goal angle's coding (A.2, section 4.4.1; the package docstring)
ANGLE_CODINGS = ("clamped", "branch", "unclamped", "literal")
#: the default angle coding, chosen by issue 24's scored final (docs/readings.md): with
#: ``rays`` at radius 0.5 it scored best of the nine candidates at one robot per cell and
#: of the two finalists at three.  (Issue 12 had chosen ``literal``, which contradicts
#: A.2's sentence that a robot facing its goal has every angle input off.)
ANGLE_DEFAULT = "unclamped"
#: the angle coding of every run and file made before issue 12 (NOTES.md's clamped halves;
#: a world dict without an ``angle_coding`` entry was made with it)
ANGLE_LEGACY = "clamped"
#: the order of the turn and the move within one action (A.2 does not say; issue 24):
#: turn, then move along the new heading (NOTES.md's, every run before issue 24), or move
#: along the old heading, then turn
ORDER_TURN_FIRST, ORDER_MOVE_FIRST = 0, 1
ORDERS = ("turn-first", "move-first")
ORDER_DEFAULT = "turn-first"
#: where an obstacle's centre is drawn (A.2.1's range "[d_size - 2(r_max + d_gap)] +
#: d_gap"; issue 24): NOTES.md's "inside", uniform in [r_max + gap, size - r_max - gap] so
#: that the bounding circle stays gap inside the walls (every run before issue 24), or the
#: formula as printed, "literal", uniform in [gap, size - 2 r_max - gap] ([2, 28] in the
#: training room, so obstacles may cross the walls on the low side)
CENTRES_INSIDE, CENTRES_LITERAL = 0, 1
CENTRE_RANGES = ("inside", "literal")
CENTRES_DEFAULT = "inside"
TRAINING, CIRCLES, BIG, FIXED = 0, 1, 2, 3
KINDS = ("training", "circles", "big", "file")
TASK_DISCRETE, TASK_STEERING, TASK_VECTOR = 0, 1, 2
TASKS = ("discrete", "steering", "vector")

# coarse coding (A.4-A.6): N units per value over the range r (the ranges' r is a reading
# of the world, W_RANGE_R: A.2 gives 8, section 4.2 "around half the width of the room")
RANGE_N, RANGE_R = 3, 8.0
GOAL_N, GOAL_R = 5, 25.0
ANGLE_N, ANGLE_R = 3, math.pi

# --------------------------------------------------------------------------------------------
# world parameters wp[WP_LEN]

W_SIZE = 0
W_GAP = 1
W_RMAX = 2
W_RMIN = 3
W_NOBST = 4
W_KIND = 5
W_CRASH = 6
W_DAMAGED = 7
W_D = 8
W_GOAL_R = 9
W_CRASH_R = 10
W_JUMP = 11
W_NSTARTS = 12
W_MAXSTEPS = 13
W_TRIES = 14
W_TASK = 15  # TASKS index (appended: the indices before it keep chapter 4's meaning)
W_CODING = 16  # ANGLE_CODINGS index
W_ORDER = 17  # ORDERS index (issue 24; appended, as the indices below)
W_RANGE_R = 18  # the range sensors' coding range r (A.2: 8)
W_CENTRES = 19  # CENTRE_RANGES index
WP_LEN = 20

D_MOVE = 0.9  # A.2.2
GOAL_RADIUS = 1.0
#: A.2's "within 1 unit of an obstacle": the radius a room file's starts must keep clear of
#: (the widest reading, so a start is valid whatever the crash radius) and the radius of
#: every run and file made before issue 24 (a world dict without ``crash_radius``)
CRASH_RADIUS = 1.0
CRASH_RADIUS_LEGACY = CRASH_RADIUS
#: the default crash radius (issue 24's final, docs/readings.md): "rays" at 0.5 kept the
#: damaged-sensor tables 4.4 and 4.5 within the thesis's noise, at 1 they were near zero
CRASH_RADIUS_DEFAULT = 0.5
MAX_TRIES = 10_000

# --------------------------------------------------------------------------------------------
# room arrays

MAX_SEGS = 1024
MAX_CIRCS = 128
MAX_BOUNDS = 2048
MAX_GROUPS = 128
MAX_STARTS = 16
MAX_OBSTACLES = 100  # generated rooms: n_obstacles <= 100

M_GOAL_X = 0
M_GOAL_Y = 1
M_NSEGS = 2
M_NCIRCS = 3
M_NBOUNDS = 4
M_NGROUPS = 5
M_NSTARTS = 6  # fixed rooms: the number of start poses
M_CAPPED = 7  # attempts caps hit while making this room (and its jumps)
M_GOAL0_X = 8  # the room's own goal (restored by generate_room for fixed rooms)
M_GOAL0_Y = 9
M_STARTS = 10  # MAX_STARTS poses x, y, heading (radians)
M_GROUPS = M_STARTS + 3 * MAX_STARTS  # MAX_GROUPS rows cx, cy, r, end (one past last edge)
META_LEN = M_GROUPS + 4 * MAX_GROUPS

#: every constant above (the package re-exports them)
__all__ = [name for name in dict(globals()) if name[:1].isupper()]
