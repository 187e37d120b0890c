"""The readings of the robot world scored against the thesis: issue 12's crash test and
goal-angle coding (``crash``, ``angle``), and issue 24's screen and final score (``screen``,
``final``), each with the rule fixed in ``docs/readings.md`` before its runs were looked at.

Issue 12's rule (``crash``, ``angle``):

For every reading the runs are the ordinary stored sweeps (``sarsalab run table4.2 --runs
3 --crash swept --crash-radius 0.5``, ...); this module reads each reading's reports
(:mod:`sarsalab.report.chapter4`) and scores them:

* a grid table (4.2, 4.4): per rule, ``z = (mean successful robots over the K seeds -
  thesis) / sigma`` with ``sigma = sqrt(36 p (1 - p)) sqrt(1 + 1/K)``, ``p = thesis / 36``;
* an evaluation table (4.6-4.9): per row and per crash and time-out count,
  ``z = (mean count - thesis) / sigma`` with ``sigma^2`` = the counts' variance over the
  seeds + ``max(thesis, 1)``;
* a table's score is the root mean square of its z, a reading's the mean of its tables'
  scores; a table scoring above :data:`CONTRADICTS` is one the reading contradicts.

Issue 24's rule (``screen``, ``final``), the same distance for every table with no term of
our own spread (docs/readings.md):

* a count of successful robots (tables 4.2, 4.4, 4.5: per rule or sensor), ``z = (our mean
  count over the seeds - the thesis's) / sqrt(n p (1 - p))``, the thesis's binomial noise
  over its ``n`` cells (36; the screen's 12, against the thesis's count scaled by 12 / 36),
  ``p = thesis / 36`` kept within ``[1/36, 35/36]``;
* an evaluation (tables 4.6-4.9: per row, its goal, crash and time-out counts of 1,000),
  ``z = (our mean - the thesis's) / sqrt(1000 q (1 - q))``, ``q = thesis / 1000`` kept
  within ``[1/1000, 999/1000]``;
* a table's distance is the root mean square of its z (above :data:`CONTRADICTS`: the
  reading contradicts it); the screen's score is the mean of its two tables' distances;
  the final score of a candidate is the mean over the seven tables of its distance divided
  by the median distance of all the candidates scored together on that table, so that each
  table counts once whatever the size of its noise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sarsalab import criteria
from sarsalab.experiments.chapter4 import ETAS, experiment_configs, get_experiment
from sarsalab.experiments.readings import LEGACY, READINGS, world_readings
from sarsalab.experiments.store import MissingRuns, ResultStore, config_key
from sarsalab.report import chapter4 as report4
from sarsalab.report.robot_runs import run_command

#: a table whose score exceeds this is one the reading contradicts (docs/readings.md)
CONTRADICTS = 3.0
CELLS = 36


@dataclass(frozen=True)
class Reading:
    """One reading of the world: the crash test, its radius and the angle coding."""

    crash: str = READINGS["crash"]
    crash_radius: float = READINGS["crash_radius"]
    angle_coding: str = READINGS["angle_coding"]

    @property
    def name(self) -> str:
        parts = [
            self.crash
            if self.crash_radius == LEGACY["crash_radius"]
            else f"{self.crash} r={self.crash_radius:g}"
        ]
        if self.angle_coding != READINGS["angle_coding"]:
            parts.append(f"angle {self.angle_coding}")
        return ", ".join(parts)

    def options(self) -> dict:
        return {"crash": self.crash, "crash_radius": self.crash_radius,
                "angle_coding": self.angle_coding}  # fmt: skip


#: the crash readings compared (docs/readings.md), the thesis's tables each is scored on
CRASH_READINGS = tuple(
    Reading(c, r)
    for c, r in (("forward", 1.0), ("proximity", 1.0), ("obstacles", 1.0), ("obstacles", 0.75),
                 ("obstacles", 0.5), ("swept", 1.0), ("swept", 0.75), ("swept", 0.5),
                 ("rays", 1.0))
)  # fmt: skip
CRASH_TABLES = ("table4.2", "table4.6", "table4.8", "table4.9")
ANGLE_CODINGS = ("clamped", "branch", "unclamped", "literal")
ANGLE_TABLES = ("table4.4", "table4.7")
#: the normal sensor's control: the only coding that changes it is rerun on table 4.2
ANGLE_CONTROL = {"literal": ("table4.2",)}


# --------------------------------------------------------------------------------------------
# scores


def grid_terms(summ: dict) -> list[dict]:
    """One term per rule of a grid summary (table 4.2, 4.4) that has a thesis count."""
    terms = []
    for g in summ["groups"]:
        if not g.get("thesis") or g["thesis"].get("successful") is None:
            continue
        counts = np.asarray(g["successful_per_seed"], dtype=float)
        thesis = float(g["thesis"]["successful"])
        p = min(max(thesis / CELLS, 1.0 / CELLS), 1.0 - 1.0 / CELLS)
        sigma = math.sqrt(CELLS * p * (1.0 - p)) * math.sqrt(1.0 + 1.0 / len(counts))
        ours = float(counts.mean())
        terms.append({"what": f"{g['group']} successful", "ours": ours, "thesis": thesis,
                      "sigma": sigma, "z": (ours - thesis) / sigma})  # fmt: skip
    return terms


def evaluation_terms(summ: dict) -> list[dict]:
    """Two terms (crash, time-out) per row of an evaluation summary (tables 4.6-4.9) that
    has the thesis's numbers."""
    terms = []
    for r in summ["rows"]:
        if not r.get("thesis"):
            continue
        where = (f"speed {r['target_speed']:g}" if r.get("target_speed") is not None
                 else f"{r['max_steps']} steps, T {r['T']:g}")  # fmt: skip
        for name in ("crash", "timeout"):
            counts = np.asarray([s[name] for s in r["per_seed"]], dtype=float)
            thesis = float(r["thesis"][name])
            var = float(counts.var(ddof=1)) if len(counts) > 1 else 0.0
            sigma = math.sqrt(var + max(thesis, 1.0))
            ours = float(counts.mean())
            terms.append({"what": f"{where}: {name}", "ours": ours, "thesis": thesis,
                          "sigma": sigma, "z": (ours - thesis) / sigma})  # fmt: skip
    return terms


