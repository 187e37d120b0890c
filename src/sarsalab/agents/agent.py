"""The step-wise agent: any of the thesis's rules over a linear approximator, with a trace
kind and a policy, one compiled call per ``begin`` / ``step`` (issue 13 §1).

>>> agent = Agent(n_actions=3, features=GridTable((-1.2, -0.07), (0.6, 0.07), (8, 8)),
...               rule="modified", trace="replacing", eta=0.1, lam=0.9, epsilon=0.0)
>>> a = agent.begin(obs)
>>> a = agent.step(reward, obs, terminated, truncated)

:func:`fit` runs an agent on a Gymnasium environment for a number of episodes or steps.
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass, field

import numpy as np

from sarsalab import _rng
from sarsalab.agents import linear as L
from sarsalab.agents.features import start_weight
from sarsalab.agents.featurize import FAMILY
from sarsalab.criteria import AT_LEAST, first_window_meeting
from sarsalab.rules import MODIFIED, Q_LAMBDA, RULES, SUMMATION_Q_LAMBDA
from sarsalab.validation import ConfigError, check_choice, check_range

__all__ = ["SOLVED", "Agent", "Direct", "FitResult", "StepIO", "evaluate", "fit", "solved_at"]

#: the rules with two TD errors per step (fig. 3.4): a dutch or true online trace mixes the
#: newest gradient into the trace before the update, which one error per step assumes
_TWO_ERRORS = (Q_LAMBDA, SUMMATION_Q_LAMBDA)
_KERNELS: dict = {}


#: Gymnasium's thresholds for "solved": the mean return over 100 consecutive episodes
SOLVED = {"CartPole-v1": 475.0, "MountainCar-v0": -110.0, "Acrobot-v1": -100.0}


def solved_at(returns, threshold: float, window: int = 100) -> int | None:
    """The number of episodes after which the mean return of the last ``window`` episodes
    first reaches ``threshold`` (None if it never does); the mean compared exactly
    (:func:`sarsalab.criteria.first_window_meeting`), so the same on every processor."""
    return first_window_meeting(returns, window, AT_LEAST, threshold)


class Direct:
    """A compiled kernel called through its compiled entry point once the argument types
    are known: numba's dispatcher types every argument on each call, which for records of
    arrays costs several times the step itself; the agent's arguments never change type."""

    __slots__ = ("kernel", "entry")

    def __init__(self, kernel) -> None:
        self.kernel = kernel
        self.entry = None

    def __call__(self, *args):
        if self.entry is not None:
            return self.entry(*args)
        out = self.kernel(*args)
        sig = tuple(self.kernel.typeof_pyval(a) for a in args)
        self.entry = self.kernel.overloads[sig].entry_point
        return out


def _kernels(family: int) -> tuple:
    if family not in _KERNELS:
        _KERNELS[family] = L.make_kernels(family)
    return _KERNELS[family]


def renamed_t_max(t_max: float, temperature: float | None) -> float:
    """The Boltzmann schedule's start: ``t_max``, eq. A.2's T_max, the name the race track's
    :class:`~sarsalab.learners.tabular.TableParams` gives it too; ``temperature`` is the
    name it had before (agent files and callers of before still work; a warning says the
    new name)."""
    if temperature is None:
        return t_max
    import warnings

    warnings.warn("the agents' 'temperature' is now 't_max' (eq. A.2's T_max, as the race "
                  "track's TableParams names it)", DeprecationWarning, stacklevel=3)  # fmt: skip
    return temperature


class StepIO:
    """What every step-wise agent does around its compiled call: copy the observation into
    its float64 buffer ``self._obs`` and turn the kernels' status codes into errors."""

    def _as_obs(self, obs) -> np.ndarray:
        """``obs`` copied into the agent's float64 buffer (the compiled steps check that it
        is finite); the cheap path first, since it runs every step."""
        o = self._obs
        try:
            o[:] = obs
        except (ValueError, TypeError):
            arr = np.asarray(obs, dtype=np.float64).reshape(-1)
            if arr.shape[0] != o.shape[0]:
                raise ConfigError(
                    f"observation has {arr.shape[0]} values, expected {o.shape[0]}"
                ) from None
            o[:] = arr
        return o

    def _check(self, a: int) -> int:
        if a == -2:
            raise FloatingPointError(
                f"diverged: a TD error stopped being finite at step {self.steps}"
            )
        if a == -3:
            raise FloatingPointError(f"diverged: a non-finite observation at step {self.steps}")
        return a


def agent_default(name: str):
    """The default of :class:`Agent`'s keyword ``name``: the one home of the linear agent's
    defaults is its signature, which the other agents (``MLPAgent``'s exploration) and
    :mod:`sarsalab.agents.setup` read instead of writing the numbers again."""
    return inspect.signature(Agent).parameters[name].default


