"""Fixed robot rooms from JSON files (figs. 4.11-4.12: hand-built and concave layouts).

File format
-----------
One JSON object::

    {
      "size": 40,                                 # the room is [0, size]^2, 0 < size <= 1000
      "goal": [x, y],                             # strictly inside the room, in no obstacle
      "obstacles": [                              # may be empty
        {"polygon": [[x, y], [x, y], [x, y], ...]},   # >= 3 vertices, simple, concave allowed
        {"circle": [x, y, r]}                         # r > 0
      ],
      "starts": [[x, y, heading_degrees], ...],   # optional, at most 16
      "description": "free text"                  # optional
    }

Coordinates are the world's (x right, y up); headings are degrees counter-clockwise from
the x axis.  Every obstacle must lie inside the room (touching a wall is allowed).  A
polygon may be given in either orientation; it must be simple: no repeated vertices, no
two edges crossing or touching except neighbours at their shared vertex, no edge folding
back on the previous one, non-zero area.  Obstacles may overlap each other.  A start must
be outside every obstacle and more than the crash radius (1) from every edge, circle and
wall.  Without starts, each trial's start is drawn by the start rule (more than ``gap``
from every bounding circle and wall), which for a fixed room uses a conservative cover of
the obstacles by circles (see :meth:`Room.fill`).  Anything else (not JSON, a missing or
unknown field, a wrong type, a geometric fault) raises :class:`RoomError` naming the file,
the field (``obstacles[2].polygon``) and the reason.

Built-in rooms (``sarsalab/data/rooms``): ``corridor``, ``enclosure`` (the goal inside a
concave C-shaped obstacle), ``u-trap`` (a concave U facing the robot, goal behind it) and
``cluttered``.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from sarsalab.envs.robot import layout as R

BUILTIN_ROOMS = ("corridor", "enclosure", "u-trap", "cluttered")
_FIELDS = ("size", "goal", "obstacles", "starts", "description")


class RoomError(ValueError):
    """A room file that cannot be used; the message names the file, the field and why."""


# --------------------------------------------------------------------------------------------
# geometry helpers (NumPy, not per-step)


def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


def _orient(p, q, r) -> float:
    return _cross(q[0] - p[0], q[1] - p[1], r[0] - p[0], r[1] - p[1])


def _on_segment(p, q, r) -> bool:
    """r collinear with p-q lies within the segment's box."""
    return min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(p[1], q[1])


def segments_touch(p1, p2, q1, q2) -> bool:
    """True if the closed segments p1-p2 and q1-q2 share a point."""
    o1, o2 = _orient(p1, p2, q1), _orient(p1, p2, q2)
    o3, o4 = _orient(q1, q2, p1), _orient(q1, q2, p2)
    if ((o1 > 0 and o2 < 0) or (o1 < 0 and o2 > 0)) and (
        (o3 > 0 and o4 < 0) or (o3 < 0 and o4 > 0)
    ):
        return True
    return (
        (o1 == 0 and _on_segment(p1, p2, q1))
        or (o2 == 0 and _on_segment(p1, p2, q2))
        or (o3 == 0 and _on_segment(q1, q2, p1))
        or (o4 == 0 and _on_segment(q1, q2, p2))
    )


def point_in_polygon(poly: np.ndarray, px, py) -> np.ndarray:
    """Even-odd test of the points ``(px, py)`` (arrays) against polygon ``poly`` (k, 2)."""
    px = np.asarray(px, dtype=float)
    py = np.asarray(py, dtype=float)
    inside = np.zeros(np.broadcast(px, py).shape, dtype=bool)
    k = len(poly)
    for i in range(k):
        x1, y1 = poly[i]
        x2, y2 = poly[(i + 1) % k]
        if y1 == y2:
            continue
        crosses = (y1 > py) != (y2 > py)
        xc = x1 + (py - y1) * (x2 - x1) / (y2 - y1)
        inside ^= crosses & (px < xc)
    return inside


def segment_distance(seg: np.ndarray, px, py) -> np.ndarray:
    """Distances from the points ``(px, py)`` to the segment ``seg`` = (x1, y1, x2, y2)."""
    x1, y1, x2, y2 = seg
    ex, ey = x2 - x1, y2 - y1
    wx, wy = np.asarray(px) - x1, np.asarray(py) - y1
    ee = ex * ex + ey * ey
    u = np.clip((wx * ex + wy * ey) / ee, 0.0, 1.0) if ee > 0 else 0.0 * wx
    return np.hypot(wx - u * ex, wy - u * ey)


def polygon_edges(poly: np.ndarray) -> np.ndarray:
    """The (k, 4) edges of a closed polygon, vertex i to vertex i + 1."""
    return np.hstack([poly, np.roll(poly, -1, axis=0)])