def table_score(summ: dict) -> dict:
    """``{"score", "terms"}`` of one table's summary (root mean square of its z)."""
    terms = grid_terms(summ) if summ["kind"] == "grid" else evaluation_terms(summ)
    score = math.sqrt(sum(t["z"] ** 2 for t in terms) / len(terms)) if terms else None
    return {"score": score, "terms": terms}


# --------------------------------------------------------------------------------------------
# reading the stored sets


def _summaries(reading: Reading, tables: Sequence[str], store: ResultStore, *, runs: int,
               trials: int, base_seed: int) -> tuple[dict, list[str]]:  # fmt: skip
    out, missing = {}, []
    for eid in tables:
        exp = get_experiment(eid)
        try:
            data = report4.collect(exp, store, runs=runs, trials=trials, base_seed=base_seed,
                                   **reading.options())  # fmt: skip
        except MissingRuns:
            grid = eid if exp.kind == "grid" else ("table4.4" if "damaged" in exp.runs[0].group
                                                   else "table4.2")  # fmt: skip
            cmd = run_command(grid, store=store.path, runs=runs, trials=trials,
                              base_seed=base_seed, **reading.options())  # fmt: skip
            if cmd not in missing:
                missing.append(cmd)
            continue
        out[eid] = report4.summary(exp, data)
    return out, missing


