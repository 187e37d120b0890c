"""Where numba keeps the compiled kernels: a folder named by the kernels' sources.

numba's on-disk cache (``cache=True``) checks only the source file that defines a kernel:
when a function it inlines or calls from another file changes (the robot world's
``envs/robot/kernels.py`` inside ``learners/connectionist.py``'s training loop, for
example), the cached kernel is still loaded, and it computes what the old code computed.
A checkout updated by ``git pull`` or a merge, which rewrites only the files that changed,
then gives numbers that no longer follow from the code.

So unless the user has chosen a ``NUMBA_CACHE_DIR``, sarsalab sets it, before numba is
imported, to ``__pycache__/numba-<hash>`` beside the package, the hash taken over every
source file of the package that uses numba: any change to any kernel gives a new folder
and a clean compile of every kernel; an unchanged tree keeps its cache.  Where the package
folder cannot be written (a system-wide install) the folder goes under the user's cache
directory instead.  Old folders are not deleted (a process of the old code may still be
using one); they can be removed at any time.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

__all__ = ["kernel_sources_hash", "set_numba_cache_dir"]


def kernel_sources_hash(root: Path) -> str:
    """A hash of the names and contents of the ``.py`` files under ``root`` that use
    numba (a file that does not mention it cannot change a compiled kernel)."""
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        data = p.read_bytes()
        if b"numba" in data:
            h.update(p.relative_to(root).as_posix().encode() + b"\0" + data + b"\0")
    return h.hexdigest()[:16]


def set_numba_cache_dir(root: Path | None = None) -> str | None:
    """Set ``NUMBA_CACHE_DIR`` for the package at ``root`` (this one by default) unless it
    is set already; returns the folder set, or None if the user's choice was kept."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    root = Path(__file__).resolve().parent if root is None else Path(root)
    name = f"numba-{kernel_sources_hash(root)}"
    if os.access(root, os.W_OK):
        folder = root / "__pycache__" / name
    else:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(Path.home(), ".cache")
        folder = Path(base) / "sarsalab" / name
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    return str(folder)
