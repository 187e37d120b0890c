"""experiments/scales.py, the one place every chapter's scale options are resolved and the
`sarsalab run` command of a set is written: hand-made scales, each rule of the command
(nearest named scale, overrides, readings only where they differ, legacy values, seed,
store quoted) checked on its own, and the command run back through the parser."""

from __future__ import annotations

import shlex

import pytest

from sarsalab.cli import build_parser
from sarsalab.experiments import chapter2, chapter4, scales
from sarsalab.experiments.store import DEFAULT_STORE, MissingRuns, ResultStore, config_key
from sarsalab.validation import ConfigError

TOY = {"paper": {"runs": 10, "trials": 1000}, "quick": {"runs": 2, "trials": 100}}
READINGS = {"crash": "rays", "crash_radius": 1.0, "angle_coding": "literal"}


def test_resolve_takes_the_named_scale_and_checks_each_override_by_name():
    kw = {"length": "trials", "low": 10, "high": 5000}
    assert scales.resolve(TOY, "quick", runs=None, value=None, **kw) == (2, 100)
    assert scales.resolve(TOY, "paper", runs=3, value=None, **kw) == (3, 1000)
    assert scales.resolve(TOY, "quick", runs=None, value=5000, **kw) == (2, 5000)
    with pytest.raises(ConfigError, match="valid scales are: paper, quick"):
        scales.resolve(TOY, "huge", runs=None, value=None, **kw)
    with pytest.raises(ConfigError, match="trials"):
        scales.resolve(TOY, "quick", runs=None, value=9, **kw)
    with pytest.raises(ConfigError, match="runs"):
        scales.resolve(TOY, "quick", runs=0, value=None, **kw)


def test_the_options_name_the_nearest_scale_then_only_what_differs():
    def opts(runs, trials, seed=0, **extra):
        given = {"runs": runs, "trials": trials, "seed": seed, **extra}
        return scales.scale_options(TOY, "trials", given, readings=READINGS)

    assert opts(10, 1000) == "--scale paper"
    assert opts(2, 100) == "--scale quick"
    # as many overrides from either scale: the nearer in size (|log ratio| summed) wins
    assert opts(2, 1000) == "--scale paper --runs 2"
    assert opts(3, 150) == "--scale quick --runs 3 --trials 150"
    assert opts(9, 900) == "--scale paper --runs 9 --trials 900"
    assert opts(2, 100, seed=7) == "--scale quick --seed 7"
    assert opts(2, 100, crash="rays", crash_radius=1.0) == "--scale quick"
    assert opts(2, 100, crash="swept", crash_radius=0.5) == (
        "--scale quick --crash swept --crash-radius 0.5"
    )
    # without readings (the race track, the gym experiments) no reading is ever named
    assert scales.scale_options(TOY, "trials", {"runs": 2, "trials": 100, "seed": 0,
                                                "crash": "swept"}) == "--scale quick"  # fmt: skip


def test_a_reading_a_set_does_not_list_is_its_legacy_value():
    legacy = {"crash_radius": 1.0, "angle_coding": "clamped"}
    base = {"runs": 2, "trials": 100, "seed": 0, "crash": "rays"}
    got = scales.scale_options(TOY, "trials", base, readings=READINGS, legacy=legacy)
    assert got == "--scale quick --angle-coding clamped"
    got = scales.scale_options(TOY, "trials", {**base, "angle_coding": "literal"},
                               readings=READINGS, legacy=legacy)  # fmt: skip
    assert got == "--scale quick"


def test_the_store_is_last_and_quoted_and_the_default_store_is_left_out():
    opts = {"runs": 2, "trials": 100, "seed": 0}
    assert scales.run_command("x", TOY, "trials", opts) == "sarsalab run x --scale quick"
    assert scales.run_command("x", TOY, "trials", opts, store=DEFAULT_STORE).endswith("quick")
    cmd = scales.run_command("x", TOY, "trials", opts, store="my runs/a b.db")
    assert cmd == "sarsalab run x --scale quick --store 'my runs/a b.db'"
    assert shlex.split(cmd)[-1] == "my runs/a b.db"


@pytest.mark.parametrize(
    ("eid", "module", "length", "opts", "readings"),
    [
        ("fig2.1", chapter2, "epochs", {"runs": 3, "epochs": 7, "seed": 2}, None),
        ("table4.2", chapter4, "trials", {"runs": 2, "trials": 300, "seed": 0,
                                          "crash": "swept", "crash_radius": 0.5}, READINGS),
    ],
)  # fmt: skip
def test_the_command_parses_back_to_the_same_set(eid, module, length, opts, readings):
    """What `sarsalab run` makes of the printed command is the set it was written for."""
    cmd = scales.run_command(eid, module.SCALES, length, opts, store="s t.db",
                             readings=readings)  # fmt: skip
    args = build_parser().parse_args(shlex.split(cmd)[1:])
    runs, n = module.resolve_scale(args.scale, args.runs, getattr(args, length))
    assert (runs, n) == (opts["runs"], opts[length]) and args.store == "s t.db"
    assert (args.seed or 0) == opts["seed"]
    if readings:
        assert args.crash == opts["crash"] and args.crash_radius == opts["crash_radius"]


def test_a_set_the_store_lacks_runs_of_is_refused_naming_its_run_command(tmp_path):
    """One message for every report (scales.missing_runs): how many runs are missing, the
    set in the experiment's words with its base seed, the `sarsalab run` command."""
    cells = {"a": {1: [{"x": 1, "seed": 0}, {"x": 1, "seed": 1}]}, "b": {2: [{"x": 2, "seed": 0}]}}
    opts = {"runs": 2, "trials": 100, "seed": 3}
    with ResultStore(tmp_path / "s.db") as store:
        store.put(config_key(cells["a"][1][0]), cells["a"][1][0], {"y": 1})
        with pytest.raises(MissingRuns) as err:
            scales.stored_cells(store, cells, "toy", TOY, "trials", opts, words="2 seeds")
        assert str(err.value) == (
            f"the store {store.path} lacks 2 run(s) of toy at this scale (2 seeds, base seed "
            f"3); run `sarsalab run toy --scale quick --seed 3 --store {store.path}` first"
        )
        for per in cells.values():
            for cfgs in per.values():
                for c in cfgs:
                    store.put(config_key(c), c, {"y": c["x"]})
        got = scales.stored_cells(store, cells, "toy", TOY, "trials", opts, words="2 seeds")
    assert [[r.result["y"] for r in rows] for per in got.values() for rows in per.values()] == [
        [1, 1],
        [2],
    ]
    of = scales.missing_runs("toy", TOY, "trials", opts, store=DEFAULT_STORE, missing=1,
                             total=5, words="w")  # fmt: skip
    assert "lacks 1 of the 5 run(s) of toy" in str(of) and "--store" not in str(of)
