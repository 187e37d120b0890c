"""Slow plain-NumPy references for the connectionist learners of thesis chapter 3.

Nothing here calls :mod:`sarsalab.approx.mlp`, :mod:`sarsalab.rules`,
:mod:`sarsalab.policy` or :mod:`sarsalab.learners.connectionist`: the MLP, its gradient,
the TD errors and trace decays of every rule, the on-line algorithms of figs. 3.3 and 3.4
and the backward-replay recursion (eqs. 3.15-3.16) are written again from the thesis, in
the thesis's own form (the learning rate multiplies the TD error, ``e`` holds the newest
gradient, the trace is ``e = gamma_t lambda e + grad Q_t``), so that the tests compare
two implementations of the same equations.  The only things shared with the fast code
are the *packing* of the flat weight vector (documented in :mod:`sarsalab.approx.mlp`
and re-implemented by :func:`unpack`) and the sizes in a
:class:`~sarsalab.approx.mlp.Layout`.

A *sequence* is four arrays over rows ``t``: inputs ``X[t]`` (the state ``x_t``), the
action ``A[t]`` taken there, the payoff ``R[t]`` received for it and ``TERM[t]``, whether
the trial ended with that action.  The row after a non-terminal row is the next state of
the same trial; the row after a terminal row starts a new trial (traces reset).  The last
row must be terminal.  Action probabilities are the Boltzmann ones at ``temperature``
(eq. 4.1 with the sign of NOTES.md: ``P ∝ exp(+Q/T)``), or the greedy distribution at
``T = 0``.

'Uncorrected' (the default, figs. 3.3-3.4 as sarsalab reads them): the gradient of
``Q_t`` is taken with the weights as they were when ``Q_t`` was computed for the action
selection, and the TD errors use the values read then.  'Corrected' (fig. 3.2 step 5b):
after each weight update ``Q(x_t, .)`` and ``grad Q_t`` are recomputed at the new weights;
the probabilities stay those the action was drawn from.
"""

from __future__ import annotations

import numpy as np

#: the rules of thesis chapter 2 by their command-line names
SINGLE_ERROR = ("one-step", "standard", "fixed", "modified", "summation", "fixed-summation")
TWO_ERROR = ("q-lambda", "summation-q-lambda")


# --------------------------------------------------------------------------------------------
# the MLP (appendix B)


def unpack(layout, w: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, float]]:
    """Per output ``k``: ``(W1 (H x I), b1 (H), w2 (H), b2)`` as views/values of ``w``
    (for the multi network every output shares ``W1, b1``)."""
    n_in, n_hid, n_out = layout.n_in, layout.n_hid, layout.n_out
    hb = n_hid * n_in + n_hid
    ob = n_hid + 1
    nets = []
    for k in range(n_out):
        base = 0 if layout.architecture == "multi" else k * (hb + ob)
        obase = hb + k * ob if layout.architecture == "multi" else base + hb
        w1 = w[base : base + n_hid * n_in].reshape(n_hid, n_in)
        b1 = w[base + n_hid * n_in : base + hb]
        nets.append((w1, b1, w[obase : obase + n_hid], w[obase + n_hid]))
    return nets


def _sig(s):
    return 1.0 / (1.0 + np.exp(-s))


