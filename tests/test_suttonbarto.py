"""Sutton & Barto's mountain car (figs 10.1, 10.2, 12.10, 12.11; issue 13 section 3):
the runs' configurations, one run as a pure function of its configuration, divergence as
a result, and ``sarsalab run`` / ``report`` at a tiny scale, numbers checked against the
stored runs."""

from __future__ import annotations

import dataclasses
import json
import pickle
import re

import numpy as np
import pytest

from sarsalab.chapters import CHAPTERS, resolve
from sarsalab.cli import main
from sarsalab.experiments import suttonbarto as sb
from sarsalab.experiments.store import MissingRuns, ResultStore, config_key
from sarsalab.experiments.sweep import run_sweep
from sarsalab.report import suttonbarto as rep

#: every key a run's configuration holds (fig 10.1's add its snapshots and grid)
KEYS = {
    "kind", "version", "env", "time_limit", "gamma", "features", "rule", "trace",
    "clear_others", "lam", "alpha", "eta", "epsilon", "initial_value", "trace_floor",
    "episodes", "step_cap", "seed",
}  # fmt: skip


def _configs(eid: str, **scale) -> dict[str, list[dict]]:
    return sb.experiment_configs(sb.get_experiment(eid), **scale)


def test_the_chapter_is_in_the_table_with_its_modules_and_scales():
    """What tests/test_cli.py's chapter-table test checks of every chapter, for this one."""
    c = CHAPTERS["suttonbarto"]
    assert c.experiments is sb and c.report is rep
    assert c.ids == ("sb10.1", "sb10.2", "sb12.10", "sb12.11")
    assert resolve("suttonbarto") == (c, c.ids)
    assert all(resolve(i) == (c, (i,)) for i in c.ids)
    for name in ("get_experiment", "resolve_scale", "experiment_configs", "run_config", "cost"):
        assert callable(getattr(sb, name))
    for name in ("collect", "summary", "write_report", "format_table", "html_tables"):
        assert callable(getattr(rep, name))
    assert sb.run_config.__module__ == sb.__name__
    assert pickle.loads(pickle.dumps(sb.run_config)) is sb.run_config
    assert c.options == ("runs", "trials") and c.length == "trials"
    assert c.scale() == {"runs": 100, "trials": 9000}
    assert c.scale("quick", runs=2) == {"runs": 2, "trials": 20}
    assert "at most 20 episodes" in c.scale_text(c.scale("quick"))


def test_configs_are_complete_plain_json_and_distinct_per_run():
    paper = {"runs": 100, "trials": 9000}
    for eid, exp in sb.EXPERIMENTS.items():
        cfgs = _configs(eid, **paper)
        flat = [c for cs in cfgs.values() for c in cs]
        assert len({config_key(c) for c in flat}) == len(flat)  # distinct per run
        assert all(json.loads(json.dumps(c)) == c for c in flat)  # plain JSON
        for label, cs in cfgs.items():
            assert len(cs) == (1 if exp.kind == "cost-to-go" else 100)
            for c in cs:
                assert KEYS <= set(c) and c["episodes"] == exp.episodes
                assert c["eta"] == c["alpha"] / 8 and c["gamma"] == 1.0 and c["epsilon"] == 0.0
                assert c["features"] == {"kind": "tiles", "n_tilings": 8, "tiles": [8, 8],
                                         "low": [-1.2, -0.07], "high": [0.5, 0.07],
                                         "hashed_size": 4096}  # fmt: skip
                assert label == sb.point_label(
                    next(cv for cv in exp.curves if label.startswith(cv.label + " @ ")), c["alpha"]
                )
        # run i has the same seed at every point (common random numbers), seeds differ by run
        seeds = {tuple(c["seed"] for c in cs) for cs in cfgs.values()}
        assert len(seeds) == 1 and len(set(next(iter(seeds)))) == len(next(iter(seeds)))
    fig = {k: cs[0] for k, cs in _configs("sb12.11", runs=1, trials=9000).items()}
    traces = {(c["trace"], c["clear_others"], c["lam"]) for c in fig.values()}
    assert traces == {("true-online", False, 0.9), ("replacing", False, 0.9),
                      ("replacing", True, 0.9), ("accumulating", False, 0.9)}  # fmt: skip
    assert sorted({c["alpha"] for c in fig.values()})[-1] == 2.0
    lams = {c["lam"] for cs in _configs("sb12.10", runs=1, trials=50).values() for c in cs}
    assert lams == {0.0, 0.68, 0.84, 0.92, 0.96, 0.98, 0.99}
    (one,) = [c for cs in _configs("sb10.1", runs=100, trials=9000).values() for c in cs]
    assert one["snapshots"] == [1, 12, 104, 1000, 9000] and one["alpha"] == 0.5
    # --trials caps every run; fig 10.1 then shows the book's snapshots that fit, and the end
    (short,) = [c for cs in _configs("sb10.1", runs=1, trials=20).values() for c in cs]
    assert short["snapshots"] == [1, 12, 20] and short["episodes"] == 20
    assert {c["episodes"] for cs in _configs("sb12.11", runs=1, trials=500).values()
            for c in cs} == {20}  # fmt: skip


