"""Every structure implementation through one conformance suite (tests/structure_checks.py),
each against an oracle built independently of it: python-control's frequency response
and poles of the same physical system assembled here from its parameters, the inverse
dynamic stiffness of a mass-spring-damper, or the measured data itself. A deliberately
broken implementation must fail the suite."""

from __future__ import annotations

import inspect
from dataclasses import dataclass

import control
import numpy as np
import pytest
import scipy.linalg
from structure_checks import CHECKS, Oracle, check_structure

import mechacell.structures as structures
from mechacell.structures import (
    MeasuredFRF,
    ModalStructure,
    Mode,
    SampledStructure,
    StateSpaceStructure,
    Structure,
)

#: (unit direction, Hz, damping ratio, stiffness N/m): the outside check's asymmetric
#: structure and one oblique mode
MODES = (((1.0, 0.0), 700.0, 0.03, 8e6), ((1.0, 0.0), 1300.0, 0.02, 1.2e7),
         ((0.0, 1.0), 900.0, 0.02, 1e7), ((0.8, 0.6), 1500.0, 0.015, 2e7))


def _modal():
    modes = tuple(Mode(d, f, z, k / (2 * np.pi * f) ** 2) for d, f, z, k in MODES)
    # the oracle: each mode as its own second-order system in python-control, summed
    sys = None
    for d, f, z, k in MODES:
        w, u = 2 * np.pi * f, np.asarray(d) / np.linalg.norm(d)
        m = k / w**2
        one = control.ss([[0, 1], [-w * w, -2 * z * w]], np.outer([0, 1 / m], u),
                         np.outer(u, [1, 0]), np.zeros((2, 2)))
        sys = one if sys is None else control.parallel(sys, one)
    # sorted: python-control sorts the frequencies it is given
    f = np.sort(np.r_[np.linspace(100.0, 3000.0, 300), [f for _, f, _, _ in MODES]])
    return (ModalStructure(modes, "four modes"),
            Oracle(lambda hz: _response(sys, hz), sys.poles(), f,
                   np.array([f for _, f, _, _ in MODES])))


def _response(sys, hz):
    r = sys.frequency_response(2 * np.pi * np.asarray(hz))
    return np.moveaxis(np.asarray(r.complex).reshape(2, 2, -1), -1, 0)


#: a coupled 2-DOF mass-spring-damper, non-proportional damping
M = np.diag([2.0, 3.0])
K = np.array([[6e7, -1.5e7], [-1.5e7, 9e7]])
C = np.array([[900.0, -100.0], [-100.0, 400.0]])


def _coupled():
    minv = np.linalg.inv(M)
    a = np.block([[np.zeros((2, 2)), np.eye(2)], [-minv @ K, -minv @ C]])
    b = np.vstack([np.zeros((2, 2)), minv])
    c = np.hstack([np.eye(2), np.zeros((2, 2))])
    # the oracle: the inverse dynamic stiffness, and the pencil's eigenvalues
    lam = scipy.linalg.eigvals(np.block([[np.zeros((2, 2)), np.eye(2)], [-K, -C]]),
                               np.block([[np.eye(2), np.zeros((2, 2))],
                                         [np.zeros((2, 2)), M]]))

    def frf(hz):
        w = 2 * np.pi * np.asarray(hz, dtype=float)
        return np.stack([np.linalg.inv(K - wi * wi * M + 1j * wi * C) for wi in w])

    fn = np.sort(np.abs(lam[lam.imag > 0])) / (2 * np.pi)
    return (StateSpaceStructure(a, b, c, "coupled 2-DOF"),
            Oracle(frf, lam, np.r_[np.linspace(50.0, 2000.0, 200), fn], fn))


def _measured():
    s, o = _modal()
    grid = np.linspace(200.0, 2500.0, 4001)
    g = o.frf(grid)
    diag = (g[:, 0, 0], g[:, 1, 1])

    def frf(hz):       # at the measured lines: the data themselves
        out = np.zeros((np.size(hz), 2, 2), dtype=complex)
        idx = np.searchsorted(grid, hz)
        out[:, 0, 0], out[:, 1, 1] = diag[0][idx], diag[1][idx]
        return out

    peaks = np.array([grid[int(np.argmax(np.abs(d)))] for d in diag])
    return (MeasuredFRF(grid, *diag, name="measured"),
            Oracle(frf, None, grid[::37], np.sort(peaks)))


