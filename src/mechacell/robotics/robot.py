"""Serial robots in standard Denavit-Hartenberg form, with batched forward kinematics.

``A_k = Rz(theta_k) Tz(d_k) Tx(a_k) Rx(alpha_k)`` and ``T = base A_1 ... A_n``
(thesis eqs. 54–56), with ``theta_k = q_k + theta_offset_k`` for a revolute joint and
``d_k = q_k + d_k`` for a prismatic one. Lengths in metres, angles in radians.

Orientation encoding for learned models: the first two columns of the rotation matrix
(the "6D" representation of Zhou et al., CVPR 2019). Unlike Euler angles it has no
singularity and unlike quaternions no double cover (q and -q), so nearby poses always
have nearby encodings: a network's input is continuous in the pose.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field, fields

import numpy as np

from ..errors import InputError
from .dh_kernel import dh_frames, dh_last, dh_last_numpy

__all__ = ["Robot", "toward", "learning_every_joint", "pose_features", "poses_of_features",
           "rotation_angles", "rpy_of", "rotation_to_quaternion", "quaternion_to_rotation",
           "QUATERNION_ORDERS", "UNIT_TOLERANCE"]

#: the largest link length a robot file (and a URDF's joint origin) may give [m]: a larger
#: one is a unit slip, and lengths near the float limit would give an infinite position
MAX_LENGTH_M = 100.0


#: the first forward kinematics of a process go through NumPy (``dh_last_numpy``): a
#: command that asks for a few poses (``robot fk``, even of 10^5 vectors at once) answers
#: without loading the compiled kernel (0.5 s) or compiling it on a cold cache; the calls
#: after them, a solver's loop, through the kernel (4 us a call against 200 us)
NUMPY_FK_CALLS = 16
_FK_CALLS = itertools.count()


@dataclass(frozen=True, eq=False)
class Robot:
    """A serial robot: DH table, joint types and limits, learned/held joint split.

    Robots compare equal when every field is (arrays element by element), and hash
    consistently, so they can be dictionary keys and cache keys."""

    name: str
    theta_offset: np.ndarray
    d: np.ndarray
    a: np.ndarray
    alpha: np.ndarray
    limits: np.ndarray                  # (n, 2)
    prismatic: np.ndarray = None        # (n,) bool
    learn: tuple[int, ...] = ()          # 0-based indices of learned joints
    learn_ranges: np.ndarray | None = None   # (len(learn), 2)
    hold: np.ndarray | None = None       # values of the other joints, in order
    base: np.ndarray = field(default_factory=lambda: np.eye(4))
    tool: np.ndarray = field(default_factory=lambda: np.zeros(3))   # tool point, last frame
    trajectory_tilt: tuple[float, float] = (0.0, 0.0)                 # deg about X, Y
    source_hash: str = ""
    #: the tool frame's rotation in the last frame (a URDF's tool link; identity: the
    #: tool frame is the last DH frame moved to the tool point)
    tool_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    #: the joints' names, in chain order (a URDF's, kept through the robot file and back
    #: to URDF); empty where none were given
    joint_names: tuple[str, ...] = ()

    def __post_init__(self):
        n = len(self.d)
        names = tuple(str(x) for x in self.joint_names)
        if names and (len(names) != n or len(set(names)) != n):
            raise InputError(f"joint_names needs {n} distinct names, got {list(names)}",
                             parameter="joint_names")
        object.__setattr__(self, "joint_names", names)
        if self.prismatic is None:
            object.__setattr__(self, "prismatic", np.zeros(n, dtype=bool))
        if not self.learn:
            object.__setattr__(self, "learn", tuple(range(n)))
        if self.learn_ranges is None:
            object.__setattr__(self, "learn_ranges", self.limits[list(self.learn)].copy())
        if self.hold is None:
            object.__setattr__(self, "hold", np.zeros(n - len(self.learn)))

    def _key(self) -> tuple:
        def norm(v):
            if isinstance(v, np.ndarray):
                return (v.shape, str(v.dtype), v.tobytes())
            return v
        return tuple(norm(getattr(self, f.name)) for f in fields(self))

    def __eq__(self, other) -> bool:
        if not isinstance(other, Robot):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    @property
    def n_joints(self) -> int:
        return len(self.d)

    @property
    def held(self) -> tuple[int, ...]:
        return tuple(i for i in range(self.n_joints) if i not in self.learn)

    def full_joints(self, q_learned) -> np.ndarray:
        """Joint vectors with the held joints filled in: (N, n_learn) -> (N, n)."""
        q = np.atleast_2d(np.asarray(q_learned, dtype=float))
        if q.shape[1] != len(self.learn):
            raise InputError(f"expected {len(self.learn)} learned joints, got {q.shape[1]}")
        full = np.empty((q.shape[0], self.n_joints))
        full[:, list(self.learn)] = q
        if self.held:
            full[:, list(self.held)] = self.hold
        return full

    # --- forward kinematics ------------------------------------------------------------
    def fk(self, q) -> np.ndarray:
        """Homogeneous tool transforms for joint vectors ``q`` (N, n) -> (N, 4, 4)."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        if q.shape[1] != self.n_joints:
            raise InputError(f"{self.name} has {self.n_joints} joints, got {q.shape[1]} values")
        if not np.all(np.isfinite(q)):
            raise InputError("joint values must be finite")
        chain = dh_last_numpy if next(_FK_CALLS) < NUMPY_FK_CALLS else dh_last
        return self._with_tool(chain(*self.dh_arrays, np.ascontiguousarray(q)))

    @property
    def dh_arrays(self) -> tuple:
        """The chain's arrays as the kernels of :mod:`.dh_kernel` take them (base,
        theta offsets, d, a, alpha, prismatic)."""
        return (np.ascontiguousarray(self.base, dtype=float),
                np.ascontiguousarray(self.theta_offset, dtype=float),
                np.ascontiguousarray(self.d, dtype=float),
                np.ascontiguousarray(self.a, dtype=float),
                np.ascontiguousarray(self.alpha, dtype=float),
                np.ascontiguousarray(self.prismatic, dtype=np.bool_))

    def _with_tool(self, t):
        if np.any(self.tool):
            t = t.copy()
            t[..., :3, 3] += t[..., :3, :3] @ self.tool
        if not np.array_equal(self.tool_rotation, np.eye(3)):
            t = t.copy()
            t[..., :3, :3] = t[..., :3, :3] @ self.tool_rotation
        return t

    def frames(self, q, upto: int | None = None) -> np.ndarray:
        """Every frame's transform, base first: (N, n+1, 4, 4); the last carries the tool.
        With ``upto = k < n``: the frames 0..k only (N, k+1, 4, 4), no tool, from the
        first k columns of ``q``."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        count = self.n_joints if upto is None else min(int(upto), self.n_joints)
        if q.shape[1] < count:
            raise InputError(f"{self.name}: frames up to {count} need {count} joint values, "
                             f"got {q.shape[1]}")
        out = dh_frames(*self.dh_arrays, np.ascontiguousarray(q), count)
        if count == self.n_joints:
            out[:, -1] = self._with_tool(out[:, -1])
        return out

    def position(self, q) -> np.ndarray:
        return self.fk(q)[:, :3, 3]

    def jacobian(self, q) -> np.ndarray:
        """Geometric Jacobian (N, 6, n): rows linear then angular velocity."""
        return self.jacobian_of_frames(self.frames(q))

    def jacobian_of_frames(self, f) -> np.ndarray:
        """The geometric Jacobian (N, 6, n) of frames (N, n+1, 4, 4) from :meth:`frames`
        (a solver that has them for its residual need not compute them again)."""
        n = self.n_joints
        z = f[:, :n, :3, 2]                                   # (N, n, 3) joint axes
        lever = f[:, -1, None, :3, 3] - f[:, :n, :3, 3]
        pris = np.asarray(self.prismatic, dtype=bool)
        jac = np.empty((f.shape[0], 6, n))
        jac[:, :3] = np.swapaxes(np.where(pris[:, None], z, np.cross(z, lever)), 1, 2)
        jac[:, 3:] = np.swapaxes(np.where(pris[:, None], 0.0, z), 1, 2)
        return jac

    def fk_torch(self, q):
        """Forward kinematics in torch (differentiable, any device/dtype of ``q``)."""
        import torch

        n = q.shape[0]
        dev, dt = q.device, q.dtype
        t = torch.as_tensor(self.base, dtype=dt, device=dev).expand(n, 4, 4)
        zero = torch.zeros(n, dtype=dt, device=dev)
        one = torch.ones(n, dtype=dt, device=dev)
        for k in range(self.n_joints):
            if self.prismatic[k]:
                th = zero + self.theta_offset[k]
                dk = q[:, k] + self.d[k]
            else:
                th = q[:, k] + self.theta_offset[k]
                dk = zero + self.d[k]
            ct, st = torch.cos(th), torch.sin(th)
            ca, sa = float(np.cos(self.alpha[k])), float(np.sin(self.alpha[k]))
            ak = float(self.a[k])
            m = torch.stack([
                torch.stack([ct, -st * ca, st * sa, ak * ct], -1),
                torch.stack([st, ct * ca, -ct * sa, ak * st], -1),
                torch.stack([zero, zero + sa, zero + ca, dk], -1),
                torch.stack([zero, zero, zero, one], -1)], -2)
            t = t @ m
        if np.any(self.tool) or not np.array_equal(self.tool_rotation, np.eye(3)):
            tool = torch.as_tensor(self.tool, dtype=dt, device=dev)
            pos = t[:, :3, 3] + t[:, :3, :3] @ tool
            rot = t[:, :3, :3] @ torch.as_tensor(self.tool_rotation, dtype=dt, device=dev)
            t = torch.cat([torch.cat([rot, pos[:, :, None]], 2), t[:, 3:]], 1)
        return t


def learning_every_joint(robot: Robot) -> Robot:
    """``robot`` with every joint learned: over its learned range where the file gives
    one, else over its limits."""
    from dataclasses import replace

    ranges = np.array([robot.learn_ranges[robot.learn.index(j)] if j in robot.learn
                       else robot.limits[j] for j in range(robot.n_joints)])
    return replace(robot, learn=tuple(range(robot.n_joints)), learn_ranges=ranges,
                   hold=np.zeros(0))


def pose_features(t) -> np.ndarray:
    """Position [m] and 6D orientation of transforms (N, 4, 4) -> (N, 9)."""
    t = np.asarray(t)
    return np.concatenate([t[:, :3, 3], t[:, :3, 0], t[:, :3, 1]], axis=1)


def poses_of_features(x) -> np.ndarray:
    """Transforms (N, 4, 4) of pose features (N, 9): the inverse of :func:`pose_features`
    (the third column is the cross product of the first two)."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    t = np.tile(np.eye(4), (x.shape[0], 1, 1))
    t[:, :3, 3], t[:, :3, 0], t[:, :3, 1] = x[:, :3], x[:, 3:6], x[:, 6:9]
    t[:, :3, 2] = np.cross(x[:, 3:6], x[:, 6:9])
    return t