def score_readings(
    which: str,
    store: ResultStore,
    *,
    runs: int,
    trials: int,
    base_seed: int = 0,
    crash: str = READINGS["crash"],
    crash_radius: float = READINGS["crash_radius"],
) -> dict:
    """Every reading of ``which`` ("crash" or "angle"; the angle codings are compared
    with the crash test ``crash`` at ``crash_radius``) scored on its tables.  Returns
    ``readings`` (per reading: name, options, each table's score and terms, the score, the
    tables it contradicts, or the ``run`` commands its missing runs need), ``best`` (the
    lowest-scoring complete reading) and the scale."""
    if which == "crash":
        plan = [(r, CRASH_TABLES) for r in CRASH_READINGS]
    elif which == "angle":
        plan = [(Reading(crash, crash_radius, c), ANGLE_TABLES + ANGLE_CONTROL.get(c, ()))
                for c in ANGLE_CODINGS]  # fmt: skip
    else:
        raise ValueError(f"which must be 'crash' or 'angle', got {which!r}")
    rows = []
    for reading, tables in plan:
        summs, missing = _summaries(reading, tables, store, runs=runs, trials=trials,
                                    base_seed=base_seed)  # fmt: skip
        # the angle table names each coding (its crash test is the same for every row)
        name = reading.name if which == "crash" else f"{reading.angle_coding} ({reading.crash})"
        row = {"reading": name, "options": reading.options(), "tables": {},
               "missing": missing}  # fmt: skip
        for eid, summ in summs.items():
            row["tables"][eid] = table_score(summ)
        scores = [t["score"] for t in row["tables"].values() if t["score"] is not None]
        complete = not missing and len(scores) == len(tables)
        row["score"] = float(np.mean(scores)) if complete else None
        row["contradicts"] = [
            eid for eid, t in row["tables"].items()
            if criteria.value_meets(t["score"], criteria.ABOVE, CONTRADICTS)
        ]  # fmt: skip
        rows.append(row)
    done = [r for r in rows if r["score"] is not None]
    best = min(done, key=lambda r: r["score"])["reading"] if done else None
    return {"which": which, "runs": runs, "trials": trials, "base_seed": base_seed,
            "contradicts_above": CONTRADICTS, "readings": rows, "best": best}  # fmt: skip


def format_readings(res: dict) -> str:
    """The table of readings: each table's score, the reading's score, what it
    contradicts; then the missing runs' commands."""
    tables = []
    for r in res["readings"]:
        for eid in r["tables"]:
            if eid not in tables:
                tables.append(eid)
    head = f"{'reading':<26}" + "".join(f"{t:>10}" for t in tables) + f"{'score':>8}  contradicts"
    lines = [
        f"{res['which']} readings, {res['runs']} robot(s) per cell, {res['trials']:,} trials "
        f"per 30,000-trial run, base seed {res['base_seed']}: score = mean over the tables of "
        "the RMS of (ours - thesis) / noise (docs/readings.md); lower is closer",
        "",
        head,
    ]
    for r in res["readings"]:
        cells = "".join(
            f"{r['tables'][t]['score']:>10.2f}" if t in r["tables"] else f"{'-':>10}"
            for t in tables
        )
        score = f"{r['score']:>8.2f}" if r["score"] is not None else f"{'-':>8}"
        lines.append(f"{r['reading']:<26}{cells}{score}  {', '.join(r['contradicts']) or '-'}")
    lines += ["", f"best: {res['best'] or 'none complete'}"]
    todo = [c for r in res["readings"] for c in r["missing"]]
    if todo:
        lines += ["", "missing runs; make them with:", *(f"  {c}" for c in todo)]
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# issue 24: the screen (item 1) and the final score over every table (item 2)

#: the screen's cells: every eta with lambda 0.25 (the thesis's best cell's) and 0.85
SCREEN_LAMBDAS = (0.25, 0.85)
SCREEN_TABLES = ("table4.2", "table4.4")
#: the screen's base: the crash test issue 12 chose, with the coding that scored best of
#: the ones A.2's sentence allows ("if the robot is facing towards the goal, all the angle
#: network inputs will be zero"; `literal` switches half of them on)
SCREEN_BASE = {"crash": "rays", "crash_radius": 1.0, "angle_coding": "branch"}
#: each reading screened: what it changes from the base
SCREEN_READINGS = {
    "base (rays, branch)": {},
    "moving-rays": {"crash": "moving-rays"},
    "moving-swept": {"crash": "moving-swept"},
    "rays r=0.75": {"crash_radius": 0.75},
    "rays r=0.5": {"crash_radius": 0.5},
    "move-first": {"turn_order": "move-first"},
    "range r=20": {"range_r": 20.0},
    "gradient after": {"gradient": "after"},
    "centres literal": {"centres": "literal"},
}
#: the codings consistent with A.2's sentence (facing the goal: every angle input off)
TEXT_CODINGS = ("clamped", "branch", "unclamped")
#: the final score's tables, each counted once
FINAL_TABLES = ("table4.2", "table4.4", "table4.5", "table4.6", "table4.7", "table4.8",
                "table4.9")  # fmt: skip
