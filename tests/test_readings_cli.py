"""The readings of the robot world (crash test, its radius, the angle coding) through the
experiments, the store and the command line (issue 12): a run's world lists a reading
only when it is not the default, so the runs stored before keep their keys; sweeps with
other readings are sets of their own that `report` finds and names; train, evaluate and
show take them."""

from __future__ import annotations

import json
import shlex

import pytest

from sarsalab.chapters import CHAPTERS, set_options, set_scale
from sarsalab.cli import main
from sarsalab.experiments import chapter4, chapter5
from sarsalab.experiments.store import config_key
from sarsalab.learners.controller import load_controller
from sarsalab.validation import ConfigError

FAST = ["--workers", "1", "--no-progress"]
CH4 = CHAPTERS["chapter4"]


def test_defaults_and_legacy_readings_in_the_world():
    spec = chapter4.get_experiment("table4.6").runs[0]
    base = chapter4.run_config_for(spec, trials=60, seed=1)
    # issue 24's winner: rays at radius 0.5 with the unclamped coding
    assert base["world"]["crash"] == chapter4.CRASH_DEFAULT == "rays"
    assert base["world"]["crash_radius"] == chapter4.CRASH_RADIUS_DEFAULT == 0.5
    assert chapter4.ANGLE_DEFAULT == "unclamped"
    same = chapter4.run_config_for(spec, trials=60, seed=1, crash="rays", crash_radius=0.5,
                                   angle_coding="unclamped")  # fmt: skip
    assert config_key(base) == config_key(same)
    # the normal sensor's unclamped inputs are clamped's: stored as clamped (left out)
    assert "angle_coding" not in base["world"]
    # the legacy radius is left out of the world, so the runs stored before issue 24 keep
    # their keys; the world loads it back as 1
    legacy_r = chapter4.run_config_for(spec, trials=60, seed=1, crash_radius=1.0)
    assert "crash_radius" not in legacy_r["world"]
    assert config_key(legacy_r) != config_key(base)
    from sarsalab.envs.robot import RobotWorld

    assert RobotWorld.from_dict(legacy_r["world"]).crash_radius == 1.0
    assert RobotWorld.from_dict(base["world"]).crash_radius == 0.5
    # the legacy coding is left out of the world, so the runs stored before issue 12 keep
    # their keys; the world loads it back as clamped
    lit = chapter4.run_config_for(spec, trials=60, seed=1, angle_coding="literal")
    assert lit["world"]["angle_coding"] == "literal" and config_key(lit) != config_key(base)
    legacy = chapter4.run_config_for(spec, trials=60, seed=1, angle_coding="clamped")
    assert "angle_coding" not in legacy["world"] and config_key(legacy) == config_key(base)
    assert RobotWorld.from_dict(legacy["world"]).angle_coding == "clamped"
    assert RobotWorld().angle_coding == "unclamped" and RobotWorld().crash_radius == 0.5
    other = chapter4.run_config_for(spec, trials=60, seed=1, crash="swept", crash_radius=0.5,
                                    angle_coding="branch")  # fmt: skip
    assert other["world"]["crash"] == "swept" and other["world"]["crash_radius"] == 0.5
    # branch codes the normal sensor as clamped does (issue 24): stored as clamped, shared
    assert "angle_coding" not in other["world"]
    damaged = chapter4.get_experiment("table4.7").runs[0]
    assert damaged.damaged
    got = chapter4.run_config_for(damaged, trials=60, seed=1, angle_coding="branch")
    assert got["world"]["angle_coding"] == "branch"
    assert config_key(other) != config_key(base)
    # chapter 5 and chapter 4's runs that chapter 5 reuses take the readings the same way
    for spec5 in chapter5.get_experiment("fig5.4").runs[:3]:
        cfg = chapter5.run_config_for(
            spec5, trials=60, seed=1, crash="rays", angle_coding="literal"
        )
        assert cfg["world"]["crash"] == "rays" and cfg["world"]["angle_coding"] == "literal"
        assert cfg["world"]["crash_radius"] == chapter4.CRASH_RADIUS_DEFAULT


def test_readings_are_validated_naming_the_field():
    spec = chapter4.get_experiment("table4.6").runs[0]
    with pytest.raises(ConfigError, match="crash modes"):
        chapter4.run_config_for(spec, trials=60, seed=1, crash="sideways")
    with pytest.raises(ConfigError, match="crash_radius"):
        chapter4.run_config_for(spec, trials=60, seed=1, crash_radius=-1.0)
    with pytest.raises(ConfigError, match="angle codings"):
        chapter4.run_config_for(spec, trials=60, seed=1, angle_coding="mod")
    with pytest.raises(ConfigError, match="--crash-radius applies to the robot"):
        CHAPTERS["chapter2"].scale("quick", crash_radius=0.5)


