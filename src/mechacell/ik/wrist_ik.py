"""Learned J1-J3 on the wrist centre, J4-J6 in closed form: the IK of a 6-axis arm with a
spherical wrist (:mod:`mechacell.robotics.wrist`).

The arm's networks (the thesis's sequential chain, or the global net) map the wrist
centre, 3 numbers, to J1-J3; the wrist then makes the asked orientation exactly from the
J1-J3 it is given. So the orientation is right to rounding whatever the networks' error,
and the position misses by the wrist centre's error alone. Measured against the
thesis's sequential scheme extended to all six joints (nine pose features in, one network
per joint) on the IRB140 in ``docs/ik.md``.

Branches: the learned ranges of J1-J3 hold one shoulder/elbow branch (the data set's);
the wrist has two (:data:`~mechacell.robotics.wrist.BRANCHES`), both available from one
model, the trained one by default. An answer never changes branch unless asked.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import InputError
from ..robotics.branches import arm_signs, branch_text, parse_branch
from ..robotics.robot import Robot, learning_every_joint, poses_of_features
from ..robotics.wrist import spherical_wrist
from .base import IKModel
from .dataset import IKDataset
from .models import outside_span

__all__ = ["WristIK", "wrist_robot"]


def wrist_robot(robot: Robot, branch: str = "wrist+") -> Robot:
    """``robot`` learning all six joints: J1-J3 over their learned ranges (the limits for
    any the file holds), J4-J6 over the ranges the closed form returns on ``branch``."""
    wrist = spherical_wrist(robot)
    whole = learning_every_joint(robot)
    return replace(whole, learn_ranges=np.vstack([whole.learn_ranges[:3],
                                                  wrist.ranges(branch)]))


class WristIK(IKModel):
    """Learned J1-J3 (``arm``, a 3-joint :class:`SequentialIK` or :class:`GlobalIK`) on the
    wrist centre, J4-J6 in closed form.

    Parameters
    ----------
    robot : the robot (six joints, spherical wrist); its J1-J3 learned ranges are the arm's.
    arm : the untrained 3-joint model of J1-J3.
    branch : the branch (:mod:`mechacell.robotics.branches`) of the data set and of the
        default answer; a shoulder or elbow left out is the one most of the learned
        ranges hold, a wrist left out ``wrist+``.
    """

    scheme = "wrist"
    #: J4 and J6 come back in a window of one turn (see :mod:`~mechacell.robotics.wrist`)
    turn_joints = (3, 5)

    #: the share of each J1-J3 range the data set reaches beyond it on either side (within
    #: the limits): networks fit worst at the edge of their data, so the learned ranges'
    #: edges are kept inside it. On the IRB140 (10,000 samples, 300 LM iterations) the net
    #: alone misses by p99 0.04 mm with it, 0.4-0.8 mm without.
    data_margin = 0.1

    def __init__(self, robot: Robot, arm, branch: str = "wrist+",
                 arm_inputs: dict | None = None):
        # the parameters as given (scikit-learn's rule), then what the wrist scheme derives
        # from them here rather than in fit: its data set is drawn on them before fit
        self.robot, self.arm, self.branch, self.arm_inputs = robot, arm, branch, arm_inputs
        asked = parse_branch(branch)
        self.learning_robot = wrist_robot(robot, branch_text({"wrist": asked.get("wrist", 1)}))
        self.wrist = spherical_wrist(self.learning_robot)
        if "shoulder" not in asked or "elbow" not in asked:
            for part, sign in zip(("shoulder", "elbow"), self._majority(), strict=True):
                asked.setdefault(part, sign)
        asked.setdefault("wrist", 1)
        self.signs = asked
        self.whole_branch = branch_text(asked)
        if arm_inputs is None:
            self.shoulder_offset, self.elevation_centre = self._shoulder_offset(), 0.0
            self.elbow = None
            self.elevation_centre = self._elevation_centre()
            self.elbow = self._elbow_law()
        else:
            self.shoulder_offset = float(arm_inputs["shoulder_offset"])
            self.elevation_centre = float(arm_inputs["elevation_centre"])
            self.elbow = (None if arm_inputs.get("elbow") is None
                          else tuple(float(c) for c in arm_inputs["elbow"]))

    def _apply_params(self, params: dict) -> None:
        """New parameters rebuild what the constructor derives from them (the wrist, the
        whole branch, the arm's input constants): set alone, they would leave it stale."""
        self.__init__(**(self.get_params() | params))

    @property
    def input_constants(self) -> dict:
        """The constants of the arm's inputs (kept in a model file, so a model answers on
        the inputs it was trained on)."""
        return {"shoulder_offset": self.shoulder_offset,
                "elevation_centre": self.elevation_centre,
                "elbow": None if self.elbow is None else list(self.elbow)}

    def _shoulder_offset(self) -> float:
        """The wrist centre's signed distance [m] from the J1 axis's plane through the arm
        (the plane of J1's ``x`` axis; 0 for the IRB140, the Puma's ``d3`` for it).

        Where J2 and J3 are parallel and perpendicular to J1 it is one number whatever
        J2-J3 are: the wrist centre moves on a circle of that radius's tangents as J1
        turns. Measured as the mean over random J1-J3, so an arm that is not planar
        still gets the offset it holds on average (its features stay valid coordinates,
        only less decoupled)."""
        if self.learning_robot.prismatic[0]:
            return 0.0
        r = self.learning_robot.learn_ranges[:3]
        q = np.random.default_rng(1).uniform(r[:, 0], r[:, 1], (256, 3))
        base = self.learning_robot.base
        c = (self.wrist.centre_of_joints(q) - base[:3, 3]) @ base[:3, :3]
        ang = q[:, 0] + self.learning_robot.theta_offset[0]
        return float(np.mean(-c[:, 0] * np.sin(ang) + c[:, 1] * np.cos(ang)))

    def _elevation_centre(self) -> float:
        """The direction [rad] the elevation input is measured about: opposite the widest
        gap in the data set's elevations, so the input's seam (a whole turn) falls where
        no pose of the branch is. An arm whose J2 sweeps over the top (the KR5: -180 to 65
        deg) otherwise has poses on both sides of the seam, and J2 jumps by a turn in
        its input there."""
        if self.learning_robot.prismatic[0]:
            return 0.0
        rb = self.data_robot
        q = self._branch_joints(rb, 8192, seed=2)
        if len(q) < 2:
            return 0.0
        e = np.sort(self._arm_features(rb.fk(q))[:, 4])
        gaps = np.diff(np.concatenate([e, [e[0] + 2 * np.pi]]))
        i = int(np.argmax(gaps))
        return float(np.angle(np.exp(1j * (e[i] + gaps[i] / 2 + np.pi))))

    def _elbow_law(self) -> tuple[float, float, float] | None:
        """``(c0, c1, c2)`` of the law of cosines ``s² = c0 + c1 cos q3 + c2 sin q3`` of the
        shoulder-to-wrist-centre distance ``s``, fitted over random J1-J3 (exact for an
        arm whose J2 and J3 are parallel; None where J3 slides or the fit leaves more
        than 1e-6 of ``s²``'s spread, an arm that is not planar)."""
        if self.learning_robot.prismatic[0] or self.learning_robot.prismatic[2]:
            return None
        q = self._branch_joints(self.learning_robot, 1024, seed=3, arm_only=True)
        if len(q) < 16:
            return None
        s2 = self._arm_features(self.learning_robot.fk(q))[:, 3] ** 2
        a = np.column_stack([np.ones(len(q)), np.cos(q[:, 2]), np.sin(q[:, 2])])
        c, *_ = np.linalg.lstsq(a, s2, rcond=None)
        if np.max(np.abs(a @ c - s2)) > 1e-6 * max(np.ptp(s2), 1e-12) or \
                np.hypot(c[1], c[2]) < 1e-9:
            return None
        return float(c[0]), float(c[1]), float(c[2])

    def _branch_joints(self, robot: Robot, n: int, seed: int,
                       arm_only: bool = False) -> np.ndarray:
        """Joints (at most ``n``, six columns) drawn over ``robot``'s learned ranges and
        kept on the model's branch (the arm's inputs are the branch's: its shoulder side);
        ``arm_only`` holds the wrist at 0."""
        r = robot.learn_ranges[:3] if arm_only else robot.learn_ranges
        q = np.zeros((n, 6))
        q[:, :len(r)] = np.random.default_rng(seed).uniform(r[:, 0], r[:, 1], (n, len(r)))
        return q[self.on_branch(q)]

    def _majority(self) -> tuple[int, int]:
        """The shoulder and elbow branch most of the learned J1-J3 ranges hold."""
        rb = self.learning_robot
        q = np.random.default_rng(0).uniform(rb.learn_ranges[:3, 0], rb.learn_ranges[:3, 1],
                                             (4000, 3))
        shoulder, elbow = arm_signs(self.wrist, q)
        return (1 if np.mean(shoulder >= 0) >= 0.5 else -1,
                1 if np.mean(elbow >= 0) >= 0.5 else -1)

    def data_robot_for(self, robot: Robot) -> Robot:
        return self.data_robot

    def keeps_sample(self):
        return self.on_branch

    @property
    def data_robot(self) -> Robot:
        """The robot whose ranges the data set is drawn in: J1-J3 widened by
        :attr:`data_margin` (within the limits), J4-J6 the wrist's."""
        rb = self.learning_robot
        r = rb.learn_ranges.copy()
        span = r[:3, 1] - r[:3, 0]
        r[:3, 0] = np.maximum(r[:3, 0] - self.data_margin * span, rb.limits[:3, 0])
        r[:3, 1] = np.minimum(r[:3, 1] + self.data_margin * span, rb.limits[:3, 1])
        return replace(rb, learn_ranges=r)

    def on_branch(self, q) -> np.ndarray:
        """(N,) bool: joint vectors (N, 6) on the model's shoulder and elbow branch (its
        data set's rule; the wrist's side is set by the ranges)."""
        shoulder, elbow = arm_signs(self.wrist, np.asarray(q)[:, :3])
        return (shoulder == self.signs["shoulder"]) & (elbow == self.signs["elbow"])

    def _wrist_branch(self, branch: str | None) -> str:
        """The wrist part of an asked branch; a shoulder or elbow other than the model's
        is refused (those need another model, trained on that branch)."""
        if branch is None:
            return branch_text({"wrist": self.signs["wrist"]})
        asked = parse_branch(branch)
        for part in ("shoulder", "elbow"):
            if part in asked and asked[part] != self.signs[part]:
                raise InputError(f"this model learned the {self.whole_branch} branch; the "
                                 f"{branch_text({part: asked[part]})} {part} needs a model "
                                 f"trained on it (its branch)")
        return branch_text({"wrist": asked.get("wrist", self.signs["wrist"])})

    @property
    def layers(self):
        return self.arm.layers

    @property
    def config(self):
        return self.arm.train_config

    @staticmethod
    def n_arm_features(robot: Robot) -> int:
        """How many inputs the arm's networks read (3 where J1 slides, else 5)."""
        return 3 if robot.prismatic[0] else 5

    def _arm_features(self, poses) -> np.ndarray:
        """The arm networks' inputs, from the wrist centre ``c`` in the DH base frame:
        the azimuth about the J1 axis of the arm's plane (from the middle of J1's range,
        so it does not wrap), the reach in that plane and the height, the elbow's angle
        from the straight arm (:attr:`elbow`'s law of cosines on the distance of ``c``
        from the shoulder, frame 1's origin on the J2 axis placed at the azimuth; the
        distance itself where there is no such law), and the elevation of ``c`` from the
        shoulder. J3 is then the elbow's angle plus a constant, up to sign, and J2 the
        elevation less a smooth function of it.

        The arm's plane is offset from the J1 axis by :attr:`shoulder_offset` ``d``: ``c``
        lies on a tangent of the circle of radius ``d``, so the plane's azimuth is ``c``'s
        less ``atan2(d, reach)``, and J1 is that azimuth exactly. On the Puma 560 (``d`` =
        150 mm; 4000 samples, 100 LM iterations) the net alone's J1 error went from p99
        3.1 deg with ``c``'s own azimuth to 0.015 deg. The elevation is a turn about
        :attr:`elevation_centre`, so it does not wrap within the data.

        Measured on the IRB140 (10,000 samples, 300 LM iterations, 1000 random poses on
        the branch), the net alone's p99 position error: Cartesian ``c`` about 13 mm
        (J1 is an arctangent of it), cylinder coordinates 0.8 mm, these five 0.04 mm
        (with :attr:`data_margin`; 0.4 mm without)."""
        base = self.learning_robot.base
        c = (self.wrist.centre(poses) - base[:3, 3]) @ base[:3, :3]
        if self.learning_robot.prismatic[0]:
            return c
        middle = np.mean(self.learning_robot.learn_ranges[0])
        ahead = middle + self.learning_robot.theta_offset[0]
        side = self.signs["shoulder"]
        if side < 0:
            ahead += np.pi
        d = self.shoulder_offset
        reach = np.sqrt(np.maximum(c[:, 0] ** 2 + c[:, 1] ** 2 - d * d, 0.0))
        azimuth = np.angle(np.exp(1j * (np.arctan2(c[:, 1], c[:, 0]) - ahead
                                        - np.arctan2(side * d, reach))))
        f1 = self.learning_robot.frames((azimuth + middle)[:, None], upto=1)
        shoulder = (f1[:, 1, :3, 3] - base[:3, 3]) @ base[:3, :3]
        forward = (f1[:, 1, :3, 0] @ base[:3, :3]) * side
        v = c - shoulder
        elevation = np.arctan2(v[:, 2], np.einsum("ni,ni->n", v, forward))
        centre = self.elevation_centre
        elevation = centre + np.angle(np.exp(1j * (elevation - centre)))
        span = np.linalg.norm(v, axis=1)
        if self.elbow is not None:
            c0, c1, c2 = self.elbow
            # the elbow's angle from its straight line: J3 less a constant, up to sign
            span = np.arccos(np.clip((span * span - c0) / np.hypot(c1, c2), -1.0, 1.0))
        return np.column_stack([azimuth, reach, c[:, 2], span, elevation])

    def arm_dataset(self, dataset: IKDataset) -> IKDataset:
        """The arm's own data set from one of all six joints: J1-J3 against the arm's
        inputs (what its networks train on, and what a search of their layers tries)."""
        return IKDataset(dataset.q[:, :3], self._arm_features(poses_of_features(dataset.x)),
                         dataset.train, dataset.val, dataset.test, dataset.meta)

    def fit(self, dataset: IKDataset, progress=None, checkpoint=None):
        """Train the arm's networks on the wrist centres of ``dataset`` (six joints),
        each kept in ``checkpoint`` as it finishes."""
        if dataset.q.shape[1] != 6:
            raise InputError(f"the wrist scheme needs a data set of all six joints, got "
                             f"{dataset.q.shape[1]}")
        self.arm.fit(self.arm_dataset(dataset), progress=progress, checkpoint=checkpoint)
        self.n_joints_ = 6
        return self

    def is_fitted(self) -> bool:
        return self.arm.is_fitted() and "n_joints_" in vars(self)

    def predict(self, x, branch: str | None = None) -> np.ndarray:
        """All six joints [rad] for pose features ``x`` (N, 9); NaN wrist joints where the
        wrist cannot make the orientation."""
        self.check_fitted()
        poses = poses_of_features(x)
        q_arm = self.arm.predict(self._arm_features(poses))
        return self._with_wrist(q_arm, poses, branch)

    def solve_features(self, x, poses, robot: Robot, margin: float, steps: int = 0,
                       damping: float = 1e-6,
                       branch: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """All six joints for pose features ``x`` (N, 9), J1-J3 refined by ``steps``
        Newton steps toward the wrist centre where it lies inside the learned workspace,
        and the rows outside it (by ``margin`` of a feature's span).

        What :meth:`predict` and :meth:`outside_workspace` give, with the arm's inputs
        found once and the wrist solved once, on ``branch``, after the arm's last step:
        the full pose exact to rounding in two or three steps. Its own wrist centre's
        Newton steps, not ``robot``'s Gauss-Newton (``robot`` and ``damping`` are the base's
        and go unused).
        """
        self.check_fitted()
        poses = poses_of_features(x)
        feats = self._arm_features(poses)
        outside = outside_span(self.arm.x_scaler_, feats, margin)
        q_arm = self.arm.predict(feats)
        inside = ~outside
        if steps and inside.any():
            q_arm[inside] = self._newton(q_arm[inside], poses[inside], steps)
        return self._with_wrist(q_arm, poses, branch), outside

    def _newton(self, q_arm, poses, steps: int, damping: float = 1e-12) -> np.ndarray:
        """``steps`` Newton steps on J1-J3 (N, 3) toward the poses' wrist centres, or
        fewer where every row has converged to rounding."""
        goal = self.wrist.centre(poses)
        q_arm = q_arm.copy()
        for _ in range(steps):
            pc, jac = self.wrist.centre_jacobian(q_arm)
            miss = goal - pc
            if np.all(np.abs(miss) < 1e-13):    # converged to rounding: stop early
                break
            jtj = np.einsum("nki,nkj->nij", jac, jac) + damping * np.eye(3)
            g = np.einsum("nki,nk->ni", jac, miss)
            q_arm = q_arm + np.linalg.solve(jtj, g[:, :, None])[:, :, 0]
        return q_arm

    def _with_wrist(self, q_arm, poses, branch):
        q_wrist, _ = self.wrist.solve(q_arm, poses[:, :3, :3], self._wrist_branch(branch))
        return np.column_stack([q_arm, q_wrist])

    def branches(self) -> list[str]:
        """Every branch this model answers on (its shoulder and elbow, both wrists)."""
        return [self.branch_of(w) for w in ("wrist+", "wrist-")]

    def branches_at(self, q) -> list[str]:
        """The whole branch of each joint vector (N, 6): its shoulder and elbow signs and
        the side of the wrist singularity (theta5's sign); a sign on a singularity (or
        of a row with no answer) counts as +."""
        q = np.nan_to_num(np.asarray(q, dtype=float))       # no answer: any name will do
        shoulder, elbow = arm_signs(self.wrist, q[:, :3])
        wrist = np.sign(np.sin(q[:, 4] + self.learning_robot.theta_offset[4]))
        return [branch_text({"shoulder": int(s or 1), "elbow": int(e or 1),
                             "wrist": int(w or 1)})
                for s, e, w in zip(shoulder, elbow, wrist, strict=True)]

    def branch_of(self, branch: str) -> str:
        """The whole branch an asked one means for this model (``wrist-`` ->
        ``front,elbow+,wrist-``)."""
        wrist = parse_branch(self._wrist_branch(branch))["wrist"]
        return branch_text(self.signs | {"wrist": wrist})

    def joint_ranges(self, robot: Robot | None = None, branch: str | None = None) -> np.ndarray:
        """(6, 2) ranges of the answers on ``branch``: J1-J3 learned, J4-J6 the wrist's."""
        return np.vstack([self.learning_robot.learn_ranges[:3],
                          self.wrist.ranges(self._wrist_branch(branch))])

    def outside_workspace(self, x, margin: float) -> np.ndarray:
        """(N,) bool: poses whose wrist centre lies outside the arm's learned workspace."""
        self.check_fitted()
        return outside_span(self.arm.x_scaler_, self._arm_features(poses_of_features(x)),
                            margin)
