"""The robot world's compiled kernels: geometry, room generation, sensors, coding and
dynamics (thesis chapter 4 and appendix A.2; the package docstring says what each does).

The agent-facing kernels take the records of :mod:`sarsalab.envs.robot.records`: a
``World`` (the room) and a ``Body`` (pose and raw sensors), plus a uint64[2] stream of
:mod:`sarsalab._rng`::

    generate_room(world, rng, body)     a new room and start pose (ROOMS stream)
    observe(world, body, inputs)        sense + encode: the 26 inputs
    move(world, body, action, rng)      one discrete step (EVENTS stream for the jump)
    move_real(world, body, turn, speed, rng)   one real-valued step (chapter 5)
    final_payoff(world, body, outcome)  the end-of-trial payoff

They allocate nothing and slice nothing, so a learner's loop can call them with numba's
reference counting off.  ``ray`` and ``clearance`` are the geometric primitives (room
arrays and a point only).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sarsalab import _rng
from sarsalab.envs.robot.layout import (
    ANGLE_BRANCH,
    ANGLE_CLAMPED,
    ANGLE_N,
    ANGLE_R,
    ANGLE_UNCLAMPED,
    CENTRES_LITERAL,
    CIRCLES,
    CRASH,
    CRASH_FORWARD,
    CRASH_MOVING_RAYS,
    CRASH_MOVING_SWEPT,
    CRASH_OBSTACLES,
    CRASH_PROXIMITY,
    CRASH_RAYS,
    FIXED,
    GOAL,
    GOAL_N,
    GOAL_R,
    JUMP,
    M_CAPPED,
    M_GOAL0_X,
    M_GOAL0_Y,
    M_GOAL_X,
    M_GOAL_Y,
    M_GROUPS,
    M_NBOUNDS,
    M_NCIRCS,
    M_NGROUPS,
    M_NSEGS,
    M_NSTARTS,
    M_STARTS,
    N_RANGES,
    ORDER_MOVE_FIRST,
    R_GOAL_ANGLE,
    R_GOAL_DIST,
    RANGE_ANGLES,
    RANGE_N,
    RANGE_R,
    RUNNING,
    TIMEOUT,
    TURN,
    TURN_MAX,
    W_CENTRES,
    W_CODING,
    W_CRASH,
    W_CRASH_R,
    W_D,
    W_DAMAGED,
    W_GAP,
    W_GOAL_R,
    W_KIND,
    W_NOBST,
    W_ORDER,
    W_RANGE_R,
    W_RMAX,
    W_RMIN,
    W_SIZE,
    W_TRIES,
)

_RANGE_COS = np.cos(RANGE_ANGLES)
_RANGE_SIN = np.sin(RANGE_ANGLES)
# coarse coding: w = 4N/r for each value; exp(-w b_n) = exp(-2 (2n - 1)) whatever N and r
# (the ranges' r is the world's, wp[W_RANGE_R]; A.2's r = 8 gives encode's default)
_W_RANGE_A2 = 4.0 * RANGE_N / RANGE_R
_W_GOAL = 4.0 * GOAL_N / GOAL_R
_W_ANGLE = 4.0 * ANGLE_N / ANGLE_R
_C1, _C2, _C3, _C4, _C5 = (math.exp(-2.0 * (2 * n - 1)) for n in range(1, 6))
_EXP_MAX = 700.0  # exp(700) is finite; beyond it every unit is 0 anyway
_PI = math.pi
_TWO_PI = 2.0 * math.pi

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


@njit(cache=True, error_model="numpy", _nrt=False)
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


@njit(cache=True, inline="always", error_model="numpy")
def _point_segment(px, py, ax, ay, bx, by):
    """Distance from ``(px, py)`` to the segment ``(ax, ay)-(bx, by)``."""
    ex = bx - ax
    ey = by - ay
    wx = px - ax
    wy = py - ay
    ee = ex * ex + ey * ey
    u = (wx * ex + wy * ey) / ee if ee > 0.0 else 0.0
    if u < 0.0:
        u = 0.0
    elif u > 1.0:
        u = 1.0
    qx = wx - u * ex
    qy = wy - u * ey
    return math.sqrt(qx * qx + qy * qy)


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def _nearest_obstacle(meta, segs, circs, x, y, best):
    """The smaller of ``best`` and the distance from ``(x, y)`` to the nearest polygon edge
    or circle (negative inside a circle); polygons whose bounding circle lies farther than
    ``best`` are skipped."""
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
            dist = _point_segment(x, y, segs[i, 0], segs[i, 1], segs[i, 2], segs[i, 3])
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


@njit(cache=True, error_model="numpy", _nrt=False)
def clearance(size, meta, segs, circs, x, y):
    """Distance from ``(x, y)`` to the nearest polygon edge, circle or wall (negative
    outside the room or inside a circle)."""
    return _nearest_obstacle(meta, segs, circs, x, y, min(x, size - x, y, size - y))


@njit(cache=True, error_model="numpy", _nrt=False)
def obstacle_clearance(meta, segs, circs, x, y):
    """Distance from ``(x, y)`` to the nearest polygon edge or circle, the room's walls
    left out (infinite in a room without obstacles)."""
    return _nearest_obstacle(meta, segs, circs, x, y, np.inf)


@njit(cache=True, inline="always", error_model="numpy")
def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def _segments_cross(ax, ay, bx, by, cx, cy, dx, dy):
    """True if the segments ``a-b`` and ``c-d`` meet (touching included)."""
    d1 = _cross(bx - ax, by - ay, cx - ax, cy - ay)
    d2 = _cross(bx - ax, by - ay, dx - ax, dy - ay)
    d3 = _cross(dx - cx, dy - cy, ax - cx, ay - cy)
    d4 = _cross(dx - cx, dy - cy, bx - cx, by - cy)
    if ((d1 > 0.0 and d2 < 0.0) or (d1 < 0.0 and d2 > 0.0)) and (
        (d3 > 0.0 and d4 < 0.0) or (d3 < 0.0 and d4 > 0.0)
    ):
        return True
    # collinear or touching: an end point lies on the other segment
    return (
        _point_segment(cx, cy, ax, ay, bx, by) == 0.0
        or _point_segment(dx, dy, ax, ay, bx, by) == 0.0
        or _point_segment(ax, ay, cx, cy, dx, dy) == 0.0
        or _point_segment(bx, by, cx, cy, dx, dy) == 0.0
    )


@njit(cache=True, error_model="numpy", _nrt=False)
def swept_clearance(meta, segs, circs, x0, y0, x1, y1):
    """Distance from the move segment ``(x0, y0)-(x1, y1)`` to the nearest polygon edge or
    circle (0 where it crosses an edge; negative where it enters a circle), the walls left
    out; a zero-length move is the point's :func:`obstacle_clearance`."""
    best = np.inf
    first = 0
    for g in range(int(meta[M_NGROUPS])):
        base = M_GROUPS + 4 * g
        end = int(meta[base + 3])
        cx = meta[base]
        cy = meta[base + 1]
        if _point_segment(cx, cy, x0, y0, x1, y1) - meta[base + 2] >= best:
            first = end
            continue
        for i in range(first, end):
            ax = segs[i, 0]
            ay = segs[i, 1]
            bx = segs[i, 2]
            by = segs[i, 3]
            if _segments_cross(x0, y0, x1, y1, ax, ay, bx, by):
                return 0.0
            dist = min(
                _point_segment(x0, y0, ax, ay, bx, by),
                _point_segment(x1, y1, ax, ay, bx, by),
                _point_segment(ax, ay, x0, y0, x1, y1),
                _point_segment(bx, by, x0, y0, x1, y1),
            )
            if dist < best:
                best = dist
        first = end
    for i in range(int(meta[M_NCIRCS])):
        dist = _point_segment(circs[i, 0], circs[i, 1], x0, y0, x1, y1) - circs[i, 2]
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


