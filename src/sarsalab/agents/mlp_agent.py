"""The step-wise agent with the thesis's MLP: any of the thesis's rules over action values
from sigmoid networks with one trace per weight (chapter 3), one compiled call per
``begin`` / ``step`` (issue 13 §1; the equations in :mod:`sarsalab.agents.mlp`).

>>> agent = MLPAgent(2, CoarseCoding(4, [(-2.4, 2.4), (-3, 3), (-0.21, 0.21), (-3, 3)]),
...                  rule="modified", eta=0.5, lam=0.7, architecture="separate")
>>> a = agent.begin(obs)
>>> a = agent.step(reward, obs, terminated, truncated)

It has the public methods of :class:`sarsalab.agents.agent.Agent`, so
:func:`~sarsalab.agents.agent.fit` and :func:`~sarsalab.agents.agent.evaluate` run it.
The outputs are sigmoid units, so action values lie in ``(0, 1)``: payoffs and the
discount should keep the returns there, as the thesis's robot payoffs do.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from sarsalab import _rng
from sarsalab.agents import linear as L
from sarsalab.agents import mlp as M
from sarsalab.agents.agent import Direct, StepIO, agent_default, renamed_t_max
from sarsalab.approx.mlp import Layout, init_weights
from sarsalab.learners.connectionist import MLPParams
from sarsalab.rules import RULES
from sarsalab.validation import ConfigError, check_choice, check_int, check_range

__all__ = ["MLPAgent"]


#: the thesis's robot controller (section 4.3-4.4): the defaults the step-wise agent shares with
#: it, read from its record (their one home)
_ROBOT = MLPParams()


class MLPAgent(StepIO):
    """A rule (:data:`sarsalab.rules.RULES`, by the thesis's names; ``"modified"`` is
    SARSA(lambda)) over an MLP's action values (:mod:`sarsalab.approx.mlp`: ``hidden``
    sigmoid units, ``"separate"`` networks or one ``"multi"``-output network, weights
    uniform in ``[-init_scale, init_scale)`` from the seed's INIT stream) fed by
    ``inputs`` (:class:`~sarsalab.agents.mlp.ScaledInputs` or
    :class:`~sarsalab.agents.mlp.CoarseCoding`), with one accumulating trace per weight;
    ``corrected`` recomputes ``Q(x_{t+1}, a_{t+1})`` and its gradient after each update
    (fig. 3.2 step 5b), else they are those read when the action was chosen.  The policy:
    ``"boltzmann"`` with eq. A.2's schedule from ``t_max`` to ``t_min`` by ``beta``
    per step, ``"epsilon-greedy"`` or ``"greedy"``.  Defaults are the thesis's robot
    controller (section 4.3-4.4: eta = 2, lambda = 0.25, gamma = 0.99, 3 hidden units,
    separate networks, Boltzmann)."""

    def __init__(
        self,
        n_actions: int,
        inputs: M.ScaledInputs | M.CoarseCoding,
        *,
        rule: str = _ROBOT.rule,
        policy: str = "boltzmann",
        eta: float = _ROBOT.eta,
        lam: float = _ROBOT.lam,
        gamma: float = _ROBOT.gamma,
        hidden: int = _ROBOT.hidden,
        architecture: str = _ROBOT.architecture,
        corrected: bool = _ROBOT.corrected,
        epsilon: float = agent_default("epsilon"),
        t_max: float = _ROBOT.t_start,
        t_min: float = _ROBOT.t_end,
        beta: float = agent_default("beta"),
        init_scale: float = _ROBOT.init_scale,
        seed: int = 0,
        temperature: float | None = None,
    ) -> None:
        t_max = renamed_t_max(t_max, temperature)
        # the robot controller's fields are checked by its record (names, ranges, messages)
        MLPParams(
            rule=rule, eta=eta, lam=lam, gamma=gamma, hidden=hidden,
            architecture=architecture, corrected=corrected, init_scale=init_scale,
        )  # fmt: skip
        check_choice("policy", policy, L.POLICIES, "policies")
        if isinstance(n_actions, bool) or not isinstance(n_actions, (int, np.integer)):
            raise ConfigError(f"n_actions must be a positive integer, got {n_actions!r}")
        check_int("n_actions", int(n_actions), 1, M.MAX_ACTIONS)
        if not isinstance(inputs, (M.ScaledInputs, M.CoarseCoding)):
            raise ConfigError(
                "inputs must be a ScaledInputs or a CoarseCoding (sarsalab.agents.mlp), got "
                f"{type(inputs).__name__}"
            )
        check_range("epsilon", epsilon, 0.0, 1.0)
        check_range("t_max", t_max, 0.0, math.inf, lo_open=True)
        check_range("t_min", t_min, 0.0, math.inf, lo_open=True)
        check_range("beta", beta, 0.0, 1.0)
        check_int("seed", seed, 0)
        self.n_actions = int(n_actions)
        self.inputs = inputs
        self.layout = Layout(inputs.n_inputs, int(hidden), self.n_actions, architecture)
        self.config = {
            "rule": rule, "policy": policy, "eta": float(eta), "lam": float(lam),
            "gamma": float(gamma), "hidden": int(hidden), "architecture": architecture,
            "corrected": bool(corrected), "epsilon": float(epsilon),
            "t_max": float(t_max), "t_min": float(t_min), "beta": float(beta),
            "init_scale": float(init_scale), "seed": int(seed),
        }  # fmt: skip
        self._hy = M.pack(M.Hyper(
            eta=float(eta), gamma=float(gamma), lam=float(lam), t_max=float(t_max),
            t_min=float(t_min), beta=float(beta), epsilon=float(epsilon),
            rule=int(RULES[rule][0]), policy=int(L.POLICIES[policy]),
            n_actions=int(self.n_actions), corrected=int(bool(corrected)),
            n_in=int(inputs.n_inputs), n_hid=int(hidden),
        ))  # fmt: skip
        self._cod = inputs.record()
        lay = self.layout
        n, n_w = self.n_actions, lay.n_weights
        w = init_weights(lay, _rng.make_stream(int(seed), M.INIT), init_scale)
        self._net = M.Net(w, np.zeros(n_w))
        ints = np.zeros(5, dtype=np.int64)
        ints[M.S_DIVERGED] = -1
        floats = np.zeros(1)
        floats[M.S_TEMP] = t_max
        self._st = M.State(
            np.zeros((2, lay.n_in)), np.zeros((2, n * lay.n_hid)), np.zeros((2, n)),
            np.zeros((2, n)), np.zeros((2, n_w)), ints, floats,
            _rng.make_stream(int(seed), _rng.AGENT),
        )  # fmt: skip
        begin, step, values = M.kernels_for(lay, inputs.kind)
        self._begin, self._step, self._values = Direct(begin), Direct(step), Direct(values)
        self._obs = np.zeros(inputs.n_obs)

    # the three calls of an episode ----------------------------------------------------------

    def begin(self, obs: ArrayLike) -> int:
        """The first action of an episode from its first observation."""
        return self._check(self._begin(self._cod, self._net, self._hy, self._st, self._as_obs(obs)))

    def step(self, reward: float, obs: ArrayLike, terminated: bool, truncated: bool = False) -> int:
        """Learn from the last action's ``reward`` and next observation and return the next
        action (-1 after a terminal step).  Raises FloatingPointError naming the step when
        a TD error or an observation stops being finite (the run diverged)."""
        return self._check(self._step(self._cod, self._net, self._hy, self._st,
                                      self._as_obs(obs), float(reward), bool(terminated),
                                      bool(truncated)))  # fmt: skip

    def end(self) -> None:
        """End an episode early (the traces are cleared; the next call is ``begin``)."""
        self._net.e[:] = 0.0
        self._st.ints[M.S_LIVE] = 0

    # inspection -----------------------------------------------------------------------------

    @property
    def kernels(self) -> tuple:
        """The compiled ``(begin, step, values)`` (for loops that fuse them with a world)."""
        return self._begin.kernel, self._step.kernel, self._values.kernel

    @property
    def steps(self) -> int:
        """Updates made so far."""
        return int(self._st.ints[M.S_STEPS])

    @property
    def weights(self) -> np.ndarray:
        """The flat weight vector (:mod:`sarsalab.approx.mlp`'s layout; a view)."""
        return self._net.w

    @property
    def traces(self) -> np.ndarray:
        """The traces, one per weight (step size included; a view)."""
        return self._net.e

    def values(self, obs: ArrayLike) -> np.ndarray:
        """``Q(obs, a)`` for every action."""
        out = np.zeros(self.n_actions)
        self._values(self._cod, self._net, self._hy, self._st, self._as_obs(obs), out)
        return out
