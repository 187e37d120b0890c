"""Plain-Python / NumPy twins of the robot world's kernels (tests and the NumPy benchmark).

Nothing here calls the compiled kernels of :mod:`sarsalab.envs.robot`; the sensors, the
coding and the dynamics are written again from the module docstring there, in a different
way, so the tests compare two implementations:

* :func:`sense_np` intersects all five rays with *all* edges, circles and walls at once
  (NumPy broadcasting, no culling, ``cos(theta + a)`` directly), exact;
* :func:`march_ranges` is brute-force ray marching: fixed small steps along each ray until
  a sample lies inside a polygon (even-odd test), inside a circle or outside the room, so
  the true range lies within one step below the marched one (:func:`sense_py` wraps it);
* :func:`clearance_np` is the distance to the nearest edge, circle or wall, point by point;
* :func:`encode_np` evaluates eq. A.4 (NOTES.md reading) unit by unit, one exp per unit;
* :func:`move_np` and :func:`free_place_py` are the dynamics and the start rule, drawing
  from :class:`sarsalab._rng.PyStream`, the bit-identical twin of the compiled stream;
  :func:`move_real_np` is the real-valued step ``(turn, speed)`` of chapter 5.

The room arrays (``meta``, ``segs``, ``circs``, ``bounds``) and ``wp`` are shared with the
compiled code: they are the data, not the method.
"""

from __future__ import annotations

import math

import numpy as np

from sarsalab._rng import PyStream
from sarsalab.envs import robot as R
from sarsalab.envs.robot import room_polygons

ANGLES_DEG = (-30.0, -15.0, 0.0, 15.0, 30.0)


# --------------------------------------------------------------------------------------------
# the room arrays, read back


