"""Compiled Bouc-Wen stepping, meant to be called from other numba kernels.

The model (see :mod:`mechacell.piezo.hysteresis` for the physics and units)::

    tau * u' = v_in - u                                      (u = v_in when tau = 0)
    h'       = u' * [(alpha + delta*u) - beta*sign(u')*|h|^(n-1)*h - gamma*|h|^n]
    y        = k1 * u + h

Because h' is proportional to u', h is integrated with u as the independent variable
(classical RK4 along the straight segment between two samples, split into sub-steps
where the segment is long for the loop's curvature). The hysteresis is therefore exactly
rate independent in discrete time, whatever the sample rate; the rate dependence comes
only from the lag, which is discretised exactly for an input linear between samples
(first-order hold).

Layout shared by every kernel here:
    params = [k1, alpha, beta, gamma, n, delta, tau]
    state  = [v_prev, h, u]
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import njit

__all__ = ["N_PARAMS", "N_STATE", "bw_slope", "bw_step", "bw_advance", "lag_coeffs",
           "bw_run", "bw_inverse_run"]

N_PARAMS = 7
N_STATE = 3
_MAX_SUBSTEPS = 256
_RK4_REACH = 0.5  # largest |du| * dslope/dh per RK4 step: well inside RK4's stable region
# a multiplication, not a division, on the state's dependency chain (a loop stepping three
# stacks per sub-step waits on it)
_SIXTH = 1.0 / 6.0


@njit(cache=True)
def bw_slope(h, u, s, alpha, beta, gamma, n, delta):
    """dh/du along a segment whose input moves in direction ``s`` (+1 or -1)."""
    ah = abs(h)
    if ah > 0.0:
        hn = math.exp(n * math.log(ah))
    else:
        hn = 0.0
    # |h|^(n-1)*h written as sign(h)*|h|^n so that n < 1 has no singularity at h = 0
    hn1h = hn if h >= 0.0 else -hn
    return alpha + delta * u - beta * s * hn1h - gamma * hn


@njit(cache=True, inline="always")
def _slope_n1(h, u, s, alpha, beta, gamma, delta):
    # n = 1 kept apart from the general power: with both in one function the compiler
    # evaluates the power on every path, which costs a factor of five in throughput
    return alpha + delta * u - beta * s * h - gamma * abs(h)


@njit(cache=True, inline="always")
def _rk4_n1(h, u0, du, s, alpha, beta, gamma, delta):
    um = u0 + 0.5 * du
    c1 = _slope_n1(h, u0, s, alpha, beta, gamma, delta)
    c2 = _slope_n1(h + 0.5 * du * c1, um, s, alpha, beta, gamma, delta)
    c3 = _slope_n1(h + 0.5 * du * c2, um, s, alpha, beta, gamma, delta)
    c4 = _slope_n1(h + du * c3, u0 + du, s, alpha, beta, gamma, delta)
    return h + du * _SIXTH * (c1 + 2.0 * c2 + 2.0 * c3 + c4)


@njit(cache=True)
def _rk4_gen(h, u0, du, s, alpha, beta, gamma, n, delta):
    um = u0 + 0.5 * du
    c1 = bw_slope(h, u0, s, alpha, beta, gamma, n, delta)
    c2 = bw_slope(h + 0.5 * du * c1, um, s, alpha, beta, gamma, n, delta)
    c3 = bw_slope(h + 0.5 * du * c2, um, s, alpha, beta, gamma, n, delta)
    c4 = bw_slope(h + du * c3, u0 + du, s, alpha, beta, gamma, n, delta)
    return h + du * _SIXTH * (c1 + 2.0 * c2 + 2.0 * c3 + c4)


@njit(cache=True)
def _substeps(h, u0, du, alpha, beta, gamma, n, delta):
    """How many RK4 steps the segment needs: |du| * |d slope / dh| <= _RK4_REACH each
    (n != 1; for n = 1 the slope's Lipschitz bound is |beta| + |gamma|, in _h_step_n1)."""
    bg = abs(beta) + abs(gamma)
    # |h| can grow by at most |du| * |A| over the segment
    reach = abs(h) + abs(du) * (abs(alpha) + abs(delta) * (abs(u0) + abs(du)))
    lip = n * bg * max(reach, 1e-12) ** (n - 1.0) if n > 1.0 else n * bg * max(
        abs(h), 1e-3) ** (n - 1.0)
    m = abs(du) * lip / _RK4_REACH
    if m <= 1.0:
        return 1
    return min(int(math.ceil(m)), _MAX_SUBSTEPS)


@njit(cache=True)
def h_step(h, u0, u1, alpha, beta, gamma, n, delta):
    """h after the input moves in a straight line from ``u0`` to ``u1``."""
    if n == 1.0:
        return _h_step_n1(h, u0, u1, alpha, beta, gamma, delta)
    du = u1 - u0
    if du == 0.0:
        return h
    s = 1.0 if du > 0.0 else -1.0
    m = _substeps(h, u0, du, alpha, beta, gamma, n, delta)
    if m == 1:
        return _rk4_gen(h, u0, du, s, alpha, beta, gamma, n, delta)
    d = du / m
    ui = u0
    for _ in range(m):
        h = _rk4_gen(h, ui, d, s, alpha, beta, gamma, n, delta)
        ui += d
    return h


@njit(cache=True, inline="always")
def _h_step_n1(h, u0, u1, alpha, beta, gamma, delta):
    """:func:`h_step` for n = 1 (the usual exponent), inlined into the caller: a loop
    stepping three stacks per sub-step waits on this chain, so one RK4 step (the usual
    case at a loop's rate) runs without a division or a call on it."""
    du = u1 - u0
    if du == 0.0:
        return h
    s = 1.0 if du > 0.0 else -1.0
    reach = abs(du) * (abs(beta) + abs(gamma)) / _RK4_REACH   # _substeps for n = 1
    if reach <= 1.0:
        return _rk4_n1(h, u0, du, s, alpha, beta, gamma, delta)
    m = min(int(math.ceil(reach)), _MAX_SUBSTEPS)
    d = du / m
    ui = u0
    for _ in range(m):
        h = _rk4_n1(h, ui, d, s, alpha, beta, gamma, delta)
        ui += d
    return h


@njit(cache=True)
def lag_coeffs(tau, dt):
    """(a, b) with u1 = a*u0 + (1-b)*v1 - (a-b)*v0: exact first-order hold."""
    if tau <= 0.0:
        return 0.0, 0.0
    a = math.exp(-dt / tau)
    return a, tau * (1.0 - a) / dt


@njit(cache=True, inline="always")
def lag_step(u, v0, v1, a, b):
    return a * u + (1.0 - b) * v1 - (a - b) * v0


@njit(cache=True)
def bw_step(params, state, v1, dt):
    """Advance ``state`` in place to the new input sample ``v1``; return the output y."""
    a, b = lag_coeffs(params[6], dt)
    y, state[1], state[2] = bw_advance(params[0], params[1], params[2], params[3], params[4],
                                       params[5], state[0], state[1], state[2], v1, a, b)
    state[0] = v1
    return y


@njit(cache=True, inline="always")
def bw_advance(k1, alpha, beta, gamma, n, delta, v0, h, u, v1, a, b):
    """The step on scalars: previous input ``v0``, state ``h``, ``u``; returns
    ``(y, h_new, u_new)`` (what compiled loops call, with no array views per step)."""
    u1 = lag_step(u, v0, v1, a, b)
    if n == 1.0:
        h1 = _h_step_n1(h, u, u1, alpha, beta, gamma, delta)
    else:
        h1 = h_step(h, u, u1, alpha, beta, gamma, n, delta)
    return k1 * u1 + h1, h1, u1


@njit(cache=True)
def bw_run(params, state, v, dt, out):
    """Run the model over the samples ``v`` (spacing ``dt``), writing y to ``out``.

    ``state`` is updated in place so a later call continues where this one stopped.
    """
    k1, alpha, beta, gamma, n, delta = (params[0], params[1], params[2], params[3],
                                        params[4], params[5])
    a, b = lag_coeffs(params[6], dt)
    v0 = state[0]
    h = state[1]
    u = state[2]
    for i in range(v.shape[0]):
        out[i], h, u = bw_advance(k1, alpha, beta, gamma, n, delta, v0, h, u, v[i], a, b)
        v0 = v[i]
    state[0] = v0
    state[1] = h
    state[2] = u


@njit(cache=True)
def _invert_segment(h0, u0, yt, k1, alpha, beta, gamma, n, delta, tol, max_iter):
    """u1 with k1*u1 + h(u0 -> u1) = yt: safeguarded Newton; returns (u1, converged)."""
    y0 = k1 * u0 + h0
    s0 = 1.0 if yt >= y0 else -1.0
    g = k1 + bw_slope(h0, u0, s0, alpha, beta, gamma, n, delta)
    if g <= 1e-12:
        return u0, False
    u1 = u0 + (yt - y0) / g
    lo = -np.inf
    hi = np.inf
    for _ in range(max_iter):
        h1 = h_step(h0, u0, u1, alpha, beta, gamma, n, delta)
        f = k1 * u1 + h1 - yt
        if abs(f) <= tol:
            return u1, True
        if f > 0.0:
            hi = u1
        else:
            lo = u1
        s = 1.0 if u1 >= u0 else -1.0
        d = k1 + bw_slope(h1, u1, s, alpha, beta, gamma, n, delta)
        cand = u1 - f / d if d > 1e-12 else np.nan
        if not (lo < cand < hi):
            if math.isinf(lo) or math.isinf(hi):
                width = abs(f) / g + tol
                cand = u1 + width if f < 0.0 else u1 - width
            else:
                cand = 0.5 * (lo + hi)
        u1 = cand
    return u1, False


@njit(cache=True)
def bw_inverse_run(params, state, y_target, dt, out, tol, max_iter):
    """Feedforward compensator: the v_in samples that make the model output ``y_target``.

    Per sample: invert the hysteresis on the same discrete step the forward kernel takes
    (safeguarded Newton for u), then the lag exactly (a first-order lead). So
    forward(inverse(y)) reproduces y to ``tol``. Returns the number of samples that did
    not converge.
    """
    k1, alpha, beta, gamma, n, delta = (params[0], params[1], params[2], params[3],
                                        params[4], params[5])
    a, b = lag_coeffs(params[6], dt)
    v0 = state[0]
    h = state[1]
    u = state[2]
    failures = 0
    for i in range(y_target.shape[0]):
        u1, ok = _invert_segment(h, u, y_target[i], k1, alpha, beta, gamma, n, delta, tol,
                                 max_iter)
        if not ok:
            failures += 1
        h = h_step(h, u, u1, alpha, beta, gamma, n, delta)
        v1 = (u1 - a * u + (a - b) * v0) / (1.0 - b)
        u = u1
        v0 = v1
        out[i] = v1
    state[0] = v0
    state[1] = h
    state[2] = u
    return failures
