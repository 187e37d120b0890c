"""Compiled twins of Gymnasium's classic-control MountainCar-v0, CartPole-v1 and Acrobot-v1.

What they are for
-----------------
A sweep (many learners, many parameter settings, many seeds) spends most of its time in
``env.step`` when that is a Python method behind three wrappers.  The twins are the same
three environments as ``@njit`` kernels over a float64 state array, so that a training loop
compiled around them runs a whole sweep at compiled speed, while its numbers stay
comparable with anyone's runs of the Gymnasium environments.

What "equal" means
------------------
From the same state and action, a twin's step gives *bit for bit* the next state, the
observation, the reward and the ``terminated`` flag that Gymnasium's ``env.step`` gives:
every constant, every floating-point operation in its order (numba does not reorder or fuse
them without fastmath), every clip, wrap and float32 cast follows Gymnasium's source,
``gymnasium/envs/classic_control/{mountain_car,cartpole,acrobot}.py`` (as read in
Gymnasium 1.4.0, the installed version).  Two details make that possible:

* sines and cosines: numba's ``math.cos`` and ``math.sin`` call the C library, as Python's
  ``math.cos`` (MountainCar) does, and NumPy's scalar ``np.cos``/``np.sin`` (CartPole,
  Acrobot) give the same numbers on the builds tested.  A NumPy that used its own vector
  sine would differ in the last bit now and then; ``tests/test_classic_twins.py`` would show
  it.
* squares: Acrobot squares NumPy scalars with ``** 2``, which NumPy computes with the C
  library's ``pow``, and ``pow(x, 2.0)`` is not always ``x * x`` (about one value in a
  thousand differs in the last bit).  numba's ``x ** 2`` multiplies, and LLVM rewrites even
  ``math.pow(x, 2.0)`` into a multiplication, so the Acrobot kernel calls ``pow`` through
  :func:`_pow`, a declaration LLVM is told not to treat as its built-in.

Start states are drawn from the project's own streams (:mod:`sarsalab._rng`), not from
Gymnasium's PCG64, so a twin's episode starts where Gymnasium's would with *some* seed:
the same distribution, not the same numbers.  To replay one of Gymnasium's episodes, copy
``env.unwrapped.state`` into the twin's state array (the tests do that).

The kernels
-----------
All three environments have the same three kernels, so that a fused training loop can be
made by one factory from any of them::

    <env>_reset(state, rng)                           a start state (rng: uint64[2] stream)
    <env>_observe(state, obs_out)                     the observation of ``state``
    <env>_step(state, action, obs_out) -> (reward, terminated)

``state`` is float64[state_size] and holds what ``env.unwrapped.state`` holds (MountainCar
``[position, velocity]``; CartPole ``[x, x_dot, theta, theta_dot]``; Acrobot
``[theta1, theta2, dtheta1, dtheta2]``); the kernels change it in place and allocate
nothing.  ``obs_out`` is float64[obs_size]: Gymnasium's observations are float32, and the
twins store those float32 values (exactly) in it.  ``action`` is an integer in
``[0, n_actions)``; it is not checked (Gymnasium asserts it).  :data:`TWINS` maps each
Gymnasium id to its :class:`ClassicTwin` (sizes, time limit and the kernels).

Time limit: truncation is the caller's.  Gymnasium's ``TimeLimit`` wrapper counts the steps
since the reset and reports ``truncated`` when the count, after the step, reaches
``max_episode_steps`` (200, 500, 500), whether or not the step also terminated; in a loop::

    t += 1
    reward, terminated = step(state, action, obs)
    truncated = time_limit_truncated(t, max_episode_steps)

A loop that calls the kernels may even be compiled with ``fastmath``: the kernels are not
``inline="always"``, so they keep their own strict floating-point code (checked with
numba 0.68: a fastmath loop gives the same states bit for bit).

What is not reproduced
----------------------
* Reset options (``options={"low": .., "high": ..}``) and the environments' keyword
  arguments: MountainCar's ``goal_velocity`` is its default 0, CartPole's reward is the
  default (not ``sutton_barto_reward``), Acrobot has ``book_or_nips = "book"``,
  ``torque_noise_max = 0`` and ``dt = 0.2``.
* CartPole after termination: Gymnasium gives +1 on every step *including* the terminating
  one; a step after that (undefined behaviour, with a warning) gives 0.  The twin keeps no
  count of steps beyond termination and gives +1 on every step: reset after ``terminated``.
* Acrobot's reset stores the start state as float32 (the uniform draws are cast), while
  every later state is float64.  The twin rounds its start draws through float32 too, so a
  start angle may be ``float32(0.1)``, a hair above 0.1, as in Gymnasium.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from sarsalab import _rng

__all__ = [
    "ACROBOT",
    "CARTPOLE",
    "MOUNTAIN_CAR",
    "TWINS",
    "ClassicTwin",
    "acrobot_observe",
    "acrobot_reset",
    "acrobot_step",
    "cartpole_observe",
    "cartpole_reset",
    "cartpole_step",
    "mountain_car_observe",
    "mountain_car_reset",
    "mountain_car_step",
    "time_limit_truncated",
]


@intrinsic
def _pow(typingctx, x, y):
    """The C library's ``pow(x, y)`` on two doubles, never rewritten by LLVM (its
    ``pow(x, 2.0) -> x * x`` would differ from NumPy's scalar ``x ** 2`` in the last bit)."""
    if not (isinstance(x, types.Float) and isinstance(y, types.Float)):
        return None
    sig = types.float64(types.float64, types.float64)

    def codegen(context, builder, signature, args):
        # (numba has cast both arguments to float64 by the signature)
        dbl = ir.DoubleType()
        fnty = ir.FunctionType(dbl, [dbl, dbl])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "pow")
        fn.attributes.add("nobuiltin")  # LLVM: not its pow, so no rewriting
        return builder.call(fn, args)

    return sig, codegen


