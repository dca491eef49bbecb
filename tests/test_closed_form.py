"""The closed-form IK of arms with parallel J2-J4 axes (the UR family). Oracles: the
textbook DH product (tests/dh_oracle.py) on Universal Robots' own published DH table
(Hawkins's signs, not those of mechacell's URDF import), and pinocchio's FK of
example-robot-data's UR5 and UR10 files."""

from __future__ import annotations

import numpy as np
import pytest
from dh_oracle import dh_fk
from vendor_urdfs import ARMS, urdf_path

from mechacell.robotics.closed_form import SOLUTIONS, ParallelAxesIK
from mechacell.robotics.robot import Robot, rotation_angles
from mechacell.robotics.urdf import read_urdf

#: Universal Robots' DH table of the UR5 [m, rad] as they publish it
UR5_DH = {"d": [0.089159, 0, 0, 0.10915, 0.09465, 0.0823],
          "a": [0, -0.425, -0.39225, 0, 0, 0],
          "alpha": [np.pi / 2, 0, 0, np.pi / 2, -np.pi / 2, 0]}


def _ur5_published(tool=(0.0, 0.0, 0.0), rpy_z=0.0):
    c, s = np.cos(rpy_z), np.sin(rpy_z)
    base = np.eye(4)
    base[:3, 3] = (0.3, -0.2, 0.5)                        # on a stand, off the origin
    return Robot("ur5-published", np.zeros(6), np.array(UR5_DH["d"]),
                 np.array(UR5_DH["a"]), np.array(UR5_DH["alpha"]),
                 np.tile([-2 * np.pi, 2 * np.pi], (6, 1)), base=base, tool=np.array(tool),
                 tool_rotation=np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]))


def _reach(fk, cand, poses):
    """(N, 8) position + orientation error of each candidate through ``fk``; inf for NaN."""
    n = len(poses)
    flat = cand.reshape(n * SOLUTIONS, -1)
    finite = np.all(np.isfinite(flat), axis=1)
    got = fk(np.where(finite[:, None], flat, 0.0))
    asked = np.repeat(poses, SOLUTIONS, axis=0)
    e = np.linalg.norm(got[:, :3, 3] - asked[:, :3, 3], axis=1) + rotation_angles(got, asked)
    return np.where(finite, e, np.inf).reshape(n, SOLUTIONS)


@pytest.mark.parametrize("tool", [(0, 0, 0), (0.02, -0.01, 0.15)])
def test_every_pose_of_the_published_ur5_is_solved_and_its_joints_are_among_the_answers(tool):
    rb = _ur5_published(tool, rpy_z=0.7)
    closed = ParallelAxesIK.of(rb)
    assert closed is not None
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (300, 6))
    poses = dh_fk(rb, q)
    cand = closed.solve(poses)
    err = _reach(lambda x: dh_fk(rb, x), cand, poses)
    assert np.all(err.min(axis=1) < 1e-10)
    # the joints the poses came from are one of the answers (modulo a turn)
    diff = np.angle(np.exp(1j * (cand - q[:, None, :])))
    assert np.all(np.nanmin(np.max(np.abs(diff), axis=2), axis=1) < 1e-8)
    # a generic pose has all eight
    assert np.mean(np.isfinite(err).sum(axis=1) == SOLUTIONS) > 0.5


@pytest.mark.parametrize("name", ["ur5", "ur10"])
def test_the_vendors_files_are_solved_within_their_limits(name):
    import pinocchio as pin

    fname, tip = ARMS[name]
    path = urdf_path(fname)
    imp = read_urdf(path, tip=tip)
    rb = imp.robot
    closed = ParallelAxesIK.of(rb)
    assert closed is not None
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    frame = model.getFrameId(tip)
    idx = [model.joints[model.getJointId(j)].idx_q for j in imp.joints]

    def fk(q):
        out = np.empty((len(q), 4, 4))
        for i, qi in enumerate(q):
            full = pin.neutral(model)
            full[idx] = qi
            pin.framesForwardKinematics(model, data, full)
            out[i] = data.oMf[frame].homogeneous
        return out

    q = np.random.default_rng(1).uniform(rb.limits[:, 0], rb.limits[:, 1], (200, 6))
    poses = fk(q)
    cand = closed.solve(poses)
    assert np.all(_reach(fk, cand, poses).min(axis=1) < 1e-10)
    ok = np.isfinite(cand).all(axis=2)
    within = (cand >= rb.limits[:, 0]) & (cand <= rb.limits[:, 1])
    assert np.all(within.all(axis=2)[ok])


def test_out_of_reach_is_nan_and_other_shapes_have_no_closed_form():
    rb = _ur5_published()
    far = np.eye(4)[None].copy()
    far[0, :3, 3] = (3.0, 0.0, 0.5)
    assert np.isnan(ParallelAxesIK.of(rb).solve(far)).all()
    for name in ("kr16", "panda", "iiwa14"):
        fname, tip = ARMS[name]
        assert ParallelAxesIK.of(read_urdf(urdf_path(fname), tip=tip).robot) is None
    bent = _ur5_published()
    bent.alpha[2] = 0.01                                  # J3 no longer parallel to J4
    assert ParallelAxesIK.of(bent) is None
