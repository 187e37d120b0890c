"""Tests of the SQLite results store: keys, round trips, no duplicates, refusals, atomicity."""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sarsalab.experiments.store import (
    SCHEMA_VERSION,
    ResultStore,
    StoredRun,
    StoreError,
    config_key,
)

CONFIG = {"rule": "sarsa", "alpha": 0.1, "gamma": 0.99, "seed": 3, "net": {"hidden": [10, 5]}}


@pytest.fixture
def store(tmp_path: Path):
    with ResultStore(tmp_path / "results.db") as s:
        yield s


def _put(store: ResultStore, config: dict, result: dict, **kw) -> bool:
    return store.put(config_key(config), config, result, **kw)


# --------------------------------------------------------------------------- config_key


def test_key_is_sha256_of_canonical_json():
    canonical = json.dumps(CONFIG, sort_keys=True, separators=(",", ":"))
    assert config_key(CONFIG) == hashlib.sha256(canonical.encode()).hexdigest()


def test_key_independent_of_key_order():
    reordered = {"net": {"hidden": [10, 5]}, "seed": 3, "gamma": 0.99, "alpha": 0.1}
    reordered["rule"] = "sarsa"
    assert list(reordered) != list(CONFIG)
    assert config_key(reordered) == config_key(CONFIG)


@pytest.mark.parametrize(
    "change",
    [
        {"alpha": 0.1 + 1e-15},
        {"alpha": 0.2},
        {"seed": 4},
        {"seed": 3.0},
        {"rule": "q"},
        {"net": {"hidden": [10, 6]}},
        {"net": {"hidden": [5, 10]}},
        {"extra": None},
        {"gamma": True},
    ],
)
def test_key_changes_on_any_value_change(change):
    assert config_key({**CONFIG, **change}) != config_key(CONFIG)


def test_bool_and_int_give_different_keys():
    assert config_key({"x": True}) != config_key({"x": 1})
    assert config_key({"x": 0.0}) != config_key({"x": -0.0})


def test_numpy_scalars_equal_python_scalars():
    assert config_key({"a": np.float64(0.1), "n": np.int64(3)}) == config_key({"a": 0.1, "n": 3})


@pytest.mark.parametrize(
    ("config", "name"),
    [
        ({"good": 1, "bad_value": {1, 2}}, "bad_value"),
        ({"outer": {"inner": object()}}, "inner"),
        ({"arr": np.zeros(3)}, "arr"),
        ({"outer": {1: "int key"}}, "outer"),
    ],
)
def test_key_rejects_non_json_values_naming_the_key(config, name):
    with pytest.raises(TypeError, match=name):
        config_key(config)


@settings(max_examples=60, deadline=None)
@given(
    st.dictionaries(
        st.text(min_size=1, max_size=5),
        st.one_of(st.integers(), st.floats(allow_nan=False), st.text(max_size=5), st.none()),
        min_size=1,
        max_size=8,
    ),
    st.randoms(use_true_random=False),
)
def test_key_order_independence_property(config, rnd):
    items = list(config.items())
    rnd.shuffle(items)
    assert config_key(dict(items)) == config_key(config)


# --------------------------------------------------------------------------- round trips


def test_put_get_round_trips_arrays_exactly(store: ResultStore):
    result = {
        "steps": np.array([3, -1, 2**31 - 1], dtype=np.int32),
        "curve": np.random.default_rng(0).standard_normal(100),
        "grid": np.arange(12, dtype=np.float64).reshape(3, 4) / 7,
        "transposed": np.arange(6, dtype=np.int64).reshape(2, 3).T,
        "mask": np.array([True, False, True]),
        "cube": np.arange(24, dtype=np.uint8).reshape(2, 3, 4),
        "big_endian": np.array([1, 256], dtype=">i4"),
        "scalar0d": np.array(2.5, dtype=np.float32),
        "empty": np.zeros((0, 3)),
    }
    assert _put(store, CONFIG, result, wall_time=1.25) is True
    run = store.get(config_key(CONFIG))
    assert isinstance(run, StoredRun)
    assert run.config == CONFIG
    assert set(run.result) == set(result)
    for name, original in result.items():
        got = run.result[name]
        assert isinstance(got, np.ndarray), name
        assert got.dtype == original.dtype, name
        assert got.shape == original.shape, name
        np.testing.assert_array_equal(got, original, err_msg=name)
        assert got.tobytes() == np.ascontiguousarray(original).tobytes(), name
    assert run.wall_time == 1.25
    assert run.status == "ok"


