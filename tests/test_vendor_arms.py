"""Arms as their vendors ship them (example-robot-data's URDFs: UR5, UR10, Franka Panda
with its hand; roboticstoolbox's rtb-data, from ROS-Industrial: KUKA KR16-2, KR210 L150,
LBR iiwa 14 R820): read, FK checked against pinocchio's own URDF reader (an oracle written
apart from mechacell's DH conversion), and ``ik solve --refine`` answering every
reachable pose within the limits, each answer checked through pinocchio's FK.

The learned model here is deliberately small and briefly trained: what it misses, the
numeric stage must solve, so these tests hold the solver, not the network.
"""

from __future__ import annotations

import numpy as np
import pytest
from vendor_urdfs import ARMS
from vendor_urdfs import urdf_path as _urdf

from mechacell.ik.api import build_model, dataset_for
from mechacell.ik.refine import solve_poses
from mechacell.ik.training import TrainConfig
from mechacell.robotics.robot import rotation_angles
from mechacell.robotics.urdf import read_urdf

pin = pytest.importorskip("pinocchio")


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
    assert {"numeric", "analytic"} & set(sol.stage)      # the small model alone misses most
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


@pytest.mark.parametrize("command", [
    ["robot", "fk", "{urdf}", "--joints", "0.1,-1,1,0.2,0.3,0.4", "--json"],
    ["robot", "validate", "{urdf}", "--json"],
    ["robot", "trajectories", "{urdf}", "--plot", "{tmp}/t.png", "--json"],
    ["robot", "export-urdf", "{urdf}", "--out", "{tmp}/e.urdf", "--json"],
    ["ik", "dataset", "{urdf}", "--n", "200", "--out", "{tmp}/d.npz", "--json"],
])
def test_tip_names_the_tool_link_wherever_a_urdf_is_the_robot(command, tmp_path):
    """The UR5's file has three leaves (base, ee_link, tool0): every command taking a
    robot asks for --tip, and with it reads the chain to that link (fk against
    pinocchio's frame of the same name)."""
    import json

    from typer.testing import CliRunner

    from mechacell.cli.main import app

    path = _urdf("ur5_robot.urdf")
    args = [a.format(urdf=path, tmp=tmp_path) for a in command]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 2 and "--tip" in res.output and "Traceback" not in res.output
    res = CliRunner().invoke(app, [*args, "--tip", "tool0"])
    assert res.exit_code == 0, res.output
    if command[1] == "fk":
        imp = read_urdf(path, tip="tool0")
        ref = _Pinocchio(path, "tool0", imp.joints).fk(np.array([[0.1, -1, 1, 0.2, 0.3, 0.4]]))
        assert np.allclose(json.loads(res.stdout)["position_mm"], ref[0, :3, 3] * 1e3,
                           atol=1e-9)
    res = CliRunner().invoke(app, ["robot", "fk", "irb140", "--joints", "0,0,0,0,0,0",
                                   "--tip", "tool0"])
    assert res.exit_code == 2 and "--tip" in res.output and "not a URDF" in res.output


@pytest.mark.parametrize("name", ["kr16", "kr210"])
def test_a_one_branch_wrist_model_solves_the_poses_of_every_branch(name):
    """The wrist scheme learns one shoulder, elbow and wrist side. Without a branch asked,
    a pose made on another is still solved (the numeric stage takes an answer on any
    branch within the robot's ranges), each answer checked through pinocchio's FK; with
    the model's branch asked, none is off it."""
    from mechacell.robotics.robot import learning_every_joint

    fname, tip = ARMS[name]
    path = _urdf(fname)
    imp = read_urdf(path, tip=tip)
    robot, ref = imp.robot, _Pinocchio(path, tip, imp.joints)
    model = build_model("wrist", 6, "8", TrainConfig(epochs=3, patience=3),
                        robot=learning_every_joint(robot))
    model.fit(dataset_for(model, robot, n=600, seed=0))
    made = _within_limits(robot, 300, 5)
    assert (~model.on_branch(made)).mean() > 0.3          # many made on other branches
    poses = ref.fk(made)
    sol = solve_poses(model, robot, poses, refine=True)
    assert sol.ok.mean() >= 0.999, [r for r in sol.reason if r][:5]
    q = sol.q[sol.ok]
    assert np.all((q >= robot.limits[:, 0]) & (q <= robot.limits[:, 1]))
    reached = ref.fk(q)
    assert np.max(np.linalg.norm(reached[:, :3, 3] - poses[sol.ok, :3, 3], axis=1)) <= 1e-6
    assert np.max(rotation_angles(reached, poses[sol.ok])) <= np.deg2rad(0.01)
    named = model.branches_at(q)
    own = model.branch_of(None)
    assert len(set(named)) > 1 and own in named
    shoulder_elbow = [b.rsplit(",", 1)[0] for b in named]
    assert np.array_equal(model.on_branch(q), [s == own.rsplit(",", 1)[0]
                                               for s in shoulder_elbow])
    asked = solve_poses(model, robot, poses, refine=True, branch=own)
    assert asked.ok.any() and model.on_branch(asked.q[asked.ok]).all()
    assert asked.ok.sum() < sol.ok.sum()


