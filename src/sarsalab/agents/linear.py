"""The step-wise agent's compiled parts for linear action values (issue 13 §1).

``Q(x, a) = sum_j v_j w[a, i_j]`` over the active features ``(i_j, v_j)`` of the
observation ``x`` (a lookup table: one feature of value 1; tile coding: one per tiling, each
1; an RBF lattice: every centre with its Gaussian value).  The gradient of ``Q(x_t, a_t)``
is those features on ``a_t``'s row, so with ``g_t = eta * grad Q_t`` the thesis's update of
section 2.1 (:mod:`sarsalab.rules`) reads, for the weights ``w`` and the decayed traces
``z`` (``z`` here is the trace *after* the decay, ``gamma_t lambda e_{t-1}``, and carries the
step size, as ``g_t`` does)::

    w += delta_new * c g_t + delta_old * z
    z  = decay * lambda * (z + c g_t)

with ``c = 1`` for **accumulating** traces (the thesis's, eq. 2.10); **replacing** traces
(Singh and Sutton 1996) first set ``z`` to 0 on the active features of ``(x_t, a_t)`` (and,
"with clearing", on the same features of every other action), so the newest gradient
replaces what was there; **dutch** traces (Sutton & Barto 2018, eq. 12.11) take
``c = 1 - z . x_t``; **true online** SARSA(lambda) (Sutton & Barto 2018, section 12.8; van
Seijen et al. 2016) uses the dutch trace with the update
``w += (delta + Q - Q_old) Z - (Q - Q_old) g_t``, ``Z = z + c g_t``.

The values are read fresh at each update (``Q(x_t, a_t)`` with the current weights, as in
Sutton & Barto's boxed algorithms), where the thesis's MLP loops keep the values read when
the action was chosen; for a linear approximator fresh values cost one row of sums.

The trace is a dense array with a list of its non-zero entries (``live``, ``pos``), so a
step costs the live entries, not the whole table; an entry leaves the list when its
magnitude falls to ``floor`` or below (0: only when it is exactly 0, after a cut).

Everything here is compiled; the agent (:mod:`sarsalab.agents.agent`) calls
:func:`make_kernels`'s ``begin``, ``step`` and ``values`` once per call, each one compiled
call with no allocation, made for the featuriser's kind (:mod:`sarsalab.agents.featurize`)
and cached on disk.
"""

from __future__ import annotations

import math
import typing
from typing import NamedTuple

import numpy as np
from numba import njit

from sarsalab import policy as pol
from sarsalab.agents.featurize import FEATURES, RBF_LATTICE, TILE_CODING, featurize
from sarsalab.rules import td_errors

ACCUMULATING, REPLACING, DUTCH, TRUE_ONLINE = 0, 1, 2, 3
TRACES = {"accumulating": ACCUMULATING, "replacing": REPLACING, "dutch": DUTCH,
          "true-online": TRUE_ONLINE}  # fmt: skip
# the policy ids are sarsalab.policy's (its one table); the agents take AGENT_POLICIES
BOLTZMANN, EPSILON_GREEDY = pol.BOLTZMANN, pol.EPSILON_GREEDY
POLICIES = {name: pol.POLICIES[name] for name in pol.AGENT_POLICIES}

# state.ints
S_SLOT, S_ACTION, S_STEPS, S_NLIVE, S_DIVERGED = range(5)
# state.floats
S_TEMP, S_QOLD = range(2)


class Features(NamedTuple):
    """The simplest featuriser record: ``fp`` (float64) and ``ip`` (int64) parameters.  A
    featuriser may pass any named tuple of arrays instead (tile coding passes its
    :class:`~sarsalab.approx.tiles.TileCoder`, whose index table it writes)."""

    fp: np.ndarray
    ip: np.ndarray


