"""A probe for issue 26 item 4, outside the library: which members of the thesis's family
(on-line SARSA(lambda), one accumulating trace per weight, no replay, no target network)
learn CartPole-v1 within 200,000 steps, once the network is what a 2026 reader would try.

    python docs/scripts/mlp_probe.py [--seeds 10] [--out docs/results/mlp-probe.json] [--table]

The network: one multi-output MLP (``H`` hidden units shared by the two action values),
tanh or sigmoid hidden units, linear or sigmoid outputs, inputs scaled by CartPole's
bounds (position 2.4, velocity 3, angle 0.21, angular velocity 3.5) to about [-1, 1],
hidden weights uniform in +-0.5 / sqrt(inputs + 1), output weights 0 (plus ``bias`` on
the output bias: an optimistic start); epsilon-greedy, gamma 0.99, reward 1 a step
(sigmoid outputs: 0.01 a step, so a return stays below 1).  Per step, Modified Q
(SARSA): e = gamma lambda e + eta grad Q(x_t, a_t); the next action chosen;
delta = r + gamma Q(x_{t+1}, a_{t+1}) - Q(x_t, a_t) (no bootstrap at a terminal step);
w += delta e; the next gradient at the new weights.  The world is the library's compiled
CartPole-v1 twin (:mod:`sarsalab.envs.classic`, equal to Gymnasium step for step, its
500-step limit a truncation that bootstraps); the draws come from the library's streams
(:mod:`sarsalab._rng`: the world's for the starts, the agent's for the weights and the
exploration).  "Solved": the training episodes' mean return over 100 episodes first at or
above 475 (:func:`sarsalab.agents.solved_at`), counted in environment steps.

The thesis's own network (one sigmoid network per action, sigmoid outputs) is not run
here: docs/gym_classic.md's table has the library's runs of it (``modified-mlp``).
``--table`` prints :func:`table` of the summary.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np
from numba import njit

from sarsalab import _rng
from sarsalab.envs.classic import CARTPOLE_INDEX, twin_observe, twin_reset, twin_step
from sarsalab.io import write_json

OUT = Path(__file__).resolve().parents[1] / "results" / "mlp-probe.json"
STEPS = 200_000
LIMIT = 500
GAMMA = 0.99
#: name -> (hidden units, eta, lambda, epsilon, tanh hidden, linear output, output bias)
CONFIGS = {
    "tanh-16-linear eps 0.02": (16, 0.003, 0.8, 0.02, True, True, 0.0),
    "tanh-16-linear eps 0.05": (16, 0.003, 0.8, 0.05, True, True, 0.0),
    "tanh-32-linear eps 0.05": (32, 0.003, 0.8, 0.05, True, True, 0.0),
    "sigmoid-16-linear eps 0.05": (16, 0.01, 0.8, 0.05, False, True, 0.0),
    "tanh-16-linear eps 0, optimistic": (16, 0.01, 0.8, 0.0, True, True, 100.0),
    "tanh-16-sigmoid-out eps 0.05": (16, 0.3, 0.8, 0.05, True, False, 0.0),
}


@njit(cache=True)
def _forward(w1, w2, x, h, q, tanh_hidden, linear_out):
    n_hid, n_in = w1.shape[0], w1.shape[1]
    for j in range(n_hid):
        z = 0.0
        for i in range(n_in):
            z += w1[j, i] * x[i]
        h[j] = math.tanh(z) if tanh_hidden else 1.0 / (1.0 + math.exp(-z))
    h[n_hid] = 1.0
    for k in range(2):
        z = 0.0
        for j in range(n_hid + 1):
            z += w2[k, j] * h[j]
        q[k] = z if linear_out else 1.0 / (1.0 + math.exp(-z))


@njit(cache=True)
def _choose(q, eps, rng):
    a = 0 if q[0] > q[1] else 1
    if q[0] == q[1]:
        a = _rng.randint(rng, 2)
    if eps > 0.0 and _rng.uniform(rng) < eps:
        a = _rng.randint(rng, 2)
    return a


@njit(cache=True)
def _run(world, agent, steps, n_hid, eta, lam, eps, tanh_hidden, linear_out, bias, lengths):
    n_in = 5  # four scaled inputs and a bias input
    w1 = np.zeros((n_hid, n_in))
    span = 0.5 / math.sqrt(n_in)
    for j in range(n_hid):
        for i in range(n_in):
            w1[j, i] = span * (2.0 * _rng.uniform(agent) - 1.0)
    w2 = np.zeros((2, n_hid + 1))
    w2[:, n_hid] = bias
    e1, e2 = np.zeros_like(w1), np.zeros_like(w2)
    state, obs = np.zeros(4), np.zeros(4)
    x, h, q = np.zeros(n_in), np.zeros(n_hid + 1), np.zeros(2)
    scale = np.array([2.4, 3.0, 0.21, 3.5])
    reward = 1.0 if linear_out else 0.01
    decay = GAMMA * lam
    total, n_ep = 0, 0
    while total < steps and n_ep < lengths.shape[0]:
        twin_reset(CARTPOLE_INDEX, state, world)
        twin_observe(CARTPOLE_INDEX, state, obs)
        e1[:] = 0.0
        e2[:] = 0.0
        for i in range(4):
            x[i] = obs[i] / scale[i]
        x[4] = 1.0
        _forward(w1, w2, x, h, q, tanh_hidden, linear_out)
        a = _choose(q, eps, agent)
        t = 0
        while True:
            d_out = 1.0 if linear_out else q[a] * (1.0 - q[a])
            e1 *= decay
            e2 *= decay
            for j in range(n_hid + 1):
                e2[a, j] += eta * d_out * h[j]
            for j in range(n_hid):
                dh = 1.0 - h[j] * h[j] if tanh_hidden else h[j] * (1.0 - h[j])
                c = eta * d_out * w2[a, j] * dh
                for i in range(n_in):
                    e1[j, i] += c * x[i]
            q_sel = q[a]
            _, terminated = twin_step(CARTPOLE_INDEX, state, a, obs)
            t += 1
            total += 1
            truncated = t >= LIMIT
            if terminated:
                delta = reward - q_sel
            else:
                for i in range(4):
                    x[i] = obs[i] / scale[i]
                _forward(w1, w2, x, h, q, tanh_hidden, linear_out)
                a = _choose(q, eps, agent)
                delta = reward + GAMMA * q[a] - q_sel
            if not math.isfinite(delta):
                return n_ep, True
            w1 += delta * e1
            w2 += delta * e2
            if terminated or truncated or total >= steps:
                break
            _forward(w1, w2, x, h, q, tanh_hidden, linear_out)  # the next gradient's weights
        lengths[n_ep] = t
        n_ep += 1
    return n_ep, False


def run(config: tuple, seed: int) -> dict:
    from sarsalab.agents import solved_at

    n_hid, eta, lam, eps, tanh_hidden, linear_out, bias = config
    world = _rng.make_stream(seed, _rng.WORLD)
    agent = _rng.make_stream(seed, _rng.AGENT)
    lengths = np.zeros(STEPS // 8, dtype=np.int64)
    n, diverged = _run(world, agent, STEPS, n_hid, eta, lam, eps, tanh_hidden, linear_out,
                       bias, lengths)  # fmt: skip
    lengths = lengths[:n]
    at = None if diverged else solved_at([float(x) for x in lengths], 475.0)
    return {"seed": seed, "episodes": int(n), "diverged": bool(diverged),
            "solved_after_steps": None if at is None else int(lengths[:at].sum()),
            "last_100_mean": float(lengths[-100:].mean()) if n else 0.0}  # fmt: skip


#: the search (on seeds the table never uses): tanh hidden units and linear outputs, by
#: hidden units, eta, lambda and epsilon; the pick is the most seeds solved, then the
#: lowest median steps to solved
SEARCH = [(n_hid, eta, lam, eps, True, True, 0.0) for n_hid in (32, 64)
          for eta in (0.001, 0.003) for lam in (0.7, 0.9) for eps in (0.03, 0.05)]  # fmt: skip
SEARCH_SEEDS = range(100, 106)


def search() -> tuple[list[dict], tuple]:
    """Every setting of :data:`SEARCH` on :data:`SEARCH_SEEDS`, and the pick."""
    rows = []
    for config in SEARCH:
        done = [r["solved_after_steps"] for r in (run(config, s) for s in SEARCH_SEEDS)]
        done = sorted(x for x in done if x is not None)
        rows.append({"config": list(config), "solved": len(done), "steps": done})
    best = min(rows, key=lambda r: (-r["solved"], np.median(r["steps"]) if r["steps"] else 1e18))
    return rows, tuple(best["config"])


def collect(seeds: int) -> dict:
    searched, pick = search()
    configs = dict(CONFIGS)
    n_hid, eta, lam, eps = pick[:4]
    configs[f"search's pick: tanh-{n_hid} eta {eta} lam {lam} eps {eps}"] = pick
    rows = []
    for name, config in configs.items():
        t0 = time.perf_counter()
        per_seed = [run(config, seed) for seed in range(seeds)]
        rows.append({"config": name, "hidden": config[0], "eta": config[1],
                     "lam": config[2], "epsilon": config[3], "tanh_hidden": config[4],
                     "linear_output": config[5], "output_bias": config[6],
                     "seeds": per_seed, "seconds": time.perf_counter() - t0})  # fmt: skip
    return {"command": "python docs/scripts/mlp_probe.py", "steps": STEPS, "gamma": GAMMA,
            "machine": f"{platform.machine()}, {platform.python_version()}",
            "date": time.strftime("%Y-%m-%d"), "rows": rows,
            "search": {"seeds": list(SEARCH_SEEDS), "rows": searched,
                       "pick": list(pick)}}  # fmt: skip


def table(summary: dict) -> str:
    """One line a configuration: the seeds solved within the budget, the steps to solved
    of those that did, and the mean return of the last 100 training episodes."""
    head = f"{'network':<48} {'solved':>7}  {'steps to solved (solved seeds)':<40} last 100"
    lines = [head, "-" * len(head)]
    for row in summary["rows"]:
        seeds = row["seeds"]
        done = [s["solved_after_steps"] for s in seeds if s["solved_after_steps"] is not None]
        steps = ", ".join(f"{x:,}" for x in sorted(done)) or "-"
        last = np.mean([s["last_100_mean"] for s in seeds])
        lines.append(f"{row['config']:<48} {len(done):>3}/{len(seeds):<3}  {steps:<40} "
                     f"{last:8.1f}")  # fmt: skip
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--table", action="store_true")
    args = ap.parse_args()
    if args.table:
        print(table(json.loads(Path(args.out).read_text())))
        return 0
    summary = collect(args.seeds)
    write_json(args.out, summary)  # atomically
    print(table(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
