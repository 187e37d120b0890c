"""Chapter 5's update over given sequences and a one-state bandit: the compiled pieces of
:mod:`sarsalab.learners.actor_critic` (``act``, ``td_update``) driven by given inputs,
options and normals, so that the tests can compare them with the plain-NumPy twin
(:mod:`sarsalab.reference.actor_critic`) and with hand-computed cases.  Not used in training."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from sarsalab import _rng
from sarsalab.envs.robot import (
    AGENT,
    N_INPUTS,
)
from sarsalab.learners import robot_core as core
from sarsalab.learners.ac_records import (
    ACPass,
    Draw,
    Restart,
    Shared,
    dims_of,
    hyper_of,
    no_given,
    restart_of,
    tables_of,
)
from sarsalab.learners.actor_critic import (
    ACParams,
    act_kernel,
    element_means,
    initial_weights,
    never_restarts,
    restart_elements,
    td_update_kernel,
)
from sarsalab.learners.connectionist import Net
from sarsalab.validation import ConfigError

# --------------------------------------------------------------------------------------------
# the same update over given sequences, and a one-state bandit (tests; reference.actor_critic)


class Sequence(NamedTuple):
    """A given sequence: inputs ``X`` (n, 26), options ``O`` (n, systems), standard
    normals ``NZ`` (n, components), payoffs ``R`` and trial ends ``TERM`` (n,)."""

    X: np.ndarray
    O: np.ndarray  # noqa: E741 (the thesis's o for options)
    NZ: np.ndarray
    R: np.ndarray
    TERM: np.ndarray


class SequenceOut(NamedTuple):
    """Per row: weights after its update ``W``, each system's TD error ``D``, the bounded
    actions ``U`` and each element's bonus ``bonus``."""

    W: np.ndarray
    D: np.ndarray
    U: np.ndarray
    bonus: np.ndarray


@njit(cache=True, inline="always", error_model="numpy")
def _given(ps, x, draw, o, nz):
    """``ps`` at inputs ``x`` and ``draw`` with the given options ``o`` and normals ``nz``."""
    return (ACPass(x, ps.hid, ps.out, ps.g, ps.opt, ps.u),
            Draw(draw.temp, draw.rng, draw.noise, True, o, nz))  # fmt: skip


@njit(cache=True, error_model="numpy")
def _sequence(dims, tables, hyper, w, seq, out, rs_on, restart):
    """The training loop's update over a given sequence (``seq``), results into ``out``."""
    n_in, n_hid, n_net, n_sys, n_comp, n_el, mode, boosted = dims
    n_w = w.shape[0]
    nb = n_hid * (n_in + 1) + n_hid + 1
    net = Net(w, np.zeros(n_w))
    X, O, NZ, R, TERM = seq
    pt = ACPass(X[0], np.zeros(n_net * n_hid), np.zeros(n_net), np.zeros(n_w),
                np.zeros(n_sys, dtype=np.int64), np.zeros(n_comp))  # fmt: skip
    pn = ACPass(X[0], np.zeros(n_net * n_hid), np.zeros(n_net), np.zeros(n_w),
                np.zeros(n_sys, dtype=np.int64), np.zeros(n_comp))  # fmt: skip
    shared = Shared(np.zeros(n_net), np.zeros(n_net), np.zeros(n_sys))
    base = Draw(1.0, np.array([1, 2], dtype=np.uint64), True, True, O[0], NZ[0])
    start = True
    live = 0
    act_t = 0
    for t in range(X.shape[0]):
        if start:
            net.e[:] = 0.0
            live = 0
            if rs_on:
                restart_elements(w, nb, n_el, tables, restart, t)
            pt, draw = _given(pt, X[t], base, O[t], NZ[t])
            act_t = act_kernel(dims, tables, hyper, w, pt, shared, draw, rs_on, restart)
            start = False
        for c in range(n_comp):
            out.U[t, c] = pt.u[c]
        finished = TERM[t]
        act_n = 0
        if not finished:
            pn, draw = _given(pn, X[t + 1], base, O[t + 1], NZ[t + 1])
            act_n = act_kernel(dims, tables, hyper, w, pn, shared, draw, rs_on, restart)
        _ok, live = td_update_kernel(dims, tables, hyper, net, pt, pn, shared.d, R[t], finished,
                                      act_t, live)  # fmt: skip
        out.W[t] = w
        for s in range(n_sys):
            out.D[t, s] = shared.d[s]
        for el in range(n_el):
            out.bonus[t, el] = restart.bonus_el[el]
        if finished:
            start = True
        else:
            pt, pn = pn, pt
            act_t = act_n