@njit(cache=True, error_model="numpy", _nrt=False)
def free_place(world, rng, pose):
    """The start rule (A.2.1): uniform points in the room until one is more than ``gap``
    from every bounding circle and from the walls; written to ``pose[0:2]``, heading
    untouched.  After ``W_TRIES`` draws the best candidate is used, ``meta[M_CAPPED]``
    is incremented and False returned."""
    wp = world.wp
    meta = world.meta
    bounds = world.bounds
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


@njit(cache=True, error_model="numpy", _nrt=False)
def new_goal(world, rng):
    """A fresh goal uniform in the room and not inside any bounding circle (the catcher's
    target); written to ``meta[M_GOAL_X], meta[M_GOAL_Y]``.  Capped like free_place."""
    wp = world.wp
    meta = world.meta
    bounds = world.bounds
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


@njit(cache=True, error_model="numpy", _nrt=False)
def generate_room(world, rng, body):
    """A new room in ``world`` and a start pose for ``body`` (A.2.1, see the package
    docstring), drawn from ``rng`` (the ROOMS stream) only.  Fixed rooms keep their goal
    and obstacles and draw the start pose only: one of the stored poses uniformly, or the
    start rule and a uniform heading if there are none."""
    wp, meta, segs, circs, bounds = world
    pose = body.pose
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
            free_place(world, rng, pose)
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
    # obstacle centres per axis: "inside" [r_max + gap, size - r_max - gap]; "literal"
    # (A.2.1 as printed) [gap, size - 2 (r_max + gap) + gap]; the same span either way
    span = size - 2.0 * (rmax + gap)
    lo = gap if wp[W_CENTRES] == CENTRES_LITERAL else rmax + gap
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
    free_place(world, rng, pose)
    pose[2] = _TWO_PI * _rng.uniform(rng)


