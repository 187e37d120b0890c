"""Chapter 4's experiment and report layer: configurations, compact results, reports.

The sweep tests store synthetic training results (a stand-in run function that shapes a
RobotTrainResult-like object from the configuration and passes it through the real
``compact_result``), so the report's numbers can be checked against what is stored; the
real learner is exercised at a tiny scale where it is available.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from conftest import capture_figures
from sarsalab.envs.robot import CRASH, GOAL, TIMEOUT
from sarsalab.experiments import chapter4 as ex
from sarsalab.experiments.store import ResultStore, config_key
from sarsalab.experiments.sweep import run_sweep
from sarsalab.report import chapter4 as rep
from sarsalab.report.plots import robot_trajectories
from sarsalab.report.robot_runs import run_command
from sarsalab.validation import ConfigError


def _keys(eid: str, **kw) -> list[str]:
    kw = {"runs": 1, "trials": 3000, **kw}
    cfgs = ex.experiment_configs(ex.get_experiment(eid), **kw)
    return [config_key(c) for cs in cfgs.values() for c in cs]


# --------------------------------------------------------------------------- configurations


def test_every_thesis_id_is_there():
    tables = [f"table4.{i}" for i in range(1, 10)]
    figs = [f"fig4.{i}" for i in range(2, 16)]
    assert set(ex.EXPERIMENTS) == set(tables + figs)
    with pytest.raises(ConfigError, match="table4.1"):
        ex.get_experiment("table4.10")


def test_configs_hash_identically_and_differ_with_every_option():
    base = _keys("table4.2", runs=2)
    assert base == _keys("table4.2", runs=2)
    assert len(set(base)) == len(base) == 2 * 108
    for kw in ({"crash": "proximity"}, {"trials": 3001}, {"base_seed": 1}):
        other = _keys("table4.2", runs=2, **kw)
        assert not set(other) & set(base), kw
    # K seeds: the first seed's runs are those of a one-seed sweep
    assert set(_keys("table4.2", runs=1)) <= set(base)
    # every field of the run itself changes the key: replay, damaged, corrected, gamma
    assert not set(_keys("table4.1")) & set(_keys("table4.2"))
    assert not set(_keys("table4.4")) & set(_keys("table4.2"))
    assert not set(_keys("table4.5")) & set(_keys("table4.2") + _keys("table4.4"))
    g = _keys("fig4.15")
    assert g[0] in _keys("table4.2") and g[1] not in _keys("table4.2")
    with pytest.raises(ConfigError, match="crash"):
        _keys("table4.2", crash="sideways")


def test_shared_runs_are_the_same_configurations():
    assert set(_keys("fig4.2")) == set(_keys("table4.1"))
    assert set(_keys("fig4.3")) == set(_keys("fig4.4")) == set(_keys("table4.2"))
    assert set(_keys("fig4.5")) < set(_keys("table4.2"))
    assert len(_keys("fig4.5")) == 12
    for eid in ("table4.6", "table4.8", "table4.9", "fig4.9", "fig4.11", "fig4.14"):
        assert set(_keys(eid)) <= set(_keys("table4.2")), eid
    assert set(_keys("table4.7")) <= set(_keys("table4.4"))
    assert set(_keys("fig4.10")) <= set(_keys("table4.2") + _keys("table4.4"))


def test_scales_and_config_contents():
    assert ex.resolve_scale("paper") == (1, 30_000)
    assert ex.resolve_scale("quick") == (1, 3_000)
    assert ex.resolve_scale("quick", runs=3, trials=600) == (3, 600)
    with pytest.raises(ConfigError):
        ex.resolve_scale("huge")
    cfgs = ex.experiment_configs(ex.get_experiment("table4.5"), runs=2, trials=3000)
    normal = cfgs["normal eta=2 lambda=0.25"][0]
    damaged = cfgs["damaged eta=2 lambda=0.25"][1]
    assert normal["n_trials"] == 3000 and damaged["n_trials"] == 5000
    assert normal["params"]["t_trials"] == 2000 and normal["window"] == 500
    assert normal["params"]["corrected"] and damaged["world"]["damaged"]
    assert normal["world"]["crash"] == "rays"
    # seed i is the same in every cell: the same rooms for all robots of a comparison
    assert {c[1]["seed"] for c in cfgs.values()} == {ex.run_seed(0, 1)}
    paper = ex.experiment_configs(ex.get_experiment("table4.3"), runs=1, trials=30_000)
    c = next(iter(paper.values()))[0]
    assert (c["n_trials"], c["params"]["t_trials"], c["window"]) == (50_000, 20_000, 5000)
    assert c["params"]["method"] == "replay"
    # the cost puts the long, slow runs first
    assert ex.cost(c) > ex.cost(normal) > 0


# --------------------------------------------------------------------------- compact results


def _fake_result(n: int, seed: int = 0, quality: float = 0.9, n_weights: int = 510):
    """A RobotTrainResult-shaped object: goals with probability ``quality``."""
    rng = np.random.default_rng(seed)
    outcome = np.where(
        rng.random(n) < quality, GOAL, np.where(rng.random(n) < 0.5, CRASH, TIMEOUT)
    ).astype(np.uint8)
    payoff = np.where(outcome == GOAL, 1.0, rng.uniform(0.1, 0.8, n))
    steps = np.where(outcome == TIMEOUT, 200, rng.integers(5, 120, n)).astype(np.int32)
    return SimpleNamespace(
        payoff=payoff,
        steps=steps,
        outcome=outcome,
        updates=np.cumsum(steps).astype(np.int64),
        weights=rng.uniform(-1, 1, n_weights),
        status="ok",
        trials_done=n,
        seconds=1.0,
    )


def _stored_size(result: dict) -> int:
    arrays = sum(v.nbytes for v in result.values() if isinstance(v, np.ndarray))
    scalars = {k: v for k, v in result.items() if not isinstance(v, np.ndarray)}
    return arrays + len(json.dumps(scalars))


@pytest.mark.parametrize("n", [30_000, 50_000])
def test_compact_result_is_small_and_exact(n):
    res = _fake_result(n, quality=0.99)
    out = ex.compact_result(res, block=100, window=5000)
    assert _stored_size(out) < 100_000
    assert len(out["block_payoff"]) == n // 100
    assert out["block_goal"].dtype == np.uint8
    tail = slice(n - 5000, n)
    assert out["mean_payoff"] == pytest.approx(res.payoff[tail].mean())
    assert out["mean_steps"] == pytest.approx(res.steps[tail].mean())
    assert out["successful"] == (res.payoff[tail].mean() > 0.98)
    assert out["updates"] == res.updates[-1] and out["block_updates"][-1] == res.updates[-1]
    counts = out["block_goal"].astype(int) + out["block_crash"] + out["block_timeout"]
    assert (counts == 100).all()
    assert out["window_goal"] == (res.outcome[tail] == GOAL).sum()
    np.testing.assert_allclose(out["block_payoff"][0], res.payoff[:100].mean(), rtol=1e-6)


def test_compact_result_of_a_short_diverged_run():
    res = _fake_result(250)
    res.status = "diverged"
    res.trials_done = 130
    out = ex.compact_result(res, block=100, window=500)
    assert len(out["block_steps"]) == 2 and out["block_goal"][1] + out["block_crash"][1] <= 30
    assert out["window"] == 130 and not out["successful"] and out["status"] == "diverged"


# --------------------------------------------------------------------------- tiny sweeps


def fake_run(config: dict) -> dict:
    """A stand-in for run_config: cells with eta * (lambda + 0.5) above 1 succeed."""
    p = config["params"]
    good = p["eta"] * (p["lam"] + 0.5) > 1.0
    seed = (config["seed"] + int(100 * p["eta"]) + int(100 * p["lam"])) % 2**32
    res = _fake_result(config["n_trials"], seed, 0.995 if good else 0.8, n_weights=510)
    out = ex.compact_result(res, block=config["block"], window=config["window"])
    return {"status": out["status"], "result": out}


def _sweep(store, eid, runs, trials, run_fn=fake_run, **kw):
    cfgs = ex.experiment_configs(ex.get_experiment(eid), runs=runs, trials=trials, **kw)
    return run_sweep(
        [c for cs in cfgs.values() for c in cs], run_fn, store, workers=1, progress=False
    )


def test_grid_report_follows_the_stored_runs(tmp_path: Path):
    exp = ex.get_experiment("fig4.4")
    with ResultStore(tmp_path / "r.db") as store:
        _sweep(store, "fig4.4", 2, 300)
        data = rep.collect(exp, store, runs=2, trials=300)
        stored = {r.key: r for r in store.runs()}
    summ = rep.summary(exp, data)
    cfgs = ex.experiment_configs(exp, runs=2, trials=300)
    for g in summ["groups"]:
        for i in range(2):
            runs = [
                stored[config_key(cs[i])]
                for lab, cs in cfgs.items()
                if lab.startswith(g["group"] + " ")
            ]
            assert len(runs) == 36
            assert g["successful_per_seed"][i] == sum(r.result["mean_payoff"] > 0.98 for r in runs)
        counts = g["successful_per_seed"]
        assert g["successful"]["mean"] == pytest.approx(np.mean(counts))
        # the 95 % prediction interval for one robot per cell: mean -/+ t(1) s sqrt(3/2)
        iv = g["successful_interval"]
        half = 12.706 * np.std(counts, ddof=1) * np.sqrt(1.5)
        want = [max(0.0, np.mean(counts) - half), min(36.0, np.mean(counts) + half)]
        assert iv["pi95"] == pytest.approx(want)  # cut to the counts a grid can have
        above = g["above_095_after_updates_per_seed"]
        assert g["above_095_after_updates_interval"]["mean"] == pytest.approx(np.mean(above))
        assert g["above_095_after_updates_interval"]["n"] == 2
        th = {"standard": 23, "q-lambda": 26, "modified": 28}[g["group"]]
        assert iv["thesis_inside"] == (iv["pi95"][0] <= th <= iv["pi95"][1])
        ok = [r for r in stored.values() if r.config["params"]["rule"] == g["group"]
              and r.result["successful"]]  # fmt: skip
        assert g["updates_millions"] == pytest.approx(
            np.mean([r.result["updates"] for r in ok]) / 1e6
        )
        assert g["trial_length"] == pytest.approx(np.mean([r.result["mean_steps"] for r in ok]))
        assert (
            g["thesis"]["successful"]
            == {"standard": 23, "q-lambda": 26, "modified": 28}[g["group"]]
        )
    assert summ["scale"] == {
        "name": "custom", "robots_per_cell": 2, "trials_per_30000": 300, "base_seed": 0,
        "seeds": [ex.run_seed(0, 0), ex.run_seed(0, 1)], "crash": "rays", "window": 50,
        "t_trials": 200,
    }  # fmt: skip
    assert summ["after_updates"] == 10_000
    text = rep.format_table(summ)
    assert "(thesis 14)" in text and "crash test rays" in text and "± " in text and "95 % [" in text
    files = {p.name for p in rep.write_report(exp, data, tmp_path / "out")}
    assert files == {
        "fig4.4.json", "fig4.4.csv", "fig4.4_curves.png", "fig4.4_curves_by_updates.png",
        "fig4.4_curves.csv",
        *(f"fig4.4_after_updates_{g}.png" for g in ex.RULES),
    }  # fmt: skip
    rows = (tmp_path / "out" / "fig4.4.csv").read_text().splitlines()
    assert len(rows) == 1 + 3 * 36 * 2
    back = json.loads((tmp_path / "out" / "fig4.4.json").read_text())
    assert back["groups"][0]["successful_per_seed"] == summ["groups"][0]["successful_per_seed"]


def test_contours_and_curve_reports(tmp_path: Path):
    with ResultStore(tmp_path / "r.db") as store:
        _sweep(store, "table4.5", 1, 200, crash="proximity")
        _sweep(store, "fig4.15", 1, 200, crash="proximity")
        d8 = rep.collect(ex.get_experiment("fig4.8"), store, runs=1, trials=200, crash="proximity")
        d15 = rep.collect(
            ex.get_experiment("fig4.15"), store, runs=1, trials=200, crash="proximity"
        )
    files = {p.name for p in rep.write_report(ex.get_experiment("fig4.8"), d8, tmp_path)}
    assert {"fig4.8_normal.png", "fig4.8_damaged.png", "fig4.8_curves.png"} <= files
    s8 = rep.summary(ex.get_experiment("fig4.8"), d8)
    assert [g["group"] for g in s8["groups"]] == ["normal", "damaged"]
    assert s8["n_trials"]["damaged eta=2 lambda=0.25"] == 333
    assert "crash test proximity" in rep.format_table(s8)
    s15 = rep.summary(ex.get_experiment("fig4.15"), d15)
    assert [r["label"] for r in s15["runs"]] == ["gamma=0.99", "gamma=1"]
    files = {p.name for p in rep.write_report(ex.get_experiment("fig4.15"), d15, tmp_path)}
    assert {"fig4.15.png", "fig4.15.csv", "fig4.15.json"} <= files


def _frames(fig) -> tuple[list, list, object]:
    """The panels' and their legends' window extents after drawing, and the renderer."""
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    r = canvas.get_renderer()
    return ([ax.get_window_extent(r) for ax in fig.axes],
            [ax.get_legend().get_window_extent(r) for ax in fig.axes], r)  # fmt: skip


def _overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_curve_figures_put_their_legends_beside_the_panels(tmp_path: Path, monkeypatch):
    """Every curve figure of chapter 4 (a grid experiment's curves against trials and
    updates, fig. 4.5's panels, fig. 4.15's runs): each legend right of its panel, over no
    panel, so no curve is hidden; each panel titled by its run's group."""
    figs = capture_figures(monkeypatch, rep)
    with ResultStore(tmp_path / "r.db") as store:
        _sweep(store, "fig4.4", 1, 300)  # fig4.5's and fig4.15's gamma=0.99 runs among them
        _sweep(store, "fig4.15", 1, 300)
        for eid in ("fig4.4", "fig4.5", "fig4.15"):
            exp = ex.get_experiment(eid)
            rep.write_report(exp, rep.collect(exp, store, runs=1, trials=300), tmp_path / eid)
    curves = {n: f for n, f in figs.items() if n.startswith(("fig4.4_curves", "fig4.5", "fig4.15"))}
    assert set(curves) == {"fig4.4_curves.png", "fig4.4_curves_by_updates.png", "fig4.5.png",
                           "fig4.15.png"}  # fmt: skip
    for name, fig in curves.items():
        frames, legends, _ = _frames(fig)
        for leg, frame in zip(legends, frames, strict=True):
            assert leg.x0 >= frame.x1, name
            assert not any(_overlap(leg, f) for f in frames), name
            assert leg.x1 <= fig.bbox.x1, name
    titles = [ax.get_title() for ax in curves["fig4.4_curves.png"].axes]
    assert titles == list(ex.RULES)
    assert [t.get_text() for t in curves["fig4.15.png"].axes[1].get_legend().get_texts()] == [
        "payoff", "steps/200",
    ]  # fmt: skip
    # fig. 4.5: a column per group, payoff above steps
    f45 = curves["fig4.5.png"]
    assert [ax.get_title() for ax in f45.axes] == [
        "modified: payoff", "q-lambda: payoff", "modified: steps/200", "q-lambda: steps/200",
    ]  # fmt: skip
    assert len({round(f.x0) for f in _frames(f45)[0]}) == 2


