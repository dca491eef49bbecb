"""Active resonator absorber with extended distributed delay (thesis eqs. 47–50).

``u(t) = g (1/tau) int_0^tau a(t - rho) d rho - h a(t)`` with ``h = k_a/w^2 - M_a``,
``tau = pi/w`` and ``g = c_a pi/(2 w)``, on the absorber acceleration ``a``. Sampled at
``dt`` the integral becomes a moving sum over the last ``tau/dt`` samples (trapezoidal
weights, a fractional last weight when ``tau/dt`` is not whole); before a zero-order
hold, a shorter window with a matched gain (``weights(hold=True)``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import require_positive
from .blocks import FIR

__all__ = ["ActiveResonator"]


@dataclass(frozen=True)
class ActiveResonator:
    """Gains of eqs. 48–50 for absorber ``(ma, ca, ka)`` tuned to ``freq_hz``."""

    ma: float
    ca: float
    ka: float
    freq_hz: float

    def __post_init__(self):
        for name in ("ma", "ka", "freq_hz"):
            require_positive(name, getattr(self, name))
        require_positive("ca", self.ca, allow_zero=True)

    @property
    def omega(self) -> float:
        return 2 * math.pi * self.freq_hz

    @property
    def h(self) -> float:
        return self.ka / self.omega**2 - self.ma

    @property
    def tau(self) -> float:
        return math.pi / self.omega

    @property
    def g(self) -> float:
        return self.ca * math.pi / (2 * self.omega)

    def transfer_function(self, s):
        """``P(s)`` acting on the absorber position: ``s^2 [g (1 - e^{-s tau})/(s tau) - h]``."""
        s = np.asarray(s, dtype=complex)
        return s**2 * (self.g * (1 - np.exp(-s * self.tau)) / (s * self.tau) - self.h)

    def weights(self, dt: float, *, with_mass_term: bool = True, hold: bool = False
                ) -> np.ndarray:
        """FIR weights on acceleration samples ``a_k, a_(k-1), ...``.

        ``with_mass_term=False`` leaves out ``-h a(t)``: the distributed delay alone, for a
        loop that realises the mass term in continuous time (a sampled ``-h a_k`` feeds the
        force straight back into the acceleration it measures and, with ``h`` several
        times the absorber mass, diverges through one sample of delay).

        ``hold=True``: the FIR drives a zero-order hold (a DAC), whose half sample of
        delay would add to the window's. The window is shortened and the gain matched so
        that FIR and hold together have, at the tuned frequency, the continuous
        integral's gain and phase: the sampled loop realises eqs. 47-50's delay.
        """
        dt = require_positive("dt", dt)
        tau, gain = self.tau, self.g
        if hold:
            tau, gain = self._hold_window(dt)
        w = _moving_average(tau, dt) * gain
        if with_mass_term:
            w[0] -= self.h
        return w

    def _hold_window(self, dt: float) -> tuple[float, float]:
        """(span, gain) of the sampled window that, followed by a zero-order hold, equals
        the continuous distributed delay at the tuned frequency."""
        from scipy.optimize import brentq

        w = self.omega
        z = np.exp(-1j * w * dt)
        exact = self.g * (1 - np.exp(-1j * w * self.tau)) / (1j * w * self.tau)
        target = exact * np.exp(0.5j * w * dt)

        def unit(tau):
            return complex(np.polyval(_moving_average(tau, dt)[::-1], z))

        # a window's phase is about -w tau / 2: it has the target's between these spans
        tau = brentq(lambda x: np.angle(unit(x) / target), 0.5 * dt, 2 * math.pi / w - dt,
                     xtol=1e-15)
        return tau, abs(target) / abs(unit(tau))

    def block(self, dt: float) -> FIR:
        """The controller block (input: absorber acceleration, output: force [N])."""
        return FIR(self.weights(dt))


def _moving_average(tau: float, dt: float) -> np.ndarray:
    """Unit-gain trapezoidal weights of ``(1/tau) int_0^tau a(t - rho) d rho`` on samples
    ``dt`` apart: a partial last interval when ``tau/dt`` is not whole, interpolated."""
    span = tau / dt
    n = int(math.floor(span))
    frac = span - n
    w = np.full(n + 2, 1.0)
    w[0] = w[n] = 0.5
    w[n + 1] = 0.0
    if frac > 0:
        w[n] += 0.5 * frac * (2 - frac)
        w[n + 1] += 0.5 * frac * frac
    w = w[: n + 2] if frac > 0 else w[: n + 1]
    return w * dt / tau