def rotation_angles(a, b) -> np.ndarray:
    """Angle [rad] of the rotation between the orientations of transforms (or rotation
    matrices) ``a`` and ``b`` (N, ...): ``atan2(sin, cos)`` of ``a^T b``, exact near 0
    and near pi where an arccos of the trace loses half the digits."""
    rel = np.einsum("nji,njk->nik", np.asarray(a)[:, :3, :3], np.asarray(b)[:, :3, :3])
    sin = 0.5 * np.sqrt((rel[:, 2, 1] - rel[:, 1, 2]) ** 2 + (rel[:, 0, 2] - rel[:, 2, 0]) ** 2
                        + (rel[:, 1, 0] - rel[:, 0, 1]) ** 2)
    cos = 0.5 * (np.trace(rel, axis1=1, axis2=2) - 1.0)
    return np.arctan2(sin, cos)


def rpy_of(r) -> np.ndarray:
    """Roll, pitch, yaw [rad] about the fixed x, y, z axes (URDF's convention) of one
    rotation matrix. At pitch +-90 deg the split of roll and yaw is a choice (scipy puts
    it all in roll); the rotation they make is the same."""
    import warnings

    from scipy.spatial.transform import Rotation

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)   # the gimbal-lock notice
        return Rotation.from_matrix(np.asarray(r, dtype=float)).as_euler("xyz")