def test_scale_lists_readings_only_when_not_the_default():
    quick = {"runs": 1, "trials": 3000, "crash": "rays", "crash_radius": 0.5,
             "angle_coding": "unclamped"}  # fmt: skip
    assert CH4.scale("quick") == quick
    assert CH4.scale("quick", crash_radius=0.5, angle_coding="unclamped") == quick
    legacy = CH4.scale("quick", crash="forward", crash_radius=1.0, angle_coding="clamped")
    assert legacy == {"runs": 1, "trials": 3000, "crash": "forward"}
    # the command that selects a set names every reading that is not today's default,
    # the legacy coding a set leaves out included
    assert set_options(CH4, {**quick, "seed": 0}) == "--scale quick"
    assert set_options(CH4, {**legacy, "seed": 0}) == (
        "--scale quick --crash forward --crash-radius 1 --angle-coding clamped"
    )
    assert set_scale(CH4, {**legacy, "seed": 0}) == legacy
    s = CH4.scale("quick", crash="obstacles", crash_radius=0.75, angle_coding="branch")
    assert s == {"runs": 1, "trials": 3000, "crash": "obstacles", "crash_radius": 0.75,
                 "angle_coding": "branch"}  # fmt: skip
    assert set_scale(CH4, {**s, "seed": 0}) == s
    assert set_scale(CH4, {**CH4.scale("quick"), "seed": 0}) == CH4.scale("quick")
    assert set_scale(CH4, {**CH4.scale("quick"), "seed": 0, "bogus": 1}) is None
    cmd = set_options(CH4, {**s, "seed": 2})
    assert cmd == ("--scale quick --crash obstacles --crash-radius 0.75 --angle-coding branch"
                   " --seed 2")  # fmt: skip


def test_sweeps_with_other_readings_are_sets_of_their_own(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    store = str(tmp_path / "r.db")
    readings = ["--crash", "swept", "--crash-radius", "0.75"]
    assert main(["run", "table4.6", "--trials", "40", *readings, "--store", store, *FAST,
                 "--json"]) == 0  # fmt: skip
    out = json.loads(capsys.readouterr().out)
    assert out["crash"] == "swept" and out["crash_radius"] == 0.75
    assert out["next"].endswith(f"--trials 40 --crash swept --crash-radius 0.75 --store {store}")
    assert main(["report", "table4.6", "--store", store]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.endswith(
        "--scale quick --trials 40 --crash swept --crash-radius 0.75; reporting it"
    )
    assert main(["run", "table4.6", "--trials", "40", "--store", store, *FAST, "--json"]) == 0
    capsys.readouterr()
    assert main(["report", "table4.6", "--store", store]) == 2
    cmds = [shlex.split(ln)[1:] for ln in capsys.readouterr().err.splitlines()
            if ln.startswith("  sarsalab ")]  # fmt: skip
    assert len(cmds) == 2
    for argv in cmds:
        assert main([*argv, "--json"]) == 0
        summ = json.loads(capsys.readouterr().out)
        assert summ["experiment"] == "table4.6"


def test_train_evaluate_and_show_take_the_readings(tmp_path, capsys):
    path = tmp_path / "c.npz"
    assert main(["train", "robot", "--trials", "30", "--crash", "rays", "--crash-radius",
                 "0.75", "--angle-coding", "branch", "--damaged-sensor", "--save", str(path),
                 "--json"]) == 0  # fmt: skip
    o = json.loads(capsys.readouterr().out)
    assert o["world"]["crash"] == "rays" and o["world"]["crash_radius"] == 0.75
    assert o["world"]["angle_coding"] == "branch"
    ctrl = load_controller(path)
    assert ctrl.world["angle_coding"] == "branch"
    # evaluation keeps the controller's readings unless told otherwise
    assert main(["evaluate", str(path), "--rooms", "5", "--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert ev["world"]["crash"] == "rays" and ev["world"]["crash_radius"] == 0.75
    assert main(["evaluate", str(path), "--rooms", "5", "--crash", "obstacles",
                 "--crash-radius", "1", "--angle-coding", "clamped", "--json"]) == 0  # fmt: skip
    ev = json.loads(capsys.readouterr().out)
    assert ev["world"]["crash"] == "obstacles" and ev["world"]["crash_radius"] == 1.0
    assert ev["world"]["angle_coding"] == "clamped"
    assert main(["evaluate", str(path), "--rooms", "5"]) == 0
    assert "crash test rays (radius 0.75), angle coding branch" in capsys.readouterr().out
    assert main(["show", str(path), "--starts", "1", "--out", str(tmp_path / "s.png")]) == 0
    assert (tmp_path / "s.png").stat().st_size > 0


def test_race_track_train_refuses_the_robot_readings(capsys):
    assert main(["train", "--angle-coding", "branch", "--trials", "2"]) == 2
    assert "--angle-coding applies to `sarsalab train robot`" in capsys.readouterr().err


def test_files_of_earlier_scores_are_options_of_the_final_only(tmp_path, capsys):
    """--screen and --from name files of earlier scores; any other readings command
    refuses them before touching a store, saying where they belong."""
    store = str(tmp_path / "none.db")
    for argv in (["readings", "screen", "--from", "f.json"],
                 ["readings", "screen", "--screen", "s.json"],
                 ["readings", "crash", "--from", "f.json"]):  # fmt: skip
        assert main([*argv, "--store", store]) == 2
        assert "apply to `readings final`" in capsys.readouterr().err
    assert main(["readings", "final", "--screen", str(tmp_path / "no.json"), "--store",
                 store, "--run", "--workers", "1"]) == 2  # fmt: skip
    assert "--screen" in capsys.readouterr().err and not (tmp_path / "none.db").exists()
