"""The robot-held spindle's pose-dependent structure (mechacell.cell), against oracles not
derived from it: a two-link planar arm's closed forms (mass matrix, Jacobian, the 2x2
eigenproblem's roots), mechacell's own URDF reader (an FK written apart from pinocchio)
for a vendor arm's Jacobian, a direct inversion of the damped joint-space dynamics for
the receptance, and synthetic deflections from known stiffnesses for the identification."""

from __future__ import annotations

import importlib.metadata as md

import numpy as np
import pytest
from planar_arm import L1, L2, M1, M2, planar_urdf

from mechacell.cell import (
    ArmDynamics,
    JointStiffness,
    arm_modes,
    identify_stiffness,
    load_joint_stiffness,
    static_deflection,
    structure_at,
    tool_compliance,
)
from mechacell.errors import InputError
from mechacell.robotics.urdf import read_urdf
from mechacell.structures import ModalStructure, Mode


def _planar(tmp_path):
    return ArmDynamics.from_urdf(planar_urdf(tmp_path), "tool0")


def _ur5():
    found = [f for f in md.files("example-robot-data") if str(f).endswith("ur5_robot.urdf")]
    return found[0].locate()


def test_a_planar_arm_matches_its_closed_forms(tmp_path):
    arm = _planar(tmp_path)
    q = np.array([0.4, 0.9])
    c2, s1, c1 = np.cos(q[1]), np.sin(q[0]), np.cos(q[0])
    s12, c12 = np.sin(q.sum()), np.cos(q.sum())
    m = np.array([[M1 * L1**2 + M2 * (L1**2 + L2**2 + 2 * L1 * L2 * c2),
                   M2 * (L2**2 + L1 * L2 * c2)],
                  [M2 * (L2**2 + L1 * L2 * c2), M2 * L2**2]])
    np.testing.assert_allclose(arm.mass_matrix(q), m, rtol=1e-7)
    j = np.array([[-L1 * s1 - L2 * s12, -L2 * s12], [L1 * c1 + L2 * c12, L2 * c12],
                  [0.0, 0.0]])
    np.testing.assert_allclose(arm.jacobian(q, world=True)[:3], j, atol=1e-12)
    k = np.array([2.0e5, 8.0e4])
    modes = arm_modes(arm, JointStiffness(k, 0.04), q)
    a, b = np.linalg.det(m), k[0] * m[1, 1] + k[1] * m[0, 0]
    w2 = (b + np.array([-1.0, 1.0]) * np.sqrt(b * b - 4 * a * k[0] * k[1])) / (2 * a)
    np.testing.assert_allclose(modes.freq_hz, np.sqrt(w2) / (2 * np.pi), rtol=1e-7)
    # the static compliance J K^-1 J^T in the tool frame, closed form rotated into it
    rz = np.array([[c12, s12, 0], [-s12, c12, 0], [0, 0, 1.0]])
    np.testing.assert_allclose(tool_compliance(arm, JointStiffness(k), q),
                               rz @ (j / k) @ j.T @ rz.T, atol=1e-15)


@pytest.mark.parametrize("feed_angle", [0.0, 0.7, -2.0])
def test_the_structure_is_the_damped_dynamics_at_the_tool(tmp_path, feed_angle):
    """The modes at the tool point, summed, against (K - w^2 M + i w C)^-1 inverted
    directly in joint space (C the same modal damping), projected on the cutting plane."""
    arm = _planar(tmp_path)
    q = np.array([-0.3, 1.2])
    k, zeta = np.array([2.0e5, 8.0e4]), 0.04
    s = structure_at(arm, JointStiffness(k, zeta), q, feed_angle=feed_angle)
    m = arm.mass_matrix(q)
    modes = arm_modes(arm, JointStiffness(k, zeta), q)
    w_r = 2 * np.pi * modes.freq_hz
    c = m @ modes.joint_shapes @ np.diag(2 * zeta * w_r) @ modes.joint_shapes.T @ m
    j = arm.jacobian(q)[:3]
    p = np.array([[np.cos(feed_angle), np.sin(feed_angle), 0.0],
                  [-np.sin(feed_angle), np.cos(feed_angle), 0.0]])
    freqs = np.array([5.0, 20.0, modes.freq_hz[0], 60.0, modes.freq_hz[1], 400.0])
    got = s.frf(freqs)
    for f, h in zip(freqs, got, strict=True):
        w = 2 * np.pi * f
        want = p @ j @ np.linalg.solve(np.diag(k) - w * w * m + 1j * w * c, j.T) @ p.T
        np.testing.assert_allclose(h, want, rtol=1e-8, atol=1e-14)


