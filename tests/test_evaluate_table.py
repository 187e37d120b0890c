"""`sarsalab evaluate TABLE.npz`: a race-track table's greedy trials beside the track's
optimal floor.  The optimal table (value iteration's Q) must average the floor, the
numbers must be evaluate_greedy's, and options of other file kinds are refused in one
line."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sarsalab.cli import EXIT_BAD_INPUT, main
from sarsalab.learners.tabular import evaluate_greedy
from sarsalab.solvers import optimal_expected_steps, value_iteration


def _table(path, q, track="small"):
    params = json.dumps({"rule": "modified", "lam": 0.75})
    np.savez(path, q=q, steps=np.zeros(1, dtype=np.int64), params=np.array(params),
             track=np.array(track))  # fmt: skip
    return path


@pytest.fixture(scope="module")
def optimal(tmp_path_factory):
    return _table(tmp_path_factory.mktemp("table") / "optimal.npz", value_iteration("small").q)


def _evaluate(capsys, *args) -> dict:
    assert main(["evaluate", *map(str, args), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_the_optimal_table_averages_the_floor(optimal, capsys):
    out = _evaluate(capsys, optimal, "--episodes", "2000", "--seed", "4")
    floor = optimal_expected_steps("small")
    assert out["optimal_floor"] == pytest.approx(floor)
    assert out["capped"] == 0
    # the mean of 2,000 trials of the optimal policy: the floor within 4 standard errors
    se = out["std_steps"] / np.sqrt(out["trials"])
    assert abs(out["mean_steps"] - floor) < 4 * se, (out["mean_steps"], floor, se)
    assert out["ratio_to_floor"] == pytest.approx(out["mean_steps"] / floor)


def test_the_numbers_are_evaluate_greedys(optimal, tmp_path, capsys):
    # a worse table: the optimal one with one action's values raised in every state, so
    # the greedy policy always accelerates up-right where it can (ties at random elsewhere)
    q = value_iteration("small").q.copy()
    q[:, 8] += 3.0
    bad = _table(tmp_path / "bad.npz", q)
    out = _evaluate(capsys, bad, "--episodes", "50", "--max-steps", "300", "--seed", "2")
    ref = evaluate_greedy("small", q, n_trials=50, seed=2, max_steps=300)
    assert out["mean_steps"] == pytest.approx(float(np.mean(ref.steps)))
    assert out["capped"] == ref.capped and out["trials"] == 50 and out["max_steps"] == 300
    assert out["mean_steps"] > out["optimal_floor"]
    assert main(["evaluate", str(bad), "--episodes", "50", "--max-steps", "300"]) == 0
    text = capsys.readouterr().out
    assert "small track, greedy" in text and "x floor" in text


def test_other_files_options_are_refused_in_one_line(optimal, tmp_path, capsys):
    cases = [
        (["evaluate", str(optimal), "--rooms", "5"], "--rooms applies to a robot controller"),
        (["evaluate", str(optimal), "--world", "big"], "--world applies to a robot controller"),
        (["evaluate", str(optimal), "--episodes", "0"], "--episodes must be at least 1"),
        (["evaluate", str(optimal), "--track", "large"], "the track 'large' has"),
        (["evaluate", str(tmp_path / "nothing.npz"), "--track", "small"],
         "--track applies to a race-track table"),
    ]  # fmt: skip
    for args, needle in cases:
        assert main(args) == EXIT_BAD_INPUT, args
        err = capsys.readouterr().err
        assert needle in err, err
        assert len(err.strip().splitlines()) == 1


def test_save_table_writes_what_load_table_reads(tmp_path):
    """`train --save`'s file (report.track_replay.save_table) is a table file that load_table reads
    back whole, its track named."""
    from sarsalab.envs.racetrack import load_track
    from sarsalab.report.track_replay import is_table_file, load_table, save_table

    q = value_iteration("small").q
    params = {"rule": "modified", "lam": 0.75}
    path = save_table(tmp_path / "t.npz", load_track("small"), q, np.arange(3), params)
    assert is_table_file(path)
    track, q2, params2 = load_table(path)
    assert track.name == "small" and np.array_equal(q2, q) and params2 == params
    with np.load(path) as z:
        assert list(z["steps"]) == [0, 1, 2] and str(z["track"][()]) == "small"
