"""Chapter 5's real-valued learners on the robot world: AHC with Gaussian ASLA or SRV
actors (5.1), Q-AHC (5.2) and the vector-action architectures (5.3).

Everything is one family.  A learner is a set of 26-H-1 sigmoid MLPs (the separate
networks of :mod:`sarsalab.approx.mlp`, stacked in one flat weight vector, network ``j``
at ``[j nb, (j + 1) nb)``) arranged as:

*systems* ``s``
    each a Modified-Q selector over its ``K_s`` *options*, one Q network per option
    (options are numbered globally and option ``o`` is network ``o``).  AHC is the case
    ``K = 1``: the single "Q network" is the critic V(x) and nothing is selected, so its
    TD error is eq. 5.1; Q-AHC has ``K > 1`` and the TD error of eq. 5.6 with the option
    selected next (Modified Q).  Options are drawn by Boltzmann with chapter 4's schedule
    (``t_start`` to ``t_end`` over ``t_trials`` trials, constant within a trial).
*elements* ``e`` (the AHC elements)
    each producing one action *component* ``c`` with a mean network mu(x) and a standard
    deviation network sigma(x) (Gaussian ASLA), or sigma from the critic (SRV).  Each
    component is controlled by one system; the option it selects names the element that
    produces the component (``opt_elem[o, c]``).

The learners (``n_nets`` networks)::

    ahc             steering   1 critic + 1 element (mu, sigma)                    3
    srv             steering   1 critic + 1 element (mu; sigma = f(V))              2
    q-ahc           steering   K Q nets + K elements                               3K
    vector-ahc      vector     1 critic + angle and speed elements                  5
    separate-q-ahc  vector     2 systems, each K Q nets + K elements (one component) 6K  (18)
    combined-q-ahc  vector     Ka angle + Ks speed elements, Ka Ks Q nets    Ka Ks + 2(Ka+Ks) (16)
    grouped-q-ahc   vector     K options, each its own angle and speed element     5K  (15)

Per step (on-line, the uncorrected form of :mod:`sarsalab.learners.connectionist`)::

    at x_t: every system forwards its Q nets and selects o_t; each component's element
            forwards mu (and sigma), samples z = mu + sigma n, bounds it to u; the
            gradients are taken at once with the weights of that moment:
                g = eta grad Q(x_t, o_t)                       (each system's selected net)
                g = eta c_mu grad mu,  eta c_sigma grad sigma  (each selected element)
            with c_mu, c_sigma the log-likelihood coefficients of eqs. 5.4-5.5, boosted
            (section 5.1.1: (z - mu) and (z - mu)^2 - sigma^2) unless boosted=False
    move with the world action of u; finished: goal, crash or time-out; r = final payoff
    at x_{t+1} (not finished): the same, giving o_{t+1} and the next gradients
    per system: eps_s = r + gamma Q(x_{t+1}, o_{t+1}) - Q(x_t, o_t)   (no bootstrap at end)
    every network j of system s:  w_j += eps_s (g_j + e_j);  e_j = gamma lambda (e_j + g_j)
            (g_j = 0 unless j was selected at t: eqs. 5.3 and 5.7; traces reset each trial)

so every Q network and every actor of a system moves by that system's one TD error
through its own trace, and only the selected networks' traces get the new gradient.

Actor units and ranges (:mod:`sarsalab.approx.gaussian`): actions are fractions of the
component's range; mu = the sigmoid output (within the range by construction); sigma =
``sigma_min + (sigma_max - sigma_min) f_s`` as a fraction of the range (defaults 0.02 and
0.5: at the initial outputs of about 0.5, sigma is about a quarter of the range, 7.5 deg
of steering); SRV: ``f_s = 1 - clip(V, 0, 1)``.  ``bound`` 'clip' or 'squash' keeps the
sample in range; the log-likelihood gradient uses the unbounded sample (see there).
Turn = ``-15 deg + 30 deg u_0``; speed = ``d`` (steering) or ``d u_1`` (vector).

Remedies of section 5.5.1 (named options): ``spread`` starts the K elements of a component
at means ``(i + 1/2) / K`` of the range (output bias = logit of it); ``partition`` gives
element ``i`` of ``K`` the part ``[i/K, (i+1)/K]`` of the range for its mean, sample and
sigma (sigma then a fraction of the part).

``restart`` (action function restarting; proposed in 5.5.1, never run by the thesis), with
``restart_after`` N (default 5000 agent steps, about 150 trials), ``bonus`` b (0.1) and
``bonus_decay`` beta (0.995 per step), for the learners with a Q selector (q-ahc and the
three vector Q-AHCs).  Each element ``e`` has an idle count and a bonus ``b_e`` (both 0 at
the start of a run, kept across trials):

* at every selection (every step, each system with more than one option) the selector's
  value of option ``o`` is ``Q(x, o) + max_e b_e`` over the elements ``o`` uses; Boltzmann
  (or the given option) draws from these values.  The bonus acts on the selection only:
  the TD errors (eqs. 5.1, 5.6) and the Q networks' gradients use ``Q(x, o)`` alone;
* the *greedy* option is the first largest of these values; every element of the
  system's options has its idle count increased by 1 except those of the greedy option,
  whose counts are set to 0 (the thesis's "not selected as the greedy action for N
  successive time steps"); then every ``b_e`` of the system is multiplied by beta
  (so the first selection after a restart sees the whole b);
* at the start of each trial (traces zero, no gradient pending), every element whose idle
  count is at least N is restarted: its mean network gets fresh weights uniform in
  ``+-init_scale`` and an output bias of ``logit(m)`` with ``m = 0.05 + 0.9 U`` (a new
  random mean, a fraction of the element's range or part), its sigma network fresh
  weights (the initial sigma, about a quarter of the range); its idle count is set to 0
  and ``b_e = b``.  Its Q network is kept (the bonus stands in for its undefined value,
  as the thesis suggests).  Draws in element order (mean network's weights, ``U``, sigma
  network's weights) from the RESTART stream (id 8) of the run's seed, so a run whose
  elements are never restarted is that of ``restart=False`` exactly.  ``restarts[i, e]``
  counts element ``e``'s restarts at the start of trial ``i``.  Evaluation uses no bonus.

Policy analysis: ``selected[i, o]`` counts the steps of trial ``i`` on which option ``o``
was selected; ``start_actions[i, e]`` / ``start_sigmas[i, e]`` are element ``e``'s mean
action (the bounded mean, world units) and sigma (world units) at trial ``i``'s first
state; ``mean_actions[e]`` averages ``start_actions`` over the last 100 trials.

Divergence as in chapter 4: a TD error that is not finite, or a weight beyond 1e15 at
the end of a trial, ends the run with ``status="diverged"``.

Records (module level, so numba caches the kernels that take them): :class:`Tables`
(the architecture's tables), :class:`ACHyper` (the constants), :class:`ACPass` (one pass
over every network at a state, at ``x_t`` and ``x_{t+1}``), :class:`Shared`,
:class:`Draw` (how a pass chooses), :class:`Restart` (the remedy's state),
:class:`PolicyLog` and :class:`ACPolicy` (a controller for evaluation), besides chapter
4's ``Net`` and the core's (:mod:`sarsalab.learners.robot_core`).  The sizes are
compile-time constants of the training kernel (a ``dims`` tuple for the others).
Q-AHC's option selection is :func:`act`; the TD error is Modified Q's,
:func:`sarsalab.rules.modified_q`, through :func:`sarsalab.rules.td_errors`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit, types
from numba.extending import overload

from sarsalab import _rng
from sarsalab.approx.gaussian import (
    bound,
    ll_coefficients,
    normal,
    sigma_of,
    srv_sigma,
)
from sarsalab.approx.mlp import (
    decay_block,
    forward_one,
    gradient,
    init_weights,
    update_block,
)
from sarsalab.envs.robot import (
    INIT,
    N_INPUTS,
    RUNNING,
    TIMEOUT,
    W_D,
    RobotWorld,
    action_bounds,
    final_payoff,
    generate_room,
    move_real,
    new_body,
    observe,
)
from sarsalab.learners import robot_core as core
from sarsalab.learners.ac_records import (  # noqa: F401 (re-exported: the records' public home is here)
    LEARNERS,
    MAX_NETS,
    STEERING_LEARNERS,
    VECTOR_LEARNERS,
    ACHyper,
    ACParams,
    ACPass,
    ACPolicy,
    Architecture,
    Draw,
    PolicyLog,
    Restart,
    Shared,
    Tables,
    build_architecture,
    dims_of,
    hyper_of,
    new_acpass,
    new_shared,
    no_given,
    no_restart,
    restart_of,
    tables_of,
)
from sarsalab.learners.connectionist import Net, RobotTrainResult
from sarsalab.rules import MODIFIED, td_errors
from sarsalab.validation import ConfigError, check_int, check_range

#: start_actions are averaged over this many last trials for mean_actions
RECENT = 100


def initial_weights(params: ACParams, seed: int, n_in: int = N_INPUTS,
                    n_comp: int | None = None) -> np.ndarray:  # fmt: skip
    """Uniform in +-init_scale from the INIT stream of ``seed``; with ``spread`` each mean
    network's output bias is set to the logit of its element's initial mean (``n_in``,
    ``n_comp``: as :meth:`ACParams.layout`)."""
    lay = params.layout(n_in, n_comp)
    arch = params.architecture(n_comp)
    w = init_weights(lay, _rng.make_stream(seed, INIT), params.init_scale)
    nb = lay.hidden_block + lay.output_block
    for e in range(arch.n_el):
        m = arch.spread_mu[e]
        if np.isfinite(m):
            w[arch.el_mu[e] * nb + nb - 1] = math.log(m / (1.0 - m))
    return w


@dataclass
class ACTrainResult(RobotTrainResult):
    """A RobotTrainResult plus the policy-analysis data (module docstring): ``selected``
    (trials x options), ``start_actions`` / ``start_sigmas`` (trials x elements, world
    units), ``mean_actions`` (per element), ``architecture`` (the tables' summary)."""

    selected: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=np.int32))
    start_actions: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    start_sigmas: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    mean_actions: np.ndarray = field(default_factory=lambda: np.zeros(0))
    architecture: dict = field(default_factory=dict)
    restarts: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=np.int32))


