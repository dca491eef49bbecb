"""Robot files (TOML, see DESIGN.md): validation, loading, writing.

Catalog names (``irb140``, ``lrmate200ic``) or a path. Lengths in the file's ``units``
(mm or m), angles in rad. Optional ``[learn]`` picks the learned joints (1-based), their
ranges (default: the joint limits) and the values of the held joints.
"""

from __future__ import annotations

import hashlib
import tomllib
from importlib import resources
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, ValidationError, model_validator

from ..errors import InputError
from ..io.files import read_text, toml_text
from ..schema import StrictModel, validate_data
from .robot import MAX_LENGTH_M, Robot, rpy_of
from .urdf import read_urdf

__all__ = ["load_robot", "read_robot_text", "robot_from_toml", "robot_to_toml", "CATALOG"]

CATALOG = ("irb140", "lrmate200ic")
_SCALE = {"mm": 1e-3, "m": 1.0}




class _Joint(StrictModel):
    #: the joint's name (a URDF's); every joint named or none
    name: str | None = Field(default=None, min_length=1)
    # d, a and alpha are required: a forgotten one silently taken as 0 is another robot
    theta_offset: float = 0.0
    d: float
    a: float
    alpha: float
    type: Literal["revolute", "prismatic"] = "revolute"
    limits: tuple[float, float]

    @model_validator(mode="after")
    def _limits(self):
        if not self.limits[0] < self.limits[1]:
            raise ValueError(f"limits min ({self.limits[0]}) must be below max "
                             f"({self.limits[1]})")
        return self


class _Learn(StrictModel):
    joints: list[int] = Field(min_length=1)
    ranges: list[tuple[float, float]] | None = None
    hold: list[float] = []


class _Tool(StrictModel):
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    #: the tool frame's orientation in the last frame: roll, pitch, yaw about the fixed
    #: x, y, z axes [rad] (URDF's convention)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)


class _Trajectories(StrictModel):
    tilt_deg: tuple[float, float] = (0.0, 0.0)


class _RobotFile(StrictModel):
    name: str
    units: Literal["mm", "m"] = "mm"
    joint: list[_Joint] = Field(min_length=1)
    learn: _Learn | None = None
    base: list[list[float]] | None = None
    tool: _Tool | None = None
    trajectories: _Trajectories | None = None

    @model_validator(mode="after")
    def _lengths(self):
        scale = _SCALE[self.units]
        for k, j in enumerate(self.joint):
            for name in ("d", "a"):
                if abs(getattr(j, name)) * scale > MAX_LENGTH_M:
                    raise ValueError(f"joint[{k + 1}].{name} = {getattr(j, name)} {self.units} "
                                     f"is beyond {MAX_LENGTH_M:g} m: check the value and "
                                     "units")
        if self.tool is not None and max(map(abs, self.tool.offset)) * scale > MAX_LENGTH_M:
            raise ValueError(f"tool.offset {list(self.tool.offset)} {self.units} is beyond "
                             f"{MAX_LENGTH_M:g} m")
        return self

    @model_validator(mode="after")
    def _names(self):
        names = [j.name for j in self.joint]
        if any(names) and not all(names):
            raise ValueError("joint names: name every joint or none")
        if all(names) and len(set(names)) != len(names):
            raise ValueError(f"joint names must be distinct, got {names}")
        return self

    @model_validator(mode="after")
    def _consistent(self):
        n = len(self.joint)
        if self.learn is None:
            return self
        js = self.learn.joints
        if len(set(js)) != len(js) or any(not 1 <= j <= n for j in js):
            raise ValueError(f"learn.joints must be distinct joint numbers 1..{n}, got {js}")
        if len(self.learn.hold) != n - len(js):
            raise ValueError(f"learn.hold needs {n - len(js)} values (one per joint not "
                             f"learned), got {len(self.learn.hold)}")
        held = [i for i in range(1, n + 1) if i not in js]
        for j, v in zip(held, self.learn.hold, strict=True):
            lo, hi = self.joint[j - 1].limits
            if not lo <= v <= hi:
                raise ValueError(f"learn.hold value {v} for joint {j} is outside its limits "
                                 f"[{lo}, {hi}]")
        if self.learn.ranges is not None:
            if len(self.learn.ranges) != len(js):
                raise ValueError("learn.ranges needs one [min, max] per learned joint")
            for j, (lo, hi) in zip(js, self.learn.ranges, strict=True):
                if not lo < hi:
                    raise ValueError(f"learn.ranges for joint {j}: min ({lo}) must be below "
                                     f"max ({hi})")
                jl = self.joint[j - 1].limits
                if lo < jl[0] - 1e-12 or hi > jl[1] + 1e-12:
                    raise ValueError(f"learn.ranges for joint {j} [{lo}, {hi}] exceeds its "
                                     f"limits {list(jl)}")
        if self.base is not None:
            b = np.asarray(self.base, dtype=float)
            if b.shape != (4, 4):
                raise ValueError("base must be a 4x4 matrix")
        return self


def _format(source: str, err: ValidationError) -> str:
    parts = []
    for e in err.errors():
        loc = ".".join(str(x) if not isinstance(x, int) else f"[{x + 1}]" for x in e["loc"])
        loc = loc.replace(".[", "[") or "(file)"
        val = e.get("input")
        shown = "" if isinstance(val, dict | list) else f" (got {val!r})"
        msg = e["msg"].removeprefix("Value error, ")
        parts.append(f"{loc}: {msg}{shown}")
    return f"robot file {source}: " + "; ".join(parts)


