"""Slow plain-NumPy reference for the chapter-5 learners (AHC, SRV, Q-AHC, vector Q-AHC).

Written again from the thesis, in its own form: the trace holds the *unscaled*
log-likelihood and value gradients, ``e_t = gamma lambda e_{t-1} + grad_t`` (eq. 5.3, and
eq. 5.7 for Q-AHC: only the selected networks' gradients enter), and the update is
``Delta w = eta eps_t e_t`` with each network's system's TD error ``eps_t = r_t + gamma
Q(x_{t+1}, o_{t+1}) - Q(x_t, o_t)`` (eqs. 5.1, 5.6).  The log-likelihood gradients are
eqs. 5.4-5.5 (5.5 read as d ln p / d sigma), times ``sigma^2`` / ``sigma^3`` when boosted;
the network is :func:`sarsalab.reference.mlp.ref_forward` / ``ref_gradient`` (appendix
B), the bound and the output-to-(mu, sigma) maps are written out here.  Shared with the
fast code: only the packing of the networks (one 'separate' layout) and the
:class:`~sarsalab.learners.actor_critic.Architecture` tables saying which network is
which.

Timing as the compiled learner (uncorrected): the values, actions and gradients at
``x_{t+1}`` are those of the weights before the update made for row ``t``.

A sequence: ``X[t]`` states, ``O[t, s]`` the option of system ``s`` (index within the
system), ``NZ[t, c]`` the standard normal drawn for component ``c``, ``R[t]`` the payoff,
``TERM[t]`` whether the trial ended there (the last row must).

The restart remedy (``params.restart``; the rule in
:mod:`sarsalab.learners.actor_critic`) is written out again in :func:`_selector` and
:func:`_restart`, its draws from :class:`sarsalab._rng.PyStream` on the same RESTART
stream state.
"""

from __future__ import annotations

import numpy as np

from sarsalab import _rng
from sarsalab.reference.mlp import ref_forward, ref_gradient

RESTART_STREAM = 8  # ac_records.RESTART


def _selector(arch, out, state, decay):
    """The restart remedy at one selection: per system, the greedy option of ``Q +``
    the option's largest element bonus sets its elements' idle counts to 0, every other
    element of the system counts one more idle step; then the system's bonuses decay."""
    idle, bonus = state["idle"], state["bonus"]
    for s in range(arch.n_sys):
        lo, k = int(arch.sys_lo[s]), int(arch.sys_n[s])
        if k == 1:
            continue
        options = [[int(el) for el in arch.opt_elem[lo + i] if el >= 0] for i in range(k)]
        values = [out[lo + i] + max([0.0] + [bonus[el] for el in options[i]]) for i in range(k)]
        greedy = int(np.argmax(values))  # the first largest
        members = sorted({el for o in options for el in o})
        for el in members:
            idle[el] += 1
            bonus[el] *= decay
        for el in options[greedy]:
            idle[el] = 0


def _restart(params, arch, nb, w, state, counts):
    """Fresh networks for every element idle for ``restart_after`` steps or more."""
    rng = state["rng"]
    for el in range(arch.n_el):
        if state["idle"][el] < params.restart_after:
            continue
        nets = [int(arch.el_mu[el])] + ([int(arch.el_sig[el])] if arch.el_sig[el] >= 0 else [])
        for i, j in enumerate(nets):
            for q in range(nb):
                w[j * nb + q] = params.init_scale * (2.0 * rng.uniform() - 1.0)
            if i == 0:
                m = 0.05 + 0.9 * rng.uniform()
                w[j * nb + nb - 1] = np.log(m / (1.0 - m))
        state["idle"][el] = 0
        state["bonus"][el] = params.bonus
        counts[el] += 1


def _bound(z: float, lo: float, hi: float, mode: str) -> float:
    if mode == "clip":
        return float(min(max(z, lo), hi))
    y = (z - lo) / (hi - lo)
    return float(lo + (hi - lo) / (1.0 + np.exp(-8.0 * (y - 0.5))))