# --------------------------------------------------------------------------------------------
# compiled pieces


@njit(cache=True, inline="always", error_model="numpy")
def _bonus_values(out, lo, k, opt_elem, n_comp, restart, qs):
    """The restart remedy's selector values ``qs[i] = Q_i + max bonus of option i's
    elements``, the idle counts from the greedy option (first largest value) and the
    bonuses' decay, for the system of options ``lo .. lo + k - 1`` (see :func:`act`)."""
    bonus_el = restart.bonus_el
    idle = restart.idle
    best = 0
    for i in range(k):
        b = 0.0
        for c in range(n_comp):
            el = opt_elem[lo + i, c]
            if el >= 0 and bonus_el[el] > b:
                b = bonus_el[el]
        qs[i] = out[lo + i] + b
        if qs[i] > qs[best]:
            best = i
    for i in range(k):  # every element of the system once (combined: options share them)
        for c in range(n_comp):
            el = opt_elem[lo + i, c]
            if el < 0:
                continue
            first = True
            for i2 in range(i):
                if opt_elem[lo + i2, c] == el:
                    first = False
            if first:
                idle[el] += 1
                bonus_el[el] *= restart.decay
    for c in range(n_comp):
        el = opt_elem[lo + best, c]
        if el >= 0:
            idle[el] = 0


