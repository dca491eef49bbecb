"""Robots from and to URDF: a serial chain of revolute, continuous and prismatic joints.

Reading (``yourdfpy`` parses the XML; the checks are ours): the chain from the root link
to the tip (the only leaf, or ``tip``), fixed joints folded into their neighbours. Its
joint axes at the zero configuration are lines in space; the standard DH table whose
axes are those lines is built as the DH identification builds it from measured axes
(:func:`mechacell.robotics.identify.dh_from_axes`), with the base transform for the first
axis and the tool frame (position and rotation in the last DH frame) for the tip link.
Any serial chain of lines has such a table, so the conversion is exact; its residual
against the URDF's own chain (evaluated here independently, joint origin by joint
origin) over random configurations is reported, and a residual above
:data:`RESIDUAL_TOL_M` is refused rather than returned.

Writing: each DH link as a URDF joint (``origin`` = the previous link's fixed part and
this joint's offset, ``axis`` z), the tool as a fixed joint to ``tool0``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import InputError
from .identify import AxisFit, dh_from_axes
from .robot import MAX_LENGTH_M, Robot, rotation_angles, rpy_of

__all__ = ["read_urdf", "robot_to_urdf", "UrdfImport", "RESIDUAL_TOL_M", "urdf_chain_fk",
           "check_urdf_xml"]

#: the largest FK difference [m] (and rotation [rad]) the DH conversion may leave
RESIDUAL_TOL_M = 1e-9
_MOVING = ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class _ChainJoint:
    name: str
    type: str
    origin: np.ndarray      # 4x4, parent link -> joint frame
    axis: np.ndarray        # unit, in the joint frame
    limits: tuple[float, float]


@dataclass
class UrdfImport:
    """A robot read from a URDF and what the reading found."""

    robot: Robot
    joints: list[str]
    root: str
    tip: str
    residual_m: float
    residual_rad: float
    pairs: list[str] = field(default_factory=list)   # how consecutive axes relate

    def as_dict(self) -> dict:
        return {"name": self.robot.name, "joints": self.joints, "root": self.root,
                "tip": self.tip, "dh_residual_mm": self.residual_m * 1e3,
                "dh_residual_deg": float(np.rad2deg(self.residual_rad)),
                "pairs": self.pairs}


def _parse(path: Path):
    import yourdfpy

    if not path.is_file():
        raise InputError(f"URDF file not found: {path}")
    check_urdf_xml(path)
    import contextlib
    import io
    import logging

    quiet = io.StringIO()
    log = logging.getLogger("yourdfpy")
    level = log.level
    log.setLevel(logging.CRITICAL)   # it logs, and prints, its own recovery attempts
    try:
        with contextlib.redirect_stdout(quiet), contextlib.redirect_stderr(quiet):
            return yourdfpy.URDF.load(str(path), build_scene_graph=False,
                                      build_collision_scene_graph=False, load_meshes=False,
                                      load_collision_meshes=False).robot
    except Exception as e:  # noqa: BLE001 - the parser raises lxml's and its own errors
        raise InputError(f"{path} is not a readable URDF ({type(e).__name__}: "
                         f"{str(e)[:200]})") from None
    finally:
        log.setLevel(level)


def _unique(names: list[str], what: str, source: str) -> None:
    seen: set[str] = set()
    for name in names:
        if name in seen:
            raise InputError(f"{source}: two {what}s are named {name!r}; URDF names must be "
                             "unique")
        seen.add(name)


def check_urdf_xml(path: Path) -> None:
    """Say what is wrong with a file that is not a URDF's XML before the URDF parser does
    (it answers every such file with the same TypeError): binary or plain text, a
    document type (DTDs and entities are refused: expansion and external entities are the
    known attacks), XML that is not well formed, a root that is not an un-namespaced
    ``<robot>``."""
    import xml.etree.ElementTree as ET

    data = path.read_bytes()
    if b"\0" in data[:4096]:
        raise InputError(f"{path} is a binary file, not a URDF (XML text)")
    if b"<!DOCTYPE" in data or b"<!ENTITY" in data:
        raise InputError(f"{path}: has a document type (<!DOCTYPE> or <!ENTITY>); DTDs and "
                         "entities are refused in URDFs")
    try:
        root = ET.fromstring(data)
    except ET.ParseError as e:
        line, col = e.position
        raise InputError(f"{path} is not well-formed XML (line {line}, column {col + 1}: "
                         f"{str(e).split(':')[0]})") from None
    if root.tag.startswith("{"):
        ns = root.tag[1:].split("}")[0]
        raise InputError(f"{path}: the root element is in the XML namespace {ns!r}; a URDF's "
                         "elements have none (remove the xmlns attribute)")
    if root.tag != "robot":
        raise InputError(f"{path}: the root element is <{root.tag}>, not <robot>")


def _chain(model, tip: str | None, source: str) -> tuple[str, str, list]:
    _unique([lk.name for lk in model.links], "link", source)
    _unique([j.name for j in model.joints], "joint", source)
    links = {lk.name for lk in model.links}
    parent_of: dict[str, object] = {}
    children: dict[str, list] = {}
    for j in model.joints:
        for end in (j.parent, j.child):
            if end not in links:
                raise InputError(f"{source}: joint {j.name!r} names link {end!r}, which the "
                                 "file does not define")
        if j.type not in (*_MOVING, "fixed"):
            raise InputError(f"{source}: joint {j.name!r} is {j.type}; a serial arm has "
                             "revolute, continuous, prismatic and fixed joints only")
        if j.child in parent_of:
            raise InputError(f"{source}: link {j.child!r} has two parent joints "
                             f"({parent_of[j.child].name!r}, {j.name!r}): a closed loop")
        parent_of[j.child] = j
        children.setdefault(j.parent, []).append(j)
    roots = sorted(links - set(parent_of))
    if len(roots) != 1:
        raise InputError(f"{source}: {len(roots)} root links ({', '.join(roots[:4])}); a "
                         "robot has one base link")
    root = roots[0]
    leaves = sorted(lk for lk in links if lk not in children)
    if tip is None:
        if len(leaves) != 1:
            raise InputError(f"{source}: the tree branches into {len(leaves)} tips "
                             f"({', '.join(leaves[:6])}); name the tool link (tip)",
                             parameter="tip")
        tip = leaves[0]
    elif tip not in links:
        raise InputError(f"{source}: no link {tip!r} (links: {', '.join(sorted(links)[:8])}"
                         f"{', ...' if len(links) > 8 else ''})")
    path, link = [], tip
    while link != root:
        j = parent_of[link]
        path.append(j)
        link = j.parent
    # a mimic joint off the chain (a gripper's second finger) moves nothing on it
    for j in path:
        if j.mimic is not None:
            raise InputError(f"{source}: joint {j.name!r} on the chain to {tip!r} mimics "
                             f"{j.mimic.joint!r}; coupled joints are not a serial chain of "
                             "independent joints")
    return root, tip, path[::-1]


def _chain_joints(path, source: str) -> tuple[list[_ChainJoint], np.ndarray]:
    """The moving joints with the fixed ones folded into the next origin, and the fixed
    transform from the last moving joint's frame to the tip link."""
    out, pending = [], np.eye(4)
    for j in path:
        origin = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
        if not np.all(np.isfinite(origin)):
            raise InputError(f"{source}: joint {j.name!r} has a non-finite origin (xyz "
                             f"{origin[:3, 3].tolist()})")
        if np.max(np.abs(origin[:3, 3])) > MAX_LENGTH_M:
            raise InputError(f"{source}: joint {j.name!r} origin xyz "
                             f"{origin[:3, 3].tolist()} m is beyond {MAX_LENGTH_M:g} m: "
                             "check the value and units (URDF lengths are in metres)")
        if j.type == "fixed":
            pending = pending @ origin
            continue
        axis = np.array([1.0, 0, 0]) if j.axis is None else np.asarray(j.axis, dtype=float)
        if not np.all(np.isfinite(axis)) or np.linalg.norm(axis) < 1e-12:
            raise InputError(f"{source}: joint {j.name!r} has axis {axis.tolist()}")
        if j.type == "continuous":
            lim = (-np.pi, np.pi)
        elif j.limit is None or j.limit.lower is None or j.limit.upper is None:
            raise InputError(f"{source}: joint {j.name!r} ({j.type}) has no limits")
        else:
            lim = (float(j.limit.lower), float(j.limit.upper))
            if not (np.all(np.isfinite(lim)) and lim[0] < lim[1]):
                raise InputError(f"{source}: joint {j.name!r} limits {list(lim)} need "
                                 "lower < upper")
        out.append(_ChainJoint(j.name, j.type, pending @ origin, axis / np.linalg.norm(axis),
                               lim))
        pending = np.eye(4)
    if not out:
        raise InputError(f"{source}: the chain to the tip has no moving joint")
    return out, pending


