"""The answer nearest a joint vector (``ik solve --near``): for a path's next pose, the
branch and the turns of the joints the robot already stands at, rather than the model's
own branch."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..robotics.robot import Robot, toward
from .base import IKModel
from .refine import Solutions, solve_poses

__all__ = ["NearSolutions", "solve_near"]


@dataclass(frozen=True)
class NearSolutions:
    """Each pose's answer nearest the asked joints, among every branch of the model."""

    solutions: Solutions
    #: (N,) the branch each answer is on (the model's name for it; None: its only one)
    branch: tuple
    #: (N,) the answer's distance from the asked joints [rad, m for a sliding joint]
    #: (the Euclidean norm over the learned joints; inf where no branch answers)
    distance: np.ndarray


def solve_near(model: IKModel, robot: Robot, poses, near, **solve) -> NearSolutions:
    """For each pose (N, 4, 4), of the ``ok`` answers on every branch the model has (each
    by :func:`~mechacell.ik.refine.solve_poses` with ``solve``'s options), the one
    nearest the learned joints ``near`` (n_learn,) [rad; m for a sliding joint], its
    turns shifted toward them (:func:`toward`); where no branch answers, the model's own
    branch's answer and its reason."""
    near = np.asarray(near, dtype=float).ravel()
    if near.size != len(robot.learn) or not np.all(np.isfinite(near)):
        raise InputError(f"near must be {len(robot.learn)} finite joint values (the "
                         "learned joints)", parameter="near")
    if "branch" in solve:
        raise InputError("near chooses the branch; give one or the other", parameter="near")
    branches = model.branches()
    best, dist, which = None, None, None
    for br in branches:
        sol = solve_poses(model, robot, poses, branch=br, **solve)
        q = toward(robot, sol.q, near)
        d = np.where(sol.ok, np.linalg.norm(q - near, axis=1), np.inf)
        moved = Solutions(q, sol.position_error, sol.ok, sol.reason, sol.orientation_error,
                          sol.stage)
        if best is None:
            best, dist, which = moved, d, np.zeros(len(d), dtype=int)
            continue
        rows = np.flatnonzero(d < dist)
        if rows.size:
            best = best.put(rows, moved.take(rows))
            dist[rows], which[rows] = d[rows], branches.index(br)
    return NearSolutions(best, tuple(branches[i] for i in which), dist)
