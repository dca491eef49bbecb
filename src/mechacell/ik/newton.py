"""Damped Gauss-Newton on a robot's FK from a learned guess (the refinement every model
shares; the wrist scheme's arm has its own, on the wrist centre)."""

from __future__ import annotations

import numpy as np

from ..robotics.ik_numeric import rotation_residual
from ..robotics.robot import Robot

__all__ = ["gauss_newton", "ORIENTATION_LENGTH_M"]

#: the length that turns a rotation [rad] into a pose error [m] in the full-pose
#: refinement: 0.1 m, about a wrist-to-tool distance, weighs 0.01 deg like 17 um
ORIENTATION_LENGTH_M = 0.1


def gauss_newton(robot: Robot, q, goal, steps: int, damping: float):
    """Damped Gauss-Newton on the FK from the learned joints ``q``: the full pose when the
    robot learns every joint, else the position."""
    learn = list(robot.learn)
    full_pose = not robot.held
    for _ in range(steps):
        full = robot.full_joints(q)
        e = goal[:, :3, 3] - robot.position(full)
        jac = robot.jacobian(full)
        if full_pose:
            t = robot.fk(full)
            turn = rotation_residual(t[:, :3, :3], goal[:, :3, :3])
            e = np.concatenate([e, ORIENTATION_LENGTH_M * turn], axis=1)
            jac = np.concatenate([jac[:, :3, learn],
                                  ORIENTATION_LENGTH_M * jac[:, 3:, learn]], axis=1)
        else:
            jac = jac[:, :3, learn]
        jtj = np.einsum("nki,nkj->nij", jac, jac) + damping * np.eye(len(learn))
        q = q + np.linalg.solve(jtj, np.einsum("nki,nk->ni", jac, e)[:, :, None])[:, :, 0]
    return q
