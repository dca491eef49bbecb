"""Calibrate the primary structure the thesis does not give (mass and stiffness).

The thesis publishes, for the cascade tests, the primary displacement without the device
and with the device mounted but passive. Mounting the device adds the moving mass
through the stiff absorber spring (resonance 1.4 kHz), so the passive/primary ratio at a
frequency pins the primary's modal mass and stiffness. Two tests fix the two unknowns
(the damping ratio is chosen in the device file); the other passive figures are then
predictions (``mechacell spindle run`` compares them).

Run ``python -m mechacell.devices.spindle.calibrate`` to print the fitted values.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares

from ...io.thesis import spindle_rows
from .model import SpindleAxis

__all__ = ["CALIBRATION_TESTS", "calibration_points", "passive_rows", "passive_ratio",
           "calibrate_primary"]

#: the cascade tests (§4.2.3) whose primary and passive figures the fit uses
CALIBRATION_TESTS = (1, 3)


def passive_rows() -> list[tuple[int, float, float, float]]:
    """Every (cascade test, frequency [Hz], primary [um], passive [um]) the thesis
    publishes (``data/thesis/spindle.toml``), hysteresis on."""

    return [(r.test, c.freq_hz, c.primary_um, c.passive_um) for r in spindle_rows()
            if r.controller == "cascade" and r.hysteresis
            for c in r.components if c.primary_um is not None and c.passive_um is not None]


def calibration_points() -> tuple[tuple[float, float, float], ...]:
    """(frequency [Hz], primary [um], passive [um]) of :data:`CALIBRATION_TESTS`."""
    return tuple((f, prim, pas) for test, f, prim, pas in passive_rows()
                 if test in CALIBRATION_TESTS)


def passive_ratio(axis: SpindleAxis, freq_hz) -> np.ndarray:
    """|x1 passive| / |x1 primary| under the same external force."""
    return np.abs(axis.force_response(freq_hz, "passive")) / np.abs(
        axis.force_response(freq_hz, "primary"))


def calibrate_primary(axis: SpindleAxis, points=None):
    """Fit (mass [kg], stiffness [N/m]) of the primary to ``points`` (default
    :func:`calibration_points`); returns them and the residuals."""
    points = calibration_points() if points is None else points
    freqs = np.array([p[0] for p in points])
    target = np.array([p[2] / p[1] for p in points])

    def resid(z):
        trial = axis.with_primary(math.exp(z[0]), math.exp(z[1]))
        return np.log(passive_ratio(trial, freqs) / target)

    sol = least_squares(resid, [math.log(4 * axis.absorber_mass), math.log(1e6)],
                        x_scale=1.0)
    mass, stiffness = math.exp(sol.x[0]), math.exp(sol.x[1])
    return mass, stiffness, resid(sol.x)


def main():  # pragma: no cover - a maintenance script
    axis = SpindleAxis.from_file()
    mass, k, res = calibrate_primary(axis)
    fn = math.sqrt(k / mass) / (2 * math.pi)
    print(f"primary mass {mass:.4f} kg, stiffness {k * 1e-6:.5f} N/um "
          f"(natural frequency {fn:.1f} Hz); log residuals {np.round(res, 5)}")


if __name__ == "__main__":  # pragma: no cover
    main()
