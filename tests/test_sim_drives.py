"""The drives of the one compiled loop (mechacell.sim.drive): the conformance suite
(tests/drive_checks.py, an ODE integration as the oracle) over every drive on small random
plants, a deliberately broken drive that it fails, and the cut drive's own hooks."""

from __future__ import annotations

from typing import NamedTuple

import control
import numpy as np
import pytest
from drive_checks import DriveCase, check_drive
from numba import njit

from mechacell.jit import overload
from mechacell.machining.cut_drive import CutDrive, CutGeometry, step_matrices
from mechacell.sim import ActuatorChannel, Monitor, Plant, Sensor
from mechacell.sim.drive import (
    drive_advance,
    drive_rest,
    drive_sample,
    is_drive,
    recorded_drive,
)

H, M = 2.5e-5, 3


def random_plant(seed: int, n_act: int = 2, n_dist: int = 2) -> Plant:
    """A stable 4-state plant (two lightly damped modes) with feed-through, ``n_act``
    chains and ``n_dist`` disturbance inputs, two outputs monitored."""
    rng = np.random.default_rng(seed)
    blocks = []
    for hz, zeta in ((200 + 300 * rng.random(), 0.02), (900 + 500 * rng.random(), 0.05)):
        w = 2 * np.pi * hz
        blocks.append(np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]]))
    a = np.block([[blocks[0], np.zeros((2, 2))], [np.zeros((2, 2)), blocks[1]]])
    nu = n_act + n_dist
    sys = control.ss(a, rng.standard_normal((4, nu)), rng.standard_normal((3, 4)),
                     0.1 * rng.standard_normal((3, nu)))
    return Plant(sys, [ActuatorChannel(dac=None) for _ in range(n_act)], [Sensor(0)],
                 [Monitor(1, -1.0, 1.0, "one"), Monitor(2, -1.0, 1.0, "two"),
                  Monitor(1, -2.0, 2.0, "one again")])


def recorded_case(seed: int) -> DriveCase:
    plant = random_plant(seed)
    n, k = 4, 2
    dist = np.random.default_rng(seed + 10).standard_normal((n * M, plant.n_disturbances))
    drive = recorded_drive(plant, H, M, dist, np.zeros((n, 0)))
    return DriveCase("recorded", plant, drive, H, M, k, dist[k * M:(k + 1) * M], dist[0])


def cut_case(seed: int, cutting: bool) -> DriveCase:
    """The cut's drive in its lead-in (no force, the force's map random) or cutting
    with the force kept off the plant (its map nought): either way the plant moves as
    under the chains alone."""
    plant = random_plant(seed)
    rng = np.random.default_rng(seed + 20)
    f_map = np.zeros((plant.n_disturbances, 2)) if cutting else rng.standard_normal(
        (plant.n_disturbances, 2))
    step, pred = step_matrices(plant, H, f_map)
    n, k_lead = 6, 3
    spt = 4 * M
    geometry = CutGeometry(np.array([0, spt], dtype=np.int64), spt, 1e-3, 2, 6e8, 2e8,
                           0.0, 0.0, 0.0, np.pi, 1e-4, 2 * np.pi / spt / 2)
    c_tool = np.ascontiguousarray(rng.standard_normal((2, 4)) * 1e-3)
    drive = CutDrive.of(np.zeros((n, 0)), step, pred, c_tool, f_map, k_lead, n + 1,
                        np.zeros(4), geometry, n, M)
    k = k_lead + 1 if cutting else k_lead - 1
    return DriveCase("cut, cutting" if cutting else "cut, lead-in", plant, drive, H, M, k,
                     np.zeros((M, plant.n_disturbances)), np.zeros(plant.n_disturbances))


CASES = [lambda s: recorded_case(s), lambda s: cut_case(s, False),
         lambda s: cut_case(s, True)]


@pytest.mark.parametrize("make", CASES, ids=["recorded", "cut-lead-in", "cut-cutting"])
@pytest.mark.parametrize("seed", [0, 1])
def test_every_drive_conforms(make, seed):
    check_drive(make(seed), seed)


class EulerDrive(NamedTuple):
    """A broken drive: forward Euler over the sub-steps instead of the exact hold."""

    refs: np.ndarray
    a: np.ndarray
    b: np.ndarray
    h: float


@overload(drive_advance)
def _euler_advance(drive, k, volts, plant, u, y, monitors, mon_vals):
    if not is_drive(drive, EulerDrive):
        return None

    def advance(drive, k, volts, plant, u, y, monitors, mon_vals):
        x = plant.x
        m, n_act = volts.shape
        for j in range(m):
            for a in range(n_act):
                u[a] = volts[j, a]
            x[:] = x + drive.h * (drive.a @ x + drive.b @ u)
            y[:] = plant.cmat @ x + plant.dmat @ u
            for mo in range(monitors.shape[0]):
                mon_vals[j, mo] = y[int(monitors[mo, 0])]
        return m, False
    return advance


@overload(drive_rest)
def _euler_rest(drive, u, n_act):
    if is_drive(drive, EulerDrive):
        def rest(drive, u, n_act):
            pass
        return rest


def test_the_suite_fails_a_broken_drive():
    plant = random_plant(0)
    sys = plant.system
    drive = EulerDrive(np.zeros((1, 0)), np.ascontiguousarray(sys.A, dtype=float),
                       np.ascontiguousarray(sys.B, dtype=float), H)
    case = DriveCase("euler", plant, drive, H, M, 0, np.zeros((M, plant.n_disturbances)),
                     np.zeros(plant.n_disturbances))
    with pytest.raises(AssertionError, match="monitors after sub-step 0"):
        check_drive(case)


@njit
def _sample(drive, k, x):
    drive_sample(drive, k, x)


def test_the_cut_kicks_the_state_once_at_its_sample():
    case = cut_case(0, False)
    kick = np.arange(1.0, 5.0)
    drive = case.drive._replace(k_kick=2, kick=kick)
    for k, kicked in ((1, False), (2, True), (3, False)):
        x = np.zeros(4)
        _sample(drive, k, x)
        np.testing.assert_array_equal(x, kick if kicked else 0.0)


def test_the_hooks_run_only_in_the_compiled_loop():
    with pytest.raises(TypeError, match="compiled loop"):
        drive_advance(None, 0, None, None, None, None, None, None)
