"""The committed summary of the paper-scale chapter 4-5 store, and the tables made from it
(issue 24 §4: every number of the README and of docs/ comes from a committed summary).

    python docs/scripts/results.py collect STORE OUT.json [--readings "--crash rays ..."]
                                   [--only table4.2,fig4.4]
    python docs/scripts/results.py tables OUT.json
    python docs/scripts/results.py splice OUT.json docs/reproduction.md

``collect`` runs ``sarsalab report EID --runs K --json`` for every table and figure of
:data:`SETS` (K seeds per cell) with the given readings (today's defaults if none), and
writes one JSON file: the readings and, per experiment, its report summary (its ``files``
left out), its run costs from the store (the per-run wall times, one core each, summed into
core-seconds) and the date, machine and package version it was made with.  ``--only``
makes the sets named and keeps the file's others (the sets can be made on different
machines, one store each).  ``tables``
prints the markdown tables of docs/reproduction.md from that file alone;
``splice`` writes them into a page in place of the blocks of the same names;
``tests/test_docs_results.py`` checks that the page holds them, character for character,
and that the README's and the docs' numbers are the file's.
"""

from __future__ import annotations

import contextlib
import datetime
import io
import json
import platform
import shlex
import sqlite3
import sys
import tempfile
from pathlib import Path

#: experiment -> robots per cell (issue 24: 10 seeds for 4.2, 4.4, 4.5 and 5.1, 3 for the
#: others; fig. 4.4 is table 4.2's runs, the evaluations are of the best cell's robots)
SETS = {
    "table4.1": 3, "table4.2": 10, "fig4.4": 10, "table4.3": 3, "table4.4": 10,
    "table4.5": 10, "table4.6": 3, "table4.7": 3, "table4.8": 3, "table4.9": 3,
    "fig4.10": 3, "fig4.15": 3, "fig5.4": 3, "table5.1": 10,
    "rem5.spread": 3, "rem5.restart": 3, "rem5.partition": 3,
}  # fmt: skip
GRIDS = ("table4.1", "table4.2", "table4.3", "table4.4", "table4.5", "table5.1")
EVALUATIONS = ("table4.6", "table4.7", "table4.8", "table4.9")
#: the remedies of section 5.5.1 (chapter 5's experiments rem5.*)
REMEDIES = ("rem5.spread", "rem5.restart", "rem5.partition")


def _machine() -> str:
    cpu = platform.processor() or ""
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    import os

    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"


def _report(eid: str, runs: int, store: str, readings: list[str]) -> dict:
    from sarsalab.cli import main

    out, err = io.StringIO(), io.StringIO()
    with tempfile.TemporaryDirectory() as tmp:
        argv = ["report", eid, "--runs", str(runs), *readings, "--store", store, "--json",
                "--out", tmp]  # fmt: skip
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
    if code:
        raise SystemExit(f"{eid}: {err.getvalue().strip()}")
    summ = json.loads(out.getvalue())
    summ.pop("files", None)
    # chapter 5's policy analysis (selection shares per block of trials and every cell's
    # element means: half a megabyte for table 5.1) is the pictures' CSV, quoted nowhere
    summ.pop("policy", None)
    return summ


def _costs(eid: str, runs: int, store: str, readings: list[str]) -> dict:
    """Core-seconds of the set's runs (the store's per-run wall times, one core each)."""
    from sarsalab.chapters import resolve
    from sarsalab.cli import build_parser
    from sarsalab.experiments.chapter4 import READINGS
    from sarsalab.experiments.store import config_key

    args = build_parser().parse_args(["run", eid, *readings])
    chapter, ids = resolve(eid)
    given = {k: getattr(args, k) for k in READINGS if getattr(args, k) is not None}
    scale = chapter.scale("paper", runs=runs, **given)
    keys = sorted({config_key(c) for cs in chapter.configs(ids, 0, scale).values() for c in cs})
    con = sqlite3.connect(store)
    walls = []
    for i in range(0, len(keys), 500):
        part = keys[i : i + 500]
        q = f"select wall_time from runs where key in ({','.join('?' * len(part))})"
        walls += [w for (w,) in con.execute(q, part)]
    con.close()
    return {"runs": len(keys), "core_seconds": round(sum(walls), 1),
            "longest": round(max(walls, default=0.0), 1)}  # fmt: skip


