"""The conformance checks every drive of the compiled loop (mechacell.sim.drive) passes.

A drive moves the plant over one controller sample under the actuator chains' voltages.
The oracle is an ODE integration of ``x' = A x + B u`` over each sub-step, the inputs
held (scipy's ``solve_ivp``, not the matrix exponentials the drives are built from): the
state after the sample, the outputs at its end, and what each monitor's output was
after every sub-step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.integrate import solve_ivp

from mechacell.sim.drive import drive_advance, drive_rest
from mechacell.sim.layout import MON_OUTPUT, PlantArrays


@njit
def _advance(drive, k, volts, plant, u, y, monitors, mon_vals):
    return drive_advance(drive, k, volts, plant, u, y, monitors, mon_vals)


@njit
def _rest(drive, u, n_act):
    drive_rest(drive, u, n_act)


@dataclass
class DriveCase:
    """A drive on a plant (its sensor states included) over sample ``k`` of ``m``
    sub-steps ``h``: ``dist`` the disturbance inputs per sub-step the drive applies over
    that sample (the oracle's), ``rest`` those the loop starts on."""

    name: str
    plant: object
    drive: object
    h: float
    m: int
    k: int
    dist: np.ndarray
    rest: np.ndarray


def _ode(a, b, x, u, h):
    sol = solve_ivp(lambda t, s: a @ s + b @ u, (0.0, h), x, method="DOP853",
                    rtol=1e-12, atol=1e-14 * max(1.0, float(np.abs(x).max())))
    return sol.y[:, -1]


def check_drive(case: DriveCase, seed: int = 0) -> None:
    """Assert that ``case.drive`` moves its plant as the ODE does (module docstring)."""
    sys = case.plant.system
    a, b = np.asarray(sys.A, float), np.asarray(sys.B, float)
    c, d = np.asarray(sys.C, float), np.asarray(sys.D, float)
    n_act = len(case.plant.actuators)
    rng = np.random.default_rng(seed)
    x0 = rng.standard_normal(sys.nstates) * 1e-6
    volts = rng.standard_normal((case.m, n_act))
    monitors = case.plant.monitor_arrays()
    u = np.zeros(sys.ninputs)
    _rest(case.drive, u, n_act)
    np.testing.assert_array_equal(u[n_act:], case.rest, err_msg=f"{case.name}: rest inputs")
    x = x0.copy()
    y = np.zeros(sys.noutputs)
    mon_vals = np.full((case.m, monitors.shape[0]), np.nan)
    done, stop = _advance(case.drive, case.k, volts, PlantArrays(np.ascontiguousarray(c),
                          np.ascontiguousarray(d), x), u, y, monitors, mon_vals)
    assert (done, stop) == (case.m, False), f"{case.name}: a whole sample, no stop"
    want = x0.copy()
    for j in range(case.m):
        uj = np.concatenate([volts[j], case.dist[j]])
        want = _ode(a, b, want, uj, case.h)
        yj = c @ want + d @ uj
        watched = yj[monitors[:, MON_OUTPUT].astype(int)]
        np.testing.assert_allclose(mon_vals[j], watched, rtol=1e-8, atol=1e-12,
                                   err_msg=f"{case.name}: monitors after sub-step {j}")
    scale = float(np.abs(want).max())
    np.testing.assert_allclose(x, want, rtol=1e-8, atol=1e-9 * scale,
                               err_msg=f"{case.name}: state after the sample")
    np.testing.assert_allclose(y, yj, rtol=1e-8, atol=1e-9 * float(np.abs(yj).max()),
                               err_msg=f"{case.name}: outputs at the sample's end")
