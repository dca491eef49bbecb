"""An arm's rigid-body dynamics from its URDF, through pinocchio: the joint-space mass
matrix and the tool frame's Jacobian at a pose.

pinocchio (the ``pin`` package) is the reference implementation of these algorithms
(Carpentier et al. 2019: CRBA for the mass matrix, the frame Jacobian from the joint
Jacobians) and reads the links' inertias from the URDF, which mechacell's own DH model
does not carry. The arm is the chain from the root to ``tip``: joints off that chain (a
gripper's fingers) are locked at zero, as they do not carry the tool.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..robotics.urdf import check_urdf_xml

__all__ = ["ArmDynamics", "TOOL_POINT"]

#: the frame mechacell adds at the tool point (``tip`` moved by the offset)
TOOL_POINT = "mechacell_tool_point"


@dataclass(frozen=True, eq=False)
class ArmDynamics:
    """The chain to ``tip`` of a URDF: ``n`` moving joints (revolute or prismatic)."""

    model: object          # pinocchio.Model, reduced to the chain
    tip: str
    joint_names: tuple[str, ...]
    source: str

    @classmethod
    def from_urdf(cls, path: str | Path, tip: str, offset=(0.0, 0.0, 0.0),
                  inertias: str | Path | None = None, tool_rpy=(0.0, 0.0, 0.0)) -> ArmDynamics:
        """The chain to the link or frame ``tip``; the tool point ``offset`` [m] from it in
        its axes (a spindle's tool tip; off the last joint's axis, a force there twists
        that joint too, which the identification needs), its frame turned by
        ``tool_rpy`` [rad] (roll, pitch, yaw about the tip's x, y, z as a URDF's joint
        origin: a spindle mounted across the flange has its axis, the tool frame's z,
        off the last joint's); the links' masses and inertias
        from ``inertias`` (a link-inertia file, :mod:`.inertias`) in place of the URDF's
        where given. A URDF whose inertias are placeholders (every link alike) is
        refused: its modes would not be the arm's."""
        import pinocchio as pin

        from .inertias import load_link_inertias, placeholder_inertias, with_inertias

        path = Path(path)
        if not path.is_file():
            raise InputError(f"URDF file not found: {path}")
        check_urdf_xml(path)         # what is wrong with a file that is not a URDF, said
        # the inertia file's own errors are its, said before pinocchio reads the URDF
        xml = (None if inertias is None else
               with_inertias(path.read_bytes(), load_link_inertias(inertias), str(inertias)))
        try:
            full = (pin.buildModelFromUrdf(str(path)) if xml is None
                    else pin.buildModelFromXML(xml))
        except (RuntimeError, ValueError) as e:
            raise InputError(f"{path}: pinocchio cannot read it ({e})") from None
        if not full.existFrame(tip):
            raise InputError(f"{path}: no frame {tip!r}", parameter="tip")
        frame = full.frames[full.getFrameId(tip)]
        chain, j = set(), frame.parentJoint
        while j > 0:
            chain.add(j)
            j = full.parents[j]
        off = [j for j in range(1, full.njoints) if j not in chain]
        model = pin.buildReducedModel(full, off, pin.neutral(full)) if off else full
        fake = placeholder_inertias(model)
        if fake:
            raise InputError(f"{path}: the URDF's inertias are placeholders ({fake}), so the "
                             "arm's modes cannot come from it: give the links' masses and "
                             "inertias from CAD or the datasheet in a link-inertia file "
                             "(docs/cell.md)", parameter="inertias")
        offset = np.asarray(offset, dtype=float).reshape(-1)
        if offset.size != 3 or not np.all(np.isfinite(offset)):
            raise InputError(f"offset must be 3 finite lengths [m], got {offset.tolist()}",
                             parameter="offset")
        rpy = np.asarray(tool_rpy, dtype=float).reshape(-1)
        if rpy.size != 3 or not np.all(np.isfinite(rpy)):
            raise InputError(f"tool_rpy must be 3 finite angles [rad], got {rpy.tolist()}",
                             parameter="tool_rpy")
        base = model.frames[model.getFrameId(tip)]
        turn = pin.rpy.rpyToMatrix(*rpy)
        model.addFrame(pin.Frame(TOOL_POINT, base.parentJoint, model.getFrameId(tip),
                                 base.placement * pin.SE3(turn, offset),
                                 pin.FrameType.OP_FRAME))
        if model.nq != model.nv:
            raise InputError(f"{path}: a continuous (or other multi-coordinate) joint is on "
                             "the chain to the tip; give it limits (a revolute joint)")
        names = tuple(model.names[1:])
        return cls(model, tip, names, str(path))

    @property
    def n_joints(self) -> int:
        return int(self.model.nv)

    def _pose(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float).reshape(-1)
        if q.size != self.n_joints or not np.all(np.isfinite(q)):
            raise InputError(f"a pose of this arm is {self.n_joints} finite joint values "
                             f"({', '.join(self.joint_names)}), got {q.tolist()}",
                             parameter="q")
        lo, hi = self.model.lowerPositionLimit, self.model.upperPositionLimit
        out = [k for k in range(q.size) if not lo[k] - 1e-12 <= q[k] <= hi[k] + 1e-12]
        if out:
            k = out[0]
            raise InputError(f"joint {self.joint_names[k]} = {q[k]:g} is outside its limits "
                             f"[{lo[k]:g}, {hi[k]:g}]", parameter="q")
        return q

    def mass_matrix(self, q) -> np.ndarray:
        """``M(q)`` [kg m², kg m, kg], (n, n), symmetric positive definite."""
        import pinocchio as pin

        data = self.model.createData()
        m = np.array(pin.crba(self.model, data, self._pose(q)))
        m = np.triu(m) + np.triu(m, 1).T         # pinocchio fills the upper triangle
        if np.min(np.linalg.eigvalsh(m)) <= 1e-12 * max(1.0, float(np.max(np.abs(m)))):
            raise InputError(f"{self.source}: the links beyond some joint carry no mass or "
                             "inertia (<inertial> missing from the URDF), so the arm has no "
                             "dynamics there; use a URDF with the links' inertias")
        return m

    def jacobian(self, q, *, world: bool = False) -> np.ndarray:
        """The tool frame's Jacobian (6, n): linear velocity [m/s], then angular [rad/s],
        per joint rate; in the tool frame's own axes, or the base's (``world``)."""
        import pinocchio as pin

        data = self.model.createData()
        fid = self.model.getFrameId(TOOL_POINT)
        ref = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED if world else pin.ReferenceFrame.LOCAL
        return np.array(pin.computeFrameJacobian(self.model, data, self._pose(q), fid, ref))

    def tool_pose(self, q) -> np.ndarray:
        """The tool point's frame in the base frame (4, 4)."""
        import pinocchio as pin

        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, self._pose(q))
        return np.array(data.oMf[self.model.getFrameId(TOOL_POINT)].homogeneous)

    def pose_and_jacobian(self, q) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`tool_pose` and the base-axes :meth:`jacobian` from one forward pass (an
        IK step needs both: apart, the kinematics would run twice)."""
        import pinocchio as pin

        data = self.model.createData()
        fid = self.model.getFrameId(TOOL_POINT)
        pin.computeJointJacobians(self.model, data, self._pose(q))
        pin.updateFramePlacements(self.model, data)
        jac = pin.getFrameJacobian(self.model, data, fid,
                                   pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return np.array(data.oMf[fid].homogeneous), np.array(jac)
