"""Shared tiny tracks for the race-track, solver, learner and gym tests.

The built-in tracks have 9,312 and 20,758 states; most properties are checked on
hand-made tracks of a few dozen states so that the plain-Python references stay fast.
"""

from __future__ import annotations

import json
import os
import time
from importlib import resources

import pytest
from hypothesis import HealthCheck, settings

import numba_share
from sarsalab.envs.racetrack import Track, load_track
from sarsalab.rules import RULES

numba_share.install()  # the xdist workers compile each kernel once between them

# --------------------------------------------------------------------------------------------
# The everyday suite and the extended one.  Most of a cold run is numba compiling kernels,
# and some tests exist to pin *every* variant of a kernel (each golden case, each rule's
# training loop, each chapter-5 architecture) or run a learner long enough to learn: they
# are marked `extended` here, in one place, and `python3 dev.py test` (the README's
# command, pytest's default `-m "not extended"`) leaves them out; `python3 dev.py
# test-extended` runs them, and CI (.ci/run) runs both.  Every family keeps at least one
# case in the everyday suite.

#: the golden cases the everyday suite keeps (one per family and kind of kernel)
_GOLDEN_EVERYDAY = {
    "run_keys",
    "gym.s0",
    "robot.online.modified.s0",
    "robot.replay.q-lambda.s0",
    "robot.eval.s0",
    "ac.q-ahc.s0",
    "ac.eval.q-ahc.s0",
} | {
    f"tabular.{r}.s0"
    for r in (
        "one-step",
        "standard",
        "fixed",
        "modified",
        "summation",
        "fixed-summation",
        "q-lambda",
        "summation-q-lambda",
        "rtdp",
    )  # fmt: skip
}
#: the step-wise MLP agent's and the robot learner's parameter ids with the separate
#: networks: their multi-output twins (a shared hidden layer) are one more compile each of
#: the agent's kernels (agents/mlp.py make_kernels, ~20 s) and of the training loop
#: (learners/connectionist.py, ~20 s); the multi layout itself stays everyday in the
#: runtime-layout kernels (test_mlp.py, test_connectionist.py test_online_matches_figures
#: and test_replay_matches_recursion [*-multi])
_SEPARATE = {f"{rule}-separate-{c}" for rule in RULES for c in (False, True)}
#: (file::test, the parameter ids the everyday suite keeps; None: none of them)
_EXTENDED = {
    # the loop against the NumPy run: Modified Q and Q(lambda)'s two errors, on the
    # separate networks that every other training test compiles
    "test_connectionist.py::test_training_run_matches_numpy_run": {
        "modified-separate-False",
        "q-lambda-separate-False",
    },  # fmt: skip
    # every rule and both methods stay, on the separate networks; the multi case compiles
    # the multi training loop for itself
    "test_connectionist.py::test_every_rule_runs": (
        {f"{rule}-online-separate" for rule in RULES}
        | {f"{rule}-replay-separate" for rule in ("standard", "q-lambda", "modified")}
    ),
    # the MLP agent against the NumPy twin and against the connectionist learner's on-line
    # update, its identities under greedy action and at lambda = 0: the separate networks
    # (test_agent_mlp.py's other tests use them too); the multi ones compile the agent's
    # multi kernels
    "test_agent_mlp.py::test_weights_equal_the_numpy_twin": _SEPARATE,
    "test_agent_mlp.py::test_weights_equal_the_connectionist_online_update": _SEPARATE,
    "test_agent_mlp.py::test_greedy_action_makes_every_rule_but_one_step_the_same": {"separate"},
    "test_agent_mlp.py::test_greedy_action_corrected_splits_off_q_lambda": {"separate"},
    "test_agent_mlp.py::test_lambda_0_is_one_step_sarsa": {"separate"},
    "test_actor_critic.py::test_vector_learners_learn": None,
    # the robot world against its plain-Python twins: a fifth to a third of the rooms
    "test_robot_env.py::test_ranges_match_brute_force_ray_marching": {"everyday"},
    "test_robot_env.py::test_room_generator_guarantees": {"everyday"},
    "test_robot_env.py::test_move_matches_numpy_twin": {"everyday"},
    # the vector task's training loop and the RBF agent's kernels are compiled by these
    # tests alone (about 25 and 20 core-seconds of a cold run): the everyday suite keeps the
    # steering task's loop and the table, grid and tile families
    "test_actor_critic.py::test_vector_task_runs": None,
    "test_agents.py::test_rbf_agent_values_are_the_lattice_sums": None,
    "test_actor_critic.py::test_restart_revives_an_unselected_element": None,
    "test_robot5_experiments.py::test_fixed_three_action_reference_runs_on_the_steering_task": None,
    "test_cli.py::test_bench_robot_takes_the_crash_test": None,
    "test_agent_mlp.py::test_sarsa_values_approach_the_exact_ones_on_a_chain": {
        "0.1-0.5-100000-0.03"
    },  # fmt: skip
    "test_fused.py::test_fused_equals_stepwise_over_the_twin_and_over_gymnasium": {
        "MountainCar-v0"
    },  # fmt: skip
    "test_sweep_ray.py::test_both_executors_store_identical_results": None,
    "test_sweep_ray.py::test_worker_that_dies_costs_only_its_run": None,
    "test_sweep_ray.py::test_worker_killed_from_outside_is_retried": None,
    "test_sweep_ray.py::test_ctrl_c_cancels_tasks_only_on_an_instance_not_its_own": None,
    "test_sweep_ray.py::test_worker_that_always_dies_is_a_sweep_error_after_retries": None,
    "test_sweep_ray.py::test_run_that_raises_is_reported_with_its_config_and_not_retried": None,
    "test_sweep_ray.py::test_ray_progress_bar_counts_runs": None,
    "test_sweep_ray.py::test_cli_run_on_its_own_ray_instance_matches_local_and_reports": None,
}