def test_a_vendor_arms_jacobian_agrees_with_mechacells_own_fk():
    """UR5 (example-robot-data): pinocchio's world Jacobian against central differences of
    the DH model mechacell reads from the same URDF (its own chain code)."""
    path = _ur5()
    arm = ArmDynamics.from_urdf(path, "tool0")
    rb = read_urdf(path, tip="tool0").robot
    assert arm.n_joints == rb.n_joints == 6
    rng = np.random.default_rng(3)
    for q in rng.uniform(-2.0, 2.0, (5, 6)):
        np.testing.assert_allclose(arm.tool_pose(q)[:3, 3], rb.fk(q[None])[0, :3, 3],
                                   atol=1e-9)
        h = 1e-6
        fd = np.stack([(rb.fk((q + h * e)[None])[0, :3, 3] - rb.fk((q - h * e)[None])[0, :3, 3])
                       / (2 * h) for e in np.eye(6)], axis=1)
        np.testing.assert_allclose(arm.jacobian(q, world=True)[:3], fd, atol=1e-7)
        m = arm.mass_matrix(q)
        assert np.allclose(m, m.T) and np.all(np.linalg.eigvalsh(m) > 0)
    moved = ArmDynamics.from_urdf(path, "tool0", offset=(0.06, 0.0, 0.15))
    t = rb.fk(q[None])[0]
    np.testing.assert_allclose(moved.tool_pose(q)[:3, 3], t[:3, 3] + t[:3, :3] @ [0.06, 0, 0.15],
                               atol=1e-9)


def test_the_ur5s_modes_change_with_the_pose_and_sum_to_its_compliance():
    """A vendor arm at two poses: the low modes move (the robot is the weak structure),
    and the modes' static sum is the direct compliance (a consistency check of the modal
    extraction, not an independent oracle)."""
    arm = ArmDynamics.from_urdf(_ur5(), "tool0")
    stiff = JointStiffness(np.array([3e4, 3e4, 2e4, 6e3, 6e3, 6e3]), 0.05)
    stretched, folded = np.array([0, -0.2, 0.2, 0, 1.5, 0]), np.array([0, -1.6, 2.4, 0, 1.5, 0])
    f1 = arm_modes(arm, stiff, stretched).freq_hz
    f2 = arm_modes(arm, stiff, folded).freq_hz
    assert np.all(np.diff(f1) >= 0) and f1[0] > 0
    assert abs(f1[0] - f2[0]) / f1[0] > 0.05
    for q in (stretched, folded):
        modes = arm_modes(arm, stiff, q)
        w2 = (2 * np.pi * modes.freq_hz) ** 2
        summed = (modes.tool_motion / w2) @ modes.tool_motion.T
        np.testing.assert_allclose(summed, tool_compliance(arm, stiff, q), rtol=1e-8,
                                   atol=1e-14)


def test_the_spindles_modes_join_the_arms_and_turn_with_the_feed(tmp_path):
    arm = _planar(tmp_path)
    tool = ModalStructure((Mode((1.0, 0.0), 900.0, 0.03, 0.5),
                           Mode((0.0, 1.0), 1100.0, 0.03, 0.6)), "spindle")
    s = structure_at(arm, JointStiffness(np.array([2e5, 8e4])), [0.2, 0.5],
                     feed_angle=np.pi / 2, tool=tool)
    assert len(s.modes) == 4
    spindle = {m.freq_hz: m for m in s.modes if m.freq_hz > 500}
    np.testing.assert_allclose(spindle[900.0].unit, (0.0, -1.0), atol=1e-12)   # x is normal
    np.testing.assert_allclose(spindle[1100.0].unit, (1.0, 0.0), atol=1e-12)
    assert spindle[900.0].mass_kg == 0.5