class Agent(StepIO):
    """A rule (:data:`sarsalab.rules.RULES`, by the thesis's names; ``"modified"`` is
    SARSA(lambda)), linear action values over ``features``, a trace (accumulating,
    replacing, dutch, true-online) and a policy (``"boltzmann"`` with eq. A.2's schedule
    from ``t_max`` to ``t_min`` by ``beta`` per step, ``"epsilon-greedy"``,
    ``"greedy"``); ``eta`` is the step size per feature, ``trace_floor`` the magnitude at
    or below which a trace entry is dropped (0: exact).  ``hold_updates`` keeps the
    weights fixed within an episode and applies its increments at the end (the off-line
    form; with accumulating traces it is the off-line lambda-return algorithm)."""

    def __init__(
        self,
        n_actions: int,
        features,
        *,
        rule: str = "modified",
        trace: str = "accumulating",
        policy: str = "epsilon-greedy",
        eta: float = 0.1,
        lam: float = 0.9,
        gamma: float = 1.0,
        epsilon: float = 0.1,
        t_max: float = 0.05,
        t_min: float = 0.01,
        beta: float = 0.9999,
        clear_others: bool = False,
        trace_floor: float = 0.0,
        initial_value: float = 0.0,
        hold_updates: bool = False,
        seed: int = 0,
        temperature: float | None = None,
    ) -> None:
        t_max = renamed_t_max(t_max, temperature)
        check_choice("rule", rule, RULES, "rules")
        check_choice("trace", trace, L.TRACES, "traces")
        check_choice("policy", policy, L.POLICIES, "policies")
        if not isinstance(n_actions, (int, np.integer)) or n_actions < 1:
            raise ConfigError(f"n_actions must be a positive integer, got {n_actions!r}")
        check_range("eta", eta, 0.0, math.inf, lo_open=True)
        check_range("lam", lam, 0.0, 1.0)
        check_range("gamma", gamma, 0.0, 1.0)
        check_range("epsilon", epsilon, 0.0, 1.0)
        check_range("t_max", t_max, 0.0, math.inf, lo_open=True)
        check_range("t_min", t_min, 0.0, math.inf, lo_open=True)
        check_range("beta", beta, 0.0, 1.0)
        check_range("trace_floor", trace_floor, 0.0, math.inf)
        rid = RULES[rule][0]
        if trace in ("dutch", "true-online") and rid in _TWO_ERRORS:
            raise ConfigError(
                f"trace {trace!r} needs a rule with one TD error per step; {rule!r} applies "
                "two (fig. 3.4): use accumulating or replacing traces"
            )
        if trace == "true-online" and rid != MODIFIED:
            raise ConfigError(
                f"trace 'true-online' is defined here for rule 'modified' (SARSA(lambda)) "
                f"only: its Q_old is the selected next action's value, which {rule!r} does "
                "not bootstrap from"
            )
        if hold_updates and trace in ("dutch", "true-online"):
            raise ConfigError(
                f"hold_updates needs accumulating or replacing traces; {trace!r} traces are "
                "defined for on-line updates"
            )
        if trace == "replacing" and not features.binary:
            raise ConfigError(
                f"trace 'replacing' needs binary features (a table or tile coding); "
                f"{type(features).__name__} has real-valued ones"
            )
        self.n_actions = int(n_actions)
        self.features = features
        self.config = {
            "rule": rule, "trace": trace, "policy": policy, "eta": float(eta),
            "lam": float(lam), "gamma": float(gamma), "epsilon": float(epsilon),
            "t_max": float(t_max), "t_min": float(t_min), "beta": float(beta),
            "clear_others": bool(clear_others), "trace_floor": float(trace_floor),
            "initial_value": float(initial_value), "hold_updates": bool(hold_updates),
            "seed": int(seed),
        }  # fmt: skip
        nf, k, n = features.size, features.max_active, self.n_actions
        self._hy = L.pack(L.Hyper(
            eta=float(eta), gamma=float(gamma), lam=float(lam), t_max=float(t_max),
            t_min=float(t_min), beta=float(beta), epsilon=float(epsilon),
            trace_floor=float(trace_floor), rule=int(rid), trace=int(L.TRACES[trace]),
            policy=int(L.POLICIES[policy]), n_actions=int(n), n_features=int(nf),
            clear_others=int(bool(clear_others)), hold_updates=int(bool(hold_updates)),
            kind=int(features.kind),
        ))  # fmt: skip
        self._feat = features.record()
        # an initial value v spread over the k active features of a binary coder
        w0 = start_weight(features, initial_value)
        # the held increments exist only when they are held: the end of an episode applies
        # them in one pass over dw, which would otherwise cost a pass over the whole table
        # (2**20 entries a tiling's worth of actions) per episode for nothing
        self._lin = L.Linear(
            np.full(n * nf, w0), np.zeros(n * nf), np.zeros(n * nf, dtype=np.int64),
            np.full(n * nf, -1, dtype=np.int64), np.zeros(n * nf if hold_updates else 0),
        )  # fmt: skip
        floats = np.zeros(2)
        floats[L.S_TEMP] = t_max
        ints = np.zeros(5, dtype=np.int64)
        ints[L.S_DIVERGED] = -1
        self._st = L.State(
            np.zeros((2, k), dtype=np.int64), np.zeros((2, k)), np.zeros(2, dtype=np.int64),
            np.zeros((2, n)), np.zeros((2, n)), ints, floats, _rng.make_stream(seed, _rng.AGENT),
        )  # fmt: skip
        begin, step, values = _kernels(FAMILY[features.kind])
        self._begin, self._step, self._values = Direct(begin), Direct(step), Direct(values)
        self._obs = np.zeros(features.n_obs)

    # the three calls of an episode ----------------------------------------------------------

    def begin(self, obs) -> int:
        """The first action of an episode from its first observation."""
        return self._check(
            self._begin(self._feat, self._lin, self._hy, self._st, self._as_obs(obs))
        )

    def step(self, reward: float, obs, terminated: bool, truncated: bool = False) -> int:
        """Learn from the last action's ``reward`` and next observation and return the next
        action (-1 after a terminal step).  Raises FloatingPointError naming the step when
        a TD error stops being finite (the run diverged)."""
        return self._check(self._step(self._feat, self._lin, self._hy, self._st,
                                      self._as_obs(obs), float(reward), bool(terminated),
                                      bool(truncated)))  # fmt: skip

    def end(self) -> None:
        """End an episode early (the traces are cleared; the next call is ``begin``)."""
        L.clear_traces(self._lin, self._st)

    # inspection -----------------------------------------------------------------------------

    @property
    def kernels(self) -> tuple:
        """The compiled ``(begin, step, values)`` (for loops that fuse them with a world)."""
        return self._begin.kernel, self._step.kernel, self._values.kernel

    @property
    def steps(self) -> int:
        """Updates made so far."""
        return int(self._st.ints[L.S_STEPS])

    @property
    def weights(self) -> np.ndarray:
        """The weights, shaped ``(n_actions, features.size)`` (a view)."""
        return self._lin.w.reshape(self.n_actions, self.features.size)

    @property
    def traces(self) -> np.ndarray:
        """The traces (step size included), shaped as :attr:`weights` (a view)."""
        return self._lin.z.reshape(self.n_actions, self.features.size)

    def values(self, obs) -> np.ndarray:
        """``Q(obs, a)`` for every action."""
        out = np.zeros(self.n_actions)
        self._values(self._feat, self._lin, self._hy, self._st, self._as_obs(obs), out)
        return out