def rotation_to_quaternion(r) -> np.ndarray:
    """Unit quaternions [w, x, y, z] (w >= 0) of rotation matrices (N, 3, 3), by
    Shepperd's method (each from the largest of its four diagonal sums, so no division
    by a small number): within 4e-16 of SciPy's ``Rotation.from_matrix`` (measured on
    2*10^5 random rotations and the half turns), twice as fast, and without importing
    SciPy's spatial package (0.1 s of ``robot fk``'s start)."""
    r = np.asarray(r, dtype=float)
    d0, d1, d2 = r[:, 0, 0], r[:, 1, 1], r[:, 2, 2]
    # 4 w^2, 4 x^2, 4 y^2, 4 z^2 less one, each a sum of the diagonal's terms
    sums = np.stack([d0 + d1 + d2, d0 - d1 - d2, d1 - d0 - d2, d2 - d0 - d1], axis=1)
    big = np.argmax(sums, axis=1)
    s21, s12 = r[:, 2, 1], r[:, 1, 2]
    s02, s20 = r[:, 0, 2], r[:, 2, 0]
    s10, s01 = r[:, 1, 0], r[:, 0, 1]
    # 4 times each product of two components: w x, w y, w z, x y, x z, y z
    wx, wy, wz = s21 - s12, s02 - s20, s10 - s01
    xy, xz, yz = s01 + s10, s02 + s20, s12 + s21
    q = np.empty((r.shape[0], 4))
    sq = np.take_along_axis(sums, big[:, None], axis=1)[:, 0] + 1.0
    for k, row in enumerate(((sq, wx, wy, wz), (wx, sq, xy, xz), (wy, xy, sq, yz),
                             (wz, xz, yz, sq))):
        on = big == k
        q[on] = np.stack([c[on] for c in row], axis=1)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q * np.where(q[:, :1] < 0, -1.0, 1.0)


