"""Chapter 5's experiment and report layer: configurations, results, reports.

The sweep tests store synthetic training results (a stand-in run function that shapes an
ACTrainResult-like object from the configuration and passes it through the real
``compact_result`` and ``policy_fields``), so the report's numbers can be checked against
what is stored; one real chapter-5 run checks the stored fields and their size.
"""

from __future__ import annotations

import json
import shlex
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from conftest import capture_figures
from sarsalab.envs.robot import CRASH, GOAL, action_bounds
from sarsalab.experiments import chapter4 as ex4
from sarsalab.experiments import chapter5 as ex
from sarsalab.experiments.store import ResultStore, config_key
from sarsalab.experiments.sweep import run_sweep
from sarsalab.report import chapter5 as rep
from sarsalab.validation import ConfigError

TINY = 200  # trials of a 30,000-trial run in the sweep tests


def _keys(eid: str, group: str | None = None, **kw) -> list[str]:
    kw = {"runs": 1, "trials": 3000, **kw}
    cfgs = ex.experiment_configs(ex.get_experiment(eid), **kw)
    return [config_key(c) for label, cs in cfgs.items() for c in cs
            if group is None or label.startswith(group + " eta")]  # fmt: skip


# --------------------------------------------------------------------------- configurations


def test_ids_and_groups():
    assert set(ex.EXPERIMENTS) == {
        "fig5.4", "table5.1", "fig5.5", "fig5.6", "fig5.7",
        "rem5.spread", "rem5.restart", "rem5.partition",
    }  # fmt: skip
    with pytest.raises(ConfigError, match="table5.1"):
        ex.get_experiment("table5.2")
    t = ex.get_experiment("table5.1")
    assert [r[1] for r in t.thesis_table] == [3, 10, 5, 16]
    assert all(len(ex.get_experiment(e).runs) == 36 * len(ex.get_experiment(e).groups)
               for e in ex.EXPERIMENTS)  # fmt: skip


def test_configs_hash_stably_and_differ_with_every_option():
    base = _keys("table5.1", runs=2)
    assert base == _keys("table5.1", runs=2)
    assert len(set(base)) == len(base) == 2 * 144
    for kw in ({"crash": "proximity"}, {"trials": 3001}, {"base_seed": 1}):
        assert not set(_keys("table5.1", runs=2, **kw)) & set(base), kw
    # shared runs: fig5.5/5.6 are table 5.1's vector AHC, fig5.7 its Q-AHC architectures
    assert set(_keys("fig5.5")) == set(_keys("fig5.6")) < set(_keys("table5.1"))
    assert set(_keys("fig5.7")) < set(_keys("table5.1"))
    # remedies: their plain Q-AHC baselines are fig5.4's / fig5.7's runs, the vector
    # reference is chapter 4's on-line Modified Q (table 4.2's stored runs)
    spread = set(_keys("rem5.spread"))
    assert set(_keys("fig5.4", "q-ahc")) < spread
    assert not set(_keys("fig5.4", "ahc")) & spread
    t42 = {config_key(c) for label, cs in ex4.experiment_configs(
        ex4.get_experiment("table4.2"), runs=1, trials=3000).items()
        if label.startswith("modified") for c in cs}  # fmt: skip
    assert t42 < spread
    assert len(spread - set(_keys("fig5.4")) - set(_keys("fig5.7")) - t42) == 3 * 36
    assert len(_keys("rem5.spread", "q-ahc spread")) == 36
    assert not (spread - t42) & (set(_keys("rem5.partition")) - set(_keys("fig5.4"))
                                 - set(_keys("fig5.7")) - t42)  # fmt: skip
    # every learner option changes the key
    spec = ex.get_experiment("fig5.4").run("q-ahc eta=2 lambda=0.25")
    k0 = config_key(ex.run_config_for(spec, trials=3000, seed=0))
    for opts in ((("spread", True),), (("partition", True),), (("elements", 4),)):
        other = ex.RunSpec5(spec.label, spec.group, spec.learner, spec.eta, spec.lam, opts)
        assert config_key(ex.run_config_for(other, trials=3000, seed=0)) != k0
    with pytest.raises(ConfigError, match="crash"):
        _keys("fig5.4", crash="sideways")


