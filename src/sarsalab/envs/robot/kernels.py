"""The robot world of thesis chapter 4 and appendix A.2, as compiled kernels.

Geometry
--------
The room is the square ``[0, size]^2`` with x to the right and y up; angles are radians,
counter-clockwise positive, headings kept in ``[0, 2 pi)``.  The walls are the square's
four sides, handled analytically (they are not stored as segments).  Obstacles are polygon
edges (``segs``, one row ``x1, y1, x2, y2`` an edge) and circles (``circs``, ``x, y, r``).
Polygon edges are grouped: group ``g`` of ``meta`` holds a circle that contains the
polygon (its bounding circle) and the index one past its last edge, so that a ray or a
distance query skips every polygon whose circle it cannot reach.  ``bounds`` holds the
circles used by the start rule and the free-place test.

Room generation (A.2.1, exactly as NOTES.md reads it)
-----------------------------------------------------
The ROOMS stream (id 0) alone is drawn, in this order:

1. The goal, uniform in ``[0, size]^2`` (x then y).  It takes part in the spacing rule as a
   circle of radius 0, so no obstacle covers it.
2. For each of ``n_obstacles`` obstacles: a centre uniform in
   ``[r_max + gap, size - r_max - gap]`` per axis (so the bounding circle stays ``gap``
   inside the walls); ``r_allowed = min(r_max, min_n (d_n - r_n - gap))`` over the goal
   and the circles placed so far; if ``r_allowed < r_min`` the centre is drawn again;
   otherwise the radius is uniform in ``[r_min, r_allowed]``.  Polygon worlds then draw
   the vertices: ``theta_0 ~ U[0, pi]``, ``theta_{n+1} = theta_n + U(0, 2 pi / 3)``, stop
   at 4 vertices or when ``theta_n`` passes ``theta_0 + 2 pi`` (that vertex is dropped;
   with steps below ``2 pi / 3`` it never happens, so every polygon has 4 vertices); the
   vertices are the points of the bounding circle at those angles, in counter-clockwise
   order, so the polygon is convex.  The circle world uses the bounding circles themselves
   as the obstacles.
3. The start: uniform points in the room until one is more than ``gap`` from every
   bounding circle and from the walls (:func:`free_place`); then the heading,
   uniform in ``[0, 2 pi)``.

Attempts cap: a centre is drawn at most ``MAX_TRIES`` (10,000) times per obstacle; if
none fits, the room keeps the obstacles placed so far (no further ones are tried) and
``meta[M_CAPPED]`` counts the event.  A free place (start, jump) or a new goal is drawn at
most ``MAX_TRIES`` times; if none qualifies, the candidate with the largest margin is used
and ``meta[M_CAPPED]`` is incremented.  With the thesis's parameters neither happens (the
tests generate thousands of rooms and check ``M_CAPPED == 0``).

World kinds: ``training`` (A.2.1: size 40, gap 2, r_max 5, r_min 2.5, 4 polygons),
``circles`` (section 4.4.3: size 100, r_max 10, 29 circles), ``big`` (fig. 4.12 top: '2.5
times the perimeter, increased obstacle density': size 100 and 40 polygons with the
training radii, i.e. one obstacle per 250 square units against one per 400 in the
training room) and ``file`` (a fixed room, :mod:`sarsalab.envs.robot_rooms`; the goal and
obstacles stay, each trial only draws the start: one of the file's start poses uniformly
at random, or the start rule if the file lists none).

Sensors
-------
Five rays at ``RANGE_ANGLES`` = -30, -15, 0, 15, 30 degrees from the heading give the exact
distance to the nearest polygon edge, circle or wall along the ray (``raw[0:5]``).
``raw[5]`` is the goal distance, ``raw[6]`` the goal angle ``psi = mod(phi - theta, 2 pi)``
in ``[0, 2 pi)`` with ``phi`` the direction of the goal (in ``[0, 2 pi)``) and ``theta`` the
heading; a goal to the left has ``psi`` in ``(0, pi)``.  The damaged sensor (4.4.1) drops
the mod: ``psi = phi - theta`` in ``(-2 pi, 2 pi)``.

Coding (A.4-A.6 as NOTES.md reads them)
---------------------------------------
Each value ``x`` feeds ``N`` units ``i_n = 1 / (1 + exp(w (x - b_n)))``, ``w = 4N/r``,
``b_n = (2n - 1) r / (2N)``, ``n = 1..N``: units come on as ``x`` gets small.  Because
``w b_n = 2 (2n - 1)`` whatever ``N`` and ``r``, every value costs one ``exp``:
``exp(w (x - b_n)) = exp(w x) exp(-2 (2n - 1))``.  The 26 inputs, in order:

* ``inputs[0:15]``: the five ranges (N = 3, r = 8), sensor by sensor (-30 deg first),
  units ``n = 1, 2, 3`` of each;
* ``inputs[15:20]``: the goal distance (N = 5, r = 25);
* ``inputs[20:23]``: the left half of the angle, ``u = pi - psi`` for ``psi`` in
  ``[0, pi]`` and ``u = pi`` otherwise (N = 3, r = pi);
* ``inputs[23:26]``: the right half, ``u = psi - pi`` for ``psi`` in ``[pi, 2 pi)`` and
  ``u = pi`` otherwise.

Facing the goal gives six angle units near 0, a goal straight behind six near 1, and the
damaged sensor's ``psi < 0`` reads as facing the goal.

Dynamics (one step)
-------------------
Actions ``a = 3 m + k``: ``k = 0`` turns +15 degrees (left), ``k = 1`` keeps the heading,
``k = 2`` turns -15 degrees (right); ``m = 0`` then moves ``d`` = 0.9 along the new heading,
``m = 1`` stays.  Action 4 (stay, no turn) is never useful.  ``JUMP`` (6, optional) puts
the robot on a free place (the start rule, drawn from the EVENTS stream), heading kept.

1. Turn, then compute the end position.
2. Goal test first: an end position within ``W_GOAL_R`` (1) of the goal, distance ``<=``,
   is GOAL and the robot moves there.
3. Crash test, ``W_CRASH``:

   * forward (default): a forward move crashes when the range straight ahead along the
     new heading is less than ``d + W_CRASH_R`` (1.9).  The robot then does *not* move
     (it keeps its new heading): it stops short of what it would have run into, so the
     crash payoff is taken where it stood.  Turning or staying never crashes, and since a
     move is always shorter than the free range ahead, the robot never enters an obstacle
     or leaves the room.
   * proximity: any end position whose clearance (distance to the nearest edge, circle or
     wall) is less than ``W_CRASH_R`` is a crash, whatever the action (side-swipes count);
     the robot moves to the end position and the payoff is taken there.

4. Otherwise the robot moves and the outcome is RUNNING.  TIMEOUT is the caller's
   decision (``max_steps``, 200).

Real-valued actions (chapter 5)
-------------------------------
``RobotWorld.task`` names the action set: ``"discrete"`` (the six actions above),
``"steering"`` (a steering angle in ``[-TURN_MAX, TURN_MAX]``, ``TURN_MAX`` = 15 degrees,
speed fixed at ``d``) or ``"vector"`` (angle as steering and speed in ``[0, d]``);
:func:`action_bounds` gives the ranges.  :func:`move_real` is one step of ``(turn, speed)``:
turn by ``turn``, then move ``speed`` along the new heading, with the same goal test and
crash tests as above, ``d`` replaced by ``speed`` in the forward test (a move with
``speed > 0`` crashes when the range ahead is less than ``speed + W_CRASH_R``; ``speed = 0``
never crashes there).  ``move`` is ``move_real`` with ``(+15, 0, -15)`` degrees and speed
``d`` or 0 (the same arithmetic, so the same numbers bit for bit), and JUMP as before.
The task is also ``wp[W_TASK]``; the kernels do not read it (the caller picks ``move`` or
``move_real``), it is there so that a compiled loop can branch on it.

Payoffs: GOAL 1; CRASH ``0.5 exp(-2 d_goal / size)``; TIMEOUT that plus 0.3; 0 otherwise.

The kernels take flat float64 arrays (``wp``, the room arrays ``meta, segs, circs,
bounds``, ``pose = [x, y, heading]``, ``raw[7]``, ``inputs[26]``) and uint64[2] streams
from :mod:`sarsalab._rng`; they allocate nothing and slice nothing, so a learner's loop can
call them with numba's reference counting off.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
from numba import njit

from sarsalab import _rng
from sarsalab.validation import ConfigError, check_choice, check_int, check_range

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
_RANGE_COS = np.cos(RANGE_ANGLES)
_RANGE_SIN = np.sin(RANGE_ANGLES)
N_RAW = 7  # ranges[0:5], goal distance [5], goal angle psi [6]
R_GOAL_DIST, R_GOAL_ANGLE = 5, 6
N_INPUTS = 26
N_MOVES = 6
JUMP = 6
TURN = math.radians(15.0)
TURN_MAX = TURN  # real-valued steering: the angle lies in [-TURN_MAX, TURN_MAX]

RUNNING, GOAL, CRASH, TIMEOUT = 0, 1, 2, 3
OUTCOME_NAMES = ("running", "goal", "crash", "timeout")
CRASH_FORWARD, CRASH_PROXIMITY = 0, 1
CRASH_MODES = ("forward", "proximity")
TRAINING, CIRCLES, BIG, FIXED = 0, 1, 2, 3
KINDS = ("training", "circles", "big", "file")
TASK_DISCRETE, TASK_STEERING, TASK_VECTOR = 0, 1, 2
TASKS = ("discrete", "steering", "vector")

# coarse coding: w = 4N/r for each value; exp(-w b_n) = exp(-2 (2n - 1))
RANGE_N, RANGE_R = 3, 8.0
GOAL_N, GOAL_R = 5, 25.0
ANGLE_N, ANGLE_R = 3, math.pi
_W_RANGE = 4.0 * RANGE_N / RANGE_R
_W_GOAL = 4.0 * GOAL_N / GOAL_R
_W_ANGLE = 4.0 * ANGLE_N / ANGLE_R
_C1, _C2, _C3, _C4, _C5 = (math.exp(-2.0 * (2 * n - 1)) for n in range(1, 6))
_EXP_MAX = 700.0  # exp(700) is finite; beyond it every unit is 0 anyway
_PI = math.pi
_TWO_PI = 2.0 * math.pi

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
WP_LEN = 16

D_MOVE = 0.9  # A.2.2
GOAL_RADIUS = 1.0
CRASH_RADIUS = 1.0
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


def new_room_arrays() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Empty room arrays ``(meta, segs, circs, bounds)``; allocate once per run."""
    return (
        np.zeros(META_LEN),
        np.zeros((MAX_SEGS, 4)),
        np.zeros((MAX_CIRCS, 3)),
        np.zeros((MAX_BOUNDS, 3)),
    )