#: the orders a quaternion is written in: scalar first (this project's, Eigen's
#: constructor) or last (ROS's geometry_msgs, SciPy's)
QUATERNION_ORDERS = ("wxyz", "xyzw")
#: how far a given quaternion's norm may be from 1 (rounded decimals) before it is refused
#: rather than normalised: a norm far from 1 is a typo or a wrong column, not rounding
UNIT_TOLERANCE = 1e-3


def quaternion_to_rotation(q, order: str = "wxyz",
                           unit_tol: float | None = None) -> np.ndarray:
    """Rotation matrices of quaternions (N, 4) written in ``order``, normalised; with
    ``unit_tol``, one whose norm is farther than that from 1 is refused."""
    from scipy.spatial.transform import Rotation

    if order not in QUATERNION_ORDERS:
        raise InputError(f"order must be one of {', '.join(QUATERNION_ORDERS)}, got "
                         f"{order!r}", parameter="order")
    q = np.atleast_2d(np.asarray(q, dtype=float))
    norm = np.linalg.norm(q, axis=1, keepdims=True)
    if np.any(norm < 1e-9) or not np.all(np.isfinite(q)):
        raise InputError("quaternion must be finite and non-zero")
    if unit_tol is not None and np.any(np.abs(norm - 1.0) > unit_tol):
        i = int(np.argmax(np.abs(norm[:, 0] - 1.0)))
        raise InputError(f"quaternion {i} ({order} {q[i].tolist()}) has norm "
                         f"{float(norm[i, 0]):.6g}, not 1 within {unit_tol:g}: a rotation's "
                         "quaternion is a unit one (a wrong column or order?)")
    q = q / norm
    xyzw = q if order == "xyzw" else np.concatenate([q[:, 1:], q[:, :1]], axis=1)
    return Rotation.from_quat(xyzw).as_matrix()


def toward(robot: Robot, q, near) -> np.ndarray:
    """``q`` (N, n_learn) with each revolute joint shifted by whole turns toward
    ``near`` (n_learn,) as far as its limits allow (the pose is the same: a revolute
    joint's FK has period 2 pi)."""
    q = np.asarray(q, dtype=float)
    learn = list(robot.learn)
    lo, hi = robot.limits[learn, 0], robot.limits[learn, 1]
    turns = ~np.asarray(robot.prismatic)[learn]
    # the whole turns that keep each joint within its limits, and of those the one
    # nearest the wanted shift (none fits: no shift)
    lowest = np.ceil((lo - 1e-12 - q) / (2 * np.pi))
    highest = np.floor((hi + 1e-12 - q) / (2 * np.pi))
    wanted = np.nan_to_num(np.round((near - q) / (2 * np.pi)))
    k = np.where(turns & (lowest <= highest), np.clip(wanted, lowest, highest), 0.0)
    return q + 2 * np.pi * np.nan_to_num(k)