def test_missing_runs_names_the_command_that_works(tmp_path: Path):
    path = tmp_path / "sub" / "r.db"
    exp = ex.get_experiment("table4.1")
    with ResultStore(path) as store:
        with pytest.raises(rep.MissingRuns) as err:
            rep.collect(exp, store, runs=1, trials=3000)
        msg = str(err.value)
        assert f"`sarsalab run table4.1 --scale quick --store {path}`" in msg
        assert "108 of the 108" in msg
        # a partial store: only the runs of fig4.5's cells (12 of table4.2's 108) are there
        _sweep(store, "fig4.5", 2, 300, base_seed=7, crash="proximity")
        with pytest.raises(rep.MissingRuns) as err:
            rep.collect(
                ex.get_experiment("table4.2"), store, runs=2, trials=300, base_seed=7,
                crash="proximity",
            )  # fmt: skip
        msg = str(err.value)
        assert "lacks 192 of the 216" in msg
        cmd = ("sarsalab run table4.2 --scale quick --runs 2 --trials 300 --crash proximity "
               "--seed 7 --store {}")  # fmt: skip
        assert f"`{cmd.format(path)}`" in msg
    assert run_command("fig4.2", runs=1, trials=30_000) == "sarsalab run fig4.2 --scale paper"
    assert run_command("fig4.2", runs=3, trials=3000) == (
        "sarsalab run fig4.2 --scale quick --runs 3"
    )


