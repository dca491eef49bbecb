"""Calibrate the workpiece holder's unprinted platform parameters to the thesis.

The thesis's M and C came from FEM and hammer tests that it does not print. What it does
print is the open-loop (OL) column of Table 4: the line elongations under 3 kN line
forces at 100, 500 and 1000 Hz. The tilt patterns grow by 18 % at 1 kHz: a tilt mode
near 2.5 kHz, which fixes ``Ix = Iy``. This module fits that inertia by least squares on
the relative errors of the tilt rows; ``python -m mechacell.scenarios.awh.calibrate``
prints the fit, which ``data/devices/awh.toml`` records. (It lives with the campaign,
not the device, because the tests' force patterns are the campaign's.)

The z rows *shrink* by 2 % from 100 Hz to 1 kHz, which no lightly damped mode does
(a free fit runs to an overdamped z mode, zeta ~ 1.9, and a 0.1 kg platform). So the
mass and the damping ratios are chosen, not fitted (see the device file), and the z
rows are reported as a prediction, as are the mixed-pattern rows of test 10.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.optimize import least_squares

from ...devices.awh.geometry import ACTUATORS
from ...devices.awh.model import AWH
from .compare import thesis_rows
from .spec import load_awh_campaign

__all__ = ["open_loop_targets", "calibrate_open_loop", "residuals"]


def open_loop_targets(campaign=None, *, mixed: bool = False):
    """``(freq_hz, forces_N, actuator_index, ol_m)`` from Table 4: the single-pattern
    tests (the fit's data), or with ``mixed`` the mixed-pattern ones (test 10: checks)."""
    campaign = campaign or load_awh_campaign()
    out = []
    for test_id, freq, readings in thesis_rows(4):
        test = campaign.get_test(test_id)
        if (len({tuple(c.forces_kn) for c in test.components}) != 1) != mixed:
            continue
        comp = next(c for c in test.components if c.freq_hz == freq)
        for i, name in enumerate(ACTUATORS):
            if f"{name}_um" in readings:
                out.append((comp.freq_hz, np.array(comp.forces_kn) * 1e3, i,
                            readings[f"{name}_um"].ol * 1e-6))
    return out


def _with(awh: AWH, x) -> AWH:
    inertia = float(np.exp(x[0]))
    return replace(awh, inertia_x=inertia, inertia_y=inertia)


def residuals(awh: AWH, targets) -> np.ndarray:
    """Relative open-loop errors (model / thesis - 1) of ``awh`` on ``targets``."""
    return np.array([abs(awh.force_response([f], forces)[0, i]) / ol - 1.0
                     for f, forces, i, ol in targets])


def calibrate_open_loop(awh: AWH | None = None):
    """Fit ``Ix = Iy`` to the tilt rows of Table 4's OL column.

    Returns ``(awh, tilt_residuals, z_residuals)``, residuals relative (OL model / thesis - 1).
    """
    awh = awh or AWH.from_file()
    targets = open_loop_targets()
    tilt = [t for t in targets if np.sum(t[1]) == 0]   # zero net force: a pure tilt
    z_rows = [t for t in targets if np.sum(t[1]) != 0]
    sol = least_squares(lambda x: residuals(_with(awh, x), tilt), np.log([awh.inertia_x]),
                        bounds=(np.log([1e-5]), np.log([1.0])))
    dev = _with(awh, sol.x)
    return dev, residuals(dev, tilt), residuals(dev, z_rows)


def main() -> None:  # pragma: no cover - a maintenance script
    dev, tilt, z_rows = calibrate_open_loop()
    print(f"inertia_x_kg_m2 = inertia_y_kg_m2 = {dev.inertia_x:.4g}")
    print(f"modes [Hz]: {np.round(dev.natural_frequencies_hz(), 0)}")
    print(f"tilt rows, relative residuals [%]: {np.round(100 * tilt, 2)}")
    print(f"z rows (prediction), relative errors [%]: {np.round(100 * z_rows, 2)}")


if __name__ == "__main__":  # pragma: no cover
    main()