# --------------------------------------------------------------------------------------------
# compiled sensors and coding


@njit(cache=True, error_model="numpy", _nrt=False)
def sense(world, x, y, heading, raw):
    """The seven raw sensor values of pose ``(x, y, heading)`` into ``raw`` (section 4.2):
    five exact ranges, the goal distance and the goal angle psi (see the package docstring;
    damaged: no mod)."""
    wp = world.wp
    meta = world.meta
    segs = world.segs
    circs = world.circs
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


@njit(cache=True, inline="always", error_model="numpy")
def _angle_halves(psi, coding):
    """The values ``(u_left, u_right)`` the goal angle ``psi`` feeds the two halves of its
    coding, by ``coding`` (ANGLE_CODINGS; the package docstring)."""
    if coding == ANGLE_CLAMPED:
        u_left = _PI - psi if 0.0 <= psi <= _PI else _PI
        u_right = psi - _PI if _PI <= psi < _TWO_PI else _PI
    elif coding == ANGLE_BRANCH:
        u_left = _PI - psi if psi <= _PI else _PI
        u_right = psi - _PI if _PI <= psi < _TWO_PI else _PI
    elif coding == ANGLE_UNCLAMPED:
        u_left = _PI - psi if psi <= _PI else _PI
        u_right = psi - _PI if (psi >= _PI or psi < 0.0) else _PI
    else:  # literal: pi - psi and psi - pi, whatever psi
        u_left = _PI - psi
        u_right = psi - _PI
    return u_left, u_right


@njit(cache=True, error_model="numpy", _nrt=False)
def encode(raw, inputs, coding, w_range=_W_RANGE_A2):
    """Coarse-code ``raw[7]`` into ``inputs[26]`` (eqs. A.4-A.6, NOTES.md reading: units
    ``1 / (1 + exp(w (x - b_n)))`` come on as the value gets small; order in the package
    docstring), the goal angle by ``coding`` (an ANGLE_CODINGS index), the ranges with
    ``w_range`` = 4 N / r (A.2's r = 8: 1.5).  One exp per value."""
    for i in range(N_RANGES):
        _units3(raw[i], w_range, inputs, 3 * i)
    e = math.exp(min(_W_GOAL * raw[R_GOAL_DIST], _EXP_MAX))
    inputs[15] = 1.0 / (1.0 + e * _C1)
    inputs[16] = 1.0 / (1.0 + e * _C2)
    inputs[17] = 1.0 / (1.0 + e * _C3)
    inputs[18] = 1.0 / (1.0 + e * _C4)
    inputs[19] = 1.0 / (1.0 + e * _C5)
    u_left, u_right = _angle_halves(raw[R_GOAL_ANGLE], coding)
    _units3(u_left, _W_ANGLE, inputs, 20)
    _units3(u_right, _W_ANGLE, inputs, 23)


