"""The four validation trajectories of the thesis (Section II §3.2, Figure 101).

Circle (160 points, radius 60 mm, Y-Z plane), spiral (320 points in X-Y, radius growing
while Z decreases), rectangle (290 points in X-Y) and S-shape (150 points in X-Y), each
at its nominal size and at -20 % / +20 % of its main parameter (the circle's, spiral's
and S-shape's radius, the rectangle's side). Features are 120-200 mm, as in the thesis.

They are placed in the outer region in front of the robot (the critical region the
thesis chose), at the farthest reach where every point of every size is reachable by the
learned joints within their ranges; the reference joints come from the numerical IK.
A robot file may tilt the paths (``[trajectories] tilt_deg = [rx, ry]``, the LR Mate's
paths vary in X, Y and Z).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .ik_numeric import solve_ik
from .robot import Robot

__all__ = ["PATHS", "SCALES", "Trajectory", "path_points", "validation_trajectories"]

PATHS = ("circle", "spiral", "rectangle", "s-shape")
SCALES = {"low": 0.8, "nominal": 1.0, "high": 1.2}
_NOMINAL = {"circle": 0.060, "spiral": 0.080, "rectangle": 0.160, "s-shape": 0.050}


@dataclass(frozen=True)
class Trajectory:
    """Points (N, 3) [m] of one path at one size, and their reference joints (N, n)."""

    name: str
    level: str
    points: np.ndarray
    q: np.ndarray

    @property
    def label(self) -> str:
        return f"{self.name} ({self.level})"


def path_points(kind: str, scale: float = 1.0) -> np.ndarray:
    """A path centred on the origin in its local frame, in metres."""
    if kind not in _NOMINAL:
        raise InputError(f"unknown trajectory {kind!r}; choose from {', '.join(PATHS)}")
    size = _NOMINAL[kind] * scale
    if kind == "circle":
        u = np.linspace(0, 2 * np.pi, 160, endpoint=False)
        return np.column_stack([np.zeros_like(u), size * np.cos(u), size * np.sin(u)])
    if kind == "spiral":
        u = np.linspace(0, 1, 320)
        r = size * (0.25 + 0.75 * u)
        ang = 3 * 2 * np.pi * u
        return np.column_stack([r * np.cos(ang), r * np.sin(ang), size * (0.5 - u)])
    if kind == "rectangle":
        w, h = size, 0.75 * size
        s = np.linspace(0, 2 * (w + h), 290, endpoint=False)
        pts = []
        for si in s:
            if si < w:
                pts.append((si - w / 2, -h / 2))
            elif si < w + h:
                pts.append((w / 2, si - w - h / 2))
            elif si < 2 * w + h:
                pts.append((w / 2 - (si - w - h), h / 2))
            else:
                pts.append((-w / 2, h / 2 - (si - 2 * w - h)))
        pts = np.array(pts)
        return np.column_stack([pts, np.zeros(len(pts))])
    u = np.linspace(0, 2 * np.pi, 150)
    # two half circles of radius `size`, joined: total length 4 * size
    first = u <= np.pi
    x = np.where(first, size * np.cos(u) + size, -size * np.cos(u - np.pi) - size)
    y = np.where(first, size * np.sin(u), -size * np.sin(u - np.pi))
    return np.column_stack([x, y, np.zeros_like(u)])


def _rotation(tilt_deg):
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("xy", tilt_deg, degrees=True).as_matrix()


def validation_trajectories(robot: Robot, *, tilt_deg=None, margin: float = 0.03,
                            center=None) -> list[Trajectory]:
    """The twelve trajectories (four paths x three sizes) with reference joints.

    Raises :class:`InputError` when no placement in front of the robot is reachable
    by the learned joints.
    """
    rot = _rotation(robot.trajectory_tilt if tilt_deg is None else tilt_deg)
    local = {(k, lv): path_points(k, s) @ rot.T for k in PATHS for lv, s in SCALES.items()}
    bounds = robot.learn_ranges.copy()
    span = bounds[:, 1] - bounds[:, 0]
    inner = np.column_stack([bounds[:, 0] + margin * span, bounds[:, 1] - margin * span])
    if center is None:
        center = _find_center(robot, local, inner)
    center = np.asarray(center, dtype=float)
    out = []
    for (kind, level), pts in local.items():
        p = pts + center
        res = solve_ik(robot, p, bounds=robot.learn_ranges)
        if not res.success.all():
            i = int(np.argmin(res.success))
            raise InputError(f"{kind} ({level}) point {i} at {np.round(p[i] * 1e3, 1)} mm is "
                             f"not reachable by the learned joints of {robot.name}")
        out.append(Trajectory(kind, level, p, res.q))
    return out


def _find_center(robot, local, inner):
    allpts = np.concatenate(list(local.values()))
    # candidates in front of the robot (J1 at the middle of its range), farthest first
    j1 = robot.learn_ranges[0].mean()
    g2 = np.linspace(inner[1, 0], inner[1, 1], 12)
    g3 = np.linspace(inner[2, 0], inner[2, 1], 12) if len(robot.learn) > 2 else [0.0]
    cands = []
    for a in g2:
        for b in g3:
            # joints past the third (a wrist that is learned too) at mid-range
            ql = np.r_[[j1, a, b][: len(robot.learn)], robot.learn_ranges[3:].mean(axis=1)]
            cands.append(robot.position(robot.full_joints(ql[None]))[0])
    cands = np.array(cands)
    reach = np.hypot(cands[:, 0], cands[:, 1])
    found = _first_reachable(robot, allpts, inner, cands[np.argsort(-reach)])
    if found is None and len(robot.learn) > 3:
        # the grid moves J2 and J3 only, the later joints at mid-range: a redundant arm
        # whose elbow is J4 (the iiwa, the Panda) then stands straight and reaches none.
        # Joints drawn over every learned range instead, J1 still in the middle, the
        # placements of middling reach first
        rng = np.random.default_rng(0)
        ql = rng.uniform(inner[:, 0], inner[:, 1], (_REDUNDANT_CANDIDATES, len(robot.learn)))
        ql[:, 0] = j1
        more = robot.position(robot.full_joints(ql))
        far = np.hypot(more[:, 0], more[:, 1])
        found = _first_reachable(robot, allpts, inner,
                                 more[np.argsort(np.abs(far - np.median(far)))])
    if found is None:
        raise InputError(f"no placement of the validation trajectories is reachable by the "
                         f"learned joints of {robot.name}")
    return found


#: placements drawn for an arm the J2-J3 grid finds none for
_REDUNDANT_CANDIDATES = 300


def _first_reachable(robot, allpts, inner, cands):
    """The first of the centres ``cands`` that puts every point within reach, or None."""
    coarse = allpts[::9]
    for c in cands:
        # a cheap look at a ninth of the points rejects most candidates
        if not solve_ik(robot, coarse + c, bounds=inner, restarts=0, max_iter=40).success.all():
            continue
        if solve_ik(robot, allpts + c, bounds=inner, restarts=2).success.all():
            return c
    return None