def test_configs_state_every_parameter():
    cfg = ex.experiment_configs(ex.get_experiment("fig5.7"), runs=1, trials=3000)
    c = cfg["grouped-q-ahc eta=2 lambda=0.25"][0]
    assert c["kind"] == "robot-ac" and c["learner"] == "grouped-q-ahc"
    assert c["world"]["task"] == "vector"
    assert (c["n_trials"], c["window"], c["params"]["t_trials"], c["selection_block"]) == (
        3000, 500, 2000, 100,
    )  # fmt: skip
    from dataclasses import fields

    from sarsalab.envs.robot import RobotWorld
    from sarsalab.learners.actor_critic import ACParams

    names = {f.name for f in fields(ACParams)}
    assert set(c["params"]) <= names
    p = ACParams(**c["params"]).to_dict()
    assert {k: p[k] for k in c["params"]} == c["params"]
    assert RobotWorld(**c["world"]).to_dict()["task"] == "vector"


def test_chapter4_hashes_unchanged():
    """Chapter 4's keys (pinned in tests/test_robot_tasks.py) are untouched by chapter 5."""
    spec = ex4.get_experiment("table4.2").runs[0]
    assert config_key(
        ex4.run_config_for(
            spec, trials=30000, seed=0, crash="forward", crash_radius=1.0, angle_coding="clamped"
        )
    ) == ("ce97b35095cb3088dafb8ae252b4fea9f8a6713e73cb221305b6f695b41c03c5")


def test_fixed_three_action_reference_runs_on_the_steering_task():
    """fig5.4's Modified Q: chapter 4's learner in a steering world has the 3 forward moves."""
    fig = ex.get_experiment("fig5.4")
    assert ex.unavailable(fig.run("modified-q3 eta=2 lambda=0.25")) is None
    assert ex.unavailable(fig.run("q-ahc eta=2 lambda=0.25")) is None
    cfgs = ex.experiment_configs(fig, runs=1, trials=3000)
    assert len(cfgs) == 108
    c = cfgs["modified-q3 eta=2 lambda=0.25"][0]
    assert c["kind"] == "robot-fixed" and c["actions"] == [0, 1, 2]
    tiny = {**c, "n_trials": 20, "window": 10}
    out = ex.run_config(tiny)["result"]
    assert out["weights"].shape == (3 * (26 * 3 + 3 + 3 + 1),)  # three 26-3-1 networks
    assert out["trials_done"] == 20
    with pytest.raises(ConfigError, match="actions 0-2"):
        ex.run_config({**tiny, "actions": [0, 1, 2, 3]})
    with pytest.raises(ConfigError, match="kind"):
        ex.run_config({"kind": "racetrack"})


def test_cost_orders_bigger_learners_first():
    cfg = ex.experiment_configs(ex.get_experiment("rem5.spread"), runs=1, trials=3000)
    c = {label.split(" eta")[0]: cs[0] for label, cs in cfg.items()}
    assert ex.cost(c["combined-q-ahc"]) > ex.cost(c["q-ahc"])
    assert ex.cost(c["modified-q"]) == ex4.cost(c["modified-q"])


# --------------------------------------------------------------------------- a real run


