"""The score of docs/readings.md (issue 12), at hand-computed cases, and `sarsalab
readings` on a store that lacks every reading's runs (it names the commands that make
them)."""

from __future__ import annotations

import json
import math

import pytest

from sarsalab.cli import main
from sarsalab.report.readings import (
    CRASH_READINGS,
    evaluation_terms,
    grid_terms,
    table_score,
)


def test_grid_term_by_hand():
    """Modified Q: thesis 28 of 36, ours 26, 27, 31 (mean 28) over 3 seeds -> z = 0;
    standard: thesis 23, ours 30 each -> z = 7 / (sqrt(36 (23/36)(13/36)) sqrt(4/3))."""
    summ = {"kind": "grid", "groups": [
        {"group": "modified", "successful_per_seed": [26, 27, 31], "thesis": {"successful": 28}},
        {"group": "standard", "successful_per_seed": [30, 30, 30], "thesis": {"successful": 23}},
        {"group": "extra", "successful_per_seed": [1, 2, 3], "thesis": None},
    ]}  # fmt: skip
    terms = grid_terms(summ)
    assert [t["what"] for t in terms] == ["modified successful", "standard successful"]
    assert terms[0]["z"] == 0.0
    sigma = math.sqrt(36 * (23 / 36) * (13 / 36)) * math.sqrt(4 / 3)
    assert terms[1]["z"] == pytest.approx(7 / sigma)
    assert table_score(summ)["score"] == pytest.approx(math.sqrt((7 / sigma) ** 2 / 2))


def test_evaluation_terms_by_hand():
    """A row with thesis crash 5, time-out 4 and our seeds' counts (0, 0, 0) and (4, 6, 8):
    crash z = (0 - 5) / sqrt(0 + 5); time-out z = (6 - 4) / sqrt(4 + 4)."""
    summ = {"kind": "evaluation", "rows": [
        {"max_steps": 200, "T": 0.0, "target_speed": None,
         "per_seed": [{"crash": 0, "timeout": 4}, {"crash": 0, "timeout": 6},
                      {"crash": 0, "timeout": 8}],
         "thesis": {"crash": 5, "timeout": 4}},
        {"max_steps": 200, "T": 0.5, "target_speed": None, "per_seed": [], "thesis": None},
    ]}  # fmt: skip
    terms = evaluation_terms(summ)
    assert [t["what"] for t in terms] == ["200 steps, T 0: crash", "200 steps, T 0: timeout"]
    assert terms[0]["z"] == pytest.approx(-5 / math.sqrt(5))
    assert terms[1]["z"] == pytest.approx(2 / math.sqrt(8))
    # the thesis's zero counts use a noise floor of 1: (3 - 0) / sqrt(0 + 1)
    summ["rows"][0]["thesis"] = {"crash": 0, "timeout": 4}
    summ["rows"][0]["per_seed"] = [{"crash": 3, "timeout": 4}] * 3
    assert evaluation_terms(summ)[0]["z"] == pytest.approx(3.0)


def test_readings_on_a_store_without_them_name_the_commands(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    store = tmp_path / "r.db"
    assert main(["run", "table4.6", "--trials", "20", "--store", str(store), "--workers", "1",
                 "--no-progress", "--json"]) == 0  # fmt: skip
    capsys.readouterr()
    assert main(["readings", "crash", "--runs", "3", "--store", str(store), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert [r["reading"] for r in res["readings"]] == [r.name for r in CRASH_READINGS]
    assert res["best"] is None and all(r["score"] is None for r in res["readings"])
    swept = next(r for r in res["readings"] if r["reading"] == "swept r=0.5")
    assert swept["missing"] == [
        f"sarsalab run table4.2 --scale paper --runs 3 --crash swept --crash-radius 0.5 "
        f"--store {store}"
    ]
    assert main(["readings", "angle", "--runs", "3", "--store", str(store)]) == 0
    text = capsys.readouterr().out
    # literal is the default coding, so only the others' commands name theirs
    assert "sarsalab run table4.4" in text and "--angle-coding clamped" in text
    assert "clamped (rays)" in text and "literal (rays)" in text  # one row per coding
    assert main(["readings", "crash", "--crash", "rays", "--store", str(store)]) == 2
