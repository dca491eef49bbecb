"""Learned guess, then a few damped Gauss-Newton steps on the FK, then for what the model
missed a numeric solver, with a residual check.

The learned model is the fast first guess; a pose it does not reach (outside its
workspace, off by more than the tolerance, past a limit) goes to the arm's closed form
where it has one (parallel J2-J4: the UR family), then to multi-start damped least
squares from its guess, the nearest of a table of FK samples and random joints, within
the model's ranges and on its branch (on any branch when none is asked). So the success
rate is the numeric solver's, at the model's speed on the poses it gets right; ``stage``
says which answered.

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

from ..robotics.closed_form import SOLUTIONS, ParallelAxesIK
from ..robotics.ik_numeric import solve_ik
from ..robotics.robot import Robot, pose_features, rotation_angles, toward
from .base import IKModel
from .newton import ORIENTATION_LENGTH_M

__all__ = ["Solutions", "solve_poses", "ORIENTATION_LENGTH_M", "NUMERIC_RESTARTS", "LIMIT_SLACK"]


#: the numeric stage's restarts after the learned guess (the table's nearest FK samples,
#: then random joints; and for the few still unsolved, 16 more that are never given up).
#: Measured on 1000 random poses within the limits (before the starts ran side by side):
#: the UR5 (±2π) 1000 of 1000 from 16; the Panda (7 joints, narrow limits) 998 at 16,
#: 999 at 32, 1000 at 64
NUMERIC_RESTARTS = 64
#: an answer this far past a range (a share of its span) is put back on the limit and
#: checked again through the FK; farther, it is no answer
LIMIT_SLACK = 1e-3


@dataclass(frozen=True)
class Solutions:
    q: np.ndarray                 # (N, n_learn) learned joints [rad]
    position_error: np.ndarray    # (N,) [m], through the robot's FK
    ok: np.ndarray                # (N,) bool
    reason: list                  # why a pose is not ok ("" when ok)
    #: (N,) [rad], the angle between the asked and the reached tool orientation
    orientation_error: np.ndarray | None = None
    #: (N,) which stage answered: "learned" (the model, refined), "analytic" (the arm's
    #: closed form, where the model missed), "numeric" (the multi-start solver, where
    #: those missed), "" (no answer)
    stage: tuple = ()

    def take(self, rows) -> Solutions:
        """The answers at ``rows``."""
        rows = np.asarray(rows)
        return Solutions(self.q[rows], self.position_error[rows], self.ok[rows],
                         [self.reason[i] for i in rows],
                         None if self.orientation_error is None else self.orientation_error[rows],
                         tuple(self.stage[i] for i in rows) if self.stage else ())

    def put(self, rows, other: Solutions) -> Solutions:
        """These answers with those at ``rows`` replaced by ``other``'s (in order)."""
        rows = np.asarray(rows)
        q, err, ok = self.q.copy(), self.position_error.copy(), self.ok.copy()
        q[rows], err[rows], ok[rows] = other.q, other.position_error, other.ok
        reason, stage = list(self.reason), list(self.stage)
        ori = None
        if self.orientation_error is not None:
            ori = self.orientation_error.copy()
            ori[rows] = other.orientation_error
        for i, r in enumerate(rows):
            reason[r] = other.reason[i]
            if stage:
                stage[r] = other.stage[i]
        return Solutions(q, err, ok, reason, ori, tuple(stage))


def _onto_ranges(q, ranges):
    """``q`` with overshoots within :data:`LIMIT_SLACK` of a span put on the limit, and
    (N,) whether every joint then lies within its range (limits are hard)."""
    lo, hi = ranges[:, 0], ranges[:, 1]
    slack = LIMIT_SLACK * (hi - lo)
    near = (q >= lo - slack) & (q <= hi + slack)
    q = np.where(near, np.clip(q, lo, hi), q)
    inside = np.all((q >= lo) & (q <= hi), axis=1)
    return q, inside


