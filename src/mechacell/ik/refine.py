"""Learned guess, then a few damped Gauss-Newton steps on the FK, with a residual check.

A pose outside the learned workspace (its features outside the training range), or one
whose refined position error stays above the tolerance, or whose joints leave the
learned ranges, is flagged ``ok = False`` — never returned as if it were right.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..robotics.robot import Robot, pose_features

__all__ = ["Solutions", "solve_poses"]


@dataclass(frozen=True)
class Solutions:
    q: np.ndarray                 # (N, n_learn) learned joints [rad]
    position_error: np.ndarray    # (N,) [m], through the robot's FK
    ok: np.ndarray                # (N,) bool
    reason: list                  # why a pose is not ok ("" when ok)


def solve_poses(model, robot: Robot, poses, *, refine: bool = False, steps: int = 5,
                tol: float = 1e-6, damping: float = 1e-9, workspace_margin: float = 0.02,
                unrefined_tol: float = 1e-3) -> Solutions:
    """IK for poses (N, 4, 4): the model's guess, optionally refined.

    ``tol`` [m] is the success threshold after refinement; without refinement a pose is
    ok when the guess lands within ``unrefined_tol`` [m].
    """
    poses = np.asarray(poses, dtype=float)
    x = pose_features(poses)
    lo, hi = model.x_scaler_.lo, model.x_scaler_.hi
    span = hi - lo
    outside = np.any((x < lo - workspace_margin * span) | (x > hi + workspace_margin * span),
                     axis=1)
    q = model.predict(x)
    learn = list(robot.learn)
    target = poses[:, :3, 3]
    if refine and (~outside).any():
        # a pose outside the learned workspace keeps its (flagged) guess
        inside = ~outside
        qi = q[inside]
        for _ in range(steps):
            full = robot.full_joints(qi)
            e = target[inside] - robot.position(full)
            jac = robot.jacobian(full)[:, :3, learn]
            jtj = np.einsum("nki,nkj->nij", jac, jac) + damping * np.eye(len(learn))
            qi = qi + np.linalg.solve(jtj, np.einsum("nki,nk->ni", jac, e)[:, :, None])[:, :, 0]
        q[inside] = qi
    err = np.linalg.norm(target - robot.position(robot.full_joints(q)), axis=1)
    rl, rh = robot.learn_ranges[:, 0], robot.learn_ranges[:, 1]
    rspan = rh - rl
    out_of_range = np.any((q < rl - 1e-3 * rspan) | (q > rh + 1e-3 * rspan), axis=1)
    limit = tol if refine else unrefined_tol
    ok = ~outside & ~out_of_range & (err <= limit) & np.all(np.isfinite(q), axis=1)
    reason = []
    for i in range(q.shape[0]):
        if ok[i]:
            reason.append("")
        elif outside[i]:
            reason.append("pose outside the learned workspace")
        elif out_of_range[i]:
            reason.append("joints outside the learned ranges")
        else:
            reason.append(f"did not converge ({err[i] * 1e3:.3g} mm)")
    return Solutions(q, err, ok, reason)
