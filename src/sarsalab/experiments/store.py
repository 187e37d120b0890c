"""The results store: one SQLite file holding one row per finished run.

Why SQLite: a reproduction of the thesis means thousands of independent runs (learning rules x
parameters x seeds) that take hours. They must survive Ctrl-C, a killed process or a crash, and a
restarted sweep must redo only what is missing. SQLite gives atomic transactions in a single file
from the standard library, so every finished run is either completely stored or not at all.

Guarantees
----------
* **Keyed by configuration hash.** A run's key is :func:`config_key` of its full configuration
  (sha256 of canonical JSON), so the same configuration is never run or stored twice, whatever
  the key order of the dict, and any changed value gives a new key.
* **One transaction per finished run.** :meth:`ResultStore.put` writes the run row and all of its
  arrays in a single transaction; a crash leaves either the whole run or nothing. (WAL mode with
  ``synchronous = NORMAL``: a killed process loses no committed run; a power cut may lose the
  last few commits, never consistency.)
* **Never duplicates.** ``runs.key`` is the PRIMARY KEY and inserts use ``INSERT OR IGNORE``; a
  second ``put`` of a key returns ``False`` and writes no arrays.
* **Refuses files that are not ours.** Opening a file that is not SQLite, an SQLite database of
  another application, or a store written by a newer schema raises :class:`StoreError` instead of
  silently mixing data.
* **No pickle.** Arrays are stored as raw bytes plus dtype string and shape; everything else is
  JSON. Loading a store never executes code.

Schema (``PRAGMA user_version = SCHEMA_VERSION``; WAL journal mode)
-------------------------------------------------------------------
``meta(key TEXT PRIMARY KEY, value TEXT)``
    ``app = sarsalab`` and ``schema_version = 1``: how a store recognises itself.
``runs(key TEXT PRIMARY KEY, config TEXT, scalars TEXT, status TEXT, wall_time REAL,``
``experiment TEXT NULL, created TEXT)``
    ``config`` is the canonical JSON the key was computed from; ``scalars`` is a JSON object
    with the non-array part of the result; ``status`` is ``ok`` or ``diverged``; ``experiment``
    is the tag of the experiment that first stored the run; ``created`` is a UTC ISO timestamp.
``arrays(key TEXT, name TEXT, dtype TEXT, shape TEXT, data BLOB, PRIMARY KEY (key, name))``
    One row per numpy array of a result: ``dtype`` is ``numpy.dtype.str`` (byte order
    included), ``shape`` a JSON list, ``data`` the C-order bytes.
``tags(key TEXT, experiment TEXT, UNIQUE (key, experiment))``
    Which experiments use which runs. A run shared by two experiments is stored once and
    tagged twice.
``sweeps(experiment TEXT, options TEXT, created TEXT, UNIQUE (experiment, options))``
    Which option sets each experiment was run with (:meth:`ResultStore.add_sweep`):
    ``options`` is the canonical JSON of the caller's options (for ``sarsalab run``, the
    scale and the base seed, e.g. ``{"epochs":50,"runs":5,"seed":0}``), so that ``sarsalab
    report`` without options can find the sets of runs a store holds. A record says a sweep
    was run, not that it finished: whether its runs are all stored is for the reader to
    check. The table is optional and needs no schema bump: stores written before it (also
    schema 1) lack it and open and work as before, and get it from their first
    ``add_sweep``; older sarsalab versions ignore it, so they still read newer stores.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import sqlite3
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

__all__ = [
    "DEFAULT_STORE",
    "SCHEMA_VERSION",
    "STATUSES",
    "MissingRuns",
    "ResultStore",
    "StoreError",
    "StoredRun",
    "config_key",
]

SCHEMA_VERSION = 1
"""Version of the on-disk layout. Stores with a higher version are refused, never rewritten."""

STATUSES = ("ok", "diverged")
"""Allowed values of a run's status."""

DEFAULT_STORE = "sarsalab-results.db"
"""The store ``sarsalab run`` and ``sarsalab report`` use unless ``--store`` names another."""

