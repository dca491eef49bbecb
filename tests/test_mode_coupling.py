"""Mode-coupling chatter: the lobes with no regeneration (overlap 0) against oracles
written here from the physics, not from mechacell's code.

A tool point of mass ``m`` in both directions on springs of principal stiffnesses
``k1 != k2`` (at an angle to the feed), cut with no regeneration, obeys
``m r'' + C r' + K r = -a H0 r`` (``H0`` the cutting force's mean directional matrix, here
integrated numerically from the force model of Altintas's textbook, not from mechacell's
closed form). Undamped, it is stable while the eigenvalues of ``(K + a H0) / m`` are real
and positive, so the limit is the least positive root of ``tr² - 4 det`` and of ``det``
of ``K + a H0``, each a quadratic in ``a``: the mode-coupling criterion of Tlusty &
Polacek and of the robotic-machining literature (Pan, Zhang, Zhang & Tang 2006, with the
force's direction against the principal stiffnesses). With damping, the state-space
matrix of the same system, bisected on ``a``, is a second oracle for any damping."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mechacell.machining import lobes
from mechacell.machining.files import default_process
from mechacell.machining.process import Process
from mechacell.structures import ModalStructure, Mode

M = 10.0
K1, K2 = 1.0e6, 1.6e6          # N/m: 50 and 64 Hz, a robot's low modes


def _process(overlap: float) -> Process:
    p = default_process("spindle-demo")
    return Process(p.tool, p.cutting, p.immersion, p.milling, p.feed_per_tooth_m, overlap,
                   name="uncoupled" if overlap else "no regeneration")


def _h0(process: Process) -> np.ndarray:
    """The mean directional matrix by quadrature of one tooth's force gradient: chip
    ``h = n·Δr`` with ``n = (sin φ, cos φ)``, force ``Kt h`` tangential and ``Kr h``
    radial, ``Fx = -Ft cos φ - Fr sin φ``, ``Fy = Ft sin φ - Fr cos φ`` (the force on the
    tool; ``F = -a H0 r``)."""
    kt, kr = process.cutting.kt, process.cutting.kr
    st, ex = process.angles
    phi = np.linspace(st, ex, 200001)
    s, c = np.sin(phi), np.cos(phi)
    # -F per unit of r: the rows are (Fx, Fy) of a chip n·r, negated
    gx = np.array([kt * c + kr * s]) * np.array([s, c])
    gy = np.array([-kt * s + kr * c]) * np.array([s, c])
    g = np.stack([gx, gy])                       # (2, 2, phi)
    return process.tool.teeth / (2 * np.pi) * np.trapezoid(g, phi, axis=-1)


def _stiffness(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    r = np.array([[c, -s], [s, c]])
    return r @ np.diag([K1, K2]) @ r.T


def _criterion(k: np.ndarray, h: np.ndarray) -> float:
    """The least positive depth where ``K + a H`` loses real positive eigenvalues."""
    det_h, tr_h, tr_k = np.linalg.det(h), np.trace(h), np.trace(k)
    mixed = k[0, 0] * h[1, 1] + k[1, 1] * h[0, 0] - k[0, 1] * h[1, 0] - k[1, 0] * h[0, 1]
    flutter = [tr_h**2 - 4 * det_h, 2 * tr_k * tr_h - 4 * mixed, tr_k**2 - 4 * np.linalg.det(k)]
    divergence = [det_h, mixed, np.linalg.det(k)]
    roots = np.concatenate([np.roots(flutter), np.roots(divergence)])
    real = [r.real for r in roots if abs(r.imag) <= 1e-9 * abs(r) and r.real > 0]
    return min(real)


def _state_space_limit(k: np.ndarray, c: np.ndarray, h: np.ndarray) -> float:
    """The least depth with an eigenvalue of the damped closed loop in the right half."""
    def unstable(a):
        top = np.hstack([np.zeros((2, 2)), np.eye(2)])
        bottom = np.hstack([-(k + a * h) / M, -c / M])
        return np.max(np.linalg.eigvals(np.vstack([top, bottom])).real) > 0
    lo, hi = 0.0, 1.0
    assert unstable(hi)
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
    return hi


def _structure(theta: float, zeta: tuple[float, float]) -> ModalStructure:
    c, s = math.cos(theta), math.sin(theta)
    f = [math.sqrt(k / M) / (2 * math.pi) for k in (K1, K2)]
    return ModalStructure((Mode((c, s), f[0], zeta[0], M), Mode((-s, c), f[1], zeta[1], M)),
                          f"k1 {K1:g}, k2 {K2:g} N/m at {math.degrees(theta):g} deg")


def test_our_force_model_is_the_textbooks():
    """The quadrature oracle agrees with the closed-form H0 the lobes use (else the
    comparisons below would test two cuts)."""
    from mechacell.machining.process import mean_directional_matrix

    p = _process(0.0)
    np.testing.assert_allclose(mean_directional_matrix(p), _h0(p), rtol=1e-8)


@pytest.mark.parametrize("theta_deg", [0, 30, 60, 90, 135])
def test_no_regeneration_chatters_at_the_mode_coupling_criterion(theta_deg):
    """Damping the same in every direction (one dashpot: ζ ω equal in both modes, 1e-4 at
    the first): the zeroth-order lobes at overlap 0 are the undamped criterion within
    1 % at every speed, and the damped state space's limit within 0.1 %."""
    theta = math.radians(theta_deg)
    w1, w2 = math.sqrt(K1 / M), math.sqrt(K2 / M)
    zeta = (1e-4, 1e-4 * w1 / w2)
    process = _process(0.0)
    h = _h0(process)
    k = _stiffness(theta)
    expect = _criterion(k, h)
    lob = lobes(_structure(theta, zeta), process, [600.0, 3000.0, 12000.0], "zoa")
    np.testing.assert_allclose(lob.critical_depth_m, expect, rtol=0.01)
    damped = _state_space_limit(k, 2 * M * zeta[0] * w1 * np.eye(2), h)
    np.testing.assert_allclose(lob.critical_depth_m, damped, rtol=1e-3)
    # chatter between the two modes, where they couple
    assert np.all((lob.chatter_hz > 49.0) & (lob.chatter_hz < 64.0)), lob.chatter_hz


