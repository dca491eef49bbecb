"""The spherical wrist: detection, the wrist centre and the closed-form wrist joints.

A 6-axis arm whose last three (revolute) axes meet in one point decouples: the wrist
centre depends on J1-J3 only, so J1-J3 follow from the position ``p_c = p + R c`` (``c``
the centre in the tool frame, a constant), and J4-J6 from the orientation that is left
once J1-J3 are known. In standard DH (``A_k = Rz(theta_k) Tz(d_k) Tx(a_k) Rx(alpha_k)``)
the axes 4, 5, 6 meet when ``a_4 = a_5 = d_5 = 0``, and the wrist's rotation is

    ``R_36 = Rz(t4) Rx(al4) Rz(t5) Rx(al5) Rz(t6) Rx(al6)``.

With ``M = R_36 Rx(al6)^T`` and ``m = M e_z`` (``Rz(t6)`` leaves ``e_z`` alone),
``m_z = cos(al4) cos(al5) - sin(al4) sin(al5) cos(t5)`` gives ``t5 = +-arccos``: the two
signs are the wrist's two branches (``sin t5 > 0``: ``"wrist+"``, else ``"wrist-"``; the
branch changes only through the singularity ``sin t5 = 0``, where axes 4 and 6 align).
``t4`` turns the known ``Rx(al4) Rz(t5) Rx(al5) e_z`` onto ``m``, and ``t6`` is what is left.

J4 and J6 are returned in a window of one turn inside their limits (centred on the
limits' middle), J5 on its branch's side; a value the limits do not hold is returned
all the same, for the caller's range check to flag.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .robot import Robot

__all__ = ["BRANCHES", "SphericalWrist", "spherical_wrist", "has_spherical_wrist", "rotations_z"]

#: the wrist's branch names, by the side of the singularity ``sin(theta_5) = 0``
BRANCHES = {"wrist+": 1, "wrist-": -1}

#: link lengths below this [m] count as zero (DH identification leaves ~1e-9 m residue)
_ZERO_M = 1e-9


def _wrist_problem(robot: Robot) -> str:
    """Why ``robot`` has no spherical wrist ("" when it has one)."""
    if robot.n_joints != 6:
        return f"it has {robot.n_joints} joints, not 6"
    if np.any(robot.prismatic[3:]):
        return "a joint among J4-J6 is prismatic"
    if abs(robot.a[3]) > _ZERO_M or abs(robot.a[4]) > _ZERO_M or abs(robot.d[4]) > _ZERO_M:
        return (f"the axes of J4-J6 do not meet in one point (a4 = {robot.a[3]:.3g} m, "
                f"a5 = {robot.a[4]:.3g} m, d5 = {robot.d[4]:.3g} m; all must be 0)")
    if min(abs(np.sin(robot.alpha[3])), abs(np.sin(robot.alpha[4]))) < 1e-6:
        return "two of the axes of J4-J6 are parallel (alpha4 or alpha5 is 0 or pi)"
    return ""


def has_spherical_wrist(robot: Robot) -> bool:
    return not _wrist_problem(robot)


def _rx(alpha):
    c, s = np.cos(alpha), np.sin(alpha)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rotations_z(theta):
    """(N, 3, 3) rotations about z by the angles ``theta`` (N,)."""
    c, s = np.cos(theta), np.sin(theta)
    r = np.zeros((theta.size, 3, 3))
    r[:, 0, 0], r[:, 0, 1], r[:, 1, 0], r[:, 1, 1], r[:, 2, 2] = c, -s, s, c, 1.0
    return r


def _window(lo: float, hi: float) -> tuple[float, float]:
    """One turn of a joint's values inside its limits, centred on their middle."""
    mid = 0.5 * (lo + hi)
    return max(lo, mid - np.pi), min(hi, mid + np.pi)


