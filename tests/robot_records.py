"""Records for the tests that call the robot world's kernels on hand-made arrays."""

from __future__ import annotations

import numpy as np

from sarsalab.envs import robot as R


def world(wp, meta, segs=None, circs=None, bounds=None) -> R.World:
    """The ``World`` of these arrays; those the kernel under test does not read may be
    left out (they are then empty)."""
    return R.World(
        wp,
        meta,
        np.zeros((0, 4)) if segs is None else segs,
        np.zeros((0, 3)) if circs is None else circs,
        np.zeros((0, 3)) if bounds is None else bounds,
    )


def body(pose) -> R.Body:
    """A ``Body`` at ``pose`` (the array itself, so the kernels move it in place)."""
    return R.Body(pose, np.zeros(R.N_RAW))
