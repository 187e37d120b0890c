"""``sarsalab bench racetrack|robot|gym``: agent steps per second, compiled vs plain Python.

A step is everything a training run does per step: the environment step (slip, path,
restart), the action selection (Boltzmann over 9 actions) and the update (TD error, table
and eligibility buffer).  Each rule trains from scratch on the large track with
lambda = 0.75 for a fixed number of trials, on one core, after a warm-up run that loads the
compiled kernels; steps per second = steps taken / wall time, the best of ``repeats``
identical runs (the usual way to time code on a machine that does other things too).  The
plain-Python reference (:func:`sarsalab.reference.racetrack.py_modified_q_steps`) does the same work
for Modified Q, timed once.  ``gym`` (:func:`bench_gym`) times the step-wise agent on
mountain car fused with the compiled twin, step by step over the twin and over Gymnasium,
beside a plain-NumPy twin of agent and car (:mod:`sarsalab.reference.agent`).
"""

from __future__ import annotations

import platform
import time
from functools import partial

import numpy as np

from sarsalab.envs.racetrack import load_track
from sarsalab.learners.tabular import train
from sarsalab.rules import ALL_METHODS


def _best_rate(label: str, run, repeats: int) -> dict:
    """Time ``run()`` (which returns the steps it took) ``repeats`` times; keep the best."""
    dt = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        steps = int(run())
        dt = min(dt, time.perf_counter() - t0)
    return {"method": label, "steps": steps, "seconds": dt, "steps_per_second": steps / dt}


def _machine() -> str:
    return f"{platform.processor() or platform.machine()}, Python {platform.python_version()}"


def _rate_table(head: str, rows: list[dict], ratio: str, width: int = 26) -> str:
    lines = [head, "", f"{'method':<{width}}{'steps':>12}{'seconds':>10}{'steps/s':>14}"]
    for r in rows:
        lines.append(
            f"{r['method']:<{width}}{r['steps']:>12,}{r['seconds']:>10.3f}"
            f"{r['steps_per_second']:>14,.0f}"
        )
    return "\n".join([*lines, "", ratio])


def bench_racetrack(
    n_trials: int = 100, python_steps: int = 100_000, lam: float = 0.75, repeats: int = 3
) -> dict:
    """Measure every method's compiled steps/s and the Python reference's, in one run."""
    track = load_track("large")
    rows = []
    for rule in ALL_METHODS:
        train("small", rule, lam=lam, n_trials=1, seed=0)  # warm-up: load the kernels
        rows.append(
            _best_rate(
                rule,
                lambda rule=rule: train(
                    track, rule, lam=lam, n_trials=n_trials, seed=0
                ).steps.sum(),
                repeats,
            )
        )
    from sarsalab.reference.racetrack import py_modified_q_steps

    t0 = time.perf_counter()
    done = py_modified_q_steps(track, python_steps, seed=0, lam=lam)
    dt = time.perf_counter() - t0
    py_rate = done / dt
    modified = next(r for r in rows if r["method"] == "modified")
    return {
        "track": "large",
        "lambda": lam,
        "trials_per_method": n_trials,
        "repeats": repeats,
        "machine": _machine(),
        "methods": rows,
        "python_reference": {
            "method": "modified (plain Python)",
            "steps": done,
            "seconds": dt,
            "steps_per_second": py_rate,
        },
        "speedup_modified_vs_python": modified["steps_per_second"] / py_rate,
    }


def format_bench(b: dict) -> str:
    return _rate_table(
        f"race track bench: large track, lambda = {b['lambda']}, {b['trials_per_method']} "
        f"trials from scratch per method, best of {b['repeats']}, one core ({b['machine']})",
        [*b["methods"], b["python_reference"]],
        f"modified, compiled / plain Python: {b['speedup_modified_vs_python']:,.0f} x",
    )


# --------------------------------------------------------------------------------------------
# the robot (chapters 3-4)


def _q_ahc_steps(n_trials: int, fn) -> int:
    steps, _ = fn(n_trials=n_trials)
    return steps


