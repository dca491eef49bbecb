"""IK along a path: answers that stay continuous from one pose to the next.

A model answers each pose on its own, and two things can then jump between neighbours
of a path although nothing in the path does:

- **A turn joint's window.** The closed-form wrist returns J4 and J6 in one turn centred
  on their limits' middle, so a path that turns J6 through that window's seam steps by
  2π there. Where the joint's limits hold more than one turn, the same pose is reached
  by the answer shifted by whole turns; :func:`unwrap_turns` takes, pose by pose, the
  shift nearest the previous answer that keeps the joint within its limits. Where the
  limits hold no such shift, the step stays and is reported: the arm must turn back
  there, the path cannot be followed continuously.
- **The free turn about a tool axis.** :func:`~mechacell.ik.tool_axis.solve_tool_axis_free`
  takes, per pose, the turn of largest manipulability; along a path that choice can hop
  from one side of the circle to the other between neighbours. :func:`solve_path`
  chooses the turns of the whole path at once (a shortest path through the candidate
  turns, Viterbi's recursion): from one pose to the next the turn moves by at most
  ``max_turn_step``, and among such sequences the one of largest summed score is taken
  (log-manipulability, with the same clearance rule as per pose). A path that cannot
  keep the step everywhere jumps where it must, as few times as possible, and says where.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError, require_positive
from ..robotics.robot import Robot, toward
from .metrics import cartesian_metrics
from .refine import Solutions, solve_poses
from .tool_axis import ToolAxisChoice, turn_candidates

__all__ = ["PathSolution", "solve_path", "unwrap_turns", "toward", "joint_steps", "tool_path",
           "tool_path_metrics"]

#: score lost by a turn that keeps the path but is short of the joint-limit clearance:
#: more than any manipulability ratio along a path can repay (e^50), plus the shortfall
SHORT_OF_CLEARANCE = 50.0
#: cost of a step larger than ``max_turn_step`` between neighbours: one jump outweighs
#: any score a path can collect, so the fewest jumps come first
JUMP = 1e9
#: cost of each tried-turn step between neighbours: it breaks the ties of a flat score
#: (a spindle along the flange, where the turn is J6 alone and leaves the manipulability
#: as it is) toward keeping the turn, and is small beside the log-manipulability's
#: changes from turn to turn where the turn moves the arm (0.01-0.1 per 2 deg on an
#: IRB140 with its spindle across the flange)
TURN_STEP = 1e-4


@dataclass(frozen=True)
class PathSolution:
    """The answers along a path, their continuity and (with the tool axis free) the
    chosen turns."""

    solutions: Solutions
    #: (N,) [rad] the largest joint change from the previous answered pose (0 first)
    step: np.ndarray
    #: indices of the poses where a turn joint could not be unwrapped within its limits
    turn_jumps: list
    #: the tool-axis choice along the path, or None when the orientation binds
    tool_axis: ToolAxisChoice | None = None
    #: indices where the free turn moved by more than ``max_turn_step``
    axis_jumps: list | None = None


def joint_steps(q) -> np.ndarray:
    """(N,) the largest joint change [rad] of each row of ``q`` from the previous row with
    finite joints (0 for the first and for rows without joints)."""
    q = np.asarray(q, dtype=float)
    out = np.zeros(len(q))
    rows = np.flatnonzero(np.all(np.isfinite(q), axis=1))
    if rows.size > 1:
        out[rows[1:]] = np.max(np.abs(np.diff(q[rows], axis=0)), axis=1)
    return out


def unwrap_turns(robot: Robot, q) -> tuple[np.ndarray, list]:
    """Shift each learned revolute joint by whole turns toward the previous pose's answer,
    where its limits allow (:func:`toward`).

    Parameters
    ----------
    robot : the robot; its limits bound every shift.
    q : (N, n_learn) joints [rad] of consecutive poses; rows with NaN are skipped.

    Returns
    -------
    q : the shifted joints.
    jumps : indices of poses where a joint still steps by more than half a turn from the
        previous answer (its limits hold no nearer copy).
    """
    q = np.array(q, dtype=float)
    turns = ~np.asarray(robot.prismatic)[list(robot.learn)]
    jumps = []
    last = None
    for i in range(len(q)):
        if not np.all(np.isfinite(q[i])):
            continue
        if last is not None:
            q[i] = toward(robot, q[i:i + 1], last)[0]
            if np.any(np.abs(q[i] - last)[turns] > np.pi):
                jumps.append(i)
        last = q[i]
    return q, jumps


def solve_path(model, robot: Robot, poses, *, tool_axis_free: bool = False,
               n_angles: int = 180, max_turn_step: float = np.deg2rad(6.0),
               clearance: float = 0.05, **solve) -> PathSolution:
    """IK of consecutive poses of one path, continuous from pose to pose.

    Parameters
    ----------
    model, robot : a trained model and its robot.
    poses : (N, 4, 4) tool poses in path order.
    tool_axis_free : only the position and the tool's z axis bind; the turns about it are
        chosen along the whole path (see the module's text).
    n_angles : turns tried per pose with ``tool_axis_free``.
    max_turn_step : the largest change of the free turn between neighbours [rad] that
        is not a jump.
    clearance : as in :func:`~mechacell.ik.tool_axis.solve_tool_axis_free`.
    **solve : passed to :func:`~mechacell.ik.refine.solve_poses`.

    Returns
    -------
    PathSolution
    """
    poses = np.asarray(poses, dtype=float)
    require_positive("max_turn_step", max_turn_step)
    if poses.ndim != 3 or len(poses) < 1:
        raise InputError("a path needs at least one pose")
    choice = axis_jumps = None
    if tool_axis_free:
        cand = turn_candidates(model, robot, poses, n_angles=n_angles,
                               clearance=clearance, **solve)
        pick, axis_jumps = viterbi(cand.score(SHORT_OF_CLEARANCE),
                                   max(1, int(np.floor(max_turn_step / cand.spacing
                                                       + 1e-9))))
        choice = cand.take(pick)
        sol = choice.solutions
    else:
        sol = solve_poses(model, robot, poses, **solve)
    q, turn_jumps = unwrap_turns(robot, sol.q)
    sol = replace(sol, q=q)
    if choice is not None:
        choice = replace(choice, solutions=sol)
    return PathSolution(sol, joint_steps(q), turn_jumps, choice, axis_jumps)


def viterbi(score: np.ndarray, window: int) -> tuple[np.ndarray, list]:
    """The candidate per pose (N,) maximising the summed ``score`` (N, K; -inf where a
    candidate is no answer) with circular index steps of at most ``window`` between
    neighbours, any larger step costing :data:`JUMP`; and where those jumps are.

    A pose with no answer at all breaks the path: the next pose starts afresh, and the
    pose itself takes candidate 0 (flagged by its solutions)."""
    n, k = score.shape
    window = min(int(window), k // 2)      # beyond half a turn every step is allowed
    cols = np.arange(k)
    values = np.full((n, k), -np.inf)
    back = np.full((n, k), -1, dtype=np.int64)
    broken = ~np.isfinite(score).any(axis=1)
    for i in range(n):
        if broken[i]:
            continue
        if i == 0 or broken[i - 1]:
            values[i] = score[i]
            continue
        prev = values[i - 1]
        best = np.full(k, -np.inf)
        arg = np.zeros(k, dtype=np.int64)
        for s in range(-window, window + 1):
            shifted = np.roll(prev, s) - TURN_STEP * abs(s)    # shifted[j] = prev[j - s]
            better = shifted > best
            best = np.where(better, shifted, best)
            arg = np.where(better, (cols - s) % k, arg)
        far = int(np.argmax(prev))
        take_jump = prev[far] - JUMP > best
        best = np.where(take_jump, prev[far] - JUMP, best)
        back[i] = np.where(take_jump, far, arg)
        values[i] = best + score[i]
    pick = np.zeros(n, dtype=np.int64)
    jumps = []
    for end in range(n):
        if broken[end] or (end + 1 < n and not broken[end + 1]):
            continue
        j = int(np.argmax(values[end]))
        i = end
        while True:
            pick[i] = j
            prev = int(back[i, j])
            if prev < 0:
                break
            d = abs(prev - j)
            if min(d, k - d) > window:
                jumps.append(i)
            j, i = prev, i - 1
    return pick, sorted(jumps)


def tool_path(robot: Robot, trajectory) -> np.ndarray:
    """A validation trajectory as a 5-axis tool path (N, 4, 4): its points, each with the
    tool orientation its reference joints reach at the path's middle point (one tool
    axis for the whole path, as a 3-axis pocket is milled; the turn about it is free)."""
    mid = robot.fk(robot.full_joints(trajectory.q[len(trajectory.q) // 2][None]))[0]
    poses = np.repeat(mid[None], len(trajectory.points), axis=0)
    poses[:, :3, 3] = trajectory.points
    return poses


def tool_path_metrics(model, robot: Robot, trajectory, *, n_angles: int = 72) -> dict:
    """The model alone (no refinement) along :func:`tool_path` of ``trajectory``, the turns
    chosen along the path: position errors through the FK (mm, over the answered points),
    the largest tool-axis error [deg], the largest joint step between neighbours [deg],
    and how many points have no answer within the unrefined tolerances."""

    poses = tool_path(robot, trajectory)
    along = solve_path(model, robot, poses, tool_axis_free=True, n_angles=n_angles)
    sol = along.solutions
    answered = np.all(np.isfinite(sol.q), axis=1)
    if not answered.any():
        return {"mae_mm": float("inf"), "mse_mm2": float("inf"), "rmse_mm": float("inf"),
                "maxe_mm": float("inf"), "axis_error_deg": float("inf"),
                "largest_joint_step_deg": 0.0, "not_ok": int(len(poses))}
    reached = robot.fk(robot.full_joints(sol.q[answered]))
    axis = np.einsum("ni,ni->n", reached[:, :3, 2], poses[answered, :3, 2])
    return cartesian_metrics(reached[:, :3, 3], poses[answered, :3, 3]) | {
        "axis_error_deg": float(np.rad2deg(np.arccos(np.clip(axis.min(), -1.0, 1.0)))),
        "largest_joint_step_deg": float(np.rad2deg(along.step.max())),
        "not_ok": int(np.sum(~sol.ok))}