def test_restored_arrays_are_ordinary_writable_arrays(store: ResultStore):
    _put(store, CONFIG, {"a": np.zeros(3)})
    got = store.get(config_key(CONFIG)).result["a"]
    got[0] = 1.0  # would raise on a read-only frombuffer view
    np.testing.assert_array_equal(store.get(config_key(CONFIG)).result["a"], np.zeros(3))


def test_get_cells_keeps_the_table_and_counts_the_absent_runs(store: ResultStore):
    cfg = [{**CONFIG, "seed": s} for s in range(3)]
    _put(store, cfg[0], {"x": 0})
    _put(store, cfg[2], {"x": 2})
    out, missing = store.get_cells({"a": {"u": cfg[:2], "v": []}, "b": {"w": cfg[1:]}})
    assert missing == 2 and list(out) == ["a", "b"] and list(out["a"]) == ["u", "v"]
    assert [r and r.result["x"] for r in out["a"]["u"]] == [0, None]
    assert out["a"]["v"] == [] and [r and r.result["x"] for r in out["b"]["w"]] == [None, 2]


def test_put_get_round_trips_scalars_in_json(store: ResultStore):
    result = {
        "mean": 0.1 + 0.2,
        "tiny": 5e-324,
        "steps": 12345678901234,
        "solved": True,
        "name": "racetrack-ü",
        "nothing": None,
        "list": [1, 2.5, "x", None, False],
        "dict": {"a": 1, "b": [0.5]},
        "np_scalar": np.float64(1 / 3),
        "np_int": np.int32(7),
    }
    _put(store, CONFIG, result)
    got = store.get(config_key(CONFIG)).result
    assert got["mean"] == 0.1 + 0.2
    assert got["tiny"] == 5e-324
    assert got["steps"] == 12345678901234 and isinstance(got["steps"], int)
    assert got["solved"] is True
    assert got["name"] == "racetrack-ü"
    assert got["nothing"] is None
    assert got["list"] == [1, 2.5, "x", None, False]
    assert got["dict"] == {"a": 1, "b": [0.5]}
    assert got["np_scalar"] == 1 / 3 and type(got["np_scalar"]) is float
    assert got["np_int"] == 7 and type(got["np_int"]) is int


def test_metadata_recorded(store: ResultStore):
    _put(store, CONFIG, {"x": 1}, status="diverged", wall_time=2.0, experiment="fig4")
    run = store.get(config_key(CONFIG))
    assert run.status == "diverged"
    assert run.created.endswith("+00:00")  # UTC ISO timestamp
    assert store.runs("fig4") == [run]


def test_get_unknown_key_is_none(store: ResultStore):
    assert store.get("0" * 64) is None


# --------------------------------------------------------------------------- no duplicates


def test_second_put_same_key_returns_false_and_writes_nothing(store: ResultStore):
    assert _put(store, CONFIG, {"x": 1, "a": np.ones(3)}) is True
    assert _put(store, CONFIG, {"x": 2, "a": np.zeros(5), "b": np.ones(1)}) is False
    assert store.count() == 1
    run = store.get(config_key(CONFIG))
    assert run.result["x"] == 1
    np.testing.assert_array_equal(run.result["a"], np.ones(3))
    assert "b" not in run.result
    with sqlite3.connect(store.path) as raw:
        assert raw.execute("SELECT COUNT(*) FROM arrays").fetchone() == (1,)
        assert raw.execute("SELECT COUNT(*) FROM runs").fetchone() == (1,)


