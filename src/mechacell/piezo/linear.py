"""IEEE linear model of a piezo stack actuator (thesis Section I §3.1.1, eqs. 1–7).

Along the poling direction the stack is a spring whose rest length moves with voltage::

    dL    = -F / Km + d33 * V          (eq. 5)
    F_PEA = -Km * dL + Km * d33 * V    (eq. 6, the voltage-driven spring)
    Q     = -d33 * F_PEA + C * V       (eq. 7)

``d33`` here is the stack's effective coefficient (n layers times the material d33,
m/V), ``Km = A / (n h s33E)`` the stiffness at constant field. All SI.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import require_positive

__all__ = ["LinearStack"]


@dataclass(frozen=True)
class LinearStack:
    """A stack actuator in the IEEE linear model.

    Parameters
    ----------
    stiffness : float
        Km, mechanical stiffness at constant field [N/m].
    d33 : float
        Effective stack coefficient, free elongation per volt [m/V].
    capacitance : float
        Stack capacitance [F].

    Examples
    --------
    >>> pea = LinearStack.from_datasheet(stroke=40e-6, voltage_span=180.0,
    ...                                  stiffness=60e6, capacitance=7.2e-6)
    >>> round(pea.blocked_force(180.0))
    2400
    """

    stiffness: float
    d33: float
    capacitance: float

    def __post_init__(self):
        require_positive("stiffness", self.stiffness)
        require_positive("d33", self.d33)
        require_positive("capacitance", self.capacitance)

    @classmethod
    def from_datasheet(cls, stroke: float, voltage_span: float, stiffness: float,
                       capacitance: float) -> LinearStack:
        """From a datasheet's free stroke over a voltage span [m, V, N/m, F]."""
        span = require_positive("voltage span", voltage_span)
        return cls(stiffness, require_positive("stroke", stroke) / span, capacitance)

    @classmethod
    def from_layers(cls, *, area: float, thickness: float, n_layers: int, s33e: float,
                    d33: float, eps33t: float) -> LinearStack:
        """From material constants and geometry (eqs. 2–5); layers are wired in parallel."""
        a = require_positive("area", area)
        h = require_positive("thickness", thickness)
        n = require_positive("n_layers", n_layers)
        km = a / (n * h * require_positive("s33E", s33e))
        return cls(km, n * require_positive("d33", d33),
                   n * require_positive("eps33T", eps33t) * a / h)

    @property
    def transformer_ratio(self) -> float:
        """Tem = Km * d33 [N/V]: the force per volt of the blocked stack (eqs. 16, 19)."""
        return self.stiffness * self.d33

    def elongation(self, voltage, force=0.0):
        """Eq. 5: elongation [m] under ``voltage`` [V] against a compressive ``force`` [N]."""
        return -np.asarray(force) / self.stiffness + self.d33 * np.asarray(voltage)

    def force(self, voltage, elongation):
        """Eq. 6: force the stack exerts [N] at a given elongation [m]."""
        return -self.stiffness * np.asarray(elongation) + self.transformer_ratio * np.asarray(
            voltage)

    def charge(self, voltage, force=0.0):
        """Eq. 7: charge on the stack [C]."""
        return -self.d33 * np.asarray(force) + self.capacitance * np.asarray(voltage)

    def free_stroke(self, voltage_span: float) -> float:
        """Elongation with no load over ``voltage_span`` [m]."""
        return self.d33 * voltage_span

    def blocked_force(self, voltage_span: float) -> float:
        """Force at zero elongation over ``voltage_span`` [N]."""
        return self.transformer_ratio * voltage_span

    def stroke_against_spring(self, voltage_span: float, load_stiffness: float) -> float:
        """Elongation against an external spring (a flexure, a preload) [m]."""
        k = require_positive("load stiffness", load_stiffness, allow_zero=True)
        return self.free_stroke(voltage_span) * self.stiffness / (self.stiffness + k)
