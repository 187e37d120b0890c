"""Writing result files safely.

Every writer here is *atomic*: the data go to a temporary file in the target's own directory,
which is flushed, fsynced and then moved onto the target with :func:`os.replace`.  A reader
therefore sees either the old file or the complete new one, never a half-written file, and an
interrupted or failing write leaves the previous content untouched and no temporary file behind.

- :func:`atomic_write_bytes`, :func:`atomic_write_text`: the primitives;
- :func:`write_json`: JSON with numpy scalars/arrays converted and NaN/inf written as ``null``;
- :func:`write_csv`: CSV through the :mod:`csv` module, floats at full (repr) precision;
- :func:`save_figure`: a matplotlib figure rendered to PNG in memory, then written atomically.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import stat
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "atomic_write_bytes",
    "atomic_write_text",
    "save_figure",
    "write_csv",
    "write_json",
]

_NEW_FILE_MODE = 0o644


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically and return the path.

    Parent directories are created.  The bytes go to ``.<name>.XXXX.tmp`` in the same directory,
    are flushed and fsynced, and the temporary file is then renamed onto ``path`` with
    :func:`os.replace` (atomic on POSIX and Windows).  On any exception the temporary file is
    removed and ``path`` keeps its previous content.  An existing target's permission bits are
    kept; a new file gets mode 0o644.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    try:
        mode = stat.S_IMODE(target.stat().st_mode)
    except FileNotFoundError:
        mode = _NEW_FILE_MODE
    tmp = tempfile.NamedTemporaryFile(  # closed by the with-block below
        dir=target.parent, delete=False, prefix=f".{target.name}.", suffix=".tmp"
    )
    tmp_path = Path(tmp.name)
    try:
        with tmp:
            tmp.write(data)
            tmp.flush()
            os.fsync(tmp.fileno())
        os.chmod(tmp_path, mode)
        os.replace(tmp_path, target)
    except BaseException:
        try:
            tmp_path.unlink()
        except FileNotFoundError:
            pass
        raise
    _fsync_dir(target.parent)
    return target


def atomic_write_text(path: str | os.PathLike[str], text: str, *, encoding: str = "utf-8") -> Path:
    """Write ``text`` (encoded with ``encoding``, no newline translation) atomically to ``path``."""
    return atomic_write_bytes(path, text.encode(encoding))


def _fsync_dir(directory: Path) -> None:
    """Best effort: make the rename itself durable (POSIX only; ignored where unsupported)."""
    if not hasattr(os, "O_DIRECTORY"):
        return
    try:
        fd = os.open(directory, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _jsonable(obj: Any) -> Any:
    """Recursively convert ``obj`` to plain JSON types; non-finite floats become ``None``."""
    if isinstance(obj, dict):
        return {_jsonable_key(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, np.generic):
        return _jsonable(obj.item())
    if isinstance(obj, float):  # also np.float64, a float subclass
        return float(obj) if math.isfinite(obj) else None
    return obj


def _jsonable_key(key: Any) -> str:
    """A dict key as JSON writes it (always a string), so that keys of mixed types sort."""
    if isinstance(key, np.generic):
        key = key.item()
    if isinstance(key, str):
        return key
    if isinstance(key, bool) or key is None:
        return json.dumps(key)
    if isinstance(key, int):
        return str(key)
    if isinstance(key, float):
        return repr(key) if math.isfinite(key) else str(key)
    raise TypeError(f"keys must be str, int, float, bool or None, not {type(key).__name__}")


def _json_default(obj: Any) -> Any:
    """``json.dumps`` hook for objects the pre-pass left alone (e.g. inside custom containers)."""
    if isinstance(obj, (np.ndarray, np.generic)):
        return _jsonable(obj)
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if isinstance(obj, (set, frozenset)):
        return _jsonable(sorted(obj))
    raise TypeError(f"Object of type {type(obj).__name__} is not JSON serializable")


def write_json(path: str | os.PathLike[str], obj: Any) -> Path:
    """Write ``obj`` as JSON (indent 2, sorted keys, trailing newline) atomically to ``path``.

    numpy scalars and arrays become Python numbers and (nested) lists, tuples become lists, and
    NaN/inf (Python or numpy) are written as ``null``, so the file is strict JSON.
    """
    text = json.dumps(
        _jsonable(obj), indent=2, sort_keys=True, default=_json_default, allow_nan=False
    )
    return atomic_write_text(path, text + "\n")


def _csv_field(value: Any) -> Any:
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, np.floating):
        return str(value)  # shortest repr that round-trips at the value's own precision
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        return repr(float(value))
    return value


def write_csv(
    path: str | os.PathLike[str], header: Sequence[str], rows: Iterable[Sequence[Any]]
) -> Path:
    """Write a CSV file (header line, then one line per row) atomically to ``path``.

    Floats are written with ``repr`` precision, so ``float(field)`` gives back the same value;
    numpy scalars are converted first; ``None`` becomes an empty field.  Lines end with ``\\n``.
    """
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(list(header))
    for row in rows:
        writer.writerow([_csv_field(v) for v in row])
    return atomic_write_text(path, buf.getvalue())


def save_figure(fig: Figure, path: str | os.PathLike[str], dpi: int = 120) -> Path:
    """Render ``fig`` to PNG in memory and write it atomically to ``path``."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return atomic_write_bytes(path, buf.getvalue())