# --------------------------------------------------------------------------------------------
# compiled geometry


@njit(cache=True, inline="always", error_model="numpy")
def _wrap_angle(h):
    """``h`` mod 2 pi in ``[0, 2 pi)``."""
    if h < 0.0 or h >= _TWO_PI:
        h = h % _TWO_PI
        if h >= _TWO_PI:
            h = 0.0
    return h


@njit(cache=True, error_model="numpy")
def ray(size, meta, segs, circs, x, y, dx, dy):
    """Distance from ``(x, y)`` along the unit direction ``(dx, dy)`` to the first polygon
    edge, circle or wall.  Polygons whose bounding circle the ray misses, or reaches only
    beyond the best hit so far, are skipped.  0 if the point is inside a circle."""
    best = np.inf
    if dx > 0.0:
        best = (size - x) / dx
    elif dx < 0.0:
        best = -x / dx
    if dy > 0.0:
        t = (size - y) / dy
        if t < best:
            best = t
    elif dy < 0.0:
        t = -y / dy
        if t < best:
            best = t
    if best < 0.0:
        best = 0.0
    first = 0
    for g in range(int(meta[M_NGROUPS])):
        base = M_GROUPS + 4 * g
        end = int(meta[base + 3])
        vx = meta[base] - x
        vy = meta[base + 1] - y
        r = meta[base + 2]
        tp = vx * dx + vy * dy
        d2 = vx * vx + vy * vy
        if d2 > r * r and (tp <= 0.0 or tp - r >= best or d2 - tp * tp > r * r):
            first = end
            continue
        for i in range(first, end):
            ax = segs[i, 0]
            ay = segs[i, 1]
            ex = segs[i, 2] - ax
            ey = segs[i, 3] - ay
            den = dx * ey - dy * ex
            wx = ax - x
            wy = ay - y
            tn = wx * ey - wy * ex  # t = tn / den, u = un / den: divide only on a hit
            un = wx * dy - wy * dx
            if den < 0.0:
                den = -den
                tn = -tn
                un = -un
            if den > 0.0 and tn >= 0.0 and tn < best * den and 0.0 <= un <= den:
                best = tn / den
        first = end
    for i in range(int(meta[M_NCIRCS])):
        vx = circs[i, 0] - x
        vy = circs[i, 1] - y
        r = circs[i, 2]
        d2 = vx * vx + vy * vy
        if d2 <= r * r:
            return 0.0
        tp = vx * dx + vy * dy
        if tp > 0.0:
            disc = r * r - (d2 - tp * tp)
            if disc >= 0.0:
                t = tp - math.sqrt(disc)
                if t < best:
                    best = t
    return best