# --------------------------------------------------------------------------------------------
# the room


@dataclass(frozen=True, eq=False)
class Room:
    """A validated fixed room (see the module docstring); ``starts`` in radians."""

    name: str
    size: float
    goal: tuple[float, float]
    polygons: tuple[np.ndarray, ...]
    circles: np.ndarray  # (m, 3)
    starts: np.ndarray  # (s, 3): x, y, heading (radians)
    description: str = ""

    def fill(
        self, gap: float, meta: np.ndarray, segs: np.ndarray, circs: np.ndarray, bounds: np.ndarray
    ) -> None:
        """Write the room into the kernels' arrays (``gap``: the start rule's gap).

        ``bounds`` (the start rule's and free-place test's circles) cover the obstacles
        conservatively: the circles themselves; for each polygon edge the circle on it as a
        diameter (a point within ``gap`` of the edge is within ``gap`` of that circle); and
        radius-0 circles on a square lattice of spacing ``gap`` at every lattice point inside
        a polygon deeper than ``gap (1 - 1/sqrt 2)``, so that any point deep inside a polygon
        is within ``gap`` of one of them.  A polygon's culling circle is centred on its
        bounding box and passes through its farthest vertex.
        """
        meta[:] = 0.0
        meta[R.M_GOAL_X] = meta[R.M_GOAL0_X] = self.goal[0]
        meta[R.M_GOAL_Y] = meta[R.M_GOAL0_Y] = self.goal[1]
        ns = 0
        nb = 0
        for g, poly in enumerate(self.polygons):
            edges = polygon_edges(poly)
            segs[ns : ns + len(edges)] = edges
            ns += len(edges)
            lo, hi = poly.min(axis=0), poly.max(axis=0)
            c = 0.5 * (lo + hi)
            base = R.M_GROUPS + 4 * g
            meta[base : base + 2] = c
            meta[base + 2] = np.hypot(*(poly - c).T).max() * (1 + 1e-12) + 1e-12
            meta[base + 3] = ns
        cover = [np.asarray(self.circles, dtype=float).reshape(-1, 3)]
        h = gap
        lattice = (np.arange(math.ceil(self.size / h)) + 0.5) * h
        gx, gy = np.meshgrid(lattice, lattice)
        gx, gy = gx.ravel(), gy.ravel()
        for poly in self.polygons:
            edges = polygon_edges(poly)
            mid = 0.5 * (edges[:, :2] + edges[:, 2:])
            half = 0.5 * np.hypot(edges[:, 2] - edges[:, 0], edges[:, 3] - edges[:, 1])
            cover.append(np.column_stack([mid, half]))
            inside = point_in_polygon(poly, gx, gy)
            if inside.any():
                px, py = gx[inside], gy[inside]
                depth = np.min([segment_distance(e, px, py) for e in edges], axis=0)
                deep = depth > gap * (1 - 1 / math.sqrt(2))
                cover.append(np.column_stack([px[deep], py[deep], np.zeros(deep.sum())]))
        cover = np.vstack(cover)
        nb = len(cover)
        if nb > R.MAX_BOUNDS:
            raise RoomError(
                f"{self.name}: obstacles: the polygons need {nb} covering circles for the "
                f"free-place test with gap {gap:g}, more than {R.MAX_BOUNDS}; use fewer or "
                "smaller polygons, or a larger gap"
            )
        bounds[:nb] = cover
        nc = len(self.circles)
        circs[:nc] = self.circles
        meta[R.M_NSEGS] = ns
        meta[R.M_NCIRCS] = nc
        meta[R.M_NBOUNDS] = nb
        meta[R.M_NGROUPS] = len(self.polygons)
        meta[R.M_NSTARTS] = len(self.starts)
        for i, s in enumerate(self.starts):
            meta[R.M_STARTS + 3 * i : R.M_STARTS + 3 * i + 3] = s
        if len(self.starts) == 0:
            fine = np.linspace(0.0, self.size, 201)
            fx, fy = np.meshgrid(fine, fine)
            fx, fy = fx.ravel(), fy.ravel()
            margin = np.minimum.reduce([fx, self.size - fx, fy, self.size - fy]) - gap
            for cx, cy, r in cover:
                margin = np.minimum(margin, np.hypot(fx - cx, fy - cy) - r - gap)
            if not (margin > 0).any():
                raise RoomError(
                    f"{self.name}: starts: the file lists no start poses and no place in the "
                    f"room is more than gap = {gap:g} from every obstacle and wall"
                )

    def to_dict(self) -> dict:
        """The room in the file format (headings in degrees)."""
        d = {
            "size": self.size,
            "goal": list(self.goal),
            "obstacles": [{"polygon": p.tolist()} for p in self.polygons]
            + [{"circle": c.tolist()} for c in self.circles],
        }
        if len(self.starts):
            d["starts"] = [[x, y, math.degrees(h)] for x, y, h in self.starts.tolist()]
        if self.description:
            d["description"] = self.description
        return d