def sequence_updates(
    params: ACParams,
    w0: np.ndarray,
    X: np.ndarray,
    options: np.ndarray,
    normals: np.ndarray,
    R: np.ndarray,
    TERM: np.ndarray,
    n_comp: int | None = None,
    *,
    restart_seed: int = 0,
    info: dict | None = None,
    n_in: int = N_INPUTS,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The compiled on-line update over a given sequence (format of
    :mod:`sarsalab.reference.actor_critic`): ``options[t, s]`` the option system ``s``
    takes at row ``t`` (index within the system; ignored for one-option systems),
    ``normals[t, c]`` the standard normal of component ``c``.  Returns ``(W, D, U)``: the
    weights after each row's update, each system's TD error, the bounded actions
    (fractions).  ``n_in``: the inputs per row (the robot's 26 unless given).

    With ``params.restart`` the remedy runs as in training (the greedy option of the
    selector values counts, the given option is the one taken), its draws from the
    RESTART stream of ``restart_seed``; ``info`` (a dict) then receives ``restarts``
    (rows x elements: the restarts made at the start of the trial beginning at that row)
    and ``bonus`` (each element's bonus after that row)."""
    arch = params.architecture(n_comp)
    lay = params.layout(n_in, n_comp)
    w = lay.check_weights(w0).copy()
    X = np.ascontiguousarray(X, dtype=np.float64)
    n = len(X)
    O = np.ascontiguousarray(options, dtype=np.int64).reshape(n, arch.n_sys)  # noqa: E741
    NZ = np.ascontiguousarray(normals, dtype=np.float64).reshape(n, arch.n_comp)
    R = np.ascontiguousarray(R, dtype=np.float64)
    TERM = np.ascontiguousarray(TERM, dtype=np.bool_)
    if X.shape != (n, n_in) or R.shape != (n,) or TERM.shape != (n,) or not TERM[-1]:
        raise ConfigError(f"a sequence needs X (n, {n_in}), R, TERM (n,), the last row terminal")
    if (O < 0).any() or (O >= arch.sys_n[None, :]).any():
        raise ConfigError("options must index each system's options")
    out = SequenceOut(np.empty((n, len(w))), np.empty((n, arch.n_sys)),
                      np.empty((n, arch.n_comp)), np.zeros((n, arch.n_el)))  # fmt: skip
    restart = restart_of(params, arch, core.check_seed(restart_seed), n)
    ones = np.ones(arch.n_comp)
    hyper = hyper_of(params, 1, 0 * ones, ones)
    _sequence(dims_of(params, arch, n_in), tables_of(arch), hyper, w, Sequence(X, O, NZ, R, TERM),
              out, params.restart, restart)  # fmt: skip
    if info is not None:
        info["restarts"] = restart.counts
        info["bonus"] = out.bonus
    return out.W, out.D, out.U


class BanditOut(NamedTuple):
    """Per bandit trial: each element's mean ``mu`` and ``sigma`` and the ``payoff``."""

    mu: np.ndarray
    sigma: np.ndarray
    payoff: np.ndarray


@njit(cache=True, error_model="numpy")
def _bandit(dims, tables, hyper, w, x, a_star, width, draw, out):
    n_in, n_hid, n_net, n_sys, n_comp, n_el, mode, boosted = dims
    n_w = w.shape[0]
    net = Net(w, np.zeros(n_w))
    ps = ACPass(x, np.zeros(n_net * n_hid), np.zeros(n_net), np.zeros(n_w),
                np.zeros(n_sys, dtype=np.int64), np.zeros(n_comp))  # fmt: skip
    pn = ACPass(x, ps.hid, np.zeros(n_net), ps.g, ps.opt, ps.u)
    shared = Shared(np.zeros(n_net), np.zeros(n_net), np.zeros(n_sys))
    restart = Restart(1, 0.0, 1.0, 0.0, draw.rng, np.zeros(n_el, dtype=np.int64),
                      np.zeros(n_el), np.zeros((1, n_el), dtype=np.int32))  # fmt: skip
    for i in range(out.payoff.shape[0]):
        element_means(dims, tables, hyper, w, x, ps.hid, ps.out, out.mu[i], out.sigma[i])
        active = act_kernel(dims, tables, hyper, w, ps, shared, draw, never_restarts(dims), restart)
        r = 1.0
        for c in range(n_comp):
            dz = (ps.u[c] - a_star[c]) / width
            r *= math.exp(-0.5 * dz * dz)
        out.payoff[i] = r
        td_update_kernel(dims, tables, hyper, net, ps, pn, shared.d, r, True, active, 0)


def bandit_run(
    params: ACParams,
    *,
    a_star,
    width: float = 0.2,
    n_trials: int = 2000,
    seed: int = 0,
    n_comp: int | None = None,
) -> dict:
    """A one-state continuous bandit: each trial is one action ``u`` (fractions of the
    range) from a fixed random state, paid ``exp(-|u - a_star|^2 / (2 width^2))`` and
    ended.  Returns per trial the elements' means ``mu`` and ``sigma`` (fractions, at
    the start of the trial), the payoffs, and the final weights."""
    arch = params.architecture(n_comp)
    a_star = np.atleast_1d(np.asarray(a_star, dtype=np.float64))
    if a_star.shape != (arch.n_comp,):
        raise ConfigError(f"a_star needs {arch.n_comp} numbers")
    w = initial_weights(params, seed)
    x = np.random.default_rng(seed).uniform(0.0, 1.0, N_INPUTS)
    out = BanditOut(np.zeros((n_trials, arch.n_el)), np.zeros((n_trials, arch.n_el)),
                    np.zeros(n_trials))  # fmt: skip
    lo, hi = np.zeros(arch.n_comp), np.ones(arch.n_comp)
    no_opt, no_z = no_given(arch)
    draw = Draw(float(params.t_end), _rng.make_stream(seed, AGENT), True, False, no_opt, no_z)
    _bandit(dims_of(params, arch), tables_of(arch), hyper_of(params, 1, lo, hi), w, x, a_star,
            float(width), draw, out)  # fmt: skip
    return {"mu": out.mu, "sigma": out.sigma, "payoff": out.payoff, "weights": w}