@njit(cache=True, error_model="numpy")
def clearance(size, meta, segs, circs, x, y):
    """Distance from ``(x, y)`` to the nearest polygon edge, circle or wall (negative
    outside the room or inside a circle)."""
    best = min(x, size - x, y, size - y)
    first = 0
    for g in range(int(meta[M_NGROUPS])):
        base = M_GROUPS + 4 * g
        end = int(meta[base + 3])
        vx = meta[base] - x
        vy = meta[base + 1] - y
        if math.sqrt(vx * vx + vy * vy) - meta[base + 2] >= best:
            first = end
            continue
        for i in range(first, end):
            ax = segs[i, 0]
            ay = segs[i, 1]
            ex = segs[i, 2] - ax
            ey = segs[i, 3] - ay
            wx = x - ax
            wy = y - ay
            ee = ex * ex + ey * ey
            u = (wx * ex + wy * ey) / ee if ee > 0.0 else 0.0
            if u < 0.0:
                u = 0.0
            elif u > 1.0:
                u = 1.0
            px = wx - u * ex
            py = wy - u * ey
            dist = math.sqrt(px * px + py * py)
            if dist < best:
                best = dist
        first = end
    for i in range(int(meta[M_NCIRCS])):
        vx = circs[i, 0] - x
        vy = circs[i, 1] - y
        dist = math.sqrt(vx * vx + vy * vy) - circs[i, 2]
        if dist < best:
            best = dist
    return best