def test_existing_key_with_new_experiment_only_adds_tag(store: ResultStore):
    assert _put(store, CONFIG, {"x": 1}, experiment="fig4") is True
    assert _put(store, CONFIG, {"x": 1}, experiment="fig5") is False
    assert store.count() == 1
    assert store.count("fig4") == 1 and store.count("fig5") == 1
    assert store.experiments() == {"fig4": 1, "fig5": 1}
    assert [r.key for r in store.runs("fig5")] == [config_key(CONFIG)]


def test_tag_and_runs_by_experiment(store: ResultStore):
    configs = [{"seed": i} for i in range(4)]
    for c in configs:
        _put(store, c, {"seed": c["seed"]}, experiment="a" if c["seed"] < 2 else None)
    store.tag(config_key(configs[3]), "a")
    store.tag(config_key(configs[3]), "a")  # idempotent
    assert [r.result["seed"] for r in store.runs("a")] == [0, 1, 3]
    assert [r.result["seed"] for r in store.runs()] == [0, 1, 2, 3]
    assert store.count("a") == 3 and store.count() == 4 and store.count("nope") == 0
    with pytest.raises(KeyError):
        store.tag("f" * 64, "a")


def test_has_and_done_keys_many(store: ResultStore):
    configs = [{"seed": i} for i in range(1200)]
    for c in configs:
        _put(store, c, {"v": c["seed"]})
    stored = {config_key(c) for c in configs}
    unknown = {config_key({"seed": -i}) for i in range(1, 900)}
    query = list(stored | unknown) + list(stored)[:10]  # > 2000 keys, with repeats
    assert store.done_keys(query) == stored
    assert store.done_keys([]) == set()
    assert store.has(config_key(configs[7]))
    assert not store.has(config_key({"seed": -1}))


# --------------------------------------------------------------------------- validation


def test_status_validation(store: ResultStore):
    with pytest.raises(ValueError, match="status"):
        _put(store, CONFIG, {"x": 1}, status="crashed")
    assert store.count() == 0


def test_key_must_match_config(store: ResultStore):
    with pytest.raises(ValueError, match="config_key"):
        store.put(config_key({"other": 1}), CONFIG, {"x": 1})
    assert store.count() == 0


@pytest.mark.parametrize(
    "result",
    [
        {"ok": 1, "bad": {1, 2}},
        {"ok": 1, "bad": np.array([object()], dtype=object)},
        {"ok": 1, "bad": object()},
    ],
)
def test_unstorable_result_values_refused(store: ResultStore, result):
    with pytest.raises(TypeError, match="bad"):
        _put(store, CONFIG, result)
    assert store.count() == 0


def test_failed_put_leaves_nothing(store: ResultStore):
    """The run row and its arrays are one transaction: a failure half-way stores nothing."""
    with sqlite3.connect(store.path) as raw:
        raw.execute(
            "CREATE TRIGGER fail_bad BEFORE INSERT ON arrays WHEN NEW.name = 'bad' "
            "BEGIN SELECT RAISE(ABORT, 'injected failure'); END"
        )
    with pytest.raises(sqlite3.DatabaseError, match="injected"):
        _put(store, CONFIG, {"x": 1, "good": np.ones(2), "bad": np.ones(2)})
    assert not store.has(config_key(CONFIG))
    assert store.count() == 0
    with sqlite3.connect(store.path) as raw:
        assert raw.execute("SELECT COUNT(*) FROM arrays").fetchone() == (0,)
    assert _put(store, CONFIG, {"x": 1, "good": np.ones(2)}) is True  # store still usable


# --------------------------------------------------------------------------- file handling


def test_new_store_schema_and_reopen(tmp_path: Path):
    path = tmp_path / "r.db"
    with ResultStore(path) as s:
        _put(s, CONFIG, {"a": np.arange(3)})
    with sqlite3.connect(path) as raw:
        assert raw.execute("PRAGMA user_version").fetchone() == (SCHEMA_VERSION,)
        assert dict(raw.execute("SELECT key, value FROM meta")) == {
            "app": "sarsalab",
            "schema_version": "1",
        }
        assert raw.execute("PRAGMA journal_mode").fetchone() == ("wal",)
    with ResultStore(path) as s:
        assert s.count() == 1
        np.testing.assert_array_equal(s.get(config_key(CONFIG)).result["a"], np.arange(3))