def test_joint_stiffnesses_come_back_from_static_deflections(tmp_path):
    """Synthetic measurements: known stiffnesses, 20 poses, 200 N in random directions,
    1 µm noise on the measured deflection. The fit recovers each stiffness within three of
    its own standard deviations, and those are a few per cent."""
    arm = ArmDynamics.from_urdf(_ur5(), "tool0", offset=(0.06, 0.0, 0.15))   # off-axis
    true = np.array([3e5, 2.5e5, 1.5e5, 5e4, 4e4, 3e4])
    rng = np.random.default_rng(7)
    poses = rng.uniform(-2.0, 2.0, (20, 6))
    jacs = np.array([arm.jacobian(q, world=True) for q in poses])
    forces = 200.0 * rng.normal(size=(20, 3))
    clean = np.array([static_deflection(j, true, f) for j, f in zip(jacs, forces,
                                                                     strict=True)])
    noisy = clean + 1e-6 * rng.normal(size=clean.shape)
    fit = identify_stiffness(jacs, forces, noisy)
    assert np.all(np.abs(fit.stiffness - true) <= 3 * fit.stiffness_std), (fit.stiffness,
                                                                            fit.stiffness_std)
    assert np.all(fit.stiffness_std / true < 0.1)
    assert fit.residual_rms_m == pytest.approx(1e-6, rel=0.3)
    exact = identify_stiffness(jacs, forces, clean)
    np.testing.assert_allclose(exact.stiffness, true, rtol=1e-8)
    with pytest.raises(InputError, match="do not determine"):
        identify_stiffness(jacs[:1], forces[:1], clean[:1])
    on_axis = ArmDynamics.from_urdf(_ur5(), "tool0")       # wrist 3 cannot bend there
    jacs = np.array([on_axis.jacobian(q, world=True) for q in poses])
    with pytest.raises(InputError, match="do not determine"):
        identify_stiffness(jacs, forces, noisy)


def test_a_stiffness_file_names_the_arms_joints(tmp_path):
    arm = _planar(tmp_path)
    path = tmp_path / "k.toml"
    path.write_text('damping_ratio = 0.04\n[[joint]]\nname = "j2"\nstiffness_nm_per_rad = 8e4'
                    '\n[[joint]]\nname = "j1"\nstiffness_nm_per_rad = 2e5\n')
    k = load_joint_stiffness(path, arm.joint_names)
    np.testing.assert_array_equal(k.stiffness, [2e5, 8e4])
    assert k.damping_ratio == 0.04
    path.write_text('[[joint]]\nname = "j1"\nstiffness_nm_per_rad = 2e5\n[[joint]]\n'
                    'name = "j9"\nstiffness_nm_per_rad = 1e5\n')
    with pytest.raises(InputError, match="missing j2; not on the arm: j9"):
        load_joint_stiffness(path, arm.joint_names)
    path.write_text('[[joint]]\nname = "j1"\nstiffness_nm_per_rad = 2e5\n[[joint]]\n'
                    'name = "j1"\nstiffness_nm_per_rad = 1e5\n')
    with pytest.raises(InputError, match="'j1' is given twice"):
        load_joint_stiffness(path, arm.joint_names)
    with pytest.raises(InputError, match="2 finite joint values"):
        arm.mass_matrix([0.1, np.nan])


def test_the_cli_writes_a_pose_structure_the_lobes_read(tmp_path):
    """`cell structure` at a pose, its file through `chatter lobes`: the arm's low modes
    set the border (chatter near their frequencies, far below the spindle's)."""
    import json
    from pathlib import Path

    from typer.testing import CliRunner

    from mechacell.cli.main import app

    root = Path(__file__).resolve().parents[1]
    runner = CliRunner()
    out = tmp_path / "pose.toml"
    args = ["cell", "structure", str(_ur5()), "--tip", "tool0", "--stiffness",
            str(root / "examples" / "data" / "ur5_joint_stiffness.toml"), "--joints",
            "0,-1.6,2.4,0,1.5,0", "--offset-mm", "0,0,150", "--out", str(out), "--json"]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert len(doc["arm_modes_hz"]) == 6 and 5 < doc["arm_modes_hz"][0] < 100
    res = runner.invoke(app, ["chatter", "lobes", "--structure", str(out), "--process",
                              str(root / "src" / "mechacell" / "data" / "machining" /
                                  "processes" / "spindle-demo.toml"), "--rpm", "3000:3000:1",
                              "--json"])
    assert res.exit_code == 0, res.output
    lob = json.loads(res.stdout)
    assert lob["chatter_hz"][0] < 2 * max(doc["arm_modes_hz"])
    res = runner.invoke(app, [a if a != "0,-1.6,2.4,0,1.5,0" else "0,1" for a in args[:-3]])
    assert res.exit_code == 2 and "6 finite joint values" in " ".join(res.output.split())
    assert runner.invoke(app, args).exit_code == 2           # the file exists: never replaced