def bench_robot(
    n_trials: int = 2_000, numpy_steps: int = 20_000, repeats: int = 3, crash: str | None = None
) -> dict:
    """Agent steps per second of the compiled robot learners (on-line Modified Q and
    backward replay, six 26-3-1 networks, one core) beside the plain-NumPy on-line step
    (the twin the tests check the compiled learner against), in worlds with the crash test
    ``crash`` (None: the default; `forward` measures the same work as releases before
    issue 12)."""
    from sarsalab.envs.robot import RobotWorld
    from sarsalab.learners.connectionist import MLPParams, train_robot

    world = RobotWorld() if crash is None else RobotWorld(crash=crash)
    rows = []
    for label, params in (
        ("on-line modified", MLPParams(rule="modified", method="online")),
        ("on-line q-lambda", MLPParams(rule="q-lambda", method="online")),
        ("on-line modified, corrected", MLPParams(rule="modified", corrected=True)),
        ("replay modified", MLPParams(rule="modified", method="replay")),
    ):
        train_robot(world, params, n_trials=2, seed=0)  # warm-up: load the kernels
        dt = float("inf")
        for _ in range(repeats):
            t0 = time.perf_counter()
            res = train_robot(world, params, n_trials=n_trials, seed=0)
            dt = min(dt, time.perf_counter() - t0)
        steps = int(res.steps.sum())
        rows.append(
            {"method": label, "steps": steps, "seconds": dt, "steps_per_second": steps / dt}
        )
    # chapter 5: steering-task Q-AHC (3 elements: 9 networks, Gaussian actions)
    from sarsalab.learners.actor_critic import bench_steps_q_ahc

    bench_steps_q_ahc(n_trials=2, crash=world.crash)  # warm-up
    rows.append(
        _best_rate(
            "steering q-ahc (3 elements)",
            lambda: _q_ahc_steps(n_trials, partial(bench_steps_q_ahc, crash=world.crash)),
            repeats,
        )
    )  # fmt: skip
    # the plain-NumPy twin of the same run (reference.mlp.numpy_online_train: sensing,
    # coding, six networks, selection, TD error, traces and weights in NumPy), over as many
    # of the same first trials as make about `numpy_steps` steps
    from sarsalab.reference.mlp import numpy_online_train

    first = rows[0]["steps"] / n_trials
    n_np = max(1, round(numpy_steps / first))
    params = MLPParams(rule="modified", method="online")
    numpy_online_train(world, params, n_trials=1, seed=0)  # warm-up
    t0 = time.perf_counter()
    done = int(np.sum(numpy_online_train(world, params, n_trials=n_np, seed=0)["steps"]))
    dt = time.perf_counter() - t0
    np_rate = done / dt
    online = rows[0]
    return {
        "world": f"training rooms (40 x 40, 4 obstacles), crash test {world.crash}",
        "networks": f"6 x 26-{params.hidden}-1, eta {params.eta:g}, lambda {params.lam:g}, "
        f"gamma {params.gamma:g}",
        "trials_per_method": n_trials,
        "repeats": repeats,
        "machine": _machine(),
        "methods": rows,
        "numpy_reference": {
            "method": "on-line modified (plain NumPy)",
            "steps": done,
            "seconds": dt,
            "steps_per_second": np_rate,
        },
        "speedup_online_vs_numpy": online["steps_per_second"] / np_rate,
    }


def format_bench_robot(b: dict) -> str:
    return _rate_table(
        f"robot bench: {b['world']}; {b['networks']}; {b['trials_per_method']} trials from "
        f"scratch per method, best of {b['repeats']}, one core ({b['machine']})",
        [*b["methods"], b["numpy_reference"]],
        f"on-line modified, compiled / plain NumPy: {b['speedup_online_vs_numpy']:,.0f} x",
        width=32,
    )


# --------------------------------------------------------------------------------------------
# the step-wise agent on mountain car (issue 13 §5): fused, step-wise, Gymnasium

_GYM_ID = "MountainCar-v0"


def _gym_agent(seed: int):
    from sarsalab.agents import Agent, Tiles

    return Agent(3, Tiles(8, (8, 8), (-1.2, -0.07), (0.6, 0.07), hashed_size=4096),
                 rule="modified", trace="replacing", eta=0.5 / 8, lam=0.9, gamma=1.0,
                 epsilon=0.0, seed=seed)  # fmt: skip


def _stepwise_twin(agent, episodes: int, seed: int) -> int:
    """The agent one step at a time from Python over the twin's compiled kernels."""
    from sarsalab import _rng
    from sarsalab.envs.classic import TWINS

    twin = TWINS[_GYM_ID]
    reset, observe, step, limit = twin.reset, twin.observe, twin.step, twin.max_episode_steps
    state, obs = twin.new_state(), twin.new_obs()
    rng = _rng.make_stream(seed, _rng.WORLD)
    total = 0
    for _ in range(episodes):
        reset(state, rng)
        observe(state, obs)
        a = agent.begin(obs)
        t = 0
        while True:
            r, term = step(state, a, obs)
            t += 1
            trunc = t >= limit
            a = agent.step(r, obs, term, trunc)
            if term or trunc:
                break
        total += t
    return total