@njit(cache=True, inline="always", error_model="numpy")
def act(dims, tables, hyper, w, ps, shared, draw, rs_on, restart):
    """Select every system's option and every component's action at ``ps.x`` (into
    ``ps.opt`` and the bounded fractions ``ps.u``), leaving the networks' outputs in
    ``ps.out`` and the gradients (module docstring) in ``ps.g``; returns the bit set of the
    networks that got a gradient.  ``draw`` says how (:class:`Draw`: Boltzmann at its
    temperature or greedy, or the given options and normals; ``noise`` False: the action
    is the mean).

    ``rs_on`` (the restart remedy, module docstring): the selector's values are ``Q +``
    the option's bonus (the largest ``bonus_el`` of its elements); each element's ``idle``
    count is set to 0 if it is in the greedy option (first largest value) and else
    increased by 1; then every bonus of the system's elements is multiplied by ``decay``.
    The TD error (``out``) never sees a bonus."""
    n_in, n_hid, n_net, n_sys, n_comp, n_el, mode, boosted = dims
    sys_lo, sys_n, comp_sys, opt_elem, el_mu, el_sig, el_lo, el_hi, net_sys, el_comp = tables
    x, hid, out, g, opt, u = ps
    qs = shared.qs
    eta = hyper.eta
    smin = hyper.smin
    smax = hyper.smax
    active = 0
    for s in range(n_sys):
        lo = sys_lo[s]
        k = sys_n[s]
        for i in range(k):
            forward_one(w, x, n_in, n_hid, n_net, False, hid, out, lo + i)
        if rs_on and k > 1:
            _bonus_values(out, lo, k, opt_elem, n_comp, restart, qs)
        else:
            for i in range(k):
                qs[i] = out[lo + i]
        if k == 1:
            o = lo
        elif draw.given:
            o = lo + draw.opt[s]
        else:
            o = lo + core.select(draw.temp, qs, draw.rng, shared.p, k)
        opt[s] = o
        gradient(w, x, n_in, n_hid, n_net, False, hid, out, o, eta, g)
        active |= 1 << o
    for c in range(n_comp):
        s = comp_sys[c]
        el = opt_elem[opt[s], c]
        m = el_mu[el]
        forward_one(w, x, n_in, n_hid, n_net, False, hid, out, m)
        lo_e = el_lo[el]
        span = el_hi[el] - lo_e
        mu = lo_e + span * out[m]
        sg = el_sig[el]
        if sg >= 0:
            forward_one(w, x, n_in, n_hid, n_net, False, hid, out, sg)
            sigma = span * sigma_of(out[sg], smin, smax)
        else:
            sigma = span * srv_sigma(out[opt[s]], smin, smax)
        if not draw.noise:
            z = mu
        elif draw.given:
            z = mu + sigma * draw.normals[c]
        else:
            z = mu + sigma * normal(draw.rng)
        u[c] = bound(z, lo_e, lo_e + span, mode)
        c_mu, c_sig = ll_coefficients(z, mu, sigma, boosted)
        gradient(w, x, n_in, n_hid, n_net, False, hid, out, m, eta * c_mu * span, g)
        active |= 1 << m
        if sg >= 0:
            gradient(w, x, n_in, n_hid, n_net, False, hid, out, sg,
                     eta * c_sig * span * (smax - smin), g)  # fmt: skip
            active |= 1 << sg
    return active