def read_robot_text(ref: str | Path, tip: str | None = None) -> tuple[str, str]:
    """The robot file's text and a name for messages, by catalog name or path; a URDF
    (``.urdf``) is converted to the TOML of its DH table from its root to ``tip`` (a
    link; default its only leaf, :mod:`.urdf`)."""
    path = Path(ref)
    if path.suffix.lower() == ".urdf":
        imp = read_urdf(path, tip=tip)
        return robot_to_toml(imp.robot, f"Converted by mechacell from {path.name}, "
                                        f"{imp.root} -> {imp.tip} (DH residual "
                                        f"{imp.residual_m * 1e3:.2g} mm)."), str(path)
    if tip is not None:
        raise InputError(f"tip names a URDF link; robot {str(ref)!r} is not a URDF (.urdf)",
                         parameter="tip")
    if str(ref).lower() in CATALOG:
        entry = resources.files("mechacell") / "data" / "robots" / f"{str(ref).lower()}.toml"
        return entry.read_text(), f"catalog:{str(ref).lower()}"
    if path.is_file():
        return read_text(path, "robot file"), str(path)
    raise InputError(f"robot {str(ref)!r} is neither a catalog name ({', '.join(CATALOG)}) "
                     "nor a file")


def load_robot(ref: str | Path, tip: str | None = None) -> Robot:
    """Load a robot by catalog name, TOML path or URDF path (to the link ``tip``),
    validated, in SI units."""
    return robot_from_toml(*read_robot_text(ref, tip))


def robot_from_toml(text: str, source: str = "(text)") -> Robot:
    """Parse and validate robot-file text (what a model file embeds)."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"robot file {source} is not valid TOML: {e}") from None
    try:
        spec = validate_data(_RobotFile, raw)
    except ValidationError as e:
        raise InputError(_format(source, e)) from None
    return _to_robot(spec, hashlib.sha256(text.encode()).hexdigest())


def _to_robot(spec: _RobotFile, digest: str) -> Robot:
    s = _SCALE[spec.units]
    js = spec.joint
    pris = np.array([j.type == "prismatic" for j in js])
    limits = np.array([j.limits for j in js], dtype=float)
    # a prismatic joint's limits are lengths
    limits[pris] *= s
    learn = tuple(j - 1 for j in spec.learn.joints) if spec.learn else ()
    ranges = None
    if spec.learn and spec.learn.ranges is not None:
        ranges = np.array(spec.learn.ranges, dtype=float)
        ranges[[pris[i] for i in learn]] *= s
    hold = np.array(spec.learn.hold, dtype=float) if spec.learn else None
    base = np.eye(4) if spec.base is None else np.array(spec.base, dtype=float)
    base[:3, 3] *= s
    tool = np.zeros(3) if spec.tool is None else np.array(spec.tool.offset) * s
    tilt = (0.0, 0.0) if spec.trajectories is None else tuple(spec.trajectories.tilt_deg)
    rot = np.eye(3)
    if spec.tool is not None and any(spec.tool.rpy):
        from scipy.spatial.transform import Rotation

        rot = Rotation.from_euler("xyz", spec.tool.rpy).as_matrix()
    return Robot(spec.name, np.array([j.theta_offset for j in js]),
                 np.array([j.d for j in js]) * s, np.array([j.a for j in js]) * s,
                 np.array([j.alpha for j in js]), limits, pris, learn, ranges, hold, base,
                 tool, tilt, digest, rot,
                 tuple(j.name for j in js) if all(j.name for j in js) else ())


def robot_to_toml(robot: Robot, comment: str = "") -> str:
    """The robot as a TOML robot file (lengths in mm)."""

    def floats(v):
        return [float(x) for x in v]

    data: dict = {"name": str(robot.name), "units": "mm"}
    if not np.allclose(robot.base, np.eye(4)):
        b = robot.base.copy()
        b[:3, 3] *= 1e3
        data["base"] = [floats(row) for row in b]
    data["joint"] = [
        {**({"name": robot.joint_names[k]} if robot.joint_names else {}),
         "theta_offset": float(robot.theta_offset[k]), "d": float(robot.d[k]) * 1e3,
         "a": float(robot.a[k]) * 1e3, "alpha": float(robot.alpha[k]),
         "type": "prismatic" if robot.prismatic[k] else "revolute",
         "limits": floats(robot.limits[k] * (1e3 if robot.prismatic[k] else 1.0))}
        for k in range(robot.n_joints)]
    turned = not np.array_equal(robot.tool_rotation, np.eye(3))
    if np.any(robot.tool) or turned:
        data["tool"] = {"offset": [float(x) * 1e3 for x in robot.tool]}
        if turned:
            data["tool"]["rpy"] = floats(rpy_of(robot.tool_rotation))
    if any(robot.trajectory_tilt):
        data["trajectories"] = {"tilt_deg": floats(robot.trajectory_tilt)}
    data["learn"] = {"joints": [int(i) + 1 for i in robot.learn],
                     "ranges": [[float(lo), float(hi)] for lo, hi in robot.learn_ranges],
                     "hold": floats(robot.hold)}
    return toml_text(data, [comment] if comment else [])


