"""`train gym`'s choices where the user gives none live in sarsalab.agents.setup (issue 25):
the command line takes them from there, and its help prints them from there."""

from __future__ import annotations

import pytest

pytest.importorskip("gymnasium")
from gymnasium import spaces  # noqa: E402

from sarsalab.agents import setup  # noqa: E402
from sarsalab.cli import build_parser, main  # noqa: E402


class _Built(Exception):
    """Raised by the stand-in agent_for with what the command line asked it to build."""


def _options_of(monkeypatch, argv: list[str]) -> dict:
    def capture(env, approx, **kwargs):
        raise _Built(approx, kwargs)

    monkeypatch.setattr("sarsalab.agents.spaces.agent_for", capture)
    with pytest.raises(_Built) as built:
        main(argv)
    approx, kwargs = built.value.args
    return {"approx": approx, **kwargs}


def test_the_step_size_is_shared_among_the_active_features():
    assert setup.default_eta("tiles", 8) == setup.STEP_PER_ACTIVE / 8
    assert setup.default_eta("tiles", 4) == setup.STEP_PER_ACTIVE / 4
    assert setup.default_eta("tiles") == setup.STEP_PER_ACTIVE / setup.feature_default("n_tilings")
    assert setup.default_eta("rbf") == setup.default_eta("table") == setup.STEP_PER_ACTIVE


def test_approximator_and_engine_follow_the_spaces_and_the_twins():
    box = spaces.Box(-1.0, 1.0, shape=(2,))
    assert setup.default_approx(spaces.Discrete(4)) == "table"
    assert setup.default_approx(box) == "tiles"
    assert setup.default_approx(box, "q-ahc") == "mlp"
    assert setup.default_engine("CartPole-v1", "tiles", None) == "twin"
    assert setup.default_engine("CartPole-v1", "tiles", 1000) == "gymnasium"
    assert setup.default_engine("CartPole-v1", "mlp", None) == "gymnasium"
    assert setup.default_engine("FrozenLake-v1", "table", None) == "gymnasium"


def test_the_command_line_builds_the_agent_from_the_library_defaults(monkeypatch):
    got = _options_of(monkeypatch, ["train", "gym", "MountainCar-v0"])
    assert got["approx"] == "tiles" and got["feature_options"] == {}
    assert got["eta"] == setup.default_eta("tiles") and got["trace"] == "replacing"
    assert {k: got[k] for k in setup.LINEAR_DEFAULTS} == setup.LINEAR_DEFAULTS
    # a changed library default reaches the command line with no edit there
    monkeypatch.setitem(setup.LINEAR_DEFAULTS, "lam", 0.7)
    assert _options_of(monkeypatch, ["train", "gym", "MountainCar-v0"])["lam"] == 0.7
    # given options win, and the step size follows the tilings given
    got = _options_of(monkeypatch, ["train", "gym", "MountainCar-v0", "--tilings", "4",
                                    "--lam", "0.5", "--trace", "dutch"])  # fmt: skip
    assert got["eta"] == setup.default_eta("tiles", 4) and got["lam"] == 0.5
    assert got["trace"] == "dutch"
    got = _options_of(monkeypatch, ["train", "gym", "FrozenLake-v1"])
    assert got["approx"] == "table" and got["eta"] == setup.STEP_PER_ACTIVE


def test_help_prints_the_library_defaults():
    gym = build_parser()._subparsers._group_actions[0].choices["train"]
    gym = gym._subparsers._group_actions[0].choices["gym"]
    helps = {a.dest: " ".join(a.help.split()) for a in gym._actions if a.help}
    assert f"(default {setup.TRAIN_EPISODES})" in helps["episodes"]
    assert f"(default {setup.LINEAR_DEFAULTS['lam']};" in helps["lam"]
    assert f"(default {setup.feature_default('n_tilings')})" in helps["tilings"]
    assert "replacing with tiles" in helps["trace"] and "accumulating with rbf" in helps["trace"]


def test_the_guide_states_the_library_defaults():
    """docs/gym.md's sentence on `train gym`'s defaults says the values of agents.setup."""
    from pathlib import Path

    page = Path(__file__).resolve().parents[1] / "docs" / "gym.md"
    text = " ".join(page.read_text().split())
    start = text.index("Where you give nothing")
    said = text[start : text.index("`--low`", start)]
    n = setup.feature_default("n_tilings")
    d = setup.LINEAR_DEFAULTS
    for phrase in (
        f"a step size of {setup.STEP_PER_ACTIVE} shared among the active features, "
        f"{setup.STEP_PER_ACTIVE} / {n} with {n} tilings",
        f"λ = {d['lam']}", f"γ = {d['gamma']:g}", f"ε = {d['epsilon']:g}",
        f"{n} tilings (`--tilings`) of {setup.feature_default('tiles')} tiles per dimension",
        f"hashed into {setup.feature_default('hashed_size')}",
        f"{setup.TRAIN_EPISODES} episodes",
        f"{setup.TRACE_BY_APPROX['tiles']} traces over tiles and tables",
        f"{setup.TRACE_BY_APPROX['rbf']} over RBFs",
    ):  # fmt: skip
        assert phrase in said, phrase


def test_packed_constants_name_back_to_the_record():
    """The agents hand their constants to the kernels as two arrays (agents.linear.Packed)
    and the kernels name them at entry: pack then named gives back every field, in both
    agents' records."""
    import numba
    import numpy as np

    from sarsalab.agents import linear as L
    from sarsalab.agents import mlp as M

    for mod in (L, M):
        fields = mod.Hyper._fields
        values = [
            0.5 + k if k < len(L.packed_fields(mod.Hyper)[0]) else 3 + k for k in range(len(fields))
        ]
        hy = mod.Hyper(*values)
        f_names, i_names = L.packed_fields(mod.Hyper)
        assert f_names + i_names == fields  # floats first, as named() reads them
        back = numba.njit(lambda pk, named=mod.named: named(pk))(mod.pack(hy))
        assert tuple(back) == tuple(hy), mod.__name__
        assert isinstance(mod.pack(hy).f, np.ndarray) and mod.pack(hy).i.dtype == np.int64