@njit(cache=True, inline="always", error_model="numpy")
def time_limit_truncated(elapsed_steps: int, max_episode_steps: int) -> bool:
    """``truncated`` as Gymnasium's ``TimeLimit`` reports it: ``elapsed_steps`` counts the
    steps since the reset, this one included."""
    return elapsed_steps >= max_episode_steps


# --------------------------------------------------------------------------------------------
# MountainCar-v0 (gymnasium/envs/classic_control/mountain_car.py, MountainCarEnv)

_MC_MIN_POSITION = -1.2
_MC_MAX_POSITION = 0.6
_MC_MAX_SPEED = 0.07
_MC_GOAL_POSITION = 0.5
_MC_GOAL_VELOCITY = 0.0  # the default goal_velocity=0
_MC_FORCE = 0.001
_MC_GRAVITY = 0.0025
_MC_START_LOW = -0.6  # reset: position uniform in [low, high), velocity 0
_MC_START_HIGH = -0.4


@njit(cache=True, error_model="numpy", _nrt=False)
def mountain_car_reset(state: np.ndarray, rng: np.ndarray) -> None:
    """A start: position uniform in [-0.6, -0.4) as ``low + (high - low) * u``, velocity 0."""
    state[0] = _MC_START_LOW + (_MC_START_HIGH - _MC_START_LOW) * _rng.uniform(rng)
    state[1] = 0.0


@njit(cache=True, error_model="numpy", _nrt=False)
def mountain_car_observe(state: np.ndarray, obs_out: np.ndarray) -> None:
    """``[position, velocity]`` through float32."""
    obs_out[0] = np.float32(state[0])
    obs_out[1] = np.float32(state[1])


