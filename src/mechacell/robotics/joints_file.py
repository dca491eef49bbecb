"""Joint vectors in and poses out as CSV, many at once (``mechacell robot fk
--joints-file``).

A joints file has a header naming the columns ``q1``..``qn`` (any order, other columns
ignored), then one joint vector a row: radians, millimetres for a prismatic joint (the
units of the command line, DESIGN.md). A poses file has the columns
``x,y,z,qw,qx,qy,qz`` (mm, the unit quaternion scalar first), the ones ``ik solve
--poses`` reads, so the FK of a joints file is a poses file the IK answers.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.files import read_text
from .robot import Robot, rotation_to_quaternion

__all__ = ["read_joints", "require_within_limits", "pose_rows", "poses_csv",
           "POSE_COLUMNS", "read_poses", "poses_from_rows"]

#: a poses file's columns, in the order written
POSE_COLUMNS = ("x", "y", "z", "qw", "qx", "qy", "qz")


def read_joints(path: str | Path, robot: Robot) -> np.ndarray:
    """The joint vectors of a joints file (module docstring) as an (N, n) array in SI
    units (m for a prismatic joint), each checked within ``robot``'s limits."""
    path = Path(path)
    lines = read_text(path, "joints file").splitlines()
    start = next((i for i, line in enumerate(lines) if _is_data(line)), None)
    if start is None:
        raise InputError(f"{path}: the file is empty")
    header = [h.strip().lower() for h in next(csv.reader([lines[start]]))]
    names = [f"q{k + 1}" for k in range(robot.n_joints)]
    missing = [c for c in names if c not in header]
    if missing:
        raise InputError(f"{path}: missing column(s) {', '.join(missing)} ({robot.name} has "
                         f"{robot.n_joints} joints; the header has: {', '.join(header)})")
    cols = [header.index(c) for c in names]
    body = lines[start + 1:]
    if not any(_is_data(line) for line in body):
        raise InputError(f"{path}: no joint vectors below the header")
    try:
        # NumPy's reader (C): 10^5 rows in a quarter of a second, blank and # lines skipped
        q = np.loadtxt(body, delimiter=",", usecols=cols, comments="#", quotechar='"',
                       ndmin=2)
    except ValueError:
        q = _csv_rows(path, body, start + 2, cols, robot.n_joints)
    bad = ~np.isfinite(q)
    if bad.any():
        i, k = np.argwhere(bad)[0]
        raise InputError(f"{path}: joint vector {i + 1}: q{k + 1} is not finite")
    q = q / np.where(robot.prismatic, 1e3, 1.0)
    require_within_limits(robot, q, rows=f"{path}: joint vector ")
    return q


def _is_data(line: str) -> bool:
    """Not blank and not a ``#`` comment (the lines NumPy's reader skips too)."""
    return bool(line.strip()) and not line.lstrip().startswith("#")


def _csv_rows(path, body, first_line, cols, n) -> np.ndarray:
    """The joint vectors of ``body`` read by the csv module (what NumPy's reader does not
    take), or :class:`InputError` at the first line without a number in each column."""
    q = []
    for i, line in enumerate(body):
        if not _is_data(line):
            continue
        row = next(csv.reader([line]))
        try:
            q.append([float(row[c]) for c in cols])
        except (ValueError, IndexError):
            raise InputError(f"{path}: line {first_line + i} needs a number in each of "
                             f"q1..q{n}, got {line[:80]!r}") from None
    return np.array(q)


def require_within_limits(robot: Robot, q, rows: str | None = None) -> None:
    """:class:`InputError` naming the first joint value of ``q`` (N, n) [SI] outside
    ``robot``'s limits, in the command line's units; ``rows`` prefixes the vector's
    number (from 1) for many vectors."""
    q = np.atleast_2d(q)
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]
    out = (q < lo) | (q > hi)
    if not out.any():
        return
    i, k = np.argwhere(out)[0]
    scale, unit = (1e3, "mm") if robot.prismatic[k] else (1.0, "rad")
    where = "" if rows is None else f"{rows}{i + 1}: "
    raise InputError(f"{where}joint {k + 1} = {q[i, k] * scale:g} {unit} is outside its "
                     f"limits [{lo[k] * scale:g}, {hi[k] * scale:g}] {unit}")


def pose_rows(t: np.ndarray) -> np.ndarray:
    """Tool transforms (N, 4, 4) as rows x, y, z [mm], qw, qx, qy, qz (:data:`POSE_COLUMNS`)."""
    rows = np.empty((t.shape[0], 7))
    rows[:, :3] = t[:, :3, 3] * 1e3
    rows[:, 3:] = rotation_to_quaternion(t[:, :3, :3])
    return rows


def poses_csv(rows: np.ndarray) -> str:
    """Pose rows (:func:`pose_rows`) as a poses file's text, every number to the float's
    full precision (a pose read back is the same float)."""
    # one format operation for the whole file: a quarter faster than np.savetxt's
    # line by line
    line = ",".join(["%.17g"] * len(POSE_COLUMNS)) + "\n"
    return ",".join(POSE_COLUMNS) + "\n" + (line * len(rows)) % tuple(rows.ravel().tolist())


def poses_from_rows(rows, order: str = "wxyz", source: str = "poses") -> np.ndarray:
    """Poses ``x,y,z`` [mm] and a unit quaternion (in ``order``) as (N, 4, 4) transforms
    [m]; ``rows`` (N, 7) numbers or their text, ``source`` names them in a message."""
    from .robot import UNIT_TOLERANCE, quaternion_to_rotation

    try:
        arr = np.array([[float(v) for v in r] for r in rows])
    except ValueError:
        raise InputError(f"{source}: poses must be numbers x,y,z,q{',q'.join(order)}") from None
    if arr.ndim != 2 or arr.shape[1] != 7:
        raise InputError(f"{source}: a pose is 7 numbers x,y,z [mm], q{',q'.join(order)}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{source}: poses must be finite")
    t = np.tile(np.eye(4), (arr.shape[0], 1, 1))
    try:
        t[:, :3, :3] = quaternion_to_rotation(arr[:, 3:], order, UNIT_TOLERANCE)
    except InputError as e:
        raise InputError(f"{source}: {e}") from None
    t[:, :3, 3] = arr[:, :3] * 1e-3
    return t


def read_poses(path: str | Path) -> np.ndarray:
    """A poses file (module docstring: the columns named, read by name) as (N, 4, 4)."""
    import io

    reader = [r for r in csv.reader(io.StringIO(read_text(path, "poses file"), newline=""))
              if r]
    if not reader:
        raise InputError(f"{path}: the file is empty")
    header = [h.strip().lower() for h in reader[0]]
    missing = [c for c in POSE_COLUMNS if c not in header]
    if missing:
        raise InputError(f"{path}: missing column(s) {', '.join(missing)}")
    rows = [[r[header.index(c)] if header.index(c) < len(r) else "" for c in POSE_COLUMNS]
            for r in reader[1:] if r]
    return poses_from_rows(rows, "wxyz", str(path))