def urdf_chain_fk(joints: list[_ChainJoint], tip: np.ndarray, q) -> np.ndarray:
    """The URDF's own forward kinematics, origin by origin: (N, n) -> (N, 4, 4)."""
    from scipy.spatial.transform import Rotation

    q = np.atleast_2d(np.asarray(q, dtype=float))
    t = np.tile(np.eye(4), (q.shape[0], 1, 1))
    for k, j in enumerate(joints):
        t = t @ j.origin
        m = np.tile(np.eye(4), (q.shape[0], 1, 1))
        if j.type == "prismatic":
            m[:, :3, 3] = q[:, k:k + 1] * j.axis
        else:
            m[:, :3, :3] = Rotation.from_rotvec(q[:, k:k + 1] * j.axis).as_matrix()
        t = t @ m
    return t @ tip


def read_urdf(path, *, tip: str | None = None, name: str | None = None) -> UrdfImport:
    """Read a serial robot from a URDF file as a DH robot with base and tool frames.

    Parameters
    ----------
    path : the URDF file.
    tip : the tool link (default: the chain's only leaf).
    name : the robot's name (default: the URDF's).

    Returns
    -------
    UrdfImport
    """

    path = Path(path)
    model = _parse(path)
    source = str(path)
    root, tip, chain = _chain(model, tip, source)
    joints, tip_fixed = _chain_joints(chain, source)
    n = len(joints)
    zero = np.zeros((1, n))
    axes, world = [], np.eye(4)
    for k, j in enumerate(joints):
        world = world @ j.origin
        axes.append(AxisFit(k, world[:3, 3].copy(), world[:3, :3] @ j.axis, 0.0, 0.0, 0, 0.0))
    tip0 = urdf_chain_fk(joints, tip_fixed, zero)[0]
    pris = np.array([j.type == "prismatic" for j in joints])
    ident = dh_from_axes(name or model.name or path.stem, axes, tip0[:3, 3], np.zeros(n),
                         pris)
    limits = np.array([j.limits for j in joints])
    dh = replace(ident.robot, limits=limits, learn_ranges=limits.copy())
    # the tool frame: the tip link's rotation in the last DH frame (constant: both are
    # fixed to the last link)
    last = dh.fk(zero)[0]
    dh = replace(dh, tool_rotation=last[:3, :3].T @ tip0[:3, :3],
                 joint_names=tuple(j.name for j in joints))
    q = np.random.default_rng(0).uniform(limits[:, 0], limits[:, 1], (256, n))
    want, got = urdf_chain_fk(joints, tip_fixed, q), dh.fk(q)
    res_m = float(np.max(np.linalg.norm(want[:, :3, 3] - got[:, :3, 3], axis=1)))
    res_rad = float(np.max(rotation_angles(want, got)))
    if res_m > RESIDUAL_TOL_M * max(1.0, float(np.max(np.abs(want[:, :3, 3])))) or \
            res_rad > RESIDUAL_TOL_M:
        raise InputError(f"{source}: the DH table misses the URDF's chain by "
                         f"{res_m * 1e3:.3g} mm, {np.rad2deg(res_rad):.3g} deg; this chain "
                         "is not converted")
    _within_reader_bounds(dh, source)
    # the pairs' conditioning warnings are about measured axes; these are exact
    pairs = [f"axes {p.joints[0]}-{p.joints[1]}: {p.case}" for p in ident.pairs]
    return UrdfImport(dh, [j.name for j in joints], root, tip, res_m, res_rad, pairs)