def test_ik_train_and_solve_a_vendor_urdf_name_each_answers_branch(tmp_path):
    """ik train --tip on the KR16's file (the wrist scheme by default, one branch), then
    ik solve --refine on poses made on every branch: all ok, each row naming the branch
    its own joints lie on."""
    import json

    from typer.testing import CliRunner

    from mechacell.cli.main import app
    from mechacell.ik.persist import load_model
    from mechacell.robotics.joints_file import pose_rows, poses_csv

    fname, tip = ARMS["kr16"]
    path = _urdf(fname)
    model_file = tmp_path / "kr16.npz"
    res = CliRunner().invoke(app, ["ik", "train", str(path), "--tip", tip, "--epochs", "3",
                                   "--n", "600", "--out", str(model_file)])
    assert res.exit_code == 0, res.output
    robot = read_urdf(path, tip=tip).robot
    poses = robot.fk(_within_limits(robot, 40, 6))
    (tmp_path / "p.csv").write_text(poses_csv(pose_rows(poses)))
    res = CliRunner().invoke(app, ["ik", "solve", str(model_file), "--poses",
                                   str(tmp_path / "p.csv"), "--refine", "--json"])
    assert res.exit_code == 0, res.output
    rows = json.loads(res.stdout)["solutions"]
    assert len(rows) == 40 and all(r["ok"] for r in rows)
    model = load_model(model_file)[0]
    q = np.array([r["joints_rad"] for r in rows])
    assert [r["branch"] for r in rows] == model.branches_at(q)
    assert len({r["branch"] for r in rows}) > 1


