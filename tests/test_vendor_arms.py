"""Arms as their vendors ship them (example-robot-data's URDFs: UR5, UR10, Franka Panda
with its hand): read, FK checked against pinocchio's own URDF reader (an oracle written
apart from mechacell's DH conversion), and ``ik solve --refine`` answering every
reachable pose within the limits, each answer checked through pinocchio's FK.

The learned model here is deliberately small and briefly trained: what it misses, the
numeric stage must solve, so these tests hold the solver, not the network.
"""

from __future__ import annotations

import importlib.metadata as md

import numpy as np
import pytest

from mechacell.ik.api import build_model, dataset_for
from mechacell.ik.refine import solve_poses
from mechacell.ik.training import TrainConfig
from mechacell.robotics.robot import rotation_angles
from mechacell.robotics.urdf import read_urdf

pin = pytest.importorskip("pinocchio")

ARMS = {"ur5": ("ur5_robot.urdf", "tool0"), "ur10": ("ur10_robot.urdf", "tool0"),
        "panda": ("panda.urdf", "panda_hand")}


def _urdf(name: str):
    return next(f for f in md.files("example-robot-data") if str(f).endswith(
        "/" + name)).locate()


class _Pinocchio:
    """Tool poses through pinocchio's model of the same file, joints matched by name."""

    def __init__(self, path, tip, joint_names):
        self.model = pin.buildModelFromUrdf(str(path))
        self.data = self.model.createData()
        self.frame = self.model.getFrameId(tip)
        self.idx = [self.model.joints[self.model.getJointId(n)].idx_q for n in joint_names]

    def fk(self, q):
        out = np.empty((len(q), 4, 4))
        for i, qi in enumerate(q):
            full = pin.neutral(self.model)
            full[self.idx] = qi
            pin.framesForwardKinematics(self.model, self.data, full)
            out[i] = self.data.oMf[self.frame].homogeneous
        return out


@pytest.fixture(scope="module", params=sorted(ARMS))
def arm(request):
    name, tip = ARMS[request.param]
    path = _urdf(name)
    imp = read_urdf(path, tip=tip)
    return request.param, imp, _Pinocchio(path, tip, imp.joints)


def _within_limits(robot, n, seed):
    lim = robot.limits
    return np.random.default_rng(seed).uniform(lim[:, 0], lim[:, 1], (n, robot.n_joints))


def test_the_imported_fk_is_pinocchios(arm):
    """A mimic joint off the chain (the Panda's second finger) does not stop the import."""
    _, imp, ref = arm
    q = _within_limits(imp.robot, 200, 1)
    ours, theirs = imp.robot.fk(q), ref.fk(q)
    assert np.max(np.abs(ours[:, :3, 3] - theirs[:, :3, 3])) < 1e-12
    assert np.max(rotation_angles(ours, theirs)) < 1e-10


def test_ik_solve_refined_answers_every_reachable_pose_within_the_limits(arm):
    name, imp, ref = arm
    robot = imp.robot
    model = build_model("sequential-base", robot.n_joints, "8",
                        TrainConfig(epochs=3, patience=3))
    model.fit(dataset_for(model, robot, n=600, seed=0))
    poses = ref.fk(_within_limits(robot, 300, 2))
    sol = solve_poses(model, robot, poses, refine=True)
    assert sol.ok.mean() >= 0.999, [r for r in sol.reason if r][:5]
    assert "numeric" in sol.stage           # the small model alone misses most
    q = sol.q[sol.ok]
    lim = robot.limits
    assert np.all((q >= lim[:, 0]) & (q <= lim[:, 1]))          # limits are hard
    reached = ref.fk(q)                                          # an FK we did not write
    assert np.max(np.linalg.norm(reached[:, :3, 3] - poses[sol.ok, :3, 3], axis=1)) <= 1e-6
    assert np.max(rotation_angles(reached, poses[sol.ok])) <= np.deg2rad(0.01)


def test_no_answer_is_ok_past_a_hard_limit(arm):
    """Poses made with one joint 0.051 deg past its limit: an answer is ok only with
    every joint within its limits (another solution within them may exist), and it then
    reaches the pose (pinocchio's FK)."""
    _, imp, ref = arm
    robot = imp.robot
    model = build_model("sequential-base", robot.n_joints, "8",
                        TrainConfig(epochs=2, patience=2))
    model.fit(dataset_for(model, robot, n=300, seed=0))
    q = _within_limits(robot, 8, 3)
    j = np.argmin(robot.limits[:, 1] - robot.limits[:, 0])        # the narrowest joint
    q[:, j] = robot.limits[j, 1] + np.deg2rad(0.051)
    poses = ref.fk(q)
    sol = solve_poses(model, robot, poses, refine=True, restarts=4)
    lim = robot.limits
    got = sol.q[sol.ok]
    assert np.all((got >= lim[:, 0]) & (got <= lim[:, 1]))
    if got.size:
        reached = ref.fk(got)
        assert np.max(np.linalg.norm(reached[:, :3, 3] - poses[sol.ok, :3, 3], axis=1)) <= 1e-6
