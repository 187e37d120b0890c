"""The readings of the robot world scored against the thesis (issue 12): the crash test
and the goal angle's coding, each reading's tables beside the thesis's numbers, and the
score fixed in ``docs/readings.md`` before any run was looked at.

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
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sarsalab.experiments.chapter4 import READINGS, get_experiment
from sarsalab.experiments.store import MissingRuns, ResultStore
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
            self.crash if self.crash_radius == 1.0 else f"{self.crash} r={self.crash_radius:g}"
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
        row["contradicts"] = [eid for eid, t in row["tables"].items()
                              if t["score"] is not None and t["score"] > CONTRADICTS]  # fmt: skip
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