def test_robot_trajectories_figure():
    paths = [np.array([[1.0, 1.0, 0.0], [2.0, 1.5, 0.3]]), np.array([[5.0, 5.0], [6.0, 6.0]])]
    fig = robot_trajectories(
        40, paths, title="t", segments=np.array([[10, 10, 20, 10.0]]),
        circles=np.array([[30, 30, 2.0]]), goals=[(35, 35), (5, 30)],
        labels=["target", "catcher"], markers=["+", "x"],
    )  # fmt: skip
    assert len(fig.axes[0].lines) == 2
    with pytest.raises(ValueError, match="shape"):
        robot_trajectories(40, [np.zeros((3, 4))], title="t")
    with pytest.raises(ValueError, match="labels"):
        robot_trajectories(40, paths, title="t", labels=["one"])


def test_robot_trajectories_legend_says_what_the_marks_are():
    """The start circle (and heading arrow) and the end dot are in the legend, the end
    dot with how the trials ended; the legend stands below the room, the title and the
    legend inside the picture."""
    from sarsalab.report.robot_runs import picture_outcomes

    paths = [
        np.array([[5, 5, 0.0], [10, 12, 0.3], [20, 30, 0.3]]),
        np.array([[30, 5, 1.0], [35, 35, 1.0]]),
        np.array([[8, 30, 0.0], [9, 31, 0.0]]),
    ]
    title = "fig4.11: hand-built room (cluttered) (quick scale, 1 robot(s) per cell, crash test"
    fig = robot_trajectories(40, paths, title=title, goals=[(35, 35)],
                             outcomes=["goal", "timeout", "goal"])  # fmt: skip
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert texts == ["goal", "start (arrow: heading)", "end of the trial: 2 goal, 1 time-out"]
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    r = canvas.get_renderer()
    ax, leg = fig.axes[0].get_window_extent(r), fig.legends[0].get_window_extent(r)
    assert leg.y1 <= ax.y0 and leg.y0 >= 0
    assert fig.axes[0].title.get_window_extent(r).y1 <= fig.bbox.y1
    # no outcomes, no headings; the catcher's one trial counts a goal as a catch
    fig = robot_trajectories(40, [p[:, :2] for p in paths], title="t")
    assert [t.get_text() for t in fig.legends[0].get_texts()] == [
        "start", "end of the trial (goal, crash or time-out)",
    ]  # fmt: skip
    assert picture_outcomes({"labels": ["target", "catcher"], "outcomes": ["goal"]}) == ["caught"]
    assert picture_outcomes({"labels": None, "outcomes": ["goal", "crash"]}) == ["goal", "crash"]