EVAL_TRIALS = 1000


def _binomial_z(ours: float, thesis: float, n: int, of: int) -> dict:
    """One term: ``ours`` against ``thesis`` (a count of ``of``, compared over ``n`` of them)
    in units of the thesis's binomial noise."""
    p = min(max(thesis / of, 1.0 / of), 1.0 - 1.0 / of)
    expected = thesis * n / of
    sigma = math.sqrt(n * p * (1.0 - p))
    return {"ours": ours, "thesis": expected, "sigma": sigma, "z": (ours - expected) / sigma}


def thesis_terms(summ: dict) -> list[dict]:
    """Issue 24's terms of one table's summary: per group of a grid (4.2, 4.4, 4.5) its
    successful robots of 36, per row of an evaluation (4.6-4.9) its goal, crash and
    time-out counts of 1,000, each against the thesis in its binomial noise only."""
    terms = []
    if summ["kind"] == "grid":
        for g in summ["groups"]:
            th = (g.get("thesis") or {}).get("successful")
            if th is None:
                continue
            ours = float(np.mean(g["successful_per_seed"]))
            terms.append({"what": f"{g['group']} successful",
                          **_binomial_z(ours, float(th), CELLS, CELLS)})  # fmt: skip
        return terms
    for r in summ["rows"]:
        if not r.get("thesis"):
            continue
        where = (f"speed {r['target_speed']:g}" if r.get("target_speed") is not None
                 else f"{r['max_steps']} steps, T {r['T']:g}")  # fmt: skip
        for name in ("goal", "crash", "timeout"):
            ours = float(np.mean([s[name] for s in r["per_seed"]]))
            terms.append({"what": f"{where}: {name}", **_binomial_z(
                ours, float(r["thesis"][name]), EVAL_TRIALS, EVAL_TRIALS)})  # fmt: skip
    return terms


def distance(terms: list[dict]) -> float | None:
    """A table's distance: the root mean square of its terms' z."""
    return math.sqrt(sum(t["z"] ** 2 for t in terms) / len(terms)) if terms else None


def screen_configs(changes: dict, *, runs: int, trials: int, base_seed: int = 0) -> dict:
    """``{eid: {label: [configs]}}`` of the screen's cells (:data:`SCREEN_LAMBDAS`, every
    eta) of tables 4.2 and 4.4 for the base readings with ``changes``."""
    readings = {**SCREEN_BASE, **changes}
    out = {}
    for eid in SCREEN_TABLES:
        exp = get_experiment(eid)
        cfgs = experiment_configs(exp, runs=runs, trials=trials, base_seed=base_seed,
                                  **readings)  # fmt: skip
        out[eid] = {s.label: cfgs[s.label] for s in exp.runs if s.lam in SCREEN_LAMBDAS}
    return out


def score_screen(store: ResultStore, *, runs: int, trials: int, base_seed: int = 0) -> dict:
    """Every reading of :data:`SCREEN_READINGS` on the screen's cells: per table and rule
    the successful robots of the 12 cells (mean over the seeds) against the thesis's count
    scaled by 12 / 36, the table's distance, the screen score (the mean of the two); a
    reading *passes* when its score is below the base's.  Readings with runs missing give
    their count of missing runs instead."""
    rows = []
    for name, changes in SCREEN_READINGS.items():
        per_table, missing = {}, 0
        for eid, by_label in screen_configs(changes, runs=runs, trials=trials,
                                            base_seed=base_seed).items():  # fmt: skip
            exp = get_experiment(eid)
            counts: dict[str, list[int]] = {}
            for spec in exp.runs:
                if spec.label not in by_label:
                    continue
                got = [store.get(config_key(c)) for c in by_label[spec.label]]
                missing += sum(g is None for g in got)
                per_seed = counts.setdefault(spec.group, [0] * runs)
                for i, g in enumerate(got):
                    per_seed[i] += bool(g is not None and g.result.get("successful"))
            thesis = dict((row[0], row[1]) for row in exp.thesis_table)
            n_cells = len(ETAS) * len(SCREEN_LAMBDAS)
            terms = [{"what": f"{g} successful", "per_seed": c,
                      **_binomial_z(float(np.mean(c)), float(thesis[g]), n_cells, CELLS)}
                     for g, c in counts.items()]  # fmt: skip
            per_table[eid] = {"terms": terms, "distance": distance(terms)}
        score = None if missing else float(np.mean([t["distance"] for t in per_table.values()]))
        rows.append({"reading": name, "changes": changes, "tables": per_table,
                     "missing": missing, "score": score})  # fmt: skip
    base = rows[0]["score"]
    for r in rows:
        r["passes"] = (None if r["score"] is None or base is None or r is rows[0]
                       else r["score"] < base)  # fmt: skip
    return {"which": "screen", "runs": runs, "trials": trials, "base_seed": base_seed,
            "base": SCREEN_BASE, "lambdas": list(SCREEN_LAMBDAS), "readings": rows}  # fmt: skip