@njit(cache=True, inline="always", error_model="numpy")
def _fresh_net(w, lo, nb, scale, rng):
    for j in range(lo, lo + nb):
        w[j] = scale * (2.0 * _rng.uniform(rng) - 1.0)


@njit(cache=True, inline="always", error_model="numpy")
def restart_elements(w, nb, n_el, tables, restart, row):
    """The restart remedy at the start of a trial (module docstring): every element idle
    for ``restart.after`` steps or more gets fresh networks from ``restart.rng`` (mean
    network: ``nb`` uniforms in +-scale, then its output bias the logit of ``0.05 + 0.9 U``;
    sigma network: ``nb`` uniforms), idle count 0, bonus ``restart.bonus``; counted in
    ``restart.counts[row]``."""
    idle = restart.idle
    rng = restart.rng
    for el in range(n_el):
        if idle[el] < restart.after:
            continue
        lo = tables.el_mu[el] * nb
        _fresh_net(w, lo, nb, restart.scale, rng)
        m = 0.05 + 0.9 * _rng.uniform(rng)
        w[lo + nb - 1] = math.log(m / (1.0 - m))
        sg = tables.el_sig[el]
        if sg >= 0:
            _fresh_net(w, sg * nb, nb, restart.scale, rng)
        idle[el] = 0
        restart.bonus_el[el] = restart.bonus
        restart.counts[row, el] += 1


@njit(cache=True, inline="always", error_model="numpy")
def td_update(dims, tables, hyper, net, now, nxt, d, r, finished, active, live):
    """Each system's TD error into ``d`` (eqs. 5.1 and 5.6: Modified Q's, from
    :mod:`sarsalab.rules`, with the option each system selects next), then every network
    ``j``: ``w += d_s (g + e); e = gamma lambda (e + g)`` (``g`` only on ``active``
    networks; networks whose traces are exactly 0 and that get no gradient are skipped,
    which changes no number).  Returns ``(ok, live)``; nothing changes if an error is not
    finite."""
    n_in, n_hid, n_net, n_sys = dims[0], dims[1], dims[2], dims[3]
    nb = n_hid * (n_in + 1) + n_hid + 1
    w, e = net
    out_t = now.out
    out_n = nxt.out
    decay = 0.0
    for s in range(n_sys):
        q_sel = out_t[now.opt[s]]
        next_sel = 0.0 if finished else out_n[nxt.opt[s]]
        # eq. 5.6 (and eq. 5.1 for one option) is Modified Q's error; no other number is read
        d_new, _d_old, decay = td_errors(
            MODIFIED, r, hyper.gamma, finished, q_sel, 0.0, 0.0, next_sel, 0.0, 0.0, 0.0
        )
        d[s] = d_new
        if not math.isfinite(d_new):
            return False, live
    factor = 0.0 if finished else decay * hyper.lam
    g = now.g
    for j in range(n_net):
        lo = j * nb
        dj = d[tables.net_sys[j]]
        if (active >> j) & 1:
            update_block(w, e, g, lo, lo + nb, dj, dj, factor)
        elif (live >> j) & 1:
            decay_block(w, e, lo, lo + nb, dj, factor)
    if factor == 0.0:
        return True, 0
    return True, live | active


