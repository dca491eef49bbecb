"""What drives the compiled loop's plant: the interface, and the drive of a recorded run.

:func:`.kernel.run_loop` is the one sampled loop: sensors, controller, DAC and the
actuator chains' sub-steps are its own; how the plant moves over a sample under the
chains' voltages is the *drive*'s. A drive is a ``NamedTuple`` of arrays with a ``refs``
field (the references per sample, ``(n_samples, n_ref)``) and an implementation of the
three hooks below for its type (``numba.extending.overload``, told apart by the tuple's
class with :func:`is_drive`). Numba compiles the loop once per drive type, each hook
inlined where the loop calls it, so a drive costs what its own arithmetic costs:

- :func:`drive_rest` sets the plant's disturbance inputs the loop starts on;
- :func:`drive_sample` acts at the start of sample ``k``, before the sensors read;
- :func:`drive_advance` moves the plant over sample ``k``: ``volts[j]`` are the chains'
  outputs over sub-step ``j``; it updates ``plant.x`` and the outputs ``y`` at the
  sample's end, writes what each monitor's output was after each sub-step it completed
  into ``mon_vals[j]``, and returns ``(sub-steps completed, stop)``; with ``stop`` the
  loop ends at this sample (the drive says why in its own arrays).

:class:`RecordedDrive` is the drive of :func:`.engine.simulate`: every disturbance is
known ahead, so the m sub-steps are one *lifted* product (:meth:`Plant.lifted`), one
long product where m short ones did not vectorise (30 % of a campaign's time). The
milling force, which depends on where the tool is, is another drive
(:mod:`mechacell.machining.cut_drive`): it advances sub-step by sub-step.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import types

from ..jit import overload
from .layout import MON_OUTPUT
from .products import matvec

__all__ = ["RecordedDrive", "recorded_drive", "is_drive", "drive_rest", "drive_sample",
           "drive_advance"]


def is_drive(ty, cls) -> bool:
    """Whether the Numba type ``ty`` is the drive record ``cls`` (what an overload of a
    hook checks before it gives its implementation)."""
    return isinstance(ty, types.BaseNamedTuple) and ty.instance_class is cls


def _compiled_only(name):
    def hook(*args):
        raise TypeError(f"{name} is a hook of the compiled loop (mechacell.sim.kernel); "
                        "it runs only inside it")
    hook.__name__ = name
    return hook


#: ``drive_rest(drive, u, n_act)``: the disturbance part ``u[n_act:]`` of the plant's
#: inputs at rest
drive_rest = _compiled_only("drive_rest")
#: ``drive_sample(drive, k, x)``: what the drive does to the state at sample ``k``'s start
drive_sample = _compiled_only("drive_sample")
#: ``drive_advance(drive, k, volts, plant, u, y, monitors, mon_vals) -> (done, stop)``
drive_advance = _compiled_only("drive_advance")


class RecordedDrive(NamedTuple):
    """Disturbances recorded ahead: the lifted map of one sample (:meth:`Plant.lifted`
    over the monitored outputs), how many outputs each sub-step block of it holds and
    where each monitor's output is in a block, the disturbances per sub-step
    ``(n_samples * m, n_dist)``, the references per sample, and the lift's work arrays."""

    lift: np.ndarray
    n_sub: int
    mon_pos: np.ndarray
    dist: np.ndarray
    refs: np.ndarray
    z: np.ndarray
    out: np.ndarray


def recorded_drive(plant, h: float, substeps: int, dist, refs) -> RecordedDrive:
    """The drive of ``plant`` (its sensor states included) for disturbances ``dist`` per
    sub-step ``h`` and references ``refs`` per sample of ``substeps`` sub-steps."""
    mon_p = plant.monitor_arrays()
    watched = mon_p[:, MON_OUTPUT].astype(np.int64)
    sub_rows = np.unique(watched)
    lift = plant.lifted(h, substeps, sub_rows)
    nx, nu = plant.system.nstates, plant.system.ninputs
    return RecordedDrive(lift, int(sub_rows.size), np.searchsorted(sub_rows, watched),
                         np.ascontiguousarray(dist, dtype=float),
                         np.ascontiguousarray(refs, dtype=float),
                         np.zeros(nx + substeps * nu), np.zeros(lift.shape[0]))


@overload(drive_rest)
def _recorded_rest(drive, u, n_act):
    if is_drive(drive, RecordedDrive):
        def rest(drive, u, n_act):
            for d in range(drive.dist.shape[1]):
                u[n_act + d] = drive.dist[0, d]
        return rest


@overload(drive_sample)
def _recorded_sample(drive, k, x):
    if is_drive(drive, RecordedDrive):
        def sample(drive, k, x):
            pass
        return sample


@overload(drive_advance)
def _recorded_advance(drive, k, volts, plant, u, y, monitors, mon_vals):
    if not is_drive(drive, RecordedDrive):
        return None

    def advance(drive, k, volts, plant, u, y, monitors, mon_vals):
        x = plant.x
        z, out, dist = drive.z, drive.out, drive.dist
        m, n_act = volts.shape
        nx, ny = x.shape[0], y.shape[0]
        n_dist = dist.shape[1]
        nu = n_act + n_dist
        for j in range(m):
            base = nx + j * nu
            for a in range(n_act):
                z[base + a] = volts[j, a]
            for d in range(n_dist):
                z[base + n_act + d] = dist[k * m + j, d]
        for i in range(nx):
            z[i] = x[i]
        matvec(drive.lift, z, out)
        for i in range(nx):
            x[i] = out[i]
        for i in range(ny):
            y[i] = out[nx + i]
        for j in range(m - 1):
            sub = nx + ny + j * drive.n_sub     # the watched outputs after sub-step j
            for mo in range(monitors.shape[0]):
                mon_vals[j, mo] = out[sub + drive.mon_pos[mo]]
        for mo in range(monitors.shape[0]):
            mon_vals[m - 1, mo] = y[int(monitors[mo, MON_OUTPUT])]
        return m, False
    return advance
