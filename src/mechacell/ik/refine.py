"""Learned guess, then a few damped Gauss-Newton steps on the FK, with a residual check.

``ok`` means the returned joints reach the whole pose: the position within its
tolerance *and* the orientation within its own, both measured through the robot's FK.
A pose outside the learned workspace (its features outside the training range), one
whose joints leave the learned ranges, one whose position or orientation error stays
above its tolerance, is flagged ``ok = False`` with the reason — never returned as if it
were right. In particular a model that learns some joints with the others held (the
thesis's J1-J3, wrist fixed) reaches only the orientations the held wrist allows; any
other orientation is flagged, however well the position converges.

The refinement solves the full pose (position and orientation) when the model covers
every joint, and the position only when some joints are held (three joints cannot set
six pose coordinates; fitting both would miss the position to gain nothing).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..robotics.robot import Robot, pose_features, rotation_angles
from .base import IKModel
from .newton import ORIENTATION_LENGTH_M

__all__ = ["Solutions", "solve_poses", "ORIENTATION_LENGTH_M"]


@dataclass(frozen=True)
class Solutions:
    q: np.ndarray                 # (N, n_learn) learned joints [rad]
    position_error: np.ndarray    # (N,) [m], through the robot's FK
    ok: np.ndarray                # (N,) bool
    reason: list                  # why a pose is not ok ("" when ok)
    #: (N,) [rad], the angle between the asked and the reached tool orientation
    orientation_error: np.ndarray | None = None


def solve_poses(model: IKModel, robot: Robot, poses, *, refine: bool = False, steps: int = 5,
                tol: float = 1e-6, damping: float = 1e-9, workspace_margin: float = 0.02,
                unrefined_tol: float = 1e-3, tol_rad: float = np.deg2rad(0.01),
                unrefined_tol_rad: float = np.deg2rad(1.0),
                branch: str | None = None) -> Solutions:
    """IK for poses (N, 4, 4): the model's guess, optionally refined.

    Parameters
    ----------
    model : a trained IK model.
    robot : its robot.
    poses : the asked tool poses (N, 4, 4), base frame, m.
    refine : Gauss-Newton on the FK from the guess.
    steps, damping : the refinement's iterations and Levenberg damping.
    tol, tol_rad : position [m] and orientation [rad] tolerances of ``ok`` after
        refinement; ``unrefined_tol``, ``unrefined_tol_rad`` without it.
    workspace_margin : share of each feature's training span a pose may lie outside.
    branch : the wrist branch (wrist scheme only; default the model's).

    Returns
    -------
    Solutions
    """
    poses = np.asarray(poses, dtype=float)
    x = pose_features(poses)
    if branch is not None:
        model.branch_of(branch)               # a model of one branch refuses another
    target = poses[:, :3, 3]
    q, outside = model.solve_features(x, poses, robot, workspace_margin,
                                      steps if refine else 0, damping, branch)
    finite = np.all(np.isfinite(q), axis=1)
    reached = robot.fk(robot.full_joints(np.where(finite[:, None], q, 0.0)))
    err = np.where(finite, np.linalg.norm(target - reached[:, :3, 3], axis=1), np.inf)
    ori = np.where(finite, rotation_angles(poses, reached), np.inf)
    ranges = model.joint_ranges(robot, branch)
    rl, rh = ranges[:, 0], ranges[:, 1]
    rspan = rh - rl
    out_of_range = np.any((q < rl - 1e-3 * rspan) | (q > rh + 1e-3 * rspan), axis=1)
    limit, limit_rad = (tol, tol_rad) if refine else (unrefined_tol, unrefined_tol_rad)
    ok = ~outside & ~out_of_range & (err <= limit) & (ori <= limit_rad) & finite
    held = ", ".join(f"J{j + 1}" for j in robot.held)
    reason = []
    for i in range(q.shape[0]):
        if ok[i]:
            reason.append("")
        elif outside[i]:
            reason.append("pose outside the learned workspace")
        elif not finite[i] or out_of_range[i]:
            reason.append("joints outside the learned ranges")
        elif err[i] > limit:
            reason.append(f"did not converge ({err[i] * 1e3:.3g} mm)")
        elif held:
            reason.append(f"orientation not reached ({np.rad2deg(ori[i]):.3g} deg): the "
                          f"model holds {held}, so only their fixed orientation is reachable")
        else:
            reason.append(f"orientation not reached ({np.rad2deg(ori[i]):.3g} deg)")
    return Solutions(q, err, ok, reason, ori)
