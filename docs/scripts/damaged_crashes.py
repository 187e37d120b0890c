"""Issue 12 §2: why does the damaged robot crash when the normal one does not?
Train the table-4.7 robot (on-line Modified Q, eta 2, lambda 0.25, 50,000 trials, damaged)
and the normal one (30,000 trials), record 1,000 greedy trials each (200 rooms x 5 starts),
and look at the damaged sensor's psi = phi - theta (no mod) along the paths.

Usage: python docs/scripts/damaged_crashes.py CRASH CODING K  (the robots of table 4.4's
seed K, e.g. `rays clamped 0`); prints one JSON line per robot."""

import json
import sys
import time

import numpy as np

from sarsalab.envs.robot import RobotWorld
from sarsalab.experiments.chapter4 import run_seed
from sarsalab.learners.connectionist import MLPParams, train_robot, trajectories

SEED = run_seed(0, int(sys.argv[3]) if len(sys.argv) > 3 else 0)
crash = sys.argv[1] if len(sys.argv) > 1 else "forward"
coding = sys.argv[2] if len(sys.argv) > 2 else "clamped"
out = {}
for damaged, n in ((True, 50_000), (False, 30_000)):
    world = RobotWorld(damaged=damaged, crash=crash, angle_coding=coding)
    p = MLPParams(eta=2.0, lam=0.25)
    t = time.perf_counter()
    run = train_robot(world, p, n_trials=n, seed=SEED)
    tt = time.perf_counter() - t
    psi_all, psi_crash, psi_end_goal, outcomes = [], [], [], []
    rel_crash = []
    for s in range(200):
        tr = trajectories(world, run.weights, p, seed=s, starts=5)
        gx, gy = tr["goal"]
        for path, o in zip(tr["paths"], tr["outcomes"], strict=False):
            outcomes.append(o)
            x, y, th = path[:-1, 0], path[:-1, 1], path[:-1, 2]
            phi = np.mod(np.arctan2(gy - y, gx - x), 2 * np.pi)
            th = np.mod(th, 2 * np.pi)
            psi = phi - th
            psi_all.append(psi)
            if o == "crash":
                psi_crash.append(psi[-1:])
                rel = np.mod(phi - th + np.pi, 2 * np.pi) - np.pi
                rel_crash.append(rel[-1:])
    psi_all = np.concatenate(psi_all)
    c = {k: outcomes.count(k) for k in ("goal", "crash", "timeout")}
    res = {
        "train_s": round(tt, 1),
        "outcomes": c,
        "frac_steps_psi_neg": float((psi_all < 0).mean()),
    }
    if psi_crash:
        pc = np.concatenate(psi_crash)
        rc = np.concatenate(rel_crash)
        res["frac_crash_last_psi_neg"] = float((pc < 0).mean())
        res["crash_last_abs_bearing_deg_median"] = float(np.degrees(np.median(np.abs(rc))))
    out["damaged" if damaged else "normal"] = res
    print(json.dumps({("damaged" if damaged else "normal"): res}), flush=True)