@njit(cache=True, inline="always", error_model="numpy")
def _place_margin(size, gap, meta, bounds, px, py):
    """How far ``(px, py)`` is beyond ``gap`` from the walls and every bounding circle
    (positive: a free place)."""
    m = min(px, size - px, py, size - py) - gap
    for j in range(int(meta[M_NBOUNDS])):
        vx = px - bounds[j, 0]
        vy = py - bounds[j, 1]
        mj = math.sqrt(vx * vx + vy * vy) - bounds[j, 2] - gap
        if mj < m:
            m = mj
    return m


@njit(cache=True, error_model="numpy")
def free_place(wp, rng, meta, bounds, pose):
    """The start rule (A.2.1): uniform points in the room until one is more than ``gap``
    from every bounding circle and from the walls; written to ``pose[0:2]``, heading
    untouched.  After ``W_TRIES`` draws the best candidate is used, ``meta[M_CAPPED]``
    is incremented and False returned."""
    size = wp[W_SIZE]
    gap = wp[W_GAP]
    best = -np.inf
    bx = 0.5 * size
    by = 0.5 * size
    for _ in range(int(wp[W_TRIES])):
        px = size * _rng.uniform(rng)
        py = size * _rng.uniform(rng)
        m = _place_margin(size, gap, meta, bounds, px, py)
        if m > 0.0:
            pose[0] = px
            pose[1] = py
            return True
        if m > best:
            best = m
            bx = px
            by = py
    pose[0] = bx
    pose[1] = by
    meta[M_CAPPED] += 1.0
    return False


@njit(cache=True, error_model="numpy")
def new_goal(wp, rng, meta, bounds):
    """A fresh goal uniform in the room and not inside any bounding circle (the catcher's
    target); written to ``meta[M_GOAL_X], meta[M_GOAL_Y]``.  Capped like free_place."""
    size = wp[W_SIZE]
    best = -np.inf
    bx = 0.5 * size
    by = 0.5 * size
    for _ in range(int(wp[W_TRIES])):
        px = size * _rng.uniform(rng)
        py = size * _rng.uniform(rng)
        m = np.inf
        for j in range(int(meta[M_NBOUNDS])):
            vx = px - bounds[j, 0]
            vy = py - bounds[j, 1]
            mj = math.sqrt(vx * vx + vy * vy) - bounds[j, 2]
            if mj < m:
                m = mj
        if m > 0.0:
            meta[M_GOAL_X] = px
            meta[M_GOAL_Y] = py
            return True
        if m > best:
            best = m
            bx = px
            by = py
    meta[M_GOAL_X] = bx
    meta[M_GOAL_Y] = by
    meta[M_CAPPED] += 1.0
    return False