def _numeric_stage(model: IKModel, robot: Robot, poses, q, rows, ranges, tol, tol_rad,
                   restarts, any_branch: bool = False) -> dict:
    """Joints for the poses ``rows`` the model missed, within ``ranges``: the closed form
    where the arm has one (:class:`~mechacell.robotics.closed_form.ParallelAxesIK`, the
    candidate nearest the model's guess), then damped least squares from the model's
    guess, the nearest of a table of FK samples and random joints
    (:func:`~mechacell.robotics.ik_numeric.solve_ik`). An answer off the model's branch
    is no answer unless ``any_branch``. {stage: (rows solved, their joints)}."""
    found = {}
    closed = ParallelAxesIK.of(robot)
    if closed is not None and rows.size:
        hit, got = _closed_form(closed, model, robot, poses[rows], q[rows], ranges, tol,
                                tol_rad, any_branch)
        found["analytic"] = (rows[hit], got[hit])
        rows = rows[~hit]
    if rows.size:
        res = solve_ik(robot, poses[rows], joints=robot.learn, q0=q[rows], bounds=ranges,
                       tol=tol, rot_tol=tol_rad, restarts=restarts)
        got = res.q[:, list(robot.learn)]
        solved = res.success & (any_branch | model.on_branch(got))
        found["numeric"] = (rows[solved], got[solved])
    return found


def _closed_form(closed: ParallelAxesIK, model: IKModel, robot: Robot, poses, guess, ranges,
                 tol, tol_rad, any_branch):
    """(N,) whether a closed-form candidate reaches each pose within ``ranges`` (and on
    the model's branch unless ``any_branch``), and (N, 6) the one nearest ``guess``, its
    turns shifted toward it."""
    n = poses.shape[0]
    flat = closed.solve(poses).reshape(n * SOLUTIONS, -1)
    near = np.repeat(np.nan_to_num(guess), SOLUTIONS, axis=0)
    finite = np.all(np.isfinite(flat), axis=1)
    flat = toward(robot, np.where(finite[:, None], flat, 0.0), near)
    reached = robot.fk(flat)
    asked = np.repeat(poses, SOLUTIONS, axis=0)
    good = (finite & (np.linalg.norm(reached[:, :3, 3] - asked[:, :3, 3], axis=1) <= tol)
            & (rotation_angles(reached, asked) <= tol_rad)
            & np.all((flat >= ranges[:, 0]) & (flat <= ranges[:, 1]), axis=1)
            & (any_branch | model.on_branch(flat)))
    dist = np.where(good, np.linalg.norm(flat - near, axis=1), np.inf).reshape(n, SOLUTIONS)
    pick = np.argmin(dist, axis=1)
    rows = np.arange(n)
    return np.isfinite(dist[rows, pick]), flat.reshape(n, SOLUTIONS, -1)[rows, pick]