def _stepwise_gym(env, agent, episodes: int, seed: int, record: list) -> int:
    """The agent one step at a time over Gymnasium's env (TimeLimit and checks included),
    each episode from the twin's start state (so the same episodes as the fused run);
    ``record`` gets each episode's ``(start, actions)``."""
    from sarsalab import _rng
    from sarsalab.envs.classic import TWINS

    twin = TWINS[_GYM_ID]
    state, obs = twin.new_state(), twin.new_obs()
    rng = _rng.make_stream(seed, _rng.WORLD)
    record.clear()
    total = 0
    for _ in range(episodes):
        env.reset()
        twin.reset(state, rng)
        env.unwrapped.state = state.copy()
        twin.observe(state, obs)
        a = agent.begin(obs)
        actions = []
        while True:
            actions.append(a)
            gobs, r, term, trunc, _ = env.step(a)
            a = agent.step(r, gobs, term, trunc)
            if term or trunc:
                break
        record.append((state.copy(), actions))
        total += len(actions)
    return total


def _gym_steps_alone(env, record: list) -> int:
    """Gymnasium's ``env.step`` alone over the recorded episodes (same starts, same
    actions)."""
    total = 0
    for start, actions in record:
        env.reset()
        env.unwrapped.state = start.copy()
        for a in actions:
            env.step(a)
        total += len(actions)
    return total


#: the table-size rows of `bench gym` (issue 26 item 5): the step-wise agent's cost must not
#: grow with its hashed table, which must hold every tile a larger problem visits
TABLE_SIZES = (4096, 2**20)
#: their box: 7 dimensions, the robot's raw sensors' count, in 6 tiles each
_TABLE_DIMS, _TABLE_TILES, _TABLE_EPISODE = 7, 6, 200


def _table_agent(size: int, seed: int):
    from sarsalab.agents import Agent, Tiles

    box = (0.0,) * _TABLE_DIMS, (1.0,) * _TABLE_DIMS
    return Agent(6, Tiles(8, (_TABLE_TILES,) * _TABLE_DIMS, *box, hashed_size=size),
                 rule="modified", trace="replacing", eta=0.5 / 8, lam=0.9, epsilon=0.01,
                 seed=seed)  # fmt: skip


def _walk(steps: int, seed: int) -> np.ndarray:
    """``steps`` observations of a random walk reflected into the unit box (made before the
    clock starts, so the rows time the agent alone)."""
    x = np.cumsum(np.random.default_rng(seed).normal(0.0, 0.05, (steps, _TABLE_DIMS)), axis=0)
    return np.abs(x % 2.0 - 1.0)


def _stepwise_walk(agent, obs: np.ndarray) -> int:
    """The agent over ``obs`` in episodes of 200 steps (reward -1, each ended by its time
    limit, so every episode's end clears the traces); returns the steps taken."""
    total = 0
    for lo in range(0, len(obs), _TABLE_EPISODE):
        end = min(lo + _TABLE_EPISODE, len(obs))
        agent.begin(obs[lo])  # the walk ignores the actions: the same work for each size
        for t in range(lo + 1, end):
            agent.step(-1.0, obs[t], False, t + 1 == end)
            total += 1
    return total


#: the actor-critic rows of `bench gym` (issue 26 item 2): chapter 5's AHC over tiles
_AC_ID = "MountainCarContinuous-v0"
_AC_OPTIONS = {"learner": "ahc", "eta": 0.1 / 8, "eta_actor": 0.1 / 8, "lam": 0.9,
               "gamma": 1.0, "initial_value": 90.0}  # fmt: skip


def _ac_agent(seed: int):
    from sarsalab.agents import LinearACAgent, Tiles
    from sarsalab.reference.agent import HIGH, LOW  # the car's box, the same for both cars

    feats = Tiles(8, (8, 8), LOW, HIGH, hashed_size=4096)
    return LinearACAgent([-1.0], [1.0], feats, seed=seed, **_AC_OPTIONS)


def _py_ac_agent(seed: int):
    from sarsalab.reference.agent import HIGH, IHT, LOW, tiles
    from sarsalab.reference.linear_ac import PyLinearAC

    iht = IHT(4096)
    scale = [8 / (h - lo) for lo, h in zip(LOW, HIGH, strict=True)]

    def features(obs):
        idx = tiles(iht, 8, [(x - lo) * k for x, lo, k in zip(obs, LOW, scale, strict=True)])
        return idx, [1.0] * len(idx)

    return PyLinearAC([-1.0], [1.0], 4096, 8, features, seed=seed, **_AC_OPTIONS)