@dataclass(frozen=True)
class SphericalWrist:
    """The closed-form wrist of one robot (build it with :func:`spherical_wrist`)."""

    robot: Robot
    #: the wrist centre in the tool frame [m]: ``p_c = p + R @ centre_in_tool``
    centre_in_tool: np.ndarray

    def centre(self, poses) -> np.ndarray:
        """Wrist centres (N, 3) [m] of tool poses (N, 4, 4)."""
        poses = np.asarray(poses, dtype=float)
        return poses[:, :3, 3] + poses[:, :3, :3] @ self.centre_in_tool

    def centre_of_joints(self, q_arm) -> np.ndarray:
        """Wrist centres (N, 3) [m] for J1-J3 values (N, 3) (the wrist joints at 0)."""
        q = np.zeros((len(q_arm), 4))
        q[:, :3] = q_arm
        return self.robot.frames(q, upto=4)[:, 4, :3, 3]

    def centre_jacobian(self, q_arm) -> tuple[np.ndarray, np.ndarray]:
        """Wrist centres (N, 3) and their Jacobian (N, 3, 3) in J1-J3."""
        q = np.zeros((len(q_arm), 4))
        q[:, :3] = q_arm
        f = self.robot.frames(q, upto=4)
        pc = f[:, 4, :3, 3]
        jac = np.empty((len(q), 3, 3))
        for k in range(3):
            z = f[:, k, :3, 2]
            jac[:, :, k] = z if self.robot.prismatic[k] else np.cross(z, pc - f[:, k, :3, 3])
        return pc, jac

    def ranges(self, branch: str) -> np.ndarray:
        """(3, 2) ranges of J4-J6 that the closed form returns on ``branch``."""
        rb = self.robot
        sign = _branch_sign(branch)
        j4 = _window(*rb.limits[3])
        j6 = _window(*rb.limits[5])
        # theta5 in [0, pi] (wrist+) or [-pi, 0] (wrist-), as joint values, inside the limits
        t5 = (0.0, np.pi) if sign > 0 else (-np.pi, 0.0)
        lo = max(rb.limits[4, 0], t5[0] - rb.theta_offset[4])
        hi = min(rb.limits[4, 1], t5[1] - rb.theta_offset[4])
        if not lo < hi:
            raise InputError(f"{rb.name}: J5's limits {rb.limits[4].tolist()} hold no value "
                             f"on the {branch} side of the wrist singularity")
        return np.array([j4, (lo, hi), j6])

    def solve(self, q_arm, rotations, branch: str) -> tuple[np.ndarray, np.ndarray]:
        """J4-J6 (N, 3) that give the tool ``rotations`` (N, 3, 3) after J1-J3 ``q_arm``.

        Parameters
        ----------
        q_arm : (N, 3) J1-J3 [rad].
        rotations : (N, 3, 3) the asked tool orientations, base frame.
        branch : ``"wrist+"`` or ``"wrist-"``.

        Returns
        -------
        q_wrist : (N, 3) [rad]; NaN where the wrist cannot make the orientation (a wrist
            whose axes are not orthogonal reaches only some).
        singular : (N,) bool, the wrist within 1e-6 rad of ``sin(theta_5) = 0``, where
            only ``t4 + t6`` (or ``t4 - t6``) is fixed: J4 is then kept at 0.
        """
        rb = self.robot
        sign = _branch_sign(branch)
        r03 = rb.frames(np.asarray(q_arm, dtype=float), upto=3)[:, 3, :3, :3]
        rot = np.asarray(rotations, dtype=float) @ rb.tool_rotation.T
        m = np.einsum("nji,njk->nik", r03, rot) @ _rx(rb.alpha[5]).T
        al4, al5 = rb.alpha[3], rb.alpha[4]
        mz = m[:, :, 2]
        cos5 = (np.cos(al4) * np.cos(al5) - mz[:, 2]) / (np.sin(al4) * np.sin(al5))
        reach = np.abs(cos5) <= 1.0 + 1e-9
        if abs(np.cos(al4)) < 1e-12 and abs(np.cos(al5)) < 1e-12:
            # orthogonal wrist: |sin t5| = |m_xy| too, and atan2 keeps every digit near
            # the singularity, where arccos loses half of them
            t5 = np.arctan2(sign * np.hypot(mz[:, 0], mz[:, 1]), cos5)
        else:
            t5 = sign * np.arccos(np.clip(cos5, -1.0, 1.0))
        # w = Rx(al4) Rz(t5) Rx(al5) e_z: where Rz(t4) must take it
        wx = np.sin(t5) * np.sin(al5)
        wy = -np.cos(al4) * np.cos(t5) * np.sin(al5) - np.sin(al4) * np.cos(al5)
        singular = np.hypot(wx, wy) < 1e-6
        t4 = np.where(singular, rb.theta_offset[3],
                      np.arctan2(mz[:, 1], mz[:, 0]) - np.arctan2(wy, wx))
        first = rotations_z(t4) @ _rx(al4) @ rotations_z(t5) @ _rx(al5)
        rest = np.einsum("nji,njk->nik", first, m)
        t6 = np.arctan2(rest[:, 1, 0], rest[:, 0, 0])
        qw = np.column_stack([t4, t5, t6]) - rb.theta_offset[3:]
        win = self.ranges(branch)
        for k in (0, 2):
            qw[:, k] = win[k, 0] + np.mod(qw[:, k] - win[k, 0], 2 * np.pi)
        qw[~reach] = np.nan
        return qw, singular


def _branch_sign(branch: str) -> int:
    if branch not in BRANCHES:
        raise InputError(f"unknown wrist branch {branch!r}; choose from {', '.join(BRANCHES)}")
    return BRANCHES[branch]


def spherical_wrist(robot: Robot) -> SphericalWrist:
    """The robot's closed-form wrist; :class:`InputError` saying why when it has none."""
    why = _wrist_problem(robot)
    if why:
        raise InputError(f"{robot.name} has no spherical wrist: {why}")
    q = np.zeros((1, 6))
    f = robot.frames(q)[0]
    tool = f[-1]
    centre = tool[:3, :3].T @ (f[4, :3, 3] - tool[:3, 3])
    return SphericalWrist(robot, centre)