def collect(store: str, readings: list[str], *, only: list[str] | None = None,
            into: dict | None = None) -> dict:  # fmt: skip
    """The summary of every set of :data:`SETS` (or of ``only``), each with the date, the
    machine and the package version it was made with; ``into``, an earlier summary of the
    same readings, keeps its other sets (a store does not outlive its machine: the sets
    made on one machine are kept while the next ones are run on another)."""
    from sarsalab import __version__

    names = list(SETS) if only is None else only
    unknown = [e for e in names if e not in SETS]
    if unknown:
        raise SystemExit(f"unknown set(s) {', '.join(unknown)}; the sets are {', '.join(SETS)}")
    said = " ".join(readings) or "(today's defaults)"
    out = into or {
        "what": "sarsalab report EID --runs K --json of the paper-scale chapter 4-5 store",
        "readings": said,
        "sets": {},
    }
    if out["readings"] != said:
        raise SystemExit(f"the summary is of readings {out['readings']!r}, not {said!r}")
    for eid in names:
        k = SETS[eid]
        out["sets"][eid] = {"runs": k, "summary": _report(eid, k, store, readings),
                            "cost": _costs(eid, k, store, readings),
                            "date": datetime.date.today().isoformat(), "machine": _machine(),
                            "sarsalab": __version__}  # fmt: skip
    out["sets"] = {e: out["sets"][e] for e in SETS if e in out["sets"]}
    return out


# --------------------------------------------------------------------------------------------
# the tables of docs/reproduction.md


def _iv(iv: dict | None, key: str) -> str:
    if not iv or iv.get(key) is None:
        return "–"
    lo, hi = iv[key]
    return f"[{lo:.1f}, {hi:.1f}]"


def _inside(iv: dict | None) -> str:
    if not iv or iv.get("thesis_inside") is None:
        return "–"
    return "in" if iv["thesis_inside"] else "**out**"


def _not_yet(results: dict, names) -> str:
    """The line under a table that names the sets it lacks (a summary is made set by set,
    possibly on several machines: what is not in it yet is said, not left out silently)."""
    missing = [e for e in names if e not in results["sets"]]
    if not missing:
        return ""
    return (
        "\n\nNot yet in the summary: "
        + ", ".join(f"{e} ({SETS[e]} robots per cell)" for e in missing)
        + "."
    )


