"""The command line: exit codes and messages on bad input, a small sweep end to end, and
resuming an interrupted sweep through `sarsalab run`."""

from __future__ import annotations

import json
import signal
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from sarsalab.cli import main
from sarsalab.validation import ConfigError

SARSALAB = [sys.executable, "-m", "sarsalab"]


TIMEOUT = 900
"""Seconds a command may take before it counts as hung: several times what it takes on a
cold cache on a busy machine; no test's verdict depends on the machine's speed."""


def run_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*SARSALAB, *args], cwd=cwd, capture_output=True, text=True, timeout=TIMEOUT
    )


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["train", "--rule", "sarsa-max"], "valid rules are: one-step, standard"),
        (["train", "--lam", "1.5"], "lam (lambda) = 1.5 is out of range: allowed [0, 1]"),
        (["train", "--eta", "-0.5"], "alpha0 (eta, the initial learning rate) = -0.5"),
        (["train", "--threshold", "1.0"], "threshold (eligibility buffer) = 1.0"),
        (["run", "fig9.9"], "unknown experiment 'fig9.9'; valid experiments are: fig2.1"),
        (["run", "fig2.1", "--scale", "huge"], "unknown scale 'huge'"),
        (["run", "fig2.1", "--runs", "0"], "runs = 0 is out of range"),
        (["report", "fig2.1", "--store", "does-not-exist.db"], "no results store"),
    ],
)
def test_bad_input_exits_nonzero_naming_the_problem(args, needle, tmp_path, capsys, monkeypatch):
    """Bad names and ranges are refused before any work, with exit code 2."""
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    err = capsys.readouterr().err
    assert needle in err, err


@pytest.mark.parametrize(
    ("args", "abbreviated"),
    [
        (["--vers", "list"], "--vers"),
        (["run", "fig2.2", "--scal", "quick"], "--scal"),
        (["report", "fig2.2", "--scale", "quick", "--ht"], "--ht"),
        (["readings", "crash", "--ru", "3"], "--ru"),
        (["readings", "final", "--final", "2"], "--final"),
        (["bench", "robot", "--python", "50"], "--python"),
        (["train", "robot", "--learn", "ahc"], "--learn"),
        (["evaluate", "robot.npz", "--room", "empty"], "--room"),
        (["show", "robot.npz", "--start", "2"], "--start"),
        (["list", "--js"], "--js"),
        (["train", "--tra", "small"], "--tra"),
        (["train", "gym", "CartPole-v1", "--epis", "3"], "--epis"),
    ],
)
def test_abbreviated_options_are_refused(args, abbreviated, tmp_path, capsys, monkeypatch):
    """No option is matched by a prefix (argparse's allow_abbrev is off in every parser): an
    abbreviation is an unknown option, exit code 2, before any work.  (`readings crash
    --run` was once read as `--runs`.)"""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as e:
        main(args)
    assert e.value.code == 2
    assert f"unrecognized arguments: {abbreviated}" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["train", "gym", "CartPole-v1", "--trials", "5"],
         "--trials applies to `sarsalab train [racetrack]` and `sarsalab train robot`, not to "
         "`sarsalab train gym ENV_ID`"),
        (["train", "--hidden", "4"],
         "--hidden applies to `sarsalab train robot` and `sarsalab train gym ENV_ID`, not to "
         "`sarsalab train [racetrack]`"),
        (["train", "racetrack", "--world=big"], "--world applies to `sarsalab train robot`, not"),
        (["train", "robot", "--policy", "greedy"],
         "--policy applies to `sarsalab train [racetrack]` and `sarsalab train gym ENV_ID`"),
        (["train", "--trials", "5", "robot"], "'robot' names a world: it comes first"),
        (["train", "robot", "CartPole-v1"], "an environment id is for `sarsalab train gym ENV_ID`"),
    ],
)  # fmt: skip
def test_an_option_of_another_world_is_refused_naming_its_world(args, needle, capsys):
    """`train [racetrack]`, `train robot` and `train gym ENV_ID` each parse their own options;
    another world's exits 2 before any work, naming the world that takes it (as the worlds'
    parsers say)."""
    assert main(args) == 2
    assert needle in capsys.readouterr().err


def test_train_without_a_world_word_is_the_race_track(capsys):
    """`train` alone or starting with an option is `train racetrack`; `train --help` lists
    the three forms."""
    from sarsalab.cli import build_parser

    parse = build_parser().parse_args
    assert parse(["train"]).world == "racetrack"
    bare = parse(["train", "--track", "large", "--trials", "3"])
    assert vars(bare) == vars(parse(["train", "racetrack", "--track", "large", "--trials", "3"]))
    assert (bare.world, bare.track, bare.trials) == ("racetrack", "large", 3)
    with pytest.raises(SystemExit):
        parse(["train", "--help"])
    out = capsys.readouterr().out
    for form in ("train [racetrack] [options]", "train robot [options]", "train gym ENV_ID"):
        assert form in out, out