def _config(**over) -> dict:
    curve = sb.CurveSpec("x", over.pop("trace", "replacing"), over.pop("lam", 0.92), (1.0,))
    return sb.run_configuration(curve, over.pop("alpha", 1.0), episodes=over.pop("episodes", 4),
                                seed=over.pop("seed", 12345), **over)  # fmt: skip


def test_a_run_is_a_pure_function_of_its_config():
    cfg = _config()
    a, b = sb.run_config(cfg), sb.run_config(json.loads(json.dumps(cfg)))
    assert a["status"] == b["status"] == "ok"
    assert np.array_equal(a["result"]["lengths"], b["result"]["lengths"])
    assert a["result"]["lengths"].shape == (4,) and a["result"]["diverged_episode"] == 0
    other = sb.run_config(_config(seed=54321))["result"]["lengths"]
    assert not np.array_equal(other, a["result"]["lengths"])
    # every trace kind, and fig 10.1's snapshots of the cost-to-go
    for trace in sb.TRACES:
        r = sb.run_config(_config(trace=trace, lam=0.9, alpha=0.4, episodes=2))
        assert r["status"] == "ok" and r["result"]["lengths"].min() > 0
    snap = _config(lam=0.0, alpha=0.5, episodes=3, snapshots=(1, 3))
    r1, r2 = sb.run_config(snap)["result"], sb.run_config(snap)["result"]
    assert r1["cost_to_go"].shape == (2, *sb.GRID)
    assert np.array_equal(r1["cost_to_go"], r2["cost_to_go"])
    assert r1["snapshot_episodes"].tolist() == [1, 3]
    # zero weights are optimistic: the cost-to-go starts at 0 and grows where the car has been
    assert r1["cost_to_go"][1].max() > r1["cost_to_go"][0].max() > 0


def test_a_diverging_run_is_recorded_as_diverged_not_crashed(tmp_path):
    nan = _config(trace="accumulating", lam=0.9, alpha=40.0, episodes=5)
    capped = _config(trace="replacing", lam=0.9, alpha=1.0, episodes=5, step_cap=50)
    out = sb.run_config(nan)
    assert out["status"] == "diverged" and "TD error" in out["result"]["reason"]
    assert out["result"]["diverged_episode"] >= 1
    out = sb.run_config(capped)
    assert out["status"] == "diverged" and "step cap" in out["result"]["reason"]
    assert out["result"]["lengths"].tolist() == [50] and out["result"]["diverged_episode"] == 1
    with ResultStore(tmp_path / "r.db") as store:
        s = run_sweep([nan, capped], sb.run_config, store, workers=1, progress=False)
        assert s.ran == 2 and s.diverged == 2
        assert {store.get(config_key(c)).status for c in (nan, capped)} == {"diverged"}


def test_the_report_omits_diverged_points_and_stops_the_curve_there(tmp_path, monkeypatch):
    from conftest import capture_figures

    exp = dataclasses.replace(
        sb.get_experiment("sb12.11"),
        id="sb-test",
        curves=(
            sb.CurveSpec("accumulating", "accumulating", 0.9, (0.3, 0.4, 40.0, 0.45)),
            sb.CurveSpec("wild", "accumulating", 0.95, (40.0,)),
        ),
        step_cap=20_000,
    )
    scale = {"runs": 2, "trials": 3}
    configs = [c for cs in sb.experiment_configs(exp, **scale).values() for c in cs]
    with ResultStore(tmp_path / "r.db") as store:
        with pytest.raises(MissingRuns, match=r"lacks 10 run\(s\) of sb-test.*sarsalab run"):
            rep.collect(exp, store, **scale)
        run_sweep(configs, sb.run_config, store, workers=1, progress=False)
        data = rep.collect(exp, store, **scale)
    summ = rep.summary(exp, data)
    acc, wild = summ["curves"]
    plotted = [(p["alpha_x_tilings"], p["plotted"], p["diverged"]) for p in acc["points"]]
    assert plotted == [(0.3, True, 0), (0.4, True, 0), (40.0, False, 2), (0.45, False, 0)]
    assert acc["diverged_from_alpha_x_tilings"] == 40.0 and acc["best"]["alpha_x_tilings"] in (
        0.3, 0.4,
    )  # fmt: skip
    assert wild["best"] is None and wild["points"][0]["mean"] is None
    assert summ["diverged"] == 4
    figs = capture_figures(monkeypatch, rep)
    files = rep.write_report(exp, data, tmp_path / "out")
    assert {f.name for f in files} == {"sb-test.png", "sb-test.csv", "sb-test_runs.csv",
                                       "sb-test.json"}  # fmt: skip
    (ax,) = figs["sb-test.png"].axes
    drawn = {ln.get_label(): ln.get_xdata().tolist() for ln in ax.lines}
    assert drawn == {"accumulating": [0.3, 0.4]}  # the wild curve has no point to draw
    text = rep.format_table(summ)
    assert "div 2" in text and re.search(r"\(-\d+\.\d\)", text)  # 0.45: no longer drawn


