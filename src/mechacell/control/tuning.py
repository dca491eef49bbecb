"""Margin-based tuning on python-control objects (what the thesis did by hand)."""

from __future__ import annotations

import control
import numpy as np
from scipy.optimize import brentq

from ..errors import DesignError

__all__ = ["gain_for_phase_margin", "gain_for_gain_margin", "pi_cancelling_pole"]


def _phase_deg(sys, w):
    return np.degrees(np.unwrap(np.angle(np.squeeze(control.frequency_response(
        sys, w).complex))))


def gain_for_phase_margin(loop, phase_margin_deg: float, w_range=(1e-1, 1e6)) -> float:
    """Gain ``k`` that gives ``k * loop`` the phase margin ``phase_margin_deg``.

    The crossover is placed where the loop's phase is ``-180 + PM`` (the lowest such
    frequency). Raises :class:`~mechacell.errors.DesignError` if the phase never gets there.
    """
    w = np.geomspace(*w_range, 4000)
    target = -180.0 + phase_margin_deg
    ph = _phase_deg(loop, w)
    idx = np.flatnonzero((ph[:-1] - target) * (ph[1:] - target) <= 0)
    if idx.size == 0:
        raise DesignError(f"the loop's phase never reaches {target:.1f} deg in "
                         f"{w_range[0]:g}..{w_range[1]:g} rad/s")
    i = idx[0]
    wc = brentq(lambda x: _phase_deg(loop, np.array([w[i], x]))[-1] - target, w[i], w[i + 1])
    mag = np.abs(np.squeeze(control.frequency_response(loop, [wc]).complex))
    return float(1.0 / mag)


def gain_for_gain_margin(loop, gain_margin_db: float) -> float:
    """Gain ``k`` that leaves ``k * loop`` with gain margin ``gain_margin_db``."""
    gm, _, _, _, _, _ = control.stability_margins(loop)
    if not np.isfinite(gm):
        raise DesignError("the loop has no phase crossover: any gain keeps a gain margin")
    return float(gm / 10 ** (gain_margin_db / 20))


def pi_cancelling_pole(plant, kp_for_margin: str = "phase", margin: float = 60.0):
    """PI whose zero cancels the plant's slowest real pole, gain set by a margin.

    Returns ``(kp, ti)``; the thesis tuned the spindle's inner PI this way on eq. 51.
    """
    poles = control.poles(plant)
    real = [p for p in poles if abs(p.imag) < 1e-9 * max(1.0, abs(p)) and p.real < 0]
    if not real:
        raise DesignError("the plant has no stable real pole to cancel")
    slowest = max(real, key=lambda p: p.real)
    ti = float(-1.0 / slowest.real)
    integ = control.tf([ti, 1.0], [ti, 0.0])
    loop = integ * plant
    if kp_for_margin == "phase":
        kp = gain_for_phase_margin(loop, margin)
    else:
        kp = gain_for_gain_margin(loop, margin)
    return kp, ti
