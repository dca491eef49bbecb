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
basis (:func:`mechacell.machining.stability.step_weights`); ``q_{i+1}`` holds
``s_{i+1}``, so each step solves ``(I - a W+ B̃_{i+1} C) s_{i+1} = ...``.
Only the displacement history is kept, not the whole state, and only in the directions
the structure moves (``p`` = 2, or 1 for a structure flexible along one direction, such
as the 1-DOF benchmark): the discrete map has ``n + p (d_max + 1)`` states instead of
``n (d_max + 1)`` (a 20-state device with 40 steps: 102 instead of 820). The eigenvalues
are most of the cost and grow as the cube of that size.

The products of each step that do not depend on the depth (``W+ B̃ C`` ...) are formed
once per resolution (:func:`step_products`), so a depth costs one pass of small
updates (:func:`monodromy_of`): a border search evaluates 20-60 depths at each.
"""

from __future__ import annotations

import numpy as np

# the eigenvalues from LAPACK called in compiled code, without the GIL (so that speeds on
# threads do not wait on each other; mechacell.eigen)
from ..eigen import eigenvalues
from ..errors import ConvergenceError
from ..jit import njit

__all__ = ["step_products", "monodromy_of", "monodromy", "spectral_radius",
           "multiplier_moduli", "moduli_of", "multipliers_of"]

#: below this many states a step's products run as plain loops (BLAS's call overhead
#: on a 6×6 is more than its work); above it, as BLAS calls
SMALL = 16


@njit(cache=True, nogil=True)
def step_products(phi, wp, w0, wm, bp, bl, br, c):
    """The depth-independent products of each step, computed once per resolution.

    Returns ``(phi, lhs, top, before, rp, r0, rm, cutting)``: ``lhs = W+ ΣB̃(right) C`` and
    ``top = W0 ΣB̃(left) C`` (n, n), ``before = W- ΣB̃(before)`` (n, p), per term
    ``W+ B̃_j(right)``, ``W0 B̃_j(left)``, ``W- B̃_j(before)`` (terms, S, n, p), and
    whether any tooth cuts in the step (a step where none does is ``Φ`` alone)."""
    p, n = c.shape
    terms, steps = bl.shape[0], bl.shape[1]
    lhs = np.zeros((steps, n, n))
    top = np.zeros((steps, n, n))
    before = np.zeros((steps, n, p))
    rp = np.zeros((terms, steps, n, p))
    r0 = np.zeros((terms, steps, n, p))
    rm = np.zeros((terms, steps, n, p))
    cutting = np.zeros(steps, dtype=np.bool_)
    for i in range(steps):
        for j in range(terms):
            rp[j, i] = wp[i] @ br[j, i]
            r0[j, i] = w0[i] @ bl[j, i]
            rm[j, i] = wm[i] @ bp[j, i]
            before[i] += rm[j, i]
            lhs[i] += rp[j, i] @ c
            top[i] += r0[j, i] @ c
        cutting[i] = (np.any(rp[:, i] != 0.0) or np.any(r0[:, i] != 0.0)
                      or np.any(rm[:, i] != 0.0))
    return phi, lhs, top, before, rp, r0, rm, cutting


@njit(cache=True, nogil=True)
def _update(top, scale, g, psi, rows, n):
    """``top += scale g @ psi[rows:rows + k]`` (g: (n, k); the scale applied in the loop,
    so a depth's pass allocates nothing per term)."""
    k = g.shape[1]
    size = psi.shape[1]
    if n > SMALL:
        top += scale * (g @ psi[rows:rows + k])
        return
    for r in range(n):
        for q in range(k):
            w = scale * g[r, q]
            if w != 0.0:
                for col in range(size):
                    top[r, col] += w * psi[rows + q, col]


@njit(cache=True, nogil=True)
def _solve_into(lhs, rhs, out):
    """``out = lhs⁻¹ rhs`` by Gaussian elimination with partial pivoting (lhs, rhs
    overwritten; lhs is I minus a small depth term, so it is well conditioned)."""
    n, size = rhs.shape
    for k in range(n):
        piv = k
        for r in range(k + 1, n):
            if abs(lhs[r, k]) > abs(lhs[piv, k]):
                piv = r
        if piv != k:
            for col in range(n):
                lhs[k, col], lhs[piv, col] = lhs[piv, col], lhs[k, col]
            for col in range(size):
                rhs[k, col], rhs[piv, col] = rhs[piv, col], rhs[k, col]
        inv = 1.0 / lhs[k, k]
        for r in range(k + 1, n):
            f = lhs[r, k] * inv
            if f != 0.0:
                for col in range(k + 1, n):
                    lhs[r, col] -= f * lhs[k, col]
                for col in range(size):
                    rhs[r, col] -= f * rhs[k, col]
    for k in range(n - 1, -1, -1):
        inv = 1.0 / lhs[k, k]
        for col in range(size):
            acc = rhs[k, col]
            for q in range(k + 1, n):
                acc -= lhs[k, q] * out[q, col]
            out[k, col] = acc * inv


@njit(cache=True, nogil=True)
def monodromy_of(phi, lhs_c, top_c, before, rp, r0, rm, cutting, c, delays, a):
    """The discrete map over one period at depth ``a`` from :func:`step_products`.

    Returns the ``(n + p (d_max + 1),)`` square monodromy matrix on
    ``[s, r_{-1}, .., r_{-d_max-1}]``.
    """
    p, n = c.shape
    terms, steps = rp.shape[0], rp.shape[1]
    dmax = 0
    for j in range(terms):
        dmax = max(dmax, delays[j])
    hist = dmax + 1
    size = n + p * hist
    psi = np.eye(size)
    g = np.empty((n, n))
    lhs = np.empty((n, n))
    top = np.empty((n, size))
    # the history is a ring: slot k (r_{i-1-k}) lies at rows n + p ((head + k) % hist),
    # so a step writes one slot instead of moving all of them (a revolution's history
    # of hundreds of steps would otherwise cost more to move than to advance)
    head = 0
    for i in range(steps):
        cut = cutting[i]
        for r in range(n):
            for q in range(n):
                g[r, q] = phi[i, r, q] + a * top_c[i, r, q] if cut else phi[i, r, q]
        top[:] = 0.0
        _update(top, 1.0, g, psi, 0, n)
        if cut:
            _update(top, a, before[i], psi, n + p * head, n)     # C s_{i-1} = r_{i-1}
            for j in range(terms):
                d = delays[j]
                _update(top, -a, rp[j, i], psi, n + p * ((head + d - 2) % hist), n)
                _update(top, -a, r0[j, i], psi, n + p * ((head + d - 1) % hist), n)
                _update(top, -a, rm[j, i], psi, n + p * ((head + d) % hist), n)
        head = (head - 1) % hist           # r_{i-k} becomes slot k of step i + 1 ...
        now = n + p * head                 # ... and r_i, in the oldest's place, slot 0
        for r in range(p):
            for col in range(size):
                acc = 0.0
                for q in range(n):
                    acc += c[r, q] * psi[q, col]
                psi[now + r, col] = acc
        if cut:
            for r in range(n):
                for q in range(n):
                    lhs[r, q] = (1.0 if r == q else 0.0) - a * lhs_c[i, r, q]
            if n > SMALL:
                # LAPACK's blocked LU: on a device loop's 150 states the loops below
                # cost most of a depth's evaluation
                psi[:n] = np.linalg.solve(lhs, top)
            else:
                _solve_into(lhs, top, psi[:n])
        else:
            psi[:n] = top
    out = np.empty_like(psi)
    out[:n] = psi[:n]
    for k in range(hist):
        at = n + p * ((head + k) % hist)
        out[n + p * k:n + p * k + p] = psi[at:at + p]
    return out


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
    """
    return monodromy_of(*step_products(phi, wp, w0, wm, bp, bl, br, c), c, delays, a)


@njit(cache=True, nogil=True)
def _multipliers(phi, lhs_c, top_c, before, rp, r0, rm, cutting, c, delays, a, k):
    psi = monodromy_of(phi, lhs_c, top_c, before, rp, r0, rm, cutting, c, delays, a)
    wr, wi, info = eigenvalues(psi)
    mu = wr + 1j * wi
    if info != 0 or not np.all(np.isfinite(mu)):
        mu[:] = np.nan
        return mu[:k]
    return mu[np.argsort(-np.abs(mu))[:k]]


def multipliers_of(products, c, delays, a, k: int = 6) -> np.ndarray:
    """The ``k`` largest Floquet multipliers (complex) at depth ``a`` from
    :func:`step_products`, largest modulus first."""
    mu = _multipliers(*products, c, delays, float(a), int(k))
    if not np.all(np.isfinite(mu)):
        raise ConvergenceError(f"the period map's eigenvalues did not converge at depth "
                               f"{a:.4g} m")
    return mu


def moduli_of(products, c, delays, a, k: int = 6) -> np.ndarray:
    """The ``k`` largest |Floquet multipliers| at depth ``a``, largest first (sorted
    moduli are continuous in ``a``, so the border search can read how fast they rise)."""
    return np.abs(multipliers_of(products, c, delays, a, k))


def spectral_radius(phi, wp, w0, wm, bp, bl, br, c, delays, a):
    """The largest |Floquet multiplier| at depth ``a``."""
    return float(multiplier_moduli(phi, wp, w0, wm, bp, bl, br, c, delays, a, 1)[0])


def multiplier_moduli(phi, wp, w0, wm, bp, bl, br, c, delays, a, k: int = 6):
    """The ``k`` largest |Floquet multipliers| at depth ``a``, largest first."""
    return moduli_of(step_products(phi, wp, w0, wm, bp, bl, br, c), c, delays, a, k)