@njit(cache=True, error_model="numpy", _nrt=False)
def observe(world, body, inputs):
    """sense + encode: ``body.raw`` and the 26 ``inputs`` at ``body.pose``."""
    pose = body.pose
    sense(world, pose[0], pose[1], pose[2], body.raw)
    wp = world.wp
    encode(body.raw, inputs, int(wp[W_CODING]), (4.0 * RANGE_N) / wp[W_RANGE_R])


# --------------------------------------------------------------------------------------------
# compiled dynamics and payoffs


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def _rays_under(world, x, y, heading, radius):
    """True if one of the five range rays at pose ``(x, y, heading)`` reads less than
    ``radius`` (the same rays as :func:`sense`)."""
    wp = world.wp
    th = _wrap_angle(heading)
    c0 = math.cos(th)
    s0 = math.sin(th)
    for i in range(N_RANGES):
        ca = _RANGE_COS[i]
        sa = _RANGE_SIN[i]
        d = ray(wp[W_SIZE], world.meta, world.segs, world.circs, x, y, c0 * ca - s0 * sa,
                s0 * ca + c0 * sa)  # fmt: skip
        if d < radius:
            return True
    return False


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def _land(world, pose, x, y, nx, ny, ahead, mh):
    """The end of a step from ``(x, y)`` to ``(nx, ny)`` along the heading ``mh``, the new
    heading ``pose[2]`` already set: the goal test, then the crash test of ``wp[W_CRASH]``
    with radius ``wp[W_CRASH_R]`` (the package docstring); writes the position that results.

    forward: only a move (``ahead``, the distance moved, positive) crashes, when the range
    along ``mh`` from ``(x, y)`` is less than ``ahead + radius``; the robot keeps its
    place.  The other readings move the robot to ``(nx, ny)`` and test it there:
    proximity, its clearance (walls included) under the radius; obstacles, its distance to
    an obstacle under the radius or the room left; swept, the move segment's distance to
    an obstacle under the radius or the room left; rays, one of the five range rays at the
    new pose under the radius; moving-rays and moving-swept, rays and swept for a step that
    moves (``ahead > 0``), none for one that does not."""
    wp = world.wp
    meta = world.meta
    segs = world.segs
    circs = world.circs
    vx = nx - meta[M_GOAL_X]
    vy = ny - meta[M_GOAL_Y]
    gr = wp[W_GOAL_R]
    if vx * vx + vy * vy <= gr * gr:
        pose[0] = nx
        pose[1] = ny
        return GOAL
    size = wp[W_SIZE]
    mode = wp[W_CRASH]
    radius = wp[W_CRASH_R]
    if mode == CRASH_FORWARD:
        if ahead > 0.0:
            if ray(size, meta, segs, circs, x, y, math.cos(mh), math.sin(mh)) < ahead + radius:
                return CRASH
        pose[0] = nx
        pose[1] = ny
        return RUNNING
    pose[0] = nx
    pose[1] = ny
    if mode == CRASH_PROXIMITY:
        crashed = clearance(size, meta, segs, circs, nx, ny) < radius
    elif mode == CRASH_RAYS:
        crashed = _rays_under(world, nx, ny, pose[2], radius)
    elif ahead == 0.0 and (mode == CRASH_MOVING_RAYS or mode == CRASH_MOVING_SWEPT):
        crashed = False  # a turn or a stay on the spot (or a jump) never crashes
    elif mode == CRASH_MOVING_RAYS:
        crashed = _rays_under(world, nx, ny, pose[2], radius)
    elif nx < 0.0 or nx > size or ny < 0.0 or ny > size:
        crashed = True  # obstacles, swept: the walls count when the robot leaves the room
    elif mode == CRASH_OBSTACLES or ahead == 0.0:  # a jump or a turn: no segment swept
        crashed = obstacle_clearance(meta, segs, circs, nx, ny) < radius
    else:
        crashed = swept_clearance(meta, segs, circs, x, y, nx, ny) < radius
    return CRASH if crashed else RUNNING


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def _turn_and_go(world, pose, turn, speed):
    """Turn by ``turn`` and move ``speed`` (both already in range): the move goes along the
    new heading (``wp[W_ORDER]`` turn-first) or the old one (move-first)."""
    x = pose[0]
    y = pose[1]
    h = _wrap_angle(pose[2] + turn)
    mh = pose[2] if world.wp[W_ORDER] == ORDER_MOVE_FIRST else h
    pose[2] = h
    nx = x
    ny = y
    if speed > 0.0:
        nx = x + speed * math.cos(mh)
        ny = y + speed * math.sin(mh)
    return _land(world, pose, x, y, nx, ny, speed, mh)