# The training kernel inlines act and td_update with its sizes as compile-time constants
# (fixed-trip loops).  The kernels whose sizes are runtime values (the sequence and bandit
# checks, evaluation, the step-wise agent) call them through these two instead: each is then
# compiled once for all of those callers, not inlined into every one (a caller that passes
# a constant would get a compile of its own, numba typing it as a literal: the callers that
# never restart pass never_restarts(dims) for that).  The same numbers either way.
@njit(cache=True, error_model="numpy", _nrt=False)
def act_kernel(dims, tables, hyper, w, ps, shared, draw, rs_on, restart):
    """:func:`act`, compiled once for every caller whose sizes are runtime values."""
    return act(dims, tables, hyper, w, ps, shared, draw, rs_on, restart)


@njit(cache=True, inline="always", error_model="numpy")
def never_restarts(dims):
    """False, as a run-time bool (a layout has at least one input): :func:`act_kernel`'s
    ``rs_on`` for callers that never restart, which a literal ``False`` would give a
    compile of act_kernel of their own."""
    return dims[0] < 1


@njit(cache=True, error_model="numpy", _nrt=False)
def td_update_kernel(dims, tables, hyper, net, now, nxt, d, r, finished, active, live):
    """:func:`td_update`, compiled once for every caller whose sizes are runtime values."""
    return td_update(dims, tables, hyper, net, now, nxt, d, r, finished, active, live)


@njit(cache=True, inline="always", error_model="numpy")
def element_means(dims, tables, hyper, w, x, hid, out, mu_row, sig_row):
    """Every element's bounded mean action and sigma at ``x``, in world units (``hid``
    and ``out`` are scratch)."""
    n_in, n_hid, n_net, n_sys, n_comp, n_el, mode, boosted = dims
    act_lo = hyper.act_lo
    act_hi = hyper.act_hi
    for el in range(n_el):
        c = tables.el_comp[el]
        m = tables.el_mu[el]
        forward_one(w, x, n_in, n_hid, n_net, False, hid, out, m)
        lo_e = tables.el_lo[el]
        span = tables.el_hi[el] - lo_e
        scale = act_hi[c] - act_lo[c]
        mu_row[el] = act_lo[c] + scale * bound(lo_e + span * out[m], lo_e, lo_e + span, mode)
        sg = tables.el_sig[el]
        if sg >= 0:
            forward_one(w, x, n_in, n_hid, n_net, False, hid, out, sg)
            sig_row[el] = scale * span * sigma_of(out[sg], hyper.smin, hyper.smax)
        else:
            v = tables.sys_lo[tables.comp_sys[c]]
            forward_one(w, x, n_in, n_hid, n_net, False, hid, out, v)
            sig_row[el] = scale * span * srv_sigma(out[v], hyper.smin, hyper.smax)


@njit(cache=True, inline="always", error_model="numpy")
def _world_action(world, hyper, u, steering, ratio):
    """``(turn, speed)`` in world units of the bounded fractions ``u``: turn
    ``lo + (hi - lo) u_0``; speed the world's ``d`` (steering) or ``ratio`` times
    ``lo + (hi - lo) u_1`` (vector; ``ratio`` the catcher target's speed factor, else 1)."""
    act_lo = hyper.act_lo
    act_hi = hyper.act_hi
    turn = act_lo[0] + (act_hi[0] - act_lo[0]) * u[0]
    if steering:
        return turn, world.wp[W_D]
    speed = act_lo[1] + (act_hi[1] - act_lo[1]) * u[1]
    if ratio != 1.0:
        speed = ratio * speed
    return turn, speed


_TRAIN_KERNELS: dict = {}