_APP = "sarsalab"
_SQLITE_MAGIC = b"SQLite format 3\x00"
_BUSY_TIMEOUT_MS = 30_000
_CHUNK = 500  # keys per IN (...) query; well below SQLite's host-parameter limit.

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (
    key   TEXT PRIMARY KEY,
    value TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS runs (
    key        TEXT PRIMARY KEY,
    config     TEXT NOT NULL,
    scalars    TEXT NOT NULL,
    status     TEXT NOT NULL CHECK (status IN ('ok', 'diverged')),
    wall_time  REAL NOT NULL,
    experiment TEXT,
    created    TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS arrays (
    key   TEXT NOT NULL REFERENCES runs (key),
    name  TEXT NOT NULL,
    dtype TEXT NOT NULL,
    shape TEXT NOT NULL,
    data  BLOB NOT NULL,
    PRIMARY KEY (key, name)
);
CREATE TABLE IF NOT EXISTS tags (
    key        TEXT NOT NULL REFERENCES runs (key),
    experiment TEXT NOT NULL,
    UNIQUE (key, experiment)
);
CREATE INDEX IF NOT EXISTS tags_by_experiment ON tags (experiment, key);
"""

# Apart from _SCHEMA, which runs only when a store is created: a store made before this table
# existed gets it from its first add_sweep (CREATE ... IF NOT EXISTS in that transaction).
_SWEEPS_TABLE = """
CREATE TABLE IF NOT EXISTS sweeps (
    experiment TEXT NOT NULL,
    options    TEXT NOT NULL,
    created    TEXT NOT NULL,
    UNIQUE (experiment, options)
)
"""


class StoreError(Exception):
    """A results file cannot be used: not SQLite, not a sarsalab store, or from a newer version."""


class MissingRuns(LookupError):
    """The store lacks runs a report needs (the reports' messages name the ``sarsalab run``
    command that stores them)."""


# --------------------------------------------------------------------------- configuration keys


def _normalise_json(value: Any, where: str) -> Any:
    """Return ``value`` as plain JSON types, or raise TypeError naming the offending ``where``.

    numpy scalars are converted to the equal Python scalar (grids built with numpy are common);
    tuples become lists. Everything else that JSON cannot represent exactly is refused, so two
    different configurations can never collapse to the same key by lossy conversion.
    """
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, np.generic) and not isinstance(value, (np.void, np.object_)):
        return _normalise_json(value.item(), where)
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        return float(value)
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"{where}: dict keys must be str, got {type(k).__name__} key {k!r}")
            out[k] = _normalise_json(v, f"{where}[{k!r}]")
        return out
    if isinstance(value, (list, tuple)):
        return [_normalise_json(v, f"{where}[{i}]") for i, v in enumerate(value)]
    raise TypeError(
        f"{where}: value of type {type(value).__name__} is not JSON-serialisable "
        "(use str, int, float, bool, None, or lists/dicts of them)"
    )


def _canonical_json(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=False)


def _canonical_config(config: Mapping[str, Any]) -> str:
    if not isinstance(config, Mapping):
        raise TypeError(f"config must be a dict, got {type(config).__name__}")
    return _canonical_json(_normalise_json(config, "config"))


def config_key(config: Mapping[str, Any]) -> str:
    """Return the sha256 hex digest of the canonical JSON of ``config``.

    Canonical means sorted keys, no whitespace and Python's shortest round-trip ``repr`` for
    floats, so equal configurations give equal keys regardless of dict order while any changed
    value (``0.1`` vs ``0.1000001``, ``1`` vs ``True``) gives a different key.

    Raises:
        TypeError: a value (or dict key) cannot be written as JSON; the message names it.
    """
    return hashlib.sha256(_canonical_config(config).encode("utf-8")).hexdigest()


# --------------------------------------------------------------------------- stored runs


@dataclass(frozen=True)
class StoredRun:
    """One finished run as read back from the store."""

    key: str
    config: dict[str, Any]
    result: dict[str, Any]
    status: str
    wall_time: float
    created: str


def _split_result(result: Mapping[str, Any]) -> tuple[dict[str, Any], list[tuple]]:
    """Split a result into its JSON part and ``(name, dtype, shape, bytes)`` array rows."""
    if not isinstance(result, Mapping):
        raise TypeError(f"result must be a dict, got {type(result).__name__}")
    scalars: dict[str, Any] = {}
    arrays: list[tuple[str, str, str, bytes]] = []
    for name, value in result.items():
        if not isinstance(name, str):
            raise TypeError(f"result keys must be str, got {type(name).__name__} key {name!r}")
        if isinstance(value, np.ndarray):
            if value.dtype.hasobject or value.dtype.fields is not None:
                raise TypeError(
                    f"result[{name!r}]: arrays of dtype {value.dtype} cannot be stored "
                    "(only plain numeric, bool, string or datetime dtypes)"
                )
            arrays.append(
                (
                    name,
                    value.dtype.str,
                    json.dumps(list(value.shape)),
                    np.ascontiguousarray(value).tobytes(),
                )
            )
        else:
            scalars[name] = _normalise_json(value, f"result[{name!r}]")
    return scalars, arrays


def _restore_array(dtype: str, shape: str, data: bytes) -> np.ndarray:
    # frombuffer gives a read-only view of the bytes object; copy so callers get a normal array.
    return np.frombuffer(data, dtype=np.dtype(dtype)).reshape(json.loads(shape)).copy()


def _utc_now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="microseconds")


def _rollback(conn: sqlite3.Connection) -> None:
    """Roll back if a transaction is open, without masking the exception being handled."""
    if conn.in_transaction:
        try:
            conn.execute("ROLLBACK")
        except sqlite3.Error:
            pass


@contextlib.contextmanager
def _write_transaction(conn: sqlite3.Connection) -> Iterator[sqlite3.Connection]:
    """``BEGIN IMMEDIATE`` ... ``COMMIT``, rolled back on any exception (Ctrl-C included):
    every write of the store is all or nothing, under SQLite's write lock from the start."""
    conn.execute("BEGIN IMMEDIATE")
    try:
        yield conn
        conn.execute("COMMIT")
    except BaseException:
        _rollback(conn)
        raise


def _chunks(items: list[str], size: int = _CHUNK) -> Iterator[list[str]]:
    for i in range(0, len(items), size):
        yield items[i : i + size]


# --------------------------------------------------------------------------- the store


class ResultStore:
    """A results store backed by one SQLite file; see the module docstring for the schema.

    Open it as a context manager (``with ResultStore(path) as store: ...``) or call
    :meth:`close`. A connection must be used from the thread that opened it; open one store per
    process (the sweep writes only from the parent process).
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self._conn: sqlite3.Connection | None = None
        self._check_file_header()
        try:
            conn = sqlite3.connect(
                str(self.path), timeout=_BUSY_TIMEOUT_MS / 1000, isolation_level=None
            )
        except sqlite3.Error as exc:
            raise StoreError(f"{self.path}: cannot open results store: {exc}") from exc
        try:
            conn.execute(f"PRAGMA busy_timeout = {_BUSY_TIMEOUT_MS}")
            self._conn = conn
            self._open_schema()
            conn.execute("PRAGMA journal_mode = WAL")
            conn.execute("PRAGMA synchronous = NORMAL")
            conn.execute("PRAGMA foreign_keys = ON")
        except sqlite3.OperationalError as exc:  # locked, read-only, disk I/O, ...
            conn.close()
            self._conn = None
            raise StoreError(f"{self.path}: cannot open results store: {exc}") from exc
        except sqlite3.DatabaseError as exc:  # "file is not a database" and friends
            conn.close()
            self._conn = None
            raise StoreError(
                f"{self.path} is not a sarsalab results store (not an SQLite database, "
                f"or a damaged one: {exc})"
            ) from exc
        except BaseException:
            conn.close()
            self._conn = None
            raise

    # -- opening ----------------------------------------------------------------------------

    def _check_file_header(self) -> None:
        """Refuse a non-empty file that does not start with the SQLite magic string.

        SQLite itself would only fail later with "file is not a database"; checking the header
        first gives a clear message and guarantees we never write into, say, a CSV file.
        """
        if self.path.is_dir():
            raise StoreError(f"{self.path} is a directory, not a sarsalab results store")
        try:
            with open(self.path, "rb") as fh:
                head = fh.read(len(_SQLITE_MAGIC))
        except FileNotFoundError:
            # A new store: create its directory, so ``--store results/fig4.db`` just works.
            try:
                self.path.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise StoreError(f"{self.path}: cannot create results store: {exc}") from exc
            return
        except OSError as exc:
            raise StoreError(f"{self.path}: cannot read results store: {exc}") from exc
        if head and head != _SQLITE_MAGIC:
            raise StoreError(
                f"{self.path} is not a sarsalab results store (not an SQLite database)"
            )

    def _inspect(self) -> tuple[set[str], dict[str, str], int]:
        conn = self._connection
        tables = {
            row[0]
            for row in conn.execute(
                "SELECT name FROM sqlite_master WHERE type = 'table' AND name NOT LIKE 'sqlite_%'"
            )
        }
        meta: dict[str, str] = {}
        if "meta" in tables:
            try:
                meta = {str(k): str(v) for k, v in conn.execute("SELECT key, value FROM meta")}
            except sqlite3.OperationalError:  # a foreign table that happens to be called meta
                meta = {}
        (user_version,) = conn.execute("PRAGMA user_version").fetchone()
        return tables, meta, int(user_version)

    def _verify(self, tables: set[str], meta: dict[str, str], user_version: int) -> bool:
        """Raise StoreError unless the file is (or can become) our store; True if it is empty."""
        ours = meta.get("app") == _APP
        if tables and not ours:
            raise StoreError(
                f"{self.path} is not a sarsalab results store (it is an SQLite database of "
                f"another application, with tables: {', '.join(sorted(tables))})"
            )
        try:
            meta_version = int(meta.get("schema_version", "0"))
        except ValueError as exc:
            raise StoreError(
                f"{self.path}: damaged results store (schema_version "
                f"{meta.get('schema_version')!r} is not a number)"
            ) from exc
        found = max(user_version, meta_version)
        if found > SCHEMA_VERSION:
            raise StoreError(
                f"{self.path} was written by a newer sarsalab (store schema {found}; this "
                f"version reads up to {SCHEMA_VERSION}). Upgrade sarsalab or use another --store."
            )
        return not tables

    def _open_schema(self) -> None:
        conn = self._connection
        if not self._verify(*self._inspect()):
            return
        # Empty database: create the schema under a write lock, re-checking inside it in case
        # another process created the store between our look and the lock.
        with _write_transaction(conn):
            if self._verify(*self._inspect()):
                for statement in [*_SCHEMA.split(";"), _SWEEPS_TABLE]:
                    if statement.strip():
                        conn.execute(statement)
                conn.executemany(
                    "INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)",
                    [("app", _APP), ("schema_version", str(SCHEMA_VERSION))],
                )
                conn.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")

    # -- lifecycle --------------------------------------------------------------------------

    @property
    def _connection(self) -> sqlite3.Connection:
        if self._conn is None:
            raise StoreError(f"{self.path}: results store is closed")
        return self._conn

    def close(self) -> None:
        """Close the database connection (idempotent)."""
        if self._conn is not None:
            self._conn.close()
            self._conn = None

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"ResultStore({str(self.path)!r})"

    # -- writing ----------------------------------------------------------------------------

    def put(
        self,
        key: str,
        config: Mapping[str, Any],
        result: Mapping[str, Any],
        *,
        status: str = "ok",
        wall_time: float = 0.0,
        experiment: str | None = None,
    ) -> bool:
        """Store one finished run atomically; return False (writing nothing) if ``key`` exists.

        If the key exists and ``experiment`` is given, the run is only tagged with it. The run
        row and all its arrays go into one transaction, so an interrupt leaves all or nothing.

        Raises:
            ValueError: bad ``status``, or ``key`` is not ``config_key(config)``.
            TypeError: a config or result value cannot be stored (the message names it).
        """
        if status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {status!r}")
        config_json = _canonical_config(config)
        expected = hashlib.sha256(config_json.encode("utf-8")).hexdigest()
        if key != expected:
            raise ValueError(
                f"key {key!r} is not config_key(config) ({expected!r}); runs are keyed by the "
                "hash of their full configuration"
            )
        wall_time = float(wall_time)
        if not math.isfinite(wall_time):
            raise ValueError(f"wall_time must be finite, got {wall_time!r}")
        scalars, arrays = _split_result(result)
        scalars_json = _canonical_json(scalars)

        conn = self._connection
        with _write_transaction(conn):
            inserted = conn.execute(
                "INSERT OR IGNORE INTO runs "
                "(key, config, scalars, status, wall_time, experiment, created) "
                "VALUES (?, ?, ?, ?, ?, ?, ?)",
                (key, config_json, scalars_json, status, wall_time, experiment, _utc_now()),
            ).rowcount
            if inserted:
                conn.executemany(
                    "INSERT INTO arrays (key, name, dtype, shape, data) VALUES (?, ?, ?, ?, ?)",
                    [(key, *row) for row in arrays],
                )
            if experiment is not None:
                conn.execute(
                    "INSERT OR IGNORE INTO tags (key, experiment) VALUES (?, ?)", (key, experiment)
                )
        return bool(inserted)

    def tag(self, key: str, experiment: str) -> None:
        """Record that ``experiment`` uses the stored run ``key`` (no-op if already tagged).

        Raises:
            KeyError: no run with this key is stored.
        """
        if self.tag_many([key], experiment) == 0 and not self.has(key):
            raise KeyError(f"{self.path}: no stored run with key {key}")

    def tag_many(self, keys: Iterable[str], experiment: str) -> int:
        """Tag every stored run among ``keys`` with ``experiment`` in one transaction.

        Keys that are not stored are skipped. Returns the number of new tags.
        """
        keys = list(dict.fromkeys(keys))
        conn = self._connection
        added = 0
        with _write_transaction(conn):
            for chunk in _chunks(keys):
                marks = ",".join("?" * len(chunk))
                added += conn.execute(
                    "INSERT OR IGNORE INTO tags (key, experiment) "
                    f"SELECT key, ? FROM runs WHERE key IN ({marks})",
                    (experiment, *chunk),
                ).rowcount
        return added

    def add_sweep(self, experiments: str | Iterable[str], options: Mapping[str, Any]) -> int:
        """Record, in one transaction, that each of ``experiments`` was run with ``options``
        (a JSON-able dict; key order does not matter). Returns the number of new records;
        recording the same pair again is a no-op.

        Raises:
            TypeError: an option value cannot be written as JSON (the message names it).
        """
        names = [experiments] if isinstance(experiments, str) else list(experiments)
        if not isinstance(options, Mapping):
            raise TypeError(f"options must be a dict, got {type(options).__name__}")
        options_json = _canonical_json(_normalise_json(options, "options"))
        conn = self._connection
        added = 0
        with _write_transaction(conn):
            conn.execute(_SWEEPS_TABLE)
            now = _utc_now()
            for name in dict.fromkeys(names):
                added += conn.execute(
                    "INSERT OR IGNORE INTO sweeps (experiment, options, created) VALUES (?, ?, ?)",
                    (name, options_json, now),
                ).rowcount
        return added

    # -- reading ----------------------------------------------------------------------------

    def sweeps(self, experiments: str | Iterable[str] | None = None) -> list[dict[str, Any]]:
        """The distinct option sets recorded by :meth:`add_sweep` for any of ``experiments``
        (all experiments if None), in the order first recorded; ``[]`` for a store written
        before the ``sweeps`` table existed."""
        conn = self._connection
        exists = conn.execute(
            "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = 'sweeps'"
        ).fetchone()
        if exists is None:
            return []
        if experiments is None:
            rows = conn.execute("SELECT options FROM sweeps ORDER BY rowid").fetchall()
        else:
            names = [experiments] if isinstance(experiments, str) else list(experiments)
            if not names:
                return []
            marks = ",".join("?" * len(names))
            rows = conn.execute(
                f"SELECT options FROM sweeps WHERE experiment IN ({marks}) ORDER BY rowid",
                names,
            ).fetchall()
        return [json.loads(o) for o in dict.fromkeys(row[0] for row in rows)]

    def has(self, key: str) -> bool:
        """True if a run with this key is stored."""
        row = self._connection.execute("SELECT 1 FROM runs WHERE key = ?", (key,)).fetchone()
        return row is not None

    def done_keys(self, keys: Iterable[str]) -> set[str]:
        """Return the subset of ``keys`` that is already stored (chunked; fine for 100k keys)."""
        wanted = list(dict.fromkeys(keys))
        done: set[str] = set()
        conn = self._connection
        for chunk in _chunks(wanted):
            marks = ",".join("?" * len(chunk))
            done.update(
                row[0]
                for row in conn.execute(f"SELECT key FROM runs WHERE key IN ({marks})", chunk)
            )
        return done

    def run_times(self, keys: Iterable[str]) -> dict[str, Any]:
        """What the stored runs among ``keys`` cost, without loading them: ``runs`` (how
        many are stored), ``wall_time`` (the sum of their wall times, seconds), ``first``
        and ``last`` (the earliest and latest ``created``, None if none is stored)."""
        wanted = list(dict.fromkeys(keys))
        n, total, first, last = 0, 0.0, None, None
        conn = self._connection
        for chunk in _chunks(wanted):
            marks = ",".join("?" * len(chunk))
            c, s, lo, hi = conn.execute(
                "SELECT COUNT(*), TOTAL(wall_time), MIN(created), MAX(created) "
                f"FROM runs WHERE key IN ({marks})",
                chunk,
            ).fetchone()
            n += int(c)
            total += float(s)
            if lo is not None:
                first = lo if first is None else min(first, lo)
                last = hi if last is None else max(last, hi)
        return {"runs": n, "wall_time": total, "first": first, "last": last}

    def get(self, key: str) -> StoredRun | None:
        """Return the stored run with this key, or None."""
        runs = self._load("WHERE r.key = ?", (key,))
        return runs[0] if runs else None

    def get_cells(self, cells: Mapping[Any, Mapping[Any, list[dict]]]) -> tuple[dict, int]:
        """The stored runs of a two-level table of run configurations (``cells[a][b]`` a
        list of configurations, one per seed): the same table of stored runs, None where a
        run is absent, and how many are absent."""
        out: dict = {}
        missing = 0
        for a, per in cells.items():
            out[a] = {}
            for b, cfgs in per.items():
                rows = [self.get(config_key(c)) for c in cfgs]
                missing += sum(r is None for r in rows)
                out[a][b] = rows
        return out, missing

    def runs(self, experiment: str | None = None) -> list[StoredRun]:
        """All stored runs in insertion order, or only those tagged with ``experiment``."""
        if experiment is None:
            return self._load("", ())
        return self._load(
            "WHERE r.key IN (SELECT key FROM tags WHERE experiment = ?)", (experiment,)
        )

    def count(self, experiment: str | None = None) -> int:
        """Number of stored runs, or of runs tagged with ``experiment``."""
        if experiment is None:
            row = self._connection.execute("SELECT COUNT(*) FROM runs").fetchone()
        else:
            row = self._connection.execute(
                "SELECT COUNT(*) FROM tags WHERE experiment = ?", (experiment,)
            ).fetchone()
        return int(row[0])

    def experiments(self) -> dict[str, int]:
        """Map each experiment tag to its number of runs."""
        rows = self._connection.execute(
            "SELECT experiment, COUNT(*) FROM tags GROUP BY experiment ORDER BY experiment"
        )
        return {name: int(n) for name, n in rows}

    def _load(self, where: str, params: tuple) -> list[StoredRun]:
        conn = self._connection
        # One read transaction so runs and arrays come from the same snapshot.
        conn.execute("BEGIN")
        try:
            rows = conn.execute(
                "SELECT r.key, r.config, r.scalars, r.status, r.wall_time, r.created "
                f"FROM runs AS r {where} ORDER BY r.rowid",
                params,
            ).fetchall()
            arrays: dict[str, dict[str, np.ndarray]] = {}
            array_rows = conn.execute(
                "SELECT a.key, a.name, a.dtype, a.shape, a.data FROM arrays AS a "
                f"JOIN runs AS r ON r.key = a.key {where}",
                params,
            )
            for key, name, dtype, shape, data in array_rows:
                arrays.setdefault(key, {})[name] = _restore_array(dtype, shape, data)
        finally:
            conn.execute("COMMIT")
        out = []
        for key, config, scalars, status, wall_time, created in rows:
            result = json.loads(scalars)
            result.update(arrays.get(key, {}))
            out.append(
                StoredRun(
                    key=key,
                    config=json.loads(config),
                    result=result,
                    status=status,
                    wall_time=float(wall_time),
                    created=created,
                )
            )
        return out