# --------------------------------------------------------------------------- the real learner


connectionist = pytest.importorskip("sarsalab.learners.connectionist")


def test_real_run_config_at_a_tiny_scale():
    exp = ex.get_experiment("table4.6")
    (cfg,) = ex.experiment_configs(exp, runs=1, trials=30)["normal"]
    out = ex.run_config(cfg)
    res = out["result"]
    assert out["status"] in ("ok", "diverged") and res["trials_done"] == 30
    assert len(res["block_payoff"]) == 1 and res["window"] == 5
    assert res["weights"].shape == (510,) and np.isfinite(res["weights"]).all()
    assert math.isfinite(res["mean_payoff"]) and 0 <= res["mean_payoff"] <= 1
    assert ex.run_config(cfg)["result"]["mean_payoff"] == res["mean_payoff"]  # deterministic


def test_real_paper_scale_run_is_small():
    """The thesis's best robot, 30,000 trials (a few seconds): the stored result is ~10 kB."""
    (cfg,) = ex.experiment_configs(ex.get_experiment("table4.6"), runs=1, trials=30_000)["normal"]
    res = ex.run_config(cfg)["result"]
    assert 5_000 < _stored_size(res) < 20_000
    assert res["trials_done"] == 30_000 and len(res["block_payoff"]) == 300
    assert res["block_updates"][-1] == res["updates"] > 0