@njit(cache=True, error_model="numpy")
def generate_room(wp, rng, meta, segs, circs, bounds, pose):
    """A new room and start pose (A.2.1, see the module docstring), drawn from ``rng``
    (the ROOMS stream) only.  Fixed rooms keep their goal and obstacles and draw the start
    pose only: one of the stored poses uniformly, or the start rule and a uniform
    heading if there are none."""
    meta[M_CAPPED] = 0.0
    kind = int(wp[W_KIND])
    if kind == FIXED:
        meta[M_GOAL_X] = meta[M_GOAL0_X]
        meta[M_GOAL_Y] = meta[M_GOAL0_Y]
        ns = int(meta[M_NSTARTS])
        if ns > 0:
            i = _rng.randint(rng, ns)
            pose[0] = meta[M_STARTS + 3 * i]
            pose[1] = meta[M_STARTS + 3 * i + 1]
            pose[2] = meta[M_STARTS + 3 * i + 2]
        else:
            free_place(wp, rng, meta, bounds, pose)
            pose[2] = _TWO_PI * _rng.uniform(rng)
        return
    size = wp[W_SIZE]
    gap = wp[W_GAP]
    rmax = wp[W_RMAX]
    rmin = wp[W_RMIN]
    tries = int(wp[W_TRIES])
    gx = size * _rng.uniform(rng)
    gy = size * _rng.uniform(rng)
    meta[M_GOAL_X] = gx
    meta[M_GOAL_Y] = gy
    meta[M_GOAL0_X] = gx
    meta[M_GOAL0_Y] = gy
    lo = rmax + gap
    span = size - 2.0 * lo
    nb = 0
    ns = 0
    ng = 0
    nc = 0
    for _ in range(int(wp[W_NOBST])):
        placed = False
        cx = 0.0
        cy = 0.0
        ra = 0.0
        for _attempt in range(tries):
            cx = lo + span * _rng.uniform(rng)
            cy = lo + span * _rng.uniform(rng)
            vx = cx - gx
            vy = cy - gy
            ra = min(rmax, math.sqrt(vx * vx + vy * vy) - gap)  # the goal: radius 0
            for j in range(nb):
                vx = cx - bounds[j, 0]
                vy = cy - bounds[j, 1]
                ra = min(ra, math.sqrt(vx * vx + vy * vy) - bounds[j, 2] - gap)
            if ra >= rmin:
                placed = True
                break
        if not placed:
            meta[M_CAPPED] += 1.0
            break
        r = rmin + (ra - rmin) * _rng.uniform(rng)
        bounds[nb, 0] = cx
        bounds[nb, 1] = cy
        bounds[nb, 2] = r
        nb += 1
        if kind == CIRCLES:
            circs[nc, 0] = cx
            circs[nc, 1] = cy
            circs[nc, 2] = r
            nc += 1
            continue
        th0 = _PI * _rng.uniform(rng)
        x0 = cx + r * math.cos(th0)
        y0 = cy + r * math.sin(th0)
        px = x0
        py = y0
        th = th0
        count = 1
        first = ns
        while count < 4:
            th += (_TWO_PI / 3.0) * _rng.uniform(rng)
            if th > th0 + _TWO_PI:
                break
            qx = cx + r * math.cos(th)
            qy = cy + r * math.sin(th)
            segs[ns, 0] = px
            segs[ns, 1] = py
            segs[ns, 2] = qx
            segs[ns, 3] = qy
            ns += 1
            px = qx
            py = qy
            count += 1
        if count >= 3:  # close the polygon
            segs[ns, 0] = px
            segs[ns, 1] = py
            segs[ns, 2] = x0
            segs[ns, 3] = y0
            ns += 1
        if ns > first:
            base = M_GROUPS + 4 * ng
            meta[base] = cx
            meta[base + 1] = cy
            meta[base + 2] = r
            meta[base + 3] = ns
            ng += 1
    meta[M_NSEGS] = ns
    meta[M_NCIRCS] = nc
    meta[M_NBOUNDS] = nb
    meta[M_NGROUPS] = ng
    meta[M_NSTARTS] = 0.0
    free_place(wp, rng, meta, bounds, pose)
    pose[2] = _TWO_PI * _rng.uniform(rng)


# --------------------------------------------------------------------------------------------
# compiled sensors and coding


@njit(cache=True, error_model="numpy")
def sense(wp, meta, segs, circs, x, y, heading, raw):
    """The seven raw sensor values of pose ``(x, y, heading)`` into ``raw`` (section 4.2):
    five exact ranges, the goal distance and the goal angle psi (see the module docstring;
    damaged: no mod)."""
    size = wp[W_SIZE]
    th = _wrap_angle(heading)
    c0 = math.cos(th)
    s0 = math.sin(th)
    for i in range(N_RANGES):
        ca = _RANGE_COS[i]
        sa = _RANGE_SIN[i]
        raw[i] = ray(size, meta, segs, circs, x, y, c0 * ca - s0 * sa, s0 * ca + c0 * sa)
    vx = meta[M_GOAL_X] - x
    vy = meta[M_GOAL_Y] - y
    raw[R_GOAL_DIST] = math.sqrt(vx * vx + vy * vy)
    phi = math.atan2(vy, vx)
    if phi < 0.0:
        phi += _TWO_PI
        if phi >= _TWO_PI:
            phi = 0.0
    psi = phi - th
    if wp[W_DAMAGED] == 0.0:
        if psi < 0.0:
            psi += _TWO_PI
            if psi >= _TWO_PI:
                psi = 0.0
    raw[R_GOAL_ANGLE] = psi


@njit(cache=True, inline="always", error_model="numpy")
def _units3(x, w, inputs, at):
    e = math.exp(min(w * x, _EXP_MAX))
    inputs[at] = 1.0 / (1.0 + e * _C1)
    inputs[at + 1] = 1.0 / (1.0 + e * _C2)
    inputs[at + 2] = 1.0 / (1.0 + e * _C3)


@njit(cache=True, error_model="numpy")
def encode(raw, inputs):
    """Coarse-code ``raw[7]`` into ``inputs[26]`` (eqs. A.4-A.6, NOTES.md reading: units
    ``1 / (1 + exp(w (x - b_n)))`` come on as the value gets small; order in the module
    docstring).  One exp per value."""
    for i in range(N_RANGES):
        _units3(raw[i], _W_RANGE, inputs, 3 * i)
    e = math.exp(min(_W_GOAL * raw[R_GOAL_DIST], _EXP_MAX))
    inputs[15] = 1.0 / (1.0 + e * _C1)
    inputs[16] = 1.0 / (1.0 + e * _C2)
    inputs[17] = 1.0 / (1.0 + e * _C3)
    inputs[18] = 1.0 / (1.0 + e * _C4)
    inputs[19] = 1.0 / (1.0 + e * _C5)
    psi = raw[R_GOAL_ANGLE]
    u = _PI - psi if 0.0 <= psi <= _PI else _PI
    _units3(u, _W_ANGLE, inputs, 20)
    u = psi - _PI if _PI <= psi < _TWO_PI else _PI
    _units3(u, _W_ANGLE, inputs, 23)