def _train_kernel(dims: tuple, steering: bool, restart: bool):
    key = (*dims, bool(steering), bool(restart))
    if key not in _TRAIN_KERNELS:
        _TRAIN_KERNELS[key] = _make_train_kernel(*key)
    return _TRAIN_KERNELS[key]


def _make_train_kernel(N_IN, N_HID, N_NET, N_SYS, N_COMP, N_EL, MODE, BOOSTED, STEERING, RESTART):  # noqa: N803, E501
    """The training loop with the sizes, bound, boost, task and restart remedy as
    compile-time constants (fixed-trip loops, as connectionist's kernels), no reference
    counting, no allocation: all scratch comes in as arguments, grouped in records."""

    @njit(cache=True, error_model="numpy", _nrt=False)
    def _train(world, body, streams, tables, hyper, net, now, nxt, shared, logs, restart,
               span):  # fmt: skip
        """Trials ``span = (trial0, trial1, updates so far)`` of a run; returns ``(status,
        trials_done, updates)``.  ``logs = (TrialLog, PolicyLog)``."""
        dims = (N_IN, N_HID, N_NET, N_SYS, N_COMP, N_EL, MODE, BOOSTED)
        n_in = N_IN
        n_hid = N_HID
        n_el = N_EL
        nb = n_hid * (n_in + 1) + n_hid + 1
        trial0, trial1, updates = span
        log, plog = logs
        rooms, agent, events = streams
        max_steps = hyper.max_steps
        w, e = net
        given_opt = now.opt  # not read: training draws its own options and normals
        given_z = now.u
        for trial in range(trial0, trial1):
            temp = core.temperature(trial, hyper.t_start, hyper.t_end, hyper.t_trials)
            draw = Draw(temp, agent, True, False, given_opt, given_z)
            generate_room(world, rooms, body)
            core.log_trial_start(log, trial, world, body)
            for j in range(w.shape[0]):
                e[j] = 0.0
            live = 0
            if RESTART:
                restart_elements(w, nb, n_el, tables, restart, trial)
            steps = max_steps
            outcome = TIMEOUT
            r = 0.0
            ok = True
            pt = now
            pn = nxt
            observe(world, body, pt.x)
            element_means(dims, tables, hyper, w, pt.x, pn.hid, pn.out, plog.mu0[trial],
                           plog.sig0[trial])  # fmt: skip
            act_t = act(dims, tables, hyper, w, pt, shared, draw, RESTART, restart)
            for t in range(max_steps):
                for s in range(N_SYS):
                    plog.selected[trial, pt.opt[s]] += 1
                turn, speed = _world_action(world, hyper, pt.u, STEERING, 1.0)
                out = move_real(world, body, turn, speed, events)
                finished = out != RUNNING or t + 1 == max_steps
                act_n = 0
                if finished:
                    if out != RUNNING:
                        outcome = out
                    r = final_payoff(world, body, outcome)
                else:
                    observe(world, body, pn.x)
                    act_n = act(dims, tables, hyper, w, pn, shared, draw, RESTART, restart)
                ok, live = td_update(dims, tables, hyper, net, pt, pn, shared.d, r, finished,
                                      act_t, live)  # fmt: skip
                updates += 1
                if finished or not ok:
                    steps = t + 1
                    break
                pt, pn = pn, pt
                act_t = act_n
            core.log_trial_end(log, trial, r, steps, outcome, updates)
            if core.diverged(ok, w):
                return core.DIVERGED, trial + 1, updates
        return core.OK, trial1, updates

    return _train


# --------------------------------------------------------------------------------------------
# the Python API: training


def _check_world(world, params: ACParams) -> None:
    if not isinstance(world, RobotWorld):
        raise ConfigError("world must be a RobotWorld")
    if not isinstance(params, ACParams):
        raise ConfigError("params must be an ACParams")
    if world.task != params.task:
        raise ConfigError(
            f"learner {params.learner!r} needs task {params.task!r}, the world's task is "
            f"{world.task!r}"
        )