def solve_poses(model: IKModel, robot: Robot, poses, *, refine: bool = False, steps: int = 5,
                tol: float = 1e-6, damping: float = 1e-9, workspace_margin: float = 0.02,
                unrefined_tol: float = 1e-3, tol_rad: float = np.deg2rad(0.01),
                unrefined_tol_rad: float = np.deg2rad(1.0),
                branch: str | None = None, numeric: bool = True,
                restarts: int = NUMERIC_RESTARTS) -> Solutions:
    """IK for poses (N, 4, 4): the model's guess, optionally refined, and where that
    misses, a numeric solver.

    Parameters
    ----------
    model : a trained IK model.
    robot : its robot.
    poses : the asked tool poses (N, 4, 4), base frame, m.
    refine : Gauss-Newton on the FK from the guess, then (with ``numeric``) the numeric
        stage for every pose still not reached.
    steps, damping : the refinement's iterations and Levenberg damping.
    tol, tol_rad : position [m] and orientation [rad] tolerances of ``ok`` after
        refinement; ``unrefined_tol``, ``unrefined_tol_rad`` without it.
    workspace_margin : share of each feature's training span a pose may lie outside.
    branch : the wrist branch (wrist scheme only). Without it the model's branch is
        tried first, and with ``refine`` and ``numeric`` a pose it cannot reach is solved
        on any branch within the robot's ranges (``model.branches_at`` names it).
    numeric : with ``refine``, solve what the model misses by the arm's closed form where
        it has one, then multi-start damped least squares, within the model's ranges and
        on its branch (``stage`` says which).
    restarts : the numeric stage's starts after the model's guess.

    Returns
    -------
    Solutions
        ``ok`` only where the joints lie within the ranges (an overshoot of at most
        :data:`LIMIT_SLACK` of a span is put on the limit and checked again) and reach
        the pose through the FK.
    """
    poses = np.asarray(poses, dtype=float)
    x = pose_features(poses)
    if branch is not None:
        model.branch_of(branch)               # a model of one branch refuses another
    q, outside = model.solve_features(x, poses, robot, workspace_margin,
                                      steps if refine else 0, damping, branch)
    ranges = model.joint_ranges(robot, branch)
    limit, limit_rad = (tol, tol_rad) if refine else (unrefined_tol, unrefined_tol_rad)
    stage = np.full(q.shape[0], "learned", dtype=object)
    check = _Check(robot, poses, ranges, limit, limit_rad)
    q, err, ori, inside, finite, ok = check(q, outside)
    if refine and numeric and not ok.all():
        found = _numeric_stage(model, robot, poses, q, np.flatnonzero(~ok), ranges,
                               tol, tol_rad, restarts, any_branch=branch is None)
        if any(rows.size for rows, _ in found.values()):
            q, outside = q.copy(), outside.copy()
            for name, (rows, got) in found.items():
                # the numeric stage needs no learned workspace
                q[rows], stage[rows], outside[rows] = got, name, False
            q, err, ori, inside, finite, ok = check(q, outside)
    wide = robot.learn_ranges
    if refine and numeric and branch is None and not ok.all() and not np.array_equal(wide,
                                                                                   ranges):
        # no branch asked: a pose the model's branch cannot reach is solved on any other
        # the robot's ranges allow (the wrist scheme's model holds one shoulder, elbow
        # and wrist side; a solver answers every reachable pose)
        found = _numeric_stage(model, robot, poses, q, np.flatnonzero(~ok), wide, tol,
                               tol_rad, restarts, any_branch=True)
        outside = outside.copy()
        for name, (rows, got) in found.items():
            if rows.size:
                part = _Check(robot, poses[rows], wide, limit, limit_rad)(
                    got, np.zeros(rows.size, dtype=bool))
                for whole, new in zip((q, err, ori, inside, finite, ok), part, strict=True):
                    whole[rows] = new
                stage[rows], outside[rows] = name, False
    held = ", ".join(f"J{j + 1}" for j in robot.held)
    reason = []
    for i in range(q.shape[0]):
        if ok[i]:
            reason.append("")
        elif outside[i]:
            reason.append("pose outside the learned workspace")
        elif not finite[i] or not inside[i]:
            reason.append("joints outside the learned ranges")
        elif err[i] > limit:
            reason.append(f"did not converge ({err[i] * 1e3:.3g} mm)")
        elif held:
            reason.append(f"orientation not reached ({np.rad2deg(ori[i]):.3g} deg): the "
                          f"model holds {held}, so only their fixed orientation is reachable")
        else:
            reason.append(f"orientation not reached ({np.rad2deg(ori[i]):.3g} deg)")
    stage[~ok] = ""
    return Solutions(q, err, ok, reason, ori, tuple(stage))


@dataclass(frozen=True)
class _Check:
    """The answers put on their ranges and measured through the robot's FK, and which
    are ``ok``: inside the learned workspace (not ``outside``), within the ranges, finite,
    and reaching the pose within ``limit`` [m] and ``limit_rad``."""

    robot: Robot
    poses: np.ndarray
    ranges: np.ndarray
    limit: float
    limit_rad: float

    def __call__(self, q, outside):
        finite = np.all(np.isfinite(q), axis=1)
        # a non-finite row is NaN throughout, so it is never inside its ranges
        q, inside = _onto_ranges(np.where(finite[:, None], q, np.nan), self.ranges)
        reached = self.robot.fk(self.robot.full_joints(np.where(finite[:, None], q, 0.0)))
        err = np.where(finite, np.linalg.norm(self.poses[:, :3, 3] - reached[:, :3, 3],
                                              axis=1), np.inf)
        ori = np.where(finite, rotation_angles(self.poses, reached), np.inf)
        ok = ~outside & inside & (err <= self.limit) & (ori <= self.limit_rad)
        return q, err, ori, inside, finite, ok
