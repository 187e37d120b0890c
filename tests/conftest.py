"""Shared tiny tracks for the race-track, solver, learner and gym tests.

The built-in tracks have 9,312 and 20,758 states; most properties are checked on
hand-made tracks of a few dozen states so that the plain-Python references stay fast.
"""

from __future__ import annotations

from importlib import resources

import pytest
from hypothesis import HealthCheck, settings

import numba_share
from sarsalab.envs.racetrack import Track, load_track

numba_share.install()  # the xdist workers compile each kernel once between them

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