def train_ac(
    world: RobotWorld,
    params: ACParams,
    *,
    n_trials: int,
    seed: int,
    weights: np.ndarray | None = None,
    progress=None,
) -> ACTrainResult:
    """Train one chapter-5 controller for ``n_trials`` trials of ``world`` (its task must
    be the learner's: :attr:`ACParams.task`).

    Streams from ``seed`` as :func:`sarsalab.learners.connectionist.train_robot`: ROOMS
    (so every learner sees the same rooms), AGENT (options and the Gaussian draws), INIT
    (initial weights unless ``weights`` is given).  Returns a RobotTrainResult with the
    extra attributes ``selected``, ``start_actions``, ``start_sigmas``, ``mean_actions``,
    ``architecture`` and ``restarts`` (module docstring; RESTART stream for the restart
    remedy)."""
    _check_world(world, params)
    n_trials = check_int("n_trials", n_trials, 0)
    seed = core.check_seed(seed)
    arch = params.architecture()
    lay = params.layout()
    if weights is None:
        w = initial_weights(params, seed)
    else:
        w = lay.check_weights(weights).copy()
    n_w = lay.n_weights
    dims = dims_of(params, arch)
    log = core.new_log(n_trials)
    plog = PolicyLog(np.zeros((n_trials, arch.n_opt), dtype=np.int32),
                     np.zeros((n_trials, arch.n_el)), np.zeros((n_trials, arch.n_el)))  # fmt: skip
    restart = restart_of(params, arch, seed, n_trials)
    args = (
        world.arrays(), new_body(), core.training_streams(seed), tables_of(arch),
        hyper_of(params, world.max_steps, *action_bounds(world.task)), Net(w, np.zeros(n_w)),
        new_acpass(arch, lay.n_hid, n_w), new_acpass(arch, lay.n_hid, n_w), new_shared(arch),
        (log, plog), restart,
    )  # fmt: skip
    kernel = _train_kernel(dims, world.task == "steering", params.restart)
    t0 = time.perf_counter()
    status, n = core.run_in_chunks(lambda first, stop, total: kernel(*args, (first, stop, total)),
                              n_trials, progress)  # fmt: skip
    seconds = time.perf_counter() - t0
    mu0 = plog.mu0
    return ACTrainResult(
        payoff=log.payoff[:n],
        steps=log.steps[:n],
        outcome=log.outcome[:n],
        updates=log.updates[:n],
        weights=w,
        rooms=log.rooms[:n],
        status=core.STATUS_NAMES[status],
        params=params.to_dict(),
        world=world.to_dict(),
        layout={**lay.to_dict(), **arch.to_dict()},
        seconds=seconds,
        selected=plog.selected[:n],
        start_actions=mu0[:n],
        start_sigmas=plog.sig0[:n],
        mean_actions=mu0[max(0, n - RECENT) : n].mean(0) if n else np.full(arch.n_el, np.nan),
        architecture=arch.to_dict(),
        restarts=restart.counts[:n],
    )


def selection_blocks(selected: np.ndarray, block: int = 1000) -> np.ndarray:
    """The fraction of steps on which each option was selected, per block of ``block``
    trials (rows: blocks; the last may be partial)."""
    block = check_int("block", block, 1)
    n = len(selected)
    rows = []
    for i in range(0, n, block):
        s = selected[i : i + block].sum(0).astype(np.float64)
        rows.append(s / max(s.sum(), 1.0))
    return np.array(rows).reshape(-1, selected.shape[1])


def bench_steps_q_ahc(
    n_trials: int = 2000, seed: int = 0, crash: str | None = None
) -> tuple[int, float]:
    """Agent steps and seconds of a steering-task Q-AHC training run of ``n_trials``
    (the kernel loaded first; for ``sarsalab bench robot``), crash test ``crash`` (None:
    the default)."""
    world = RobotWorld(task="steering", **({} if crash is None else {"crash": crash}))
    params = ACParams(learner="q-ahc")
    train_ac(world, params, n_trials=1, seed=seed)
    res = train_ac(world, params, n_trials=n_trials, seed=seed)
    return int(res.steps.sum()), float(res.seconds)


# --------------------------------------------------------------------------------------------
# evaluation and trajectories


# Copied into the controller step (its one caller, twice with the catcher): a kernel of its
# own would be compiled, then re-optimised inside the step again (robot_core.episode).
@njit(cache=True, inline="always", error_model="numpy")
def _choose(world, body, policy, scratch, rng, ratio):
    """The controller's ``(turn, speed)`` at ``body``'s pose (no learning; ``ratio`` the
    speed factor of the catcher's target, else 1)."""
    ps, shared = scratch
    observe(world, body, ps.x)
    draw = Draw(policy.temp, rng, policy.noise, False, ps.opt, ps.u)
    act_kernel(policy.dims, policy.tables, policy.hyper, policy.w, ps, shared, draw,
               never_restarts(policy.dims),
               policy.restart)  # fmt: skip
    return _world_action(world, policy.hyper, ps.u, policy.steering, ratio)


