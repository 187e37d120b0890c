"""Golden hashes: the sha256 of every array the learners, evaluations and trajectories
return, recorded before the architecture change of issue 11 and kept as a test
(``test_golden.py``), so that moving code can be shown to change no number.

Each case is a small deterministic job (300 trials at seeds 0 and 1) whose result is
reduced to ``{name: hash}``; an array hashes its dtype, shape and bytes (so
``array_equal`` to the bit, not ``allclose``), a scalar its ``repr``.  The file
``tests/data/golden.json`` holds every case's hashes::

    python tests/golden.py            # check every case, print the ones that differ
    python tests/golden.py --write    # record them anew (only when a number is meant to change)

The proximity crash test's cases were added with issue 12, their hashes computed with the
code as it was before issue 11 (``git worktree add /tmp/before 3ea338d``, then
``PYTHONPATH=/tmp/before/src python tests/golden.py --write proximity``), so they too
show that nothing changed.

Issue 23 made an evaluation's mean payoff the exact mean rounded once
(:func:`sarsalab.criteria.mean`) instead of NumPy's pairwise float sum: the scalar
``eval.*.payoff`` of ten evaluations moved by one unit in the last place (for example
0.3065105461304665 -> 0.30651054613046647) and only those were recorded anew
(``--write robot.eval ac.eval.q-ahc ac.eval.grouped-q-ahc``, after ``DIFFERS`` had listed no
other field); every array is as before.

Run keys are covered too: the sha256 of the sorted configuration keys of every experiment
at both scales, so that stored runs in an existing store still report.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np

GOLDEN = Path(__file__).parent / "data" / "golden.json"
TRIALS = 300
#: the crash test every case was recorded with (the default before issue 12 chose 'rays')
LEGACY_CRASH = "forward"
#: the angle coding every case was recorded with (the default before issue 12 chose 'literal')
LEGACY_ANGLE = "clamped"
#: the crash radius every case was recorded with (A.2's 1 unit; issue 24 chose 0.5)
LEGACY_RADIUS = 1.0
LEGACY_WORLD = {"crash": LEGACY_CRASH, "angle_coding": LEGACY_ANGLE, "crash_radius": LEGACY_RADIUS}
SEEDS = (0, 1)

ROBOT_RULES = (
    "one-step", "standard", "fixed", "modified", "summation", "fixed-summation", "q-lambda",
    "summation-q-lambda",
)  # fmt: skip
REPLAY_RULES = ("standard", "q-lambda", "modified")
TABULAR_RULES = (*ROBOT_RULES, "rtdp")
AC_LEARNERS = (
    "ahc", "srv", "q-ahc", "vector-ahc", "separate-q-ahc", "combined-q-ahc", "grouped-q-ahc"
)  # fmt: skip


def digest(value) -> str:
    """sha256 of an array's dtype, shape and bytes, or of a scalar's repr."""
    h = hashlib.sha256()
    if isinstance(value, np.ndarray):
        a = np.ascontiguousarray(value)
        h.update(a.dtype.str.encode())
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())
    else:
        if isinstance(value, (np.floating, np.integer, np.bool_)):
            value = value.item()
        h.update(repr(value).encode())
    return h.hexdigest()[:32]


def _fields(obj, names) -> dict[str, str]:
    get = obj.get if isinstance(obj, dict) else (lambda n: getattr(obj, n))
    return {n: digest(get(n)) for n in names}


def _paths(tr: dict) -> dict[str, str]:
    out = {}
    for key in ("paths", "targets", "target_goals"):
        for i, a in enumerate(tr.get(key, [])):
            out[f"{key}[{i}]"] = digest(a)
    out["outcomes"] = digest(tuple(tr["outcomes"]))
    out["steps"] = digest(tuple(tr["steps"]))
    for key in ("segments", "circles"):
        out[key] = digest(tr[key])
    out["goal"] = digest(tuple(tr["goal"]))
    return out


TRAIN_FIELDS = ("payoff", "steps", "outcome", "updates", "weights", "rooms", "status")
AC_FIELDS = (
    *TRAIN_FIELDS, "selected", "start_actions", "start_sigmas", "mean_actions", "restarts"
)  # fmt: skip
EVAL_FIELDS = ("payoff", "goal", "crash", "timeout", "payoffs", "lengths", "outcomes")


# ----------------------------------------------------------------------------------------
# the cases


def _robot_case(rule, method="online", corrected=False, damaged=False, seed=0, crash=LEGACY_CRASH):
    from sarsalab.envs.robot import RobotWorld
    from sarsalab.learners.connectionist import MLPParams, train_robot

    world = RobotWorld(
        damaged=damaged, crash=crash, angle_coding=LEGACY_ANGLE, crash_radius=LEGACY_RADIUS
    )
    params = MLPParams(rule=rule, method=method, corrected=corrected)
    return _fields(train_robot(world, params, n_trials=TRIALS, seed=seed), TRAIN_FIELDS)


def _robot_eval_case(seed):
    """evaluate_robot and trajectories (plain and catcher) of a 300-trial controller."""
    from sarsalab.envs.robot import RobotWorld
    from sarsalab.learners.connectionist import (
        MLPParams,
        evaluate_robot,
        train_robot,
        trajectories,
    )

    world = RobotWorld(crash=LEGACY_CRASH, angle_coding=LEGACY_ANGLE, crash_radius=LEGACY_RADIUS)
    params = MLPParams()
    w = train_robot(world, params, n_trials=TRIALS, seed=seed).weights
    out = {}
    for tag, kw in (("greedy", {}), ("boltzmann", {"temperature": 0.02}),
                    ("catcher", {"target_speed": 0.5, "max_steps": 500})):  # fmt: skip
        ev = evaluate_robot(world, w, params, n_rooms=60, seed=seed, **kw)
        out.update({f"eval.{tag}.{k}": v for k, v in _fields(ev, EVAL_FIELDS).items()})
        tr = trajectories(world, w, params, seed=seed, starts=3, **kw)
        out.update({f"traj.{tag}.{k}": v for k, v in _paths(tr).items()})
    room_world = RobotWorld(
        kind="file",
        room_file="u-trap",
        crash=LEGACY_CRASH,
        angle_coding=LEGACY_ANGLE,
        crash_radius=LEGACY_RADIUS,
    )
    tr = trajectories(room_world, w, params, seed=seed, starts=2)
    out.update({f"traj.u-trap.{k}": v for k, v in _paths(tr).items()})
    circles = RobotWorld(
        kind="circles", crash=LEGACY_CRASH, angle_coding=LEGACY_ANGLE, crash_radius=LEGACY_RADIUS
    )
    ev = evaluate_robot(circles, w, params, n_rooms=20, seed=seed)
    out.update({f"eval.circles.{k}": v for k, v in _fields(ev, EVAL_FIELDS).items()})
    return out


def _ac_case(learner, seed=0, crash=LEGACY_CRASH, **kw):
    from sarsalab.envs.robot import RobotWorld
    from sarsalab.learners.actor_critic import ACParams, train_ac

    params = ACParams(learner=learner, **kw)
    world = RobotWorld(
        task=params.task, crash=crash, angle_coding=LEGACY_ANGLE, crash_radius=LEGACY_RADIUS
    )
    return _fields(train_ac(world, params, n_trials=TRIALS, seed=seed), AC_FIELDS)


def _ac_eval_case(learner, seed):
    from sarsalab.envs.robot import RobotWorld
    from sarsalab.learners.actor_critic import ACParams, evaluate_ac, train_ac, trajectories_ac

    params = ACParams(learner=learner)
    world = RobotWorld(
        task=params.task, crash=LEGACY_CRASH, angle_coding=LEGACY_ANGLE, crash_radius=LEGACY_RADIUS
    )
    w = train_ac(world, params, n_trials=TRIALS, seed=seed).weights
    out = {}
    for tag, kw in (("greedy", {}), ("stochastic", {"stochastic": True, "temperature": 0.02}),
                    ("catcher", {"target_speed": 0.5, "max_steps": 500})):  # fmt: skip
        ev = evaluate_ac(world, w, params, n_rooms=60, seed=seed, **kw)
        out.update({f"eval.{tag}.{k}": v for k, v in _fields(ev, EVAL_FIELDS).items()})
        tr = trajectories_ac(world, w, params, seed=seed, starts=3, **kw)
        out.update({f"traj.{tag}.{k}": v for k, v in _paths(tr).items()})
    return out


def _tabular_case(rule, seed):
    from sarsalab.learners.tabular import evaluate_greedy, train

    res = train("small", rule, n_trials=TRIALS, seed=seed)
    out = _fields(res, ("steps", "q", "status", "truncated"))
    out["v"] = digest(res.v if res.v is not None else "none")
    out["visits"] = digest(res.visits if res.visits is not None else "none")
    ev = evaluate_greedy("small", res.q, n_trials=50, seed=seed)
    greedy = _fields(ev, ("steps", "capped", "path", "moves", "stuck_at_rest"))
    out.update({f"greedy.{k}": v for k, v in greedy.items()})
    return out


def _gym_case(seed):
    """Rollouts of both Gymnasium environments under a fixed action sequence."""
    import gymnasium

    import sarsalab.envs  # noqa: F401 (registers the ids)

    out = {}
    for name, kw, n_act in (
        ("robot", LEGACY_WORLD, 6),
        ("robot-jump", {"jump": True, **LEGACY_WORLD}, 7),
        ("racetrack", {"track": "small"}, 9),
    ):  # fmt: skip
        env = gymnasium.make(
            "sarsalab/Robot-v0" if name != "racetrack" else "sarsalab/RaceTrack-v0", **kw
        )
        rng = np.random.default_rng(seed)
        obs, _ = env.reset(seed=seed)
        rows, rewards, ends = [np.asarray(obs, dtype=np.float64)], [], []
        for _ in range(TRIALS):
            obs, r, term, trunc, _ = env.step(int(rng.integers(n_act)))
            rows.append(np.asarray(obs, dtype=np.float64))
            rewards.append(float(r))
            ends.append((bool(term), bool(trunc)))
            if term or trunc:
                obs, _ = env.reset()
                rows.append(np.asarray(obs, dtype=np.float64))
        out[f"{name}.obs"] = digest(np.array(rows))
        out[f"{name}.rewards"] = digest(np.array(rewards))
        out[f"{name}.ends"] = digest(tuple(ends))
    for task in ("steering", "vector"):
        env = gymnasium.make(
            "sarsalab/Robot-v0",
            task=task,
            crash=LEGACY_CRASH,
            angle_coding=LEGACY_ANGLE,
            crash_radius=LEGACY_RADIUS,
        )
        rng = np.random.default_rng(seed)
        obs, _ = env.reset(seed=seed)
        rows = [obs]
        for _ in range(TRIALS):
            action = rng.uniform(env.action_space.low, env.action_space.high)
            obs, r, term, trunc, _ = env.step(action)
            rows.append(np.append(obs, [r, term, trunc]))
            if term or trunc:
                obs, _ = env.reset()
        out[f"robot-{task}.rows"] = digest(np.array(rows[1:]))
    return out


def _run_keys_case():
    """The sorted run keys of every experiment at both named scales (seed 0; the robot's
    at both crash tests)."""
    from sarsalab.experiments import chapter2, chapter4, chapter5
    from sarsalab.experiments.store import config_key

    out = {}
    for mod in (chapter2, chapter4, chapter5):
        for eid in mod.EXPERIMENTS:
            exp = mod.get_experiment(eid)
            for scale in ("paper", "quick"):
                if mod is chapter2:
                    runs, epochs = mod.resolve_scale(scale)
                    cfgs = mod.experiment_configs(exp, base_seed=0, runs=runs, epochs=epochs)
                    keys = sorted(config_key(c) for cs in cfgs.values() for c in cs)
                    out[f"{eid}.{scale}"] = digest(tuple(keys))
                    continue
                runs, trials = mod.resolve_scale(scale)
                for crash in ("forward", "proximity"):
                    cfgs = mod.experiment_configs(
                        exp,
                        base_seed=0,
                        runs=runs,
                        trials=trials,
                        crash=crash,
                        angle_coding=LEGACY_ANGLE,
                        crash_radius=LEGACY_RADIUS,
                    )
                    keys = sorted(config_key(c) for cs in cfgs.values() for c in cs)
                    out[f"{eid}.{scale}.{crash}"] = digest(tuple(keys))
    return out


def cases() -> dict:
    """Case name -> a function of no arguments returning ``{name: hash}``."""
    c = {}
    for seed in SEEDS:
        for rule in ROBOT_RULES:
            c[f"robot.online.{rule}.s{seed}"] = (_robot_case, (rule,), {"seed": seed})
        for rule in REPLAY_RULES:
            c[f"robot.replay.{rule}.s{seed}"] = (_robot_case, (rule, "replay"), {"seed": seed})
        for rule in ("modified", "q-lambda"):
            c[f"robot.corrected.{rule}.s{seed}"] = (
                _robot_case, (rule,), {"corrected": True, "seed": seed},
            )  # fmt: skip
        for rule, method in (("modified", "online"), ("q-lambda", "replay")):
            c[f"robot.damaged.{method}.{rule}.s{seed}"] = (
                _robot_case, (rule, method), {"damaged": True, "seed": seed},
            )  # fmt: skip
        c[f"robot.eval.s{seed}"] = (_robot_eval_case, (seed,), {})
        for rule in ("modified", "q-lambda"):  # the proximity crash test (recorded later)
            c[f"robot.proximity.{rule}.s{seed}"] = (
                _robot_case, (rule,), {"crash": "proximity", "seed": seed},
            )  # fmt: skip
        for learner in AC_LEARNERS:
            c[f"ac.{learner}.s{seed}"] = (_ac_case, (learner,), {"seed": seed})
        for learner in ("q-ahc", "combined-q-ahc"):
            for remedy in ("spread", "partition", "restart"):
                kw = {remedy: True, "seed": seed}
                if remedy == "restart":
                    kw["restart_after"] = 60  # over 100 restarts in 300 trials
                c[f"ac.{learner}.{remedy}.s{seed}"] = (_ac_case, (learner,), kw)
        c[f"ac.eval.q-ahc.s{seed}"] = (_ac_eval_case, ("q-ahc", seed), {})
        c[f"ac.q-ahc.proximity.s{seed}"] = (
            _ac_case,
            ("q-ahc",),
            {"seed": seed, "crash": "proximity"},
        )
        c[f"ac.eval.grouped-q-ahc.s{seed}"] = (_ac_eval_case, ("grouped-q-ahc", seed), {})
        for rule in TABULAR_RULES:
            c[f"tabular.{rule}.s{seed}"] = (_tabular_case, (rule, seed), {})
        c[f"gym.s{seed}"] = (_gym_case, (seed,), {})
    c["run_keys"] = (_run_keys_case, (), {})
    return c


def compute(name: str) -> dict[str, str]:
    fn, args, kw = cases()[name]
    return fn(*args, **kw)


def main(argv: list[str]) -> int:
    write = "--write" in argv
    only = [a for a in argv if not a.startswith("--")]
    names = [n for n in cases() if not only or any(o in n for o in only)]
    stored = json.loads(GOLDEN.read_text()) if GOLDEN.exists() else {}
    bad = 0
    for n in names:
        got = compute(n)
        if write:
            stored[n] = got
        elif stored.get(n) != got:
            bad += 1
            want = stored.get(n, {})
            diff = sorted(k for k in set(got) | set(want) if got.get(k) != want.get(k))
            print(f"DIFFERS {n}: {', '.join(diff)}")
    if write:
        GOLDEN.parent.mkdir(exist_ok=True)
        tmp = GOLDEN.with_suffix(".tmp")
        tmp.write_text(json.dumps(stored, indent=1, sort_keys=True) + "\n")
        tmp.replace(GOLDEN)
        print(f"wrote {len(names)} cases to {GOLDEN}")
    else:
        print(f"{len(names) - bad} of {len(names)} cases identical")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).parent.parent / "src"))
    sys.exit(main(sys.argv[1:]))