def test_real_evaluation_and_picture_reports(tmp_path: Path):
    with ResultStore(tmp_path / "r.db") as store:
        _sweep(store, "fig4.10", 1, 30, run_fn=ex.run_config)  # the normal and damaged robots
        stored = {r.config["world"]["damaged"]: r for r in store.runs()}
        d6 = rep.collect(ex.get_experiment("table4.8"), store, runs=1, trials=30)
        pics = {
            eid: rep.collect(ex.get_experiment(eid), store, runs=1, trials=30)
            for eid in ("fig4.9", "fig4.10", "fig4.11", "fig4.14")
        }
    s6 = rep.summary(ex.get_experiment("table4.8"), d6)
    assert [(r["max_steps"], r["T"]) for r in s6["rows"]] == [(200, 0.0), (200, 0.01)]
    for r in s6["rows"]:
        assert r["goal"]["mean"] + r["crash"]["mean"] + r["timeout"]["mean"] == 1000
        assert r["thesis"]["goal"] in (985, 969)
    # the report's evaluation is evaluate_robot on the stored weights, nothing else
    world, params = ex.make_controller(stored[False].config)
    direct = connectionist.evaluate_robot(
        rep._eval_world(stored[False].config, "circles", 200), stored[False].result["weights"],
        params, n_rooms=1000, max_steps=200, temperature=0.0, seed=stored[False].config["seed"],
    )  # fmt: skip
    assert s6["rows"][0]["goal"]["mean"] == direct["goal"]
    assert "crash test rays" in rep.format_table(s6)
    files = {p.name for p in rep.write_report(ex.get_experiment("table4.8"), d6, tmp_path)}
    assert files == {"table4.8.csv", "table4.8.json"}
    for eid, data in pics.items():
        summ = rep.summary(ex.get_experiment(eid), data)
        names = {p.name for p in rep.write_report(ex.get_experiment(eid), data, tmp_path / eid)}
        assert all(f"{eid}_{p['picture']}" in " ".join(names) for p in summ["pictures"])
        assert f"{eid}.json" in names
    # fig. 4.10's policy by goal angle: both controllers, the damaged one split by the sign
    # of its reading; its greedy runs are evaluate_robot's on the training rooms (same goals)
    pol = rep.summary(ex.get_experiment("fig4.10"), pics["fig4.10"])["policy_by_angle"]
    assert {(r["controller"], r["readings"]) for r in pol} == {
        ("normal", "all"), ("damaged", "all"), ("damaged", "reading_nonneg"),
        ("damaged", "reading_neg")}  # fmt: skip
    for damaged, run in stored.items():
        world, params = ex.make_controller(run.config)
        direct = connectionist.evaluate_robot(
            rep._eval_world(run.config, "training", world.max_steps), run.result["weights"],
            params, n_rooms=rep.POLICY_ROOMS, temperature=0.0, seed=run.config["seed"],
        )  # fmt: skip
        rows = [r for r in pol if r["damaged"] == damaged]
        assert {r["goal"] for r in rows} == {direct["goal"]}
    for r in pol:
        if r["samples"]:
            assert r["left"] + r["straight"] + r["right"] == pytest.approx(1.0)
            assert 0.0 <= r["stay"] <= 1.0
    whole = {(r["controller"], r["readings"], r["goal_side"]): r["samples"] for r in pol}
    split = whole[("damaged", "reading_neg", "any")] + whole[("damaged", "reading_nonneg", "any")]
    assert whole[("damaged", "all", "any")] == split
    assert whole[("normal", "all", "right")] < whole[("normal", "all", "any")]
    names = {p.name for p in (tmp_path / "fig4.10").iterdir()}
    assert {"fig4.10_policy.png", "fig4.10_policy.csv", "fig4.10_policy_bins.csv"} <= names
    assert "greedy action by true goal angle" in rep.format_table(
        rep.summary(ex.get_experiment("fig4.10"), pics["fig4.10"]))  # fmt: skip
    p11 = rep.summary(ex.get_experiment("fig4.11"), pics["fig4.11"])["pictures"]
    assert [p["room"] for p in p11] == list(ex.HAND_BUILT)
    assert all(p["paths"] >= 5 for p in p11)  # every start pose of the shipped rooms
    p14 = rep.summary(ex.get_experiment("fig4.14"), pics["fig4.14"])["pictures"]
    assert all(p["paths"] == 2 for p in p14)  # target and catcher
    # before training is the run's initial weights: the same room, a different path
    b, a = pics["fig4.9"].pictures
    assert b["rooms"][0]["goals"].tolist() == a["rooms"][0]["goals"].tolist()


def test_evaluation_report_gives_intervals_over_controllers(tmp_path: Path):
    """With K > 1 controllers an evaluation table gives each count's 95 % prediction
    interval for one controller (report.intervals) and says whether the thesis's count lies
    in it; with one controller it gives none (the JSON as before)."""
    from sarsalab.report.intervals import interval

    exp = ex.get_experiment("table4.6")
    with ResultStore(tmp_path / "r.db") as store:
        _sweep(store, "table4.6", 2, 30, run_fn=ex.run_config)
        summ = rep.summary(exp, rep.collect(exp, store, runs=2, trials=30))
        one = rep.summary(exp, rep.collect(exp, store, runs=1, trials=30))
    for r in summ["rows"]:
        for n in ("goal", "crash", "timeout"):
            per_seed = [s[n] for s in r["per_seed"]]
            assert r["intervals"][n] == interval(
                per_seed, r["thesis"][n], bounds=(0, summ["n_rooms"])
            )
    assert all("intervals" not in r for r in one["rows"])
    text = rep.format_table(summ)
    assert (
        "95 % prediction intervals for one controller" in text and "100 steps, T 0: goal [" in text
    )