@overload(core.controller_step, jit_options={"error_model": "numpy"})
def _controller_step(world, body, target, streams, policy, scratch, catcher):
    """:func:`sarsalab.learners.robot_core.controller_step` for an :class:`ACPolicy`:
    the controller's real-valued action, then the target's (the same order of draws as
    training: the catcher's selection and normals, the target's), the catcher's move, the
    target's move and new goal.  The target moves ``wp_t[W_D] / wp[W_D]`` times as far as
    the controller's action says."""
    if not (isinstance(policy, types.BaseNamedTuple) and policy.instance_class is ACPolicy):
        return None

    def step(world, body, target, streams, policy, scratch, catcher):
        turn, speed = _choose(world, body, policy, scratch, streams.agent, 1.0)
        turn_t = 0.0
        speed_t = 0.0
        if catcher:
            ratio = target.world.wp[W_D] / world.wp[W_D] if world.wp[W_D] > 0.0 else 1.0
            turn_t, speed_t = _choose(target.world, target.body, policy, scratch, streams.agent,
                                      ratio)  # fmt: skip
        o = move_real(world, body, turn, speed, streams.events)
        if o == RUNNING and catcher:
            o = core.target_step(world, body, target, -1, turn_t, speed_t, streams.events)
        return o

    return step


def _eval_setup(world, weights, params, temperature, max_steps, stochastic):
    _check_world(world, params)
    arch = params.architecture()
    lay = params.layout()
    w = lay.check_weights(weights)
    check_range("temperature", temperature, 0.0, None)
    check_int("max_steps", max_steps, 1, 10_000_000)
    hyper = hyper_of(params, max_steps, *action_bounds(world.task), eta=0.0)
    policy = ACPolicy(dims_of(params, arch), tables_of(arch), hyper, w, float(temperature),
                      bool(stochastic), world.task == "steering", no_restart(arch))  # fmt: skip
    return policy, (new_acpass(arch, lay.n_hid, lay.n_weights), new_shared(arch))


def evaluate_ac(
    world: RobotWorld,
    weights: np.ndarray,
    params: ACParams,
    *,
    n_rooms: int = 1000,
    max_steps: int = 200,
    temperature: float = 0.0,
    stochastic: bool = False,
    seed: int = 0,
    target_speed: float | None = None,
) -> dict:
    """Run a trained controller (no learning) on ``n_rooms`` new rooms (streams
    EVAL_ROOMS, EVAL_AGENT, EVAL_EVENTS of ``seed``).  Options greedy at ``temperature``
    0 (ties at random), else Boltzmann; actions the bounded means, or sampled with
    ``stochastic``.  ``target_speed`` S: the catcher task of
    :mod:`sarsalab.learners.robot_core` (a target robot driven by the same controller
    towards its own goals, a new one from the events stream on each arrival, its moves S
    times the controller's: S d on the steering task, S d u on the vector task; the
    catcher's goal is the target's position; time-out ``max_steps``, the caller's: the
    CLI's 500 of table 4.9).  Returns the dict of
    :func:`sarsalab.learners.robot_core.evaluation_summary` (with ``caught`` for the
    catcher)."""
    policy, scratch = _eval_setup(world, weights, params, temperature, max_steps, stochastic)
    return core.run_evaluation(world, policy, scratch, max_steps=max_steps, n_rooms=n_rooms,
                               seed=seed, target_speed=target_speed)  # fmt: skip


def trajectories_ac(
    world: RobotWorld,
    weights: np.ndarray,
    params: ACParams,
    *,
    seed: int = 0,
    room: tuple | None = None,
    starts: int = 1,
    max_steps: int = 200,
    temperature: float = 0.0,
    stochastic: bool = False,
    target_speed: float | None = None,
) -> dict:
    """Paths of a trained controller from ``starts`` start poses in one room:
    :func:`sarsalab.learners.robot_core.drive_trajectories` with this controller's
    episodes; ``target_speed`` the catcher task (:func:`evaluate_ac`), adding ``targets``
    and ``target_goals``."""
    policy, scratch = _eval_setup(world, weights, params, temperature, max_steps, stochastic)
    return core.drive_trajectories(world, policy, scratch, seed=seed, room=room,
                                   starts=starts, max_steps=max_steps,
                                   target_speed=target_speed)  # fmt: skip
