"""The milling force as a drive of the compiled loop (:mod:`mechacell.sim.drive`).

The force depends on where the tool is, so the plant cannot be lifted over a sample as a
recorded run's is: :func:`mechacell.sim.kernel.run_loop` hands this drive the chains'
voltages of the sample and the drive takes the plant through its sub-steps one at a
time. Each sub-step is one cutting step, the chains' outputs held (zero-order) and the
force ramping linearly to a predicted end value, as :mod:`.timedomain` does; the outputs
at a sub-step's end are those under the force it ends on.

The first ``k_lead`` samples are the lead-in, before the tool reaches the part (no
force); the state takes a ``kick`` at sample ``k_kick``. The drive logs every
sub-step's tool-workpiece displacement (``disp``, the lead-in's included) and each cutting
step's force and teeth out of the chip; it stops the loop when the state diverges or
the tool leaves the part (10 mm), with the cutting step in ``stop[0]``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..jit import overload
from ..sim.drive import drive_advance, drive_rest, drive_sample, is_drive
from ..sim.kernel import DIVERGE_LIMIT
from ..sim.layout import MON_OUTPUT
from ..sim.products import matvec, plant_outputs
from .stability import step_weights
from .timedomain import cutting_forces

__all__ = ["CutDrive", "CutGeometry", "step_matrices", "OFF_PART_M"]

#: the tool is off the part when |x| + |y| exceeds this [m] (the run stops there)
OFF_PART_M = 0.01


class CutGeometry(NamedTuple):
    """The cut as :func:`.timedomain.cutting_forces` reads it: the teeth's angular bins,
    the cutting steps a tooth period, the depth [m] and how many steps the tool takes
    to enter the part to it, the cutting coefficients, the immersion angles [rad], the
    feed per tooth [m] and the angle of one bin [rad]."""

    offsets: np.ndarray
    steps_per_tooth: int
    depth: float
    ramp_steps: int
    kt: float
    kr: float
    kte: float
    kre: float
    st: float
    ex: float
    fz: float
    omega_dt: float


class CutDrive(NamedTuple):
    """A cut's drive: the references per sample; ``step = [Phi | G_act | G0 | G1]``,
    which advances ``[x, u_act, f, f_next]`` one sub-step, and ``pred = [Phi | G_act |
    Gamma_f]``, which predicts it with the force held; the tool's displacement from the
    state (``c_tool``) and the force's inputs (``f_map``, (n_disturbances, 2)); the
    lead-in's samples, the kick and its sample; the cut; the surface left (per angular
    bin), the logs and ``stop``; and the sub-step's work arrays."""

    refs: np.ndarray
    step: np.ndarray
    pred: np.ndarray
    c_tool: np.ndarray
    f_map: np.ndarray
    k_lead: int
    k_kick: int
    kick: np.ndarray
    cut: CutGeometry
    surface: np.ndarray
    disp: np.ndarray
    force: np.ndarray
    jumps: np.ndarray
    stop: np.ndarray
    z: np.ndarray
    zp: np.ndarray
    xp: np.ndarray
    r: np.ndarray

    @classmethod
    def of(cls, refs, step, pred, c_tool, f_map, k_lead: int, k_kick: int, kick,
           cut: CutGeometry, n_samples: int, m: int) -> CutDrive:
        """The drive of ``n_samples`` samples of ``m`` sub-steps, its logs and work arrays
        made here (nothing cut yet: the first pass cuts the nominal chip)."""
        nx = step.shape[0]
        n_act = step.shape[1] - nx - 4
        n_sub = (n_samples - k_lead) * m
        return cls(np.ascontiguousarray(refs, dtype=float), step, pred, c_tool, f_map,
                   int(k_lead), int(k_kick), kick, cut,
                   np.full(cut.steps_per_tooth * cut.offsets.size, -1e300),
                   np.zeros((n_samples * m, 2)), np.zeros((n_sub, 2)),
                   np.zeros(n_sub, dtype=np.int64), np.full(1, -1, dtype=np.int64),
                   np.zeros(nx + n_act + 4), np.zeros(nx + n_act + 2), np.zeros(nx),
                   np.zeros(2))


