"""Tests for sarsalab.io: atomic writers, JSON/CSV encoding, figure saving."""

from __future__ import annotations

import csv
import json
import os
import struct

import numpy as np
import pytest
from matplotlib.figure import Figure

from sarsalab import io as sio

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _strict_json(text: str):
    def reject(token: str):
        raise AssertionError(f"non-standard JSON constant {token!r} in output")

    return json.loads(text, parse_constant=reject)


def test_atomic_write_bytes_creates_parents_and_leaves_no_temp(tmp_path):
    target = tmp_path / "a" / "b" / "out.bin"
    result = sio.atomic_write_bytes(target, b"\x00\x01hello")
    assert result == target
    assert target.read_bytes() == b"\x00\x01hello"
    assert sorted(p.name for p in target.parent.iterdir()) == ["out.bin"]


def test_atomic_write_text_overwrites_and_accepts_str_path(tmp_path):
    target = tmp_path / "t.txt"
    sio.atomic_write_text(str(target), "first\n")
    out = sio.atomic_write_text(str(target), "second – ünïcode\n")
    assert out == target
    assert target.read_text(encoding="utf-8") == "second – ünïcode\n"
    assert os.listdir(tmp_path) == ["t.txt"]


@pytest.mark.skipif(os.name == "nt", reason="POSIX permission bits")
def test_new_file_mode_and_existing_mode_kept(tmp_path):
    new = sio.atomic_write_bytes(tmp_path / "new", b"x")
    assert new.stat().st_mode & 0o777 == 0o644  # not the 0o600 of a NamedTemporaryFile
    old = tmp_path / "old"
    old.write_bytes(b"x")
    old.chmod(0o640)
    sio.atomic_write_bytes(old, b"y")
    assert old.stat().st_mode & 0o777 == 0o640


def test_failed_replace_keeps_previous_content_and_removes_temp(tmp_path, monkeypatch):
    target = tmp_path / "keep.json"
    sio.write_json(target, {"version": 1})
    before = target.read_bytes()

    def boom(src, dst):
        assert os.path.exists(src)  # the temp file was really written before the rename
        raise OSError("disk on fire")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="disk on fire"):
        sio.write_json(target, {"version": 2})
    assert target.read_bytes() == before
    assert os.listdir(tmp_path) == ["keep.json"]


def test_failure_while_writing_removes_temp_and_creates_nothing(tmp_path):
    target = tmp_path / "never.bin"
    with pytest.raises(TypeError):
        sio.atomic_write_bytes(target, "not bytes")  # type: ignore[arg-type]
    assert os.listdir(tmp_path) == []


def test_write_json_numpy_types_and_non_finite(tmp_path):
    obj = {
        "int": np.int64(3),
        "f32": np.float32(0.5),
        "f64": np.float64(0.1),
        "arr": np.arange(3, dtype=np.int16),
        "mat": np.array([[1.5, np.nan], [np.inf, -2.0]]),
        "nan": float("nan"),
        "neg_inf": -np.inf,
        "np_nan": np.float64("nan"),
        "flag": np.bool_(True),
        "tuple": (1, np.int8(2)),
        "nested": {"b": [np.float32(np.nan), None, "s"]},
        np.int64(7): "numpy key",
    }
    path = sio.write_json(tmp_path / "r.json", obj)
    text = path.read_text()
    assert text.endswith("\n")
    data = _strict_json(text)
    assert data == {
        "int": 3,
        "f32": 0.5,
        "f64": 0.1,
        "arr": [0, 1, 2],
        "mat": [[1.5, None], [None, -2.0]],
        "nan": None,
        "neg_inf": None,
        "np_nan": None,
        "flag": True,
        "tuple": [1, 2],
        "nested": {"b": [None, None, "s"]},
        "7": "numpy key",
    }
    assert type(data["int"]) is int and type(data["flag"]) is bool
    # sorted keys, indent 2
    assert text == json.dumps(data, indent=2, sort_keys=True) + "\n"


def test_write_json_rejects_unknown_types(tmp_path):
    with pytest.raises(TypeError):
        sio.write_json(tmp_path / "bad.json", {"x": object()})
    assert os.listdir(tmp_path) == []


def test_write_csv_round_trips(tmp_path):
    header = ["name", "value", "count", "note"]
    rows = [
        ["a", 0.1, 1, "plain"],
        ["b, with comma", 1 / 3, np.int32(5), 'quote " inside'],
        ["c", np.float64(2 / 3), np.int64(-7), "multi\nline"],
        ["d", 1e-300, 0, None],
        ["e", float("inf"), 2, ""],
    ]
    path = sio.write_csv(tmp_path / "t.csv", header, iter(rows))
    text = path.read_text()
    assert "np.float64" not in text and "np.int" not in text
    with path.open(newline="") as fh:
        back = list(csv.reader(fh))
    assert back[0] == header
    assert len(back) == len(rows) + 1
    for orig, got in zip(rows, back[1:], strict=True):
        assert got[0] == orig[0]
        assert float(got[1]) == float(orig[1])  # exact: repr precision
        assert int(got[2]) == int(orig[2])
        assert got[3] == ("" if orig[3] is None else orig[3])
    assert back[1][1] == "0.1"


def _png_size(data: bytes) -> tuple[int, int]:
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def test_save_figure_writes_png_at_requested_dpi(tmp_path):
    fig = Figure(figsize=(4, 3))
    fig.add_subplot().plot([0, 1, 2], [2, 0, 1])
    path = sio.save_figure(fig, tmp_path / "figs" / "f.png", dpi=50)
    data = path.read_bytes()
    assert data.startswith(PNG_SIGNATURE)
    assert _png_size(data) == (200, 150)
    sio.save_figure(fig, path)  # default dpi 120, overwriting
    assert _png_size(path.read_bytes()) == (480, 360)
    assert os.listdir(path.parent) == ["f.png"]