def _module_fixture_roots(item) -> list[str]:
    """The module-scoped fixtures ``item`` uses that use no other module-scoped one."""
    defs = item._fixtureinfo.name2fixturedefs
    module = {n for n, d in defs.items() if d and d[-1].scope == "module"}
    return sorted(n for n in module if not set(defs[n][-1].argnames) & module)


def pytest_collection_modifyitems(config, items):
    for item in items:
        path = item.nodeid.split("::", 1)[0].rsplit("/", 1)[-1]
        # A module-scoped fixture (a trained controller, a stored sweep, ...) is made once in
        # every worker process that runs a test using it: the tests of one such fixture go
        # to one worker (an xdist_group, which dev.py's --dist loadgroup honours), so it is
        # made once per run, and the other workers take other tests meanwhile.
        roots = _module_fixture_roots(item)
        if roots and item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(f"{path}:{roots[0]}"))
        name = item.originalname or item.name
        param = item.callspec.id if hasattr(item, "callspec") else None
        key = f"{path}::{name}"
        if key == "test_golden.py::test_case_is_bit_identical":
            extended = param not in _GOLDEN_EVERYDAY
        elif key in _EXTENDED:
            keep = _EXTENDED[key]
            extended = keep is None or param not in keep
        else:
            extended = False
        if extended:
            item.add_marker(pytest.mark.extended)


# Where a cold run's time goes: with SARSALAB_TEST_CPU=PREFIX each process (each xdist worker)
# writes PREFIX.<worker>.json, the CPU seconds of every test it ran (setup, call and teardown:
# a module fixture counts for the first test that uses it, and a kernel's compile for the
# test whose process compiled it; sweeps' worker processes are not counted).  Wall times
# (--durations) mix in the waits for another worker's compile (tests/numba_share.py); CPU
# time is what the suite's five minutes on two cores are made of.
_CPU_SECONDS: dict[str, float] = {}


# With SARSALAB_TEST_COMPILE=PREFIX each process also writes PREFIX.<worker>.json: per test,
# the seconds numba spent compiling each function (its own share, callees' compiles left
# out; wall seconds, so two workers on one core count double), from numba's compile
# events.  A kernel family that only one everyday test compiles is what moving that test
# to `extended` saves (issue 25: the cold suite's five minutes).
_COMPILE_SECONDS: dict[str, dict[str, float]] = {}
_TEST_NOW = {"id": "collection"}


