"""`sarsalab evaluate AGENT` and `sarsalab show AGENT` for saved step-wise agents (issue 13
§5): the command's numbers are the library's, the pictures and their CSVs are written,
and files that are neither an agent nor a robot controller are refused in one line."""

from __future__ import annotations

import csv
import json
import zipfile

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from sarsalab.agents import Agent, GridTable, evaluate, fit  # noqa: E402
from sarsalab.agents.io import load_agent, save_agent  # noqa: E402
from sarsalab.cli import EXIT_BAD_INPUT, main  # noqa: E402
from sarsalab.report.agents import moving_mean  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"


def _saved(path, env_id, features, episodes=3):
    env = gymnasium.make(env_id)
    agent = Agent(int(env.action_space.n), features, rule="modified", trace="replacing",
                  eta=0.1, lam=0.9, epsilon=0.1, seed=1)  # fmt: skip
    res = fit(env, agent, episodes=episodes, seed=0)
    summary = {"episodes": episodes, "returns": [float(r) for r in res.returns]}
    return save_agent(path, agent, env_id=env_id, summary=summary)


@pytest.fixture(scope="module")
def car(tmp_path_factory):
    """A 4 x 4 grid table on mountain car, three episodes of training."""
    grid = GridTable((-1.2, -0.07), (0.6, 0.07), (4, 4))
    return _saved(tmp_path_factory.mktemp("agents") / "car.npz", "MountainCar-v0", grid)


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))


