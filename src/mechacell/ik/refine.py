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

from ..errors import InputError
from ..robotics.ik_numeric import rotation_residual
from ..robotics.robot import Robot, pose_features, rotation_angles

__all__ = ["Solutions", "solve_poses", "ORIENTATION_LENGTH_M"]


#: the length that turns a rotation [rad] into a pose error [m] in the full-pose
#: refinement: 0.1 m, about a wrist-to-tool distance, weighs 0.01 deg like 17 um
ORIENTATION_LENGTH_M = 0.1


@dataclass(frozen=True)
class Solutions:
    q: np.ndarray                 # (N, n_learn) learned joints [rad]
    position_error: np.ndarray    # (N,) [m], through the robot's FK
    ok: np.ndarray                # (N,) bool
    reason: list                  # why a pose is not ok ("" when ok)
    #: (N,) [rad], the angle between the asked and the reached tool orientation
    orientation_error: np.ndarray | None = None


def _gauss_newton(robot: Robot, q, goal, steps: int, damping: float):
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


def solve_poses(model, robot: Robot, poses, *, refine: bool = False, steps: int = 5,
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
    if branch is not None and not hasattr(model, "branch"):
        raise InputError(f"--branch is for the wrist scheme; this {model.scheme} model has "
                         "one branch, that of its learned ranges")
    target = poses[:, :3, 3]
    if hasattr(model, "solve_features"):      # the wrist scheme: its arm's inputs once
        q, outside = model.solve_features(x, workspace_margin, steps if refine else 0,
                                          branch)
    else:
        outside = model.outside_workspace(x, workspace_margin)
        q = model.predict(x)
        if refine and (~outside).any():
            # a pose outside the learned workspace keeps its (flagged) guess
            inside = ~outside
            q[inside] = _gauss_newton(robot, q[inside], poses[inside], steps, damping)
    finite = np.all(np.isfinite(q), axis=1)
    reached = robot.fk(robot.full_joints(np.where(finite[:, None], q, 0.0)))
    err = np.where(finite, np.linalg.norm(target - reached[:, :3, 3], axis=1), np.inf)
    ori = np.where(finite, rotation_angles(poses, reached), np.inf)
    ranges = (model.joint_ranges(branch) if hasattr(model, "joint_ranges")
              else robot.learn_ranges)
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