@njit(cache=True, error_model="numpy", _nrt=False)
def mountain_car_step(state: np.ndarray, action: int, obs_out: np.ndarray) -> tuple[float, bool]:
    """Push left (0), nothing (1) or right (2); -1 a step; the goal ends the episode."""
    position = state[0]
    velocity = state[1]
    # Gymnasium's `velocity += (action - 1) * force + math.cos(3 * position) * (-gravity)`:
    # the right-hand side is summed first, then added
    velocity = velocity + ((action - 1) * _MC_FORCE + math.cos(3 * position) * (-_MC_GRAVITY))
    velocity = min(max(velocity, -_MC_MAX_SPEED), _MC_MAX_SPEED)  # np.clip
    position = position + velocity
    position = min(max(position, _MC_MIN_POSITION), _MC_MAX_POSITION)
    if position == _MC_MIN_POSITION and velocity < 0.0:  # inelastic left wall
        velocity = 0.0
    terminated = position >= _MC_GOAL_POSITION and velocity >= _MC_GOAL_VELOCITY
    state[0] = position
    state[1] = velocity
    obs_out[0] = np.float32(position)
    obs_out[1] = np.float32(velocity)
    return -1.0, terminated


# --------------------------------------------------------------------------------------------
# CartPole-v1 (gymnasium/envs/classic_control/cartpole.py, CartPoleEnv)

_CP_GRAVITY = 9.8
_CP_MASSCART = 1.0
_CP_MASSPOLE = 0.1
_CP_TOTAL_MASS = _CP_MASSPOLE + _CP_MASSCART  # in Gymnasium's order (1.1 is rounded)
_CP_LENGTH = 0.5  # half the pole's length
_CP_POLEMASS_LENGTH = _CP_MASSPOLE * _CP_LENGTH
_CP_FORCE_MAG = 10.0
_CP_TAU = 0.02
_CP_THETA_THRESHOLD = 12 * 2 * math.pi / 360  # 12 degrees, computed as Gymnasium does
_CP_X_THRESHOLD = 2.4
_CP_START = 0.05  # reset: each of the four uniform in [-0.05, 0.05)


@njit(cache=True, error_model="numpy", _nrt=False)
def cartpole_reset(state: np.ndarray, rng: np.ndarray) -> None:
    """A start: each of ``[x, x_dot, theta, theta_dot]`` uniform in [-0.05, 0.05)."""
    for i in range(4):
        state[i] = -_CP_START + (_CP_START - -_CP_START) * _rng.uniform(rng)


@njit(cache=True, error_model="numpy", _nrt=False)
def cartpole_observe(state: np.ndarray, obs_out: np.ndarray) -> None:
    """The state through float32."""
    for i in range(4):
        obs_out[i] = np.float32(state[i])


@njit(cache=True, error_model="numpy", _nrt=False)
def cartpole_step(state: np.ndarray, action: int, obs_out: np.ndarray) -> tuple[float, bool]:
    """Push right (1) or left (anything else) with 10 N; one Euler step of 0.02 s; +1 a step,
    the terminating one included; the episode ends when |x| > 2.4 or |theta| > 12 degrees."""
    x = state[0]
    x_dot = state[1]
    theta = state[2]
    theta_dot = state[3]
    force = _CP_FORCE_MAG if action == 1 else -_CP_FORCE_MAG
    costheta = math.cos(theta)
    sintheta = math.sin(theta)
    # np.square is one multiplication; the products associate to the left as in Gymnasium
    temp = (force + _CP_POLEMASS_LENGTH * (theta_dot * theta_dot) * sintheta) / _CP_TOTAL_MASS
    thetaacc = (_CP_GRAVITY * sintheta - costheta * temp) / (
        _CP_LENGTH * (4.0 / 3.0 - _CP_MASSPOLE * (costheta * costheta) / _CP_TOTAL_MASS)
    )
    xacc = temp - _CP_POLEMASS_LENGTH * thetaacc * costheta / _CP_TOTAL_MASS
    # kinematics_integrator "euler": positions move with the old velocities
    x = x + _CP_TAU * x_dot
    x_dot = x_dot + _CP_TAU * xacc
    theta = theta + _CP_TAU * theta_dot
    theta_dot = theta_dot + _CP_TAU * thetaacc
    state[0] = x
    state[1] = x_dot
    state[2] = theta
    state[3] = theta_dot
    terminated = (
        x < -_CP_X_THRESHOLD
        or x > _CP_X_THRESHOLD
        or theta < -_CP_THETA_THRESHOLD
        or theta > _CP_THETA_THRESHOLD
    )
    obs_out[0] = np.float32(x)
    obs_out[1] = np.float32(x_dot)
    obs_out[2] = np.float32(theta)
    obs_out[3] = np.float32(theta_dot)
    return 1.0, terminated


