"""The robot world as a Gymnasium environment over the compiled kernels of
:mod:`sarsalab.envs.robot.kernels`.

``gymnasium.make("sarsalab/Robot-v0", kind="circles")`` or ``RobotEnv(world=RobotWorld(...))``.

* Observation: the 26 coarse-coded inputs, ``Box(0, 1, (26,), float64)``.
* Action, by the world's ``task``:

  - ``"discrete"``: ``Discrete(6)``, ``a = 3 m + k`` (k: left / straight / right, m: move /
    stay), or ``Discrete(7)`` with the jump;
  - ``"steering"``: ``Box(-TURN_MAX, TURN_MAX, (1,), float64)``, the steering angle in
    radians (15 degrees either way); the speed is fixed at ``d`` = 0.9;
  - ``"vector"``: ``Box([-TURN_MAX, 0], [TURN_MAX, d], (2,), float64)``, ``[turn, speed]``.

  A real-valued action outside the box is clipped to it (as Gymnasium's Pendulum does, so
  a Gaussian policy's samples may be passed as they are); one of the wrong shape or with
  a NaN or infinite component raises ValueError, as does a discrete action not in the
  space.  ``RobotEnv(task="vector")`` or ``gymnasium.make("sarsalab/Robot-v0",
  task="vector")``.
* Reward: 0 on every step but the last, which pays the final payoff (goal 1, crash
  ``0.5 exp(-2 d_goal/size)``, time-out that + 0.3).
* ``terminated`` on reaching the goal or crashing; ``truncated`` after ``max_steps`` steps
  (with the time-out payoff).
* ``info``: the raw sensors ``ranges`` (5), ``goal_distance``, ``goal_angle`` (psi),
  ``pose`` (x, y, heading) and ``outcome`` ("running", "goal", "crash", "timeout").

Each ``reset`` draws a new room (fixed rooms: a new start pose) from the ROOMS stream; the
jump draws from the EVENTS stream.  Both are seeded from Gymnasium's ``np_random`` when
``reset`` gets a seed (or on the first reset), unless :meth:`RobotEnv.use_streams` pinned
them to a compiled learner's streams (the same rooms as ``train_robot`` or
``evaluate_robot`` of a seed).
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sarsalab import _rng
from sarsalab.envs.robot import kernels as K
from sarsalab.envs.robot import layout as R
from sarsalab.envs.robot.records import new_body
from sarsalab.envs.robot.world import RobotWorld, action_bounds, room_polygons


class RobotEnv(gym.Env):
    """The robot navigation task of thesis chapter 4 (see the module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        world: RobotWorld | dict | None = None,
        render_mode: str | None = None,
        **world_kw,
    ):
        if world is None:
            world = RobotWorld(**world_kw)
        elif isinstance(world, dict):
            world = RobotWorld(**{**world, **world_kw})
        elif world_kw:
            raise TypeError("give either a RobotWorld or its options, not both")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.world = world
        self.render_mode = render_mode
        self.observation_space = spaces.Box(0.0, 1.0, (R.N_INPUTS,), dtype=np.float64)
        if world.task == "discrete":
            self.action_space = spaces.Discrete(world.n_actions)
        else:
            low, high = action_bounds(world.task)
            self.action_space = spaces.Box(low, high, dtype=np.float64)
        self._world = world.arrays()
        self._wp, self._meta, self._segs, self._circs, self._bounds = self._world
        self._body = new_body()
        self._pose, self._raw = self._body
        self._inputs = np.zeros(R.N_INPUTS)
        self._rooms = _rng.make_stream(0, R.ROOMS)
        self._events = _rng.make_stream(0, R.EVENTS)
        self._seeded = False
        self._pinned = False
        self._t = 0
        self._outcome = -1  # no trial running

    def use_streams(self, seed: int, rooms: int = R.ROOMS, events: int = R.EVENTS) -> None:
        """Draw the rooms and the jumps from the streams ``rooms`` and ``events`` of
        ``seed``, as the compiled learners do: with the defaults the trials see, in order,
        the rooms of ``train_robot(..., seed=seed)``; with ``EVAL_ROOMS`` and
        ``EVAL_EVENTS`` those of ``evaluate_robot(..., seed=seed)``.  A later
        ``reset(seed=...)`` then seeds only Gymnasium's ``np_random``, not these streams."""
        self._rooms = _rng.make_stream(seed, rooms)
        self._events = _rng.make_stream(seed, events)
        self._seeded = self._pinned = True

    # ------------------------------------------------------------------------------------
    def _observe(self) -> np.ndarray:
        K.observe(self._world, self._body, self._inputs)
        return self._inputs.copy()

    def _info(self) -> dict:
        return {
            "ranges": self._raw[: R.N_RANGES].copy(),
            "goal_distance": float(self._raw[R.R_GOAL_DIST]),
            "goal_angle": float(self._raw[R.R_GOAL_ANGLE]),
            "pose": self._pose.copy(),
            "outcome": R.OUTCOME_NAMES[max(self._outcome, 0)],
        }

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if not self._pinned and (seed is not None or not self._seeded):
            # the compiled kernels draw from their own streams, seeded from Gymnasium's
            base = int(self.np_random.integers(2**62))
            self._rooms = _rng.make_stream(base, R.ROOMS)
            self._events = _rng.make_stream(base, R.EVENTS)
            self._seeded = True
        K.generate_room(self._world, self._rooms, self._body)
        self._t = 0
        self._outcome = R.RUNNING
        obs = self._observe()
        return obs, self._info()

    def step(self, action):
        if self._outcome != R.RUNNING:
            raise RuntimeError("call reset() first: no trial is running")
        if self.world.task == "discrete":
            if not self.action_space.contains(action):
                raise ValueError(f"action {action!r} is not in {self.action_space}")
            out = K.move(self._world, self._body, int(action), self._events)
        else:
            turn, speed = self._real_action(action)
            out = K.move_real(self._world, self._body, turn, speed, self._events)
        self._t += 1
        terminated = out != R.RUNNING
        truncated = not terminated and self._t >= self.world.max_steps
        if truncated:
            out = R.TIMEOUT
        reward = (
            float(K.final_payoff(self._world, self._body, out)) if terminated or truncated else 0.0
        )
        self._outcome = out
        obs = self._observe()
        return obs, reward, bool(terminated), bool(truncated), self._info()

    def _real_action(self, action) -> tuple[float, float]:
        """``(turn, speed)`` of a Box action, clipped to the box (steering: speed ``d``)."""
        shape = self.action_space.shape
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"action {action!r} is not a real vector of shape {shape}") from None
        if a.shape != shape:
            raise ValueError(f"action {action!r} has shape {a.shape}, not {shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action {action!r} is not finite")
        a = np.clip(a, self.action_space.low, self.action_space.high)
        speed = float(a[1]) if self.world.task == "vector" else float(self._wp[R.W_D])
        return float(a[0]), speed

    # ------------------------------------------------------------------------------------
    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.patches import Circle, Polygon

        size = self.world.size
        fig = Figure(figsize=(4, 4), dpi=100)
        canvas = FigureCanvasAgg(fig)
        ax = fig.add_axes((0, 0, 1, 1))
        ax.set_xlim(-0.02 * size, 1.02 * size)
        ax.set_ylim(-0.02 * size, 1.02 * size)
        ax.set_aspect("equal")
        ax.axis("off")
        ax.plot([0, size, size, 0, 0], [0, 0, size, size, 0], color="black", lw=2)
        for poly in room_polygons(self._meta, self._segs):
            ax.add_patch(Polygon(poly, closed=True, facecolor="0.6", edgecolor="black"))
        for cx, cy, r in self._circs[: int(self._meta[R.M_NCIRCS])]:
            ax.add_patch(Circle((cx, cy), r, facecolor="0.6", edgecolor="black"))
        gx, gy = self._meta[R.M_GOAL_X], self._meta[R.M_GOAL_Y]
        ax.plot([gx], [gy], marker="x", color="tab:green", ms=10, mew=3)
        x, y, h = self._pose
        ax.add_patch(Circle((x, y), 0.5 * R.CRASH_RADIUS, color="tab:red"))
        ln = 0.06 * size
        ax.plot([x, x + ln * math.cos(h)], [y, y + ln * math.sin(h)], color="tab:red", lw=2)
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()
