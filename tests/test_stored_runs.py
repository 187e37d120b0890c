"""Stored runs still report (issue 11): a store written before the architecture change
(``tests/data/store-v1``: fig. 2.2 at 1 run of 2 epochs, figs. 4.5 and 4.10, table 4.6
and fig. 5.5 at 60 trials per 30,000-trial run, made by ``sarsalab run ... --scale quick``)
is found by today's run keys, and each report's ``--json`` summary is the one that store
gave then, number for number."""

from __future__ import annotations

import contextlib
import gzip
import io
import json
import math
import shutil
from pathlib import Path

import pytest

from sarsalab.cli import main

DATA = Path(__file__).parent / "data" / "store-v1"
EXPERIMENTS = ("fig2.2", "fig4.5", "table4.6", "fig4.10", "fig5.5")


def _without_files(x):
    if isinstance(x, list):
        return [_without_files(i) for i in x]
    if isinstance(x, dict):
        return {k: _without_files(v) for k, v in x.items() if k != "files"}
    return x


@pytest.fixture(scope="module")
def old_store(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("store-v1") / "sarsalab-results.db"
    with gzip.open(DATA / "sarsalab-results.db.gz") as src, open(path, "wb") as dst:
        shutil.copyfileobj(src, dst)
    return path


@pytest.mark.parametrize("eid", EXPERIMENTS)
def test_old_store_reports_the_same_numbers(eid, old_store, tmp_path):
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["report", eid, "--json", "--store", str(old_store), "--out", str(tmp_path)])
    assert code == 0
    got = _without_files(json.loads(out.getvalue()))
    want = json.loads((DATA / f"{eid}.json").read_text())
    # since issue 12 made `rays` the default crash test and `literal` the default angle
    # coding, and issue 24 the radius 0.5 and `unclamped`, the options that select a set of
    # `forward`, radius 1, clamped runs name all three; the runs and every number are the same
    sel_got, sel_want = got.get("selected") or {}, want.get("selected") or {}
    if sel_want.get("crash") == "forward":
        assert sel_got["options"] == (
            sel_want["options"] + " --crash forward --crash-radius 1 --angle-coding clamped"
        )
        sel_got["options"] = sel_want["options"]
        # and the summary's scale names the coding and the radius, no longer the defaults
        assert got["scale"].pop("angle_coding") == "clamped"
        assert got["scale"].pop("crash_radius") == 1.0
    # issue 23: an evaluation's mean payoff is now the exact mean rounded once, not NumPy's
    # pairwise float sum, so it may move by one unit in the last place; nothing else may
    # issue 24: fig. 4.10's report adds the controllers' policy by goal angle, a new table
    if eid == "fig4.10":
        assert got.pop("policy_by_angle") and "policy_by_angle" not in want
    moved = _differences(got, want)
    assert all("payoff" in path and ulps <= 1 for path, ulps in moved), moved
    if eid == "table4.6":
        assert moved  # the test sees the payoffs (a check that cannot fail is none)


def _differences(got, want, path=()) -> list[tuple[tuple, float]]:
    """``(path, distance in units of the last place)`` of every leaf where ``got`` and
    ``want`` differ (infinite where they differ other than as two close floats)."""
    if isinstance(want, dict) and isinstance(got, dict):
        if set(got) != set(want):
            return [(path, math.inf)]
        return [d for k in want for d in _differences(got[k], want[k], (*path, k))]
    if isinstance(want, list) and isinstance(got, list):
        if len(got) != len(want):
            return [(path, math.inf)]
        return [d for i, (g, w) in enumerate(zip(got, want, strict=True))
                for d in _differences(g, w, (*path, i))]  # fmt: skip
    if got == want:
        return []
    if isinstance(got, float) and isinstance(want, float):
        return [(path, abs(got - want) / math.ulp(want))]
    return [(path, math.inf)]