def _scored_file(option: str, path: str, which: str, **want) -> dict:
    """An earlier score's JSON (``readings screen|final`` wrote it), refused naming
    ``option`` unless it is a ``which`` score with the fields ``want`` as given."""
    import json

    from sarsalab.validation import ConfigError

    try:
        with open(path, encoding="utf-8") as f:
            res = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        raise ConfigError(f"{option} {path}: cannot read a {which}'s JSON ({e})") from None
    if not isinstance(res, dict) or res.get("which") != which:
        raise ConfigError(f"{option} {path}: not a {which}'s result (field 'which' is not "
                          f"{which!r})")  # fmt: skip
    for field, value in want.items():
        if res.get(field) != value:
            raise ConfigError(f"{option} {path}: field '{field}' is {res.get(field)!r}, "
                              f"this final uses {value!r}")  # fmt: skip
    return res


def screen_from_file(path: str, *, trials: int, base_seed: int = 0) -> dict:
    """A screen's scores as :func:`score_screen` returned them and ``readings screen``
    wrote them (for example the committed ``docs/results/readings-screen.json``), checked
    to be a screen of the same readings, trials and base seed, so that the final's
    candidates can be drawn without the screen's store."""
    from sarsalab.validation import ConfigError

    res = _scored_file("--screen", path, "screen", trials=trials, base_seed=base_seed)
    rows = res.get("readings")
    got = {r.get("reading"): r.get("changes") for r in rows} if isinstance(rows, list) else {}
    if got != SCREEN_READINGS:
        raise ConfigError(f"--screen {path}: its readings are not the screen's "
                          f"({', '.join(SCREEN_READINGS)})")  # fmt: skip
    return res


def screen_runs(*, runs: int, trials: int, base_seed: int = 0) -> list[dict]:
    """Every configuration the screen needs (each once)."""
    unique = {}
    for changes in SCREEN_READINGS.values():
        for by_label in screen_configs(changes, runs=runs, trials=trials,
                                       base_seed=base_seed).values():  # fmt: skip
            for cs in by_label.values():
                unique.update((config_key(c), c) for c in cs)
    return list(unique.values())


def format_screen(res: dict) -> str:
    """The screen's table: per reading each table's successful robots per rule (of the
    12 cells; the thesis's scaled count in the head), the distances, the score, passes."""
    lines = [
        f"screen: {len(ETAS) * len(res['lambdas'])} of 36 cells (every eta, lambda "
        f"{', '.join(f'{x:g}' for x in res['lambdas'])}), {res['runs']} robot(s) per cell, "
        f"{res['trials']:,} trials per 30,000-trial run, base {res['base']}; score = mean "
        "over tables 4.2 and 4.4 of the RMS of (ours - thesis x 12/36) / binomial noise",
        "",
    ]
    head = None
    for r in res["readings"]:
        if head is None and r["missing"] == 0:
            cols = [f"{eid[5:]} {t['what'].split()[0]}" for eid, tab in r["tables"].items()
                    for t in tab["terms"]]  # fmt: skip
            thes = [f"{t['thesis']:.1f}" for tab in r["tables"].values() for t in tab["terms"]]
            head = f"{'reading':<22}" + "".join(f"{c:>15}" for c in cols)
            lines += [head + f"{'score':>8}  passes",
                      f"{'(thesis x 12/36)':<22}" + "".join(f"{t:>15}" for t in thes)]  # fmt: skip
        if r["missing"]:
            lines.append(f"{r['reading']:<22}  {r['missing']} run(s) missing")
            continue
        cells = "".join(f"{np.mean(t['per_seed']):>15.1f}" for tab in r["tables"].values()
                        for t in tab["terms"])  # fmt: skip
        ok = "-" if r["passes"] is None else ("yes" if r["passes"] else "no")
        lines.append(f"{r['reading']:<22}{cells}{r['score']:>8.2f}  {ok}")
    return "\n".join(lines)