def ref_forward(layout, w: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``Q(x, .)``: ``o = f(w2 . f(W1 x + b1) + b2)`` per output (eqs. B.1-B.2)."""
    x = np.asarray(x, dtype=np.float64)
    return np.array([_sig(w2 @ _sig(w1 @ x + b1) + b2) for w1, b1, w2, b2 in unpack(layout, w)])


def ref_gradient(layout, w: np.ndarray, x: np.ndarray, k: int) -> np.ndarray:
    """``dQ(x, k)/dw`` as a dense vector, by eqs. B.3 (output layer) and B.4 (hidden)."""
    x = np.asarray(x, dtype=np.float64)
    grad = np.zeros_like(w)
    view = unpack(layout, grad)[k]  # views into grad at output k's weights
    w1, b1, w2, b2 = unpack(layout, w)[k]
    o_j = _sig(w1 @ x + b1)
    o_i = _sig(w2 @ o_j + b2)
    fp_i = o_i * (1.0 - o_i)
    g_w2 = fp_i * o_j  # B.3
    g_b1 = fp_i * w2 * o_j * (1.0 - o_j)  # B.4 with o_k = 1 (bias)
    view[0][...] = np.outer(g_b1, x)  # B.4
    view[1][...] = g_b1
    view[2][...] = g_w2
    n_in, n_hid = layout.n_in, layout.n_hid
    b2_index = (
        n_hid * (n_in + 1) + k * (n_hid + 1) + n_hid
        if layout.architecture == "multi"
        else k * (n_hid * (n_in + 2) + 1) + n_hid * (n_in + 2)
    )
    grad[b2_index] = fp_i
    return grad


def probabilities(q: np.ndarray, temperature: float) -> np.ndarray:
    """Boltzmann ``P(a) = exp(Q_a / T) / sum_b exp(Q_b / T)`` (eq. 4.1, sign corrected);
    at ``T = 0`` the greedy distribution (``1/k`` on each of ``k`` tied maxima)."""
    q = np.asarray(q, dtype=np.float64)
    if temperature == 0.0:
        top = q == q.max()
        return top / top.sum()
    z = np.exp((q - q.max()) / temperature)
    return z / z.sum()


# --------------------------------------------------------------------------------------------
# on-line algorithms (figs. 3.3 and 3.4)


def _bootstrap(rule: str, q: np.ndarray, p: np.ndarray, a: int) -> float:
    """The value of ``x_{t+1}`` in the rule's target: max (Watkins), the selected value
    (Modified Q, eq. 2.25) or the expectation under the behaviour policy (Summation)."""
    if rule == "modified":
        return float(q[a])
    if rule in ("summation", "fixed-summation", "summation-q-lambda"):
        return float(p @ q)
    return float(q.max())


def _trace_factor(rule: str, gamma: float, q: np.ndarray, p: np.ndarray, a: int) -> float:
    """``gamma_t`` of eq. 2.9 for the trace before ``grad Q_t`` is added at state ``x_t``
    with action ``a``: 0 for one-step Q, 0 after a non-greedy action for standard Q (eq.
    2.24), ``gamma P(a_t|x_t)`` for summation Q (eq. 2.29), ``gamma`` otherwise."""
    if rule == "one-step":
        return 0.0
    if rule == "standard":
        return gamma if q[a] >= q.max() else 0.0
    if rule == "summation":
        return gamma * float(p[a])
    return gamma


def online_reference(
    layout,
    rule: str,
    w0: np.ndarray,
    X: np.ndarray,
    A: np.ndarray,
    R: np.ndarray,
    TERM: np.ndarray,
    *,
    lam: float,
    gamma: float,
    eta: float,
    temperature: float,
    corrected: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Step the on-line algorithm of fig. 3.3 (single-error rules; standard Q with the
    trace cut) or fig. 3.4 (Q(lambda), Summation Q(lambda)) over a sequence.

    Returns ``(W, D)``: ``W[t]`` the weights after the update made for row ``t`` (the
    transition ``x_t -> x_{t+1}``), ``D[t]`` that update's TD error (for fig. 3.4 the
    error of the newest gradient).
    """
    w = np.array(w0, dtype=np.float64)
    n = len(A)
    W = np.empty((n, len(w)))
    D = np.empty(n)
    two = rule in TWO_ERROR
    start = True
    for t in range(n):
        if start:  # stage 1-3: reset the traces, values at x_0, select a_0
            e = np.zeros_like(w)
            q = ref_forward(layout, w, X[t])
            p = probabilities(q, temperature)
            grad = ref_gradient(layout, w, X[t], int(A[t]))
            if not two:  # fig. 3.3 stage 6 at t = 0: e_0 = grad Q_0
                e = grad.copy()
            start = False
        a = int(A[t])
        r = float(R[t])
        q_prev, p_prev, grad_prev = q, p, grad
        if TERM[t]:  # no bootstrap after the final payoff
            target = r
        else:
            q = ref_forward(layout, w, X[t + 1])  # stage 3 of the next step: Q(x_{t+1}, .)
            p = probabilities(q, temperature)
            a_next = int(A[t + 1])
            grad = ref_gradient(layout, w, X[t + 1], a_next)  # before the update (uncorrected)
            target = r + gamma * _bootstrap(rule, q, p, a_next)
        delta = target - q_prev[a]
        if two:  # fig. 3.4 stage 4-5
            base = q_prev.max() if rule == "q-lambda" else float(p_prev @ q_prev)
            w = w + eta * (delta * grad_prev + (target - base) * e)
            e = gamma * lam * (e + grad_prev)
        else:  # fig. 3.3 stage 4
            w = w + eta * delta * e
        W[t] = w
        D[t] = delta
        if TERM[t]:
            start = True
            continue
        # gamma_t from the values the action was selected with (greedy or not, P(a_t|x_t))
        factor = _trace_factor(rule, gamma, q, p, a_next)
        if corrected:  # fig. 3.2 step 5b: the selected output and its gradient afresh
            q = ref_forward(layout, w, X[t + 1])
            grad = ref_gradient(layout, w, X[t + 1], a_next)
        if not two:  # fig. 3.3 stage 6: e_t = gamma_t lambda e_{t-1} + grad Q_t
            e = factor * lam * e + grad
    return W, D


# --------------------------------------------------------------------------------------------
# backward replay (Lin; eqs. 3.15-3.16)


def replay_reference(
    layout,
    rule: str,
    w0: np.ndarray,
    X: np.ndarray,
    A: np.ndarray,
    greedy: np.ndarray,
    final_payoff: float,
    *,
    lam: float,
    gamma: float,
    eta: float,
) -> np.ndarray:
    """Replay one stored trial of ``n = len(A)`` actions backwards and return the weights.

    ``Q'_{n-1} = r_{n-1}`` (the final payoff, no bootstrap); for ``t < n - 1``
    ``Q'_t = r_t + gamma [(1 - lambda) max_a Q(x_{t+1}, a) + lambda Q'_{t+1}]`` with
    ``r_t = 0`` and the current weights (eq. 3.16); then ``w += eta (Q'_t - Q_t) grad Q_t``
    (eq. 3.15).  Standard Q uses ``lambda = 0`` where the action at ``t + 1`` was not
    greedy (``greedy[t + 1]`` false); Modified Q uses ``Q(x_{t+1}, a_{t+1})`` for the max;
    Q(lambda) is the recursion as printed.
    """
    if rule not in ("standard", "q-lambda", "modified"):
        raise ValueError(f"no backward replay for {rule!r}")
    w = np.array(w0, dtype=np.float64)
    n = len(A)
    q_dash = None
    for t in range(n - 1, -1, -1):
        if t == n - 1:
            q_dash = float(final_payoff)
        else:
            q_next = ref_forward(layout, w, X[t + 1])
            boot = q_next[int(A[t + 1])] if rule == "modified" else q_next.max()
            lam_t = 0.0 if (rule == "standard" and not greedy[t + 1]) else lam
            q_dash = 0.0 + gamma * ((1.0 - lam_t) * boot + lam_t * q_dash)
        a = int(A[t])
        q_t = ref_forward(layout, w, X[t])[a]
        w = w + eta * (q_dash - q_t) * ref_gradient(layout, w, X[t], a)
    return w


# --------------------------------------------------------------------------------------------
# a whole on-line training run in plain NumPy (end-to-end oracle and benchmark baseline)


def _draw(q: np.ndarray, temperature: float, stream) -> tuple[int, np.ndarray]:
    """An action and the probabilities it was drawn with, consuming ``stream`` (a
    :class:`sarsalab._rng.PyStream`) exactly as sarsalab's selectors do: Boltzmann weights
    ``exp((Q - max Q) / T)`` (taken as 0 below ``exp(-37)``), ``u = uniform * total``, the
    first action whose cumulative weight exceeds ``u``; at ``T = 0`` a uniformly random one
    of the tied maxima (``randint(k)``, drawn only if ``k > 1``)."""
    n = len(q)
    if temperature == 0.0:
        top = [i for i in range(n) if q[i] == q.max()]
        pick = 0 if len(top) == 1 else stream.randint(len(top))
        return top[pick], probabilities(q, 0.0)
    x = (q - q.max()) / temperature
    z = np.where(x > -37.0, np.exp(x), 0.0)
    u = stream.uniform() * z.sum()
    a = min(int((np.cumsum(z) <= u).sum()), n - 1)
    return a, z / z.sum()


def numpy_online_train(world, params, n_trials: int, seed: int) -> dict:
    """On-line training on the robot world in plain NumPy: figs. 3.3 / 3.4 as in
    :func:`online_reference` (uncorrected), with the world of
    :mod:`sarsalab.reference.robot` (NumPy sensors, coding and moves).  Rooms come from
    the compiled generator (the data, not the method), the streams are the compiled
    learner's (ROOMS, AGENT, EVENTS, INIT of ``seed``), so for as long as no action is a
    near tie the two runs take the same actions.  Returns ``payoff``, ``steps``,
    ``weights``; also the benchmark's plain-NumPy baseline (same work per step: sensing,
    all K networks, Boltzmann selection, TD error, trace and weight updates)."""
    from sarsalab import _rng
    from sarsalab.approx.mlp import Layout
    from sarsalab.envs import robot as env
    from sarsalab.reference.robot import final_payoff_py, move_np, observe_np

    if params.corrected or params.method != "online":
        raise ValueError("numpy_online_train does the uncorrected on-line method only")
    after = getattr(params, "gradient", "before") == "after"  # fig. 3.2: step 6 after step 5
    rule = params.rule
    two = rule in TWO_ERROR
    lay = Layout(env.N_INPUTS, params.hidden, world.n_actions, params.architecture)
    init = _rng.PyStream(_rng.make_stream(seed, env.INIT))
    w = np.array([params.init_scale * (2.0 * init.uniform() - 1.0) for _ in range(lay.n_weights)])
    room = world.arrays()  # the compiled generator's arrays, read by the NumPy twins below
    wp, meta, segs, circs, bounds = room
    rooms = _rng.make_stream(seed, env.ROOMS)
    agent = _rng.PyStream(_rng.make_stream(seed, env.AGENT))
    events = _rng.PyStream(_rng.make_stream(seed, env.EVENTS))
    lam, gamma, eta = params.lam, params.gamma, params.eta
    body = env.new_body()
    pose = body.pose
    payoffs, lengths = [], []
    for trial in range(n_trials):
        if trial >= params.t_trials:
            temp = params.t_end
        else:
            temp = params.t_start + (params.t_end - params.t_start) * (trial / params.t_trials)
        env.generate_room(room, rooms, body)
        x = observe_np(wp, meta, segs, circs, pose)[1]
        q = ref_forward(lay, w, x)
        a, p = _draw(q, temp, agent)
        grad = ref_gradient(lay, w, x, a)
        e = np.zeros_like(w) if two else grad.copy()
        for t in range(world.max_steps):
            out = move_np(wp, meta, segs, circs, bounds, pose, a, events)
            q_prev, p_prev, grad_prev, a_prev = q, p, grad, a
            if out != env.RUNNING or t + 1 == world.max_steps:
                end = out if out != env.RUNNING else env.TIMEOUT
                target = final_payoff_py(wp, meta, pose, end)
                finished = True
            else:
                x = observe_np(wp, meta, segs, circs, pose)[1]
                q = ref_forward(lay, w, x)
                a, p = _draw(q, temp, agent)
                grad = None if after else ref_gradient(lay, w, x, a)
                target = gamma * _bootstrap(rule, q, p, a)
                finished = False
            delta = target - q_prev[a_prev]
            if two:
                base = q_prev.max() if rule == "q-lambda" else float(p_prev @ q_prev)
                w = w + eta * (delta * grad_prev + (target - base) * e)
                e = gamma * lam * (e + grad_prev)
                if after and not finished:
                    grad = ref_gradient(lay, w, x, a)  # at the weights just updated
            else:
                w = w + eta * delta * e
                if after and not finished:
                    grad = ref_gradient(lay, w, x, a)
                if not finished:
                    e = _trace_factor(rule, gamma, q, p, a) * lam * e + grad
            if finished:
                payoffs.append(target)
                lengths.append(t + 1)
                break
    return {"payoff": np.array(payoffs), "steps": np.array(lengths), "weights": w}