def step_matrices(plant, h: float, force_map):
    """A :class:`CutDrive`'s ``step`` and ``pred`` for sub-step ``h`` of ``plant`` (a
    :class:`~mechacell.sim.plant.Plant`) whose disturbances take the force (Fx, Fy)
    through ``force_map``: the actuators' inputs held, the force ramping linearly (its
    prediction held)."""
    sys = plant.system
    a = np.asarray(sys.A, dtype=float)
    b = np.asarray(sys.B, dtype=float)
    n_act = len(plant.actuators)
    phi, lin, _ = step_weights(a, h)
    m0 = lin[0] + lin[1]                  # ∫ e^{A(h-σ)} dσ: the hold
    g_act = m0 @ b[:, :n_act]
    b_f = b[:, n_act:] @ force_map
    step = np.hstack([phi, g_act, lin[1] @ b_f, lin[0] @ b_f])
    pred = np.hstack([phi, g_act, m0 @ b_f])
    return np.ascontiguousarray(step), np.ascontiguousarray(pred)


@overload(drive_rest)
def _cut_rest(drive, u, n_act):
    if is_drive(drive, CutDrive):
        def rest(drive, u, n_act):
            pass                   # no force before the tool reaches the part
        return rest


@overload(drive_sample)
def _cut_sample(drive, k, x):
    if is_drive(drive, CutDrive):
        def sample(drive, k, x):
            # what starts any chatter where the sensors are noiseless
            if k == drive.k_kick:
                for q in range(x.shape[0]):
                    x[q] += drive.kick[q]
        return sample


@overload(drive_advance)
def _cut_advance(drive, k, volts, plant, u, y, monitors, mon_vals):
    if not is_drive(drive, CutDrive):
        return None

    def advance(drive, k, volts, plant, u, y, monitors, mon_vals):
        cmat, dmat, x = plant
        g = drive.cut
        z, zp, xp, r = drive.z, drive.zp, drive.xp, drive.r
        c_tool, f_map = drive.c_tool, drive.f_map
        m, n_act = volts.shape
        nx = x.shape[0]
        bins = g.steps_per_tooth * g.offsets.size
        feed_per_step = g.fz / g.steps_per_tooth
        for j in range(m):
            i = (k - drive.k_lead) * m + j          # the cutting step (< 0: lead-in)
            for a in range(n_act):
                u[a] = volts[j, a]
            matvec(c_tool, x, r)
            drive.disp[k * m + j, 0] = r[0]
            drive.disp[k * m + j, 1] = r[1]
            fx = 0.0
            fy = 0.0
            if i >= 0:
                a_now = g.depth * min(1.0, (i + 1.0) / g.ramp_steps)  # entering the part
                fx, fy, thrown = cutting_forces(
                    r, i, feed_per_step * i, a_now, drive.surface, True, g.offsets, bins,
                    g.kt, g.kr, g.kte, g.kre, g.st, g.ex, g.fz, g.omega_dt)
                drive.force[i, 0] = fx
                drive.force[i, 1] = fy
                drive.jumps[i] = thrown
            for q in range(nx):
                zp[q] = x[q]
                z[q] = x[q]
            for a in range(n_act):
                zp[nx + a] = u[a]
                z[nx + a] = u[a]
            zp[nx + n_act] = fx
            zp[nx + n_act + 1] = fy
            px = 0.0
            py = 0.0
            if i + 1 >= 0:
                matvec(drive.pred, zp, xp)
                matvec(c_tool, xp, r)
                a_next = g.depth * min(1.0, (i + 2.0) / g.ramp_steps)
                px, py, _ = cutting_forces(
                    r, i + 1, feed_per_step * (i + 1), a_next, drive.surface, False,
                    g.offsets, bins, g.kt, g.kr, g.kte, g.kre, g.st, g.ex, g.fz, g.omega_dt)
            z[nx + n_act] = fx
            z[nx + n_act + 1] = fy
            z[nx + n_act + 2] = px
            z[nx + n_act + 3] = py
            matvec(drive.step, z, x)
            # the outputs at the sub-step's end, under the force it ends on
            for q in range(f_map.shape[0]):
                u[n_act + q] = f_map[q, 0] * px + f_map[q, 1] * py
            plant_outputs(cmat, dmat, x, u, y)
            for mo in range(monitors.shape[0]):
                mon_vals[j, mo] = y[int(monitors[mo, MON_OUTPUT])]
            for q in range(nx):
                if not (abs(x[q]) < DIVERGE_LIMIT):
                    drive.stop[0] = max(i, 0)
                    return j + 1, True
            if i >= 0 and abs(r[0]) + abs(r[1]) > OFF_PART_M:
                drive.stop[0] = i
                return j + 1, True
        return m, False
    return advance