#: the budget's caps (docs/readings.md): crash readings and other readings that enter
CRASH_CAP, OTHER_CAP = 1, 2


def final_candidates(screen: dict) -> dict[str, dict]:
    """The final score's candidates (docs/readings.md): the codings of
    :data:`TEXT_CODINGS` crossed with the crash tests (``rays`` r = 1 and the
    :data:`CRASH_CAP` crash readings that passed the screen with the lowest scores), plus
    the screen's base with each of the :data:`OTHER_CAP` other readings that passed with
    the lowest scores, and the base with those together."""
    passed = sorted((r for r in screen["readings"] if r.get("passes")),
                    key=lambda r: r["score"])  # fmt: skip
    crash_kw = ("crash", "crash_radius")
    crashes = [{"crash": "rays"}] + [
        r["changes"] for r in passed if set(r["changes"]) <= set(crash_kw)
    ][:CRASH_CAP]  # fmt: skip
    others = [r for r in passed if not set(r["changes"]) <= set(crash_kw)][:OTHER_CAP]
    out = {}
    for crash in crashes:
        for coding in TEXT_CODINGS:
            c = {**SCREEN_BASE, **crash, "angle_coding": coding}
            out[candidate_name(c)] = c
    for r in others:
        c = {**SCREEN_BASE, **r["changes"]}
        out[candidate_name(c)] = c
    if len(others) > 1:
        c = dict(SCREEN_BASE)
        for r in others:
            c.update(r["changes"])
        out[candidate_name(c)] = c
    return out


def candidate_name(readings: dict) -> str:
    """A candidate's readings in a few words: the crash test (with its radius if not 1),
    the coding, then every other reading that is not the legacy value."""
    r = {**READINGS, **readings}
    crash = (
        r["crash"]
        if r["crash_radius"] == LEGACY["crash_radius"]
        else f"{r['crash']} r={r['crash_radius']:g}"
    )
    parts = [crash, r["angle_coding"]]
    for k in ("turn_order", "range_r", "centres", "gradient"):
        if r[k] != LEGACY[k]:
            v = r[k]
            parts.append(f"{k.replace('_', ' ')} {v:g}" if isinstance(v, float) else f"{k} {v}")
    return ", ".join(parts)


def candidate_run_commands(readings: dict, *, store: str, runs: int, trials: int,
                           base_seed: int = 0) -> list[str]:  # fmt: skip
    """The ``sarsalab run`` commands that store a candidate's runs for the final score
    (tables 4.2, 4.4 and 4.5; the evaluations need none of their own)."""
    world_readings(**{**READINGS, **readings})
    return [run_command(eid, store=store, runs=runs, trials=trials, base_seed=base_seed,
                        **{**READINGS, **readings})
            for eid in ("table4.2", "table4.4", "table4.5")]  # fmt: skip