@njit(cache=True, error_model="numpy")
def observe(wp, meta, segs, circs, pose, raw, inputs):
    """sense + encode for ``pose = [x, y, heading]``."""
    sense(wp, meta, segs, circs, pose[0], pose[1], pose[2], raw)
    encode(raw, inputs)


# --------------------------------------------------------------------------------------------
# compiled dynamics and payoffs


@njit(cache=True, inline="always", error_model="numpy")
def _land(wp, meta, segs, circs, pose, x, y, nx, ny, ahead):
    """The end of a step from ``(x, y)`` to ``(nx, ny)``, the heading ``pose[2]`` already
    set: goal test, then the crash test (forward: only when ``ahead``, the distance moved,
    is positive, against the range along ``pose[2]``); writes the position that results."""
    vx = nx - meta[M_GOAL_X]
    vy = ny - meta[M_GOAL_Y]
    gr = wp[W_GOAL_R]
    if vx * vx + vy * vy <= gr * gr:
        pose[0] = nx
        pose[1] = ny
        return GOAL
    size = wp[W_SIZE]
    if wp[W_CRASH] == CRASH_FORWARD:
        if ahead > 0.0:
            h = pose[2]
            if ray(size, meta, segs, circs, x, y, math.cos(h), math.sin(h)) < (
                ahead + wp[W_CRASH_R]
            ):
                return CRASH
    else:
        if clearance(size, meta, segs, circs, nx, ny) < wp[W_CRASH_R]:
            pose[0] = nx
            pose[1] = ny
            return CRASH
    pose[0] = nx
    pose[1] = ny
    return RUNNING


@njit(cache=True, inline="always", error_model="numpy")
def _turn_and_go(wp, meta, segs, circs, pose, turn, speed):
    """Turn by ``turn``, then move ``speed`` (both already in range)."""
    x = pose[0]
    y = pose[1]
    h = _wrap_angle(pose[2] + turn)
    pose[2] = h
    nx = x
    ny = y
    if speed > 0.0:
        nx = x + speed * math.cos(h)
        ny = y + speed * math.sin(h)
    return _land(wp, meta, segs, circs, pose, x, y, nx, ny, speed)


@njit(cache=True, error_model="numpy")
def move(wp, meta, segs, circs, bounds, pose, action, rng):
    """One step of ``action`` from ``pose`` (changed in place); returns RUNNING, GOAL or
    CRASH.  Turn, then move; goal test before crash test; crash per ``wp[W_CRASH]``
    (module docstring).  ``rng`` (the EVENTS stream) is drawn only by JUMP.  Actions 0-5
    are :func:`move_real` with turn ``TURN * (1 - action % 3)`` and speed ``d`` (actions
    0-2) or 0 (3-5), through the same code."""
    if action == JUMP:
        x = pose[0]
        y = pose[1]
        free_place(wp, rng, meta, bounds, pose)
        nx = pose[0]
        ny = pose[1]
        pose[0] = x
        pose[1] = y
        return _land(wp, meta, segs, circs, pose, x, y, nx, ny, 0.0)
    speed = wp[W_D] if action < 3 else 0.0
    return _turn_and_go(wp, meta, segs, circs, pose, TURN * (1 - action % 3), speed)


@njit(cache=True, error_model="numpy")
def move_real(wp, meta, segs, circs, bounds, pose, turn, speed, rng):
    """One step of the real-valued action ``(turn, speed)`` from ``pose`` (changed in
    place); returns RUNNING, GOAL or CRASH.  Turn by ``turn`` radians (clipped to
    ``[-TURN_MAX, TURN_MAX]``), then move ``speed`` (clipped to ``[0, d]``) along the new
    heading; goal test before crash test; forward crash when ``speed > 0`` and the range
    ahead is less than ``speed + W_CRASH_R`` (the robot keeps its place and new heading),
    proximity crash when the end position's clearance is less than ``W_CRASH_R``.  The
    steering task passes ``speed = d``.  ``bounds`` and ``rng`` are not used (the same
    arguments as :func:`move`)."""
    if turn > TURN_MAX:
        turn = TURN_MAX
    elif turn < -TURN_MAX:
        turn = -TURN_MAX
    d = wp[W_D]
    if speed > d:
        speed = d
    elif speed < 0.0:
        speed = 0.0
    return _turn_and_go(wp, meta, segs, circs, pose, turn, speed)


