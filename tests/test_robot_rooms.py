"""Tests for fixed robot rooms (sarsalab.envs.robot.rooms): the shipped rooms, the file
checks and their messages, and the compiled kernels in concave rooms."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from robot_records import body as _body
from robot_records import world as _world
from sarsalab import _rng
from sarsalab.envs import robot as R
from sarsalab.envs.robot.rooms import BUILTIN_ROOMS, RoomError, load_room, point_in_polygon
from sarsalab.reference.robot import clearance_np, inside_solid, march_ranges, sense_np

GOOD = {
    "size": 40,
    "goal": [30, 30],
    "obstacles": [
        {"polygon": [[10, 10], [20, 10], [20, 20], [15, 12], [10, 20]]},  # concave
        {"circle": [30, 10, 3]},
    ],
    "starts": [[5, 5, 90], [35, 20, 180]],
}


def _write(tmp_path, d, name="room.json"):
    p = tmp_path / name
    p.write_text(d if isinstance(d, str) else json.dumps(d))
    return p


def _with(**kw):
    d = json.loads(json.dumps(GOOD))
    for k, v in kw.items():
        if v is None:
            d.pop(k)
        else:
            d[k] = v
    return d


@pytest.mark.parametrize("name", BUILTIN_ROOMS)
def test_builtin_rooms_load_and_run(name):
    """Each shipped room loads, has 4-6 valid starts, and its start poses are drawn from
    the ROOMS stream; the obstacles and goal stay put from trial to trial."""
    world = R.RobotWorld(kind="file", room_file=name)
    room = world.room
    assert 4 <= len(room.starts) <= 6 and room.size == 40
    wp = world.params_array()
    meta, segs, circs, bounds = world.new_room()
    segs0 = segs.copy()
    rng = _rng.make_stream(0, R.ROOMS)
    pose = np.zeros(3)
    seen = set()
    for _ in range(60):
        R.generate_room(R.World(wp, meta, segs, circs, bounds), rng, _body(pose))
        seen.add(tuple(pose))
        assert (meta[R.M_GOAL_X], meta[R.M_GOAL_Y]) == room.goal
        # every start is clear of everything by more than the crash radius
        assert clearance_np(wp, meta, segs, circs, pose[0], pose[1])[0] > 1
        assert not inside_solid(wp, meta, segs, circs, pose[:1], pose[1:2])[0]
    np.testing.assert_array_equal(segs, segs0)
    assert seen == {tuple(s) for s in room.starts}


def test_concave_room_sensing_and_free_places(tmp_path):
    """In a room with a concave polygon the exact sensors match the NumPy twin and ray
    marching; without starts, free places (start rule, jump) are never inside or within
    gap of a polygon, even a big one."""
    d = _with(starts=None)
    d["obstacles"].append({"polygon": [[22, 22], [38, 22], [38, 26], [26, 26], [26, 38], [22, 38]]})
    world = R.RobotWorld(kind="file", room_file=str(_write(tmp_path, d)), jump=True)
    wp = world.params_array()
    meta, segs, circs, bounds = world.new_room()
    rng = _rng.make_stream(1, R.ROOMS)
    pose = np.zeros(3)
    raw = np.zeros(7)
    for i in range(400):
        R.generate_room(R.World(wp, meta, segs, circs, bounds), rng, _body(pose))
        assert meta[R.M_CAPPED] == 0
        assert clearance_np(wp, meta, segs, circs, pose[0], pose[1])[0] > wp[R.W_GAP]
        assert not inside_solid(wp, meta, segs, circs, pose[:1], pose[1:2])[0]
        R.sense(_world(wp, meta, segs, circs), *pose, raw)
        np.testing.assert_allclose(raw, sense_np(wp, meta, segs, circs, *pose), atol=1e-9)
        if i < 40:
            marched = march_ranges(wp, meta, segs, circs, *pose, step=1e-3)
            assert np.all(raw[:5] <= marched + 1e-9) and np.all(raw[:5] > marched - 2e-3)
    # a robot inside the concave polygon's bounding circle but outside the polygon (the
    # notch between its arms) still sees the arms
    R.sense(_world(wp, meta, segs, circs), 14.0, 18.0, -math.pi / 2, raw)
    assert raw[2] == pytest.approx(18.0 - 13.6)  # the notch edge from (15, 12) to (10, 20)
    np.testing.assert_allclose(raw, sense_np(wp, meta, segs, circs, 14.0, 18.0, -math.pi / 2))


def test_room_round_trip_and_names(tmp_path):
    room = load_room(_write(tmp_path, GOOD))
    assert len(room.polygons) == 1 and len(room.circles) == 1
    np.testing.assert_allclose(room.starts[:, 2], [math.pi / 2, math.pi])
    again = load_room(_write(tmp_path, room.to_dict(), "again.json"))
    np.testing.assert_array_equal(again.polygons[0], room.polygons[0])
    np.testing.assert_allclose(again.starts, room.starts)
    assert load_room("corridor").name == "corridor"
    assert R.RobotWorld(kind="file", room_file="enclosure").size == 40
    # the enclosure's goal is inside the C's hollow, outside the polygon itself
    enc = load_room("enclosure")
    assert not point_in_polygon(enc.polygons[0], *enc.goal)
    with pytest.raises(RoomError, match="neither a built-in room"):
        load_room("no-such-room")


BAD = [
    ("{not json", "not valid JSON"),
    ([1, 2], "top level"),
    (_with(goal=None), "goal: missing"),
    (_with(colour="red"), "colour: unknown field"),
    (_with(size="40"), "size: must be a number"),
    (_with(size=-3), "size: = -3 is out of range"),
    (_with(goal=[30]), "goal: must be a list of 2 numbers"),
    (_with(goal=[45, 5]), "goal: .* is not inside the room"),
    (_with(goal=[12, 12]), r"goal: .* inside or on obstacles\[0\]"),
    (_with(goal=[30, 10]), r"goal: .* inside or on obstacles\[1\]"),
    (_with(obstacles={"polygon": []}), "obstacles: must be a list"),
    (
        _with(obstacles=[{"polygon": [[1, 1], [5, 5]]}]),
        r"obstacles\[0\].polygon: must be a list of at least 3",
    ),
    (
        _with(obstacles=[{"polygon": [[1, 1], [5, 5], [5, "x"]]}]),
        r"obstacles\[0\].polygon\[2\]\[1\]: must be a number",
    ),
    (
        _with(obstacles=[{"polygon": [[1, 1], [5, 1], [1, 5], [5, 5]]}]),
        r"obstacles\[0\].polygon: self-intersecting",
    ),
    (
        _with(obstacles=[{"polygon": [[1, 1], [5, 1], [9, 1]]}]),
        r"obstacles\[0\].polygon: self-intersecting",
    ),
    (
        _with(obstacles=[{"polygon": [[1, 1], [5, 1], [5, 1], [1, 5]]}]),
        r"obstacles\[0\].polygon: vertices 1 and 2 coincide",
    ),
    (
        _with(obstacles=[{"polygon": [[1, 1], [45, 1], [1, 5]]}]),
        r"obstacles\[0\].polygon\[1\]: vertex .* outside the room",
    ),
    (
        _with(obstacles=[{"circle": [1, 20, 2]}]),
        r"obstacles\[0\].circle: the circle reaches outside",
    ),
    (_with(obstacles=[{"circle": [10, 20, 0]}]), r"obstacles\[0\].circle\[2\]: radius must be > 0"),
    (_with(obstacles=[{"circle": [10, 20]}]), r"obstacles\[0\].circle: must be a list of 3"),
    (_with(obstacles=[{"square": [1, 2]}]), r"obstacles\[0\]: must be"),
    (_with(obstacles=[{"circle": [5, 5, 1], "polygon": []}]), r"obstacles\[0\]: must be"),
    (_with(starts=[[5, 5, 0], [12, 11, 0]]), r"starts\[1\]: .* inside obstacles\[0\]"),
    (_with(starts=[[30, 13.5, 0]]), r"starts\[0\]: .* from obstacles\[1\], too close"),
    (_with(starts=[[0.5, 20, 0]]), r"starts\[0\]: .* from a wall"),
    (_with(starts=[[5, 5]]), r"starts\[0\]: must be a list of 3 numbers"),
    (_with(starts=[[5, 5, 0]] * 17), "starts: 17 start poses, more than 16"),
    (_with(description=3), "description: must be a string"),
]


@pytest.mark.parametrize("content, message", BAD)
def test_bad_room_files_are_refused_naming_the_field(tmp_path, content, message):
    path = _write(tmp_path, content, "bad-room.json")
    with pytest.raises(RoomError, match=message) as err:
        load_room(path)
    assert str(err.value).startswith(str(path))
    with pytest.raises(RoomError, match=message):  # through the world, too
        R.RobotWorld(kind="file", room_file=str(path))


def test_room_without_any_free_place_is_refused(tmp_path):
    d = _with(starts=None, obstacles=[{"polygon": [[0, 0], [40, 0], [40, 38], [0, 38]]}])
    d["goal"] = [20, 39]
    with pytest.raises(RoomError, match="starts: the file lists no start poses"):
        R.RobotWorld(kind="file", room_file=str(_write(tmp_path, d)))
