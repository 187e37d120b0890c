"""`sarsalab report` without scale options: it reports the store's one complete set of runs
and says which, lists every complete set (each with a command that works as printed) when
there are several, and never offers a set with a run missing.  With scale options given it
behaves as before.  Runs are chapter 2's cheapest: fig2.1 (two curves on the small track),
one run per curve and a few epochs."""

from __future__ import annotations

import json
import shlex
import sqlite3
from pathlib import Path

import pytest

from sarsalab.cli import build_parser, main
from sarsalab.cli.common import same_options
from sarsalab.experiments.store import ResultStore

FAST = ["--workers", "1", "--no-progress"]


@pytest.fixture
def store(tmp_path, monkeypatch) -> Path:
    monkeypatch.chdir(tmp_path)  # reports go to ./sarsalab-report
    return tmp_path / "r.db"


def run(capsys, *args: str) -> dict:
    """`sarsalab run ... --json`; its printed summary."""
    assert main(["run", *args, *FAST, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def listed_commands(err: str) -> list[list[str]]:
    """The indented `sarsalab ...` commands of an error message, as argv lists."""
    return [shlex.split(line)[1:] for line in err.splitlines() if line.startswith("  sarsalab ")]


def delete_run(db: Path, n_trials: int) -> None:
    """Remove one stored run of ``n_trials`` trials (its arrays and tags too), as if the
    sweep that makes it had been interrupted."""
    con = sqlite3.connect(db)
    try:
        (key,) = con.execute(
            "SELECT key FROM runs WHERE json_extract(config, '$.n_trials') = ?", (n_trials,)
        ).fetchone()
        with con:
            for table in ("arrays", "tags", "runs"):
                con.execute(f"DELETE FROM {table} WHERE key = ?", (key,))
    finally:
        con.close()


def drop_table(db: Path, table: str) -> None:
    con = sqlite3.connect(db)
    try:
        with con:
            con.execute(f"DROP TABLE {table}")
    finally:
        con.close()


SET_A = ["--scale", "quick", "--runs", "1", "--epochs", "2"]  # 40 trials a run
SET_B = ["--scale", "quick", "--runs", "1", "--epochs", "3", "--seed", "7"]  # 60


def test_one_complete_set_is_reported_and_named(store, capsys):
    run(capsys, "fig2.1", *SET_B, "--store", str(store))
    assert main(["report", "fig2.1", "--store", str(store)]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first == (
        f"report: the store {store} holds one complete set of fig2.1 runs: "
        "--scale quick --runs 1 --epochs 3 --seed 7; reporting it"
    )
    assert main(["report", "fig2.1", "--store", str(store), "--json"]) == 0
    chosen = json.loads(capsys.readouterr().out)
    assert chosen.pop("selected") == {
        "options": "--scale quick --runs 1 --epochs 3 --seed 7",
        "runs": 1,
        "epochs": 3,
        "seed": 7,
    }
    # exactly what the explicit options report
    assert main(["report", "fig2.1", *SET_B, "--store", str(store), "--json"]) == 0
    assert chosen == json.loads(capsys.readouterr().out)


def test_several_complete_sets_are_listed_and_each_command_works(store, capsys):
    out_dir = store.parent / "my report"
    a = run(capsys, "fig2.1", *SET_A, "--store", str(store))
    run(capsys, "fig2.1", *SET_B, "--store", str(store))
    assert main(["report", "fig2.1", "--store", str(store), "--out", str(out_dir)]) == 2
    err = capsys.readouterr().err
    assert f"the store {store} holds 2 complete sets of fig2.1 runs" in err
    cmds = listed_commands(err)
    tail = ["--store", str(store), "--out", str(out_dir)]
    assert cmds == [
        ["report", "fig2.1", *SET_A, *tail],
        ["report", "fig2.1", *SET_B, *tail],
    ]
    for argv in cmds:
        assert main([*argv, "--json"]) == 0, capsys.readouterr().err
        summ = json.loads(capsys.readouterr().out)
        assert "selected" not in summ  # options given: today's behaviour
        assert summ["files"][0].startswith(str(out_dir / "fig2.1"))
    # run's next hint repeats its options, so it works with several sets stored
    assert main(shlex.split(a["next"])[1:]) == 0


def test_an_incomplete_set_is_not_offered(store, capsys):
    run(capsys, "fig2.1", *SET_A, "--store", str(store))
    run(capsys, "fig2.1", *SET_B, "--store", str(store))
    delete_run(store, 60)
    assert main(["report", "fig2.1", "--store", str(store)]) == 0
    assert "runs: --scale quick --runs 1 --epochs 2; reporting it" in capsys.readouterr().out


def test_no_complete_set_names_the_unfinished_ones(store, capsys):
    run(capsys, "fig2.1", *SET_B, "--store", str(store))
    delete_run(store, 60)
    assert main(["report", "fig2.1", "--store", str(store)]) == 2
    err = capsys.readouterr().err
    assert f"the store {store} lacks 50 run(s) of fig2.1 at this scale (25 runs per curve" in err
    (todo,) = listed_commands(err)
    assert todo == ["run", "fig2.1", *SET_B, "--store", str(store)]
    assert main([*todo, *FAST]) == 0  # the printed command finishes the set ...
    capsys.readouterr()
    assert main(["report", "fig2.1", "--store", str(store)]) == 0  # ... which is then reported
    assert "--epochs 3 --seed 7; reporting it" in capsys.readouterr().out


def test_store_without_the_sweeps_table(store, capsys):
    """A store written before runs were recorded (the same layout minus `sweeps`) opens and
    works: its named-scale sets are found, and the next `run` adds the table."""
    run(capsys, "fig2.1", "--scale", "quick", "--store", str(store))
    run(capsys, "fig2.1", *SET_B, "--store", str(store))
    drop_table(store, "sweeps")
    with ResultStore(store) as s:
        assert s.sweeps("fig2.1") == []
        assert s.count("fig2.1") == 12
    # SET_B is not a named scale, so only quick is found
    assert main(["report", "fig2.1", "--store", str(store)]) == 0
    assert "runs: --scale quick; reporting it" in capsys.readouterr().out
    assert main(["report", "fig2.1", *SET_B, "--store", str(store)]) == 0
    capsys.readouterr()
    run(capsys, "fig2.1", *SET_B, "--store", str(store))  # nothing to run; records the set
    with ResultStore(store) as s:
        assert s.sweeps("fig2.1") == [{"epochs": 3, "runs": 1, "seed": 7}]
    assert main(["report", "fig2.1", "--store", str(store)]) == 2
    assert len(listed_commands(capsys.readouterr().err)) == 2


def test_a_named_scale_inside_a_larger_set_is_not_a_set_of_its_own(store, capsys):
    """quick's 5 runs per curve are the first 5 of a recorded --runs 10 at 50 epochs."""
    run(capsys, "fig2.1", "--runs", "10", "--epochs", "50", "--store", str(store))
    assert main(["report", "fig2.1", "--store", str(store)]) == 0
    assert "runs: --scale quick --runs 10; reporting it" in capsys.readouterr().out
    run(capsys, "fig2.1", "--scale", "quick", "--store", str(store))  # now recorded: a set
    assert main(["report", "fig2.1", "--store", str(store)]) == 2
    assert [c[2:-2] for c in listed_commands(capsys.readouterr().err)] == [
        ["--scale", "quick"],
        ["--scale", "quick", "--runs", "10"],
    ]


def test_group_run_then_member_report(store, capsys):
    run(
        capsys,
        "chapter2",
        "--scale",
        "quick",
        "--runs",
        "1",
        "--epochs",
        "1",
        "--store",
        str(store),
    )
    with ResultStore(store) as s:
        recorded = [{"epochs": 1, "runs": 1, "seed": 0}]
        assert s.sweeps("chapter2") == recorded
        assert all(s.sweeps(f"fig2.{i}") == recorded for i in range(1, 8))
    run(capsys, "fig2.3", *SET_A, "--store", str(store))
    assert main(["report", "fig2.5", "--store", str(store)]) == 0
    assert "fig2.5 runs: --scale quick --runs 1 --epochs 1; reporting it" in (
        capsys.readouterr().out
    )
    assert main(["report", "fig2.3", "--store", str(store)]) == 2
    assert len(listed_commands(capsys.readouterr().err)) == 2


def test_options_given_behave_as_before(store, capsys):
    run(capsys, "fig2.1", *SET_A, "--store", str(store))
    run(capsys, "fig2.1", *SET_B, "--store", str(store))
    assert main(["report", "fig2.1", *SET_A, "--store", str(store)]) == 0
    assert not capsys.readouterr().out.startswith("report:")
    # any one scale option, even a default, selects by the options: here paper at seed 0
    for given in (["--seed", "0"], ["--scale", "paper"], ["--epochs", "2"]):
        assert main(["report", "fig2.1", *given, "--store", str(store)]) == 2
        err = capsys.readouterr().err
        assert "lacks" in err and "complete sets" not in err and "unfinished" not in err, err


def test_printed_options_always_select_explicitly():
    """`run`'s next hint never is the bare `report X`, which would pick a set by itself."""

    def same(*argv: str) -> str:
        return same_options(build_parser().parse_args(["run", "fig2.1", *argv]))

    assert same() == " --scale paper"
    assert same("--scale", "paper", "--seed", "0") == " --scale paper"
    assert same("--seed", "3") == " --seed 3"
    assert same("--scale", "quick", "--store", "a b.db") == " --scale quick --store 'a b.db'"


def test_store_records_sweeps(tmp_path):
    with ResultStore(tmp_path / "s.db") as s:
        assert s.sweeps() == []
        assert s.add_sweep(["fig2.1", "chapter2"], {"runs": 1, "seed": 0}) == 2
        assert s.add_sweep("fig2.1", {"seed": 0, "runs": 1}) == 0  # key order is irrelevant
        assert s.add_sweep("fig2.1", {"runs": 2, "seed": 0}) == 1
        assert s.sweeps("fig2.1") == [{"runs": 1, "seed": 0}, {"runs": 2, "seed": 0}]
        assert s.sweeps(["chapter2", "fig2.1"]) == s.sweeps()
        assert s.sweeps("chapter2") == [{"runs": 1, "seed": 0}]
        assert s.sweeps([]) == []
        with pytest.raises(TypeError, match=r"options\['x'\]"):
            s.add_sweep("fig2.1", {"x": object()})


def test_robot_sets_name_trials_crash_and_seed(store, capsys):
    """Chapter 4's cheapest experiment (table 4.6: one robot): its sets differ in --trials,
    --crash and --seed, and the listed commands select each."""
    first = ["--trials", "50", "--crash", "proximity", "--seed", "3"]
    run(capsys, "table4.6", *first, "--store", str(store))
    assert main(["report", "table4.6", "--store", str(store)]) == 0
    assert (
        capsys.readouterr()
        .out.splitlines()[0]
        .endswith(
            "table4.6 runs: --scale quick --trials 50 --crash proximity --seed 3; reporting it"
        )
    )
    run(capsys, "table4.6", "--trials", "50", "--store", str(store))
    assert main(["report", "table4.6", "--store", str(store)]) == 2
    cmds = listed_commands(capsys.readouterr().err)
    assert [c[2:-2] for c in cmds] == [
        ["--scale", "quick", "--trials", "50"],
        ["--scale", "quick", *first],
    ]
    for argv in cmds:
        assert main([*argv, "--json"]) == 0
        assert "selected" not in json.loads(capsys.readouterr().out)
