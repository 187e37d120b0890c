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
    # radius 0.5 is the default (issue 24), so only the other radii's commands name theirs
    swept = next(r for r in res["readings"] if r["reading"] == "swept r=0.5")
    assert swept["missing"] == [
        f"sarsalab run table4.2 --scale paper --runs 3 --crash swept --store {store}"
    ]
    rays = next(r for r in res["readings"] if r["reading"] == "rays")
    assert rays["missing"] == [
        f"sarsalab run table4.2 --scale paper --runs 3 --crash-radius 1 --store {store}"
    ]
    assert main(["readings", "angle", "--runs", "3", "--store", str(store)]) == 0
    text = capsys.readouterr().out
    # unclamped is the default coding, so only the others' commands name theirs
    assert "sarsalab run table4.4" in text and "--angle-coding clamped" in text
    assert "clamped (rays)" in text and "literal (rays)" in text  # one row per coding
    assert main(["readings", "crash", "--crash", "rays", "--store", str(store)]) == 2


# --------------------------------------------------------------------------------------------
# issue 24's screen and final score


def test_thesis_terms_use_the_thesis_binomial_noise_only():
    """Grid: thesis 28 of 36, ours 26 / 27 / 31 (mean 28) -> 0; standard 23 against 30 ->
    7 / sqrt(36 (23/36)(13/36)), whatever our seeds' spread.  Evaluation: goal 991 of
    1,000 against ours 955 -> -36 / sqrt(1000 .991 .009); a thesis count of 0 uses q =
    1/1000."""
    from sarsalab.report.readings import distance, thesis_terms

    grid = {"kind": "grid", "groups": [
        {"group": "modified", "successful_per_seed": [26, 27, 31], "thesis": {"successful": 28}},
        {"group": "standard", "successful_per_seed": [30, 30, 30], "thesis": {"successful": 23}},
    ]}  # fmt: skip
    t = thesis_terms(grid)
    assert t[0]["z"] == 0.0
    assert t[1]["z"] == pytest.approx(7 / math.sqrt(36 * (23 / 36) * (13 / 36)))
    spread = {**grid, "groups": [{**grid["groups"][1], "successful_per_seed": [20, 40, 30]}]}
    assert thesis_terms(spread)[0]["z"] == t[1]["z"]  # spreading its robots earns nothing
    ev = {"kind": "evaluation", "rows": [
        {"max_steps": 200, "T": 0.0, "target_speed": None,
         "per_seed": [{"goal": 955, "crash": 13, "timeout": 32}],
         "thesis": {"goal": 991, "crash": 5, "timeout": 0}}]}  # fmt: skip
    z = [x["z"] for x in thesis_terms(ev)]
    assert z[0] == pytest.approx(-36 / math.sqrt(1000 * 0.991 * 0.009))
    assert z[1] == pytest.approx(8 / math.sqrt(1000 * 0.005 * 0.995))
    assert z[2] == pytest.approx(32 / math.sqrt(1000 * 0.001 * 0.999))
    assert distance(thesis_terms(ev)) == pytest.approx(math.sqrt(sum(v * v for v in z) / 3))


def _screen(scores: dict, base: float = 2.0) -> dict:
    from sarsalab.report.readings import SCREEN_READINGS

    rows = []
    for name, changes in SCREEN_READINGS.items():
        s = base if not changes else scores.get(name, base + 1)
        rows.append({"reading": name, "changes": changes, "score": s,
                     "passes": None if not changes else s < base})  # fmt: skip
    return {"readings": rows}


def test_final_candidates_follow_the_rule_and_its_caps():
    """Passing the screen: moving-rays 1.0 and rays r=0.5 1.5 (crash readings; the cap
    keeps the lower), move-first 1.2, range r=20 1.9, centres literal 1.1 (the cap keeps
    the two lowest): 2 crash tests x 3 codings + 2 others + their combination."""
    from sarsalab.report.readings import final_candidates

    c = final_candidates(_screen({"moving-rays": 1.0, "rays r=0.5": 1.5, "move-first": 1.2,
                                  "range r=20": 1.9, "centres literal": 1.1}))  # fmt: skip
    crashes = {(r["crash"], r["crash_radius"], r["angle_coding"]) for r in c.values()
               if set(r) == {"crash", "crash_radius", "angle_coding"}}  # fmt: skip
    assert crashes == {(k, 1.0, a) for k in ("rays", "moving-rays")
                       for a in ("clamped", "branch", "unclamped")}  # fmt: skip
    others = [r for r in c.values() if set(r) - {"crash", "crash_radius", "angle_coding"}]
    extra = sorted(tuple(sorted(set(r) - {"crash", "crash_radius", "angle_coding"}))
                   for r in others)  # fmt: skip
    assert extra == [("centres",), ("centres", "turn_order"), ("turn_order",)]
    assert all(r["angle_coding"] == "branch" and r["crash"] == "rays" for r in others)
    assert len(c) == 9
    none = final_candidates(_screen({}))  # nothing passed: the three codings with rays
    assert len(none) == 3


