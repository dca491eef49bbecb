"""Kinematics of the active workpiece holder (thesis Section I §3.3, eqs. 30–36).

Three vertical actuators A, B, C sit 120° apart on a circle of radius R; A lies on the
+Y axis. Their attachment points in the platform frame are ::

    A = (0, R),  B = (+sqrt(3)/2 R, -R/2),  C = (-sqrt(3)/2 R, -R/2)

(the signs that make eq. 35 the small-angle map). The degrees of freedom are
``S = [z, theta_x, theta_y]`` and the actuator elongations ``Z = [zA, zB, zC] = T S``.

The thesis's eq. 36 (T⁻¹) is garbled; :func:`t_inverse` is the true inverse (checked in
READING-NOTES against the thesis's own numbers). The exact map tilts the platform by
``Rx(theta_x) Ry(theta_y)`` and reads the vertical travel of each attachment point;
:func:`small_angle_error` compares the two where it matters, at the workspace corners.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ...errors import InputError, require_positive

__all__ = ["t_matrix", "t_inverse", "attachment_points", "exact_actuator_travel",
           "exact_dof", "Workspace", "workspace", "small_angle_error", "ACTUATORS", "DOFS"]

ACTUATORS = ("A", "B", "C")
DOFS = ("z", "theta_x", "theta_y")


def t_matrix(radius: float) -> np.ndarray:
    """Eq. 35: actuator elongations from ``[z, theta_x, theta_y]`` (small angles)."""
    r = require_positive("radius", radius)
    s3 = math.sqrt(3.0) / 2.0
    return np.array([[1.0, r, 0.0], [1.0, -r / 2, -s3 * r], [1.0, -r / 2, s3 * r]])


def t_inverse(radius: float) -> np.ndarray:
    """The inverse of eq. 35 (the thesis's printed eq. 36 is garbled)."""
    r = require_positive("radius", radius)
    s = math.sqrt(3.0)
    return np.array([[1 / 3, 1 / 3, 1 / 3],
                     [2 / (3 * r), -1 / (3 * r), -1 / (3 * r)],
                     [0.0, -1 / (s * r), 1 / (s * r)]])


def attachment_points(radius: float) -> np.ndarray:
    """(3, 2) x-y positions of A, B, C in the platform frame [m]."""
    r = require_positive("radius", radius)
    s3 = math.sqrt(3.0) / 2.0
    return np.array([[0.0, r], [s3 * r, -r / 2], [-s3 * r, -r / 2]])


def _tilted_points(s, radius: float) -> np.ndarray:
    """(..., 3 points, xyz) attachment points after the rigid motion ``s``."""
    s = np.asarray(s, dtype=float)
    z, tx, ty = s[..., 0, None], s[..., 1, None], s[..., 2, None]
    p = attachment_points(radius)
    x, y = p[:, 0], p[:, 1]
    # Rx(tx) @ Ry(ty) applied to (x, y, 0), plus the lift z
    return np.stack([np.cos(ty) * x, np.cos(tx) * y + np.sin(tx) * np.sin(ty) * x,
                     z + np.sin(tx) * y - np.cos(tx) * np.sin(ty) * x], axis=-1)


def exact_actuator_travel(s, radius: float) -> np.ndarray:
    """Vertical travel of each attachment point for a rigid tilt ``Rx(tx) Ry(ty)``.

    ``s`` is ``[z, theta_x, theta_y]`` or an (n, 3) array; returns the same leading shape
    with 3 columns.
    """
    return _tilted_points(s, radius)[..., 2]


def exact_dof(z_act, radius: float, *, tol: float = 1e-15) -> np.ndarray:
    """Invert :func:`exact_actuator_travel` by Newton's method from the small-angle guess."""
    z_act = np.asarray(z_act, dtype=float)
    s = z_act @ t_inverse(radius).T
    for _ in range(20):
        res = exact_actuator_travel(s, radius) - z_act
        if np.max(np.abs(res)) < tol:
            break
        # the Jacobian differs from T only at second order: a T-preconditioned step converges
        s = s - res @ t_inverse(radius).T
    return s


@dataclass(frozen=True)
class Workspace:
    """Reachable ``[z, theta_x, theta_y]`` for elongations in ``[0, stroke]``.

    The reachable set is the polytope ``T⁻¹ [0, stroke]³``. The half-ranges are the
    largest value of each DOF about mid-stroke anywhere in it, the other DOFs free (the
    thesis's figures: θx peaks with A at one end and B, C at the other, which also
    moves z).
    """

    radius: float
    stroke: float

    @property
    def mid(self) -> np.ndarray:
        """The DOF vector of mid-stroke: every actuator at ``stroke / 2``."""
        return np.array([self.stroke / 2, 0.0, 0.0])

    @property
    def half_ranges(self) -> np.ndarray:
        """Largest excursion of each DOF from mid-stroke [m, rad, rad]."""
        # a linear function over the box [-h, h]^3 peaks at h times its row's 1-norm
        return self.stroke / 2 * np.abs(t_inverse(self.radius)).sum(axis=1)

    def contains(self, s, *, tol: float = 1e-12) -> bool:
        z = t_matrix(self.radius) @ np.asarray(s, dtype=float)
        return bool(np.all(z >= -tol * self.stroke) and np.all(z <= self.stroke * (1 + tol)))

    def require(self, s, what: str = "set-point") -> np.ndarray:
        """Return the actuator elongations of ``s``, or raise naming the actuator out of range."""
        s = np.asarray(s, dtype=float)
        if s.shape != (3,) or not np.all(np.isfinite(s)):
            raise InputError(f"{what} must be 3 finite numbers [z, theta_x, theta_y], got {s!r}")
        z = t_matrix(self.radius) @ s
        for name, zi in zip(ACTUATORS, z, strict=True):
            if zi < -1e-12 * self.stroke or zi > self.stroke * (1 + 1e-12):
                raise InputError(
                    f"{what} z = {s[0] * 1e6:.3f} µm, theta_x = {s[1] * 1e6:.2f} µrad, "
                    f"theta_y = {s[2] * 1e6:.2f} µrad is outside the workspace: actuator {name} "
                    f"would need {zi * 1e6:.3f} µm of its 0..{self.stroke * 1e6:.3f} µm stroke")
        return z

    def corners(self) -> np.ndarray:
        """The 8 DOF vectors with every actuator at an end of its stroke."""
        ends = np.array(list(itertools.product((0.0, self.stroke), repeat=3)))
        return ends @ t_inverse(self.radius).T


def workspace(radius: float, stroke: float) -> Workspace:
    return Workspace(require_positive("radius", radius), require_positive("stroke", stroke))


def small_angle_error(ws: Workspace) -> dict:
    """Error of eq. 35 against the exact rigid tilt at the workspace corners.

    Returns the largest actuator-travel error [m] of ``T S`` (S from the small-angle
    inverse) and the largest DOF error of ``T⁻¹ Z`` against :func:`exact_dof`, both at
    the corners and as a share of the stroke / of the DOF range, and the largest
    sideways shift of an attachment point (what the rods' flexure hinges must absorb;
    it grows as 1/R for a smaller platform, the thesis's small-radius limit).
    """
    z_corners = ws.corners() @ t_matrix(ws.radius).T
    s_small = ws.corners()
    z_exact = exact_actuator_travel(s_small, ws.radius)
    s_exact = exact_dof(z_corners, ws.radius)
    dz = np.max(np.abs(z_exact - z_corners))
    ds = np.max(np.abs(s_exact - s_small), axis=0)
    shift = _tilted_points(s_small, ws.radius)[..., :2] - attachment_points(ws.radius)
    return {"max_lateral_shift_m": float(np.max(np.hypot(shift[..., 0], shift[..., 1]))),
            "max_travel_error_m": float(dz),
            "max_travel_error_pct_of_stroke": float(100 * dz / ws.stroke),
            "max_dof_error": ds, "max_dof_error_pct_of_range": 100 * ds / ws.half_ranges}