@njit(cache=True, error_model="numpy", _nrt=False)
def move(world, body, action, rng):
    """One step of ``action`` from ``body.pose`` (changed in place); returns RUNNING, GOAL
    or CRASH.  Turn, then move; goal test before crash test; crash per ``wp[W_CRASH]``
    (package docstring).  ``rng`` (the EVENTS stream) is drawn only by JUMP.  Actions 0-5
    are :func:`move_real` with turn ``TURN * (1 - action % 3)`` and speed ``d`` (actions
    0-2) or 0 (3-5), through the same code."""
    pose = body.pose
    if action == JUMP:
        x = pose[0]
        y = pose[1]
        free_place(world, rng, pose)
        nx = pose[0]
        ny = pose[1]
        pose[0] = x
        pose[1] = y
        return _land(world, pose, x, y, nx, ny, 0.0, pose[2])
    speed = world.wp[W_D] if action < 3 else 0.0
    return _turn_and_go(world, pose, TURN * (1 - action % 3), speed)


@njit(cache=True, error_model="numpy", _nrt=False)
def move_real(world, body, turn, speed, rng):
    """One step of the real-valued action ``(turn, speed)`` from ``body.pose`` (changed in
    place); returns RUNNING, GOAL or CRASH.  Turn by ``turn`` radians (clipped to
    ``[-TURN_MAX, TURN_MAX]``), then move ``speed`` (clipped to ``[0, d]``) along the new
    heading; goal test before crash test; forward crash when ``speed > 0`` and the range
    ahead is less than ``speed + W_CRASH_R`` (the robot keeps its place and new heading),
    proximity crash when the end position's clearance is less than ``W_CRASH_R``.  The
    steering task passes ``speed = d``.  ``rng`` is not used (the same arguments as
    :func:`move`)."""
    if turn > TURN_MAX:
        turn = TURN_MAX
    elif turn < -TURN_MAX:
        turn = -TURN_MAX
    d = world.wp[W_D]
    if speed > d:
        speed = d
    elif speed < 0.0:
        speed = 0.0
    return _turn_and_go(world, body.pose, turn, speed)


@njit(cache=True, error_model="numpy", _nrt=False)
def final_payoff(world, body, outcome):
    """The end-of-trial payoff (section 4.3): GOAL 1, CRASH ``0.5 exp(-2 d_goal/size)``,
    TIMEOUT that + 0.3, anything else 0."""
    if outcome == GOAL:
        return 1.0
    if outcome != CRASH and outcome != TIMEOUT:
        return 0.0
    pose = body.pose
    meta = world.meta
    vx = pose[0] - meta[M_GOAL_X]
    vy = pose[1] - meta[M_GOAL_Y]
    p = 0.5 * math.exp(-2.0 * math.sqrt(vx * vx + vy * vy) / world.wp[W_SIZE])
    if outcome == TIMEOUT:
        p += 0.3
    return p
