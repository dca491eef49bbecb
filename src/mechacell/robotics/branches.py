"""Configuration branches of a 6-axis arm with a spherical wrist: shoulder, elbow, wrist.

One tool pose has up to eight joint solutions, two per branch choice, and a learned
model must learn one: a data set that mixes branches asks a network for a map with two
values (on the IRB140's thesis ranges 27 % of the configurations put the wrist centre
behind the J1 axis). Each branch is the side of one singularity, read off the joints:

- **shoulder** ``front`` / ``back``: the wrist centre's coordinate along frame 1's x axis
  (measured from the J1 axis) is positive / negative; it changes sign where the wrist
  centre crosses the J1 axis (the shoulder singularity);
- **elbow** ``elbow+`` / ``elbow-``: the sign of ``det J_c`` (the wrist centre's Jacobian
  in J1-J3) times the shoulder's sign; it changes where the arm stretches or folds flat
  (the elbow singularity);
- **wrist** ``wrist+`` / ``wrist-``: the sign of ``sin(theta_5)``
  (:mod:`mechacell.robotics.wrist`).

A branch is written ``front,elbow+,wrist+``; any part may be left out.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .wrist import BRANCHES as WRIST
from .wrist import SphericalWrist

__all__ = ["SHOULDER", "ELBOW", "WRIST", "parse_branch", "branch_text", "arm_signs"]

SHOULDER = {"front": 1, "back": -1}
ELBOW = {"elbow+": 1, "elbow-": -1}
_PARTS = {"shoulder": SHOULDER, "elbow": ELBOW, "wrist": WRIST}


def parse_branch(text: str) -> dict[str, int]:
    """``"front,elbow+,wrist-"`` -> ``{"shoulder": 1, "elbow": 1, "wrist": -1}`` (parts
    may be left out; each at most once)."""
    out: dict[str, int] = {}
    names = [t.strip() for t in str(text).split(",") if t.strip()]
    if not names:
        raise InputError("a branch names at least one of shoulder (front|back), elbow "
                         "(elbow+|elbow-), wrist (wrist+|wrist-)")
    for name in names:
        part = next((p for p, table in _PARTS.items() if name in table), None)
        if part is None:
            known = ", ".join(n for table in _PARTS.values() for n in table)
            raise InputError(f"unknown branch {name!r}; the branches are {known}")
        if part in out:
            raise InputError(f"branch {text!r} names the {part} twice")
        out[part] = _PARTS[part][name]
    return out


def branch_text(signs: dict[str, int]) -> str:
    """The inverse of :func:`parse_branch`, in shoulder, elbow, wrist order."""
    return ",".join(next(n for n, s in _PARTS[p].items() if s == signs[p])
                    for p in _PARTS if p in signs)


def arm_signs(wrist: SphericalWrist, q_arm) -> tuple[np.ndarray, np.ndarray]:
    """Shoulder and elbow signs (N,) of J1-J3 values (N, 3); 0 on a singularity."""
    q_arm = np.atleast_2d(np.asarray(q_arm, dtype=float))
    f = wrist.robot.frames(q_arm, upto=1)
    pc, jac = wrist.centre_jacobian(q_arm)
    shoulder = np.sign(np.einsum("ni,ni->n", pc - f[:, 0, :3, 3], f[:, 1, :3, 0]))
    elbow = np.sign(np.linalg.det(jac)) * shoulder
    return shoulder, elbow
