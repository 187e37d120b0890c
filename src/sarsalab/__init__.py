"""sarsalab: G. A. Rummery's 1995 thesis *Problem Solving with Reinforcement Learning* as
fast, tested software.

The public entry points most users need::

    from sarsalab import load_track, train, evaluate_greedy, value_iteration, RULES
"""

from __future__ import annotations

__version__ = "0.1.0"

# before numba is imported: the compiled kernels' cache, named by their sources (_cache.py)
from sarsalab._cache import set_numba_cache_dir  # noqa: E402

set_numba_cache_dir()

from sarsalab.envs.racetrack import RaceTrack, Track, load_track  # noqa: E402
from sarsalab.learners.tabular import TrainResult, evaluate_greedy, train  # noqa: E402
from sarsalab.rules import RULES  # noqa: E402
from sarsalab.solvers import value_iteration  # noqa: E402

__all__ = [
    "RULES",
    "RaceTrack",
    "Track",
    "TrainResult",
    "__version__",
    "evaluate_greedy",
    "load_track",
    "train",
    "value_iteration",
]
