"""Step-wise agents: the thesis's rules on any environment (issue 13).

:class:`Agent` (linear action values: tables, tile coding, RBF lattices) and
:class:`MLPAgent` (chapter 3's networks with one trace per weight, fed by scaled inputs
or the thesis's coarse coding); :func:`fit` and :func:`evaluate` over Gymnasium;
featurisers in :mod:`sarsalab.agents.features` and :mod:`sarsalab.agents.mlp`."""

from sarsalab.agents.agent import SOLVED, Agent, FitResult, evaluate, fit, solved_at
from sarsalab.agents.features import RBF, DiscreteTable, GridTable, StateRows, Tiles
from sarsalab.agents.mlp import CoarseCoding, ScaledInputs
from sarsalab.agents.mlp_agent import MLPAgent

__all__ = [
    "RBF",
    "SOLVED",
    "Agent",
    "CoarseCoding",
    "DiscreteTable",
    "StateRows",
    "FitResult",
    "GridTable",
    "MLPAgent",
    "ScaledInputs",
    "Tiles",
    "evaluate",
    "fit",
    "solved_at",
]
