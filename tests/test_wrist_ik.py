"""All six joints (issue 20): the closed-form spherical wrist, configuration branches, the
wrist scheme (learned J1-J3 on the wrist centre) and its commands."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from mechacell.cli.main import app
from mechacell.errors import InputError
from mechacell.ik.api import build_model, dataset_for, default_scheme
from mechacell.ik.dataset import make_dataset
from mechacell.ik.persist import load_model, save_model
from mechacell.ik.refine import solve_poses
from mechacell.ik.training import TrainConfig
from mechacell.robotics import load_robot, rotation_to_quaternion
from mechacell.robotics.branches import arm_signs, branch_text, parse_branch
from mechacell.robotics.robot import Robot, learning_every_joint, rotation_angles
from mechacell.robotics.wrist import has_spherical_wrist, spherical_wrist

runner = CliRunner()


def _rtb(model) -> Robot:
    from test_urdf import rtb_robot

    rtb = pytest.importorskip("roboticstoolbox")
    return rtb_robot(getattr(rtb.models.DH, model)())


def _robots():
    turned = Rotation.from_euler("xyz", [0.3, -0.2, 1.1]).as_matrix()
    yield load_robot("irb140")
    yield load_robot("lrmate200ic")
    yield replace(load_robot("irb140"), tool=np.array([0.01, -0.02, 0.05]),
                  tool_rotation=turned)
    yield _rtb("Puma560")
    yield _rtb("KR5")


@pytest.mark.parametrize("rb", list(_robots()), ids=lambda r: r.name)
@pytest.mark.parametrize("branch", ["wrist+", "wrist-"])
def test_the_closed_form_wrist_makes_every_orientation(rb, branch):
    w = spherical_wrist(rb)
    q = np.random.default_rng(0).uniform(rb.limits[:, 0], rb.limits[:, 1], (500, 6))
    t = rb.fk(q)
    # the wrist centre is fixed in the tool frame and depends on J1-J3 only
    np.testing.assert_allclose(w.centre(t), w.centre_of_joints(q[:, :3]), atol=1e-15)
    qw, _ = w.solve(q[:, :3], t[:, :3, :3], branch)
    back = rb.fk(np.column_stack([q[:, :3], qw]))
    assert np.max(np.linalg.norm(back[:, :3, 3] - t[:, :3, 3], axis=1)) < 1e-12
    assert np.max(rotation_angles(back, t)) < 1e-10
    # on the sampled joints' own branch the answer is those joints (a turn apart at most)
    side = np.sign(np.sin(q[:, 4] + rb.theta_offset[4])) == (1 if branch == "wrist+" else -1)
    turn = np.angle(np.exp(1j * (qw[side] - q[side, 3:])))
    assert np.max(np.abs(turn)) < 1e-9
    # and within the limits (a wrist whose limits span less than a turn, the Puma's J4,
    # gets values outside them for the other branch's poses: the solve flags those)
    r = w.ranges(branch)
    mine = qw[side]
    assert np.all((mine >= r[:, 0] - 1e-9) & (mine <= r[:, 1] + 1e-9))


def test_an_arm_without_a_spherical_wrist_is_told_why():
    ur5 = _rtb("UR5")
    assert not has_spherical_wrist(ur5)
    with pytest.raises(InputError, match="d5"):
        spherical_wrist(ur5)
    assert default_scheme(learning_every_joint(ur5)) == "sequential-base"
    assert default_scheme(learning_every_joint(load_robot("irb140"))) == "wrist"
    assert default_scheme(load_robot("irb140")) == "sequential-base"   # J1-J3, the thesis


def test_branch_names_round_trip_and_bad_ones_are_refused():
    assert parse_branch("front,elbow-,wrist+") == {"shoulder": 1, "elbow": -1, "wrist": 1}
    assert branch_text(parse_branch("wrist-,back")) == "back,wrist-"
    for bad, msg in (("sideways", "unknown branch"), ("front,back", "twice"), (",", "names")):
        with pytest.raises(InputError, match=msg):
            parse_branch(bad)


def test_the_branches_are_the_sides_of_the_singularities():
    """On the IRB140 (identity base) the shoulder is the side of the J1 axis the wrist
    centre is on, and the elbow the sign of cos(q3): it stretches flat at q3 = +-pi/2."""
    rb = load_robot("irb140")
    w = spherical_wrist(rb)
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (2000, 3))
    shoulder, elbow = arm_signs(w, q)
    c = w.centre_of_joints(q)
    ahead = c[:, 0] * np.cos(q[:, 0]) + c[:, 1] * np.sin(q[:, 0])
    np.testing.assert_array_equal(shoulder, np.sign(ahead))
    np.testing.assert_array_equal(elbow, np.sign(np.cos(q[:, 2])))
    assert 0.2 < np.mean(shoulder < 0) < 0.8


@pytest.fixture(scope="module")
def wrist_model():
    rb = load_robot("irb140")
    model = build_model("wrist", 6, "12,12", TrainConfig(epochs=60), robot=rb)
    ds = dataset_for(model, rb, n=2000, seed=0)
    return model.fit(ds), ds


def _reachable(model, n, seed=3):
    rb = model.learning_robot
    q = np.random.default_rng(seed).uniform(rb.learn_ranges[:, 0], rb.learn_ranges[:, 1],
                                            (4 * n, 6))
    return q[model.on_branch(q)][:n]


def test_the_wrist_data_set_holds_one_branch(wrist_model):
    model, ds = wrist_model
    assert model.branch_of(None) == "front,elbow+,wrist+"
    assert model.on_branch(ds.q).all()
    assert np.all(np.sin(ds.q[:, 4]) >= 0)


def test_the_wrist_scheme_makes_the_orientation_exactly_and_refines_the_whole_pose(
        wrist_model):
    model, _ = wrist_model
    rb = model.learning_robot
    poses = rb.fk(_reachable(model, 300))
    raw = solve_poses(model, rb, poses)
    # the closed form makes the orientation whatever the networks' error on J1-J3
    assert np.max(raw.orientation_error) < 1e-10
    ref = solve_poses(model, rb, poses, refine=True)
    assert ref.ok.mean() >= 0.99
    assert np.max(ref.position_error[ref.ok]) < 1e-9
    assert np.max(np.rad2deg(ref.orientation_error[ref.ok])) < 1e-8
    # the other wrist branch reaches the same poses with other joints
    other = solve_poses(model, rb, poses, refine=True, branch="wrist-")
    assert other.ok.mean() >= 0.99
    both = ref.ok & other.ok
    assert np.all(np.sin(other.q[both, 4]) <= 0) and np.all(np.sin(ref.q[both, 4]) >= 0)


def test_turned_poses_are_reached_not_falsely_flagged(wrist_model):
    """The issue's case for a model that covers the wrist: a valid pose turned about the
    tool z is another reachable pose, and its answer reaches that turn."""
    model, _ = wrist_model
    rb = model.learning_robot
    poses = rb.fk(_reachable(model, 100))
    for deg in (5.0, 10.0, 60.0):
        turned = poses.copy()
        turned[:, :3, :3] = poses[:, :3, :3] @ Rotation.from_euler("z", deg,
                                                                      degrees=True).as_matrix()
        sol = solve_poses(model, rb, turned, refine=True)
        reached = rb.fk(sol.q[sol.ok])
        assert sol.ok.mean() > 0.9
        assert np.max(rotation_angles(reached, turned[sol.ok])) < 1e-9


def test_unreachable_poses_and_other_branches_are_flagged(wrist_model):
    model, _ = wrist_model
    rb = model.learning_robot
    far = rb.fk(_reachable(model, 2))
    far[:, :3, 3] = [[2.0, 2.0, 2.0], [0.0, 0.0, -3.0]]
    sol = solve_poses(model, rb, far, refine=True)
    assert not sol.ok.any() and all("outside" in r for r in sol.reason)
    with pytest.raises(InputError, match="back shoulder needs a model"):
        solve_poses(model, rb, far, branch="back,wrist-")



def test_near_answers_on_the_branch_and_the_turn_of_the_asked_joints(wrist_model):
    """``solve_near``: the oracle is the joints each pose was made from. Asked near them
    (within 0.05 rad), the answer is them, on their branch; asked near the other wrist's
    answer, that one; asked a turn of J6 away (its limits span two), the answer turns."""
    from mechacell.ik.nearest import solve_near

    model, _ = wrist_model
    rb = model.learning_robot
    q = _reachable(model, 12, seed=5)
    poses = rb.fk(q)
    rng = np.random.default_rng(0)
    for k in range(len(q)):
        near = q[k] + rng.uniform(-0.05, 0.05, 6)
        got = solve_near(model, rb, poses[k:k + 1], near, refine=True)
        assert got.solutions.ok[0] and got.branch[0] == model.branch_of(None)
        np.testing.assert_allclose(got.solutions.q[0], q[k], atol=1e-6)
        assert got.distance[0] == pytest.approx(np.linalg.norm(got.solutions.q[0] - near))
    other = solve_poses(model, rb, poses, refine=True, branch="wrist-")
    assert other.ok.all()
    for k in range(len(q)):
        got = solve_near(model, rb, poses[k:k + 1], other.q[k], refine=True)
        assert got.branch[0] == model.branch_of("wrist-")
        np.testing.assert_allclose(got.solutions.q[0], other.q[k], atol=1e-6)
    turned = q.copy()
    turned[:, 5] += np.where(q[:, 5] < 0, 2 * np.pi, -2 * np.pi)   # still within ±2 pi
    got = solve_near(model, rb, poses, turned[0], refine=True)
    assert got.solutions.ok[0]
    np.testing.assert_allclose(got.solutions.q[0], turned[0], atol=1e-6)
    with pytest.raises(InputError) as err:
        solve_near(model, rb, poses, q[0, :3], refine=True)
    assert err.value.parameter == "near"


def test_cli_solves_near_the_asked_joints(trained_cli):
    path, _ = trained_cli
    rb = learning_every_joint(load_robot("irb140"))
    q = np.array([0.3, 0.6, -0.2, 0.4, 0.9, -0.3])
    t = rb.fk(q[None])[0]
    pose = ",".join(f"{v:.12g}" for v in [*(t[:3, 3] * 1e3),
                                          *rotation_to_quaternion(t[None, :3, :3])[0]])
    near = ",".join(f"{v:.6g}" for v in q + 0.02)
    res = runner.invoke(app, ["ik", "solve", str(path), "--pose", pose, "--refine",
                              "--near", near, "--json"])
    assert res.exit_code == 0, res.output
    (sol,) = json.loads(res.stdout)["solutions"]
    assert sol["ok"] and sol["branch"] == "front,elbow+,wrist+"
    np.testing.assert_allclose(sol["joints_rad"], q, atol=1e-6)
    assert sol["distance_from_near"] == pytest.approx(0.02 * np.sqrt(6), rel=1e-3)
    bad = runner.invoke(app, ["ik", "solve", str(path), "--pose", pose, "--near", near,
                              "--branch", "wrist-"])
    assert bad.exit_code == 2 and "--near" in bad.output

def test_a_saved_wrist_model_answers_the_same(wrist_model, tmp_path):
    model, ds = wrist_model
    path = save_model(model, tmp_path / "w.npz", robot_toml=_irb140_text(),
                      robot_sha256=load_robot("irb140").source_hash, dataset_meta=ds.meta)
    back, _ = load_model(path)
    assert back.scheme == "wrist" and back.branch_of(None) == model.branch_of(None)
    assert back.input_constants == model.input_constants
    x = ds.x[ds.test]
    np.testing.assert_array_equal(back.predict(x), model.predict(x))
    np.testing.assert_array_equal(back.joint_ranges(branch="wrist-"),
                                  model.joint_ranges(branch="wrist-"))


def _irb140_text() -> str:
    from mechacell.robotics.robot_file import read_robot_text

    return read_robot_text("irb140")[0]


@pytest.fixture(scope="module")
def trained_cli(tmp_path_factory):
    path = tmp_path_factory.mktemp("wcli") / "w.npz"
    res = runner.invoke(app, ["ik", "train", "irb140", "--all-joints", "--layers", "10,10",
                              "--n", "1200", "--epochs", "30", "--out", str(path), "--json"])
    return path, res


def test_cli_trains_all_six_joints_with_the_wrist_by_default(trained_cli):
    path, res = trained_cli
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["scheme"] == "wrist" and out["learn_joints"] == [1, 2, 3, 4, 5, 6]
    assert out["branch"] == "front,elbow+,wrist+"
    ev = runner.invoke(app, ["ik", "eval", str(path), "--json"])
    assert ev.exit_code == 0, ev.output
    assert json.loads(ev.stdout)["scheme"] == "wrist"


def test_cli_solves_every_branch_and_refuses_what_the_model_lacks(trained_cli, tmp_path):
    path, _ = trained_cli
    rb = load_robot("irb140")
    t = rb.fk([[0.2, 0.7, -0.3, 0.4, 0.9, -0.5]])[0]
    qt = rotation_to_quaternion(t[None, :3, :3])[0]
    pose = ",".join(f"{v:.12f}" for v in [*(t[:3, 3] * 1e3), *qt])
    res = runner.invoke(app, ["ik", "solve", str(path), "--pose", pose, "--refine",
                              "--branch", "all", "--json"])
    assert res.exit_code == 0, res.output
    sols = json.loads(res.stdout)["solutions"]
    assert [s["branch"] for s in sols] == ["front,elbow+,wrist+", "front,elbow+,wrist-"]
    assert all(s["ok"] and s["orientation_error_deg"] < 0.01 for s in sols)
    assert sols[0]["joints_rad"] == pytest.approx([0.2, 0.7, -0.3, 0.4, 0.9, -0.5], abs=1e-6)
    res = runner.invoke(app, ["ik", "solve", str(path), "--pose", pose, "--refine",
                              "--tool-axis-free", "--json"])
    assert res.exit_code == 0, res.output
    free = json.loads(res.stdout)["solutions"][0]
    assert free["ok"] and {"tool_axis_angle_deg", "manipulability", "limit_margin"} <= free.keys()
    assert free["limit_margin"] >= 0.05 and free["manipulability"] > 0
    for args, msg in ((["--branch", "back"], "needs a model trained on it"),
                      (["--branch", "wrist"], "unknown branch")):
        res = runner.invoke(app, ["ik", "solve", str(path), "--pose", pose, *args])
        assert res.exit_code == 2 and msg in res.output, res.output
    res = runner.invoke(app, ["ik", "export", str(path), "--onnx", str(tmp_path / "w.onnx")])
    assert res.exit_code == 2 and "closed form" in res.output


def test_cli_refuses_the_wrist_where_there_is_none(tmp_path):
    res = runner.invoke(app, ["ik", "train", "irb140", "--scheme", "wrist", "--n", "100",
                              "--epochs", "1", "--out", str(tmp_path / "m.npz")])
    # J1-J3 learned from the file: the wrist scheme widens to all six itself
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["ik", "train", "irb140", "--branch", "wrist-", "--scheme",
                              "global", "--out", str(tmp_path / "g.npz")])
    assert res.exit_code == 2 and "--branch is for the wrist scheme" in res.output
    from mechacell.robotics.robot_file import robot_to_toml

    (tmp_path / "ur5.toml").write_text(robot_to_toml(_rtb("UR5")))
    res = runner.invoke(app, ["ik", "train", str(tmp_path / "ur5.toml"), "--scheme", "wrist",
                              "--out", str(tmp_path / "u.npz")])
    assert res.exit_code == 2 and "no spherical wrist" in res.output, res.output


@pytest.fixture(scope="module")
def side_spindle():
    """An IRB140 carrying its spindle across the flange (tool z along the flange's x), as
    milling cells do: the turn about the tool axis then moves the whole arm."""
    rb = replace(load_robot("irb140"), tool=np.array([0.12, 0.0, 0.08]),
                 tool_rotation=Rotation.from_euler("y", 90, degrees=True).as_matrix())
    model = build_model("wrist", 6, "12,12", TrainConfig(epochs=60), robot=rb)
    return model.fit(dataset_for(model, rb, n=2000, seed=1))


def test_the_tool_axis_turn_keeps_the_axis_and_gains_manipulability(side_spindle):
    from mechacell.ik.tool_axis import limit_margin, manipulability, solve_tool_axis_free

    model = side_spindle
    rb = model.learning_robot
    poses = rb.fk(_reachable(model, 40, seed=7))
    asked = solve_poses(model, rb, poses, refine=True)
    free = solve_tool_axis_free(model, rb, poses, refine=True, n_angles=72)
    sol = free.solutions
    assert sol.ok.mean() >= asked.ok.mean() and sol.ok.mean() > 0.9
    reached = rb.fk(sol.q[sol.ok])
    # the position and the tool axis are kept; only the turn about it changed
    assert np.max(np.linalg.norm(reached[:, :3, 3] - poses[sol.ok, :3, 3], axis=1)) < 1e-9
    axis = np.einsum("ni,ni->n", reached[:, :3, 2], poses[sol.ok, :3, 2])
    assert np.min(axis) > 1 - 1e-12
    np.testing.assert_allclose(free.manipulability[sol.ok],
                               manipulability(rb, sol.q[sol.ok]), rtol=1e-12)
    np.testing.assert_allclose(free.limit_margin, limit_margin(rb, sol.q), rtol=1e-12)
    # where the asked turn was a clear answer, the chosen one is at least as dexterous
    mine = asked.ok & (limit_margin(rb, asked.q) >= 0.05) & sol.ok & (free.limit_margin >= 0.05)
    assert mine.sum() > 10
    before = manipulability(rb, asked.q[mine])
    assert np.all(free.manipulability[mine] >= before * (1 - 1e-9))
    assert np.mean(free.manipulability[mine] / before) > 1.05


def test_a_pose_whose_every_turn_the_model_misses_goes_to_the_numeric_stage():
    """The turn search sends to the numeric stage only the poses the model reaches at no
    turn: here a one-iteration model without Gauss-Newton steps misses every turn, and
    the multi-start stage reaches them (its oracle: the robot's FK)."""
    from mechacell.ik.tool_axis import turn_candidates

    rb = learning_every_joint(load_robot("irb140"))
    model = build_model("wrist", 6, "4", TrainConfig(epochs=1), robot=rb)
    model.fit(dataset_for(model, rb, n=300, seed=0))
    rw = model.learning_robot
    poses = rw.fk(_reachable(model, 3, seed=5))
    alone = turn_candidates(model, rw, poses, n_angles=8, refine=True, steps=0,
                            numeric=False)
    assert not alone.ok.any()
    both = turn_candidates(model, rw, poses, n_angles=8, refine=True, steps=0)
    assert both.ok.any(axis=1).all()
    sol = both.solutions
    assert {sol.stage[i] for i in np.flatnonzero(sol.ok)} == {"numeric"}
    from mechacell.robotics.wrist import rotations_z

    asked = np.repeat(poses, 8, axis=0)
    asked[:, :3, :3] = asked[:, :3, :3] @ np.tile(rotations_z(both.psi), (3, 1, 1))
    reached = rw.fk(sol.q[sol.ok])
    asked = asked[sol.ok]
    assert np.max(np.linalg.norm(reached[:, :3, 3] - asked[:, :3, 3], axis=1)) < 1e-6
    assert np.max(rotation_angles(reached, asked)) < np.deg2rad(0.01)


def test_the_tool_axis_freedom_needs_every_joint(wrist_model):
    from mechacell.ik.tool_axis import solve_tool_axis_free

    rb = load_robot("irb140")
    seq = build_model("sequential-base", 3, "4", TrainConfig(epochs=2))
    seq.fit(make_dataset(rb, n=200))
    with pytest.raises(InputError, match="holds J4, J5, J6"):
        solve_tool_axis_free(seq, rb, rb.fk(rb.full_joints([[0.1, 0.5, 0.1]])))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["irb140", "lrmate200ic", "Puma560"])
def test_the_net_alone_on_the_thesis_robots_and_the_puma(name):
    """Issue 20's acceptance, all six joints: the net alone within 0.1 mm and 0.1 deg on
    >= 99 % of 1000 random reachable poses (100 % on the three, and on the KR5 and the
    Stanford arm in benchmarks/ik_speed.py, with 300 LM iterations, p99 0.008-0.035 mm,
    since the arm's inputs follow the shoulder offset, the elbow's angle and the
    elevation's gap; before, the LR Mate reached 97.8-98.6 % and the Puma 0.1 %),
    refined within 1e-3 mm and 0.01 deg, every pose out of reach flagged. Trained on
    5000 poses for 150 iterations, about a minute each with two at once on the 2-core VM:
    measured 100 %, 100 % and 99.9 % within, p99 0.022, 0.026 and 0.045 mm (on 10,000
    poses for 300 iterations, 2-3 minutes each, 100 % on the three)."""
    share = 0.99
    rb = learning_every_joint(load_robot(name) if name in ("irb140", "lrmate200ic")
                              else _rtb(name))
    model = build_model("wrist", 6, None, TrainConfig(epochs=150), robot=rb)
    model.fit(dataset_for(model, rb, n=5000, seed=0))
    rw = model.learning_robot
    poses = rw.fk(_reachable(model, 1000, seed=11))
    net = solve_poses(model, rw, poses)
    within = (net.position_error <= 1e-4) & (net.orientation_error <= np.deg2rad(0.1))
    assert within.mean() >= share, np.quantile(net.position_error, 0.99)
    ref = solve_poses(model, rw, poses, refine=True)
    assert ref.ok.mean() >= 0.999
    assert np.max(ref.position_error[ref.ok]) <= 1e-6
    assert np.max(ref.orientation_error[ref.ok]) <= np.deg2rad(0.01)
    far = poses[:50].copy()
    # 3 m from the base along each pose's own direction: beyond every arm's reach
    p = far[:, :3, 3] - rw.base[:3, 3]
    far[:, :3, 3] = rw.base[:3, 3] + 3.0 * p / np.linalg.norm(p, axis=1, keepdims=True)
    assert not solve_poses(model, rw, far, refine=True).ok.any()


@pytest.mark.parametrize("name", ["irb140", "Puma560", "KR5"])
def test_the_arm_inputs_make_j1_and_j3_exact(name):
    """The wrist centre lies on a tangent of the shoulder offset's circle, so the arm's
    first input is J1 itself (less its range's middle) on both shoulder sides (the Puma's
    offset is its d3), and the elbow input is J3 less a constant, up to sign."""
    from mechacell.robotics.robot import learning_every_joint

    rb = load_robot(name) if name == "irb140" else _rtb(name)
    for side in ("front", "back"):
        model = build_model("wrist", 6, "4", TrainConfig(epochs=1),
                            robot=learning_every_joint(rb), branch=side)
        rw = model.learning_robot
        q = np.random.default_rng(5).uniform(rw.learn_ranges[:, 0], rw.learn_ranges[:, 1],
                                             (4000, 6))
        q = q[model.on_branch(q)][:300]
        assert len(q) > 50
        f = model._arm_features(rw.fk(q))
        azimuth = f[:, 0] + np.mean(rw.learn_ranges[0])
        np.testing.assert_allclose(np.angle(np.exp(1j * (azimuth - q[:, 0]))), 0, atol=1e-9)
        # the elbow input is J3's angle from the straight arm (law of cosines), up to sign
        c0, c1, c2 = model.elbow
        np.testing.assert_allclose(f[:, 3], np.abs(np.angle(np.exp(
            1j * (q[:, 2] - np.arctan2(c2, c1))))), atol=1e-6)
        # the elevation's seam lies outside the data set's elevations
        seam = model.elevation_centre + np.pi
        assert np.min(np.abs(np.angle(np.exp(1j * (f[:, 4] - seam))))) > 0.05
    if name == "Puma560":
        assert abs(abs(model.shoulder_offset) - rb.d[2]) < 1e-12


def test_a_model_file_without_arm_inputs_reads_the_inputs_it_was_trained_on(wrist_model,
                                                                            tmp_path):
    """Files written before the inputs were kept: no shoulder offset, the elevation about
    0, the distance for the elbow (the inputs those models learned)."""
    import json as _json

    from mechacell.ik.persist import LEGACY_ARM_INPUTS

    model, ds = wrist_model
    path = save_model(model, tmp_path / "w.npz", robot_toml=_irb140_text(),
                      robot_sha256=load_robot("irb140").source_hash, dataset_meta=ds.meta)
    z = dict(np.load(path))
    meta = _json.loads(str(z["meta"]))
    del meta["arm_inputs"]
    z["meta"] = np.array(_json.dumps(meta))
    np.savez(tmp_path / "old.npz", **z)
    back, _ = load_model(tmp_path / "old.npz")
    assert back.arm_inputs == LEGACY_ARM_INPUTS
    q = _reachable(model, 20)
    rb = model.learning_robot
    f = back._arm_features(rb.fk(q))
    shoulder = rb.frames(q, upto=1)[:, 1, :3, 3]
    distance = np.linalg.norm(model.wrist.centre_of_joints(q[:, :3]) - shoulder, axis=1)
    np.testing.assert_allclose(f[:, 3], distance, rtol=1e-9)
    assert np.all(np.abs(f[:, 4]) <= np.pi)


@pytest.mark.slow
def test_cli_searches_the_wrist_schemes_arm(tmp_path):
    """--search ga on the wrist scheme tunes the arm's networks on the arm's inputs, in
    studies of their own, and the model keeps the direction the search chose."""
    out = tmp_path / "g.npz"
    res = runner.invoke(app, ["ik", "train", "irb140", "--all-joints", "--n", "400",
                              "--epochs", "5", "--search", "ga", "--trials", "2",
                              "--search-epochs", "3", "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    got = json.loads(res.stdout)
    assert got["scheme"] == "wrist"
    studies = sorted(got["search"]["trials"])
    assert [k.rsplit("-wrist-", 1)[1] for k in studies] == ["seq-J1", "seq-J2", "seq-J3"]
    model, _ = load_model(out)
    assert model.scheme == "wrist"
    assert f"sequential-{model.arm.order}" == got["search"]["scheme"]
    assert [list(x) for x in model.layers] == got["layers"]


def test_set_params_rebuilds_what_the_constructor_derives():
    """A new branch through set_params gives the model that branch (not the old one's
    derived wrist and signs): the same as a model built with it."""
    rb = load_robot("irb140")
    model = build_model("wrist", 6, "5", TrainConfig(epochs=1), robot=rb)
    model.set_params(branch="wrist-")
    fresh = build_model("wrist", 6, "5", TrainConfig(epochs=1), robot=rb, branch="wrist-")
    assert model.branch_of(None) == fresh.branch_of(None)
    assert model.branch_of(None).endswith("wrist-")
    np.testing.assert_array_equal(model.learning_robot.learn_ranges,
                                  fresh.learning_robot.learn_ranges)