def test_validate_accepts_a_perfect_jog_of_the_shipped_ur5_urdf(tmp_path):
    """examples/data/ur5.urdf's tool0 is turned half a turn about z from the last DH
    frame. A jog of a point fixed to the flange (made with pinocchio's FK of the file,
    the offset in tool0's frame) must validate with no error: the tool point is fitted
    and applied in one frame (fitted in tool0's and applied in the DH frame, the error
    was twice the offset, 94.34 mm)."""
    import json
    from pathlib import Path

    from typer.testing import CliRunner

    from mechacell.cli.main import app
    from mechacell.robotics.identify import JogData, write_jog

    path = Path(__file__).resolve().parents[1] / "examples" / "data" / "ur5.urdf"
    imp = read_urdf(path, tip="tool0")
    ref = _Pinocchio(path, "tool0", imp.joints)
    lim = imp.robot.limits
    home = np.array([0.2, -1.2, 1.3, -0.8, 1.1, 0.3])
    joint, q = [], []
    for j in range(6):
        sweep = np.tile(home, (30, 1))
        sweep[:, j] = home[j] + np.linspace(-0.6, 0.6, 30)
        joint.append(np.full(30, j))
        q.append(np.clip(sweep, lim[:, 0], lim[:, 1]))
    q = np.concatenate(q)
    frames = ref.fk(q)
    offset = np.array([0.04, -0.025, 0.0])                    # in tool0's frame
    p = frames[:, :3, 3] + frames[:, :3, :3] @ offset
    write_jog(tmp_path / "jog.csv", JogData(np.concatenate(joint), q, p))
    res = CliRunner().invoke(app, ["robot", "validate", str(path), "--tip", "tool0", "--jog",
                                   str(tmp_path / "jog.csv"), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["model"] == "identified", doc
    assert doc["tool_point"]["jog_rms_mm"] < 1e-6
    assert doc["max_mee_mm"] < 1e-6


def test_joint_names_go_from_urdf_to_the_robot_file_and_back(tmp_path):
    """The Panda's joint names survive import-urdf, the robot file and export-urdf; the
    exported file read by pinocchio (joints by those names) has the imported FK. Hostile
    names (quotes, a newline, '--', markup) round-trip too."""
    from typer.testing import CliRunner

    from mechacell.cli.main import app
    from mechacell.robotics import load_robot
    from mechacell.robotics.urdf import robot_to_urdf

    fname, tip = ARMS["panda"]
    path = _urdf(fname)
    toml, back = tmp_path / "panda.toml", tmp_path / "panda.urdf"
    for args in (["robot", "import-urdf", str(path), "--tip", tip, "--out", str(toml)],
                 ["robot", "export-urdf", str(toml), "--out", str(back)]):
        res = CliRunner().invoke(app, args)
        assert res.exit_code == 0, res.output
    names = [f"panda_joint{k}" for k in range(1, 8)]
    assert list(load_robot(toml).joint_names) == names
    imp = read_urdf(path, tip=tip)
    assert list(read_urdf(back).robot.joint_names) == names
    q = _within_limits(imp.robot, 50, 8)
    theirs = _Pinocchio(back, "tool0", names).fk(q)
    assert np.max(np.abs(theirs[:, :3, 3] - imp.robot.fk(q)[:, :3, 3])) < 1e-12

    from dataclasses import replace

    odd = ['a "quoted" one', "two\nlines", "dash--dash", "<b>&amp;</b>", "ünï",
           "tool0_joint", "j'7"]
    named = replace(imp.robot, joint_names=tuple(odd))
    (tmp_path / "odd.urdf").write_text(robot_to_urdf(named))
    assert list(read_urdf(tmp_path / "odd.urdf").robot.joint_names) == odd
    from mechacell.robotics import robot_to_toml
    from mechacell.robotics.robot_file import robot_from_toml

    assert list(robot_from_toml(robot_to_toml(named)).joint_names) == odd


def test_ik_train_says_when_a_joint_learned_little(tmp_path):
    """The UR5's every joint spans +-2 pi: a briefly trained sequential model explains
    almost none of its joints (R^2 near 0 on the test poses), and ik train says so for
    each, on stderr and under "warnings" in --json; the IRB140's J1 (one turn, an
    azimuth) is learned well enough in as short a run, and not named."""
    import json

    from typer.testing import CliRunner

    from mechacell.cli.main import app
    from mechacell.ik.persist import load_model

    def train(robot, *extra):
        out = tmp_path / f"{len(list(tmp_path.iterdir()))}.npz"
        res = CliRunner().invoke(app, ["ik", "train", str(robot), *extra, "--epochs", "10",
                                       "--n", "1000", "--out", str(out), "--json"])
        assert res.exit_code == 0, res.output
        return json.loads(res.stdout), load_model(out)[1]

    doc, meta = train(_urdf("ur5_robot.urdf"), "--tip", "tool0")
    r2 = [b["r2"] for b in meta["metrics"]["test"]["per_joint"]]
    named = [int(w.split(" ")[0][1:]) for w in doc["warnings"]]
    assert named == [j + 1 for j, r in enumerate(r2) if r < 0.5] and len(named) >= 3
    doc, _ = train("irb140")
    assert not any(w.startswith("J1 ") for w in doc["warnings"])


@pytest.mark.parametrize("name", ["iiwa14", "panda"])
def test_the_validation_trajectories_are_placed_for_a_seven_joint_arm(name):
    """The placement grid moves J2 and J3 with the later joints at mid-range: the iiwa
    then stands straight (J4 = 0) and reaches no placement, so ik train trained all
    seven networks and exited 2. Now a placement is found over every learned range,
    and each trajectory's reference joints reach its points through pinocchio's FK."""
    from mechacell.robotics.trajectories import validation_trajectories

    fname, tip = ARMS[name]
    path = _urdf(fname)
    imp = read_urdf(path, tip=tip)
    ref = _Pinocchio(path, tip, imp.joints)
    trs = validation_trajectories(imp.robot)
    assert len(trs) == 12
    lim = imp.robot.limits
    for tr in trs:
        assert np.all((tr.q >= lim[:, 0]) & (tr.q <= lim[:, 1]))
        reached = ref.fk(tr.q)[:, :3, 3]
        assert np.max(np.linalg.norm(reached - tr.points, axis=1)) < 1e-6
