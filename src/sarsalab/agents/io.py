"""Saved agents: weights, the featuriser's arrays (a hashed tile coder's index table
included) and the full configuration, loadable without pickle.

An agent file is a NumPy ``.npz`` archive (written to a temporary name, then renamed)
holding ``weights`` (``(n_actions, size)``, or an :class:`MLPAgent`'s or
:class:`ACAgent`'s flat vector), one ``feat.<name>`` array per field of the featuriser's
(or input coding's) record, and ``config``: a 0-d unicode array with one JSON object —
``format`` (:data:`FORMAT`), ``env_id``, ``n_actions`` (an ACAgent's: its action
dimension), ``learner`` (``linear``, ``mlp`` or ``ac``), ``features`` (the featuriser's or
coding's ``spec()``), ``agent`` (the agent's ``config``), for ``ac`` also
``action_low`` and ``action_high`` (the Box's bounds), and a ``summary`` of training.

It also holds the agent's learning state, one ``state.<record>.<field>`` array per array of
its per-step records (traces and their bookkeeping, the current step's features, values
and action, the counters, the random stream's state; an ACAgent's restart remedy and
greedy-tie stream too), so a loaded agent goes on learning exactly as the saved one would
have: the same numbers as a run never interrupted.  A file without them (written before
they were saved) loads with a fresh state: the weights, then the seed's stream again.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from sarsalab.agents.ac_agent import ACAgent
from sarsalab.agents.agent import Agent
from sarsalab.agents.features import features_from_spec
from sarsalab.agents.linear_ac import LinearACAgent
from sarsalab.agents.mlp import inputs_from_spec
from sarsalab.agents.mlp_agent import MLPAgent
from sarsalab.io import atomic_write_bytes
from sarsalab.validation import ConfigError

__all__ = ["FORMAT", "is_agent_file", "load_agent", "save_agent"]

FORMAT = "sarsalab-agent/1"


def save_agent(path: str | os.PathLike[str], agent: Agent, *, env_id: str,
               summary: dict[str, Any] | None = None) -> Path:  # fmt: skip
    """Write ``agent`` to ``path`` (atomically)."""
    ac = isinstance(agent, ACAgent)
    linear_ac = isinstance(agent, LinearACAgent)
    mlp = ac or isinstance(agent, MLPAgent)  # both fed by an input coding
    kind = "ac" if ac else "linear-ac" if linear_ac else "mlp" if mlp else "linear"
    config = {
        "format": FORMAT, "env_id": env_id,
        "n_actions": agent.action_dim if ac or linear_ac else agent.n_actions,
        "learner": kind,
        "features": agent.inputs.spec() if mlp else agent.features.spec(),
        "agent": agent.config, "summary": summary or {},
    }  # fmt: skip
    if ac or linear_ac:
        config["action_low"] = agent.low.tolist()
        config["action_high"] = agent.high.tolist()
    arrays = {"weights": agent.weights.copy(), "config": np.array(json.dumps(config))}
    for name, arr in _leaves(agent._cod if mlp else agent._feat, "feat"):
        arrays[name] = arr
    for name, arr in _state_arrays(agent):
        arrays[name] = arr
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return atomic_write_bytes(path, buf.getvalue())


#: featuriser arrays that only cache what the others determine (a tile coder's memo)
_CACHES = {"feat.memo"}


def _state_records(agent: Agent) -> dict[str, Any]:
    """The agent's per-step records (name -> a named tuple of arrays): everything that
    changes as it learns except the weights, which the file holds as ``weights``."""
    if isinstance(agent, ACAgent):
        return {"net": agent._net, "st": agent._st, "restart": agent._restart,
                "eval": (agent._eval_rng,)}  # fmt: skip
    if isinstance(agent, MLPAgent):
        return {"net": agent._net, "st": agent._st}
    if isinstance(agent, LinearACAgent):
        return {"net": agent._net, "st": agent._st, "eval": agent._gst}
    return {"lin": agent._lin, "st": agent._st}


def _state_arrays(agent: Agent):
    """``(name, array)`` of the learning state (:func:`_state_records`), the weights and
    the scalar fields (constants of the run) left out."""
    for rec_name, record in _state_records(agent).items():
        fields = getattr(record, "_fields", None) or [str(i) for i in range(len(record))]
        for name, part in zip(fields, record, strict=True):
            if isinstance(part, np.ndarray) and not (rec_name in ("net", "lin") and name == "w"):
                yield f"state.{rec_name}.{name}", part


def _leaves(record, prefix: str):
    """``(dotted name, array)`` of every array in a (nested) named tuple of arrays."""
    for name, part in zip(record._fields, record, strict=True):
        if hasattr(part, "_fields"):
            yield from _leaves(part, f"{prefix}.{name}")
        else:
            yield f"{prefix}.{name}", part


def is_agent_file(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is an agent file (not, say, a robot controller)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            return "config" in z and json.loads(str(z["config"])).get("format") == FORMAT
    except (OSError, ValueError, zipfile.BadZipFile, json.JSONDecodeError):
        return False


def load_agent(path: str | os.PathLike[str]) -> tuple[Agent, dict[str, Any]]:
    """``(agent, config)`` from an agent file, checked before anything runs (ConfigError
    naming the file and the part that is wrong)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            files = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile) as e:
        raise ConfigError(f"{path}: not an agent file ({e})") from None
    try:
        config = json.loads(str(files["config"]))
    except (KeyError, json.JSONDecodeError):
        raise ConfigError(f"{path}: no readable config in the file") from None
    if config.get("format") != FORMAT:
        raise ConfigError(f"{path}: format {config.get('format')!r}, expected {FORMAT!r}")
    for key in ("env_id", "n_actions", "features", "agent"):
        if key not in config:
            raise ConfigError(f"{path}: the config lacks {key!r}")
    kind = config.get("learner", "linear")
    if kind != "ac" and "temperature" in config["agent"]:
        # files written before the Boltzmann schedule's start took eq. A.2's name t_max
        config["agent"]["t_max"] = config["agent"].pop("temperature")
    if kind in ("ac", "linear-ac"):
        try:
            lo, hi = config["action_low"], config["action_high"]
        except KeyError:
            raise ConfigError(f"{path}: the config lacks the action bounds") from None
        if len(lo) != int(config["n_actions"]):
            raise ConfigError(f"{path}: the action bounds do not match n_actions")
    if kind == "ac":
        agent = ACAgent(lo, hi, inputs_from_spec(config["features"]), **config["agent"])
        record = agent._cod
    elif kind == "linear-ac":
        agent = LinearACAgent(lo, hi, features_from_spec(config["features"]), **config["agent"])
        record = agent._feat
    elif kind == "mlp":
        agent = MLPAgent(int(config["n_actions"]), inputs_from_spec(config["features"]),
                         **config["agent"])  # fmt: skip
        record = agent._cod
    else:
        agent = Agent(int(config["n_actions"]), features_from_spec(config["features"]),
                      **config["agent"])  # fmt: skip
        record = agent._feat
    w = files.get("weights")
    if w is None or w.shape != agent.weights.shape or not np.all(np.isfinite(w)):
        raise ConfigError(
            f"{path}: weights must be finite and shaped {agent.weights.shape}, got "
            f"{None if w is None else w.shape}"
        )
    agent.weights[...] = w
    for name, arr in _leaves(record, "feat"):
        saved = files.get(name)
        if saved is None and name in _CACHES:
            continue  # a file written before the cache existed: it starts empty
        if saved is None or saved.shape != arr.shape or saved.dtype != arr.dtype:
            raise ConfigError(f"{path}: the featuriser's array {name!r} is missing or reshaped")
        arr[...] = saved
    state = list(_state_arrays(agent))
    present = [name for name, _ in state if name in files]
    if present and len(present) != len(state):
        missing = sorted({name for name, _ in state} - set(present))
        raise ConfigError(f"{path}: the learning state lacks {', '.join(missing)}")
    for name, arr in state if present else ():
        saved = files[name]
        if name == "state.lin.dw" and arr.size == 0 and not np.any(saved):
            continue  # a file of before: a table-sized dw of zeros, which no longer exists
        if saved.shape != arr.shape or saved.dtype != arr.dtype:
            raise ConfigError(
                f"{path}: the learning state's array {name!r} is shaped {saved.shape} "
                f"({saved.dtype}), expected {arr.shape} ({arr.dtype})"
            )
        arr[...] = saved
    return agent, config