def test_the_bottleneck_plan_is_the_brute_forces_best():
    """The dynamic programme against every sequence enumerated (small random layers,
    some steps too large)."""
    import itertools

    from mechacell.cell import best_sequence

    rng = np.random.default_rng(11)
    for _ in range(40):
        sizes = rng.integers(1, 4, size=rng.integers(2, 5))
        values = [rng.uniform(0, 1, s) for s in sizes]
        joints = [rng.uniform(-1, 1, (s, 2)) for s in sizes]
        step = 0.9
        best, arg = -np.inf, None
        for combo in itertools.product(*[range(s) for s in sizes]):
            if all(np.max(np.abs(joints[i][combo[i]] - joints[i - 1][combo[i - 1]])) <= step
                   for i in range(1, len(combo))):
                v = min(values[i][c] for i, c in enumerate(combo))
                if v > best:
                    best, arg = v, combo
        choice, worst = best_sequence(values, joints, step)
        if arg is None:
            assert choice is None and worst == -np.inf
            continue
        assert worst == pytest.approx(best)
        assert min(values[i][c] for i, c in enumerate(choice)) == pytest.approx(best)
        assert all(np.max(np.abs(joints[i][choice[i]] - joints[i - 1][choice[i - 1]])) <= step
                   for i in range(1, len(choice)))


def test_the_feed_angle_is_the_feed_seen_in_each_turned_frame():
    from mechacell.cell import tool_frames

    axis, feed = np.array([0.3, -0.2, -1.0]), np.array([1.0, 2.0, 0.5])
    frames, angles = tool_frames([0.1, 0.2, 0.3], axis, feed, np.linspace(0, 6, 7))
    z = axis / np.linalg.norm(axis)
    along = feed - (feed @ z) * z
    along /= np.linalg.norm(along)
    for t, a in zip(frames, angles, strict=True):
        np.testing.assert_allclose(t[:3, :3].T @ t[:3, :3], np.eye(3), atol=1e-12)
        np.testing.assert_allclose(t[:3, 2], z, atol=1e-12)
        seen = np.cos(a) * t[:3, 0] + np.sin(a) * t[:3, 1]
        np.testing.assert_allclose(seen, along, atol=1e-12)


def test_a_path_plan_on_a_vendor_arm_reaches_every_point_within_its_steps():
    """UR5 along a short straight cut: every chosen posture reaches its point with the
    tool axis as asked (checked by mechacell's own DH FK of the URDF, not pinocchio's),
    the joints move less than the bound, and the plan's depth is its worst point's (the
    plan's optimality is the brute-force test's)."""
    from mechacell.cell import plan_path
    from mechacell.machining.files import default_process

    arm = ArmDynamics.from_urdf(_ur5(), "tool0", offset=(0, 0, 0.15))
    rb = read_urdf(_ur5(), tip="tool0").robot
    stiff = JointStiffness(np.array([3e4, 3e4, 2e4, 6e3, 6e3, 6e3]), 0.05)
    # the fourth point lies 3 m out, beyond the arm's reach: said, not a failed plan
    pts = np.array([[0.45, -0.06, 0.1], [0.45, 0.0, 0.1], [0.45, 0.06, 0.1], [3.0, 0.0, 0.1],
                    [0.45, 0.09, 0.1]])
    axes, feeds = np.tile([0, 0, -1.0], (5, 1)), np.tile([0, 1.0, 0], (5, 1))
    plan = plan_path(arm, stiff, pts, axes, feeds, default_process("spindle-demo"), 3000.0,
                     rotations=6, max_step=0.6, starts=3)
    assert len(plan.chosen) == 5 and plan.min_depth_m > 0
    assert plan.unreachable == [3] and plan.chosen[3] is None and plan.candidates[3] == 0
    for p, point in zip(plan.chosen, pts, strict=True):
        if p is None:
            continue
        t = rb.fk(p.q[None])[0]
        np.testing.assert_allclose(t[:3, 3] + t[:3, :3] @ [0, 0, 0.15], point, atol=1e-6)
        np.testing.assert_allclose(t[:3, 2], [0, 0, -1.0], atol=1e-6)
    steps = np.abs(np.diff([p.q for p in plan.chosen[:3]], axis=0))
    assert np.all(steps <= 0.6 + 1e-12)
    reached = [p for p in plan.chosen if p is not None]
    assert plan.min_depth_m == min(p.depth_m for p in reached)
    assert plan.bottlenecks and all(plan.chosen[i].depth_m == plan.min_depth_m
                                    for i in plan.bottlenecks)
    # holding the rotation can only lose depth; the shallowest posture is the floor
    # (at rotation 0 this path has no plan within the step: -inf, said as such)
    assert plan.fixed_depth_m <= plan.best_fixed_depth_m
    assert plan.shallowest_m <= plan.best_fixed_depth_m <= plan.min_depth_m
    assert plan.shallowest_m == min(w for w in plan.worst_m if np.isfinite(w))
    d = plan.as_dict()
    assert d["min_critical_depth_mm"] == pytest.approx(plan.min_depth_m * 1e3)
    assert d["unreachable"] == [3] and d["points"][3] is None
    assert d["best_fixed_rotation_depth_mm"] == pytest.approx(plan.best_fixed_depth_m * 1e3)