def action_bounds(task: str) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` float64 arrays of a real-valued task's action: steering
    ``[turn]``, vector ``[turn, speed]`` (turn in radians within ``+-TURN_MAX``, speed in
    ``[0, d]``).  The discrete task has no bounds (ConfigError)."""
    check_choice("task", task, TASKS, "tasks")
    if task == "steering":
        return np.array([-TURN_MAX]), np.array([TURN_MAX])
    if task == "vector":
        return np.array([-TURN_MAX, 0.0]), np.array([TURN_MAX, D_MOVE])
    raise ConfigError("task 'discrete' has six discrete actions, not real-valued bounds")


@njit(cache=True, error_model="numpy")
def final_payoff(wp, meta, pose, outcome):
    """The end-of-trial payoff (section 4.3): GOAL 1, CRASH ``0.5 exp(-2 d_goal/size)``,
    TIMEOUT that + 0.3, anything else 0."""
    if outcome == GOAL:
        return 1.0
    if outcome != CRASH and outcome != TIMEOUT:
        return 0.0
    vx = pose[0] - meta[M_GOAL_X]
    vy = pose[1] - meta[M_GOAL_Y]
    p = 0.5 * math.exp(-2.0 * math.sqrt(vx * vx + vy * vy) / wp[W_SIZE])
    if outcome == TIMEOUT:
        p += 0.3
    return p


# --------------------------------------------------------------------------------------------
# the world's parameters

#: per kind: size, gap, r_max, r_min, n_obstacles (A.2.1; 'big': the choice in the docstring)
KIND_DEFAULTS = {
    "training": (40.0, 2.0, 5.0, 2.5, 4),
    "circles": (100.0, 2.0, 10.0, 2.5, 29),
    "big": (100.0, 2.0, 5.0, 2.5, 40),
}
#: the gap of fixed rooms (the start rule and the free-place test)
FILE_GAP = 2.0


@dataclass(frozen=True)
class RobotWorld:
    """The robot world's options, validated; ``params_array()`` gives the kernels' ``wp``.

    ``size``, ``gap``, ``r_max``, ``r_min`` and ``n_obstacles`` default (``None``) to the
    kind's values (:data:`KIND_DEFAULTS`); for ``kind="file"`` the size is the room file's
    and only ``gap`` may be set (the obstacles are the file's).  ``room_file`` is a path or
    the name of a built-in room (:data:`sarsalab.envs.robot_rooms.BUILTIN_ROOMS`).

    ``task`` is the action set (:data:`TASKS`, module docstring): ``"discrete"`` (chapter
    4), ``"steering"`` or ``"vector"`` (chapter 5, :func:`move_real`, :func:`action_bounds`);
    the jump is a discrete action, so ``jump`` needs the discrete task.  ``to_dict()``
    always lists ``task``: the stored runs' configuration hashes do not come from
    ``to_dict()`` (:mod:`sarsalab.experiments.robot` writes each run's world out
    explicitly), and older saved controllers without it load as ``"discrete"``.
    """

    kind: str = "training"
    crash: str = "forward"
    damaged: bool = False
    max_steps: int = 200
    jump: bool = False
    room_file: str | None = None
    size: float | None = None
    gap: float | None = None
    r_max: float | None = None
    r_min: float | None = None
    n_obstacles: int | None = None
    task: str = "discrete"
    _room: object = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        check_choice("kind", self.kind, KINDS, "world kinds")
        check_choice("crash", self.crash, CRASH_MODES, "crash modes")
        check_choice("task", self.task, TASKS, "tasks")
        for name in ("damaged", "jump"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ConfigError(f"{name} must be true or false, got {getattr(self, name)!r}")
            set_(self, name, bool(getattr(self, name)))
        set_(self, "max_steps", check_int("max_steps", self.max_steps, 1, 10_000_000))
        if self.jump and self.task != "discrete":
            raise ConfigError(
                f"jump is a discrete action: it needs task 'discrete', not {self.task!r}"
            )
        if self.kind == "file":
            if self.room_file is None:
                raise ConfigError("room_file is required for kind 'file' (a path or a name)")
            for name in ("r_max", "r_min", "n_obstacles"):
                if getattr(self, name) is not None:
                    raise ConfigError(
                        f"{name} cannot be set for kind 'file': the obstacles are the file's"
                    )
            from sarsalab.envs.robot_rooms import load_room

            room = load_room(self.room_file)
            if self.size is not None and float(self.size) != room.size:
                raise ConfigError(
                    f"size = {self.size!r} conflicts with the room file's size {room.size:g}"
                )
            set_(self, "_room", room)
            set_(self, "room_file", str(self.room_file))
            set_(self, "size", float(room.size))
            gap = FILE_GAP if self.gap is None else self.gap
            set_(self, "gap", check_range("gap", gap, 0.0, room.size / 4, lo_open=True))
            room.fill(self.gap, *new_room_arrays())  # refuses a room the gap leaves no place in
            return
        if self.room_file is not None:
            raise ConfigError(f"room_file is only for kind 'file', not {self.kind!r}")
        size0, gap0, rmax0, rmin0, n0 = KIND_DEFAULTS[self.kind]
        size = check_range("size", size0 if self.size is None else self.size, 5.0, 1000.0)
        gap = check_range(
            "gap", gap0 if self.gap is None else self.gap, 0.0, size / 4, lo_open=True
        )
        r_max = check_range(
            "r_max", rmax0 if self.r_max is None else self.r_max, 0.0, size / 2 - gap,
            lo_open=True, hi_open=True,
        )  # fmt: skip
        r_min = check_range(
            "r_min", rmin0 if self.r_min is None else self.r_min, 0.0, r_max, lo_open=True
        )
        hi = MAX_OBSTACLES if self.kind != "circles" else MAX_CIRCS
        n = check_int("n_obstacles", n0 if self.n_obstacles is None else self.n_obstacles, 0, hi)
        for name, value in (
            ("size", size), ("gap", gap), ("r_max", r_max), ("r_min", r_min), ("n_obstacles", n)
        ):  # fmt: skip
            set_(self, name, value)

    @property
    def n_actions(self) -> int:
        """The discrete actions a Q-learner chooses from: the six moves (7 with the jump);
        on the steering task the three forward moves 0-2 (turn +15, 0, -15 degrees, then
        move d), fig. 5.4's fixed-action reference."""
        if self.task == "steering":
            return 3
        return N_MOVES + 1 if self.jump else N_MOVES

    @property
    def action_dim(self) -> int:
        """The components of a real-valued action: 0 (discrete), 1 (steering), 2 (vector)."""
        return TASKS.index(self.task)

    @property
    def room(self):
        """The fixed room (:class:`sarsalab.envs.robot_rooms.Room`), or None."""
        return self._room

    def to_dict(self) -> dict:
        """Every option, JSON-able; ``RobotWorld(**d)`` rebuilds the world."""
        d = asdict(self)
        d.pop("_room")
        return d

    def params_array(self) -> np.ndarray:
        """The kernels' world parameters ``wp`` (float64[WP_LEN], index constants W_*)."""
        wp = np.zeros(WP_LEN)
        wp[W_SIZE] = self.size
        wp[W_GAP] = self.gap
        wp[W_RMAX] = self.r_max if self.r_max is not None else 0.0
        wp[W_RMIN] = self.r_min if self.r_min is not None else 0.0
        wp[W_NOBST] = self.n_obstacles if self.n_obstacles is not None else 0
        wp[W_KIND] = KINDS.index(self.kind)
        wp[W_CRASH] = CRASH_MODES.index(self.crash)
        wp[W_DAMAGED] = float(self.damaged)
        wp[W_D] = D_MOVE
        wp[W_GOAL_R] = GOAL_RADIUS
        wp[W_CRASH_R] = CRASH_RADIUS
        wp[W_JUMP] = float(self.jump)
        wp[W_NSTARTS] = 0 if self._room is None else len(self._room.starts)
        wp[W_MAXSTEPS] = self.max_steps
        wp[W_TRIES] = MAX_TRIES
        wp[W_TASK] = TASKS.index(self.task)
        return wp

    def new_room(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The room arrays ``(meta, segs, circs, bounds)``: empty for generated kinds
        (``generate_room`` fills them), filled from the room file for kind 'file'."""
        arrays = new_room_arrays()
        if self._room is not None:
            self._room.fill(self.gap, *arrays)
        return arrays


def room_arrays_summary(meta: np.ndarray) -> dict:
    """The counts stored in ``meta`` (for messages and tests)."""
    return {
        "goal": (float(meta[M_GOAL_X]), float(meta[M_GOAL_Y])),
        "n_segs": int(meta[M_NSEGS]),
        "n_circs": int(meta[M_NCIRCS]),
        "n_bounds": int(meta[M_NBOUNDS]),
        "n_groups": int(meta[M_NGROUPS]),
        "n_starts": int(meta[M_NSTARTS]),
        "capped": int(meta[M_CAPPED]),
    }


def room_polygons(meta: np.ndarray, segs: np.ndarray) -> list[np.ndarray]:
    """The obstacle polygons of room arrays as ``(k, 2)`` vertex arrays: group ``g`` of
    ``meta`` ends one past its last edge, and edge ``i`` of a polygon runs from its vertex
    ``i`` to vertex ``i + 1``, so the vertices are the edges' first points."""
    polys, start = [], 0
    for g in range(int(meta[M_NGROUPS])):
        end = int(meta[M_GROUPS + 4 * g + 3])
        if end > start:
            polys.append(np.asarray(segs[start:end, :2], dtype=np.float64).copy())
        start = end
    return polys