# --------------------------------------------------------------------------------------------
# parsing and validation


def _fail(source: str, where: str, why: str):
    raise RoomError(f"{source}: {where}: {why}")


def _number(source, where, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        _fail(source, where, f"must be a number, got {json.dumps(v)}")
    if not math.isfinite(v):
        _fail(source, where, f"must be finite, got {v!r}")
    return float(v)


def _numbers(source, where, v, n: int, what: str) -> list[float]:
    if not isinstance(v, list) or len(v) != n:
        _fail(source, where, f"must be a list of {n} numbers {what}, got {json.dumps(v)}")
    return [_number(source, f"{where}[{i}]", x) for i, x in enumerate(v)]


def _check_polygon(source, where, poly: np.ndarray, size: float) -> None:
    k = len(poly)
    for i in range(k):
        x, y = poly[i]
        if not (0.0 <= x <= size and 0.0 <= y <= size):
            _fail(
                source,
                f"{where}[{i}]",
                f"vertex ({x:g}, {y:g}) is outside the room [0, {size:g}]^2",
            )
    for i in range(k):
        if np.array_equal(poly[i], poly[(i + 1) % k]):
            _fail(source, where, f"vertices {i} and {(i + 1) % k} coincide")
    for i in range(k):
        a, b, c = poly[i], poly[(i + 1) % k], poly[(i + 2) % k]
        ab, bc = b - a, c - b
        if _cross(ab[0], ab[1], bc[0], bc[1]) == 0 and ab @ bc < 0:
            _fail(source, where, f"self-intersecting: edge {(i + 1) % k} folds back on edge {i}")
    for i in range(k):
        for j in range(i + 2, k):
            if i == 0 and j == k - 1:
                continue  # neighbours through vertex 0
            if segments_touch(poly[i], poly[(i + 1) % k], poly[j], poly[(j + 1) % k]):
                _fail(source, where, f"self-intersecting: edges {i} and {j} cross or touch")
    x, y = poly[:, 0], poly[:, 1]
    area = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    if area <= 1e-12 * size * size:
        _fail(source, where, "has zero area")


def _inside_obstacle(room_polys, room_circs, x, y) -> tuple[int, float] | None:
    """``(obstacle index, clearance)`` of the nearest obstacle, or (index, -1) if inside."""
    best = (None, math.inf)
    idx = 0
    for poly in room_polys:
        if point_in_polygon(poly, x, y):
            return idx, -1.0
        d = min(float(segment_distance(e, x, y)) for e in polygon_edges(poly))
        if d < best[1]:
            best = (idx, d)
        idx += 1
    for cx, cy, r in room_circs:
        d = math.hypot(x - cx, y - cy) - r
        if d <= 0:
            return idx, -1.0
        if d < best[1]:
            best = (idx, d)
        idx += 1
    return best


def room_from_dict(d, source: str = "<room>") -> Room:
    """Validate a parsed room file (see the module docstring) and build the Room."""
    if not isinstance(d, dict):
        _fail(source, "top level", f"must be a JSON object, got {type(d).__name__}")
    for key in d:
        if key not in _FIELDS:
            _fail(source, key, f"unknown field; allowed fields are: {', '.join(_FIELDS)}")
    for key in ("size", "goal", "obstacles"):
        if key not in d:
            _fail(source, key, "missing (required: size, goal, obstacles)")
    size = _number(source, "size", d["size"])
    if not 0 < size <= 1000:
        _fail(source, "size", f"= {size:g} is out of range: allowed (0, 1000]")
    obstacles = d["obstacles"]
    if not isinstance(obstacles, list):
        _fail(source, "obstacles", f"must be a list, got {json.dumps(obstacles)}")
    polys: list[np.ndarray] = []
    circles: list[list[float]] = []
    order: list[tuple[str, int]] = []  # file index -> (kind, index)
    n_edges = 0
    for i, ob in enumerate(obstacles):
        where = f"obstacles[{i}]"
        if not isinstance(ob, dict) or len(ob) != 1 or next(iter(ob)) not in ("polygon", "circle"):
            _fail(source, where, 'must be {"polygon": [[x, y], ...]} or {"circle": [x, y, r]}')
        kind, value = next(iter(ob.items()))
        where = f"{where}.{kind}"
        if kind == "circle":
            x, y, r = _numbers(source, where, value, 3, "[x, y, r]")
            if r <= 0:
                _fail(source, f"{where}[2]", f"radius must be > 0, got {r:g}")
            if x - r < 0 or y - r < 0 or x + r > size or y + r > size:
                _fail(source, where, f"the circle reaches outside the room [0, {size:g}]^2")
            circles.append([x, y, r])
            order.append(("circle", len(circles) - 1))
            continue
        if not isinstance(value, list) or len(value) < 3:
            _fail(
                source,
                where,
                f"must be a list of at least 3 [x, y] vertices, got {json.dumps(value)}",
            )
        pts = [_numbers(source, f"{where}[{j}]", p, 2, "[x, y]") for j, p in enumerate(value)]
        poly = np.array(pts, dtype=float)
        _check_polygon(source, where, poly, size)
        polys.append(poly)
        order.append(("polygon", len(polys) - 1))
        n_edges += len(poly)
    if n_edges > R.MAX_SEGS:
        _fail(source, "obstacles", f"{n_edges} polygon edges, more than {R.MAX_SEGS}")
    if len(polys) > R.MAX_GROUPS:
        _fail(source, "obstacles", f"{len(polys)} polygons, more than {R.MAX_GROUPS}")
    if len(circles) > R.MAX_CIRCS:
        _fail(source, "obstacles", f"{len(circles)} circles, more than {R.MAX_CIRCS}")
    file_index = {v: i for i, v in enumerate(order)}

    def name_of(idx: int) -> str:
        key = ("polygon", idx) if idx < len(polys) else ("circle", idx - len(polys))
        return f"obstacles[{file_index[key]}]"

    circ_arr = np.array(circles, dtype=float).reshape(-1, 3)
    gx, gy = _numbers(source, "goal", d["goal"], 2, "[x, y]")
    if not (0 < gx < size and 0 < gy < size):
        _fail(source, "goal", f"({gx:g}, {gy:g}) is not inside the room (0, {size:g})^2")
    hit = _inside_obstacle(polys, circ_arr, gx, gy)
    if hit[0] is not None and hit[1] <= 0:
        _fail(source, "goal", f"({gx:g}, {gy:g}) is inside or on {name_of(hit[0])}")
    starts_in = d.get("starts", [])
    if not isinstance(starts_in, list):
        _fail(
            source,
            "starts",
            f"must be a list of [x, y, heading_degrees], got {json.dumps(starts_in)}",
        )
    if len(starts_in) > R.MAX_STARTS:
        _fail(source, "starts", f"{len(starts_in)} start poses, more than {R.MAX_STARTS}")
    starts = []
    for i, s in enumerate(starts_in):
        where = f"starts[{i}]"
        x, y, hdeg = _numbers(source, where, s, 3, "[x, y, heading_degrees]")
        wall = min(x, size - x, y, size - y)
        if wall <= R.CRASH_RADIUS:
            _fail(
                source, where,
                f"({x:g}, {y:g}) is {wall:g} from a wall: starts must be more than the crash "
                f"radius {R.CRASH_RADIUS:g} inside the room",
            )  # fmt: skip
        hit = _inside_obstacle(polys, circ_arr, x, y)
        if hit[0] is not None and hit[1] <= 0:
            _fail(source, where, f"({x:g}, {y:g}) is inside {name_of(hit[0])}")
        if hit[0] is not None and hit[1] <= R.CRASH_RADIUS:
            _fail(
                source, where,
                f"({x:g}, {y:g}) is {hit[1]:g} from {name_of(hit[0])}, too close: starts must "
                f"be more than the crash radius {R.CRASH_RADIUS:g} from every obstacle",
            )  # fmt: skip
        starts.append([x, y, math.radians(hdeg) % (2 * math.pi)])
    desc = d.get("description", "")
    if not isinstance(desc, str):
        _fail(source, "description", f"must be a string, got {json.dumps(desc)}")
    return Room(
        name=source,
        size=size,
        goal=(gx, gy),
        polygons=tuple(polys),
        circles=circ_arr,
        starts=np.array(starts, dtype=float).reshape(-1, 3),
        description=desc,
    )


def builtin_room_path(name: str):
    """The shipped file of built-in room ``name``."""
    return resources.files("sarsalab").joinpath(f"data/rooms/{name}.json")


def load_room(room: str | os.PathLike | Room) -> Room:
    """Load a room file, or a built-in room by name (:data:`BUILTIN_ROOMS`)."""
    if isinstance(room, Room):
        return room
    path = Path(room)
    if isinstance(room, str) and room in BUILTIN_ROOMS and not path.is_file():
        text = builtin_room_path(room).read_text()
        source = room
    else:
        if not path.is_file():
            raise RoomError(
                f"room {str(room)!r} is neither a built-in room ({', '.join(BUILTIN_ROOMS)}) "
                "nor a file"
            )
        source = str(path)
        text = path.read_text()
    try:
        d = json.loads(text)
    except json.JSONDecodeError as e:
        raise RoomError(f"{source}: not valid JSON: {e}") from None
    return room_from_dict(d, source)
