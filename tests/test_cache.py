"""The compiled kernels' cache folder is named by the kernels' sources (sarsalab._cache):
numba itself would keep loading a kernel whose inlined helpers in another file changed."""

from __future__ import annotations

import os
import subprocess
import sys

from sarsalab import _cache


def _tree(tmp_path, kernel: str, other: str):
    (tmp_path / "sub").mkdir(exist_ok=True)
    (tmp_path / "sub" / "kernels.py").write_text(f"from numba import njit\n{kernel}\n")
    (tmp_path / "cli.py").write_text(other)
    return _cache.kernel_sources_hash(tmp_path)


def test_hash_follows_the_files_that_use_numba_only(tmp_path):
    a = _tree(tmp_path, "X = 1", "print(1)")
    assert _tree(tmp_path, "X = 1", "print(2)") == a  # a file without numba: same kernels
    b = _tree(tmp_path, "X = 2", "print(2)")  # a helper of a kernel changed
    assert b != a and len(b) == 16
    assert _tree(tmp_path, "X = 1", "print(1)") == a  # the same sources, the same folder


def test_the_users_choice_is_kept(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    assert _cache.set_numba_cache_dir(tmp_path) is None
    assert os.environ["NUMBA_CACHE_DIR"] == str(tmp_path / "mine")
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    _tree(tmp_path, "X = 3", "")
    folder = _cache.set_numba_cache_dir(tmp_path)
    h = _cache.kernel_sources_hash(tmp_path)
    assert folder == str(tmp_path / "__pycache__" / f"numba-{h}") == os.environ["NUMBA_CACHE_DIR"]


def test_importing_sarsalab_points_numba_at_the_folder():
    """In a new process without NUMBA_CACHE_DIR, numba (imported by sarsalab) caches into
    the folder of this tree's kernel sources."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    code = (
        "import os, sarsalab, numba.core.config as c; "
        "print(os.environ['NUMBA_CACHE_DIR']); print(c.CACHE_DIR)"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout.split()  # fmt: skip
    root = os.path.dirname(_cache.__file__)
    want = os.path.join(
        root, "__pycache__", f"numba-{_cache.kernel_sources_hash(_cache.Path(root))}"
    )
    assert out == [want, want]
