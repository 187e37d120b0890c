"""One compile of each kernel for all the pytest-xdist workers of a run (issue 11 part 5).

Most of a cold run is numba compiling, and the workers share numba's on-disk cache: a kernel
one worker compiled and saved, another loads in a fraction of a second.  But two workers that
reach the same kernel before either has saved it both compile it (about a third of the
compiling of a cold run, measured).  :func:`install` makes them take turns: a worker about to
compile a kernel first takes a lock of that kernel's cache entry (an ``flock``, released by
the kernel's end of compiling or by the process's death); a worker that finds it taken waits,
then finds the kernel in the cache and loads it.  The other workers' tests keep the cores
busy meanwhile (``dev.py test`` runs more workers than cores for that).

It also closes a race of numba's cache (0.68): saving an entry reads the index, picks the
first free data file number and writes both, so two processes saving two new entries of one
function at once can lose an entry or give both the same data file (one kernel's index entry
then points at another's machine code).  Saves of one function's entries take turns too.

Nothing compiled changes: the same compiler compiles the same kernels, only not twice at
once.  Processes the tests start (command-line runs, sweep workers, Ray) compile as before.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
import tempfile
from pathlib import Path

_LOCKS = Path(tempfile.gettempdir()) / f"sarsalab-numba-locks-{os.getuid()}"


@contextlib.contextmanager
def _locked(what: str):
    _LOCKS.mkdir(exist_ok=True)
    name = hashlib.sha256(what.encode()).hexdigest()[:32]
    with open(_LOCKS / name, "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def install() -> None:
    """Wrap numba's Dispatcher.compile and its cache's save (once per process)."""
    from numba.core import caching, sigutils
    from numba.core.dispatcher import Dispatcher

    if getattr(Dispatcher.compile, "_sarsalab_shared", False):
        return
    compile_ = Dispatcher.compile
    save = caching.IndexDataCacheFile.save

    def compile(self, sig):  # noqa: A001 (numba's name)
        cache = self._cache
        if not isinstance(cache, caching.FunctionCache):
            return compile_(self, sig)
        args, _ = sigutils.normalize_signature(sig)
        if tuple(args) in self.overloads:  # compiled or loaded in this process already
            return compile_(self, sig)
        key = cache._index_key(sig, self.targetctx.codegen())
        with _locked(repr((cache.cache_path, cache._cache_file._index_path, key))):
            return compile_(self, sig)

    def save_one_at_a_time(self, key, data):
        with _locked(self._index_path):
            return save(self, key, data)

    compile._sarsalab_shared = True
    Dispatcher.compile = compile
    caching.IndexDataCacheFile.save = save_one_at_a_time