def room_edges(meta: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """All polygon edges, (n, 4)."""
    return segs[: int(meta[R.M_NSEGS])]


def room_circles(meta: np.ndarray, circs: np.ndarray) -> np.ndarray:
    return circs[: int(meta[R.M_NCIRCS])]


# --------------------------------------------------------------------------------------------
# sensors


def _ray_directions(heading: float) -> np.ndarray:
    a = heading + np.radians(np.array(ANGLES_DEG))
    return np.column_stack([np.cos(a), np.sin(a)])


def sense_np(wp, meta, segs, circs, x: float, y: float, heading: float) -> np.ndarray:
    """The seven raw sensor values, exact, by brute-force intersection with everything."""
    size = wp[R.W_SIZE]
    d = _ray_directions(heading)  # (5, 2)
    dx, dy = d[:, 0:1], d[:, 1:2]
    with np.errstate(divide="ignore", invalid="ignore"):
        # walls: the four lines x = 0, x = size, y = 0, y = size
        tw = np.column_stack(
            [
                np.where(
                    d[:, 0] > 0, (size - x) / d[:, 0], np.where(d[:, 0] < 0, -x / d[:, 0], np.inf)
                ),
                np.where(
                    d[:, 1] > 0, (size - y) / d[:, 1], np.where(d[:, 1] < 0, -y / d[:, 1], np.inf)
                ),
            ]
        )
        best = np.maximum(tw.min(axis=1), 0.0)
        e = room_edges(meta, segs)
        if len(e):
            ax, ay = e[:, 0][None], e[:, 1][None]
            ex, ey = (e[:, 2] - e[:, 0])[None], (e[:, 3] - e[:, 1])[None]
            # solve (x, y) + t d = a + u (b - a) by Cramer's rule
            det = -dx * ey + dy * ex
            rx, ry = ax - x, ay - y
            t = (-rx * ey + ry * ex) / det
            u = (dx * ry - dy * rx) / det
            ok = (det != 0) & (t >= 0) & (u >= 0) & (u <= 1)
            best = np.minimum(best, np.where(ok, t, np.inf).min(axis=1))
        c = room_circles(meta, circs)
        if len(c):
            # |p + t d - c|^2 = r^2:  t^2 - 2 t (d . (c - p)) + |c - p|^2 - r^2 = 0
            cx, cy, r = c[:, 0][None] - x, c[:, 1][None] - y, c[:, 2][None]
            b = dx * cx + dy * cy
            q = cx * cx + cy * cy - r * r
            disc = b * b - q
            t = b - np.sqrt(disc)
            ok = (disc >= 0) & (t >= 0)
            inside = (q <= 0).any(axis=1)
            best = np.where(inside, 0.0, np.minimum(best, np.where(ok, t, np.inf).min(axis=1)))
    raw = np.empty(R.N_RAW)
    raw[:5] = best
    gx, gy = meta[R.M_GOAL_X], meta[R.M_GOAL_Y]
    raw[5] = math.hypot(gx - x, gy - y)
    phi = math.atan2(gy - y, gx - x) % (2 * math.pi)
    theta = heading % (2 * math.pi)
    psi = phi - theta
    if not wp[R.W_DAMAGED]:
        psi = psi % (2 * math.pi)
    raw[6] = psi
    return raw


def inside_solid(wp, meta, segs, circs, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """Points outside the room, inside a circle or inside a polygon (even-odd rule)."""
    size = wp[R.W_SIZE]
    hit = (px < 0) | (px > size) | (py < 0) | (py > size)
    for cx, cy, r in room_circles(meta, circs):
        hit |= (px - cx) ** 2 + (py - cy) ** 2 <= r * r
    for poly in room_polygons(meta, segs):
        inside = np.zeros(px.shape, dtype=bool)
        k = len(poly)
        for i in range(k):
            x1, y1 = poly[i]
            x2, y2 = poly[(i + 1) % k]
            if y1 == y2:
                continue
            crosses = (y1 > py) != (y2 > py)
            with np.errstate(divide="ignore", invalid="ignore"):
                xc = x1 + (py - y1) * (x2 - x1) / (y2 - y1)
            inside ^= crosses & (px < xc)
        hit |= inside
    return hit


def march_ranges(wp, meta, segs, circs, x, y, heading, step: float = 1e-3) -> np.ndarray:
    """Brute-force ray marching: for each ray the first sample ``t = k step`` (k >= 1) that
    lies in a solid.  The exact range is in ``(t - step, t]`` unless the ray clipped a
    corner thinner than a step."""
    out = np.empty(R.N_RANGES)
    size = wp[R.W_SIZE]
    chunk = 4096
    for i, (dx, dy) in enumerate(_ray_directions(heading)):
        k0 = 1
        while True:
            t = (np.arange(k0, k0 + chunk)) * step
            hit = inside_solid(wp, meta, segs, circs, x + t * dx, y + t * dy)
            if hit.any():
                out[i] = t[np.argmax(hit)]
                break
            k0 += chunk
            if k0 * step > 2 * size:  # pragma: no cover - the walls stop every ray
                out[i] = np.inf
                break
    return out


def sense_py(wp, meta, segs, circs, x, y, heading, step: float = 1e-3) -> np.ndarray:
    """The raw sensors with the ranges found by :func:`march_ranges` (goal values exact)."""
    raw = sense_np(wp, meta, segs, circs, x, y, heading)
    raw[:5] = march_ranges(wp, meta, segs, circs, x, y, heading, step)
    return raw


def clearance_np(wp, meta, segs, circs, px, py) -> np.ndarray:
    """Distance from each point to the nearest edge, circle or wall (negative outside the
    room or inside a circle)."""
    px = np.atleast_1d(np.asarray(px, dtype=float))
    py = np.atleast_1d(np.asarray(py, dtype=float))
    size = wp[R.W_SIZE]
    best = np.minimum.reduce([px, size - px, py, size - py])
    for x1, y1, x2, y2 in room_edges(meta, segs):
        ex, ey = x2 - x1, y2 - y1
        u = np.clip(((px - x1) * ex + (py - y1) * ey) / (ex * ex + ey * ey), 0, 1)
        best = np.minimum(best, np.hypot(px - x1 - u * ex, py - y1 - u * ey))
    for cx, cy, r in room_circles(meta, circs):
        best = np.minimum(best, np.hypot(px - cx, py - cy) - r)
    return best


# --------------------------------------------------------------------------------------------
# coding


def _units(x: float, n_units: int, r: float) -> list[float]:
    """Eq. A.4 with A.5-A.6, NOTES.md reading: 1 / (1 + exp(w_n (x - b_n)))."""
    w = 4 * n_units / r
    out = []
    for n in range(1, n_units + 1):
        b = (2 * n - 1) * r / (2 * n_units)
        z = w * (x - b)
        out.append(0.0 if z > 700 else 1.0 / (1.0 + math.exp(z)))
    return out


def angle_halves_py(psi: float, coding: str = "clamped") -> tuple[float, float]:
    """What the goal angle feeds the left and right halves, by the reading ``coding``
    (written from the package docstring's table, case by case)."""
    pi = math.pi
    in_left = 0.0 <= psi <= pi  # the normal sensor's left half, [0, pi]
    in_right = pi <= psi < 2 * pi
    if coding == "clamped":
        return (pi - psi if in_left else pi), (psi - pi if in_right else pi)
    if coding == "branch":
        return (pi - psi if psi <= pi else pi), (psi - pi if in_right else pi)
    if coding == "unclamped":
        return (pi - psi if psi <= pi else pi), (psi - pi if in_right or psi < 0.0 else pi)
    if coding == "literal":
        return pi - psi, psi - pi
    raise ValueError(f"unknown angle coding {coding!r}")


def encode_np(raw, coding: str = "clamped", range_r: float = 8.0) -> np.ndarray:
    """The 26 coded inputs of ``raw[7]``: 15 range units (sensor by sensor, over
    ``[0, range_r]``), 5 goal distance units, 3 left-angle units, 3 right-angle units."""
    out: list[float] = []
    for i in range(5):
        out += _units(float(raw[i]), 3, float(range_r))
    out += _units(float(raw[5]), 5, 25.0)
    left, right = angle_halves_py(float(raw[6]), coding)
    out += _units(left, 3, math.pi)
    out += _units(right, 3, math.pi)
    return np.array(out)


def observe_np(wp, meta, segs, circs, pose) -> tuple[np.ndarray, np.ndarray]:
    raw = sense_np(wp, meta, segs, circs, pose[0], pose[1], pose[2])
    return raw, encode_np(raw, R.ANGLE_CODINGS[int(wp[R.W_CODING])], float(wp[R.W_RANGE_R]))


# --------------------------------------------------------------------------------------------
# dynamics


def place_margin_np(wp, meta, bounds, px, py) -> float:
    """How far ``(px, py)`` is beyond ``gap`` from the walls and every bounding circle."""
    size, gap = wp[R.W_SIZE], wp[R.W_GAP]
    m = min(px, size - px, py, size - py) - gap
    for cx, cy, r in bounds[: int(meta[R.M_NBOUNDS])]:
        m = min(m, math.hypot(px - cx, py - cy) - r - gap)
    return m


def free_place_py(wp, rng: PyStream, meta, bounds, pose) -> bool:
    """The start rule with the attempts cap (best candidate when capped)."""
    size = wp[R.W_SIZE]
    best, bx, by = -math.inf, 0.5 * size, 0.5 * size
    for _ in range(int(wp[R.W_TRIES])):
        px = size * rng.uniform()
        py = size * rng.uniform()
        m = place_margin_np(wp, meta, bounds, px, py)
        if m > 0:
            pose[0], pose[1] = px, py
            return True
        if m > best:
            best, bx, by = m, px, py
    pose[0], pose[1] = bx, by
    meta[R.M_CAPPED] += 1
    return False


def _segment_distances_np(x0, y0, x1, y1, edges: np.ndarray) -> np.ndarray:
    """Distance from the segment ``(x0, y0)-(x1, y1)`` to each edge (rows x1, y1, x2, y2):
    0 where they cross, else the least of the four end-point-to-segment distances."""
    if len(edges) == 0:
        return np.zeros(0)
    ax, ay, bx, by = edges.T

    def point_seg(px, py, sx, sy, tx, ty):
        ex, ey = tx - sx, ty - sy
        ee = ex * ex + ey * ey
        dot = (px - sx) * ex + (py - sy) * ey
        u = np.clip(np.where(ee > 0, dot / np.where(ee > 0, ee, 1), 0), 0, 1)
        return np.hypot(px - sx - u * ex, py - sy - u * ey)

    def side(sx, sy, tx, ty, px, py):
        return np.sign((tx - sx) * (py - sy) - (ty - sy) * (px - sx))

    crosses = (side(x0, y0, x1, y1, ax, ay) * side(x0, y0, x1, y1, bx, by) < 0) & (
        side(ax, ay, bx, by, x0, y0) * side(ax, ay, bx, by, x1, y1) < 0
    )
    d = np.minimum.reduce([
        point_seg(x0, y0, ax, ay, bx, by), point_seg(x1, y1, ax, ay, bx, by),
        point_seg(ax, ay, x0, y0, x1, y1), point_seg(bx, by, x0, y0, x1, y1),
    ])  # fmt: skip
    return np.where(crosses, 0.0, d)


def crash_test_np(
    wp, meta, segs, circs, x, y, nx, ny, heading, moved: float, motion: float | None = None
) -> tuple[bool, bool]:
    """``(crashed, moves)`` of a step from ``(x, y)`` to ``(nx, ny)`` with the new
    ``heading``, ``moved`` the distance a forward move covers (0 for a turn or a jump) along
    ``motion`` (the heading moved along; ``heading`` unless the world moves first), by
    ``wp[W_CRASH]`` with radius ``wp[W_CRASH_R]`` (the package docstring's readings)."""
    mode = R.CRASH_MODES[int(wp[R.W_CRASH])]
    r = wp[R.W_CRASH_R]
    size = wp[R.W_SIZE]
    if mode == "forward":
        if moved > 0.0:
            along = heading if motion is None else motion
            ahead = sense_np(wp, meta, segs, circs, x, y, along)[2]
            return bool(ahead < moved + r), False
        return False, True
    if mode.startswith("moving-"):
        if moved == 0.0:
            return False, True  # a turn on the spot never crashes
        mode = mode.removeprefix("moving-")
    if mode == "proximity":
        return bool(clearance_np(wp, meta, segs, circs, nx, ny)[0] < r), True
    if mode == "rays":
        return bool((sense_np(wp, meta, segs, circs, nx, ny, heading)[:5] < r).any()), True
    if not (0.0 <= nx <= size and 0.0 <= ny <= size):
        return True, True
    edges = room_edges(meta, segs)
    circles = room_circles(meta, circs)
    if mode == "obstacles" or moved == 0.0:
        d = _segment_distances_np(nx, ny, nx, ny, edges)
        c = np.hypot(circles[:, 0] - nx, circles[:, 1] - ny) - circles[:, 2]
    else:
        d = _segment_distances_np(x, y, nx, ny, edges)
        c = np.array([
            _segment_distances_np(x, y, nx, ny, np.array([[cx, cy, cx, cy]]))[0] - cr
            for cx, cy, cr in circles
        ])  # fmt: skip
    least = min(d.min(initial=np.inf), c.min(initial=np.inf))
    return bool(least < r), True


def move_np(wp, meta, segs, circs, bounds, pose, action: int, rng: PyStream) -> int:
    """One step (module docstring of sarsalab.envs.robot); pose changed in place."""
    x, y = float(pose[0]), float(pose[1])
    forward = False
    if action == R.JUMP:
        spot = np.array(pose, dtype=float)
        free_place_py(wp, rng, meta, bounds, spot)
        nx, ny = spot[0], spot[1]
    else:
        turn = {0: 1, 1: 0, 2: -1}[action % 3] * math.radians(15.0)
        along = pose[2] if R.ORDERS[int(wp[R.W_ORDER])] == "move-first" else None
        h = (pose[2] + turn) % (2 * math.pi)
        pose[2] = h
        along = h if along is None else along
        nx, ny = x, y
        if action < 3:
            forward = True
            nx = x + wp[R.W_D] * math.cos(along)
            ny = y + wp[R.W_D] * math.sin(along)
    if math.hypot(nx - meta[R.M_GOAL_X], ny - meta[R.M_GOAL_Y]) <= wp[R.W_GOAL_R]:
        pose[0], pose[1] = nx, ny
        return R.GOAL
    moved = float(wp[R.W_D]) if forward else 0.0
    crashed, moves = crash_test_np(wp, meta, segs, circs, x, y, nx, ny, pose[2], moved,
                                   along if action != R.JUMP else None)  # fmt: skip
    if moves or not crashed:
        pose[0], pose[1] = nx, ny
    return R.CRASH if crashed else R.RUNNING


def move_real_np(wp, meta, segs, circs, bounds, pose, turn: float, speed: float, rng=None) -> int:
    """One real-valued step (chapter 5, module docstring of sarsalab.envs.robot): turn by
    ``turn`` clipped to +-15 degrees, move ``speed`` clipped to ``[0, d]``; goal first,
    then the crash test (:func:`crash_test_np`).  ``bounds`` and ``rng`` are unused."""
    lim = math.radians(15.0)
    turn = min(max(float(turn), -lim), lim)
    speed = min(max(float(speed), 0.0), float(wp[R.W_D]))
    x, y = float(pose[0]), float(pose[1])
    h = (pose[2] + turn) % (2 * math.pi)
    along = pose[2] if R.ORDERS[int(wp[R.W_ORDER])] == "move-first" else h
    pose[2] = h
    nx, ny = x + speed * math.cos(along), y + speed * math.sin(along)
    if math.hypot(nx - meta[R.M_GOAL_X], ny - meta[R.M_GOAL_Y]) <= wp[R.W_GOAL_R]:
        pose[0], pose[1] = nx, ny
        return R.GOAL
    crashed, moves = crash_test_np(wp, meta, segs, circs, x, y, nx, ny, h, speed, along)
    if moves or not crashed:
        pose[0], pose[1] = nx, ny
    return R.CRASH if crashed else R.RUNNING


def final_payoff_py(wp, meta, pose, outcome: int) -> float:
    if outcome == R.GOAL:
        return 1.0
    if outcome not in (R.CRASH, R.TIMEOUT):
        return 0.0
    d = math.hypot(pose[0] - meta[R.M_GOAL_X], pose[1] - meta[R.M_GOAL_Y])
    return 0.5 * math.exp(-2 * d / wp[R.W_SIZE]) + (0.3 if outcome == R.TIMEOUT else 0.0)