def test_the_final_score_weighs_every_table_alike(monkeypatch):
    """Two candidates, two tables: A's distances 1 and 10, B's 3 and 30; the medians are
    2 and 20, so A scores (1/2 + 10/20) / 2 = 0.5 and B 1.5."""
    from sarsalab.report import readings as R

    dist = {("A", "table4.2"): 1.0, ("A", "table4.6"): 10.0, ("B", "table4.2"): 3.0,
            ("B", "table4.6"): 30.0}  # fmt: skip
    monkeypatch.setattr(R, "FINAL_TABLES", ("table4.2", "table4.6"))
    current = {}
    monkeypatch.setattr(R.report4, "collect", lambda exp, *a, **kw: (exp.id, kw["crash"]))
    monkeypatch.setattr(R.report4, "summary", lambda exp, data: {"kind": "grid", "groups": [],
                                                                 "key": data})  # fmt: skip
    monkeypatch.setattr(R, "thesis_terms", lambda summ: [summ["key"]])
    monkeypatch.setattr(R, "distance", lambda terms: current[terms[0]])
    for (name, eid), d in dist.items():
        current[(eid, name)] = d
    res = R.score_final({"A": {"crash": "A"}, "B": {"crash": "B"}}, None, runs=1, trials=60)
    scores = {r["candidate"]: r["score"] for r in res["candidates"]}
    assert scores == pytest.approx({"A": 0.5, "B": 1.5}) and res["best"] == "A"
    # a distance over 3 contradicts; B's 3.0 on table 4.2 is on the line, not over it
    assert res["candidates"][1]["contradicts"] == ["table4.6"]


def test_a_final_taken_from_its_file_scores_as_from_the_store(monkeypatch, tmp_path):
    """A candidate scored before and written to JSON is read back with its tables, never
    asks the store again, and ranks with the others as if it had been scored today; a file
    of another final (robots, trials, seed, readings, tables) is refused, naming the field."""
    import json

    from sarsalab.report import readings as R
    from sarsalab.validation import ConfigError

    monkeypatch.setattr(R, "FINAL_TABLES", ("table4.2", "table4.6"))
    dist = {("table4.2", "A"): 1.0, ("table4.6", "A"): 10.0, ("table4.2", "B"): 3.0,
            ("table4.6", "B"): 30.0}  # fmt: skip
    asked = []

    def collect(exp, *a, **kw):
        asked.append(kw["crash"])
        return (exp.id, kw["crash"])

    monkeypatch.setattr(R.report4, "collect", collect)
    monkeypatch.setattr(R.report4, "summary", lambda exp, data: {"key": data})
    monkeypatch.setattr(R, "thesis_terms", lambda summ: [{"key": list(summ["key"])}])
    monkeypatch.setattr(R, "distance", lambda terms: dist[tuple(terms[0]["key"])])
    cands = {"A": {"crash": "A"}, "B": {"crash": "B"}}
    whole = R.score_final(cands, None, runs=1, trials=60)
    path = tmp_path / "final.json"
    only_a = {**whole, "candidates": [whole["candidates"][0]]}
    path.write_text(json.dumps(only_a))
    asked.clear()
    scored = R.final_from_file(str(path), cands, runs=1, trials=60)
    assert list(scored) == ["A"]
    again = R.score_final(cands, None, runs=1, trials=60, scored=scored)
    assert asked == ["B", "B"]  # A's tables came from the file
    assert [r["score"] for r in again["candidates"]] == [r["score"] for r in whole["candidates"]]
    assert again["best"] == "A"
    for field, value in (("runs", 3), ("trials", 30), ("base_seed", 1)):
        kw = {"runs": 1, "trials": 60, "base_seed": 0, field: value}
        with pytest.raises(ConfigError, match=field):
            R.final_from_file(str(path), cands, **kw)
    with pytest.raises(ConfigError, match="readings"):
        R.final_from_file(str(path), {"A": {"crash": "other"}}, runs=1, trials=60)
    path.write_text(json.dumps({**only_a, "candidates": [
        {**only_a["candidates"][0], "tables": {"table4.2": {}}}]}))  # fmt: skip
    with pytest.raises(ConfigError, match="lacks tables"):
        R.final_from_file(str(path), cands, runs=1, trials=60)
    path.write_text(json.dumps({"which": "screen"}))
    with pytest.raises(ConfigError, match="which"):
        R.final_from_file(str(path), cands, runs=1, trials=60)


def test_the_screen_read_from_its_file_gives_the_committed_candidates():
    """The committed screen summary yields the same nine candidates as the store did (the
    budget's rule); a file of other trials is refused."""
    from pathlib import Path

    from sarsalab.report import readings as R
    from sarsalab.validation import ConfigError

    path = Path(__file__).resolve().parents[1] / "docs" / "results" / "readings-screen.json"
    screen = R.screen_from_file(str(path), trials=30_000, base_seed=0)
    cands = R.final_candidates(screen)
    assert len(cands) == 9
    assert {c["crash_radius"] for c in cands.values()} == {1.0, 0.5}
    with pytest.raises(ConfigError, match="trials"):
        R.screen_from_file(str(path), trials=3_000, base_seed=0)
