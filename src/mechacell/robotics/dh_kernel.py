"""Compiled standard-DH chains: the frames of many joint vectors at once.

Numpy's batched 4x4 products (``t @ m`` per link over N poses) spend their time in
per-matrix overhead, not arithmetic. Each DH link ``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` has
a fixed sparse pattern, so ``t @ link`` is twelve short dot products written out; one
compiled loop over poses and links does the whole chain. Measured in
``benchmarks/ik_speed.py`` through the refined solve, which is frame-bound.
"""

from __future__ import annotations

import numpy as np

from ..jit import njit

__all__ = ["dh_frames", "dh_last", "dh_last_numpy"]


@njit(cache=True, inline="always")
def _step(t, ct, st, ca, sa, a, d, out):
    """``out = t @ link`` for one DH link (4x4 each)."""
    for i in range(4):
        t0, t1, t2 = t[i, 0], t[i, 1], t[i, 2]
        out[i, 0] = t0 * ct + t1 * st
        out[i, 1] = (t1 * ct - t0 * st) * ca + t2 * sa
        out[i, 2] = (t0 * st - t1 * ct) * sa + t2 * ca
        out[i, 3] = a * (t0 * ct + t1 * st) + t2 * d + t[i, 3]


@njit(cache=True, inline="always")
def _link_values(k, qk, theta_offset, d, prismatic):
    if prismatic[k]:
        return theta_offset[k], qk + d[k]
    return qk + theta_offset[k], d[k]


@njit(cache=True)
def dh_frames(base, theta_offset, d, a, alpha, prismatic, q, count):
    """Frames 0..count (N, count+1, 4, 4) of the DH chain for joints ``q`` (N, >= count):
    the base first, then each link's frame (no tool)."""
    n = q.shape[0]
    out = np.empty((n, count + 1, 4, 4))
    ca, sa = np.cos(alpha), np.sin(alpha)
    for p in range(n):
        out[p, 0] = base
        for k in range(count):
            th, dk = _link_values(k, q[p, k], theta_offset, d, prismatic)
            _step(out[p, k], np.cos(th), np.sin(th), ca[k], sa[k], a[k], dk, out[p, k + 1])
    return out


@njit(cache=True)
def dh_last(base, theta_offset, d, a, alpha, prismatic, q):
    """The last frame (N, 4, 4) of the whole chain for joints ``q`` (N, n) (no tool)."""
    n, m = q.shape
    out = np.empty((n, 4, 4))
    ca, sa = np.cos(alpha), np.sin(alpha)
    t = np.empty((4, 4))
    for p in range(n):
        t[:] = base
        for k in range(m):
            th, dk = _link_values(k, q[p, k], theta_offset, d, prismatic)
            _step(t, np.cos(th), np.sin(th), ca[k], sa[k], a[k], dk, out[p])
            t[:] = out[p]
    return out


def dh_last_numpy(base, theta_offset, d, a, alpha, prismatic, q):
    """:func:`dh_last` in NumPy: the same products in the same order, over the poses at
    once (equal to the kernel's within rounding; bitwise on this project's machines).
    About 200 us a call where the kernel takes 4 us, but no compiled code to load: the
    kernel's first call in a process costs about 0.5 s (numba loading its own modules),
    on a cold cache seconds of compiling."""
    n, m = q.shape
    ca, sa = np.cos(alpha), np.sin(alpha)
    t = np.broadcast_to(base, (n, 4, 4)).copy()
    out = np.empty_like(t)
    for k in range(m):
        if prismatic[k]:
            th, dk = np.full(n, theta_offset[k]), q[:, k] + d[k]
        else:
            th, dk = q[:, k] + theta_offset[k], np.full(n, d[k])
        ct, st = np.cos(th)[:, None], np.sin(th)[:, None]
        t0, t1, t2 = t[:, :, 0], t[:, :, 1], t[:, :, 2]
        out[:, :, 0] = t0 * ct + t1 * st
        out[:, :, 1] = (t1 * ct - t0 * st) * ca[k] + t2 * sa[k]
        out[:, :, 2] = (t0 * st - t1 * ct) * sa[k] + t2 * ca[k]
        out[:, :, 3] = a[k] * (t0 * ct + t1 * st) + t2 * dk[:, None] + t[:, :, 3]
        t, out = out, t
    return t
