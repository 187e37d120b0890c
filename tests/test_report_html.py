"""`sarsalab report all --html` (issue 14 §1, §3): one self-contained page of every
experiment, ours beside the thesis, the missing ones with the command that makes them, and
the page in a real browser.  The store is chapter 2's cheapest sweep (fig2.1: two curves,
two runs of one epoch); the robot chapters' comparisons are checked on hand-written
summaries of the shape their reports give."""

from __future__ import annotations

import base64
import html
import json
import re
import types
from pathlib import Path

import pytest

import browser
from sarsalab.chapters import CHAPTERS, REPORT_INTERFACE, Chapter
from sarsalab.cli import main
from sarsalab.report import html as report_html
from sarsalab.report.tables import Table

FAST = ["--workers", "1", "--no-progress"]
TINY = ["--scale", "quick", "--runs", "2", "--epochs", "1"]
SMALLER = ["--scale", "quick", "--runs", "1", "--epochs", "1"]
#: each part's heading, as the command line gives them to the page
TITLES = {g: c.title for g, c in CHAPTERS.items()}


def _report(capsys, *args: str) -> dict:
    assert main(["report", *args, "--html", "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    """The page of a store holding fig2.1 only, in two sets (the second's runs are among
    the first's): (its path, the --json summary, the fig2.1 report summary, the store)."""
    tmp = tmp_path_factory.mktemp("html")
    store = tmp / "r.db"
    assert main(["run", "fig2.1", *TINY, "--store", str(store), *FAST]) == 0
    assert main(["run", "fig2.1", *SMALLER, "--store", str(store), *FAST]) == 0
    out = tmp / "rep"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["report", "all", "--html", "--json", "--store", str(store),
                     "--out", str(out)]) == 0  # fmt: skip
    summ = json.loads(buf.getvalue())
    fig = json.loads((out / "fig2.1" / "fig2.1.json").read_text())
    return Path(summ["html"]), summ, fig, store


def test_the_page_shows_ours_beside_the_thesis(page):
    path, summ, fig, _ = page
    assert path.name == "report.html" and path.parent.name == "rep"
    text = path.read_text(encoding="utf-8")
    one_step = next(c for c in fig["curves"] if c["rule"] == "one-step")
    ours = one_step["first_trial_mean"]
    # the thesis's first trial (A.1) beside ours, with the difference and the ratio
    row = re.search(r"<tr><td>one-step: first trial \(steps\)</td>(.*?)</tr>", text).group(1)
    cells = re.findall(r"<td[^>]*>(.*?)</td>", row)
    assert cells[0].startswith(f"{ours:,.0f}")
    assert cells[2] == "over 1,200"
    assert cells[3] == f"{ours - 1200:+,.0f}"
    assert cells[4] == f"×{ours / 1200:.2f}"
    # our table: every curve's trial-1 mean, and the provenance of the set
    for c in fig["curves"]:
        assert f"{c['first_trial_mean']:,.0f} ± {c['first_trial_sd']:,.0f}" in text
    assert "sarsalab run fig2.1 --scale quick --runs 2 --epochs 1 --store" in text
    entry = next(e for e in summ["experiments"] if e["id"] == "fig2.1")
    assert entry["reported"] and entry["runs"] == 4 and entry["wall_time"] > 0
    assert entry["options"] == "--scale quick --runs 2 --epochs 1"
    assert entry["comparisons"] == 1 and entry["figures"] == 3
    for key in ("numpy", "numba", "python", "sarsalab"):
        assert summ["versions"][key] and summ["versions"][key] in text
    assert summ["machine"]["cpus"] and f"{summ['machine']['cpus']} CPUs" in text


def test_every_experiment_is_listed_and_the_missing_ones_with_their_command(page):
    path, summ, _, store = page
    text = path.read_text(encoding="utf-8")
    ids = [i for ch in CHAPTERS.values() for i in ch.ids]
    assert [e["id"] for e in summ["experiments"]] == ids
    assert summ["reported"] == 1 and summ["missing"] == len(ids) - 1
    for i in ids:
        assert f'href="#{report_html.anchor(i)}"' in text  # in the index
    table = next(e for e in summ["experiments"] if e["id"] == "table4.2")
    assert not table["reported"]
    cmd = f"sarsalab run table4.2 --scale paper --store {store}"
    assert table["todo"][0]["command"] == cmd and cmd in text
    # a part with nothing stored says the one command that makes all of it
    assert f"sarsalab run chapter5 --scale quick --store {store}" in text
    # fig2.2 shares fig2.1's runs but lacks its own: missing too, not an error
    assert not next(e for e in summ["experiments"] if e["id"] == "fig2.2")["reported"]


def test_every_part_is_headed_by_its_chapter_s_title(page):
    """The headings are the registry's titles (the modern part was once headed "sb3")."""
    text = page[0].read_text(encoding="utf-8")
    heads = re.findall(r'<h2 id="exp-([^"]*)">(.*?)</h2>', text)
    assert heads == [(g, html.escape(c.title)) for g, c in CHAPTERS.items()]
    assert '<h2 id="exp-sb3">Today&#x27;s agents beside the thesis&#x27;s' in text


def test_the_page_is_self_contained(page):
    path, *_ = page
    text = path.read_text(encoding="utf-8")
    srcs = re.findall(r'\ssrc="([^"]*)"', text)
    assert len(srcs) == 3  # the curves, the two greedy trajectories
    for s in srcs:
        head, data = s.split(",", 1)
        assert head == "data:image/png;base64"
        assert base64.b64decode(data)[:8] == b"\x89PNG\r\n\x1a\n"
    assert not re.search(r"https?://", text)
    assert "<link" not in text and "<script" not in text and "@import" not in text
    hrefs = re.findall(r'href="([^"]*)"', text)
    assert all(h.startswith("#") or not re.match(r"[a-z]+:", h) for h in hrefs)
    # the file links are relative and point at the files report wrote beside the page
    files = [h for h in hrefs if not h.startswith("#")]
    assert files and all((path.parent / h).is_file() for h in files)


def test_of_several_sets_the_page_reports_the_most_runs_and_lists_the_others(page):
    path, summ, _, store = page
    e = next(e for e in summ["experiments"] if e["id"] == "fig2.1")
    assert e["options"] == "--scale quick --runs 2 --epochs 1"
    assert "the most runs" in e["why"]
    assert e["other_sets"] == [
        f"sarsalab report fig2.1 --scale quick --runs 1 --epochs 1 --store {store}"
    ]
    assert e["other_sets"][0] in path.read_text(encoding="utf-8")


def test_a_set_the_options_name_and_the_store_lacks_is_listed_not_an_error(page, tmp_path, capsys):
    store = page[3]
    summ = _report(capsys, "fig2.1", "--runs", "3", "--epochs", "1", "--store", str(store),
                   "--out", str(tmp_path / "o"))  # fmt: skip
    assert Path(summ["html"]).name == "report-fig2.1.html"
    (e,) = summ["experiments"]
    assert not e["reported"]
    assert "2 of the 6 runs" in e["missing"]
    assert e["todo"] == [{"command": f"sarsalab run fig2.1 --scale quick --runs 3 --epochs 1 "
                                     f"--store {store}"}]  # fmt: skip


def test_report_all_needs_html_and_a_store(tmp_path, capsys):
    assert main(["report", "all", "--store", str(tmp_path / "r.db")]) == 2
    assert "add --html" in capsys.readouterr().err
    assert main(["report", "all", "--html", "--store", str(tmp_path / "none.db")]) == 2
    err = capsys.readouterr().err
    assert "no results store" in err and "sarsalab run chapter2 --scale quick" in err
    assert not (tmp_path / "none.db").exists()


def test_the_page_is_written_atomically(tmp_path, monkeypatch):
    entries = [report_html.Entry("fig2.1", "chapter2", "t", missing="m",
                                 todo=[{"command": "sarsalab run fig2.1"}])]  # fmt: skip
    meta = report_html.page_meta(tmp_path / "r.db", "sarsalab report all --html")
    path = report_html.write_page(tmp_path / "report.html", entries, meta, titles=TITLES)
    before = path.read_bytes()
    assert b"sarsalab run fig2.1" in before

    def fail(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr("sarsalab.io.os.replace", fail)
    entries[0].todo = [{"command": "sarsalab run fig2.2"}]
    with pytest.raises(OSError, match="disk full"):
        report_html.write_page(path, entries, meta, titles=TITLES)
    assert path.read_bytes() == before  # the old page, whole
    assert [p.name for p in tmp_path.iterdir()] == ["report.html"]  # no temporary left


def test_run_times_sums_the_stored_runs_only(tmp_path):
    from sarsalab.experiments.store import ResultStore, config_key

    with ResultStore(tmp_path / "r.db") as st:
        keys = []
        for i, wall in enumerate((1.5, 2.25)):
            cfg = {"i": i}
            keys.append(config_key(cfg))
            st.put(keys[-1], cfg, {"x": i}, wall_time=wall)
        got = st.run_times([*keys, keys[0], "not-a-key"])
        assert got["runs"] == 2 and got["wall_time"] == 3.75
        assert got["first"] <= got["last"] and got["first"].startswith("20")
        assert st.run_times(["not-a-key"]) == {"runs": 0, "wall_time": 0.0, "first": None,
                                               "last": None}  # fmt: skip


# --------------------------------------------------------------------------------------------
# the robot chapters' numbers beside the thesis's (hand-written summaries of their shape)


def _iv(lo, hi, inside):
    return {"pi95": [lo, hi], "thesis_inside": inside, "n": 3}


GRID = {
    "experiment": "table4.2",
    "title": "on-line",
    "kind": "grid",
    "thesis": "the thesis says",
    "scale": {"robots_per_cell": 3, "window": 5000},
    "groups": [
        {"group": "standard", "successful": {"mean": 19.1, "sd": 1.4},
         "successful_interval": _iv(15.7, 22.5, False), "successful_per_seed": [19, 20, 18],
         "updates_millions": 2.93, "trial_length": 45.2, "diverged": 0,
         "thesis": {"successful": 23, "updates_millions": 3.1, "trial_length": 45.9},
         "cells": [{"eta": 2.0, "lambda": 0.25, "mean_payoff": 0.981}]},
        {"group": "modified", "successful": {"mean": 27.0, "sd": 0.8},
         "successful_interval": _iv(25.0, 29.0, True), "successful_per_seed": [27, 26, 28],
         "updates_millions": 1.21, "trial_length": 31.0, "diverged": 1,
         "thesis": {"successful": 28, "updates_millions": None, "trial_length": 30.5},
         "cells": [{"eta": 2.0, "lambda": 0.25, "mean_payoff": 0.99}]},
        {"group": "remedy", "successful": {"mean": 3.0, "sd": 0.0},
         "successful_per_seed": [3, 3, 3], "updates_millions": None, "trial_length": None,
         "diverged": 0, "thesis": None, "cells": []},
    ],
}  # fmt: skip

EVAL = {
    "experiment": "table4.6",
    "kind": "evaluation",
    "catcher": False,
    "n_rooms": 1000,
    "world": "training",
    "controller": "normal",
    "scale": {"robots_per_cell": 3},
    "rows": [
        {"max_steps": 100, "T": 0.0, "target_speed": None,
         "payoff": {"mean": 0.972, "sd": 0.015}, "goal": {"mean": 928.3, "sd": 42.2},
         "crash": {"mean": 7.0, "sd": 2.2}, "timeout": {"mean": 64.7, "sd": 43.2},
         "mean_steps": {"mean": 31.3, "sd": 2.9}, "goal_steps": {"mean": 26.5, "sd": 0.7},
         "thesis": {"payoff": 0.996, "goal": 991, "crash": 5, "timeout": 4},
         "intervals": {"goal": _iv(671.3, 1000.0, True), "crash": _iv(0.0, 20.1, True),
                       "timeout": _iv(0.0, 327.7, True)}},
    ],
}  # fmt: skip


def test_grid_counts_are_compared_with_their_interval():
    rows = {r["what"]: r for r in report_html.comparisons(GRID)}
    std = rows["standard: successful robots (of 36)"]
    assert std["ours"] == 19.1 and std["thesis"] == 23 and std["interval"] == [15.7, 22.5]
    assert std["delta"] == pytest.approx(-3.9) and std["inside"] is False
    assert rows["modified: successful robots (of 36)"]["inside"] is True
    assert rows["standard: updates (millions)"]["delta"] == pytest.approx(2.93 - 3.1)
    assert rows["standard: updates (millions)"]["inside"] is None  # no interval
    assert "modified: updates (millions)" not in rows  # the thesis gives none
    assert not any(w.startswith("remedy") for w in rows)  # no thesis row


def test_the_difference_is_coloured_by_the_interval():
    entry = report_html.Entry("table4.2", "chapter4", "on-line", summary=GRID, text="text",
                              options="--scale paper --runs 3", made_by="sarsalab run x",
                              report_command="sarsalab report x",
                              cost={"runs": 324, "wall_time": 7200.0, "first": None,
                                    "last": None},
                              tables=CHAPTERS["chapter4"].report.html_tables(GRID),
                              statement=CHAPTERS["chapter4"].report.statement(GRID))  # fmt: skip
    meta = report_html.page_meta("r.db", "sarsalab report all --html")
    text = report_html.build_page([entry], meta, ".", titles=TITLES)
    # the line the family's report module heads the numbers with (no guessing from keys)
    assert f'<p class="thesis"><strong>Thesis:</strong> {html.escape(GRID["thesis"])}</p>' in text
    assert '<td class="out">-3.9 (outside)</td>' in text
    assert '<td class="in">-1.0 (inside)</td>' in text
    assert "<td>[15.7, 22.5]</td>" in text and "<td>23</td>" in text
    assert "2.00 h (7,200 s)" in text  # the set's summed wall time
    # our table has every group, also the one the thesis did not run
    assert "<td>remedy</td>" in text and "<td>19.1 ± 1.4</td>" in text


def test_evaluation_counts_are_compared_with_their_interval():
    rows = {r["what"]: r for r in report_html.comparisons(EVAL)}
    goal = rows["100 steps, T 0: goal (of 1,000)"]
    assert goal["ours"] == 928.3 and goal["thesis"] == 991 and goal["inside"] is True
    assert rows["100 steps, T 0: payoff"]["delta"] == pytest.approx(0.972 - 0.996)
    text = report_html.build_page(
        [report_html.Entry("table4.6", "chapter4", "t", summary=EVAL, made_by="m",
                           report_command="r",
                           tables=CHAPTERS["chapter4"].report.html_tables(EVAL))],
        report_html.page_meta("r.db", "c"), ".", titles=TITLES,
    )  # fmt: skip
    assert "<td>928.3 ± 42.2</td>" in text and "<td>991</td>" in text
    assert "1,000 new training rooms, controller &#x27;normal&#x27;" in text  # our table


BOOK = {"figure": "Figure 12.10: early performance", "y_axis": [180.0, 300.0]}
SB_CURVES = {
    "experiment": "sb10.2", "kind": "learning-curve", "book": BOOK, "runs": 3,
    "curves": [{"label": "alpha = 0.5/8", "alpha": 0.0625, "ok": 3, "runs": 3,
                "episodes": {"10": {"mean": 321.5, "se": 4.25}, "1": {"mean": 777.0, "se": 9.0}},
                "mean_over_all_episodes": 222.0, "mean_over_all_episodes_se": 1.5}],
}  # fmt: skip
SB_SWEEP = {
    "experiment": "sb12.10", "kind": "alpha-sweep", "book": BOOK, "runs": 3,
    "measure": "steps per episode averaged over the first 50 episodes",
    "curves": [{"label": "lambda = .92", "points": [
        {"alpha_x_tilings": 0.4, "mean": 221.9, "se": 1.2, "diverged": 0, "plotted": True},
        {"alpha_x_tilings": 1.8, "mean": None, "se": None, "diverged": 3, "plotted": False}],
        "best": {"alpha_x_tilings": 0.4, "mean": 221.9, "se": 1.2}}],
    "best": {"label": "lambda = .92", "alpha_x_tilings": 0.4, "mean": 221.9, "se": 1.2},
}  # fmt: skip
SB_GRID = {
    "experiment": "sb10.1", "kind": "cost-to-go", "book": BOOK, "runs": 1,
    "snapshots": [{"episode": 104, "steps_in_episode": 111, "min": -0.1, "mean": 28.1,
                   "max": 90.1, "at_start": 90.1}], "first_episodes": [1024, 1188],
}  # fmt: skip
_GYM_ROW = {"env": "Acrobot-v1", "learner": "watkins-tiles", "alpha": 0.5, "lambda": 0.9,
            "solved": 10, "runs": 10, "median_steps_to_solved": 122929,
            "final_return_mean": -94.0, "final_return_se": 1.5, "diverged": 0,
            "wall_total": 87.0}  # fmt: skip
GYM = {"experiment": "gym-classic", "kind": "evaluation", "protocol": "gymnasium.make(env)",
       "runs": 10, "rows": [_GYM_ROW]}  # fmt: skip
GYM_SEARCH = {"experiment": "gym-classic-search", "kind": "search", "protocol": "p", "runs": 3,
              "cells": [{"settings": [{**_GYM_ROW, "picked": True}]}]}  # fmt: skip


_MODERN_ROW = {"env": "robot", "learner": "dqn", "setting": "tuned", "candidate": "b",
               "reached": 4, "runs": 5, "median_steps_to_success": 412_000,
               "median_wall_to_success": 95.5, "final_goal_mean": 899.5,
               "final_crash_mean": 80.5, "final_timeout_mean": 20.0, "final_payoff_mean": 0.9,
               "steps_per_second": 4321.0, "run_wall_total": 600.0}  # fmt: skip
#: a modern summary has a protocol as gym-classic's has, and a floor as chapter 2's has
MODERN = {"experiment": "modern", "kind": "evaluation", "protocol": "p", "floor": 13.32,
          "runs": 5, "budgets": {"robot": 1_500_000, "racetrack": 750_000}, "window": 5000,
          "rows": [_MODERN_ROW]}  # fmt: skip


@pytest.mark.parametrize(
    "group, summ, expect",
    [
        ("suttonbarto", SB_CURVES,
         ["Book:", "777.0 ± 9.0", "321.5 ± 4.2", "episode 10", "222.0 ± 1.5"]),
        ("suttonbarto", SB_SWEEP, ["221.9 ± 1.2", "3 diverged", "221.9 at 0.4"]),
        ("suttonbarto", SB_GRID, ["<td>104</td>", "<td>90.1</td>", "1024, 1188"]),
        ("gymclassic", GYM, ["Protocol:", "<td>122,929</td>", "-94.0 ± 1.5", "<td>10/10</td>"]),
        ("gymclassic", GYM_SEARCH, ['<td class="in">pick</td>', "<td>122,929</td>"]),
        ("sb3", MODERN, ["Steps and wall time to the thesis&#x27;s criterion, 5 seeds",
                         "<td>tuned (b)</td>", "<td>412,000</td>", "<td>95.5</td>",
                         "899.5 / 80.5 / 20.0 (0.900)", "budgets 1,500,000 robot"]),
    ],
    ids=["sb-curves", "sb-sweep", "sb-cost-to-go", "gym", "gym-search", "modern"],
)  # fmt: skip
def test_beyond_the_thesis_the_page_shows_our_tables(group, summ, expect):
    """Beyond the thesis there is no thesis number to compare: our tables alone, made by
    the report module of the summary's family."""
    assert report_html.comparisons(summ) == []
    rep = CHAPTERS[group].report
    tables = rep.html_tables(summ)
    assert tables and all(isinstance(t, Table) for t in tables)
    text = report_html.build_page(
        [report_html.Entry(summ["experiment"], group, "t", summary=summ, made_by="m",
                           report_command="r", tables=tables, statement=rep.statement(summ))],
        report_html.page_meta("r.db", "c"), ".", titles=TITLES,
    )  # fmt: skip
    for s in expect:
        assert s in text
    assert f'<h2 id="exp-{group}">{html.escape(CHAPTERS[group].title)}</h2>' in text


def test_the_page_shows_the_tables_it_is_given_not_ones_guessed_from_the_summary():
    """The page reads a summary's tables from its entry (its family made them): a modern
    summary, which has gym-classic's protocol and chapter 2's floor, shows the modern
    table and no other; given other tables, it shows those."""

    def build(tables):
        entry = report_html.Entry("modern", "sb3", "t", summary=MODERN, made_by="m",
                                  report_command="r", tables=tables)  # fmt: skip
        return report_html.build_page([entry], report_html.page_meta("r.db", "c"), ".",
                                      titles=TITLES)  # fmt: skip

    text = build(CHAPTERS["sb3"].report.html_tables(MODERN))
    assert "to the thesis&#x27;s criterion" in text
    assert "final greedy return" not in text and "Mean steps per trial" not in text
    text = build([Table("A stand-in table", ["a"], [["1"]])])
    assert "<h4>A stand-in table</h4>" in text and "to the thesis&#x27;s criterion" not in text
    assert "<h4>" not in build([]).replace("<h4>The thesis beside ours</h4>", "")


def test_a_part_without_a_title_is_refused():
    entry = report_html.Entry("x1", "newfamily", "t", missing="m", todo=[])
    with pytest.raises(ValueError, match="no title for the part.*'newfamily'"):
        report_html.build_page([entry], report_html.page_meta("r.db", "c"), ".", titles=TITLES)
    text = report_html.build_page([entry], report_html.page_meta("r.db", "c"), ".",
                                  titles={"newfamily": "A new family"})  # fmt: skip
    assert '<h2 id="exp-newfamily">A new family</h2>' in text


def test_every_family_is_registered_with_its_title_and_its_tables():
    """One registered Chapter per family: a title of its own (the page's heading), whether
    it is the thesis's, and the report hook that makes its summaries' tables."""
    titles = [c.title for c in CHAPTERS.values()]
    assert len(set(titles)) == len(titles) and all(t and t not in CHAPTERS for t in titles)
    assert [g for g, c in CHAPTERS.items() if c.thesis] == ["chapter2", "chapter4", "chapter5"]
    for c in CHAPTERS.values():
        assert "html_tables" in REPORT_INTERFACE and callable(c.report.html_tables)
    # a report module without the hook (or any other of the interface) is refused
    rep = types.ModuleType("sarsalab.report.stub")
    for name in REPORT_INTERFACE:
        if name != "html_tables":
            setattr(rep, name, getattr(CHAPTERS["gymclassic"].report, name))
    ch = CHAPTERS["gymclassic"]
    with pytest.raises(TypeError, match="sarsalab.report.stub lacks html_tables"):
        Chapter("stub", ch.experiments, rep, "trials", False, "stubs", title="Stubs",
                thesis=False)  # fmt: skip
    rep.html_tables = lambda summ: []
    assert Chapter("stub", ch.experiments, rep, "trials", False, "stubs", title="Stubs",
                   thesis=False).report is rep  # fmt: skip


# --------------------------------------------------------------------------------------------
# in a real browser (tests/browser.py; skipped, with the reason, without Chromium)


def test_the_page_loads_clean_and_its_index_resolves(browser_page, page):
    path, summ, *_ = page
    log = browser.open_page(browser_page, path)
    browser.assert_clean(log)
    links = browser_page.evaluate(
        """() => [...document.querySelectorAll('a[href^="#"]')]
                 .map(a => [a.getAttribute('href').slice(1),
                            document.getElementById(a.getAttribute('href').slice(1)) !== null])"""
    )
    assert len(links) >= len(summ["experiments"])
    assert [target for target, found in links if not found] == []
    images = browser_page.evaluate(
        "() => [...document.images].map(i => [i.complete, i.naturalWidth])"
    )
    assert len(images) == 3 and all(done and width > 100 for done, width in images)
    assert browser.not_blank(browser_page.screenshot(full_page=False))
    # following an index link scrolls to its section
    browser_page.click(f'nav a[href="#{report_html.anchor("table4.2")}"]')
    top = browser_page.evaluate(
        f"() => document.getElementById('{report_html.anchor('table4.2')}')"
        ".getBoundingClientRect().top"
    )
    assert abs(top) < 5