def test_the_cli_plans_a_path_into_a_joint_trajectory(tmp_path):
    import csv
    import json
    from pathlib import Path

    from typer.testing import CliRunner

    from mechacell.cli.main import app

    root = Path(__file__).resolve().parents[1]
    out = tmp_path / "traj.csv"
    args = ["cell", "plan", str(_ur5()), "--path",
            str(root / "examples" / "data" / "ur5_slot_path.csv"), "--tip", "tool0",
            "--stiffness", str(root / "examples" / "data" / "ur5_joint_stiffness.toml"),
            "--process", str(root / "src" / "mechacell" / "data" / "machining" /
                             "processes" / "spindle-demo.toml"), "--rpm", "3000",
            "--offset-mm", "0,0,150", "--rotations", "4", "--scheduler", "serial", "--out",
            str(out), "--plot", str(tmp_path / "depth.png"), "--html",
            str(tmp_path / "plan.html"), "--json"]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)                    # the progress is on stderr
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 5 and "shoulder_pan_joint" in rows[0]
    depths = [float(r["critical_depth_mm"]) for r in rows]
    assert min(depths) == pytest.approx(doc["min_critical_depth_mm"], rel=1e-5)
    assert all(w <= d * (1 + 1e-5) and d <= b * (1 + 1e-5) for w, d, b in
               zip(doc["worst_posture_depth_mm"], depths, doc["best_posture_depth_mm"],
                   strict=True))
    assert (tmp_path / "depth.png").stat().st_size > 1000
    page = (tmp_path / "plan.html").read_text()
    assert "bottleneck" in page and "data:image/png;base64," in page
    assert page.count("<tr>") == 1 + 5                       # the head and a row per point
    assert "Holding the rotation about the tool axis at 0°" in page
    assert doc["shallowest_posture_depth_mm"] <= doc["min_critical_depth_mm"]
    assert doc["unreachable"] == []
    assert CliRunner().invoke(app, args).exit_code == 2         # never overwritten


def test_hostile_inputs_to_the_cell_are_one_clear_message(tmp_path):
    from pathlib import Path

    from typer.testing import CliRunner

    from mechacell.cli.main import app

    root = Path(__file__).resolve().parents[1]
    stiff = str(root / "examples" / "data" / "ur5_joint_stiffness.toml")
    base = ["cell", "structure", str(_ur5()), "--tip", "tool0", "--stiffness", stiff]
    for args, words in [
        # mechacell's kinematic UR5 has no <inertial>: no dynamics to speak of
        (["cell", "structure", str(root / "examples" / "data" / "ur5.urdf"), "--tip",
          "tool0", "--stiffness", stiff, "--joints", "0,0,0,0,0,0"], "no mass or inertia"),
        (base + ["--joints", "100,0,0,0,0,0"], "outside its limits"),
        (base + ["--joints", "0,0,0,0,0,0", "--offset-mm", "1,2"], "needs 3 values"),
        (base + ["--joints", "0,0,0,0,0,nan"], "must be finite"),
        (base + ["--joints", "0,0,0,0,0,0", "--out", str(tmp_path / "x.urdf")],
         "must end in .toml"),
        (base + ["--joints", "0,0,0,0,0,0", "--tool-rpy-deg", "0,90"], "needs 3 angles"),
        (base + ["--joints", "0,0,0,0,0,0", "--inertias", str(tmp_path / "none.toml")],
         "link-inertia file not found"),
        (base + ["--joints", "0,0,0,0,0,0", "--inertias", stiff], "joint: Extra inputs"),
        (base + ["--joints", "0,0,0,0,0,0", "--rpm", "3000"], "--rpm needs --process"),
        (base + ["--joints", "0,0,0,0,0,0", "--process", stiff], "teeth: Field required"),
    ]:
        res = CliRunner().invoke(app, args)
        said = " ".join(res.output.split())
        assert res.exit_code == 2 and words in said and "Traceback" not in said, said
    assert not (tmp_path / "x.urdf").exists()
    path = tmp_path / "p.csv"
    path.write_text("x_mm,y_mm,z_mm,axis_x,axis_y,axis_z,feed_x,feed_y,feed_z\n"
                    "450,0,100,0,0,0,0,1,0\n")
    res = CliRunner().invoke(app, ["cell", "plan", str(_ur5()), "--path", str(path), "--tip",
                                   "tool0", "--stiffness", stiff, "--process",
                                   str(root / "src" / "mechacell" / "data" / "machining" /
                                       "processes" / "spindle-demo.toml"), "--rpm", "3000",
                                   "--scheduler", "serial", "--out", str(tmp_path / "t.csv")])
    said = " ".join(res.output.split())
    assert res.exit_code == 2 and "point 1: the tool axis is a zero vector" in said, said
    assert not (tmp_path / "t.csv").exists()