def test_bad_track_file(tmp_path, capsys):
    """A track with an unknown cell is refused with its line and column."""
    bad = tmp_path / "bad.txt"
    bad.write_text("S..F\nS.XF\n")
    assert main(["train", "--track", str(bad)]) == 2
    assert "line 2, column 3: unknown cell 'X'" in capsys.readouterr().err
    nostart = tmp_path / "nostart.txt"
    nostart.write_text("...F\n")
    assert main(["train", "--track", str(nostart)]) == 2
    assert "no start cell" in capsys.readouterr().err


def test_foreign_store_is_refused(tmp_path, capsys):
    """A file that is not a results store is not touched."""
    f = tmp_path / "notes.db"
    f.write_text("shopping list\n")
    assert main(["run", "fig2.1", "--runs", "1", "--epochs", "1", "--store", str(f)]) == 2
    assert "not a sarsalab results store" in capsys.readouterr().err
    assert f.read_text() == "shopping list\n"


def test_list_json(capsys):
    assert main(["list", "--json"]) == 0
    ids = [r["id"] for r in json.loads(capsys.readouterr().out)]
    assert ids[:7] == [f"fig2.{i}" for i in range(1, 8)]
    assert "chapter2" in ids


def test_chapter_table_holds_each_chapter_once_with_its_modules():
    """The one chapter table: every experiment id belongs to one chapter, whose experiments
    and report modules are named after it and have what `run` and `report` call; its run
    function pickles by module path (worker processes and Ray import it from there)."""
    import pickle

    from sarsalab.chapters import CHAPTERS, OPTIONAL, resolve

    ids = [i for c in CHAPTERS.values() for i in c.ids]
    assert len(ids) == len(set(ids)) == 46
    assert list(CHAPTERS) == ["chapter2", "chapter4", "chapter5", "suttonbarto", "gymclassic",
                              "sb3"]  # fmt: skip
    for group, c in CHAPTERS.items():
        assert c.experiments.__name__ == f"sarsalab.experiments.{group}"
        assert c.report.__name__ == f"sarsalab.report.{group}"
        for name in ("get_experiment", "resolve_scale", "experiment_configs", "run_config",
                     "cost"):  # fmt: skip
            assert callable(getattr(c.experiments, name)), (group, name)
        for name in ("collect", "summary", "write_report", "format_table", "html_tables"):
            assert callable(getattr(c.report, name)), (group, name)
        assert c.title and isinstance(c.thesis, bool)
        run = c.experiments.run_config
        assert run.__module__ == c.experiments.__name__
        assert pickle.loads(pickle.dumps(run)) is run
        assert resolve(group) == (c, c.ids)
        assert all(resolve(i) == (c, (i,)) for i in c.ids)
        # a scale holds the chapter's options, and the robot's optional readings when they
        # are not the legacy values (today's default angle coding is not)
        assert set(c.options) <= set(c.scale()) <= set(c.options) | set(OPTIONAL)
        assert c.options[1] == c.length
    assert CHAPTERS["chapter2"].scale("quick") == {"runs": 5, "epochs": 50}
    # an option of other families is refused naming every family that takes it
    with pytest.raises(ConfigError) as err:
        CHAPTERS["chapter2"].scale(trials=3)
    takers = dict.fromkeys(c.what for c in CHAPTERS.values() if c.length == "trials")
    assert len(takers) == 4 and all(w in str(err.value) for w in takers)
    assert str(err.value).endswith("; the race-track experiments (chapter 2) take --epochs")
    assert CHAPTERS["chapter5"].scale("quick", trials=60, crash="proximity") == {
        "runs": 1, "trials": 60, "crash": "proximity", "crash_radius": 0.5,
        "angle_coding": "unclamped",
    }  # fmt: skip


def test_race_track_cost_puts_the_large_track_and_slow_rules_first():
    from sarsalab.experiments import chapter2

    cfgs = chapter2.experiment_configs(
        chapter2.get_experiment("fig2.7"), runs=1, epochs=1, base_seed=0
    )
    cost = {label: chapter2.cost(cs[0]) for label, cs in cfgs.items()}
    assert cost["one-step (large)"] == 3 * cost["one-step (small)"]
    assert cost["one-step (small)"] > cost["modified (small)"] > cost["rtdp (small)"]