def test_run_and_report_through_the_command_line(tmp_path, capsys):
    db, out = str(tmp_path / "sb.db"), str(tmp_path / "rep")
    args = ["sb12.10", "--scale", "quick", "--runs", "1", "--trials", "3", "--store", db]
    assert main(["run", *args, "--workers", "1", "--no-progress", "--json"]) == 0
    ran = json.loads(capsys.readouterr().out)
    assert ran["ran"] == ran["distinct_runs"] == 63
    assert main(["run", *args, "--workers", "1", "--no-progress", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["already_done"] == 63  # resumed: nothing to do
    # report with no scale options: the store's one complete set
    assert main(["report", "sb12.10", "--store", db, "--out", out, "--json"]) == 0
    summ = json.loads(capsys.readouterr().out)
    assert summ["selected"]["options"] == "--scale quick --runs 1 --trials 3"
    files = {p.rsplit("/", 1)[1] for p in summ["files"]}
    assert files == {"sb12.10.png", "sb12.10.csv", "sb12.10_runs.csv", "sb12.10.json"}
    for p in summ["files"]:
        head = open(p, "rb").read(4)
        assert head in (b"\x89PNG", b"curv", b"{\n  ")
    on_disk = json.loads(open(f"{out}/sb12.10/sb12.10.json").read())
    assert on_disk["curves"] == summ["curves"]
    # the report's numbers are the stored runs' numbers
    exp = sb.get_experiment("sb12.10")
    cfgs = sb.experiment_configs(exp, runs=1, trials=3)
    with ResultStore(db) as store:
        for c in summ["curves"]:
            for p in c["points"]:
                label = f"{c['label']} @ {p['alpha_x_tilings']:g}"
                runs = [store.get(config_key(k)) for k in cfgs[label]]
                ok = [r.result["lengths"].mean() for r in runs if r.status == "ok"]
                assert p["ok"] == len(ok) and p["diverged"] == len(runs) - len(ok)
                assert p["mean"] == pytest.approx(float(np.mean(ok)), rel=1e-12)
    # the text report, and a report at another scale is refused with the run to do
    assert main(["report", *args[:-2], "--store", db, "--out", out]) == 0
    assert "alpha x tilings" in capsys.readouterr().out
    assert main(["report", "sb12.10", "--runs", "2", "--trials", "3", "--store", db]) == 2
    err = capsys.readouterr().err
    want = f"sarsalab run sb12.10 --scale quick --runs 2 --trials 3 --store {db}"
    assert "lacks 63 run(s)" in err and want in err
    # the other chapters' length options are refused, naming this one's
    assert main(["run", "sb12.10", "--epochs", "3", "--store", db]) == 2
    assert "mountain-car experiments take --trials" in capsys.readouterr().err


def test_every_kind_of_report_writes_its_files(tmp_path):
    """Figs 10.1 and 10.2 at a tiny scale: cost-to-go pictures and grid CSV, learning
    curves with per-episode standard errors equal to the stored runs'."""
    scale = {"runs": 2, "trials": 3}
    with ResultStore(tmp_path / "r.db") as store:
        for eid in ("sb10.1", "sb10.2"):
            exp = sb.get_experiment(eid)
            cfgs = [c for cs in sb.experiment_configs(exp, **scale).values() for c in cs]
            run_sweep(cfgs, sb.run_config, store, workers=1, progress=False)
        d1 = rep.collect(sb.get_experiment("sb10.1"), store, **scale)
        d2 = rep.collect(sb.get_experiment("sb10.2"), store, **scale)
        lengths = {
            k: np.array([store.get(config_key(c)).result["lengths"] for c in cs])
            for k, cs in sb.experiment_configs(sb.get_experiment("sb10.2"), **scale).items()
        }
    files = rep.write_report(d1.exp, d1, tmp_path / "a")
    assert {f.name for f in files} == {"sb10.1.png", "sb10.1_map.png", "sb10.1.csv",
                                       "sb10.1_lengths.csv", "sb10.1.json"}  # fmt: skip
    s1 = rep.summary(d1.exp, d1)
    assert [s["episode"] for s in s1["snapshots"]] == [1, 3] and s1["runs"] == 1
    grid = (tmp_path / "a" / "sb10.1.csv").read_text().splitlines()
    assert grid[0] == "episode,position,velocity,cost_to_go" and len(grid) == 1 + 2 * 51 * 51
    assert "after episode" in rep.format_table(s1)
    files = rep.write_report(d2.exp, d2, tmp_path / "b")
    assert {f.name for f in files} == {"sb10.2.png", "sb10.2.csv", "sb10.2.json"}
    s2 = rep.summary(d2.exp, d2)
    for c in s2["curves"]:
        arr = lengths[f"{c['label']} @ {c['alpha_x_tilings']:g}"]
        assert c["episodes"]["1"]["mean"] == pytest.approx(arr[:, 0].mean(), rel=1e-12)
        se = arr[:, 2].std(ddof=1) / np.sqrt(2)
        assert c["episodes"]["3"]["se"] == pytest.approx(se, rel=1e-12)
    assert "ep 1" in rep.format_table(s2)
