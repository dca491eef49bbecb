"""The arm's joint stiffness: the tool point's compliance against roboticstoolbox's
Jacobian of the same URDF, and the identification from static deflections against
measurements made without the model under test: each joint torque from pinocchio's
inverse dynamics with the load as an external force (RNEA, no Jacobian), the springs
deflected by it, and the tool point's displacement and rotation from mechacell's own URDF
forward kinematics at the deflected joints (nonlinear, no linearisation)."""

from __future__ import annotations

import importlib.metadata as md
import json
import re

import numpy as np
import pytest
from typer.testing import CliRunner

from mechacell.cell import (
    ArmDynamics,
    JointStiffness,
    deflection_poses,
    identify_stiffness,
    load_joint_stiffness,
    tool_compliance,
)
from mechacell.cli.main import app
from mechacell.robotics.urdf import read_urdf

pin = pytest.importorskip("pinocchio")

OFFSET = np.array([0.06, 0.0, 0.15])          # off the last axis: a load twists wrist 3
TRUE = np.array([3e4, 3e4, 2e4, 6e3, 6e3, 6e3])
LOADS = 200.0 * np.vstack([np.eye(3), -np.eye(3)])       # +-200 N along each base axis


def _ur5():
    return next(f for f in md.files("example-robot-data")
                if str(f).endswith("ur5_robot.urdf")).locate()


@pytest.fixture(scope="module")
def arm():
    return ArmDynamics.from_urdf(_ur5(), "tool0", offset=OFFSET)


def _meshless(tmp_path):
    """The UR5's URDF without its meshes (roboticstoolbox would look for their package)."""
    text = re.sub(r"<(visual|collision)>.*?</\1>", "", _ur5().read_text(), flags=re.S)
    path = tmp_path / "ur5.urdf"
    path.write_text(text)
    return path


def test_the_tool_compliance_is_roboticstoolboxs_jacobian_through_the_springs(arm, tmp_path):
    """``J K⁻¹ Jᵀ`` with roboticstoolbox's base-frame Jacobian of the same file and tool
    offset, turned into the tool frame by its FK, equals mechacell's (pinocchio's) to
    1e-9 relative at random poses."""
    rtb = pytest.importorskip("roboticstoolbox")
    from spatialmath import SE3

    with pytest.warns(DeprecationWarning):
        peer = rtb.Robot.URDF(str(_meshless(tmp_path)))
    tool = SE3.Trans(*OFFSET)
    rng = np.random.default_rng(11)
    k = JointStiffness(TRUE)
    for q in rng.uniform(-2.5, 2.5, (20, 6)):
        j0 = np.asarray(peer.jacob0(q, end="tool0", tool=tool))[:3]
        rot = np.asarray(peer.fkine(q, end="tool0", tool=tool).R)
        c_peer = rot.T @ (j0 / TRUE) @ j0.T @ rot
        c = tool_compliance(arm, k, q)
        np.testing.assert_allclose(c, c_peer, rtol=0, atol=1e-9 * np.max(np.abs(c_peer)))


class _Bench:
    """A static deflection test of the UR5 with known joint springs, measured without the
    Jacobian: joint torques by RNEA, displacement by mechacell's own FK."""

    def __init__(self, stiffness):
        self.k = np.asarray(stiffness, dtype=float)
        self.model = pin.buildModelFromUrdf(str(_ur5()))
        self.model.gravity.linear[:] = 0.0             # the load alone, as a test tares it
        self.data = self.model.createData()
        self.robot = read_urdf(_ur5(), tip="tool0").robot

    def _point(self, q):
        t = self.robot.fk(q)[0]
        return t[:3, :3] @ OFFSET + t[:3, 3], t[:3, :3]

    def measure(self, q, force):
        """The tool point's displacement [m] and rotation vector [rad], base frame, under
        ``force`` [N] at the tool point."""
        from scipy.spatial.transform import Rotation

        p, r = self._point(q)
        jid = self.model.getJointId("wrist_3_joint")
        pin.forwardKinematics(self.model, self.data, q)
        fext = [pin.Force.Zero() for _ in range(self.model.njoints)]
        fext[jid] = self.data.oMi[jid].actInv(pin.Force(force, np.cross(p, force)))
        tau = pin.rnea(self.model, self.data, q, np.zeros(6), np.zeros(6), fext)
        dq = -np.asarray(tau) / self.k       # RNEA's torque balances the load: the springs
        p2, r2 = self._point(q + dq)         # give way to it
        return np.r_[p2 - p, Rotation.from_matrix(r2 @ r.T).as_rotvec()]


def _campaign(arm, poses, rng, noise=0.01):
    """Every load at every pose, measured, with ``noise`` times each kind's rms added."""
    bench = _Bench(TRUE)
    jac, wrench, meas = [], [], []
    for q in poses:
        j = arm.jacobian(q, world=True)
        for f in LOADS:
            jac.append(j)
            wrench.append(np.r_[f, 0, 0, 0])
            meas.append(bench.measure(q, f))
    meas = np.array(meas)
    sig = [noise * np.sqrt(np.mean(np.sum(meas[:, s] ** 2, axis=1)))
           for s in (slice(0, 3), slice(3, 6))]
    noisy = meas + np.repeat(sig, 3)[None, :] * rng.normal(size=meas.shape)
    return np.array(jac), np.array(wrench), meas, noisy