def test_new_store_in_new_directory(tmp_path: Path):
    with ResultStore(tmp_path / "results" / "fig4" / "r.db") as s:
        assert _put(s, CONFIG, {"x": 1})


def test_empty_existing_file_becomes_store(tmp_path: Path):
    path = tmp_path / "empty.db"
    path.touch()
    with ResultStore(path) as s:
        assert s.count() == 0
        assert _put(s, CONFIG, {"x": 1})


def test_closed_store_raises(tmp_path: Path):
    s = ResultStore(tmp_path / "r.db")
    s.close()
    s.close()
    with pytest.raises(StoreError, match="closed"):
        s.count()


def _assert_refused(path: Path, *fragments: str) -> None:
    before = path.read_bytes()
    with pytest.raises(StoreError) as info:
        ResultStore(path)
    message = str(info.value)
    assert str(path) in message
    for fragment in fragments:
        assert fragment in message
    assert path.read_bytes() == before  # a refused file is never modified


def test_refuses_text_file(tmp_path: Path):
    path = tmp_path / "notes.txt"
    path.write_text("alpha,gamma\n0.1,0.9\n")
    _assert_refused(path, "not a sarsalab results store", "not an SQLite database")


def test_refuses_random_bytes(tmp_path: Path):
    path = tmp_path / "noise.bin"
    path.write_bytes(np.random.default_rng(1).bytes(4096))
    _assert_refused(path, "not an SQLite database")


def test_refuses_damaged_sqlite(tmp_path: Path):
    path = tmp_path / "damaged.db"
    path.write_bytes(b"SQLite format 3\x00" + np.random.default_rng(2).bytes(4096))
    _assert_refused(path, "not a sarsalab results store")


def test_refuses_foreign_sqlite_database(tmp_path: Path):
    path = tmp_path / "other.db"
    with sqlite3.connect(path) as raw:
        raw.execute("CREATE TABLE customers (id INTEGER PRIMARY KEY, name TEXT)")
        raw.execute("INSERT INTO customers (name) VALUES ('ada')")
    raw.close()
    _assert_refused(path, "not a sarsalab results store", "customers")


def test_refuses_foreign_meta_table(tmp_path: Path):
    path = tmp_path / "other.db"
    with sqlite3.connect(path) as raw:
        raw.execute("CREATE TABLE meta (key TEXT, value TEXT)")
        raw.execute("INSERT INTO meta VALUES ('app', 'someone-else')")
    raw.close()
    _assert_refused(path, "not a sarsalab results store")


def _make_store(path: Path) -> None:
    with ResultStore(path) as s:
        _put(s, CONFIG, {"x": 1})
    # Checkpoint so the whole database is in the main file and byte comparison is meaningful.
    with sqlite3.connect(path) as raw:
        raw.execute("PRAGMA journal_mode = DELETE")
    raw.close()


def test_refuses_newer_user_version(tmp_path: Path):
    path = tmp_path / "r.db"
    _make_store(path)
    with sqlite3.connect(path) as raw:
        raw.execute("PRAGMA user_version = 2")
    raw.close()
    _assert_refused(path, "newer", "store schema 2", "reads up to 1")


def test_refuses_newer_meta_schema_version(tmp_path: Path):
    path = tmp_path / "r.db"
    _make_store(path)
    with sqlite3.connect(path) as raw:
        raw.execute("UPDATE meta SET value = '3' WHERE key = 'schema_version'")
    raw.close()
    _assert_refused(path, "newer", "store schema 3")


def test_refuses_directory(tmp_path: Path):
    with pytest.raises(StoreError, match="directory"):
        ResultStore(tmp_path)


def test_two_connections_see_each_other(tmp_path: Path):
    path = tmp_path / "r.db"
    with ResultStore(path) as a, ResultStore(os.fspath(path)) as b:
        assert _put(a, CONFIG, {"x": 1})
        assert b.has(config_key(CONFIG))
        assert _put(b, CONFIG, {"x": 2}) is False
        assert a.count() == 1
