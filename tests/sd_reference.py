"""An independent reference for the lobes: first-order semi-discretization, plain NumPy.

Written from the papers, not from ``mechacell.machining.stability``: Insperger & Stépán,
"Updated semi-discretization method for periodic delay-differential equations with
discrete delay", Int. J. Numer. Meth. Eng. 61 (2004) 117-141, applied to milling as in
Insperger, Stépán, Bayly & Mann, J. Sound Vib. 262 (2003). Over each of the m steps of
a tooth period the periodic coefficient is its mean over the step (kept in the
exponential, exact for that mean; the mean itself in closed form, so a tooth entering
or leaving inside a step costs no more than the method's first order) and only the
delayed displacement is interpolated, linearly between its two nearest samples; the full
discretization under test instead interpolates the whole forcing. The force model is
written out here from the same papers (``h_xx = Σ g sin φ (Kt cos φ + Kn sin φ)`` ...),
angles from y, clockwise.

The border at one speed: a dense geometric scan of the spectral radius along depth from
the small-gain bound (below it no depth can chatter), its first crossing bisected, at
m, 2m and 4m steps; the converged depth is the extrapolation of the three with the order
they show (Aitken), and its error estimate the last correction. Used by the tests as the
oracle (``tests/data/lobe_reference.json``, made by ``tests/data/make_lobe_reference.py``)
and by ``benchmarks/lobes.py`` as the plain-NumPy peer.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm


def modal_matrices(modes):
    """``modes``: [(ux, uy, f_hz, zeta, k_n_per_m)] -> (A, B, C) in modal coordinates."""
    n = len(modes)
    a, b, c = np.zeros((2 * n, 2 * n)), np.zeros((2 * n, 2)), np.zeros((2, 2 * n))
    for i, (ux, uy, f, z, k) in enumerate(modes):
        w = 2 * math.pi * f
        m = k / w**2
        u = np.array([ux, uy]) / math.hypot(ux, uy)
        a[2 * i, 2 * i + 1] = 1.0
        a[2 * i + 1, 2 * i] = -w * w
        a[2 * i + 1, 2 * i + 1] = -2 * z * w
        b[2 * i + 1] = u / m
        c[:, 2 * i] = u
    return a, b, c


def entry_exit(immersion, milling):
    if milling == "down":
        return math.acos(2 * immersion - 1), math.pi
    return 0.0, math.acos(1 - 2 * immersion)


def directional(phi, teeth, kt, kn, immersion, milling):
    """H(φ) of tooth 0 at φ, the teeth summed: F = -a H (r(t) - r(t - τ))."""
    st, ex = entry_exit(immersion, milling)
    h = np.zeros((2, 2))
    for j in range(teeth):
        p = (phi + 2 * math.pi * j / teeth) % (2 * math.pi)
        if st <= p <= ex:
            s, c = math.sin(p), math.cos(p)
            h += np.array([[s * (kt * c + kn * s), c * (kt * c + kn * s)],
                           [s * (-kt * s + kn * c), c * (-kt * s + kn * c)]])
    return h


def _tooth_integral(a, b, kt, kn):
    """∫_a^b of one tooth's H(φ) dφ in closed form (∫sc = s²/2, ∫s² = φ/2 - sin2φ/4,
    ∫c² = φ/2 + sin2φ/4)."""
    def prim(p):
        sc, ss, cc = math.sin(p) ** 2 / 2, p / 2 - math.sin(2 * p) / 4, p / 2 + math.sin(2 * p) / 4
        return np.array([[kt * sc + kn * ss, kt * cc + kn * sc],
                         [-kt * ss + kn * sc, -kt * sc + kn * cc]])
    return prim(b) - prim(a)


def step_means(rpm, teeth, kt, kn, immersion, milling, m):
    """Each step's mean H over its angle, exact: every tooth's share integrated over the
    part of the step inside its cut (so the entry and exit are exact within the step)."""
    st, ex = entry_exit(immersion, milling)
    pitch = 2 * math.pi / teeth
    out = []
    for i in range(m):
        lo, hi = i * pitch / m, (i + 1) * pitch / m
        h = np.zeros((2, 2))
        for j in range(teeth):
            off = 2 * math.pi * j / teeth
            for turn in (-2 * math.pi, 0.0, 2 * math.pi):   # the cut window, wrapped
                a = max(lo + off, st + turn)
                b = min(hi + off, ex + turn)
                if b > a:
                    h += _tooth_integral(a - turn, b - turn, kt, kn)
        out.append(h / (hi - lo))
    return out


def spectral_radius(mats, h_steps, tau, a):
    """ρ of the semi-discretized period map at depth a."""
    a_mat, b_mat, c_mat = mats
    n = a_mat.shape[0]
    m = len(h_steps)
    dt = tau / m
    size = n + 2 * m
    # the state y_i and x_{i-1} .. x_{i-m}, each as rows over the period's start state
    y = np.eye(size)[:n]
    hist = [np.eye(size)[n + 2 * k:n + 2 * k + 2] for k in range(m)]
    for i in range(m):
        fb = a * b_mat @ h_steps[i]                   # force per unit displacement
        ai = a_mat - fb @ c_mat
        big = np.zeros((3 * n, 3 * n))
        big[:n, :n] = ai * dt
        big[:n, n:2 * n] = np.eye(n) * dt
        big[n:2 * n, 2 * n:] = np.eye(n)
        e = expm(big)
        p, j_all, j1 = e[:n, :n], e[:n, n:2 * n], e[:n, 2 * n:]
        j0 = j_all - j1
        x_old = hist[m - 1]                            # x_{i-m}
        x_next = hist[m - 2] if m >= 2 else c_mat @ y  # x_{i-m+1}
        x_now = c_mat @ y
        y = p @ y + j0 @ fb @ x_old + j1 @ fb @ x_next
        hist = [x_now] + hist[:-1]
    psi = np.vstack([y] + hist)
    return float(np.max(np.abs(np.linalg.eigvals(psi))))


def small_gain_depth(mats, rpm, teeth, kt, kn, immersion, milling):
    """1 / (2 ‖G‖∞ max‖H‖): the loop gain below 1 at every depth under it."""
    a_mat, b_mat, c_mat = mats
    lam = np.linalg.eigvals(a_mat)
    fn = np.abs(lam) / (2 * math.pi)
    f = np.unique(np.concatenate([np.linspace(0, 3 * fn.max(), 20000),
                                  *[x * (1 + np.linspace(-0.2, 0.2, 4001)) for x in fn]]))
    g = max(np.linalg.norm(c_mat @ np.linalg.solve(2j * math.pi * fi * np.eye(len(a_mat))
                                                   - a_mat, b_mat), 2) for fi in f)
    h = max(np.linalg.norm(directional(p, teeth, kt, kn, immersion, milling), 2)
            for p in np.linspace(0, 2 * math.pi / teeth, 2001))
    return 1.0 / (2 * g * h)


def border(modes, rpm, teeth, kt, kn, immersion, milling, m=None, scan=1.004, cap=0.05):
    """(converged depth [m], error estimate [m], [depth at m, 2m, 4m]) or inf."""
    mats = modal_matrices(modes)
    tau = 60.0 / (teeth * rpm)
    if m is None:     # 10 steps a cycle of the highest mode, at least 40 a period
        m = max(40, math.ceil(10 * max(md[2] for md in modes) * tau))
    lo = small_gain_depth(mats, rpm, teeth, kt, kn, immersion, milling)
    found = []
    for steps in (m, 2 * m, 4 * m):
        hs = step_means(rpm, teeth, kt, kn, immersion, milling, steps)

        def rho(x, hs=hs):
            return spectral_radius(mats, hs, tau, x) - 1.0

        # a dense scan up to the first unstable depth: from the small-gain bound at the
        # base resolution, from 15 % below the coarser border at the finer ones
        a = lo if not found else max(lo, 0.85 * found[-1])
        if rho(a) >= 0:
            raise ValueError("unstable at the scan's start")
        while a < cap and rho(a * scan) < 0:
            a *= scan
        if a >= cap:
            return math.inf, 0.0, []
        lo_b, hi_b = a, a * scan
        while hi_b - lo_b > 1e-6 * hi_b:
            mid = 0.5 * (lo_b + hi_b)
            lo_b, hi_b = (mid, hi_b) if rho(mid) < 0 else (lo_b, mid)
        found.append(0.5 * (lo_b + hi_b))
    d1, d2 = found[1] - found[0], found[2] - found[1]
    if d1 != 0 and 0 < d2 / d1 < 1:
        r = d2 / d1
        corr = d2 * r / (1 - r)        # the geometric tail of the differences
    else:
        corr = d2
    return found[2] + corr, abs(corr), found