@dataclass
class FitResult:
    """Per-episode returns and lengths of :func:`fit`; ``diverged`` names the step where a
    run stopped being finite (None if it did not)."""

    returns: list = field(default_factory=list)
    lengths: list = field(default_factory=list)
    diverged: str | None = None


def fit(env, agent: Agent, *, episodes: int | None = None, steps: int | None = None,
        seed: int | None = None) -> FitResult:  # fmt: skip
    """Run ``agent`` on the Gymnasium environment ``env`` for ``episodes`` episodes or
    ``steps`` environment steps (the episode under way at the last step is cut there and
    not counted).  ``seed`` seeds the first reset."""
    if (episodes is None) == (steps is None):
        raise ConfigError("give exactly one of episodes and steps")
    out = FitResult()
    total = 0
    first = True
    while True:
        if episodes is not None and len(out.returns) >= episodes:
            break
        obs, _ = env.reset(seed=seed if first else None)
        first = False
        a = agent.begin(obs)
        ret, n = 0.0, 0
        while True:
            obs, r, term, trunc, _ = env.step(a)
            ret += float(r)
            n += 1
            total += 1
            if not math.isfinite(float(r)):
                out.diverged = f"a non-finite reward at step {total}"
                return out
            try:
                a = agent.step(r, obs, term, trunc)
            except FloatingPointError as e:
                out.diverged = f"{e} (environment step {total})"
                return out
            if term or trunc:
                out.returns.append(ret)
                out.lengths.append(n)
                break
            if steps is not None and total >= steps:
                agent.end()
                return out
        if steps is not None and total >= steps:
            break
    return out


def evaluate(env, agent: Agent, *, episodes: int = 100, seed: int = 0) -> FitResult:
    """``episodes`` greedy episodes of ``agent`` on ``env`` (no learning; ties broken by the
    lowest action; an agent with a ``greedy_action(obs)`` method, as ACAgent's Box
    actions, takes that), the first reset seeded with ``seed``."""
    out = FitResult()
    greedy = getattr(agent, "greedy_action", None)
    for e in range(episodes):
        obs, _ = env.reset(seed=seed if e == 0 else None)
        ret, n = 0.0, 0
        while True:
            a = greedy(obs) if greedy is not None else int(np.argmax(agent.values(obs)))
            obs, r, term, trunc, _ = env.step(a)
            ret += float(r)
            n += 1
            if term or trunc:
                break
        out.returns.append(ret)
        out.lengths.append(n)
    return out