# --------------------------------------------------------------------------------------------
# Acrobot-v1 (gymnasium/envs/classic_control/acrobot.py, AcrobotEnv, book dynamics)

_AC_DT = 0.2
_AC_L1 = 1.0  # LINK_LENGTH_1
_AC_M1 = 1.0  # LINK_MASS_1
_AC_M2 = 1.0  # LINK_MASS_2
_AC_LC1 = 0.5  # LINK_COM_POS_1
_AC_LC2 = 0.5  # LINK_COM_POS_2
_AC_I1 = 1.0  # LINK_MOI
_AC_I2 = 1.0
_AC_G = 9.8
_AC_MAX_VEL_1 = 4 * math.pi
_AC_MAX_VEL_2 = 9 * math.pi
_AC_START = 0.1  # reset: each of the four uniform in [-0.1, 0.1), then cast to float32
# The constant leading factors of _dsdt's expressions, each computed in the order Python
# evaluates it there (products and sums associate to the left):
_AC_D1_A = _AC_M1 * _AC_LC1**2  # d1 = A + m2 * (B + C cos t2) + I1 + I2
_AC_D1_B = _AC_L1**2 + _AC_LC2**2
_AC_D1_C = 2 * _AC_L1 * _AC_LC2
_AC_D2_A = _AC_LC2**2  # d2 = m2 * (A + B cos t2) + I2
_AC_D2_B = _AC_L1 * _AC_LC2
_AC_PHI2 = _AC_M2 * _AC_LC2 * _AC_G  # phi2 = PHI2 cos(t1 + t2 - pi/2)
_AC_PHI1_A = -_AC_M2 * _AC_L1 * _AC_LC2  # phi1 = A dt2^2 sin t2 - B dt2 dt1 sin t2
_AC_PHI1_B = 2 * _AC_M2 * _AC_L1 * _AC_LC2  #        + C cos(t1 - pi/2) + phi2
_AC_PHI1_C = (_AC_M1 * _AC_LC1 + _AC_M2 * _AC_L1) * _AC_G
_AC_DD2_A = _AC_M2 * _AC_L1 * _AC_LC2  # ddt2 = (a + d2/d1 phi1 - A dt1^2 sin t2 - phi2)
_AC_DD2_B = _AC_M2 * _AC_LC2**2 + _AC_I2  #        / (B - d2^2 / d1)
_AC_HALF_PI = math.pi / 2.0


@njit(cache=True, inline="always", error_model="numpy")
def _acrobot_dsdt(theta1, theta2, dtheta1, dtheta2, a):
    """The time derivative of the state under torque ``a`` (AcrobotEnv._dsdt, "book")."""
    cos2 = math.cos(theta2)
    sin2 = math.sin(theta2)
    d1 = _AC_D1_A + _AC_M2 * (_AC_D1_B + _AC_D1_C * cos2) + _AC_I1 + _AC_I2
    d2 = _AC_M2 * (_AC_D2_A + _AC_D2_B * cos2) + _AC_I2
    phi2 = _AC_PHI2 * math.cos(theta1 + theta2 - _AC_HALF_PI)
    phi1 = (
        _AC_PHI1_A * _pow(dtheta2, 2.0) * sin2
        - _AC_PHI1_B * dtheta2 * dtheta1 * sin2
        + _AC_PHI1_C * math.cos(theta1 - _AC_HALF_PI)
        + phi2
    )
    ddtheta2 = (a + d2 / d1 * phi1 - _AC_DD2_A * _pow(dtheta1, 2.0) * sin2 - phi2) / (
        _AC_DD2_B - _pow(d2, 2.0) / d1
    )
    ddtheta1 = -(d2 * ddtheta2 + phi1) / d1
    return dtheta1, dtheta2, ddtheta1, ddtheta2