def _within_reader_bounds(robot: Robot, source: str) -> None:
    """Refuse a table the robot file's reader would refuse (so a file written here always
    reads back): lengths beyond its bound, as nearly parallel axes that meet far away give."""
    for k in range(robot.n_joints):
        for name, v in (("d", robot.d[k]), ("a", robot.a[k])):
            if abs(v) > MAX_LENGTH_M:
                raise InputError(f"{source}: the DH table's joint {k + 1} {name} = {v:.4g} m "
                                 f"is beyond {MAX_LENGTH_M:g} m (axes nearly parallel that "
                                 "the table makes meet far away); this chain is not "
                                 "converted")
    if np.max(np.abs(robot.tool)) > MAX_LENGTH_M or \
            np.max(np.abs(robot.base[:3, 3])) > MAX_LENGTH_M:
        raise InputError(f"{source}: the base or tool offset is beyond {MAX_LENGTH_M:g} m")


def _xyz_rpy(t: np.ndarray) -> str:
    rpy = rpy_of(t[:3, :3])
    fmt = " ".join
    return (f'<origin xyz="{fmt(repr(float(v)) for v in t[:3, 3])}" '
            f'rpy="{fmt(repr(float(v)) for v in rpy)}"/>')


def _dh_fixed(robot: Robot, k: int) -> np.ndarray:
    """The fixed part after joint ``k``'s motion: Tz(d) Tx(a) Rx(alpha)."""
    ca, sa = np.cos(robot.alpha[k]), np.sin(robot.alpha[k])
    return np.array([[1.0, 0, 0, robot.a[k]], [0, ca, -sa, 0], [0, sa, ca, robot.d[k]],
                     [0, 0, 0, 1.0]])


