"""Saved robot controllers: the weights and the full configuration, loadable without pickle.

A controller file is a NumPy ``.npz`` archive (written atomically, compressed) holding

``weights``
    the flat float64 weight vector of the approximator (:mod:`sarsalab.approx.mlp`);
``config``
    a 0-d unicode array with one JSON object: ``format`` (this module's
    :data:`FORMAT`), ``world`` (:meth:`RobotWorld.to_dict`), ``params``
    (:meth:`MLPParams.to_dict`), ``n_trials``, ``seed`` and a ``summary`` of training.

:func:`load_controller` reads it with ``allow_pickle=False``, so opening a controller file
can never execute code, and checks every part before anything runs.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sarsalab.io import atomic_write_bytes
from sarsalab.validation import ConfigError

FORMAT = "sarsalab-robot-controller/1"


@dataclass(frozen=True)
class Controller:
    """A trained robot controller as read back from a file."""

    weights: np.ndarray
    world: dict[str, Any]
    params: dict[str, Any]
    n_trials: int
    seed: int
    summary: dict[str, Any]
    path: str = ""


def save_controller(
    path: str | os.PathLike[str],
    *,
    weights: np.ndarray,
    world: dict[str, Any],
    params: dict[str, Any],
    n_trials: int,
    seed: int,
    summary: dict[str, Any] | None = None,
) -> Path:
    """Write a controller file (atomically: a temporary name, then a rename)."""
    config = {
        "format": FORMAT,
        "world": world,
        "params": params,
        "n_trials": int(n_trials),
        "seed": int(seed),
        "summary": summary or {},
    }
    buf = io.BytesIO()
    np.savez_compressed(
        buf,
        weights=np.ascontiguousarray(weights, dtype=np.float64),
        config=np.array(json.dumps(config, sort_keys=True, default=float)),
    )
    return atomic_write_bytes(path, buf.getvalue())


def load_controller(path: str | os.PathLike[str]) -> Controller:
    """Read a controller file written by :func:`save_controller` (never unpickles).

    Raises:
        FileNotFoundError: no such file.
        ConfigError: the file is not a sarsalab controller, or a part of it is malformed
            (the message names the part).
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"no controller file at {p}")
    try:
        with np.load(p, allow_pickle=False) as z:
            names = set(z.files)
            missing = {"weights", "config"} - names
            if missing:
                raise ConfigError(
                    f"{p}: not a sarsalab controller (missing {', '.join(sorted(missing))})"
                )
            weights = np.array(z["weights"], dtype=np.float64)
            raw = str(z["config"][()])
    except (ValueError, OSError, zipfile.BadZipFile, EOFError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"{p}: not a sarsalab controller file ({exc})") from None
    try:
        config = json.loads(raw)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{p}: config is not valid JSON ({exc})") from None
    if not isinstance(config, dict) or config.get("format") != FORMAT:
        found = config.get("format") if isinstance(config, dict) else None
        raise ConfigError(f"{p}: config.format is {found!r}, expected {FORMAT!r}")
    for field, kind in (("world", dict), ("params", dict), ("n_trials", int), ("seed", int)):
        if not isinstance(config.get(field), kind):
            raise ConfigError(f"{p}: config.{field} is missing or not a {kind.__name__}")
    if weights.ndim != 1 or not np.isfinite(weights).all():
        raise ConfigError(f"{p}: weights must be a 1-D array of finite numbers")
    return Controller(
        weights=weights,
        world=config["world"],
        params=config["params"],
        n_trials=config["n_trials"],
        seed=config["seed"],
        summary=config.get("summary") or {},
        path=str(p),
    )


def learner_of(params: dict[str, Any]) -> tuple[Any, Callable, Callable]:
    """``(parameters, evaluate, trajectories)`` of a saved controller's ``params``: chapter
    4's :class:`~sarsalab.learners.connectionist.MLPParams` with ``evaluate_robot`` and
    ``trajectories`` (``learner`` "q" or absent, as in files written before chapter 5), or
    chapter 5's :class:`~sarsalab.learners.actor_critic.ACParams` with ``evaluate_ac`` and
    ``trajectories_ac``."""
    if params.get("learner", "q") != "q":
        from sarsalab.learners import actor_critic as ac

        return ac.ACParams(**params), ac.evaluate_ac, ac.trajectories_ac
    from sarsalab.learners.connectionist import MLPParams, evaluate_robot, trajectories

    q = {k: v for k, v in params.items() if k != "learner"}
    return MLPParams(**q), evaluate_robot, trajectories