def _sampled(dt=1e-4, gain=40.0, pole=0.6):
    """A small active device: a mass-spring-damper per axis, an actuator pushing along x,
    its velocity measured and low-pass filtered by the controller, which pushes back."""
    w = 2 * np.pi * np.array([800.0, 1100.0])
    z, m = np.array([0.02, 0.03]), np.array([1.5, 2.0])
    a = np.zeros((4, 4))
    for i in range(2):
        a[2 * i, 2 * i + 1] = 1.0
        a[2 * i + 1, 2 * i], a[2 * i + 1, 2 * i + 1] = -w[i] ** 2, -2 * z[i] * w[i]
    b_f = np.zeros((4, 2))
    b_f[1, 0], b_f[3, 1] = 1 / m[0], 1 / m[1]
    b_u = b_f[:, :1].copy()
    c_r = np.zeros((2, 4))
    c_r[0, 0], c_r[1, 2] = 1.0, 1.0
    c_y = np.array([[0.0, 1.0, 0.0, 0.0]])
    ctrl = (np.array([[pole]]), np.array([[1.0 - pole]]), np.array([[-gain]]),
            np.zeros((1, 1)))
    s = SampledStructure(a, b_f, b_u, c_r, c_y, ctrl, dt, "sampled velocity feedback")

    # the oracle: the plant held over each sample (python-control's zero-order hold),
    # the controller as a discrete system, the loop closed frequency by frequency
    plant = control.c2d(control.ss(a, np.hstack([b_f, b_u]), np.vstack([c_r, c_y]),
                                   np.zeros((3, 3))), dt, "zoh")
    k = control.ss(*ctrl, dt)

    def frf(hz):
        om = 2 * np.pi * np.asarray(hz, dtype=float)
        p = np.moveaxis(np.asarray(plant.frequency_response(om).complex).reshape(
            3, 3, -1), -1, 0)
        kk = np.asarray(k.frequency_response(om).complex).reshape(-1)
        out = np.empty((om.size, 2, 2), dtype=complex)
        for i in range(om.size):
            g_rf, g_ru, g_yf, g_yu = p[i, :2, :2], p[i, :2, 2:], p[i, 2:, :2], p[i, 2:, 2:]
            y = np.linalg.solve(np.eye(1) - g_yu * kk[i], g_yf)
            out[i] = g_rf + g_ru * kk[i] @ y
        return out

    loop = control.feedback(plant[2, 2], k, sign=1)
    zp = loop.poles()
    return s, Oracle(frf, np.log(zp.astype(complex)) / dt,
                     np.linspace(50.0, 4900.0, 300), np.array([800.0, 1100.0]))


SAMPLES = {"modal": _modal, "state-space": _coupled, "measured": _measured,
           "sampled": _sampled}


def test_every_implementation_has_a_sample():
    """An implementation added without a sample here would escape the suite."""
    def concrete(cls):
        for sub in cls.__subclasses__():
            if not inspect.isabstract(sub) and sub.__module__.startswith("mechacell."):
                yield sub
            yield from concrete(sub)

    sampled = {type(make()[0]) for make in SAMPLES.values()}
    missing = set(concrete(Structure)) - sampled
    assert not missing, f"no conformance sample for {sorted(c.__name__ for c in missing)}"
    assert {n for n in structures.__all__ if n.endswith(("Structure", "FRF"))} == {
        c.__name__ for c in sampled} | {"Structure"}


@pytest.mark.parametrize("check", CHECKS, ids=lambda c: c.__name__)
@pytest.mark.parametrize("name", SAMPLES)
def test_conformance(name, check):
    s, oracle = SAMPLES[name]()
    check(s, oracle)


# --- the suite must catch a broken implementation ----------------------------------------
@dataclass(frozen=True)
class _ConjugateFRF(ModalStructure):
    def frf(self, freq_hz):
        return np.conj(super().frf(freq_hz))       # the phase's sign flipped


@dataclass(frozen=True)
class _UnstablePoles(ModalStructure):
    def poles(self):
        return -super().poles()


@dataclass(frozen=True)
class _CoarseGrid(ModalStructure):
    def response_grid(self, n=4000):
        return np.linspace(100.0, 3000.0, 40)     # between the lines, the peaks are lost


@dataclass(frozen=True)
class _MovesSpeed(ModalStructure):
    def snap_rpm(self, rpm, teeth):
        return rpm * 1.01


@pytest.mark.parametrize("broken", [_ConjugateFRF, _UnstablePoles, _CoarseGrid, _MovesSpeed],
                         ids=lambda c: c.__name__)
def test_suite_fails_a_broken_implementation(broken):
    s, oracle = _modal()
    check_structure(s, oracle)             # the sound one passes
    with pytest.raises(AssertionError):
        check_structure(broken(s.modes, s.name), oracle)
