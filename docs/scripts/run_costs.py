"""The measured cost of every chapter 4-5 table at the seeds of issue 12 §4, and what the
whole set would take on a Ray cluster.

    python docs/scripts/run_costs.py STORE [--nodes 4,16] [--cores-per-node 2]

For each table (K seeds per cell, today's defaults) it sums the store's per-run wall times
(each run on one core) into core-seconds; the cluster estimate divides the total by the
cluster's cores and adds Ray's start-up (about 30 s measured here) and the longest single
run (the last one to finish), since the runs are independent.
"""

from __future__ import annotations

import json
import sqlite3
import sys
from pathlib import Path

from sarsalab.chapters import resolve
from sarsalab.experiments.store import config_key

TABLES = (("table4.1", 3), ("table4.2", 10), ("table4.3", 3), ("table4.4", 10),
          ("table4.5", 3), ("table5.1", 10))  # fmt: skip
RAY_STARTUP = 30.0


def costs(store: str) -> list[dict]:
    con = sqlite3.connect(store)
    rows = []
    for eid, k in TABLES:
        chapter, ids = resolve(eid)
        scale = chapter.scale("paper", runs=k)
        keys = [config_key(c) for cs in chapter.configs(ids, 0, scale).values() for c in cs]
        walls = []
        for i in range(0, len(keys), 500):
            part = keys[i : i + 500]
            q = f"select wall_time from runs where key in ({','.join('?' * len(part))})"
            walls += [w for (w,) in con.execute(q, part)]
        rows.append({"experiment": eid, "seeds": k, "runs": len(keys), "stored": len(walls),
                     "core_seconds": sum(walls), "per_run": sum(walls) / max(1, len(walls)),
                     "longest": max(walls, default=0.0)})  # fmt: skip
    return rows


def main(argv: list[str]) -> None:
    if not argv or argv[0] in ("-h", "--help"):
        sys.exit(__doc__)
    store = argv[0]
    if not Path(store).is_file():  # sqlite would create an empty file of that name
        sys.exit(f"run_costs.py: no store {store!r} (a sarsalab results file, e.g. "
                 "sarsalab-results.db)")  # fmt: skip
    nodes = [4, 16]
    cores = 2
    if "--nodes" in argv:
        nodes = [int(x) for x in argv[argv.index("--nodes") + 1].split(",")]
    if "--cores-per-node" in argv:
        cores = int(argv[argv.index("--cores-per-node") + 1])
    rows = costs(store)
    total = sum(r["core_seconds"] for r in rows)
    longest = max(r["longest"] for r in rows)
    print("| table | seeds | runs (stored) | core-seconds | per run (s) |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['experiment']} | {r['seeds']} | {r['runs']} ({r['stored']}) | "
              f"{r['core_seconds']:,.0f} | {r['per_run']:.2f} |")  # fmt: skip
    print(f"| all | | {sum(r['runs'] for r in rows)} | {total:,.0f} | |")
    print()
    print(f"this machine ({cores} cores): {total / cores / 3600:.2f} h")
    for n in nodes:
        est = total / (n * cores) + RAY_STARTUP + longest
        print(f"Ray, {n} nodes x {cores} cores: {est / 60:.1f} min")
    print(json.dumps({"rows": rows, "total_core_seconds": total}), file=sys.stderr)


if __name__ == "__main__":
    main(sys.argv[1:])