def _listen_to_compiles() -> None:
    from numba.core import event

    stack: list[list[float]] = []

    class Listener(event.Listener):
        def on_start(self, ev):
            stack.append([time.perf_counter(), 0.0])

        def on_end(self, ev):
            t0, inner = stack.pop()
            dt = time.perf_counter() - t0
            fn = getattr(ev.data.get("dispatcher"), "py_func", None)
            name = f"{getattr(fn, '__module__', '')}.{getattr(fn, '__qualname__', '?')}"
            mine = _COMPILE_SECONDS.setdefault(_TEST_NOW["id"], {})
            mine[name] = mine.get(name, 0.0) + dt - inner
            if stack:
                stack[-1][1] += dt

    event.register("numba:compile", Listener())


if os.environ.get("SARSALAB_TEST_COMPILE"):
    _listen_to_compiles()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    _TEST_NOW["id"] = item.nodeid
    if not os.environ.get("SARSALAB_TEST_CPU"):
        yield
        return
    t0 = time.process_time()
    yield
    _CPU_SECONDS[item.nodeid] = time.process_time() - t0


def pytest_sessionfinish(session):
    worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
    for var, seconds in (("SARSALAB_TEST_CPU", _CPU_SECONDS),
                         ("SARSALAB_TEST_COMPILE", _COMPILE_SECONDS)):  # fmt: skip
        prefix = os.environ.get(var)
        if prefix and seconds:
            with open(f"{prefix}.{worker}.json", "w") as f:
                json.dump(seconds, f, indent=0, sort_keys=True)


# The property tests must not depend on the machine's speed either: no deadline per example
# and no health check on how long input generation takes (a busy machine slows both).  Every
# @settings in the tests inherits the rest from this profile.
settings.register_profile("sarsalab", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("sarsalab")

#: 3 rows x 6 columns, a start column on the left and a finish column on the right;
#: with max_speed=2 it has 119 reachable states
TINY_TEXT = "S....F\nS....F\nS....F\n"

#: 3 x 3 with max_speed=1 (28 states): the uniform random policy finishes in about 10.5
#: steps, short enough for a Monte-Carlo-style convergence check to be tight
SHORT_TEXT = "S.F\nS.F\nS.F\n"


def builtin_text(name: str) -> str:
    """The shipped track file's text (read directly, not through the Track parser)."""
    return resources.files("sarsalab").joinpath(f"data/racetracks/{name}.txt").read_text()


@pytest.fixture(scope="session")
def tiny() -> Track:
    return Track.from_text(TINY_TEXT, "tiny", max_speed=2)


@pytest.fixture(scope="session")
def short() -> Track:
    return Track.from_text(SHORT_TEXT, "short", max_speed=1)


@pytest.fixture(scope="session")
def small() -> Track:
    return load_track("small")


@pytest.fixture(scope="session")
def large() -> Track:
    return load_track("large")


def capture_figures(monkeypatch, module) -> dict:
    """The figures ``module`` saves through its ``save_figure`` (file name -> figure), still
    written, for the report tests that look at a figure's layout."""
    from pathlib import Path

    figs = {}
    real = module.save_figure

    def save(fig, path, *args, **kw):
        figs[Path(path).name] = fig
        return real(fig, path, *args, **kw)

    monkeypatch.setattr(module, "save_figure", save)
    return figs


# --------------------------------------------------------------------------------------------
# Headless Chromium (tests/browser.py): one browser per test process, a fresh page per test.
# Skipped, with the reason, where Chromium or Playwright is missing; `dev.py test` says so
# in one line before it starts pytest.


@pytest.fixture(scope="session")
def _chromium():
    import browser

    reason = browser.why_not()
    if reason is not None:
        pytest.skip(f"browser tests: {reason}")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=browser.chromium_path(), args=list(browser.FLAGS))
        try:
            yield b
        finally:
            b.close()


@pytest.fixture
def browser_page(_chromium):
    """A new page of 1200 x 900 CSS pixels in its own context (no shared storage)."""
    context = _chromium.new_context(viewport={"width": 1200, "height": 900})
    page = context.new_page()
    try:
        yield page
    finally:
        context.close()
