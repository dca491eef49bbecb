"""Continuous filters as python-control systems, for :class:`~mechacell.control.LTIBlock`."""

from __future__ import annotations

import math

import control
from scipy import signal

from ..errors import InputError, require_positive

__all__ = ["bandpass", "lowpass", "highpass", "filtered_double_integrator"]


def bandpass(f_low: float, f_high: float, order: int = 2):
    """Butterworth band-pass between ``f_low`` and ``f_high`` [Hz] (order per edge)."""
    lo = require_positive("f_low", f_low)
    hi = require_positive("f_high", f_high)
    if lo >= hi:
        raise InputError(f"band-pass needs f_low < f_high, got {lo} and {hi}")
    num, den = signal.butter(order, [2 * math.pi * lo, 2 * math.pi * hi], btype="bandpass",
                             analog=True)
    return control.tf(num, den)


def lowpass(cutoff: float, order: int = 1):
    """Butterworth low-pass of ``order`` at ``cutoff`` [Hz]."""
    wc = 2 * math.pi * require_positive("cutoff", cutoff)
    num, den = signal.butter(order, wc, btype="low", analog=True)
    return control.tf(num, den)


def highpass(cutoff: float, order: int = 1):
    """Butterworth high-pass of ``order`` at ``cutoff`` [Hz]."""
    wc = 2 * math.pi * require_positive("cutoff", cutoff)
    num, den = signal.butter(order, wc, btype="high", analog=True)
    return control.tf(num, den)


def filtered_double_integrator(corner: float, zeta: float = 1.0):
    """Acceleration to displacement above ``corner`` [Hz]: ``1 / (s^2 + 2 zeta w s + w^2)``.

    Well above the corner it is ``1/s^2`` (phase -180 deg, gain 1/w^2); below, it stops
    integrating, so sensor offset and drift do not accumulate. The thesis derives the
    primary displacement this way from the accelerometer (§4.2.3–4.2.4).
    """
    w = 2 * math.pi * require_positive("corner", corner)
    require_positive("zeta", zeta)
    return control.tf([1.0], [1.0, 2 * zeta * w, w * w])
