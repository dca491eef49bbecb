"""Compiled Bouc-Wen stepping, meant to be called from other numba kernels.

The model (see :mod:`mechacell.piezo.hysteresis` for the physics and units)::

    tau * du/dt = v_in - u                                   (u = v_in when tau = 0)
    dh/dt = v_in' * [(alpha + delta*v_in) - beta*sign(v_in')*|h|^(n-1)*h - gamma*|h|^n]
    y     = k1 * u + h

Because dh/dt is proportional to dv_in/dt, h is integrated with v_in as the independent
variable (classical RK4 along the straight segment between two samples). That makes the
hysteresis part exactly rate independent in discrete time, whatever the sample rate; the
rate dependence comes only from the lag on the linear path, which is discretised exactly
for an input that is linear between samples (first-order hold).

Layout shared by every kernel here:
    params = [k1, alpha, beta, gamma, n, delta, tau]
    state  = [v_prev, h, u]
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "N_PARAMS",
    "N_STATE",
    "bw_slope",
    "bw_step",
    "bw_run",
    "bw_inverse_run",
]

N_PARAMS = 7
N_STATE = 3


@njit(cache=True)
def bw_slope(h, v, s, alpha, beta, gamma, n, delta):
    """dh/dv_in along a segment whose input moves in direction ``s`` (+1 or -1)."""
    ah = abs(h)
    if n == 1.0:
        hn = ah
    elif ah > 0.0:
        hn = math.exp(n * math.log(ah))
    else:
        hn = 0.0
    # |h|^(n-1)*h written as sign(h)*|h|^n so that n < 1 has no singularity at h = 0
    hn1h = hn if h >= 0.0 else -hn
    return alpha + delta * v - beta * s * hn1h - gamma * hn


@njit(cache=True)
def _slope_n1(h, v, s, alpha, beta, gamma, delta):
    # n = 1 written separately: with the general power in the same function the compiler
    # evaluates it on both branches, which costs a factor of five in throughput
    hn1h = h
    return alpha + delta * v - beta * s * hn1h - gamma * abs(h)


@njit(cache=True)
def _h_step_n1(h, v0, v1, alpha, beta, gamma, delta):
    dv = v1 - v0
    if dv == 0.0:
        return h
    s = 1.0 if dv > 0.0 else -1.0
    vm = v0 + 0.5 * dv
    c1 = _slope_n1(h, v0, s, alpha, beta, gamma, delta)
    c2 = _slope_n1(h + 0.5 * dv * c1, vm, s, alpha, beta, gamma, delta)
    c3 = _slope_n1(h + 0.5 * dv * c2, vm, s, alpha, beta, gamma, delta)
    c4 = _slope_n1(h + dv * c3, v1, s, alpha, beta, gamma, delta)
    return h + dv * (c1 + 2.0 * c2 + 2.0 * c3 + c4) / 6.0


@njit(cache=True)
def _h_step_gen(h, v0, v1, alpha, beta, gamma, n, delta):
    dv = v1 - v0
    if dv == 0.0:
        return h
    s = 1.0 if dv > 0.0 else -1.0
    vm = v0 + 0.5 * dv
    c1 = bw_slope(h, v0, s, alpha, beta, gamma, n, delta)
    c2 = bw_slope(h + 0.5 * dv * c1, vm, s, alpha, beta, gamma, n, delta)
    c3 = bw_slope(h + 0.5 * dv * c2, vm, s, alpha, beta, gamma, n, delta)
    c4 = bw_slope(h + dv * c3, v1, s, alpha, beta, gamma, n, delta)
    return h + dv * (c1 + 2.0 * c2 + 2.0 * c3 + c4) / 6.0


@njit(cache=True)
def _h_step(h, v0, v1, alpha, beta, gamma, n, delta):
    if n == 1.0:
        return _h_step_n1(h, v0, v1, alpha, beta, gamma, delta)
    return _h_step_gen(h, v0, v1, alpha, beta, gamma, n, delta)


@njit(cache=True)
def _lag_coeffs(tau, dt):
    """(a, b) with u1 = a*u0 + v1 - a*v0 - b*(v1 - v0): exact first-order hold."""
    if tau <= 0.0:
        return 0.0, 0.0
    a = math.exp(-dt / tau)
    return a, tau * (1.0 - a) / dt


@njit(cache=True)
def _lag_step(u, v0, v1, a, b):
    return a * u + v1 - a * v0 - b * (v1 - v0)


@njit(cache=True)
def bw_step(params, state, v1, dt):
    """Advance ``state`` in place to the new input sample ``v1``; return the output y."""
    k1, alpha, beta, gamma, n, delta, tau = (
        params[0], params[1], params[2], params[3], params[4], params[5], params[6]
    )
    v0 = state[0]
    a, b = _lag_coeffs(tau, dt)
    h = _h_step(state[1], v0, v1, alpha, beta, gamma, n, delta)
    u = _lag_step(state[2], v0, v1, a, b)
    state[0] = v1
    state[1] = h
    state[2] = u
    return k1 * u + h


@njit(cache=True)
def bw_run(params, state, v, dt, out):
    """Run the model over the samples ``v`` (spacing ``dt``), writing y to ``out``.

    ``state`` is updated in place so a later call continues where this one stopped.
    """
    k1, alpha, beta, gamma, n, delta, tau = (
        params[0], params[1], params[2], params[3], params[4], params[5], params[6]
    )
    a, b = _lag_coeffs(tau, dt)
    v0 = state[0]
    h = state[1]
    u = state[2]
    for i in range(v.shape[0]):
        v1 = v[i]
        h = _h_step(h, v0, v1, alpha, beta, gamma, n, delta)
        u = _lag_step(u, v0, v1, a, b)
        v0 = v1
        out[i] = k1 * u + h
    state[0] = v0
    state[1] = h
    state[2] = u


@njit(cache=True)
def bw_inverse_run(params, state, y_target, dt, out, tol, max_iter):
    """Feedforward compensator: find v_in such that the model's y equals ``y_target``.

    Each sample solves the scalar equation y(v1) = y_target with a safeguarded Newton
    iteration on the *same* discrete step the forward kernel takes, so forward(inverse(y))
    reproduces y to ``tol``. Returns the number of samples that did not converge (their
    v_in is the best bracketed estimate).
    """
    k1, alpha, beta, gamma, n, delta, tau = (
        params[0], params[1], params[2], params[3], params[4], params[5], params[6]
    )
    a, b = _lag_coeffs(tau, dt)
    du_dv1 = 1.0 - b if tau > 0.0 else 1.0
    v0 = state[0]
    h0 = state[1]
    u0 = state[2]
    failures = 0
    for i in range(y_target.shape[0]):
        yt = y_target[i]
        y_prev = k1 * u0 + h0
        # slope of y w.r.t. v1 at the start of the segment, used for the first guess
        g = k1 * du_dv1 + bw_slope(h0, v0, 1.0 if yt >= y_prev else -1.0,
                                  alpha, beta, gamma, n, delta)
        if g <= 1e-12:
            g = 1e-12
        v1 = v0 + (yt - y_prev) / g
        lo = -np.inf
        hi = np.inf
        converged = False
        for _ in range(max_iter):
            h1 = _h_step(h0, v0, v1, alpha, beta, gamma, n, delta)
            u1 = _lag_step(u0, v0, v1, a, b)
            f = k1 * u1 + h1 - yt
            if abs(f) <= tol:
                converged = True
                break
            if f > 0.0:
                hi = v1
            else:
                lo = v1
            s = 1.0 if v1 >= v0 else -1.0
            d = k1 * du_dv1 + bw_slope(h1, v1, s, alpha, beta, gamma, n, delta)
            step_ok = d > 1e-12
            cand = v1 - f / d if step_ok else v1
            if not step_ok or not (lo < cand < hi):
                if math.isinf(lo) or math.isinf(hi):
                    # expand towards the side where the root must lie
                    width = abs(f) / max(abs(g), 1e-12) + 1e-12
                    cand = v1 + width if f < 0.0 else v1 - width
                else:
                    cand = 0.5 * (lo + hi)
            v1 = cand
        if not converged:
            failures += 1
        h0 = _h_step(h0, v0, v1, alpha, beta, gamma, n, delta)
        u0 = _lag_step(u0, v0, v1, a, b)
        v0 = v1
        out[i] = v1
    state[0] = v0
    state[1] = h0
    state[2] = u0
    return failures