def _ac_episodes(env, agent, steps: int, seed: int) -> list[int]:
    """Whole episodes of the compiled agent on ``env`` until ``steps`` steps: the lengths
    (as :func:`sarsalab.reference.linear_ac.py_ahc_episodes` runs the twin)."""
    lengths, total, first = [], 0, True
    while total < steps:
        obs, _ = env.reset(seed=seed if first else None)
        first = False
        a = agent.begin(obs)
        t = 0
        while True:
            obs, r, term, trunc, _ = env.step(a)
            t += 1
            a = agent.step(r, obs, term, trunc)
            if term or trunc:
                break
        lengths.append(t)
        total += t
    return lengths


def _best_of(label: str, setup, run, repeats: int) -> dict:
    """Time ``run(setup())`` (which returns the steps it took) ``repeats`` times, the setup
    (a fresh agent) untimed; keep the best."""
    dt = float("inf")
    for _ in range(repeats):
        x = setup()
        t0 = time.perf_counter()
        steps = int(run(x))
        dt = min(dt, time.perf_counter() - t0)
    return {"method": label, "steps": steps, "seconds": dt, "steps_per_second": steps / dt}


def bench_gym(
    steps: int = 50_000, numpy_steps: int = 10_000, repeats: int = 3, seed: int = 0
) -> dict:
    """Agent steps per second of SARSA(lambda) (rule "modified", replacing traces, 8 tilings
    of 8 x 8 hashed into 4096, eta 0.5/8, lambda 0.9, epsilon 0) on MountainCar-v0, from
    scratch over the first episodes that make at least ``steps`` steps, four ways: fused
    with the compiled twin (:func:`sarsalab.agents.fused.fit_twin`), step-wise over the
    twin (a Python loop calling the twin's kernels and ``Agent.step``), step-wise over
    Gymnasium's env (its start states the twin's, so the same episodes), and Gymnasium's
    ``env.step`` alone on the same actions; beside the plain-NumPy twin of agent and car
    (:func:`sarsalab.reference.agent.py_sarsa_mountain_car`, about ``numpy_steps``
    steps, timed once).  Compilation is excluded (a warm-up run first); best of
    ``repeats``."""
    import gymnasium as gym

    from sarsalab.agents.fused import fit_twin
    from sarsalab.reference.agent import py_sarsa_mountain_car

    # warm-up (compiles the agent's kernels and the fused loop) and the number of episodes:
    # the first ones whose lengths sum to at least `steps`
    fit_twin(_GYM_ID, _gym_agent(seed), episodes=1, seed=seed)
    _stepwise_twin(_gym_agent(seed), 1, seed)
    episodes = max(1, steps // 200)
    while True:
        cum = np.cumsum(fit_twin(_GYM_ID, _gym_agent(seed), episodes=episodes, seed=seed).lengths)
        if cum[-1] >= steps:
            episodes = int(np.searchsorted(cum, steps)) + 1
            break
        episodes *= 2
    env = gym.make(_GYM_ID)
    record: list = []
    _stepwise_gym(env, _gym_agent(seed), 1, seed, record)  # warm-up
    fresh = partial(_gym_agent, seed)
    rows = [
        _best_of("fused, twin", fresh,
                 lambda ag: sum(fit_twin(_GYM_ID, ag, episodes=episodes, seed=seed).lengths),
                 repeats),
        _best_of("step-wise, twin", fresh, lambda ag: _stepwise_twin(ag, episodes, seed),
                 repeats),
        _best_of("step-wise, Gymnasium", fresh,
                 lambda ag: _stepwise_gym(env, ag, episodes, seed, record), repeats),
        _best_of("Gymnasium env.step alone", lambda: record,
                 lambda rec: _gym_steps_alone(env, rec), repeats),
    ]  # fmt: skip
    env.close()
    py_sarsa_mountain_car(1, seed=seed)  # warm-up
    t0 = time.perf_counter()
    done = py_sarsa_mountain_car(numpy_steps, seed=seed)["steps"]
    dt = time.perf_counter() - t0
    np_rate = done / dt
    fused, twin, gym_, alone = (r["steps_per_second"] for r in rows)
    walk = _walk(steps, seed)
    _stepwise_walk(_table_agent(TABLE_SIZES[0], seed), walk[: 2 * _TABLE_EPISODE])  # warm-up
    tables = [
        _best_of(f"step-wise, {_TABLE_DIMS} dims, {size:,} entries",
                 partial(_table_agent, size, seed), partial(_stepwise_walk, obs=walk), repeats)
        for size in TABLE_SIZES
    ]  # fmt: skip
    # chapter 5's AHC over tiles through Gymnasium, beside its plain-Python twin
    ac_env = gym.make(_AC_ID)
    _ac_episodes(ac_env, _ac_agent(seed), 1, seed)  # warm-up
    ac_lengths: list = []

    def ac_run(agent):
        ac_lengths[:] = _ac_episodes(ac_env, agent, steps, seed)
        return sum(ac_lengths)

    ac_row = _best_of("step-wise, Gymnasium", partial(_ac_agent, seed), ac_run, repeats)
    from sarsalab.reference.linear_ac import py_ahc_episodes

    t0 = time.perf_counter()
    py = py_ahc_episodes(ac_env, _py_ac_agent(seed), numpy_steps, seed)
    py_row = {"method": "agent (plain Python), Gymnasium", "steps": py["steps"],
              "seconds": time.perf_counter() - t0}  # fmt: skip
    py_row["steps_per_second"] = py_row["steps"] / py_row["seconds"]
    ac_env.close()
    actor_critic = {
        "env": f"{_AC_ID} (999-step limit)",
        "agent": "AHC over 8 tilings of 8 x 8 hashed into 4096 (LinearACAgent), eta 0.1/8 "
        "(critic and actor), lambda 0.9, gamma 1, critic start 90",
        "methods": [ac_row],
        "reference": py_row,
        # the twin's episodes are the agent's first ones, step for step
        "same_work": py["lengths"] == ac_lengths[: len(py["lengths"])],
        "speedup_vs_reference": ac_row["steps_per_second"] / py_row["steps_per_second"],
    }
    return {
        "actor_critic": actor_critic,
        "env": f"{_GYM_ID} (200-step limit)",
        "agent": "SARSA(lambda), replacing traces, 8 tilings of 8 x 8 hashed into 4096, "
        "eta 0.5/8, lambda 0.9, epsilon 0",
        "episodes": episodes,
        "repeats": repeats,
        "machine": _machine(),
        "methods": rows,
        "numpy_reference": {
            "method": "agent + car (plain NumPy)",
            "steps": done,
            "seconds": dt,
            "steps_per_second": np_rate,
        },
        "same_work": len({r["steps"] for r in rows}) == 1,
        "speedup_fused_vs_numpy": fused / np_rate,
        "speedup_fused_vs_stepwise_twin": fused / twin,
        "speedup_fused_vs_stepwise_gym": fused / gym_,
        "speedup_stepwise_gym_vs_numpy": gym_ / np_rate,
        "gym_step_share": gym_ / alone,
        "table_agent": f"SARSA(lambda), replacing traces, 8 tilings of {_TABLE_TILES} tiles "
        f"in each of {_TABLE_DIMS} dimensions, eta 0.5/8, lambda 0.9, epsilon 0.01, over a "
        f"random walk in the unit box, episodes of {_TABLE_EPISODE} steps",
        "table_sizes": tables,
        "small_over_large_table": tables[0]["steps_per_second"] / tables[-1]["steps_per_second"],
    }


def format_bench_gym(b: dict) -> str:
    ratios = [
        f"fused / plain NumPy: {b['speedup_fused_vs_numpy']:,.0f} x",
        f"fused / step-wise over the twin: {b['speedup_fused_vs_stepwise_twin']:,.1f} x",
        f"fused / step-wise over Gymnasium: {b['speedup_fused_vs_stepwise_gym']:,.1f} x",
        f"step-wise over Gymnasium / plain NumPy: {b['speedup_stepwise_gym_vs_numpy']:,.1f} x",
        f"Gymnasium's env.step, share of the step-wise Gymnasium run's time: "
        f"{b['gym_step_share']:.0%}",
    ]
    main = _rate_table(
        f"gym bench: {b['env']}; {b['agent']}; the first {b['episodes']} episodes from scratch "
        f"per method, best of {b['repeats']}, one core ({b['machine']})",
        [*b["methods"], b["numpy_reference"]],
        "\n".join(ratios),
        width=30,
    )
    small, large = b["table_sizes"][0], b["table_sizes"][-1]
    sizes = _rate_table(
        f"the hashed table's size: {b['table_agent']}",
        b["table_sizes"],
        f"{small['method']} / {large['method'].split(', ')[-1]}: "
        f"{b['small_over_large_table']:.2f} x",
        width=38,
    )
    ac = b["actor_critic"]
    ac_table = _rate_table(
        f"chapter 5's learner over tiles: {ac['env']}; {ac['agent']}",
        [*ac["methods"], ac["reference"]],
        f"compiled / plain Python: {ac['speedup_vs_reference']:,.1f} x (the same episodes: "
        f"{ac['same_work']})",
        width=38,
    )
    return main + "\n\n" + sizes + "\n\n" + ac_table