def grid_table(results: dict) -> str:
    """Every count of successful robots with its intervals beside the thesis's."""
    lines = [
        "| table | group | robots per cell | successful per seed | mean | 95 % for one robot "
        "| thesis | | updates, trial length (successful) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for eid in (e for e in GRIDS if e in results["sets"]):
        s = results["sets"][eid]
        for g in s["summary"]["groups"]:
            iv = g.get("successful_interval")
            th = (g.get("thesis") or {}).get("successful")
            per = ", ".join(str(c) for c in g["successful_per_seed"])
            upd, ln = g.get("updates_millions"), g.get("trial_length")
            extra = f"{upd:.2f} M, {ln:.1f}" if upd is not None and ln is not None else "–"
            lines.append(
                f"| {eid} | {g['group']} | {s['runs']} | {per} | {g['successful']['mean']:.1f} "
                f"| {_iv(iv, 'pi95')} | {'–' if th is None else th} | {_inside(iv)} | {extra} |"
            )
    return "\n".join(lines) + _not_yet(results, GRIDS)


def after_updates_table(results: dict) -> str:
    if "fig4.4" not in results["sets"]:
        return _not_yet(results, ["fig4.4"]).strip()
    s = results["sets"]["fig4.4"]
    lines = [
        "| fig. 4.4 | robots over 0.95 after 1 M updates, per seed | mean | 95 % for one robot "
        "| thesis | |",
        "|---|---|---|---|---|---|",
    ]
    for g in s["summary"]["groups"]:
        iv = g.get("above_095_after_updates_interval")
        th = g.get("thesis_above_095_after_updates")
        per = ", ".join(str(c) for c in g["above_095_after_updates_per_seed"])
        mean = g["above_095_after_updates"]["mean"]
        lines.append(f"| {g['group']} | {per} | {mean:.1f} | {_iv(iv, 'pi95')} | "
                     f"{'–' if th is None else th} | {_inside(iv)} |")  # fmt: skip
    return "\n".join(lines)


def evaluation_table(results: dict) -> str:
    lines = [
        "| table | setting | goal: mean [95 % for one robot] / thesis | crash | time-out |",
        "|---|---|---|---|---|",
    ]
    for eid in (e for e in EVALUATIONS if e in results["sets"]):
        for r in results["sets"][eid]["summary"]["rows"]:
            if r["target_speed"] is not None:
                setting = f"catcher speed {r['target_speed']:g}"
            else:
                setting = f"max {r['max_steps']}, T = {r['T']:g}"
            th = r.get("thesis") or {}
            ivs = r.get("intervals") or {}
            cells = []
            for n in ("goal", "crash", "timeout"):
                iv = ivs.get(n)
                t = th.get(n)
                mark = "" if not iv or iv.get("thesis_inside") is None else (
                    " in" if iv["thesis_inside"] else " **out**"
                )  # fmt: skip
                cells.append(f"{r[n]['mean']:.1f} {_iv(iv, 'pi95')} / "
                             f"{'–' if t is None else t}{mark}")  # fmt: skip
            lines.append(f"| {eid} | {setting} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + _not_yet(results, EVALUATIONS)


def cost_table(results: dict) -> str:
    lines = ["| set | robots per cell | distinct runs | core-seconds | longest run (s) |",
             "|---|---|---|---|---|"]  # fmt: skip
    for eid in (e for e in SETS if e in results["sets"]):
        s = results["sets"][eid]
        c = s["cost"]
        lines.append(f"| {eid} | {s['runs']} | {c['runs']:,} | {c['core_seconds']:,.0f} | "
                     f"{c['longest']:.1f} |")  # fmt: skip
    return "\n".join(lines)


def policy_table(results: dict) -> str:
    """What fig. 4.10's robots (the eta 2, lambda 0.25 cell's, normal and damaged sensor, one
    per seed) do in the states of their greedy runs when the goal is on their right (psi* in
    (180, 360) degrees), split for the damaged sensor by its reading (``psi < 0``: the
    ambiguous readings, where psi* = psi + 2 pi is coded as psi): the shares of the turns
    and of the actions that stay on the spot, and the goals of the 1,000 greedy runs."""
    if "fig4.10" not in results["sets"]:
        return _not_yet(results, ["fig4.10"]).strip()
    words = {"all": "every reading", "reading_nonneg": "ψ ≥ 0", "reading_neg": "ψ < 0"}
    lines = ["| sensor | robot (seed) | goal on the right, reading | states | turn left | "
             "straight | turn right | stay on the spot | greedy goals of 1,000 |",
             "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in results["sets"]["fig4.10"]["summary"]["policy_by_angle"]:
        if r["goal_side"] != "right" or (r["damaged"] and r["readings"] == "all"):
            continue
        pct = [f"{100 * r[k]:.1f} %" for k in ("left", "straight", "right", "stay")]
        lines.append(f"| {r['controller']} | {r['robot']} | {words[r['readings']]} | "
                     f"{r['samples']:,} | " + " | ".join(pct) + f" | {r['goal']} |")  # fmt: skip
    return "\n".join(lines)


def remedies_table(results: dict) -> str:
    """Each remedy of section 5.5.1 against its learner without it and against the
    fixed-action Modified Q of the same task: steering Q-AHC by its best cell's and its mean
    final payoff over the 36 cells; grouped and combined Q-AHC (vector task) by successful
    robots, with the one-robot interval."""
    lines = [
        "| remedy | robots per cell | steering Q-AHC: best / mean payoff | without | "
        "Modified Q (3 actions) | grouped: successful [95 % for one robot] | without | "
        "combined: successful [95 % for one robot] | without | Modified Q (6 actions) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for eid in (e for e in REMEDIES if e in results["sets"]):
        s = results["sets"][eid]
        name = eid.split(".", 1)[1]
        groups = {g["group"]: g for g in s["summary"]["groups"]}
        comp = {(c["group"], c["reference"]): c for c in s["summary"]["comparisons"]}
        steer = comp[(f"q-ahc {name}", "modified-q3")]
        plain = comp[(f"q-ahc {name}", "q-ahc")]
        cells = [f"{steer['best_payoff']:.3f} / {steer['mean_payoff']:.3f}",
                 f"{plain['reference_best_payoff']:.3f} / {plain['reference_mean_payoff']:.3f}",
                 f"{steer['reference_best_payoff']:.3f} / "
                 f"{steer['reference_mean_payoff']:.3f}"]  # fmt: skip
        for learner in ("grouped-q-ahc", "combined-q-ahc"):
            g = groups[f"{learner} {name}"]
            cells += [f"{g['successful']['mean']:.1f} {_iv(g['successful_interval'], 'pi95')}",
                      f"{groups[learner]['successful']['mean']:.1f}"]  # fmt: skip
        cells.append(f"{groups['modified-q']['successful']['mean']:.1f}")
        lines.append(f"| {name} | {s['runs']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + _not_yet(results, REMEDIES)


#: the blocks of docs/reproduction.md made from the file, by name
TABLES = {"grid": grid_table, "after-updates": after_updates_table,
          "evaluations": evaluation_table, "damaged-policy": policy_table,
          "remedies": remedies_table, "costs": cost_table}  # fmt: skip


def tables(results: dict) -> str:
    return "\n\n".join(f"<!-- results:{name} -->\n{fn(results)}\n<!-- /results -->"
                       for name, fn in TABLES.items())  # fmt: skip


def splice(results: dict, page: str) -> str:
    """``page`` with each ``<!-- results:NAME -->`` ... ``<!-- /results -->`` block replaced
    by the block :func:`tables` makes from ``results``; a block the page lacks is refused."""
    import re

    for name, fn in TABLES.items():
        block = f"<!-- results:{name} -->\n{fn(results)}\n<!-- /results -->"
        pat = re.compile(rf"<!-- results:{re.escape(name)} -->\n.*?<!-- /results -->", re.S)
        if not pat.search(page):
            raise SystemExit(f"the page has no results:{name} block")
        page = pat.sub(lambda _m, b=block: b, page, count=1)
    return page


if __name__ == "__main__":
    args = sys.argv[1:]
    if len(args) >= 3 and args[0] == "collect":
        opts = dict(zip(args[3::2], args[4::2], strict=False))
        if set(opts) - {"--readings", "--only"} or len(args[3:]) % 2:
            sys.exit(__doc__)
        readings = shlex.split(opts.get("--readings", ""))
        only = opts["--only"].split(",") if "--only" in opts else None
        into = json.loads(Path(args[2]).read_text()) if Path(args[2]).exists() else None
        res = collect(args[1], readings, only=only, into=into)
        tmp = Path(args[2]).with_suffix(".tmp")
        tmp.write_text(json.dumps(res, indent=1, sort_keys=True) + "\n")
        tmp.replace(args[2])
        print(f"wrote {args[2]}")
    elif len(args) == 2 and args[0] == "tables":
        print(tables(json.loads(Path(args[1]).read_text())))
    elif len(args) == 3 and args[0] == "splice":
        page = Path(args[2])
        text = splice(json.loads(Path(args[1]).read_text()), page.read_text())
        tmp = page.with_suffix(".tmp")
        tmp.write_text(text)
        tmp.replace(page)
        print(f"wrote {page}")
    else:
        sys.exit(__doc__)
