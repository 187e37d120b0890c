"""Step-wise agents: the thesis's rules on any environment (issue 13).

:class:`Agent` (linear action values: tables, tile coding, RBF lattices) and
:class:`MLPAgent` (chapter 3's networks with one trace per weight, fed by scaled inputs
or the thesis's coarse coding) for Discrete actions; chapter 5's AHC, SRV and Q-AHC for a
bounded Box of actions over linear features (:class:`LinearACAgent`) or sigmoid networks
(:class:`ACAgent`); :func:`fit` and :func:`evaluate` over Gymnasium; featurisers in
:mod:`sarsalab.agents.features` and :mod:`sarsalab.agents.mlp`; what is chosen where the
user gives nothing in :mod:`sarsalab.agents.setup`."""

from sarsalab.agents.ac_agent import ACAgent
from sarsalab.agents.agent import SOLVED, Agent, FitResult, evaluate, fit, solved_at
from sarsalab.agents.features import RBF, DiscreteTable, GridTable, StateRows, Tiles
from sarsalab.agents.linear_ac import LinearACAgent
from sarsalab.agents.mlp import CoarseCoding, ScaledInputs
from sarsalab.agents.mlp_agent import MLPAgent

__all__ = [
    "ACAgent",
    "RBF",
    "SOLVED",
    "Agent",
    "CoarseCoding",
    "DiscreteTable",
    "StateRows",
    "FitResult",
    "GridTable",
    "LinearACAgent",
    "MLPAgent",
    "ScaledInputs",
    "Tiles",
    "evaluate",
    "fit",
    "solved_at",
]