def test_equal_damping_ratios_lower_the_coupling_limit_below_the_undamped_one():
    """The destabilising effect of damping on a circulatory system (Ziegler's paradox):
    with the same damping ratio in both modes the limit does not tend to the undamped
    criterion; the state-space oracle and the lobes agree on how far below it lies."""
    theta = 0.0
    w1, w2 = math.sqrt(K1 / M), math.sqrt(K2 / M)
    process = _process(0.0)
    h, k = _h0(process), _stiffness(theta)
    lob = lobes(_structure(theta, (0.01, 0.01)), process, [3000.0], "zoa")
    phi = np.eye(2)
    c = phi @ np.diag([2 * M * 0.01 * w1, 2 * M * 0.01 * w2]) @ phi.T
    damped = _state_space_limit(k, c, h)
    np.testing.assert_allclose(lob.critical_depth_m, damped, rtol=1e-3)
    assert lob.critical_depth_m[0] < 0.99 * _criterion(k, h)


def test_the_discretized_cut_without_regeneration_agrees():
    """The full discretization at overlap 0, at a speed whose teeth pass 12 times faster
    than the modes (their mean force is the one the criterion takes): within 2 % of the
    criterion. The discretization sees the time-varying force; the criterion its mean."""
    theta = math.radians(30)
    w1, w2 = math.sqrt(K1 / M), math.sqrt(K2 / M)
    s = _structure(theta, (1e-3, 1e-3 * w1 / w2))
    process = _process(0.0)
    lob = lobes(s, process, [24000.0], "sdm")
    expect = _criterion(_stiffness(theta), _h0(process))
    np.testing.assert_allclose(lob.critical_depth_m, expect, rtol=0.02)