def test_the_cutting_planes_principal_stiffness_is_the_compliances_inverse(tmp_path):
    """Against the planar arm's closed-form compliance: the principal stiffnesses are the
    inverse eigenvalues of the 2x2 plane compliance, their directions its eigenvectors
    (angles from the feed), and a slot's mean force points where its components say."""
    from mechacell.cell import plane_stiffness
    from mechacell.machining.files import default_process
    from mechacell.machining.process import static_force_harmonics

    arm = _planar(tmp_path)
    q, k = np.array([0.4, 0.9]), np.array([2.0e5, 8.0e4])
    c12, s12 = np.cos(q.sum()), np.sin(q.sum())
    s1, c1 = np.sin(q[0]), np.cos(q[0])
    j = np.array([[-L1 * s1 - L2 * s12, -L2 * s12], [L1 * c1 + L2 * c12, L2 * c12]])
    rz = np.array([[c12, s12], [-s12, c12]])
    cp = rz @ (j / k) @ j.T @ rz.T                    # the tool frame is the cutting plane
    w, v = np.linalg.eigh(cp)
    ps = plane_stiffness(arm, JointStiffness(k), q, process=default_process("spindle-demo"))
    np.testing.assert_allclose(ps.stiffness_n_per_m, [1 / w[1], 1 / w[0]], rtol=1e-9)
    weak = np.array([np.cos(ps.directions_rad[0]), np.sin(ps.directions_rad[0])])
    assert abs(weak @ v[:, 1]) == pytest.approx(1.0, abs=1e-9)
    (fx, fy), _ = static_force_harmonics(default_process("spindle-demo"), 3000.0, 1e-3)
    assert ps.force_angle_rad == pytest.approx(np.arctan2(fy, fx))


def test_a_local_dask_cluster_gives_the_serial_plan(tmp_path):
    """The same plan computed here and on a local Dask cluster (equality of the two
    paths through the code; the plan's correctness is the other tests')."""
    from mechacell.cell import plan_path
    from mechacell.machining.files import default_process

    arm = ArmDynamics.from_urdf(_ur5(), "tool0", offset=(0, 0, 0.15))
    stiff = JointStiffness(np.array([3e4, 3e4, 2e4, 6e3, 6e3, 6e3]), 0.05)
    pts = np.array([[0.45, y, 0.1] for y in (-0.05, 0.0, 0.05)])
    axes, feeds = np.tile([0, 0, -1.0], (3, 1)), np.tile([0, 1.0, 0], (3, 1))
    kw = dict(rotations=3, max_step=0.6, starts=2)
    cut = default_process("spindle-demo")
    serial = plan_path(arm, stiff, pts, axes, feeds, cut, 3000.0, **kw)
    spread = plan_path(arm, stiff, pts, axes, feeds, cut, 3000.0, scheduler="local", **kw)
    assert [p.depth_m for p in spread.chosen] == [p.depth_m for p in serial.chosen]
    with pytest.raises(InputError, match="scheduler must be"):
        plan_path(arm, stiff, pts, axes, feeds, cut, 3000.0, scheduler="nowhere", **kw)
    one = plan_path(arm, stiff, pts, axes, feeds, cut, 3000.0, scheduler="local", workers=1,
                    **kw)                       # one worker: serially, no cluster started
    assert [p.depth_m for p in one.chosen] == [p.depth_m for p in serial.chosen]
    for bad, words in ((0, "workers must be"), (2.5, "workers must be")):
        with pytest.raises(InputError, match=words):
            plan_path(arm, stiff, pts, axes, feeds, cut, 3000.0, scheduler="local",
                      workers=bad, **kw)
    with pytest.raises(InputError, match="a running scheduler has its own workers"):
        plan_path(arm, stiff, pts, axes, feeds, cut, 3000.0, scheduler="tcp://h:1",
                  workers=2, **kw)


