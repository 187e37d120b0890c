"""`sarsalab train gym ENV_ID` with no other option, on Gymnasium's classic-control and
toy-text environments (issue 26): the greedy mean return of 100 episodes after training,
beside the return the environment's registration calls solved, for seeds 0, 1 and 2.

    python docs/scripts/gym_defaults.py [--out docs/results/gym-defaults.json] [--table]

Each run is the command line itself (``python -m sarsalab train gym ENV --json --seed S``,
a fresh process, its numba kernels cached on disk), so the summary holds what a user
gets.  Seed 0's text output for CartPole-v1 is kept too: the README prints it.  Taxi-v4's
optimum (its registered threshold, 8, is above it) comes from value iteration on the
environment's own model.  ``--table`` prints :func:`table` of the summary instead.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import time
from pathlib import Path

from sarsalab.io import write_json

ENVS = ("CartPole-v1", "MountainCar-v0", "Acrobot-v1", "MountainCarContinuous-v0", "Pendulum-v1",
        "Taxi-v4", "CliffWalking-v1", "FrozenLake-v1", "Blackjack-v1")  # fmt: skip
SEEDS = (0, 1, 2)
#: the environment whose text output the README shows
SHOWN = "CartPole-v1"
OUT = Path(__file__).resolve().parents[1] / "results" / "gym-defaults.json"
#: rl-baselines3-zoo's published numbers (its benchmark.md at commit 22e3ff2 of 2026-04-23:
#: one trained agent each, its deterministic policy's mean return over about 150,000
#: evaluation steps, and the training steps n_timesteps), for the environments above
RL_ZOO_COMMIT = "22e3ff2450fd92033f7f032915e1f64894a09584"
RL_ZOO = {
    "CartPole-v1": {"dqn": (500.0, 50_000), "ppo": (500.0, 100_000), "a2c": (500.0, 500_000)},
    "MountainCar-v0": {"dqn": (-100.849, 120_000), "ppo": (-110.423, 1_000_000),
                       "a2c": (-111.263, 1_000_000)},
    "Acrobot-v1": {"dqn": (-76.639, 100_000), "ppo": (-73.506, 1_000_000),
                   "a2c": (-83.353, 500_000)},
    "MountainCarContinuous-v0": {"sac": (94.679, 50_000), "td3": (93.483, 300_000),
                                 "a2c": (91.166, 100_000), "ppo": (88.343, 20_000)},
    "Pendulum-v1": {"sac": (-156.995, 20_000), "td3": (-151.855, 20_000),
                    "ppo": (-172.225, 100_000), "a2c": (-162.965, 1_000_000)},
}  # fmt: skip


def _train(env_id: str, seed: int, *, as_json: bool = True) -> tuple[dict | str, float]:
    argv = [sys.executable, "-m", "sarsalab", "train", "gym", env_id, "--seed", str(seed)]
    t0 = time.perf_counter()
    done = subprocess.run(argv + (["--json"] if as_json else []), capture_output=True,
                          text=True)  # fmt: skip
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        return {"error": done.stderr.strip().splitlines()[-1]}, wall
    return (json.loads(done.stdout) if as_json else done.stdout), wall


def taxi_optimum(env_id: str = "Taxi-v4") -> float:
    """The optimal expected return from Taxi's start distribution (value iteration on its
    model, undiscounted; episodes end at the drop-off, well inside the time limit)."""
    import gymnasium
    import numpy as np

    env = gymnasium.make(env_id).unwrapped
    n_s, n_a = env.observation_space.n, env.action_space.n
    v = np.zeros(n_s)
    for _ in range(1000):
        q = np.array([[sum(p * (r + (0.0 if d else v[s2])) for p, s2, r, d in env.P[s][a])
                       for a in range(n_a)] for s in range(n_s)])  # fmt: skip
        new = q.max(axis=1)
        if np.max(np.abs(new - v)) < 1e-12:
            break
        v = new
    return float(env.initial_state_distrib @ v)


def collect() -> dict:
    import gymnasium

    rows = []
    for env_id in ENVS:
        spec = gymnasium.spec(env_id)
        row = {"env": env_id, "threshold": spec.reward_threshold,
               "time_limit": spec.max_episode_steps, "seeds": []}  # fmt: skip
        for seed in SEEDS:
            out, wall = _train(env_id, seed)
            if "error" in out:
                row["seeds"].append({"seed": seed, "error": out["error"]})
                continue
            row["seeds"].append({
                "seed": seed, "greedy": out["greedy_mean_return"],
                "solved_after_steps": out["solved_after_steps"], "steps": out["steps"],
                "episodes": out["episodes"], "seconds": out["seconds"], "wall": wall,
                "engine": out["engine"], "learner": out["learner"],
            })  # fmt: skip
            if seed == 0:
                row["chosen"] = out["chosen"]
        rows.append(row)
    shown, _ = _train(SHOWN, 0, as_json=False)
    return {
        "command": "python docs/scripts/gym_defaults.py",
        "machine": f"{platform.machine()}, {platform.python_version()}",
        "date": time.strftime("%Y-%m-%d"),
        "seeds": list(SEEDS),
        "rows": rows,
        "taxi_optimum": taxi_optimum(),
        "rl_zoo": {"commit": RL_ZOO_COMMIT, "rows": _zoo_rows()},
        "shown": {"env": SHOWN, "text": shown},
    }


def _zoo_rows() -> list[dict]:
    return [{"env": env, "algo": algo, "mean_return": ret, "n_timesteps": steps}
            for env, algos in RL_ZOO.items() for algo, (ret, steps) in algos.items()]  # fmt: skip


def _num(x, fmt: str) -> str:
    return "-" if x is None else format(x, fmt)


def table(summary: dict) -> str:
    """One line an environment: the solved threshold, the greedy mean return of seeds 0,
    1, 2 (or the error), the environment steps to solved of seed 0, its training steps and
    seconds."""
    head = (f"{'env':<25} {'solved at':>9}  {'greedy mean return, seeds 0 / 1 / 2':<36} "
            f"{'solved after':>12} {'steps':>9} {'s':>5}")  # fmt: skip
    lines = [head, "-" * len(head)]
    for row in summary["rows"]:
        seeds = row["seeds"]
        first = seeds[0]
        if "error" in first:
            why = first["error"].removeprefix("sarsalab: error: ")[:60]
            lines.append(f"{row['env']:<25} {_num(row['threshold'], 'g'):>9}  refused: {why}")
            continue
        greedy = " / ".join(_num(s.get("greedy"), ".2f") for s in seeds)
        lines.append(
            f"{row['env']:<25} {_num(row['threshold'], 'g'):>9}  {greedy:<36} "
            f"{_num(first['solved_after_steps'], ','):>12} {first['steps']:>9,} "
            f"{first['seconds']:>5.1f}"
        )
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--table", action="store_true", help="print the table of --out")
    args = ap.parse_args()
    if args.table:
        print(table(json.loads(Path(args.out).read_text())))
        return 0
    summary = collect()
    write_json(args.out, summary)  # atomically
    print(table(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