def test_regeneration_is_the_overlap_of_one():
    """Overlap 1 is the cut the lobes always took; between 0 and 1 the border at every
    speed lies between the two (a smaller delayed chip regenerates less)."""
    theta = math.radians(30)
    s = _structure(theta, (0.02, 0.02))
    rpm = np.linspace(2000.0, 6000.0, 41)
    full = lobes(s, default_process("spindle-demo"), rpm, "zoa")
    one = lobes(s, _process(1.0), rpm, "zoa")
    np.testing.assert_array_equal(one.critical_depth_m, full.critical_depth_m)
    half = lobes(s, _process(0.5), rpm, "zoa")
    none = lobes(s, _process(0.0), rpm, "zoa")
    assert np.all(half.critical_depth_m >= one.critical_depth_m * (1 - 1e-9))
    assert np.all(half.critical_depth_m <= none.critical_depth_m * (1 + 1e-9))
    assert half.floor_m <= half.critical_depth_m.min() * (1 + 1e-6)


def test_an_overlap_out_of_range_or_in_the_time_domain_is_refused():
    from mechacell.errors import InputError
    from mechacell.machining.timedomain import simulate_milling

    for bad in (-0.1, 1.5, math.nan):
        with pytest.raises(InputError, match="overlap must be in"):
            _process(bad)
    with pytest.raises(InputError, match="overlap 0.5 is for the lobes"):
        simulate_milling(_structure(0.0, (0.02, 0.02)), _process(0.5), 3000.0, 1e-4)


def _floquet_radius(k, c, process, rpm, depth):
    """The largest |Floquet multiplier| of ``m r'' + C r' + K r = -a H(t) r`` over a tooth
    period by direct integration (scipy's DOP853) from the four unit states, ``H(t)`` each
    tooth's force gradient summed where it cuts."""
    from scipy.integrate import solve_ivp

    kt, kr = process.cutting.kt, process.cutting.kr
    st, ex = process.angles
    teeth = process.tool.teeth
    omega = 2 * math.pi * rpm / 60.0
    period = 60.0 / (teeth * rpm)

    def h_at(t):
        out = np.zeros((2, 2))
        for j in range(teeth):
            phi = (omega * t + 2 * math.pi * j / teeth) % (2 * math.pi)
            if st <= phi <= ex:
                s, co = math.sin(phi), math.cos(phi)
                out += np.outer([kt * co + kr * s, -kt * s + kr * co], [s, co])
        return out

    def rhs(t, y):
        return np.r_[y[2:], -(k @ y[:2] + c @ y[2:] + depth * h_at(t) @ y[:2]) / M]

    mono = np.column_stack([solve_ivp(rhs, (0.0, period), e, method="DOP853", rtol=1e-10,
                                      atol=1e-14, max_step=period / 400).y[:, -1]
                            for e in np.eye(4)])
    return float(np.max(np.abs(np.linalg.eigvals(mono))))


def test_slow_teeth_excite_a_parametric_resonance_the_mean_force_cannot_see():
    """At 3000 rpm the two teeth pass at 100 Hz, twice the 50 Hz mode: with no
    regeneration the time-varying force alone destabilises the cut at a few per cent of
    the criterion's depth. The discretization's border is checked by a direct Floquet
    integration of the same time-periodic system: stable 3 % below it, unstable 3 %
    above."""
    theta = math.radians(30)
    w1, w2 = math.sqrt(K1 / M), math.sqrt(K2 / M)
    zeta = (1e-3, 1e-3 * w1 / w2)
    process = _process(0.0)
    depth = lobes(_structure(theta, zeta), process, [3000.0], "sdm").critical_depth_m[0]
    assert depth < 0.1 * _criterion(_stiffness(theta), _h0(process))
    k, c = _stiffness(theta), 2 * M * zeta[0] * w1 * np.eye(2)
    assert _floquet_radius(k, c, process, 3000.0, 0.97 * depth) < 1.0
    assert _floquet_radius(k, c, process, 3000.0, 1.03 * depth) > 1.0
