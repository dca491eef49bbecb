"""The conformance checks every :class:`~mechacell.structures.Structure` must pass, as
scikit-learn's ``estimator_checks`` for its estimators: each check takes the structure and
an :class:`Oracle` built independently of the code under test (python-control's frequency
response and poles of the same physical system assembled from its parameters, or the
measured data itself), and raises ``AssertionError`` naming what broke."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mechacell.errors import InputError
from mechacell.structures import Structure


@dataclass(frozen=True)
class Oracle:
    """What the structure is, known another way: its receptance ``frf(f_hz)`` (n, 2, 2),
    its poles [rad/s] (None where it has none, a measurement), the frequencies [Hz] at
    which to compare, and its modes' frequencies [Hz]."""

    frf: Callable[[np.ndarray], np.ndarray]
    poles: np.ndarray | None
    freq_hz: np.ndarray
    modes_hz: np.ndarray


def _fail(check: str, why: str):
    raise AssertionError(f"{check}: {why}")


def check_declares_interface(s, oracle: Oracle):
    if not isinstance(s, Structure):
        _fail("interface", f"{type(s).__name__} is not a Structure")
    if not isinstance(s.name, str):
        _fail("interface", f"name is {type(s.name).__name__}, not str")
    if not isinstance(s.sampled, bool):
        _fail("interface", "sampled is not a bool")


def check_frf_shape(s, oracle: Oracle):
    for f in (oracle.freq_hz, oracle.freq_hz[:1]):
        g = s.frf(f)
        if g.shape != (f.size, 2, 2):
            _fail("frf", f"shape {g.shape} for {f.size} frequencies, not ({f.size}, 2, 2)")
        if not np.iscomplexobj(g) or not np.all(np.isfinite(g)):
            _fail("frf", "not finite complex values")


def check_frf_matches_oracle(s, oracle: Oracle):
    g, ref = s.frf(oracle.freq_hz), oracle.frf(oracle.freq_hz)
    scale = np.max(np.abs(ref))
    err = np.max(np.abs(g - ref)) / scale
    if not err < 1e-8:
        _fail("frf", f"differs from the oracle by {err:.3g} of its peak")


def check_poles(s, oracle: Oracle):
    if oracle.poles is None:
        try:
            s.poles()
        except InputError:
            return
        _fail("poles", "a structure without poles returned some")
    lam = np.asarray(s.poles(), dtype=complex)
    ref = np.asarray(oracle.poles, dtype=complex)
    if lam.size != ref.size:
        _fail("poles", f"{lam.size} poles, the oracle has {ref.size}")
    if np.any(lam.real >= 0):
        _fail("poles", "a pole at or right of the imaginary axis")
    # each pole matched to its nearest reference (sets, in no fixed order)
    gap = np.max(np.min(np.abs(lam[:, None] - ref[None, :]), axis=1) / np.abs(ref).max())
    if not gap < 1e-7:
        _fail("poles", f"a pole {gap:.3g} of the largest away from the oracle's")


def check_natural_freqs(s, oracle: Oracle):
    fn = np.asarray(s.natural_freqs_hz, dtype=float)
    if fn.ndim != 1 or fn.size == 0 or not np.all(np.isfinite(fn)) or np.any(fn <= 0):
        _fail("natural_freqs_hz", f"not positive finite frequencies: {fn}")
    if np.any(np.diff(fn) < 0):
        _fail("natural_freqs_hz", "not ascending")
    for f0 in oracle.modes_hz:
        if np.min(np.abs(fn - f0)) > 0.02 * f0:
            _fail("natural_freqs_hz", f"no frequency near the mode at {f0:g} Hz")


def check_response_grid(s, oracle: Oracle):
    f = s.response_grid()
    if f.ndim != 1 or f.size < 3 or np.any(np.diff(f) <= 0) or f[0] <= 0:
        _fail("response_grid", "not a strictly increasing positive grid")
    if np.any(f >= s.band_limit_hz):
        _fail("response_grid", f"reaches {f.max():g} Hz, above the band limit")
    for f0 in oracle.modes_hz:     # each resonance inside the grid, not between coarse lines
        if not f[0] < f0 < f[-1]:
            _fail("response_grid", f"does not cover the mode at {f0:g} Hz")
    g = np.linalg.norm(s.frf(f), ord=2, axis=(1, 2))
    dense = np.linalg.norm(s.frf(np.linspace(f[0], f[-1], 20001)), ord=2, axis=(1, 2))
    if g.max() < 0.98 * dense.max():
        _fail("response_grid", f"misses the peak: {g.max():.4g} against {dense.max():.4g}")


def check_snap_rpm(s, oracle: Oracle):
    for rpm, teeth in ((5000.0, 2), (12345.0, 4)):
        r = s.snap_rpm(rpm, teeth)
        if not (np.isfinite(r) and r > 0 and abs(r - rpm) <= 0.5 * rpm):
            _fail("snap_rpm", f"{rpm} rpm snapped to {r}")
        if s.sampled:
            samples = 60.0 / (teeth * r) / s.dt
            if abs(samples - round(samples)) > 1e-6:
                _fail("snap_rpm", f"a tooth period of {samples} samples, not a whole number")
        elif r != rpm:
            _fail("snap_rpm", "a continuous structure moved the speed")


def check_statespace(s, oracle: Oracle):
    try:
        a, b, c = s.statespace()
    except InputError:
        if not s.sampled and oracle.poles is not None:
            _fail("statespace", "a continuous model with poles refused its state space")
        return
    n = a.shape[0]
    if s.sampled or a.shape != (n, n) or b.shape != (n, 2) or c.shape != (2, n):
        _fail("statespace", f"shapes {a.shape}, {b.shape}, {c.shape}")


def check_immutable(s, oracle: Oracle):
    field = dataclasses.fields(s)[0].name
    try:
        setattr(s, field, getattr(s, field))
    except dataclasses.FrozenInstanceError:
        return
    _fail("immutable", f"{field} could be reassigned")


def check_damping_guard(s, oracle: Oracle):
    s.require_damped()          # every sample is damped: the guard must let it through


CHECKS = (check_declares_interface, check_frf_shape, check_frf_matches_oracle,
          check_poles, check_natural_freqs, check_response_grid, check_snap_rpm,
          check_statespace, check_immutable, check_damping_guard)


def check_structure(s, oracle: Oracle):
    """Every check, in order."""
    for check in CHECKS:
        check(s, oracle)