class Hyper(NamedTuple):
    """The agent's constants, by name (the :class:`~sarsalab.agents.Agent` options they
    come from): the step size ``eta``, ``gamma``, ``lam``, eq. A.2's Boltzmann schedule
    ``t_max`` / ``t_min`` / ``beta``, ``epsilon``, ``trace_floor``; the ids of the
    ``rule`` (:data:`sarsalab.rules.RULES`), ``trace`` (:data:`TRACES`) and ``policy``
    (:data:`POLICIES`), ``n_actions``, ``n_features``, ``clear_others`` and
    ``hold_updates`` (0 or 1) and the featuriser's ``kind``.  Every value is a run-time
    value: one compile serves every setting."""

    eta: float
    gamma: float
    lam: float
    t_max: float
    t_min: float
    beta: float
    epsilon: float
    trace_floor: float
    rule: int
    trace: int
    policy: int
    n_actions: int
    n_features: int
    clear_others: int
    hold_updates: int
    kind: int


class Packed(NamedTuple):
    """:class:`Hyper` as Python hands it to a kernel: its floats ``f`` and ints ``i`` in
    the order of :func:`packed_fields`.  Two arrays unbox in one step each
    where sixteen scalars cost about 70 ns more a call (3-7 % of a step-wise agent's step,
    measured); every kernel names them at entry with :func:`named`."""

    f: np.ndarray
    i: np.ndarray


def packed_fields(record: type) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """A constants record's float fields and int fields, in its order: the order of the
    :class:`Packed` arrays (from its annotations, so a new field needs no second list)."""
    kinds = typing.get_type_hints(record)
    return (tuple(k for k in record._fields if kinds[k] is float),
            tuple(k for k in record._fields if kinds[k] is int))  # fmt: skip


def pack(hy) -> Packed:
    """A constants record (this module's :class:`Hyper` or the MLP agent's) as the two
    arrays the kernels take (its module's ``named`` undoes it)."""
    f_names, i_names = packed_fields(type(hy))
    return Packed(np.array([getattr(hy, k) for k in f_names], dtype=np.float64),
                  np.array([getattr(hy, k) for k in i_names], dtype=np.int64))  # fmt: skip


@njit(cache=True, inline="always", error_model="numpy")
def named(pk):
    """The :class:`Hyper` of a :class:`Packed` (the order of :func:`pack`)."""
    f, i = pk.f, pk.i
    return Hyper(f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7],
                 i[0], i[1], i[2], i[3], i[4], i[5], i[6], i[7])  # fmt: skip


class Linear(NamedTuple):
    """Weights ``w`` and trace ``z`` (flat, ``a * n_features + i``), the trace's live list
    ``live`` and each entry's place in it ``pos`` (-1 when not live), and ``dw``: the
    increments held to the episode's end when ``hy.hold_updates`` is set (the off-line form, for
    the tests' identity with the off-line lambda-return; ``w`` is then fixed within an
    episode), else empty, so that no step or episode end costs a pass over the table."""

    w: np.ndarray
    z: np.ndarray
    live: np.ndarray
    pos: np.ndarray
    dw: np.ndarray


class State(NamedTuple):
    """Per-step state: the active features of the current and the next observation
    (``idx``, ``val`` shaped ``(2, max_active)``, counts ``kk``), their action values and
    probabilities (``q``, ``p`` shaped ``(2, n_actions)``), ``ints`` (``S_SLOT`` ...),
    ``floats`` (``S_TEMP``, ``S_QOLD``) and the agent's random stream ``rng``."""

    idx: np.ndarray
    val: np.ndarray
    kk: np.ndarray
    q: np.ndarray
    p: np.ndarray
    ints: np.ndarray
    floats: np.ndarray
    rng: np.ndarray


# --------------------------------------------------------------------------------------------
# values, selection, traces


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def q_row(w, idx, val, k, n_actions, n_features, q_out):
    """``q_out[a] = sum_j val_j w[a * n_features + idx_j]`` for every action."""
    for a in range(n_actions):
        base = a * n_features
        s = 0.0
        for j in range(k):
            s += val[j] * w[base + idx[j]]
        q_out[a] = s


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def choose(hy, st, q, p):
    """The behaviour policy's action for the values ``q`` (probabilities into ``p``); the
    Boltzmann temperature then falls one step along eq. A.2's schedule."""
    n = hy.n_actions
    kind = hy.policy
    if kind == BOLTZMANN:
        t = st.floats[S_TEMP]
        a = pol.boltzmann(q, t, st.rng, p, n)
        st.floats[S_TEMP] = pol.next_temperature(t, hy.t_min, hy.beta)
        return a
    if kind == EPSILON_GREEDY:
        return pol.epsilon_greedy(q, hy.epsilon, st.rng, p, n)
    return pol.greedy(q, st.rng, p, n)