def test_joint_stiffnesses_come_back_from_tapped_modes_at_several_poses():
    """Synthetic tap tests: the UR5's six natural frequencies at 5 poses from known
    stiffnesses, with 0.5 % noise, from a prior within a factor 2; the fit recovers them
    within 5 % and within three of its standard deviations; exactly without noise. The
    truth is the oracle. With only the 4 lowest modes at 5 poses the fit is not
    determined (a median error of 72 % over 15 draws): refused, saying so."""
    from mechacell.cell import identify_from_modes

    arm = ArmDynamics.from_urdf(_ur5(), "tool0", offset=(0, 0, 0.15))
    true = np.array([4e4, 3e4, 2e4, 8e3, 6e3, 5e3])
    rng = np.random.default_rng(5)
    poses = rng.uniform(-2.0, 2.0, (5, 6))
    clean = [arm_modes(arm, JointStiffness(true), q).freq_hz for q in poses]
    prior = true * 10.0 ** rng.uniform(-0.3, 0.3, 6)      # a datasheet within a factor 2
    exact = identify_from_modes(arm, poses, clean, prior)
    np.testing.assert_allclose(exact.stiffness, true, rtol=1e-6)
    noisy = [f * (1 + 5e-3 * rng.normal(size=f.size)) for f in clean]
    fit = identify_from_modes(arm, poses, noisy, prior)
    assert np.all(np.abs(fit.stiffness / true - 1) < 0.05), fit.stiffness / true
    assert np.all(np.abs(fit.stiffness - true) <= 3 * fit.stiffness_std), (fit.stiffness,
                                                                            fit.stiffness_std)
    with pytest.raises(InputError, match="cannot determine"):
        identify_from_modes(arm, poses[:1], [clean[0][:2]], prior)
    # the 4 lowest modes at the same poses: determined in rank, not in fact
    with pytest.raises(InputError, match="hardly determine joint"):
        identify_from_modes(arm, poses, [f[:4] for f in noisy], prior)


def test_the_pose_sets_regeneration_beside_mode_coupling(tmp_path):
    """`cell structure --process --rpm`: the critical depth is `chatter lobes` on the
    written structure file with the same process, and the mode-coupling depth is the
    lobes with the process file's overlap set to 0, the same at any speed (the lobes'
    own test, tests/test_mode_coupling.py, checks those against the closed form)."""
    import json
    from pathlib import Path

    from typer.testing import CliRunner

    from mechacell.cli.main import app

    root = Path(__file__).resolve().parents[1]
    demo = root / "src" / "mechacell" / "data" / "machining" / "processes" / "spindle-demo.toml"
    runner = CliRunner()
    out = tmp_path / "pose.toml"
    args = ["cell", "structure", str(_ur5()), "--tip", "tool0", "--stiffness",
            str(root / "examples" / "data" / "ur5_joint_stiffness.toml"), "--joints",
            "0,-1.6,2.4,0,1.5,0", "--offset-mm", "0,0,150", "--process", str(demo),
            "--rpm", "3000", "--out", str(out), "--json"]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    cut = json.loads(res.stdout)["chatter"]
    uncoupled = tmp_path / "no-regeneration.toml"
    uncoupled.write_text(demo.read_text() + "\noverlap = 0.0\n")

    def lobes_mm(process, rpm):
        r = runner.invoke(app, ["chatter", "lobes", "--structure", str(out), "--process",
                                str(process), "--rpm", f"{rpm}:{rpm}:1", "--method", "zoa",
                                "--json"])
        assert r.exit_code == 0, r.output
        return json.loads(r.stdout)["critical_depth_mm"][0]

    assert cut["overlap"] == 1.0
    assert cut["critical_depth_mm"] == pytest.approx(lobes_mm(demo, 3000), rel=1e-9)
    for rpm in (1000, 3000, 9000):
        assert cut["mode_coupling_depth_mm"] == pytest.approx(lobes_mm(uncoupled, rpm),
                                                              rel=1e-6)
    assert 10 < cut["mode_coupling_hz"] < 100
    res = runner.invoke(app, [a for a in args if a not in ("--process", str(demo), "--out",
                                                           str(out))])
    assert res.exit_code == 2 and "--rpm needs --process" in res.output


