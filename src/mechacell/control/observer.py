"""State observers built from a linear model (Luenberger by pole placement, or the
steady-state Kalman filter), as discrete systems ready for an LTI block."""

from __future__ import annotations

import control
import numpy as np

from ..errors import InputError

__all__ = ["luenberger", "kalman"]


def _observer_system(sys_d, gain, outputs):
    """``x^+ = (A - L C) x^ + (B - L D) u + L y``; inputs ``[u, y]``, outputs ``x^[outputs]``."""
    a, b, c, d = sys_d.A, sys_d.B, sys_d.C, sys_d.D
    lg = np.atleast_2d(gain).reshape(a.shape[0], c.shape[0])
    ao = a - lg @ c
    bo = np.hstack([b - lg @ d, lg])
    sel = np.eye(a.shape[0]) if outputs is None else np.eye(a.shape[0])[list(outputs)]
    return control.ss(ao, bo, sel, np.zeros((sel.shape[0], bo.shape[1])), sys_d.dt)


def luenberger(sys_d, poles, outputs=None):
    """Discrete Luenberger observer with error poles ``poles`` (inside the unit circle)."""
    if not control.isdtime(sys_d, strict=True):
        raise InputError("the observer needs a discrete model (control.sample_system)")
    poles = np.asarray(poles, dtype=complex)
    if np.any(np.abs(poles) >= 1):
        raise InputError("observer poles must lie inside the unit circle")
    gain = control.place(sys_d.A.T, sys_d.C.T, poles).T
    return _observer_system(sys_d, gain, outputs)


def kalman(sys_d, q_process, r_measure, outputs=None):
    """Steady-state Kalman filter (predictor form) for process noise on the inputs with
    covariance ``q_process`` and measurement noise covariance ``r_measure``."""
    if not control.isdtime(sys_d, strict=True):
        raise InputError("the observer needs a discrete model (control.sample_system)")
    q = np.atleast_2d(q_process)
    r = np.atleast_2d(r_measure)
    p = control.dare(sys_d.A.T, sys_d.C.T, sys_d.B @ q @ sys_d.B.T, r)[0]
    gain = sys_d.A @ p @ sys_d.C.T @ np.linalg.inv(sys_d.C @ p @ sys_d.C.T + r)
    return _observer_system(sys_d, gain, outputs)
