"""Every chapter 4-5 count with its 95 % interval beside the thesis's number (issue 12 §4).

    python docs/scripts/intervals_table.py STORE [--readings "--crash rays ..."]

reads, for each table, the set of runs ``sarsalab report TABLE --runs K --json`` reports
(K = 10 for tables 4.2, 4.4 and 5.1, 3 for the others and for the evaluations 4.6-4.9)
and prints markdown: per group (or evaluation row) the counts per seed, the mean, the 95 %
confidence interval of the mean, the 95 % prediction interval for one robot (the fair test
of the thesis's single number) and whether the thesis's number lies inside it.  A table
whose runs are not all stored is listed with the command that makes them.
"""

from __future__ import annotations

import contextlib
import io
import json
import shlex
import sys
import tempfile

from sarsalab.cli import main

GRIDS = (("table4.1", 3), ("table4.2", 10), ("table4.3", 3), ("table4.4", 10),
         ("table4.5", 3), ("table5.1", 10))  # fmt: skip
EVALUATIONS = (("table4.6", 3), ("table4.7", 3), ("table4.8", 3), ("table4.9", 3))


def _report(eid: str, runs: int, store: str, readings: list[str]) -> dict | str:
    out, err = io.StringIO(), io.StringIO()
    with tempfile.TemporaryDirectory() as tmp:
        argv = ["report", eid, "--runs", str(runs), *readings, "--store", store, "--json",
                "--out", tmp]  # fmt: skip
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
    if code:
        return err.getvalue().strip().splitlines()[0]
    return json.loads(out.getvalue())


def _iv(iv: dict | None, key: str) -> str:
    if not iv or iv.get(key) is None:
        return "–"
    lo, hi = iv[key]
    return f"[{lo:.1f}, {hi:.1f}]"


def _inside(iv: dict | None) -> str:
    if not iv or iv.get("thesis_inside") is None:
        return "–"
    return "yes" if iv["thesis_inside"] else "**no**"


def grid_rows(eid: str, summ: dict) -> list[str]:
    rows = []
    for g in summ["groups"]:
        iv = g.get("successful_interval")
        th = (g.get("thesis") or {}).get("successful")
        per = ", ".join(str(c) for c in g["successful_per_seed"])
        mean = g["successful"]["mean"]
        upd, ln = g.get("updates_millions"), g.get("trial_length")
        extra = f"{upd:.2f} M, {ln:.1f}" if upd is not None and ln is not None else "–"
        rows.append(
            f"| {eid} | {g['group']} | {per} | {mean:.1f} | {_iv(iv, 'ci95')} | "
            f"{_iv(iv, 'pi95')} | {'–' if th is None else th} | {_inside(iv)} | {extra} |"
        )
    return rows


def evaluation_rows(eid: str, summ: dict) -> list[str]:
    rows = []
    for r in summ["rows"]:
        if r["target_speed"] is not None:
            setting = f"catcher speed {r['target_speed']:g}"
        else:
            setting = f"max {r['max_steps']}, T = {r['T']:g}"
        th = r.get("thesis") or {}
        ivs = r.get("intervals") or {}
        cells = []
        for n in ("goal", "crash", "timeout"):
            iv = ivs.get(n)
            mean = r[n]["mean"]
            t = th.get(n)
            mark = "" if not iv or iv.get("thesis_inside") is None else (
                "" if iv["thesis_inside"] else " **out**"
            )  # fmt: skip
            cells.append(f"{mean:.1f} {_iv(iv, 'pi95')} / {'–' if t is None else t}{mark}")
        rows.append(f"| {eid} | {setting} | " + " | ".join(cells) + " |")
    return rows


def run(store: str, readings: list[str]) -> str:
    lines = [
        "| table | group | successful per seed | mean | 95 % CI of the mean | "
        "95 % for one robot | thesis | inside | updates, trial length (successful) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    missing = []
    for eid, k in GRIDS:
        summ = _report(eid, k, store, readings)
        if isinstance(summ, str):
            missing.append(f"- {eid} (×{k}): {summ}")
            continue
        lines += grid_rows(eid, summ)
    summ = _report("fig4.4", 10, store, readings)
    if isinstance(summ, str):
        missing.append(f"- fig4.4 (×10): {summ}")
    else:
        head = (
            "| fig. 4.4 | robots over 0.95 after 1 M updates, per seed | mean | "
            "95 % for one robot | thesis | inside |"
        )
        lines += ["", head, "|---|---|---|---|---|---|"]
        for g in summ["groups"]:
            iv = g.get("above_095_after_updates_interval")
            th = g.get("thesis_above_095_after_updates")
            per = ", ".join(str(c) for c in g["above_095_after_updates_per_seed"])
            mean = g["above_095_after_updates"]["mean"]
            lines.append(f"| {g['group']} | {per} | {mean:.1f} | {_iv(iv, 'pi95')} | "
                         f"{'–' if th is None else th} | {_inside(iv)} |")  # fmt: skip
    lines += [
        "",
        "| table | setting | goal: mean [95 % for one robot] / thesis | crash | time-out |",
        "|---|---|---|---|---|",
    ]
    for eid, k in EVALUATIONS:
        summ = _report(eid, k, store, readings)
        if isinstance(summ, str):
            missing.append(f"- {eid} (×{k}): {summ}")
            continue
        lines += evaluation_rows(eid, summ)
    if missing:
        lines += ["", "Not (yet) in the store:", *missing]
    return "\n".join(lines)


if __name__ == "__main__":
    args = sys.argv[1:]
    if not args or args[0].startswith("-"):
        sys.exit(__doc__)
    readings = shlex.split(args[2]) if len(args) > 2 and args[1] == "--readings" else []
    print(run(args[0], readings))