def _rot_z(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]])


def _xml_text(text) -> str:
    """``text`` as XML allows it in an attribute: no control character at all, even
    escaped, so one is written as the text of its code."""
    return "".join(ch if ch in "\t\n\r" or ord(ch) >= 0x20 else f"\\u{ord(ch):04X}"
                   for ch in str(text))


def robot_to_urdf(robot: Robot) -> str:
    """The robot as URDF text: links ``base_link``, ``link1..n``, ``tool0``; joints by the
    robot's names (joint1..n where it has none)."""
    from xml.sax.saxutils import quoteattr

    n = robot.n_joints
    # the name only in an attribute (escaped), never in the comment: "--" ends a comment
    # and "-->" would open the file to elements; XML allows no control character at all,
    # even escaped, so one is written as the text of its code
    lines = ['<?xml version="1.0"?>', "<!-- written by mechacell from a DH table -->",
             f"<robot name={quoteattr(_xml_text(robot.name))}>", '  <link name="base_link"/>']
    lines += [f'  <link name="link{k + 1}"/>' for k in range(n)] + ['  <link name="tool0"/>']
    # the robot's own joint names where it has them (a URDF's, kept), else joint1..n; the
    # fixed joint to tool0 takes a name none of them has
    joint_names = list(robot.joint_names) or [f"joint{k + 1}" for k in range(n)]
    fixed = next(f"tool0_joint{'_' * i}" for i in range(n + 1)
                 if f"tool0_joint{'_' * i}" not in joint_names)
    prev = robot.base
    for k in range(n):
        origin = prev @ _rot_z(robot.theta_offset[k])
        kind = "prismatic" if robot.prismatic[k] else "revolute"
        parent = "base_link" if k == 0 else f"link{k}"
        lo, hi = robot.limits[k]
        lines += [f'  <joint name={quoteattr(_xml_text(joint_names[k]))} type="{kind}">',
                  f'    <parent link="{parent}"/>', f'    <child link="link{k + 1}"/>',
                  f"    {_xyz_rpy(origin)}", '    <axis xyz="0 0 1"/>',
                  f'    <limit lower="{float(lo)!r}" upper="{float(hi)!r}" effort="0" '
                  'velocity="0"/>', "  </joint>"]
        prev = _dh_fixed(robot, k)
    tool = prev.copy()
    tool_t = np.eye(4)
    tool_t[:3, :3] = robot.tool_rotation
    tool_t[:3, 3] = robot.tool
    tool = tool @ tool_t
    lines += [f"  <joint name={quoteattr(fixed)} type=\"fixed\">", f'    <parent link="link{n}"/>',
              '    <child link="tool0"/>', f"    {_xyz_rpy(tool)}", "  </joint>", "</robot>",
              ""]
    return "\n".join(lines)