def test_evaluate_agent_gives_the_library_s_numbers(car, capsys):
    assert main(["evaluate", str(car), "--episodes", "4", "--seed", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    agent, _ = load_agent(car)
    ev = evaluate(gymnasium.make("MountainCar-v0"), agent, episodes=4, seed=2)
    assert out["mean_return"] == pytest.approx(np.mean(ev.returns), abs=0, rel=1e-12)
    assert out["std_return"] == pytest.approx(np.std(ev.returns, ddof=1))
    assert out["min_return"] == min(ev.returns) and out["max_return"] == max(ev.returns)
    assert out["mean_length"] == pytest.approx(np.mean(ev.lengths))
    assert out["episodes"] == 4 and out["env_id"] == "MountainCar-v0"
    assert out["agent_file"] == str(car) and out["seconds"] >= 0.0
    assert out["solved_threshold"] == -110.0
    assert main(["evaluate", str(car), "--episodes", "2"]) == 0  # the text table
    text = capsys.readouterr().out
    assert "mean return" in text and "mean length" in text and "MountainCar-v0" in text
    assert "grid table 4x4, replacing traces" in text


def test_show_agent_writes_the_curve_the_cost_to_go_and_their_numbers(
    car, tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)
    assert main(["show", str(car), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    names = ["car-curve.png", "car-curve.csv", "car-value.png", "car-value.csv"]
    assert out["files"] == names  # relative to where the user runs
    assert out["curve"] == "car-curve.png" and out["value"] == "car-value.png"
    for png in ("car-curve.png", "car-value.png"):
        assert (tmp_path / png).read_bytes()[:8] == PNG
    agent, config = load_agent(car)
    returns = config["summary"]["returns"]
    rows = _rows(tmp_path / "car-curve.csv")
    assert rows[0] == ["episode", "return", "mean_last_100"] and len(rows) == 1 + len(returns)
    got = np.array(rows[1:], dtype=float)
    np.testing.assert_array_equal(got[:, 0], np.arange(1, len(returns) + 1))
    np.testing.assert_array_equal(got[:, 1], returns)
    np.testing.assert_allclose(got[:, 2], np.cumsum(returns) / np.arange(1, len(returns) + 1))
    rows = _rows(tmp_path / "car-value.csv")
    assert rows[0] == ["position", "velocity", "cost_to_go"] and len(rows) == 1 + 60 * 60
    grid = np.array(rows[1:], dtype=float)
    xs, vs = np.unique(grid[:, 0]), np.unique(grid[:, 1])
    assert xs.size == vs.size == 60
    assert (xs[0], xs[-1], vs[0], vs[-1]) == (-1.2, 0.6, -0.07, 0.07)
    for k in (0, 61, 1234, 1799, 3599):  # -max_a Q at grid points, computed here
        x, v, cost = grid[k]
        assert cost == -np.max(agent.values(np.array([x, v])))
    assert np.ptp(grid[:, 2]) > 0  # three episodes of learning left a mark
    # --out names the curve; the value picture goes beside it
    assert main(["show", str(car), "--out", "pics/mc-curve.png"]) == 0
    text = capsys.readouterr().out
    for name in ("mc-curve.png", "mc-curve.csv", "mc-value.png", "mc-value.csv"):
        assert f"wrote: pics/{name}" in text
        assert (tmp_path / "pics" / name).stat().st_size > 0


def test_moving_mean_is_over_the_last_window_episodes():
    r = np.arange(1.0, 151.0)
    m = moving_mean(r)
    assert m[0] == 1.0 and m[99] == pytest.approx(50.5) and m[149] == pytest.approx(100.5)


def test_show_draws_only_the_curve_off_mountain_car(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    grid = GridTable((-2.4, -3.0, -0.21, -3.5), (2.4, 3.0, 0.21, 3.5), (3, 3, 3, 3))
    pole = _saved(tmp_path / "pole.npz", "CartPole-v1", grid, episodes=4)
    assert main(["show", str(pole), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["files"] == ["pole-curve.png", "pole-curve.csv"] and out["value"] is None
    assert len(_rows(tmp_path / "pole-curve.csv")) == 5
    assert not (tmp_path / "pole-value.png").exists()
    # an agent saved without training returns has nothing to draw off mountain car
    agent, _ = load_agent(pole)
    bare = save_agent(tmp_path / "bare.npz", agent, env_id="CartPole-v1")
    assert main(["show", str(bare)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "bare.npz: nothing to draw" in err and len(err.strip().splitlines()) == 1


def _broken_agent(tmp_path, car):
    """The saved agent with its weights cut short: still an agent file by its config."""
    path = tmp_path / "broken.npz"
    with np.load(car, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["weights"] = arrays["weights"][:1]
    np.savez(path, **arrays)
    return path


@pytest.mark.parametrize("command", ["evaluate", "show"])
def test_files_that_are_no_agent_are_refused_in_one_line(command, car, tmp_path, capsys):
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip at all")
    plain = tmp_path / "plain.npz"
    np.savez(plain, something=np.arange(3))
    odd = tmp_path / "odd.npz"
    with zipfile.ZipFile(odd, "w") as z:
        z.writestr("config.npy", b"garbage")
    cases = [
        (junk, "junk.npz: not a sarsalab controller"),
        (plain, "plain.npz: not a sarsalab controller"),
        (odd, "odd.npz: not a sarsalab controller"),
        (_broken_agent(tmp_path, car), "broken.npz: weights must be finite and shaped"),
        (tmp_path / "missing.npz", "no controller, agent or race-track table file at"),
    ]
    for path, needle in cases:
        assert main([command, str(path), "--out", str(tmp_path / "x.png")]
                    if command == "show" else [command, str(path)]) == EXIT_BAD_INPUT  # fmt: skip
        err = capsys.readouterr().err
        assert needle in err, err
        assert len(err.strip().splitlines()) == 1 and err.startswith("sarsalab: error: ")
    assert not list(tmp_path.glob("x*"))


def test_robot_options_are_refused_for_an_agent(car, capsys):
    for args in (["evaluate", str(car), "--rooms", "10"],
                 ["evaluate", str(car), "--world", "circles"],
                 ["show", str(car), "--starts", "2"],
                 ["show", str(car), "--temperature", "0.5"]):  # fmt: skip
        assert main(args) == EXIT_BAD_INPUT
        assert "applies to a robot controller" in capsys.readouterr().err


@pytest.fixture(scope="module")
def robot(tmp_path_factory):
    path = tmp_path_factory.mktemp("robot") / "robot.npz"
    assert main(["train", "robot", "--trials", "100", "--seed", "3", "--save", str(path),
                 "--json"]) == 0  # fmt: skip
    return path


def test_a_robot_controller_still_evaluates_and_shows(robot, tmp_path, capsys):
    capsys.readouterr()
    assert main(["evaluate", str(robot), "--rooms", "15", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n_rooms"] == 15 and out["goal"] + out["crash"] + out["timeout"] == 15
    assert main(["evaluate", str(robot), "--episodes", "5"]) == EXIT_BAD_INPUT
    assert "--episodes applies to an agent file" in capsys.readouterr().err
    assert main(["show", str(robot)]) == EXIT_BAD_INPUT
    assert "needs --out" in capsys.readouterr().err
    pic = tmp_path / "robot.png"
    assert main(["show", str(robot), "--out", str(pic), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["starts"] == 4
    assert pic.read_bytes()[:8] == PNG