def test_joint_stiffnesses_come_back_within_2_percent_from_10_designed_poses(arm):
    """10 poses chosen by deflection_poses from a prior within a factor 2, +-200 N along
    each axis, displacement and rotation measured with 1 % noise: every joint within 2 %
    of the truth and within three of its standard deviations; from translations alone
    the wrist is not determined as well (why the rotations are asked for)."""
    rng = np.random.default_rng(2)
    prior = TRUE * 10.0 ** rng.uniform(-0.3, 0.3, 6)
    poses = deflection_poses(arm, prior, 10, forces=LOADS)
    assert poses.shape == (10, 6)
    lo, hi = arm.model.lowerPositionLimit, arm.model.upperPositionLimit
    assert np.all((poses >= lo) & (poses <= hi))
    jac, wrench, clean, noisy = _campaign(arm, poses, rng)
    # the bench's nonlinear kinematics: the +- loads' second order cancels in the fit
    exact = identify_stiffness(jac, wrench, clean)
    np.testing.assert_allclose(exact.stiffness, TRUE, rtol=2e-4)
    fit = identify_stiffness(jac, wrench, noisy)
    err = np.abs(fit.stiffness / TRUE - 1)
    assert np.all(err < 0.02), err
    assert np.all(np.abs(fit.stiffness - TRUE) <= 3 * fit.stiffness_std), (fit.stiffness,
                                                                            fit.stiffness_std)
    assert fit.residual_rms_rad is not None and fit.residual_rms_rad > 0
    shifts = identify_stiffness(jac[:, :3], wrench[:, :3], noisy[:, :3])
    assert shifts.residual_rms_rad is None
    assert np.max(shifts.stiffness_std / shifts.stiffness) > 2 * np.max(
        fit.stiffness_std / fit.stiffness)


def _csv(path, names, poses, loads, meas, rotations=True):
    head = [*names, "fx_n", "fy_n", "fz_n", "dx_um", "dy_um", "dz_um"]
    head += ["rx_urad", "ry_urad", "rz_urad"] if rotations else []
    lines = [",".join(head)]
    for q, f, m in zip(poses, loads, meas, strict=True):
        vals = [*q, *f, *(m[:3] * 1e6)] + ([*(m[3:] * 1e6)] if rotations else [])
        lines.append(",".join(f"{v:.12g}" for v in vals))
    path.write_text("\n".join(lines) + "\n")
    return path


def test_the_cli_identifies_a_stiffness_file_the_structure_reads(arm, tmp_path):
    rng = np.random.default_rng(4)
    poses = deflection_poses(arm, TRUE * 1.5, 10, forces=LOADS)
    jac, wrench, _, noisy = _campaign(arm, poses, rng)
    rows = np.repeat(poses, len(LOADS), axis=0)
    data = _csv(tmp_path / "defl.csv", arm.joint_names, rows, wrench[:, :3], noisy)
    out = tmp_path / "k.toml"
    args = ["cell", "identify-stiffness", str(data), "--robot", str(_ur5()), "--tip", "tool0",
            "--offset-mm", "60,0,150", "--out", str(out), "--json"]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["measurements"] == 60 and doc["residual_rms_urad"] > 0
    k = load_joint_stiffness(out, arm.joint_names)
    np.testing.assert_allclose(k.stiffness, TRUE, rtol=0.02)
    assert k.damping_ratio == 0.05 and "damping_ratio not measured" in out.read_text()
    np.testing.assert_allclose([j["stiffness_nm_per_rad"] for j in doc["joints"]],
                               identify_stiffness(jac, wrench, noisy).stiffness, rtol=1e-6)
    res = CliRunner().invoke(app, args)                 # the file exists: kept
    assert res.exit_code != 0 and "exists" in res.output
    # the structure at a pose from the identified file
    res = CliRunner().invoke(app, ["cell", "structure", str(_ur5()), "--tip", "tool0",
                                   "--stiffness", str(out), "--joints", "0,-1.6,2.4,0,1.5,0",
                                   "--json"])
    assert res.exit_code == 0, res.output


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace("fx_n", "fq_n"), "missing column 'fx_n'"),
    (lambda t: t.replace("rx_urad,", ""), "give all of rx_urad, ry_urad, rz_urad or none"),
    (lambda t: t.replace("shoulder_pan_joint", "pan"), "missing column 'shoulder_pan_joint'"),
    (lambda t: t.splitlines()[0] + "\n", "no measurements"),
    (lambda t: t.replace("\n0", "\nnan", 1), "not a finite number"),
    (lambda t: "\n".join(t.splitlines()[:3]) + "\n", "do not determine"),
    (lambda t: t.replace("\n0", "\n9", 1), "outside its limits"),
])
def test_a_bad_deflection_file_is_one_message(arm, tmp_path, edit, message):
    poses = np.zeros((12, 6))
    poses[:, 1] = -1.0
    poses[:, 4] = np.linspace(0.2, 1.4, 12)
    loads = np.tile(200.0 * np.eye(3), (4, 1))
    good = _csv(tmp_path / "good.csv", arm.joint_names, poses, loads,
                np.full((12, 6), 1e-4)).read_text()
    bad = tmp_path / "bad.csv"
    bad.write_text(edit(good))
    res = CliRunner().invoke(app, ["cell", "identify-stiffness", str(bad), "--robot",
                                   str(_ur5()), "--tip", "tool0", "--offset-mm", "60,0,150",
                                   "--out", str(tmp_path / "k.toml")])
    assert res.exit_code != 0
    assert message in res.output, res.output
    assert "Traceback" not in res.output and not (tmp_path / "k.toml").exists()