@njit(cache=True, inline="always", error_model="numpy")
def _wrap(x, lo, hi):
    """Gymnasium's ``wrap``: shift by ``hi - lo`` until ``lo <= x <= hi``."""
    diff = hi - lo
    while x > hi:
        x = x - diff
    while x < lo:
        x = x + diff
    return x


@njit(cache=True, error_model="numpy", _nrt=False)
def acrobot_reset(state: np.ndarray, rng: np.ndarray) -> None:
    """A start: each of the four uniform in [-0.1, 0.1), rounded to float32 as Gymnasium's
    ``.astype(np.float32)`` does."""
    for i in range(4):
        state[i] = np.float32(-_AC_START + (_AC_START - -_AC_START) * _rng.uniform(rng))


@njit(cache=True, error_model="numpy", _nrt=False)
def acrobot_observe(state: np.ndarray, obs_out: np.ndarray) -> None:
    """``[cos t1, sin t1, cos t2, sin t2, dt1, dt2]`` through float32."""
    obs_out[0] = np.float32(math.cos(state[0]))
    obs_out[1] = np.float32(math.sin(state[0]))
    obs_out[2] = np.float32(math.cos(state[1]))
    obs_out[3] = np.float32(math.sin(state[1]))
    obs_out[4] = np.float32(state[2])
    obs_out[5] = np.float32(state[3])


@njit(cache=True, error_model="numpy", _nrt=False)
def acrobot_step(state: np.ndarray, action: int, obs_out: np.ndarray) -> tuple[float, bool]:
    """Torque -1, 0 or +1 (actions 0, 1, 2) for one RK4 step of 0.2 s; -1 a step, 0 on the
    step that lifts the tip above the bar (which ends the episode)."""
    a = float(action - 1)  # AVAIL_TORQUE = [-1.0, 0.0, +1]
    s0 = state[0]
    s1 = state[1]
    s2 = state[2]
    s3 = state[3]
    # gymnasium's rk4 over t = [0, dt] with the torque appended to the state as a fifth
    # component whose derivative is 0 (so it stays `a` in every stage: a + h * 0.0 == a)
    dt = _AC_DT - 0.0  # rk4's t[1] - t[0]
    dt2 = dt / 2.0
    k1a, k1b, k1c, k1d = _acrobot_dsdt(s0, s1, s2, s3, a)
    k2a, k2b, k2c, k2d = _acrobot_dsdt(
        s0 + dt2 * k1a, s1 + dt2 * k1b, s2 + dt2 * k1c, s3 + dt2 * k1d, a
    )
    k3a, k3b, k3c, k3d = _acrobot_dsdt(
        s0 + dt2 * k2a, s1 + dt2 * k2b, s2 + dt2 * k2c, s3 + dt2 * k2d, a
    )
    k4a, k4b, k4c, k4d = _acrobot_dsdt(
        s0 + dt * k3a, s1 + dt * k3b, s2 + dt * k3c, s3 + dt * k3d, a
    )
    h6 = dt / 6.0
    n0 = s0 + h6 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a)
    n1 = s1 + h6 * (k1b + 2.0 * k2b + 2.0 * k3b + k4b)
    n2 = s2 + h6 * (k1c + 2.0 * k2c + 2.0 * k3c + k4c)
    n3 = s3 + h6 * (k1d + 2.0 * k2d + 2.0 * k3d + k4d)
    n0 = _wrap(n0, -math.pi, math.pi)
    n1 = _wrap(n1, -math.pi, math.pi)
    n2 = min(max(n2, -_AC_MAX_VEL_1), _AC_MAX_VEL_1)  # Gymnasium's bound
    n3 = min(max(n3, -_AC_MAX_VEL_2), _AC_MAX_VEL_2)
    state[0] = n0
    state[1] = n1
    state[2] = n2
    state[3] = n3
    terminated = -math.cos(n0) - math.cos(n1 + n0) > 1.0
    obs_out[0] = np.float32(math.cos(n0))
    obs_out[1] = np.float32(math.sin(n0))
    obs_out[2] = np.float32(math.cos(n1))
    obs_out[3] = np.float32(math.sin(n1))
    obs_out[4] = np.float32(n2)
    obs_out[5] = np.float32(n3)
    return (0.0 if terminated else -1.0), terminated