@njit(cache=True, inline="always", error_model="numpy")
def finite(x):
    """Every value of ``x`` is finite."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def _insert(lin, st, i):
    if lin.pos[i] < 0:
        n = st.ints[S_NLIVE]
        lin.live[n] = i
        lin.pos[i] = n
        st.ints[S_NLIVE] = n + 1


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def _decay(lin, st, factor, floor):
    """``z *= factor`` over the live entries, dropping those at or below ``floor``."""
    m = 0
    for j in range(st.ints[S_NLIVE]):
        i = lin.live[j]
        z = lin.z[i] * factor
        if abs(z) > floor:
            lin.z[i] = z
            lin.live[m] = i
            lin.pos[i] = m
            m += 1
        else:
            lin.z[i] = 0.0
            lin.pos[i] = -1
    st.ints[S_NLIVE] = m


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def clear_traces(lin, st):
    """Every trace to 0 (the end of an episode); held increments are applied."""
    for j in range(st.ints[S_NLIVE]):
        i = lin.live[j]
        lin.z[i] = 0.0
        lin.pos[i] = -1
    st.ints[S_NLIVE] = 0
    for i in range(lin.dw.shape[0]):
        if lin.dw[i] != 0.0:
            lin.w[i] += lin.dw[i]
            lin.dw[i] = 0.0


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def _replacing_update_no_floor(lin, w, st, k, base, idx, val, eta, d_new, d_old, factor):
    """:func:`_replacing_update` with no floor (the default) and a non-zero decay, the
    same numbers with less work per live entry: nothing falls to the floor then but an
    underflow to exactly 0, and a 0 left in the list changes no number (``w += d_old * 0``
    leaves ``w``, ``0 * factor`` is 0), so the pass neither tests nor moves an entry; the
    zeros (underflows, and the traces the replacing cleared) leave the list every 1024
    steps.  The active features, already 0, pass through unchanged (as there), then get
    their ``g`` (summed over repeated indices) and one decay each."""
    z = lin.z
    live = lin.live
    pos = lin.pos
    n = st.ints[S_NLIVE]
    if d_old != 0.0:
        for j in range(n):
            i = live[j]
            zi = z[i]
            w[i] += d_old * zi
            z[i] = zi * factor
    else:
        for j in range(n):
            z[live[j]] *= factor
    for j in range(k):
        i = base + idx[j]
        g = eta * val[j]
        w[i] += d_new * g
        z[i] += g
    m = n
    for j in range(k):
        f = idx[j]
        repeated = False
        for jj in range(j):
            if idx[jj] == f:
                repeated = True
        if repeated:
            continue
        i = base + f
        z[i] *= factor
        if pos[i] < 0:
            live[m] = i
            pos[i] = m
            m += 1
    if (st.ints[S_STEPS] & 1023) == 1023:
        n = m
        m = 0
        for j in range(n):
            i = live[j]
            if z[i] != 0.0:
                live[m] = i
                pos[i] = m
                m += 1
            else:
                pos[i] = -1
    st.ints[S_NLIVE] = m


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def _replacing_update(lin, w, st, k, base, idx, val, eta, d_new, d_old, factor, floor):
    """The update with replacing traces (the active features' traces already set to 0)
    in one pass over the live entries instead of two: each gets ``w += d_old z`` and its
    decay together, then the active features get ``w += d_new g``, ``z = g`` and the
    decay.  Every number is the two-pass one's: the zeroed active entries add
    ``d_old * 0`` in the pass and drop out of the list (their ``0 * factor`` is not above
    the floor), then come back with ``(0 + g) factor``, which is what the two passes
    give them; only the order of the live list differs, and no sum runs over it.  The
    list's ``pos`` is kept as a flag here (>= 0: live), which is all it is read for."""
    z = lin.z
    live = lin.live
    pos = lin.pos
    m = 0
    n = st.ints[S_NLIVE]
    # two copies of the loop, with and without the weight step: one loop with the test
    # inside measured 4 % slower on `bench gym` (numba did not take the test out)
    if floor == 0.0 and factor != 0.0:
        _replacing_update_no_floor(lin, w, st, k, base, idx, val, eta, d_new, d_old, factor)
        return
    if d_old != 0.0:
        for j in range(n):
            i = live[j]
            zi = z[i]
            w[i] += d_old * zi
            zi *= factor
            if abs(zi) > floor:
                z[i] = zi
                live[m] = i
                m += 1
            else:
                z[i] = 0.0
                pos[i] = -1
    else:
        for j in range(n):
            i = live[j]
            zi = z[i] * factor
            if abs(zi) > floor:
                z[i] = zi
                live[m] = i
                m += 1
            else:
                z[i] = 0.0
                pos[i] = -1
    for j in range(k):  # z = 0 + g, summed over repeated indices as the two passes do
        i = base + idx[j]
        g = eta * val[j]
        w[i] += d_new * g
        z[i] += g
    for j in range(k):
        i = base + idx[j]
        if pos[i] < 0:  # not yet back in the list this step (a repeated index comes once)
            zi = z[i] * factor
            if abs(zi) > floor:
                z[i] = zi
                live[m] = i
                pos[i] = m
                m += 1
            else:
                z[i] = 0.0
    st.ints[S_NLIVE] = m


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def update(lin, hy, st, cur, a, d_new, d_old, decay, q_now):
    """The module docstring's update for the transition from slot ``cur`` with action
    ``a``: TD errors ``d_new``, ``d_old``, the rule's ``decay`` (gamma_{t+1}) and, for the
    true online trace, ``q_now = Q(x_t, a_t)`` with the current weights."""
    nf = hy.n_features
    eta = hy.eta
    kind = hy.trace
    k = st.kk[cur]
    base = a * nf
    idx = st.idx[cur]
    val = st.val[cur]
    w = lin.dw if hy.hold_updates else lin.w
    z = lin.z
    if kind == REPLACING:
        if hy.clear_others:
            for b in range(hy.n_actions):
                for j in range(k):
                    z[b * nf + idx[j]] = 0.0
        else:
            for j in range(k):
                z[base + idx[j]] = 0.0
        _replacing_update(lin, w, st, k, base, idx, val, eta, d_new, d_old,
                          decay * hy.lam, hy.trace_floor)  # fmt: skip
        return
    c = 1.0
    if kind == DUTCH or kind == TRUE_ONLINE:
        for j in range(k):
            c -= z[base + idx[j]] * val[j]
    if kind == TRUE_ONLINE:
        # Z = z + c g, then w += (delta + Q - Q_old) Z - (Q - Q_old) g
        for j in range(k):
            i = base + idx[j]
            z[i] += c * eta * val[j]
            _insert(lin, st, i)
        dq = q_now - st.floats[S_QOLD]
        coef = d_new + dq
        for j in range(st.ints[S_NLIVE]):
            i = lin.live[j]
            w[i] += coef * z[i]
        for j in range(k):
            w[base + idx[j]] -= dq * eta * val[j]
    else:
        if d_old != 0.0:
            for j in range(st.ints[S_NLIVE]):
                i = lin.live[j]
                w[i] += d_old * z[i]
        for j in range(k):
            i = base + idx[j]
            g = c * eta * val[j]
            w[i] += d_new * g
            z[i] += g
            _insert(lin, st, i)
    _decay(lin, st, decay * hy.lam, hy.trace_floor)


# --------------------------------------------------------------------------------------------
# begin / step / values for a featuriser kind


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def begin_episode(family, feat, lin, hy, st, obs):
    """The first action of an episode (traces cleared) with a featuriser of the ``family``
    (:mod:`sarsalab.agents.featurize`; its kind is ``hy.kind``); -3 for a non-finite
    observation."""
    if not finite(obs):
        return -3
    cur = st.ints[S_SLOT]
    st.kk[cur] = featurize(family, hy.kind, obs, feat, st.idx[cur], st.val[cur])
    return begin_featurized(lin, hy, st)


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def begin_featurized(lin, hy, st):
    """:func:`begin_episode` once the current slot holds the observation's features: the
    part that knows no featuriser (featurising touches only the slot and ``feat``, so it
    may come before the traces are cleared)."""
    clear_traces(lin, st)
    cur = st.ints[S_SLOT]
    q = st.q[cur]
    q_row(lin.w, st.idx[cur], st.val[cur], st.kk[cur], hy.n_actions, hy.n_features, q)
    a = choose(hy, st, q, st.p[cur])
    st.ints[S_ACTION] = a
    st.floats[S_QOLD] = 0.0
    return a


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def learn_step(family, feat, lin, hy, st, obs, r, terminated, truncated):
    """Learn from ``(x_t, a_t) -> r -> obs`` and return ``a_{t+1}`` (-1 after a terminal
    step; -2 when a TD error stops being finite, -3 for a non-finite observation: the run
    then diverged)."""
    if not finite(obs):
        st.ints[S_DIVERGED] = st.ints[S_STEPS]
        return -3
    if not terminated:
        nxt = 1 - st.ints[S_SLOT]
        st.kk[nxt] = featurize(family, hy.kind, obs, feat, st.idx[nxt], st.val[nxt])
    return step_featurized(lin, hy, st, r, terminated, truncated)


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def step_featurized(lin, hy, st, r, terminated, truncated):
    """:func:`learn_step` once the next slot holds the next observation's features (unless
    the step was terminal): the part that knows no featuriser.  Featurising first changes
    no number: it writes only the next slot and ``feat``, which the current slot's values
    do not read, and draws no random number."""
    n = hy.n_actions
    nf = hy.n_features
    cur = st.ints[S_SLOT]
    nxt = 1 - cur
    a = st.ints[S_ACTION]
    q_t = st.q[cur]
    q_row(lin.w, st.idx[cur], st.val[cur], st.kk[cur], n, nf, q_t)  # fresh values
    q_sel = q_t[a]
    q_max = q_t[0]
    q_exp = 0.0
    for i in range(n):
        q_max = max(q_max, q_t[i])
        q_exp += st.p[cur][i] * q_t[i]
    a2 = -1
    next_sel = next_max = next_exp = 0.0
    next_p = 1.0
    if not terminated:
        q_n = st.q[nxt]
        q_row(lin.w, st.idx[nxt], st.val[nxt], st.kk[nxt], n, nf, q_n)
        a2 = choose(hy, st, q_n, st.p[nxt])
        next_sel = q_n[a2]
        next_max = q_n[0]
        for i in range(n):
            next_max = max(next_max, q_n[i])
            next_exp += st.p[nxt][i] * q_n[i]
        next_p = st.p[nxt][a2]
    d_new, d_old, decay = td_errors(
        hy.rule, r, hy.gamma, terminated, q_sel, q_max, q_exp, next_sel,
        next_max, next_exp, next_p,
    )  # fmt: skip
    if not (math.isfinite(d_new) and math.isfinite(d_old)):
        st.ints[S_DIVERGED] = st.ints[S_STEPS]
        return -2
    update(lin, hy, st, cur, a, d_new, d_old, decay, q_sel)
    st.floats[S_QOLD] = next_sel
    st.ints[S_STEPS] += 1
    if terminated or truncated:
        clear_traces(lin, st)
    st.ints[S_SLOT] = nxt
    st.ints[S_ACTION] = a2
    return a2


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def action_values(family, feat, lin, hy, st, obs, q_out):
    """``Q(obs, .)`` into ``q_out`` (uses the next slot's feature buffers)."""
    nxt = 1 - st.ints[S_SLOT]
    k = featurize(family, hy.kind, obs, feat, st.idx[nxt], st.val[nxt])
    q_row(lin.w, st.idx[nxt], st.val[nxt], k, hy.n_actions, hy.n_features, q_out)


def make_kernels(family: int) -> tuple:
    """``(begin, step, values)`` for a featuriser ``family``
    (:data:`sarsalab.agents.featurize.FAMILY` of its kind)::

        begin(feat, lin, pk, st, obs) -> a_0
        step(feat, lin, pk, st, obs, r, terminated, truncated) -> a_{t+1}
        values(feat, lin, pk, st, obs, q_out)

    (:func:`begin_episode`, :func:`learn_step`, :func:`action_values` for that family,
    compiled once and cached on disk; a loop that fuses the agent with a world calls them
    through :func:`begin_of` / :func:`step_of` with its own constant family)."""
    return _KERNELS[int(family)]


# One compiled begin / step / values per featuriser family, at module level so that numba
# caches them on disk and every caller (the step-wise agent, each fused loop) shares them.
# They are not inline="always": numba inlines by copying the callee's IR into the caller at a
# cost that grows with the caller, and a fused loop that inlined the whole step took a
# minute to compile (issue 25).  Below them, the part that knows no featuriser is compiled
# once for every family (begin_featurized, step_featurized).
@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def _begin_features(feat, lin, pk, st, obs):
    return begin_episode(FEATURES, feat, lin, named(pk), st, obs)


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def _begin_tiles(feat, lin, pk, st, obs):
    return begin_episode(TILE_CODING, feat, lin, named(pk), st, obs)


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def _begin_rbf(feat, lin, pk, st, obs):
    return begin_episode(RBF_LATTICE, feat, lin, named(pk), st, obs)


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def _step_features(feat, lin, pk, st, obs, r, terminated, truncated):
    return learn_step(FEATURES, feat, lin, named(pk), st, obs, r, terminated, truncated)


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def _step_tiles(feat, lin, pk, st, obs, r, terminated, truncated):
    return learn_step(TILE_CODING, feat, lin, named(pk), st, obs, r, terminated, truncated)


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def _step_rbf(feat, lin, pk, st, obs, r, terminated, truncated):
    return learn_step(RBF_LATTICE, feat, lin, named(pk), st, obs, r, terminated, truncated)


@njit(cache=True, error_model="numpy", _nrt=False)
def _values_features(feat, lin, pk, st, obs, q_out):
    action_values(FEATURES, feat, lin, named(pk), st, obs, q_out)


@njit(cache=True, error_model="numpy", _nrt=False)
def _values_tiles(feat, lin, pk, st, obs, q_out):
    action_values(TILE_CODING, feat, lin, named(pk), st, obs, q_out)


@njit(cache=True, error_model="numpy", _nrt=False)
def _values_rbf(feat, lin, pk, st, obs, q_out):
    action_values(RBF_LATTICE, feat, lin, named(pk), st, obs, q_out)


_KERNELS = {
    FEATURES: (_begin_features, _step_features, _values_features),
    TILE_CODING: (_begin_tiles, _step_tiles, _values_tiles),
    RBF_LATTICE: (_begin_rbf, _step_rbf, _values_rbf),
}


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def begin_of(family, feat, lin, pk, st, obs):
    """The family's compiled ``begin`` (:func:`make_kernels`), for a loop that holds the
    family as a compile-time constant (only its branch is compiled)."""
    if family == TILE_CODING:
        return _begin_tiles(feat, lin, pk, st, obs)
    if family == RBF_LATTICE:
        return _begin_rbf(feat, lin, pk, st, obs)
    return _begin_features(feat, lin, pk, st, obs)


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def step_of(family, feat, lin, pk, st, obs, r, terminated, truncated):
    """The family's compiled ``step`` (:func:`make_kernels`), as :func:`begin_of`."""
    if family == TILE_CODING:
        return _step_tiles(feat, lin, pk, st, obs, r, terminated, truncated)
    if family == RBF_LATTICE:
        return _step_rbf(feat, lin, pk, st, obs, r, terminated, truncated)
    return _step_features(feat, lin, pk, st, obs, r, terminated, truncated)
