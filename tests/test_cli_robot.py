"""The robot's commands: train robot -> evaluate -> show, the saved controller file, and
bad input refused before any work with a message that names the problem."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

from sarsalab.cli import main
from sarsalab.learners.controller import FORMAT, load_controller


@pytest.fixture(scope="module")
def controller(tmp_path_factory):
    """A briefly trained controller (enough to exercise the commands, not to be good)."""
    path = tmp_path_factory.mktemp("ctrl") / "robot.npz"
    assert main(["train", "robot", "--trials", "300", "--seed", "3", "--save", str(path),
                 "--json"]) == 0  # fmt: skip
    return path


def test_train_robot_prints_the_summary_and_saves(controller, tmp_path, capsys):
    out_file = tmp_path / "again.npz"
    args = ["train", "robot", "--trials", "300", "--seed", "3", "--save", str(out_file)]
    assert main([*args, "--json"]) == 0
    o = json.loads(capsys.readouterr().out)
    assert o["trials"] == 300 and o["window"] == 300
    assert 0.0 <= o["final_payoff"] <= 1.0
    assert o["goal"] + o["crash"] + o["timeout"] == 300
    assert o["updates"] > 0 and 1.0 <= o["mean_steps"] <= 200.0
    # the same command, the same controller: a run is a pure function of its config
    a, b = load_controller(controller), load_controller(out_file)
    assert np.array_equal(a.weights, b.weights)
    assert a.params["eta"] == 2.0 and a.params["lam"] == 0.25 and a.world["crash"] == "rays"
    # the text form names what the issue asks for
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "average final payoff, last 300 trials" in text and "updates taken" in text


def test_train_robot_without_save_trains_prints_and_writes_nothing(tmp_path, capsys, monkeypatch):
    """--save is optional, as for the race track: without it the robot trains and prints the
    same numbers as with it, says it saved nothing ("saved": null) and writes no file."""
    monkeypatch.chdir(tmp_path)
    args = ["train", "robot", "--trials", "50", "--seed", "3"]
    assert main([*args, "--json"]) == 0
    unsaved = json.loads(capsys.readouterr().out)
    assert unsaved["saved"] is None and unsaved["trials"] == 50
    assert main([*args]) == 0
    text = capsys.readouterr().out
    assert "not saved" in text and "saved:" not in text and "average final payoff" in text
    assert list(tmp_path.iterdir()) == []
    assert main([*args, "--save", str(tmp_path / "c.npz"), "--json"]) == 0
    saved = json.loads(capsys.readouterr().out)
    assert saved["saved"] == str(tmp_path / "c.npz") and (tmp_path / "c.npz").exists()
    same = ("seconds", "saved")
    assert {k: v for k, v in saved.items() if k not in same} == {
        k: v for k, v in unsaved.items() if k not in same
    }


def test_controller_file_needs_no_pickle(controller):
    with zipfile.ZipFile(controller) as z:
        assert sorted(z.namelist()) == ["config.npy", "weights.npy"]
    with np.load(controller, allow_pickle=False) as z:
        cfg = json.loads(str(z["config"][()]))
        assert cfg["format"] == FORMAT and z["weights"].dtype == np.float64


def test_evaluate_counts_add_up(controller, capsys):
    assert main(["evaluate", str(controller), "--rooms", "40", "--json"]) == 0
    o = json.loads(capsys.readouterr().out)
    assert o["goal"] + o["crash"] + o["timeout"] == 40
    assert 0.0 <= o["payoff"] <= 1.0
    assert main(["evaluate", str(controller), "--rooms", "40"]) == 0
    assert "average payoff" in capsys.readouterr().out


EVALUATION_KEYS = {
    "controller", "world", "n_rooms", "temperature", "target_speed", "seed", "payoff", "goal",
    "crash", "timeout", "mean_steps", "seconds",
}  # fmt: skip


@pytest.mark.parametrize("extra", [[], ["--target-speed", "0.5"]])
def test_evaluate_json_names_each_figure_once(controller, capsys, extra):
    """One name per figure (rooms/n_rooms, steps/mean_steps, goal/caught were doubles): the
    keys are exactly these, the rooms asked for and the mean trial length among them, and
    the text shows the same numbers."""
    args = ["evaluate", str(controller), "--rooms", "12", *extra]
    assert main([*args, "--json"]) == 0
    o = json.loads(capsys.readouterr().out)
    assert set(o) == EVALUATION_KEYS
    assert o["n_rooms"] == 12 and 1.0 <= o["mean_steps"] <= o["world"]["max_steps"]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "12 new training rooms" in text and f"{o['mean_steps']:.1f}" in text.split()


def test_evaluate_catcher_and_circles(controller, capsys):
    assert main(["evaluate", str(controller), "--rooms", "10", "--target-speed", "0.5",
                 "--json"]) == 0  # fmt: skip
    o = json.loads(capsys.readouterr().out)
    assert o["world"]["max_steps"] == 500 and o["goal"] + o["crash"] + o["timeout"] == 10
    assert main(["evaluate", str(controller), "--rooms", "10", "--world", "circles",
                 "--json"]) == 0  # fmt: skip
    o = json.loads(capsys.readouterr().out)
    assert o["world"]["kind"] == "circles"


def test_show_writes_a_png(controller, tmp_path, capsys):
    pic = tmp_path / "traj.png"
    assert main(["show", str(controller), "--seed", "1", "--starts", "3", "--out", str(pic)]) == 0
    assert pic.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["train", "robot", "--lam", "1.5", "--save", "x.npz"], "lam"),
        (["train", "robot", "--eta", "-1", "--save", "x.npz"], "eta"),
        (["train", "robot", "--method", "sideways", "--save", "x.npz"], "method"),
        (["train", "robot", "--rule", "sarsa-max", "--save", "x.npz"], "valid rules are"),
        (["train", "robot", "--method", "replay", "--rule", "summation", "--save", "x.npz"],
         "replay"),
        (["train", "robot", "--track", "large", "--save", "x.npz"], "--track applies to"),
        (["train", "--method", "replay"], "--method applies to `sarsalab train robot`"),
        (["evaluate", "no-such-file.npz"], "no controller, agent or race-track table file"),
        (["run", "table4.2", "--epochs", "3"], "--epochs applies to the race-track"),
        (["run", "fig2.1", "--trials", "3"], "--trials applies to the robot"),
    ],
)  # fmt: skip
def test_bad_robot_input_exits_2_naming_the_problem(args, needle, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    err = capsys.readouterr().err
    assert needle in err, err
    assert not (tmp_path / "x.npz").exists()


def test_not_a_controller_is_refused(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    np.savez(bad, something=np.arange(3))
    assert main(["evaluate", str(bad)]) == 2
    assert "not a sarsalab controller" in capsys.readouterr().err
    junk = tmp_path / "junk.npz"
    junk.write_text("hello")
    assert main(["evaluate", str(junk)]) == 2
    assert "not a sarsalab controller" in capsys.readouterr().err


def test_bad_room_file_is_refused_before_work(controller, tmp_path, capsys):
    room = tmp_path / "room.json"
    room.write_text(
        json.dumps({"size": 40, "goal": [10, 10], "obstacles": [{"polygon": [[1, 1]]}]})
    )
    assert main(["evaluate", str(controller), "--room-file", str(room)]) == 2
    err = capsys.readouterr().err
    assert "obstacles[0]" in err and "room.json" in err


def test_chapter5_learner_trains_saves_evaluates_and_shows(tmp_path, capsys):
    """`--learner q-ahc` (steering task) goes through the same train -> evaluate -> show."""
    ctrl = tmp_path / "qahc.npz"
    assert main(["train", "robot", "--learner", "q-ahc", "--trials", "200", "--save", str(ctrl),
                 "--json"]) == 0  # fmt: skip
    o = json.loads(capsys.readouterr().out)
    assert o["learner"] == "q-ahc" and o["world"]["task"] == "steering"
    assert o["goal"] + o["crash"] + o["timeout"] == 200
    saved = load_controller(ctrl)
    assert saved.params["learner"] == "q-ahc" and saved.world["task"] == "steering"
    assert main(["evaluate", str(ctrl), "--rooms", "20", "--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert ev["world"]["task"] == "steering" and ev["goal"] + ev["crash"] + ev["timeout"] == 20
    pic = tmp_path / "qahc.png"
    assert main(["show", str(ctrl), "--starts", "2", "--out", str(pic)]) == 0
    assert pic.read_bytes()[:4] == b"\x89PNG"
    assert "wrote:" in capsys.readouterr().out
    # the catcher task works for chapter-5 controllers too (time-out 500)
    assert main(["evaluate", str(ctrl), "--rooms", "10", "--target-speed", "0.5", "--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert ev["world"]["max_steps"] == 500 and ev["goal"] + ev["crash"] + ev["timeout"] == 10


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--learner", "foo"], "valid learners are: ahc, srv, q-ahc"),
        (["--learner", "q-ahc", "--task", "vector"], "acts on the steering task"),
        (["--learner", "q", "--task", "steering"], "takes --task discrete"),
        (["--learner", "ahc", "--method", "replay"], "--method applies to --learner q"),
        (["--task", "sideways"], "task"),
    ],
)
def test_bad_learner_options_exit_2(args, needle, tmp_path, capsys):
    assert main(["train", "robot", *args, "--save", str(tmp_path / "x.npz")]) == 2
    assert needle in capsys.readouterr().err
    assert not (tmp_path / "x.npz").exists()


def test_demo_robot_part_names_each_figure_once(tmp_path):
    """The demo's robot evaluation uses the same names as `evaluate --json` (n_rooms,
    mean_steps), each once, and its text reads them."""
    from sarsalab.demo import format_demo, run_demo

    s = run_demo(tmp_path, n_trials=20, seed=0, robot_trials=60, robot_rooms=15)
    ev = s["robot"]["evaluation"]
    assert set(ev) == {"n_rooms", "temperature", "payoff", "goal", "crash", "timeout",
                       "mean_steps"}  # fmt: skip
    assert ev["n_rooms"] == 15 and ev["goal"] + ev["crash"] + ev["timeout"] == 15
    assert "greedy on 15 new rooms" in format_demo(s)
