"""Closed-form IK of six-joint arms whose J2, J3 and J4 axes are parallel and whose wrist
is offset (no spherical wrist): the Universal Robots family. Every pose has up to eight
solutions (shoulder, wrist, elbow), found without iteration.

The derivation is Hawkins's for the UR5/UR10 ("Analytic inverse kinematics for the
Universal Robots UR-5/UR-10 arms", 2013), written here on the standard-DH table as it
comes (a URDF's import gives other signs and theta offsets than UR's own table), so only
the structure is assumed:

- alpha1, alpha4, alpha5 = +-pi/2 and alpha2 = alpha3 = 0 (z1, z2, z3 parallel);
- a5 = 0 (the wrist's two offsets are lengths along z3 and z4: d4, d5);
- any d1..d6, a1..a4, a6, alpha6, base and tool.

With ``M`` the flange pose times the last link's constant part inverted (``M = T05
Rz(theta6)``; its origin is frame 5's, its z axis z5):

1. Every length from J2 on that is not along z1 is across it, so frame 5's origin lies
   at ``d2 + d3 + d4`` along z1 = sin(alpha1) (sin theta1, -cos theta1, 0): two theta1.
2. ``z5 . z1 = -sin(alpha4) sin(alpha5) cos(theta5)``: two theta5 per theta1.
3. z1 seen in M's frame gives theta6 (undefined where sin theta5 = 0: set to 0, the
   pose is then reached with any theta6 and J4 takes up the rest).
4. Frame 3's origin in frame 1 is a planar two-link reach (a2, a3): two theta3, then
   theta2, and theta4 from the planar chain's total angle.

Each candidate is checked by the caller through the FK; here a joint that no whole turn
brings within its limits makes the candidate NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .robot import Robot

__all__ = ["ParallelAxesIK", "SOLUTIONS"]

#: how near the structure's angles and lengths must be to their ideal [rad, m]
_EXACT = 1e-9
#: the eight branches: (shoulder, wrist, elbow) signs
SOLUTIONS = 8


def _a(theta, d, a, alpha):
    """(N, 4, 4) standard-DH link transforms for angles theta (N,)."""
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    t = np.zeros(theta.shape + (4, 4))
    t[..., 0, 0], t[..., 0, 1], t[..., 0, 2], t[..., 0, 3] = ct, -st * ca, st * sa, a * ct
    t[..., 1, 0], t[..., 1, 1], t[..., 1, 2], t[..., 1, 3] = st, ct * ca, -ct * sa, a * st
    t[..., 2, 1], t[..., 2, 2], t[..., 2, 3] = sa, ca, d
    t[..., 3, 3] = 1.0
    return t


def _inv(t):
    """Inverses of rigid transforms (..., 4, 4)."""
    out = np.zeros_like(t)
    rt = np.swapaxes(t[..., :3, :3], -1, -2)
    out[..., :3, :3] = rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", rt, t[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def _near(x, value):
    """Whether angle ``x`` equals ``value`` modulo a whole turn."""
    return abs(np.angle(np.exp(1j * (x - value)))) < _EXACT


@dataclass(frozen=True)
class ParallelAxesIK:
    """The closed form of :mod:`this module <mechacell.robotics.closed_form>` for
    ``robot``; build it with :meth:`of`, which says None for an arm of another shape."""

    robot: Robot

    @classmethod
    def of(cls, robot: Robot) -> ParallelAxesIK | None:
        """The closed form of ``robot`` if it has the structure (six revolute joints, all
        learned, the angles and lengths above), else None."""
        if robot.n_joints != 6 or np.any(robot.prismatic) or len(robot.learn) != 6:
            return None
        al, a = robot.alpha, robot.a
        across = [abs(abs(np.sin(al[k])) - 1.0) < _EXACT for k in (0, 3, 4)]
        parallel = _near(al[1], 0.0) and _near(al[2], 0.0)
        if not (all(across) and parallel and abs(a[4]) < _EXACT
                and abs(a[1]) > _EXACT and abs(a[2]) > _EXACT):
            return None
        return cls(robot)

    def solve(self, poses) -> np.ndarray:
        """(N, 8, 6) joint vectors reaching the tool poses (N, 4, 4) [m], NaN where a
        branch has no solution (out of reach, or a joint no turn brings within its
        limits). Unchecked: the caller measures each through the FK."""
        rb = self.robot
        poses = np.asarray(poses, dtype=float)
        n = poses.shape[0]
        tool = np.eye(4)
        tool[:3, :3], tool[:3, 3] = rb.tool_rotation, rb.tool
        d, a, al = rb.d, rb.a, rb.alpha
        last = _a(np.zeros(1), d[5], a[5], al[5])[0]          # A6 = Rz(theta6) @ last
        m = _inv(rb.base) @ poses @ _inv(tool) @ _inv(last)
        p5, z5 = m[:, :3, 3], m[:, :3, 2]
        s1, s4, s5 = np.sin(al[0]), np.sin(al[3]), np.sin(al[4])
        out = np.full((n, SOLUTIONS, 6), np.nan)
        reach = np.hypot(p5[:, 0], p5[:, 1])
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = (d[1] + d[2] + d[3]) / (s1 * reach)
            phi = np.arctan2(p5[:, 1], p5[:, 0])
            for i, t1 in enumerate((phi + np.arcsin(ratio), phi + np.pi - np.arcsin(ratio))):
                z1 = s1 * np.stack([np.sin(t1), -np.cos(t1), np.zeros(n)], axis=1)
                c5 = np.clip(-np.einsum("ni,ni->n", z5, z1) / (s4 * s5), -1.0, 1.0)
                c5 = np.where(np.abs(ratio) <= 1.0, c5, np.nan)
                for j, t5 in enumerate((np.arccos(c5), -np.arccos(c5))):
                    u = np.einsum("nji,nj->ni", m[:, :3, :3], z1)      # z1 in M's frame
                    wx = s4 * np.sin(t5)
                    singular = np.abs(wx) < 1e-12
                    t6 = np.where(singular, 0.0,
                                  np.arctan2(-u[:, 1] * np.sign(wx), u[:, 0] * np.sign(wx)))
                    t04 = (m @ _inv(_a(t6, 0.0, 0.0, 0.0))) @ _inv(_a(t5, d[4], a[4], al[4]))
                    t14 = _inv(_a(t1, d[0], a[0], al[0])) @ t04
                    p3 = t14[:, :3, 3] - d[3] * np.array([0.0, 0.0, 1.0]) - a[3] * t14[:, :3, 0]
                    c3 = ((p3[:, 0] ** 2 + p3[:, 1] ** 2 - a[1] ** 2 - a[2] ** 2)
                          / (2 * a[1] * a[2]))
                    c3 = np.where(np.abs(c3) <= 1.0 + 1e-12, np.clip(c3, -1.0, 1.0), np.nan)
                    for k, t3 in enumerate((np.arccos(c3), -np.arccos(c3))):
                        t2 = (np.arctan2(p3[:, 1], p3[:, 0])
                              - np.arctan2(a[2] * np.sin(t3), a[1] + a[2] * np.cos(t3)))
                        r = t14[:, :3, :3] @ _a(np.zeros(1), 0.0, 0.0, al[3])[0, :3, :3].T
                        t4 = np.arctan2(r[:, 1, 0], r[:, 0, 0]) - t2 - t3
                        theta = np.stack([t1, t2, t3, t4, t5, t6], axis=1)
                        out[:, 4 * i + 2 * j + k] = self._within_limits(theta)
        return out

    def _within_limits(self, theta):
        """Joint values of DH angles (N, 6): each the least value at or above its lower
        limit by whole turns; a row NaN where one lies above its upper limit (or has no
        angle)."""
        rb = self.robot
        lo, hi = rb.limits[:, 0], rb.limits[:, 1]
        q = lo + np.mod(theta - rb.theta_offset - lo, 2 * np.pi)
        q = np.where(q <= hi + 1e-12, np.minimum(q, hi), np.nan)
        q[~np.all(np.isfinite(q), axis=1)] = np.nan          # one joint missing: no answer
        return q