def _evaluate(params, arch, layout, w, x, opts, noise):
    """Options, bounded actions, Q values and the summed gradient of the selected
    networks (a dense vector) at ``x``."""
    out = ref_forward(layout, w, x)
    grad = np.zeros_like(w)
    chosen = []
    for s in range(arch.n_sys):
        o = int(arch.sys_lo[s]) + (int(opts[s]) if arch.sys_n[s] > 1 else 0)
        chosen.append(o)
        grad += ref_gradient(layout, w, x, o)  # grad Q(x, o)
    u = np.zeros(arch.n_comp)
    smin, smax = params.sigma_min, params.sigma_max
    for c in range(arch.n_comp):
        o = chosen[int(arch.comp_sys[c])]
        el = int(arch.opt_elem[o, c])
        lo, hi = arch.el_lo[el], arch.el_hi[el]
        span = hi - lo
        m = int(arch.el_mu[el])
        mu = lo + span * out[m]
        sg = int(arch.el_sig[el])
        if sg >= 0:
            sigma = span * (smin + (smax - smin) * out[sg])
        else:  # SRV: sigma from the critic's prediction
            sigma = span * (smin + (smax - smin) * (1.0 - min(max(out[o], 0.0), 1.0)))
        z = mu + sigma * noise[c]
        u[c] = _bound(z, lo, hi, params.bound)
        dlnp_dmu = (z - mu) / sigma**2  # eq. 5.4
        dlnp_dsigma = ((z - mu) ** 2 - sigma**2) / sigma**3  # eq. 5.5 (erratum)
        if params.boosted:  # section 5.1.1: eta_mu sigma^2, eta_sigma sigma^3
            dlnp_dmu *= sigma**2
            dlnp_dsigma *= sigma**3
        grad += dlnp_dmu * span * ref_gradient(layout, w, x, m)
        if sg >= 0:
            grad += dlnp_dsigma * span * (smax - smin) * ref_gradient(layout, w, x, sg)
    return chosen, u, out, grad


def ac_reference(params, arch, layout, w0, X, O, NZ, R, TERM, *, restart_seed=0, info=None):
    """Step the on-line AHC / Q-AHC update over a sequence.  Returns ``(W, D, U)``: the
    weights after each row's update, each system's TD error, the bounded actions; with
    the restart remedy ``info`` receives ``restarts`` and ``bonus`` as
    :func:`sarsalab.learners.ac_sequences.sequence_updates` gives them."""
    w = np.array(w0, dtype=np.float64)
    n = len(X)
    nb = layout.hidden_block + layout.output_block
    W = np.zeros((n, len(w)))
    D = np.zeros((n, arch.n_sys))
    U = np.zeros((n, arch.n_comp))
    restarts = np.zeros((n, arch.n_el), dtype=np.int32)
    bonus = np.zeros((n, arch.n_el))
    restart = bool(getattr(params, "restart", False))
    state = {
        "idle": [0] * arch.n_el,
        "bonus": [0.0] * arch.n_el,
        "rng": _rng.PyStream(_rng.make_stream(int(restart_seed), RESTART_STREAM)),
    }

    def evaluate(t):
        res = _evaluate(params, arch, layout, w, X[t], O[t], NZ[t])
        if restart:
            _selector(arch, res[2], state, params.bonus_decay)
        return res

    e = np.zeros_like(w)
    cur = None
    for t in range(n):
        if cur is None:
            e[:] = 0.0
            if restart:
                _restart(params, arch, nb, w, state, restarts[t])
            cur = evaluate(t)
        chosen, u, out, grad = cur
        U[t] = u
        nxt = None if TERM[t] else evaluate(t + 1)
        eps = np.zeros(arch.n_sys)
        for s in range(arch.n_sys):
            boot = 0.0 if nxt is None else params.gamma * nxt[2][nxt[0][s]]
            eps[s] = R[t] + boot - out[chosen[s]]
        e = params.gamma * params.lam * e + grad
        per_weight = np.repeat(eps[arch.net_sys], nb)
        w = w + params.eta * per_weight * e
        W[t] = w
        D[t] = eps
        bonus[t] = state["bonus"]
        cur = nxt
    if info is not None:
        info["restarts"] = restarts
        info["bonus"] = bonus
    return W, D, U