def _damped_poles(arm, k, c, q):
    """The exact modes of ``M θ'' + C θ' + K θ = 0`` (state-space eigenvalues, no modal
    approximation): natural frequencies [Hz] and damping ratios, ascending."""
    m = arm.mass_matrix(q)
    n = k.size
    a = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(m, np.diag(k)), -np.linalg.solve(m, np.diag(c))]])
    lam = np.linalg.eigvals(a)
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(np.abs(lam))]
    return np.abs(lam) / (2 * np.pi), -lam.real / np.abs(lam)


def test_joint_dampings_come_back_from_tapped_damping_ratios(tmp_path):
    """Synthetic tap tests from known joint springs and dampers, their modes the exact
    damped eigenvalues of the joint-space dynamics (the oracle: no modal approximation),
    at 5 poses: the stiffnesses from the frequencies, then the dampings from the ratios
    with 3 % noise within 10 % (0.6 % without noise: the modal projection's own error),
    and a file with those dampings gives each mode's ratio at a new pose within 3 %."""
    from mechacell.cell import identify_damping, identify_from_modes

    arm = ArmDynamics.from_urdf(_ur5(), "tool0", offset=(0, 0, 0.15))
    k = np.array([4e4, 3e4, 2e4, 8e3, 6e3, 5e3])
    c = np.array([30.0, 20.0, 12.0, 2.0, 1.5, 1.0])
    rng = np.random.default_rng(8)
    poses = rng.uniform(-2.0, 2.0, (5, 6))
    taps = [_damped_poles(arm, k, c, q) for q in poses]
    prior = k * 10.0 ** rng.uniform(-0.3, 0.3, 6)
    stiff = identify_from_modes(arm, poses, [f for f, _ in taps], prior)
    np.testing.assert_allclose(stiff.stiffness, k, rtol=0.01)
    known = JointStiffness(stiff.stiffness)
    exact = identify_damping(arm, known, poses, [z for _, z in taps])
    np.testing.assert_allclose(exact.damping, c, rtol=0.01)
    noisy = [z * (1 + 0.03 * rng.normal(size=z.size)) for _, z in taps]
    fit = identify_damping(arm, known, poses, noisy)
    np.testing.assert_allclose(fit.damping, c, rtol=0.10)
    assert np.all(np.abs(fit.damping - c) <= 3 * fit.damping_std + 0.01 * c)
    path = tmp_path / "k.toml"
    path.write_text("".join(f'[[joint]]\nname = "{n}"\nstiffness_nm_per_rad = {kk}\n'
                            f"damping_nms_per_rad = {cc}\n"
                            for n, kk, cc in zip(arm.joint_names, k, fit.damping,
                                                 strict=True)))
    loaded = load_joint_stiffness(path, arm.joint_names)
    q = np.array([0.3, -1.2, 1.9, -0.4, 1.1, 0.2])
    np.testing.assert_allclose(arm_modes(arm, loaded, q).damping_ratio,
                               _damped_poles(arm, k, c, q)[1], rtol=0.03)
    assert len({round(m.damping, 6) for m in structure_at(arm, loaded, q).modes}) > 1
    with pytest.raises(InputError, match="cannot determine"):
        identify_damping(arm, known, poses[:1], [noisy[0][:3]])
    # ratios no positive damping explains (the first mode's cut to a fifth at every pose): the fit
    # would end on the bound of none, said rather than returned
    fifth = [np.r_[z[0] * 0.2, z[1:]] for _, z in taps]
    with pytest.raises(InputError, match="on the bound of no damping"):
        identify_damping(arm, known, poses, fifth)
    path.write_text(path.read_text().replace("damping_nms_per_rad", "# no", 1))
    with pytest.raises(InputError, match="for every joint or for none"):
        load_joint_stiffness(path, arm.joint_names)
    path.write_text("damping_ratio = 0.03\n" + "".join(
        f'[[joint]]\nname = "{n}"\nstiffness_nm_per_rad = 1e4\ndamping_nms_per_rad = 1\n'
        for n in arm.joint_names))
    with pytest.raises(InputError, match="not both"):
        load_joint_stiffness(path, arm.joint_names)
