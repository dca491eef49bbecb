"""Tool-axis freedom for milling: a spindle is symmetric about its axis, so a 5-axis tool
pose (position and axis direction) leaves a 6-axis arm one free angle, the turn ``psi``
about the tool's z axis. The choice keeps the arm away from its joint limits and its
singularities.

Every pose is tried at ``n_angles`` turns ``R Rz(psi)`` through the model (refined where
asked; where the model reaches none of a pose's turns, the numeric stage of
:func:`~mechacell.ik.refine.solve_poses` tries them all); among the answers that are
``ok`` and clear of every joint limit by ``clearance`` of its range, the one of largest
manipulability ``|det J|`` (Yoshikawa's measure of the 6x6 geometric Jacobian, m^3 rad^3:
zero at a singularity) is taken; where none is clear, the one farthest from its nearest
limit. A pose with no ``ok`` turn at
all keeps the asked orientation's answer, flagged with why.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError, require_int
from ..robotics.robot import Robot
from ..robotics.wrist import rotations_z
from .refine import Solutions, solve_poses

__all__ = ["ToolAxisChoice", "TurnCandidates", "solve_tool_axis_free", "turn_candidates",
           "limit_margin", "manipulability"]


@dataclass(frozen=True)
class ToolAxisChoice:
    """The chosen turn per pose, its solutions and why it was chosen."""

    solutions: Solutions
    angle: np.ndarray           # (N,) [rad], the turn about the tool z from the asked pose
    manipulability: np.ndarray  # (N,) |det J| at the chosen joints
    limit_margin: np.ndarray    # (N,) the nearest joint limit, as a share of its range


def manipulability(robot: Robot, q) -> np.ndarray:
    """Yoshikawa's ``sqrt(det(J J^T))`` of the geometric Jacobian (N,) at joints (N, n)."""
    jac = robot.jacobian(q)
    return np.sqrt(np.abs(np.linalg.det(np.einsum("nij,nkj->nik", jac, jac))))


def limit_margin(robot: Robot, q) -> np.ndarray:
    """(N,) the distance to the nearest joint limit, as a share of that joint's range
    (0.5: every joint mid-range; 0 or below: on or past a limit)."""
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]
    return np.min(np.minimum(q - lo, hi - q) / (hi - lo), axis=1)


@dataclass(frozen=True)
class TurnCandidates:
    """Every pose tried at ``n_angles`` turns about its tool axis: the solutions (pose-major,
    N * K rows) and, per pose and turn (N, K), whether it is ``ok``, its manipulability
    and its joint-limit margin."""

    psi: np.ndarray            # (K,) [rad]
    solutions: Solutions       # N * K rows
    ok: np.ndarray
    manipulability: np.ndarray
    limit_margin: np.ndarray
    clearance: float

    @property
    def spacing(self) -> float:
        """The step between tried turns [rad]."""
        return 2 * np.pi / len(self.psi)

    @property
    def clear(self) -> np.ndarray:
        return self.ok & (self.limit_margin >= self.clearance)

    def score(self, short_penalty: float) -> np.ndarray:
        """(N, K) log-manipulability of the ``ok`` turns, less ``short_penalty`` plus the
        shortfall (as a share of the range, times 1000) where a turn is short of the
        clearance; -inf where a turn is no answer."""
        log_m = np.log(np.maximum(self.manipulability, 1e-300))
        short = short_penalty + 1000 * np.maximum(self.clearance - self.limit_margin, 0)
        return np.where(self.ok, np.where(self.clear, log_m, log_m - short), -np.inf)

    def take(self, pick) -> ToolAxisChoice:
        """The answers at the turn index ``pick`` (N,) of each pose."""
        n, k = self.ok.shape
        rows = np.arange(n) * k + pick
        chosen = self.solutions.take(rows)
        at = (np.arange(n), pick)
        return ToolAxisChoice(chosen, self.psi[pick], self.manipulability[at],
                              self.limit_margin[at])


def turn_candidates(model, robot: Robot, poses, *, n_angles: int = 180,
                    clearance: float = 0.05, **solve) -> TurnCandidates:
    """Every pose of ``poses`` (N, 4, 4) solved at ``n_angles`` turns ``R Rz(psi)``
    (arguments as :func:`solve_tool_axis_free`)."""
    n_angles = require_int("n_angles", n_angles, low=4)
    if robot.held:
        held = ", ".join(f"J{j + 1}" for j in robot.held)
        raise InputError(f"the tool-axis freedom needs a model of every joint; this one "
                         f"holds {held}: train one on all its joints")
    poses = np.asarray(poses, dtype=float)
    n = poses.shape[0]
    psi = np.arange(n_angles) * (2 * np.pi / n_angles)
    turn = rotations_z(psi)
    tried = np.repeat(poses, n_angles, axis=0)
    tried[:, :3, :3] = np.einsum("nij,njk->nik", tried[:, :3, :3], np.tile(turn, (n, 1, 1)))
    numeric = solve.pop("numeric", True)
    sol = solve_poses(model, robot, tried, **solve, numeric=False)
    if numeric and solve.get("refine", False):
        # a turn is one sample of many: the costly multi-start stage runs only for the
        # poses whose every turn the model missed (a turn it misses where another is
        # reached is a candidate the search can do without)
        missed = np.flatnonzero(~sol.ok.reshape(n, n_angles).any(axis=1))
        if missed.size:
            rows = (missed[:, None] * n_angles + np.arange(n_angles)).ravel()
            sol = sol.put(rows, solve_poses(model, robot, tried[rows], **solve))
    q_all = robot.full_joints(np.where(np.isfinite(sol.q), sol.q, 0.0))
    return TurnCandidates(psi, sol, sol.ok.reshape(n, n_angles),
                          manipulability(robot, q_all).reshape(n, n_angles),
                          limit_margin(robot, q_all).reshape(n, n_angles), clearance)


def solve_tool_axis_free(model, robot: Robot, poses, *, n_angles: int = 180,
                         clearance: float = 0.05, **solve) -> ToolAxisChoice:
    """IK for 5-axis tool poses: the asked position and tool z axis, the turn free.

    Parameters
    ----------
    model, robot : a trained model of a robot that learns every joint, and that robot.
    poses : (N, 4, 4) tool poses; only their position and z axis are binding.
    n_angles : turns tried per pose, evenly over one turn (>= 4).
    clearance : share of each joint's range an answer must keep from its limits to be
        judged by manipulability alone.
    **solve : passed to :func:`~mechacell.ik.refine.solve_poses` (``refine``, tolerances,
        ``branch``).

    Returns
    -------
    ToolAxisChoice
    """
    c = turn_candidates(model, robot, poses, n_angles=n_angles, clearance=clearance,
                        **solve)
    score = np.where(c.clear, c.manipulability, -np.inf)
    fallback = np.where(c.ok, c.limit_margin, -np.inf)
    pick = np.where(c.clear.any(axis=1), np.argmax(score, axis=1),
                    np.argmax(fallback, axis=1))
    return c.take(np.where(c.ok.any(axis=1), pick, 0))
