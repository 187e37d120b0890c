"""The replay viewer (`sarsalab show FILE --html`, issue 14 §2-3): the page's data are the
trajectories the existing path computes, the world's own sensor readings and actions that
reproduce the poses; the page is self-contained; in a real browser its buttons move the
robot (or the car) where the data say, and its canvas shows the room."""

from __future__ import annotations

import io
import json
import math
import re

import numpy as np
import pytest

import browser
from sarsalab.cli import main
from sarsalab.envs.robot import (
    Body,
    RobotWorld,
    World,
    clearance,
    move,
    move_real,
    new_body,
    observe,
    world_of,
)
from sarsalab.learners.controller import learner_of, load_controller
from sarsalab.report import replay

DATA_TAG = re.compile(r'<script type="application/json" id="replay-data">(.*?)</script>', re.S)


def page_data(path) -> dict:
    """The JSON embedded in a replay page, as the page reads it."""
    return json.loads(DATA_TAG.search(path.read_text(encoding="utf-8")).group(1))


def _show(capsys, *args) -> dict:
    assert main(["show", *map(str, args), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.fixture(scope="module")
def controller(tmp_path_factory):
    """A briefly trained chapter-4 controller (the same command as test_cli_robot's)."""
    path = tmp_path_factory.mktemp("ctrl") / "robot.npz"
    assert main(["train", "robot", "--trials", "300", "--seed", "3", "--save", str(path),
                 "--json"]) == 0  # fmt: skip
    return path


@pytest.fixture(scope="module")
def robot_page(controller, tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "replay.html"
    args = ["show", str(controller), "--html", str(path), "--rooms", "2", "--starts", "3",
            "--seed", "5"]  # fmt: skip
    assert main(args) == 0
    return path


@pytest.fixture(scope="module")
def catcher_page(controller, tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "catcher.html"
    args = ["show", str(controller), "--html", str(path), "--rooms", "1", "--starts", "2",
            "--target-speed", "0.5"]  # fmt: skip
    assert main(args) == 0
    return path


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    path = tmp_path_factory.mktemp("table") / "q.npz"
    assert main(["train", "--trials", "300", "--seed", "1", "--save", str(path)]) == 0
    return path


@pytest.fixture(scope="module")
def track_page(table, tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "track.html"
    assert main(["show", str(table), "--html", str(path), "--max-steps", "300"]) == 0
    return path


def _setup(controller):
    ctrl = load_controller(controller)
    params, _, trajectories = learner_of(ctrl.params)
    return ctrl, params, trajectories, RobotWorld.from_dict(dict(ctrl.world))


def _world(world: RobotWorld, data_room_arrays) -> World:
    return world_of(world.params_array(), data_room_arrays)


# --------------------------------------------------------------------------------------------
# the robot's data


def test_poses_are_the_trajectories_of_the_existing_path(controller, robot_page):
    """Room i of the page is the room of seed 5 + i that `trajectories` (what `show --out`
    draws) drives in: the same poses step for step, outcomes and lengths."""
    ctrl, params, trajectories, world = _setup(controller)
    data = page_data(robot_page)
    assert data["kind"] == "robot" and [r["seed"] for r in data["rooms"]] == [5, 6]
    for room in data["rooms"]:
        tr = trajectories(world, ctrl.weights, params, seed=room["seed"], starts=3,
                          max_steps=world.max_steps)  # fmt: skip
        assert len(room["runs"]) == 3
        assert room["goal"] == list(tr["goal"]) and room["size"] == tr["size"]
        assert len(room["polygons"]) == len(tr["polygons"])
        for run, path, outcome, steps in zip(room["runs"], tr["paths"], tr["outcomes"],
                                             tr["steps"], strict=True):  # fmt: skip
            np.testing.assert_array_equal(np.array(run["poses"]), path)
            assert run["outcome"] == outcome and run["steps"] == steps == len(path) - 1


def _room_arrays(tr):
    return tuple(np.array(a) for a in tr["room"])


def test_sensor_ranges_are_the_worlds_own_readings(controller, robot_page):
    """Each recorded range is what `observe` (the learner's own call) reads at that pose,
    and the ray's end, computed as the page draws it (heading + ray angle), lies on an
    obstacle or a wall."""
    ctrl, params, trajectories, world = _setup(controller)
    data = page_data(robot_page)
    room = data["rooms"][0]
    tr = trajectories(world, ctrl.weights, params, seed=room["seed"], starts=1,
                      max_steps=world.max_steps)  # fmt: skip
    w = _world(world, _room_arrays(tr))
    body, inputs = new_body(), np.zeros(26)
    size = room["size"]
    checked = 0
    for run in room["runs"]:
        for t, pose in enumerate(run["poses"]):
            body.pose[:] = pose
            observe(w, body, inputs)
            assert run["ranges"][t] == body.raw[:5].tolist()
            assert run["goal_distance"][t] == body.raw[5] and run["goal_angle"][t] == body.raw[6]
            x, y, h = pose
            for a, r in zip(data["ray_angles"], run["ranges"][t], strict=True):
                ex, ey = x + r * math.cos(h + a), y + r * math.sin(h + a)
                assert clearance(size, w.meta, w.segs, w.circs, ex, ey) < 1e-6
                checked += 1
    assert checked >= 5 * 3


def test_actions_fed_back_to_the_world_give_the_poses(controller, robot_page):
    """The discrete actions read from the poses, stepped through the world's `move` from
    the start pose, give every recorded pose bit for bit and the run's outcome."""
    from sarsalab.envs.robot import OUTCOME_NAMES, RUNNING

    ctrl, params, trajectories, world = _setup(controller)
    data = page_data(robot_page)
    events = np.array([1, 2], dtype=np.uint64)
    for room in data["rooms"]:
        tr = trajectories(world, ctrl.weights, params, seed=room["seed"], starts=1,
                          max_steps=world.max_steps)  # fmt: skip
        w = _world(world, _room_arrays(tr))
        for run in room["runs"]:
            assert len(run["action"]) == run["steps"] and None not in run["action"]
            body = Body(np.array(run["poses"][0]), np.zeros(7))
            out = RUNNING
            for t, a in enumerate(run["action"]):
                assert out == RUNNING
                out = move(w, body, a, events)
                np.testing.assert_array_equal(body.pose, run["poses"][t + 1])
            want = "running" if run["outcome"] == "timeout" else run["outcome"]
            assert OUTCOME_NAMES[out] == want


def test_the_catcher_page_holds_both_robots(controller, catcher_page):
    """The target's path is the trajectories' one, the catcher's goal readings are taken
    at the target, and the target's goal per step follows its list of goals."""
    ctrl, params, trajectories, world = _setup(controller)
    world = RobotWorld(**{**world.to_dict(), "max_steps": 500})
    data = page_data(catcher_page)
    assert data["catcher"] and data["target_speed"] == 0.5 and data["max_steps"] == 500
    room = data["rooms"][0]
    tr = trajectories(world, ctrl.weights, params, seed=0, starts=2, max_steps=500,
                      target_speed=0.5)  # fmt: skip
    for k, run in enumerate(room["runs"]):
        np.testing.assert_array_equal(np.array(run["poses"]), tr["paths"][k])
        np.testing.assert_array_equal(np.array(run["target"]), tr["targets"][k])
        p, q = np.array(run["poses"]), np.array(run["target"])
        np.testing.assert_allclose(run["goal_distance"], np.hypot(*(q - p)[:, :2].T), rtol=1e-12)
        goals = np.array(run["target_goal"])
        assert len(goals) == len(p)
        distinct = goals[np.r_[True, (goals[1:] != goals[:-1]).any(axis=1)]]
        np.testing.assert_array_equal(distinct, tr["target_goals"][k])
        assert goals[0].tolist() == room["goal"]


def test_a_chapter5_controller_replays_its_real_valued_steps(tmp_path, capsys):
    """A Q-AHC controller (steering task): turns and moves read from the poses, fed to
    `move_real`, give the poses; the page says the task."""
    ctrl_path = tmp_path / "qahc.npz"
    assert main(["train", "robot", "--learner", "q-ahc", "--trials", "200", "--save",
                 str(ctrl_path), "--json"]) == 0  # fmt: skip
    capsys.readouterr()
    page = tmp_path / "qahc.html"
    out = _show(capsys, ctrl_path, "--html", page, "--rooms", "1", "--starts", "2")
    assert out["replay"] == str(page) and len(out["rooms"][0]["outcomes"]) == 2
    data = page_data(page)
    assert data["task"] == "steering"
    ctrl, params, trajectories, world = _setup(ctrl_path)
    tr = trajectories(world, ctrl.weights, params, seed=0, starts=1, max_steps=world.max_steps)
    w = _world(world, _room_arrays(tr))
    events = np.array([1, 2], dtype=np.uint64)
    for run in data["rooms"][0]["runs"]:
        assert "action" not in run
        body = Body(np.array(run["poses"][0]), np.zeros(7))
        for t in range(run["steps"]):
            move_real(w, body, math.radians(run["turn"][t]), run["move"][t], events)
            np.testing.assert_allclose(body.pose, run["poses"][t + 1], rtol=0, atol=1e-9)


def test_step_actions_reads_a_blocked_forward_crash_as_a_move():
    """Under the forward crash test the robot keeps its place when it crashes: only a move
    crashes there, so the last step is a forward action with no distance known."""
    from sarsalab.envs.robot import TURN

    d = 0.9
    poses = np.array([[5.0, 5.0, 0.0], [5.0 + d, 5.0, 0.0], [5.0 + d, 5.0, TURN],
                      [5.0 + d, 5.0, 2 * TURN]])  # fmt: skip
    free = replay.step_actions(poses, task="discrete", d=d, blocked_last=False)
    assert free["action"] == [1, 3, 3] and free["move"][-1] == 0.0
    blocked = replay.step_actions(poses, task="discrete", d=d, blocked_last=True)
    assert blocked["action"] == [1, 3, 0] and blocked["move"][-1] is None
    assert blocked["turn"] == pytest.approx([0.0, 15.0, 15.0])


def test_the_page_is_self_contained(robot_page, track_page):
    for path in (robot_page, track_page):
        text = path.read_text(encoding="utf-8")
        assert re.search(r"https?:", text) is None
        assert re.search(r"\bsrc\s*=", text) is None and "@import" not in text
        assert 'rel="stylesheet"' not in text
        assert "window.sarsalabReplay" in text  # the viewer is inlined
        assert not list(path.parent.glob(".*.tmp"))  # written to a temporary name, renamed


def test_json_output_names_the_page_rooms_starts_and_outcomes(controller, tmp_path, capsys):
    page, pic = tmp_path / "r.html", tmp_path / "r.png"
    out = _show(capsys, controller, "--html", page, "--out", pic, "--starts", "2", "--seed", "1")
    assert out["replay"] == str(page) and out["picture"] == str(pic) and out["starts"] == 2
    assert [r["seed"] for r in out["rooms"]] == [1, 2, 3]  # three rooms by default
    data = page_data(page)
    for r, room in zip(out["rooms"], data["rooms"], strict=True):
        assert r["outcomes"] == [run["outcome"] for run in room["runs"]]
        assert r["steps"] == [run["steps"] for run in room["runs"]]
    assert main(["show", str(controller), "--html", str(page), "--rooms", "1"]) == 0
    assert "wrote: " + str(page) + " (1 room(s) x 4 start(s): " in capsys.readouterr().out


def test_a_room_file_gives_one_room_with_its_listed_starts(controller, tmp_path, capsys):
    page = tmp_path / "u.html"
    out = _show(capsys, controller, "--html", page, "--room-file", "u-trap", "--starts", "2")
    assert len(out["rooms"]) == 1 and out["rooms"][0]["label"].startswith("u-trap")
    runs = page_data(page)["rooms"][0]["runs"]
    from sarsalab.envs.robot import load_room

    starts = np.array(load_room("u-trap").starts)[:2]
    got = np.array([run["poses"][0] for run in runs])
    np.testing.assert_allclose(got[:, :2], starts[:, :2])


# --------------------------------------------------------------------------------------------
# the race track's data


def test_race_track_runs_follow_the_tracks_model(table, track_page):
    """Every greedy run starts on the start line at rest; each step's chosen acceleration
    is greedy in q, the applied one is it or (0, 0) on a slip, and the next frame is the
    track's transition for the applied one (a restart: a start cell at rest; the finish:
    a finish cell)."""
    from sarsalab.envs.racetrack import ACTIONS, RESTART, TERMINAL, load_track

    with np.load(table) as z:
        q = z["q"]
        assert str(z["track"]) == "small"
    track = load_track("small")
    data = page_data(track_page)
    assert data["kind"] == "racetrack" and data["rows"] == [
        "".join("#.SF"[c] for c in row) for row in track.grid
    ]
    starts = {track.decode(int(s)) for s in track.start_states}
    runs = data["rooms"][0]["runs"]
    assert len(runs) == len(starts) == 4
    finished = 0
    for run in runs:
        cells = [tuple(c) for c in run["cells"]]
        assert cells[0] in starts and len(cells) == run["steps"] + 1 <= 301
        for t in range(run["steps"]):
            s = track.state_index(*cells[t])
            a = int(np.flatnonzero((ACTIONS == run["chosen"][t]).all(axis=1))[0])
            assert q[s, a] == q[s].max()
            b = [0, 0] if run["slipped"][t] else run["chosen"][t]
            assert run["applied"][t] == b
            nxt = int(track.table[s, int(np.flatnonzero((ACTIONS == b).all(axis=1))[0])])
            ev = run["events"][t]
            if ev == "move":
                assert track.decode(nxt) == cells[t + 1]
            elif ev == "restart":
                assert nxt == RESTART and cells[t + 1] in starts
                kind, x, y = track.move_end(*cells[t][:2], cells[t][2] + b[0], cells[t][3] + b[1])
                assert kind == "restart" and run["crash"][t] == [x, y]
            else:
                assert ev == "finish" and nxt == TERMINAL and t == run["steps"] - 1
                x, y = cells[t + 1][:2]
                assert track.codes[y, x] == 3  # FINISH
        finished += run["outcome"] == "finish"
        assert run["outcome"] == ("finish" if run["events"][-1:] == ["finish"] else "capped")
    assert finished >= 1, "300 trials of Modified Q should finish from some start cell"


def test_a_table_without_its_track_name_is_matched_by_size(table, tmp_path, capsys):
    old = tmp_path / "old.npz"
    with np.load(table) as z:
        np.savez(old, q=z["q"], steps=z["steps"], params=z["params"])
    page = tmp_path / "old.html"
    out = _show(capsys, old, "--html", page, "--starts", "2")
    assert out["track"] == "small" and out["starts"] == 2
    assert main(["show", str(old), "--html", str(page), "--track", "large"]) == 2
    assert "the track 'large' has 20758" in capsys.readouterr().err


# --------------------------------------------------------------------------------------------
# refusals


def test_bad_combinations_are_refused_in_one_line(controller, table, tmp_path, capsys):
    from sarsalab.agents.io import FORMAT

    agent = tmp_path / "agent.npz"
    np.savez(agent, config=np.array(json.dumps({"format": FORMAT})))
    page = str(tmp_path / "x.html")
    cases = [
        (["show", str(agent), "--html", page], "is an agent file"),
        (["show", str(controller)], "needs --out PICTURE.png or --html REPLAY.html"),
        (["show", str(controller), "--out", str(tmp_path / "x.png"), "--rooms", "2"],
         "--rooms applies to --html"),
        (["show", str(controller), "--html", page, "--track", "small"], "--track applies to"),
        (["show", str(controller), "--html", page, "--rooms", "0"], "rooms"),
        (["show", str(table)], "replays it with --html"),
        (["show", str(table), "--html", page, "--target-speed", "0.5"],
         "--target-speed applies to a robot controller"),
        (["show", str(table), "--out", str(tmp_path / "x.png")], "--out applies to a robot"),
        (["show", str(table), "--html", page, "--rooms", "2"], "--rooms applies to a robot"),
    ]  # fmt: skip
    for args, needle in cases:
        assert main(args) == 2, args
        err = capsys.readouterr().err
        assert needle in err and len(err.strip().splitlines()) == 1, err
    assert not list(tmp_path.glob("x.*"))


# --------------------------------------------------------------------------------------------
# in a real browser


def _pixels(png: bytes) -> np.ndarray:
    import matplotlib.image as mpimg

    img = mpimg.imread(io.BytesIO(png), format="png")
    return np.round(img[..., :3] * 255).astype(np.int64)


def _count(px: np.ndarray, hex_colour: str) -> int:
    rgb = [int(hex_colour[i : i + 2], 16) for i in (1, 3, 5)]
    return int((px == rgb).all(axis=-1).sum())


def _state(page) -> dict:
    return page.evaluate("window.sarsalabReplay.state()")


def test_stepping_the_robot_replay_puts_the_robot_where_the_data_say(browser_page, robot_page):
    page = browser_page
    log = browser.open_page(page, robot_page)
    data = page_data(robot_page)  # what Python wrote, not the page's copy
    st = _state(page)
    assert (st["room"], st["start"], st["frame"]) == (0, 0, 0)
    for _ in range(7):
        page.click("#step")
    page.click("#back")
    page.click("#back")
    run = data["rooms"][0]["runs"][0]
    k = max(min(7, run["steps"]) - 2, 0)  # step stops at the last frame
    st = _state(page)
    assert st["frame"] == k
    assert [st["x"], st["y"], st["heading"]] == run["poses"][k]
    assert page.locator("#counter").inner_text() == f"step {k} / {run['steps']}"
    # the second room's longest run, chosen with the page's selectors
    runs = data["rooms"][1]["runs"]
    start = max(range(len(runs)), key=lambda j: runs[j]["steps"])
    run = runs[start]
    assert run["steps"] >= 12
    page.select_option("#room", "1")
    page.select_option("#start", str(start))
    for _ in range(12):
        page.click("#step")
    page.click("#back")
    st = _state(page)
    assert (st["room"], st["start"], st["frame"]) == (1, start, 11)
    assert [st["x"], st["y"], st["heading"]] == run["poses"][11]
    assert run["poses"][11] != run["poses"][0]
    # the frame slider to the end shows the outcome
    page.locator("#frame").fill(str(run["steps"]))
    assert _state(page)["frame"] == run["steps"]
    shown = {"goal": "goal", "crash": "crash", "timeout": "time-out"}[run["outcome"]]
    assert page.locator("#outcome").inner_text().startswith(shown)
    browser.assert_clean(log)


def test_play_runs_and_pauses(browser_page, robot_page):
    page = browser_page
    log = browser.open_page(page, robot_page)
    data = page_data(robot_page)
    # the longest run, at 10 steps a second: still playing when paused (2 s or more of play
    # left after frame 2, so a slow click still pauses it before its end)
    steps, room, start = max((run["steps"], i, j) for i, r in enumerate(data["rooms"])
                             for j, run in enumerate(r["runs"]))  # fmt: skip
    assert steps >= 20
    page.select_option("#room", str(room))
    page.select_option("#start", str(start))
    page.select_option("#speed", "10")
    page.click("#play")
    assert page.locator("#play").inner_text() == "pause"
    page.wait_for_function("window.sarsalabReplay.state().frame >= 2", timeout=5000)
    page.click("#play")
    st = _state(page)
    assert not st["playing"] and page.locator("#play").inner_text() == "play"
    assert 2 <= st["frame"] < steps
    page.wait_for_timeout(300)
    assert _state(page) == st  # paused
    pose = data["rooms"][room]["runs"][start]["poses"][st["frame"]]
    assert [st["x"], st["y"], st["heading"]] == pose
    browser.assert_clean(log)


def test_the_robot_screenshot_shows_the_room(browser_page, robot_page):
    page = browser_page
    log = browser.open_page(page, robot_page)
    for _ in range(3):
        page.click("#step")
    png = page.locator("#view").screenshot()
    assert browser.not_blank(png)
    px = _pixels(png)
    assert _count(px, "#4f6d8f") > 200, "no obstacle pixels"
    assert _count(px, "#2ca02c") > 100, "no goal pixels"
    assert _count(px, "#d62728") > 20, "no robot pixels"
    assert _count(px, "#fbfaf3") > 0.5 * px.shape[0] * px.shape[1], "no floor"
    browser.assert_clean(log)


def test_the_catcher_replay_moves_both_robots(browser_page, catcher_page):
    page = browser_page
    log = browser.open_page(page, catcher_page)
    data = page_data(catcher_page)
    run = data["rooms"][0]["runs"][0]
    k = min(4, run["steps"])
    for _ in range(k):
        page.click("#step")
    st = _state(page)
    assert [st["x"], st["y"], st["heading"]] == run["poses"][k]
    t = st["target"]
    assert [t["x"], t["y"], t["heading"]] == run["target"][k]
    px = _pixels(page.locator("#view").screenshot())
    assert _count(px, "#7b3fa0") > 20, "no target pixels"
    browser.assert_clean(log)


def test_the_race_track_replay_steps_the_car(browser_page, track_page):
    page = browser_page
    log = browser.open_page(page, track_page)
    data = page_data(track_page)
    page.select_option("#start", "1")
    run = data["rooms"][0]["runs"][1]
    k = min(6, run["steps"])
    for _ in range(k + 1):
        page.click("#step")
    page.click("#back")
    st = _state(page)
    assert st["kind"] == "racetrack" and (st["start"], st["frame"]) == (1, k)
    assert [st["x"], st["y"], st["vx"], st["vy"]] == run["cells"][k]
    png = page.locator("#view").screenshot()
    assert browser.not_blank(png)
    px = _pixels(png)
    for colour, what in (("#f2c14e", "start line"), ("#2ca02c", "finish line"),
                         ("#3a3a3a", "off-track cells"), ("#d62728", "car")):  # fmt: skip
        assert _count(px, colour) > 20, f"no {what} pixels"
    browser.assert_clean(log)