def test_run_then_report_small_sweep(tmp_path, capsys, monkeypatch):
    """A tiny fig2.1 sweep runs, is not re-run, and reports PNG/CSV/JSON with the floor."""
    monkeypatch.chdir(tmp_path)
    args = ["fig2.1", "--runs", "2", "--epochs", "2", "--workers", "1", "--no-progress"]
    assert main(["run", *args, "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["ran"] == 4 and first["already_done"] == 0
    assert main(["run", *args, "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["ran"] == 0 and again["already_done"] == 4
    assert main(["report", *args[:5], "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["floor"]["small"] == pytest.approx(13.3225, abs=1e-3)
    assert {c["label"] for c in rep["curves"]} == {"one-step", "rtdp"}
    out = tmp_path / "sarsalab-report" / "fig2.1"
    for name in ("fig2.1.png", "fig2.1.csv", "fig2.1.json", "fig2.1_trajectory_rtdp.png"):
        assert (out / name).read_bytes()[:4] in (b"\x89PNG", b"labe", b"{\n  ")
    # a report at another scale is refused, not silently mixed
    assert main(["report", "fig2.1", "--runs", "3", "--epochs", "2"]) == 2
    err = capsys.readouterr().err
    assert "lacks 2 run(s)" in err
    # ... and its hint is a command that works as printed: after it, the report succeeds
    hint = err.split("run `", 1)[1].split("`", 1)[0].split()
    assert hint == ["sarsalab", "run", "fig2.1", "--scale", "quick", "--runs", "3", "--epochs", "2"]
    assert main([*hint[1:], "--workers", "1", "--no-progress"]) == 0
    assert main(["report", "fig2.1", "--runs", "3", "--epochs", "2"]) == 0


def _count_runs(db: Path) -> tuple[int, int]:
    con = sqlite3.connect(db)
    try:
        n, distinct = con.execute("SELECT COUNT(*), COUNT(DISTINCT key) FROM runs").fetchone()
    finally:
        con.close()
    return n, distinct


# `sarsalab run` in a subprocess that SIGKILLs its own process group (itself, the
# forkserver, the workers: as a kill from outside would) the moment its third run is stored.
# The kill comes at a known point whatever the machine's speed: no deadline to miss.
KILLED_AFTER_3 = """
import os, signal, sys
from sarsalab import cli
from sarsalab.experiments import sweep

record = sweep._Recorder.record

def record_then_die(self, *args):
    record(self, *args)
    if self.ran == 3:
        os.killpg(0, signal.SIGKILL)

sweep._Recorder.record = record_then_die
sys.exit(cli.main(sys.argv[1:]))
"""


def test_interrupted_run_resumes_without_loss_or_duplicates(tmp_path):
    """Kill `sarsalab run` mid-sweep (SIGKILL of its process group, after its third stored
    run), start it again: only the unfinished runs are done, and the store ends with every
    run exactly once."""
    db = tmp_path / "r.db"
    args = [
        "run",
        "fig2.2",
        "--runs",
        "3",
        "--epochs",
        "3",
        "--workers",
        "2",
        "--store",
        str(db),
        "--no-progress",
        "--json",
    ]
    proc = subprocess.run(
        [sys.executable, "-c", KILLED_AFTER_3, *args],
        cwd=tmp_path,
        start_new_session=True,
        capture_output=True,
        timeout=TIMEOUT,
    )
    assert proc.returncode == -signal.SIGKILL, proc.stderr.decode()
    assert _count_runs(db) == (3, 3)
    res = run_cli(*args, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["distinct_runs"] == 27
    assert out["already_done"] == 3
    assert out["ran"] == 24
    assert _count_runs(db) == (27, 27)


def test_bench_reports_every_method_and_the_reference(capsys):
    """`sarsalab bench racetrack --json` (at a tiny size) names every method, the
    plain-Python reference and their ratio; no speed is asserted (that is not a test's job)."""
    from sarsalab.rules import ALL_METHODS

    assert main(["bench", "racetrack", "--trials", "1", "--python-steps", "2000", "--json"]) == 0
    b = json.loads(capsys.readouterr().out)
    assert [m["method"] for m in b["methods"]] == list(ALL_METHODS)
    assert all(m["steps"] > 0 and m["steps_per_second"] > 0 for m in b["methods"])
    assert b["python_reference"]["steps"] == 2000
    modified = next(m for m in b["methods"] if m["method"] == "modified")
    ratio = modified["steps_per_second"] / b["python_reference"]["steps_per_second"]
    assert b["speedup_modified_vs_python"] == pytest.approx(ratio)


def test_bench_robot_takes_the_crash_test(capsys):
    """`bench robot --crash forward` measures the worlds of the releases before issue 12
    (the JSON says which); the race track refuses the option in one line."""
    args = ["bench", "robot", "--trials", "2", "--python-steps", "50", "--repeats", "1"]
    assert main([*args, "--crash", "forward", "--json"]) == 0
    b = json.loads(capsys.readouterr().out)
    assert b["world"].endswith("crash test forward") and len(b["methods"]) == 5
    assert main(["bench", "racetrack", "--crash", "rays"]) == 2
    assert "--crash applies to the robot only" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("command", "library"),
    [("evaluate", "sarsalab.learners.tabular:evaluate_greedy"),
     ("show", "sarsalab.report.track_replay:racetrack_replay")],
)  # fmt: skip
def test_max_steps_help_gives_the_table_time_out_its_library_function_uses(
    command, library, capsys
):
    """`evaluate TABLE` and `show TABLE --html` time out a race-track trial at their library
    function's default, not the robot's 200: the help says which, read from that function."""
    import importlib
    import inspect

    module, fn = library.split(":")
    default = inspect.signature(getattr(importlib.import_module(module), fn))
    default = default.parameters["max_steps"].default
    with pytest.raises(SystemExit):
        main([command, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert f"a race-track table's trials {default:,})" in text