# --------------------------------------------------------------------------------------------
# the registry

#: each twin's number: :func:`twin_reset`, :func:`twin_observe` and :func:`twin_step` pick its
#: kernels by it, so that a loop made for a twin holds the number as a compile-time constant
#: (numba caches such a loop on disk keyed by the number; one made around the kernels
#: themselves, as function values, it would compile again in every process)
MOUNTAIN_CAR_INDEX, CARTPOLE_INDEX, ACROBOT_INDEX = range(3)


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def twin_reset(index, state, rng):
    """``<env>_reset(state, rng)`` of the twin numbered ``index``."""
    if index == MOUNTAIN_CAR_INDEX:
        mountain_car_reset(state, rng)
    elif index == CARTPOLE_INDEX:
        cartpole_reset(state, rng)
    else:
        acrobot_reset(state, rng)


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def twin_observe(index, state, obs_out):
    """``<env>_observe(state, obs_out)`` of the twin numbered ``index``."""
    if index == MOUNTAIN_CAR_INDEX:
        mountain_car_observe(state, obs_out)
    elif index == CARTPOLE_INDEX:
        cartpole_observe(state, obs_out)
    else:
        acrobot_observe(state, obs_out)


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def twin_step(index, state, action, obs_out):
    """``<env>_step(state, action, obs_out) -> (reward, terminated)`` of the twin numbered
    ``index``."""
    if index == MOUNTAIN_CAR_INDEX:
        return mountain_car_step(state, action, obs_out)
    if index == CARTPOLE_INDEX:
        return cartpole_step(state, action, obs_out)
    return acrobot_step(state, action, obs_out)


@dataclass(frozen=True)
class ClassicTwin:
    """One environment's twin: Gymnasium's id, the sizes, the time limit of its
    registration, the three kernels (see the module docstring for their signatures) and
    its number for :func:`twin_step` and the others."""

    id: str
    state_size: int
    obs_size: int
    n_actions: int
    max_episode_steps: int
    reset: Any  # (state, rng) -> None
    observe: Any  # (state, obs_out) -> None
    step: Any  # (state, action, obs_out) -> (reward, terminated)
    index: int

    def new_state(self) -> np.ndarray:
        """A zero state array (float64[state_size]); reset it before stepping."""
        return np.zeros(self.state_size)

    def new_obs(self) -> np.ndarray:
        """An observation array (float64[obs_size])."""
        return np.zeros(self.obs_size)


MOUNTAIN_CAR = ClassicTwin("MountainCar-v0", 2, 2, 3, 200, mountain_car_reset,
                           mountain_car_observe, mountain_car_step, MOUNTAIN_CAR_INDEX)  # fmt: skip
CARTPOLE = ClassicTwin("CartPole-v1", 4, 4, 2, 500, cartpole_reset, cartpole_observe,
                       cartpole_step, CARTPOLE_INDEX)  # fmt: skip
ACROBOT = ClassicTwin("Acrobot-v1", 4, 6, 3, 500, acrobot_reset, acrobot_observe, acrobot_step,
                      ACROBOT_INDEX)  # fmt: skip

#: Gymnasium id -> its twin
TWINS: dict[str, ClassicTwin] = {t.id: t for t in (MOUNTAIN_CAR, CARTPOLE, ACROBOT)}