def test_real_run_fields_and_size():
    spec = ex.get_experiment("fig5.4").run("q-ahc eta=2 lambda=0.25")
    cfg = ex.run_config_for(spec, trials=60, seed=3)
    out = ex.run_config(cfg)
    r = out["result"]
    assert out["status"] in ("ok", "diverged") and r["trials_done"] == cfg["n_trials"] == 60
    nb = -(-60 // cfg["selection_block"])
    assert r["selection_blocks"].shape == (nb, 3)
    assert r["action_blocks"].shape == r["sigma_blocks"].shape == (nb, 3)
    assert np.allclose(r["selection_blocks"].sum(1), 1.0)
    assert np.isclose(sum(r["window_selection"]), 1.0)
    assert len(r["mean_actions"]) == 3 and r["element_component"] == [0, 0, 0]
    assert all(0.0 <= f <= 1.0 for f in r["mean_action_fractions"])
    assert _size(r) < 100_000


def _size(result: dict) -> int:
    arrays = sum(v.nbytes for v in result.values() if isinstance(v, np.ndarray))
    rest = {k: v for k, v in result.items() if not isinstance(v, np.ndarray)}
    return arrays + len(json.dumps(rest))


# --------------------------------------------------------------------------- stand-in sweep


def _payoff_of(config: dict) -> float:
    """A deterministic final payoff per configuration: grouped and fixed-action learners
    good at small lambda, the others worse."""
    p = config["params"]
    learner = config.get("learner", "modified-q")
    base = {"modified-q": 0.99, "grouped-q-ahc": 0.985, "q-ahc": 0.9}.get(learner, 0.8)
    bonus = 0.01 if p.get("spread") else 0.0
    return min(0.999, base + bonus - 0.02 * p["lam"] * (p["eta"] > 3.0))


def fake_run(config: dict) -> dict:
    """A stand-in run: a synthetic result shaped from the configuration, passed through
    the real compact_result and policy_fields."""
    n = config["n_trials"]
    target = _payoff_of(config)
    payoff = np.full(n, target)
    outcome = np.where(payoff > 0.5, GOAL, CRASH).astype(np.uint8)
    steps = np.full(n, 30 + config["params"]["eta"], dtype=np.int32)
    updates = np.cumsum(steps).astype(np.int64)
    res = SimpleNamespace(
        payoff=payoff,
        steps=steps,
        outcome=outcome,
        updates=updates,
        weights=np.zeros(10),
        status="ok",
        trials_done=n,
        seconds=0.0,
    )
    result = ex.compact_result(res, block=config["block"], window=config["window"])
    if config["kind"] == "robot-ac":
        vector = config["world"]["task"] == "vector"
        comp = [0, 0, 0, 1, 1, 1] if vector else [0, 0, 0]
        opts = [[0, 3], [1, 4], [2, 5]] if vector else [[0], [1], [2]]
        sel = np.zeros((n, 3), dtype=np.int32)
        single = config["params"]["lam"] >= 0.5  # one element at high lambda
        sel[:, 0] = 30
        if not single:
            sel[:, 1] = 10
            sel[:, 2] = 10
        turn = np.radians(15)
        d = action_bounds("vector")[1][1]
        means = np.array([-turn, turn, turn, d, 0.5 * d, 0.0][: len(comp)])
        if config["learner"] in ("ahc", "vector-ahc"):  # one element (pair), one option
            comp, opts, sel, means = comp[::3], [[0, 1] if vector else [0]], sel[:, :1], means[::3]
        res.selected = sel
        res.start_actions = np.tile(means, (n, 1))
        res.start_sigmas = np.full((n, len(comp)), 0.1)
        res.mean_actions = means
        res.architecture = {"element_component": comp, "option_elements": opts,
                            "networks": 15 if vector else 9}  # fmt: skip
        result.update(ex.policy_fields(res, config))
    return {"status": "ok", "result": result}


def _sweep(eid: str, path, **scale):
    exp = ex.get_experiment(eid)
    cfgs = ex.experiment_configs(exp, **scale)
    flat = [c for cs in cfgs.values() for c in cs]
    with ResultStore(path) as store:
        run_sweep(flat, fake_run, store, workers=1, progress=False)
    return exp, flat


def test_sweep_report_numbers_follow_from_the_store(tmp_path):
    scale = {"runs": 1, "trials": TINY}
    exp, flat = _sweep("rem5.spread", tmp_path / "s.db", **scale)
    with ResultStore(tmp_path / "s.db") as store:
        data = rep.collect(exp, store, **scale)
        summ = rep.summary(exp, data)
        files = rep.write_report(exp, data, tmp_path / "out")
    groups = {g["group"]: g for g in summ["groups"]}
    assert set(groups) == set(exp.groups)
    assert summ["unavailable"] == []
    # successful = payoff > 0.98, counted from the synthetic payoffs of the stored configs
    cfgs = ex.experiment_configs(exp, **scale)
    for g in groups:
        want = sum(_payoff_of(cs[0]) > 0.98 for label, cs in cfgs.items()
                   if label.startswith(g + " eta"))  # fmt: skip
        assert groups[g]["successful"]["mean"] == want, g
    assert groups["modified-q"]["successful"]["mean"] == 32  # eta 4, lambda >= 0.5 fail
    assert groups["q-ahc spread"]["successful"]["mean"] == 0
    up = np.mean([r["result"]["updates"] for r in _stored(tmp_path / "s.db", flat)
                  if r["config"].get("learner", "modified-q") == "modified-q"
                  and _payoff_of(r["config"]) > 0.98])  # fmt: skip
    assert groups["modified-q"]["updates_millions"] == pytest.approx(up / 1e6, rel=1e-9)
    steps = [int(30 + e) for e in ex.ETAS for lam in ex.LAMBDAS
             if not (e == 4.0 and lam >= 0.5)]  # fmt: skip
    assert groups["modified-q"]["trial_length"] == pytest.approx(np.mean(steps))
    comps = {(c["group"], c["reference"]): c for c in summ["comparisons"]}
    assert comps[("grouped-q-ahc spread", "grouped-q-ahc")]["verdict"] == "beats"
    c = comps[("grouped-q-ahc spread", "modified-q")]  # 33 against 32 successful
    assert (c["successful"], c["reference_successful"], c["verdict"]) == (33, 32, "beats")
    assert comps[("combined-q-ahc spread", "modified-q")]["verdict"] == "worse"
    assert c["cells_compared"] == 36 and c["cells_at_least_as_good"] == 36
    c3 = comps[("q-ahc spread", "modified-q3")]  # the steering reference now runs too
    diff = c3["successful"] - c3["reference_successful"]
    assert c3["verdict"] == ("beats" if diff > 0 else "matches" if diff == 0 else "worse")
    # policy: lambda >= 0.5 selects one element; otherwise elements at opposite ends
    pol = {p["group"]: p for p in summ["policy"]}
    high = sum(lam >= 0.5 for lam in ex.LAMBDAS) * len(ex.ETAS)
    assert pol["q-ahc"]["single_element"] == high
    assert pol["q-ahc"]["q_like"] == 36 - high
    assert pol["grouped-q-ahc"]["marked"]["mean_action_fractions"] == pytest.approx(
        [0, 1, 1, 1, 0.5, 0], abs=1e-6
    )
    names = {f.name for f in files}
    assert {"rem5.spread.json", "rem5.spread.csv", "rem5.spread_policy.csv",
            "rem5.spread_curves.png", "rem5.spread_q-ahc_spread.png",
            "rem5.spread_grouped-q-ahc_policy.png"} <= names  # fmt: skip
    assert all(f.exists() and f.stat().st_size > 0 for f in files)
    stored = json.loads((tmp_path / "out" / "rem5.spread.json").read_text())
    assert stored["groups"][0]["successful"] == summ["groups"][0]["successful"]
    text = rep.format_table(summ)
    assert "not run" not in text and "beats" in text and "policy analysis" in text


def _drawn(fig):
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def _overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def _png_size(path) -> tuple[int, int]:
    head = Path(path).read_bytes()[16:24]
    return int.from_bytes(head[:4], "big"), int.from_bytes(head[4:], "big")


@pytest.fixture(scope="module")
def partition_report(tmp_path_factory):
    """rem5.partition's report from the stand-in sweep: (experiment, summary, the figures
    it saved by file name, the files it wrote)."""
    tmp = tmp_path_factory.mktemp("partition")
    scale = {"runs": 1, "trials": TINY}
    with pytest.MonkeyPatch.context() as mp:
        figs = capture_figures(mp, rep)
        exp, _ = _sweep("rem5.partition", tmp / "p.db", **scale)
        with ResultStore(tmp / "p.db") as store:
            data = rep.collect(exp, store, **scale)
        files = rep.write_report(exp, data, tmp / "out")
    return exp, rep.summary(exp, data), figs, files


def test_remedy_curves_in_a_grid(partition_report):
    """A remedy's curves: 3 x 3 panels, a row per remedied learner (with the remedy,
    without, the fixed-action reference, drawn again in each row that compares with it),
    legends beside the panels; a picture wider than tall."""
    _, _, figs, files = partition_report
    curves = figs["rem5.partition_curves.png"]
    r = _drawn(curves)
    assert [ax.get_title() for ax in curves.axes] == [
        "q-ahc partition", "q-ahc", "modified-q3",
        "grouped-q-ahc partition", "grouped-q-ahc", "modified-q",
        "combined-q-ahc partition", "combined-q-ahc", "modified-q",
    ]  # fmt: skip
    frames = [ax.get_window_extent(r) for ax in curves.axes]
    assert len({round(f.x0) for f in frames}) == 3 and len({round(f.y0) for f in frames}) == 3
    for ax in curves.axes:
        leg = ax.get_legend().get_window_extent(r)
        assert not any(_overlap(leg, f) for f in frames) and leg.x1 <= curves.bbox.x1
    png = next(f for f in files if f.name == "rem5.partition_curves.png")
    width, height = _png_size(png)
    assert width > height and height < 1600  # was one column of 8: 900 x 3,768


def test_policy_pictures_explain_their_points(partition_report):
    """Each policy picture's legends stand below their axes, and the right one says what
    each colour of point means."""
    _, _, figs, _ = partition_report
    policy = {n: f for n, f in figs.items() if n.endswith("_policy.png")}
    assert len(policy) == 6
    for name, fig in policy.items():
        r = _drawn(fig)
        frames = [ax.get_window_extent(r) for ax in fig.axes]
        for ax, frame in zip(fig.axes, frames, strict=True):
            leg = ax.get_legend().get_window_extent(r)
            assert leg.y1 <= frame.y0 and not any(_overlap(leg, f) for f in frames), name
        texts = [t.get_text() for t in fig.axes[1].get_legend().get_texts()]
        assert [t.split(":")[0] for t in texts] == ["single element", "Q-like", "neither"]
        assert "90%" in texts[0] and "10%" in texts[1]


def test_one_option_policy_picture_says_nothing_is_selected(tmp_path, monkeypatch):
    figs = capture_figures(monkeypatch, rep)
    scale = {"runs": 1, "trials": TINY}
    exp, _ = _sweep("fig5.4", tmp_path / "s.db", **scale)
    with ResultStore(tmp_path / "s.db") as store:
        rep.write_report(exp, rep.collect(exp, store, **scale), tmp_path / "out")
    ahc = figs["fig5.4_ahc_policy.png"].axes[1].get_legend().get_texts()
    assert [t.get_text().split(":")[0] for t in ahc] == ["a robot"]
    assert "nothing is selected" in " ".join(ahc[0].get_text().split())
    qahc = figs["fig5.4_q-ahc_policy.png"].axes[1].get_legend().get_texts()
    assert len(qahc) == 3
    # three panels of curves: one column
    assert len({ax.get_position().x0 for ax in figs["fig5.4_curves.png"].axes}) == 1


def test_grouped_partition_is_stated_as_our_choice(partition_report):
    """The grouped partition's pairing, in one sentence: in the text and the JSON once,
    and as the caption of grouped partition's policy picture only."""
    exp, summ, figs, _ = partition_report
    note = rep.GROUPED_PARTITION_NOTE
    assert "our choice" in note and "(-theta, d) and (+theta, 0)" in note
    assert summ["notes"] == [note]
    assert rep.format_table(summ).count(note) == 1
    for name, fig in figs.items():
        if name.endswith("_policy.png"):
            caption = " ".join(" ".join(t.get_text().split()) for t in fig.texts
                               if t.get_gid() == "caption")  # fmt: skip
            grouped = name == "rem5.partition_grouped-q-ahc_partition_policy.png"
            assert caption == (note if grouped else ""), name
    assert [g for g in exp.groups if rep.partition_note(exp, g)] == ["grouped-q-ahc partition"]
    spread = ex.get_experiment("rem5.spread")
    assert all(rep.partition_note(spread, g) is None for g in spread.groups)


def test_table_report_beside_the_thesis(tmp_path):
    scale = {"runs": 2, "trials": TINY}
    exp, _ = _sweep("table5.1", tmp_path / "t.db", **scale)
    with ResultStore(tmp_path / "t.db") as store:
        data = rep.collect(exp, store, **scale)
    summ = rep.summary(exp, data)
    g = {x["group"]: x for x in summ["groups"]}
    assert g["grouped-q-ahc"]["thesis"] == {
        "successful": 16, "updates_millions": 1.1, "trial_length": 31.5,
    }  # fmt: skip
    assert g["vector-ahc"]["successful_per_seed"] == [0, 0]
    assert summ["scale"]["robots_per_cell"] == 2 and summ["levels"] is None
    pol = {p["group"]: p for p in summ["policy"]}
    assert pol["vector-ahc"]["single_element"] is None  # one option: nothing selected
    assert pol["grouped-q-ahc"]["robots"] == 72
    text = rep.format_table(summ)
    assert "grouped-q-ahc" in text and "16" in text
    files = rep.write_report(exp, data, tmp_path / "out")
    assert not any(f.suffix == ".png" and "curves" in f.name for f in files)


def _stored(path, flat):
    with ResultStore(path) as store:
        return [{"config": c, "result": dict(store.get(config_key(c)).result)} for c in flat]


def test_missing_runs_names_the_command_that_stores_them(tmp_path):
    scale = {"runs": 1, "trials": TINY}
    exp, flat = _sweep("fig5.5", tmp_path / "m.db", **scale)
    exp6 = ex.get_experiment("fig5.6")
    with ResultStore(tmp_path / "m.db") as store:
        rep.collect(exp6, store, **scale)  # the same runs: nothing missing
        with pytest.raises(rep.MissingRuns) as err:
            rep.collect(ex.get_experiment("fig5.7"), store, base_seed=5, **scale)
    msg = str(err.value)
    cmd = msg.split("`")[1]
    argv = shlex.split(cmd)
    assert argv[:3] == ["sarsalab", "run", "fig5.7"]
    # the command's options give exactly the configurations the report asked for
    opts = dict(zip(argv[3::2], argv[4::2], strict=True))
    runs, trials = ex.resolve_scale(
        opts.get("--scale", "paper"),
        int(opts["--runs"]) if "--runs" in opts else None,
        int(opts["--trials"]) if "--trials" in opts else None,
    )
    assert (runs, trials, int(opts.get("--seed", 0))) == (1, TINY, 5)
    assert opts["--store"] == str(tmp_path / "m.db")
