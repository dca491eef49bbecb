"""The compiled core of the full-discretization method: the monodromy matrix of the
milling delay system over one principal period, and its spectral radius.

The system (see :mod:`mechacell.machining.stability`) is
``ṡ = A s + Σ_j a B̃_j(t) (C s(t) - r(t - τ_j))`` with ``r = C s`` and ``B̃_j = -B H_j``.
One period is S steps (of possibly different lengths: a stretch where no tooth cuts is
one exact step); each delay τ_j is d_j steps. The forcing ``q = Σ_j a B̃_j (C s - r_{-d_j})``
is interpolated over each step through its two nodes and the one before (second-order
full discretization, Ding, Zhu, Zhang & Ding 2010), or through the two nodes alone on
the first step after a tooth enters or leaves:

``s_{i+1} = Φ s_i + W+ q_{i+1} + W0 q_i + W- q_{i-1}``,

with ``Φ = e^{AΔt}`` and ``W`` the integrals of ``e^{A(Δt-σ)}`` against the Lagrange
basis (:func:`mechacell.machining.stability._step_weights`); ``q_{i+1}`` holds
``s_{i+1}``, so each step solves ``(I - a W+ B̃_{i+1} C) s_{i+1} = ...``.
Only the displacement history is kept, not the whole state, and only in the directions
the structure moves (``p`` = 2, or 1 for a structure flexible along one direction, such
as the 1-DOF benchmark): the discrete map has ``n + p (d_max + 1)`` states instead of
``n (d_max + 1)`` (a 20-state device with 40 steps: 102 instead of 820). The eigenvalues
are most of the cost and grow as the cube of that size.
"""

from __future__ import annotations

import numpy as np

from ..jit import njit

__all__ = ["monodromy", "spectral_radius", "multiplier_moduli"]


@njit(cache=True)
def monodromy(phi, wp, w0, wm, bp, bl, br, c, delays, a):
    """The discrete map over one period.

    Parameters
    ----------
    phi : (S, n, n) each step's ``Φ`` (steps may differ in length).
    wp, w0, wm : (S, n, n) each step's weights of the forcing at its right node, its left
        node and the node before (zero for a step that interpolates linearly).
    bp, bl, br : (terms, S, n, p) ``B̃_j`` at the node before, the left and the right node
        of each step, one-sided (a tooth entering or leaving at a node is exact).
    c : (p, n) displacement output (p = 1 or 2 directions).
    delays : (terms,) int, each ≥ 2 steps.
    a : axial depth of cut [m].

    Returns
    -------
    (n + p (d_max + 1),) square: the monodromy matrix on ``[s, r_{-1}, .., r_{-d_max-1}]``.
    """
    p, n = c.shape
    terms, steps = bl.shape[0], bl.shape[1]
    dmax = 0
    for j in range(terms):
        dmax = max(dmax, delays[j])
    hist = dmax + 1
    size = n + p * hist
    psi = np.eye(size)
    eye = np.eye(n)
    # the history is a ring: slot k (r_{i-1-k}) lies at rows n + p ((head + k) % hist),
    # so a step writes one slot instead of moving all of them (a revolution's history
    # of hundreds of steps would otherwise cost more to move than to advance)
    head = 0
    for i in range(steps):
        b_m = np.zeros((n, p))
        b_0 = np.zeros((n, p))
        b_p = np.zeros((n, p))
        for j in range(terms):
            b_m += bp[j, i]
            b_0 += bl[j, i]
            b_p += br[j, i]
        lhs = eye - a * (wp[i] @ b_p @ c)
        top = (phi[i] + a * (w0[i] @ b_0 @ c)) @ psi[:n]
        last = n + p * head
        top += a * (wm[i] @ b_m) @ psi[last:last + p]           # C s_{i-1} = r_{i-1}
        for j in range(terms):
            d = delays[j]
            nxt = n + p * ((head + d - 2) % hist)   # rows of r_{i+1-d}
            cur = n + p * ((head + d - 1) % hist)   # rows of r_{i-d}
            prv = n + p * ((head + d) % hist)       # rows of r_{i-1-d}
            top -= a * (wp[i] @ br[j, i]) @ psi[nxt:nxt + p]
            top -= a * (w0[i] @ bl[j, i]) @ psi[cur:cur + p]
            top -= a * (wm[i] @ bp[j, i]) @ psi[prv:prv + p]
        head = (head - 1) % hist           # r_{i-k} becomes slot k of step i + 1 ...
        now = n + p * head                 # ... and r_i, in the oldest's place, slot 0
        psi[now:now + p] = c @ psi[:n]
        psi[:n] = np.linalg.solve(lhs, top)
    out = np.empty_like(psi)
    out[:n] = psi[:n]
    for k in range(hist):
        at = n + p * ((head + k) % hist)
        out[n + p * k:n + p * k + p] = psi[at:at + p]
    return out


def spectral_radius(phi, wp, w0, wm, bp, bl, br, c, delays, a):
    """The largest |Floquet multiplier| at depth ``a`` (LAPACK's real eigensolver, which
    the compiled code cannot call without going complex)."""
    mu = np.linalg.eigvals(monodromy(phi, wp, w0, wm, bp, bl, br, c, delays, a))
    return float(np.max(np.abs(mu)))


def multiplier_moduli(phi, wp, w0, wm, bp, bl, br, c, delays, a, k: int = 6):
    """The ``k`` largest |Floquet multipliers| at depth ``a``, largest first (sorted
    moduli are continuous in ``a``, so the border search can read how fast they rise)."""
    mu = np.abs(np.linalg.eigvals(monodromy(phi, wp, w0, wm, bp, bl, br, c, delays, a)))
    return -np.sort(-mu)[:k]