def score_final(candidates: dict[str, dict], store: ResultStore, *, runs: int, trials: int,
                base_seed: int = 0, scored: dict | None = None) -> dict:  # fmt: skip
    """Every candidate scored on :data:`FINAL_TABLES` (the module docstring): per table its
    terms and distance, the tables it contradicts, and its score, the mean over the tables
    of its distance over the median distance of the complete candidates on that table;
    ``best`` is the lowest score.  A candidate with runs missing lists their commands.

    ``scored`` (from :func:`final_from_file`) holds the tables of candidates scored
    before, by name; those are taken from it, not from the store (a store does not outlive
    the machine it ran on; the tables it gave do, committed)."""
    rows = []
    for name, readings in candidates.items():
        if scored and name in scored:
            rows.append({"candidate": name, "readings": readings, "tables": scored[name],
                         "missing": []})  # fmt: skip
            continue
        tables, missing = {}, []
        for eid in FINAL_TABLES:
            exp = get_experiment(eid)
            try:
                data = report4.collect(exp, store, runs=runs, trials=trials,
                                       base_seed=base_seed, **readings)  # fmt: skip
            except MissingRuns:
                missing = candidate_run_commands(readings, store=str(store.path), runs=runs,
                                                 trials=trials, base_seed=base_seed)  # fmt: skip
                break
            terms = thesis_terms(report4.summary(exp, data))
            tables[eid] = {"terms": terms, "distance": distance(terms)}
        rows.append({"candidate": name, "readings": readings, "tables": tables,
                     "missing": missing})  # fmt: skip
    done = [r for r in rows if not r["missing"]]
    medians = {eid: float(np.median([r["tables"][eid]["distance"] for r in done]))
               for eid in FINAL_TABLES} if done else {}  # fmt: skip
    for r in rows:
        far = [e for e, t in r["tables"].items()
               if criteria.value_meets(t["distance"], criteria.ABOVE, CONTRADICTS)]  # fmt: skip
        r["contradicts"] = far
        r["score"] = (float(np.mean([r["tables"][e]["distance"] / medians[e]
                                     for e in FINAL_TABLES if medians[e] > 0]))
                      if not r["missing"] else None)  # fmt: skip
    best = min(done, key=lambda r: r["score"])["candidate"] if done else None
    return {"which": "final", "runs": runs, "trials": trials, "base_seed": base_seed,
            "tables": list(FINAL_TABLES), "medians": medians, "contradicts_above": CONTRADICTS,
            "candidates": rows, "best": best}  # fmt: skip


def final_from_file(path: str, candidates: dict[str, dict], *, runs: int, trials: int,
                    base_seed: int = 0) -> dict[str, dict]:  # fmt: skip
    """The tables of the complete candidates of a final score that ``readings final``
    wrote (``--from``), by name: checked to be a final at the same robots per cell, trials
    and base seed, each row's readings those of today's candidate of that name and its
    tables every table of :data:`FINAL_TABLES`.  Rows of names that are not candidates, or
    with runs missing, are left out."""
    from sarsalab.validation import ConfigError

    res = _scored_file("--from", path, "final", runs=runs, trials=trials, base_seed=base_seed)
    out = {}
    for r in res.get("candidates") or []:
        name = r.get("candidate")
        if name not in candidates or r.get("missing"):
            continue
        if r.get("readings") != candidates[name]:
            raise ConfigError(f"--from {path}: candidate {name!r} has readings "
                              f"{r.get('readings')}, today's are {candidates[name]}")  # fmt: skip
        if set(r.get("tables") or {}) != set(FINAL_TABLES):
            raise ConfigError(f"--from {path}: candidate {name!r} lacks tables "
                              f"(needs {', '.join(FINAL_TABLES)})")  # fmt: skip
        out[name] = r["tables"]
    return out


def format_final(res: dict) -> str:
    """The final table: per candidate each table's distance, the score, what it
    contradicts; then the commands of the missing runs."""
    tabs = res["tables"]
    w = max([34, *(len(r["candidate"]) + 2 for r in res["candidates"])])  # the name column
    lines = [
        f"final score, {res['runs']} robot(s) per cell, {res['trials']:,} trials per "
        f"30,000-trial run, base seed {res['base_seed']}: per table the RMS of (ours - "
        "thesis) / binomial noise; score = mean over the tables of distance / the "
        "candidates' median distance (docs/readings.md); lower is closer",
        "",
        f"{'candidate':<{w}}" + "".join(f"{t[5:]:>8}" for t in tabs) + f"{'score':>8}  contradicts",
    ]
    for r in res["candidates"]:
        if r["missing"]:
            lines.append(f"{r['candidate']:<{w}}  runs missing")
            continue
        cells = "".join(f"{r['tables'][t]['distance']:>8.2f}" for t in tabs)
        lines.append(f"{r['candidate']:<{w}}{cells}{r['score']:>8.3f}  "
                     f"{', '.join(c[5:] for c in r['contradicts']) or '-'}")  # fmt: skip
    lines += ["", f"best: {res['best'] or 'none complete'}"]
    todo = [c for r in res["candidates"] for c in r["missing"]]
    if todo:
        lines += ["", "missing runs; make them with:", *(f"  {c}" for c in todo)]
    return "\n".join(lines)
