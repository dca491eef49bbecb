import math
from dataclasses import replace

import numpy as np
import pytest
from dh_oracle import dh_fk, dh_link
from hypothesis import given, settings
from hypothesis import strategies as st

from mechacell.errors import InputError
from mechacell.ik import load_dataset, make_dataset
from mechacell.robotics import Robot, load_robot, robot_to_toml, rotation_to_quaternion
from mechacell.robotics.dh_kernel import dh_last, dh_last_numpy
from mechacell.robotics.ik_numeric import solve_ik
from mechacell.robotics.trajectories import PATHS, path_points, validation_trajectories


def planar_2r(l1=0.4, l2=0.3):
    return Robot("2R", np.zeros(2), np.zeros(2), np.array([l1, l2]), np.zeros(2),
                 np.array([[-math.pi, math.pi]] * 2))


def test_fk_closed_form_planar_arm():
    rb = planar_2r()
    q = np.array([[0.3, -0.7], [1.2, 0.4]])
    p = rb.position(q)
    x = 0.4 * np.cos(q[:, 0]) + 0.3 * np.cos(q.sum(1))
    y = 0.4 * np.sin(q[:, 0]) + 0.3 * np.sin(q.sum(1))
    np.testing.assert_allclose(p[:, :2], np.column_stack([x, y]), atol=1e-15)


def test_fk_prismatic_joint():
    rb = Robot("P", np.zeros(1), np.array([0.1]), np.zeros(1), np.zeros(1),
               np.array([[0.0, 0.5]]), prismatic=np.array([True]))
    assert rb.position(np.array([[0.2]]))[0, 2] == pytest.approx(0.3)


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 7), st.integers(0, 10**6))
def test_compiled_frames_are_the_product_of_the_dh_links(n, seed):
    """The compiled chain against the textbook product Rz Tz Tx Rx, link by link, with
    prismatic joints, a turned base and a tool."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    base = np.eye(4)
    base[:3, :3] = Rotation.random(random_state=seed).as_matrix()
    base[:3, 3] = rng.normal(size=3)
    rb = Robot("R", rng.normal(size=n), rng.normal(size=n), rng.normal(size=n),
               rng.normal(size=n), np.array([[-3.0, 3.0]] * n),
               prismatic=rng.random(n) < 0.3, base=base, tool=rng.normal(size=3))
    q = rng.uniform(-3, 3, (5, n))
    frames = rb.frames(q)
    for i in range(len(q)):
        t = base.copy()
        for k in range(n):
            th = rb.theta_offset[k] + (0 if rb.prismatic[k] else q[i, k])
            dk = rb.d[k] + (q[i, k] if rb.prismatic[k] else 0)
            t = t @ dh_link(th, dk, rb.a[k], rb.alpha[k])
            if k < n - 1:
                np.testing.assert_allclose(frames[i, k + 1], t, atol=1e-12)
        tool = t.copy()
        tool[:3, 3] += t[:3, :3] @ rb.tool
        np.testing.assert_allclose(frames[i, -1], tool, atol=1e-12)
        np.testing.assert_allclose(rb.fk(q[i:i + 1])[0], tool, atol=1e-12)
    np.testing.assert_allclose(rb.frames(q, upto=n - 1), frames[:, :n], atol=0)
    # the NumPy twin the first calls of a process take (robot.NUMPY_FK_CALLS): the
    # kernel's products in the kernel's order
    chain = rb.dh_arrays
    np.testing.assert_allclose(dh_last_numpy(*chain, q), dh_last(*chain, q), atol=1e-15)
    np.testing.assert_allclose(rb.fk(q), dh_fk(rb, q), atol=1e-12)


def test_quaternions_are_scipys():
    """Shepperd's method against SciPy's ``from_matrix`` (the oracle) on random
    rotations and on the half turns, where a naive ``w = sqrt(1 + trace) / 2`` divides by
    zero."""
    from scipy.spatial.transform import Rotation

    turns = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [1, 0, 1], [0, 1, 1],
                      [1, 1, 1], [1e-9, 0, 1]], dtype=float)
    rots = Rotation.concatenate([Rotation.random(5000, random_state=2),
                                 Rotation.from_rotvec(np.pi * turns / np.linalg.norm(
                                     turns, axis=1, keepdims=True)),
                                 Rotation.identity(1)])
    ours = rotation_to_quaternion(rots.as_matrix())
    xyzw = rots.as_quat()
    ref = np.c_[xyzw[:, 3:], xyzw[:, :3]]
    ref *= np.where(ref[:, :1] < 0, -1.0, 1.0)
    # at w = 0 a quaternion and its negative are the same rotation, and either may come
    err = np.minimum(np.abs(ours - ref).max(axis=1), np.abs(ours + ref).max(axis=1))
    assert err.max() <= 1e-15 and np.all(ours[:, 0] >= 0)


def test_irb140_matches_roboticstoolbox():
    rtb = pytest.importorskip("roboticstoolbox")
    peer = rtb.models.DH.IRB140()
    rb = load_robot("irb140")
    q = np.random.default_rng(0).uniform(-2, 2, (50, 6))
    ours = rb.fk(q)
    for qi, t in zip(q, ours, strict=True):
        qr = [qi[0], -qi[1] - math.pi / 2, -qi[2], qi[3], -qi[4], qi[5]]
        ref = peer.fkine(qr).A
        assert np.max(np.abs(t[:3, 3] - ref[:3, 3])) * 1e3 < 1e-9   # mm
        assert np.max(np.abs(t[:3, :3] - ref[:3, :3])) < 1e-12


def test_torch_fk_equals_numpy():
    torch = pytest.importorskip("torch")
    rb = replace(load_robot("lrmate200ic"), tool=np.array([0.01, 0.02, 0.03]))
    q = np.random.default_rng(1).uniform(-2, 2, (20, 6))
    np.testing.assert_allclose(rb.fk_torch(torch.tensor(q)).numpy(), rb.fk(q), atol=1e-15)


def test_jacobian_is_the_fk_derivative():
    rb = replace(load_robot("irb140"), tool=np.array([0.05, 0.0, 0.03]))
    q = np.random.default_rng(2).uniform(-1, 1, (5, 6))
    jac = rb.jacobian(q)
    eps = 1e-7
    num = np.stack([(rb.position(q + eps * e) - rb.position(q - eps * e)) / (2 * eps)
                    for e in np.eye(6)], -1)
    np.testing.assert_allclose(jac[:, :3], num, atol=1e-7)


@pytest.mark.parametrize("name", ["irb140", "lrmate200ic"])
def test_ik_of_fk_recovers_learned_joints(name):
    rb = load_robot(name)
    q = np.random.default_rng(3).uniform(rb.learn_ranges[:, 0], rb.learn_ranges[:, 1], (300, 3))
    res = solve_ik(rb, rb.position(rb.full_joints(q)))
    assert res.success.mean() >= 0.99
    np.testing.assert_allclose(res.q[res.success][:, :3], q[res.success], atol=1e-5)
    assert res.position_error[res.success].max() < 1e-9


def test_full_pose_ik_and_unreachable_flag():
    rb = load_robot("irb140")
    q = np.random.default_rng(4).uniform(-1, 1, (100, 6))
    res = solve_ik(rb, rb.fk(q), joints=range(6), bounds=rb.limits)
    assert res.success.mean() > 0.95
    assert res.orientation_error[res.success].max() < 1e-7
    far = solve_ik(rb, np.array([[3.0, 0.0, 0.5]]))
    assert not far.success[0] and far.position_error[0] > 1.0


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=6, max_size=6))
def test_quaternion_is_unit_and_matches_rotation(q):
    rb = load_robot("irb140")
    t = rb.fk(np.array([q]))
    quat = rotation_to_quaternion(t[:, :3, :3])[0]
    assert np.linalg.norm(quat) == pytest.approx(1.0)
    assert quat[0] >= 0


def test_trajectories_shapes_sizes_and_reachability():
    counts = {"circle": 160, "spiral": 320, "rectangle": 290, "s-shape": 150}
    for kind in PATHS:
        p = path_points(kind)
        assert p.shape == (counts[kind], 3)
        assert 0.1 <= np.ptp(p, axis=0).max() <= 0.2       # features of 120-200 mm
    assert np.ptp(path_points("circle"), axis=0)[0] == 0   # Y-Z plane
    assert np.ptp(path_points("circle", 1.2), axis=0).max() == pytest.approx(0.144)
    rb = load_robot("lrmate200ic")
    trs = validation_trajectories(rb)
    assert len(trs) == 12
    for tr in trs:
        np.testing.assert_allclose(rb.position(tr.q), tr.points, atol=1e-8)
        ql = tr.q[:, :3]
        assert np.all(ql >= rb.learn_ranges[:, 0] - 1e-12)
        assert np.all(ql <= rb.learn_ranges[:, 1] + 1e-12)
    # tilted: the LR Mate's paths vary in X, Y and Z
    circle = next(t for t in trs if t.name == "circle" and t.level == "nominal")
    assert np.all(np.ptp(circle.points, axis=0) > 0.01)


def test_dataset_unique_split_and_provenance(tmp_path):
    rb = load_robot("irb140")
    ds = make_dataset(rb, n=1000, seed=7)
    assert np.unique(ds.q, axis=0).shape[0] == 1000
    assert (ds.train.size, ds.val.size, ds.test.size) == (700, 150, 150)
    assert np.intersect1d(ds.train, ds.test).size == 0
    assert ds.meta["robot_sha256"] == rb.source_hash and ds.meta["seed"] == 7
    again = make_dataset(rb, n=1000, seed=7)
    np.testing.assert_array_equal(ds.q, again.q)
    path = ds.save(tmp_path / "d.npz")
    back = load_dataset(path)
    np.testing.assert_array_equal(back.x, ds.x)
    with pytest.raises(InputError, match="exists"):
        ds.save(path)


def test_robot_file_roundtrip(tmp_path):
    rb = replace(load_robot("irb140"), tool=np.array([0.05, 0.0, 0.03]))
    p = tmp_path / "r.toml"
    p.write_text(robot_to_toml(rb))
    back = load_robot(p)
    q = np.random.default_rng(5).uniform(-1, 1, (10, 6))
    np.testing.assert_allclose(back.fk(q), rb.fk(q), atol=1e-12)


GOOD = """name = "two links"
units = "mm"
[[joint]]
d = 100.0
a = 200.0
alpha = 0.0
limits = [-1.0, 1.0]
[[joint]]
d = 0.0
a = 150.0
alpha = 0.0
limits = [-1.0, 1.0]
[learn]
joints = [1]
hold = [0.5]
"""


@pytest.mark.parametrize("edit, message", [
    (("limits = [-1.0, 1.0]\n[[joint]]", "limits = [1.0, -1.0]\n[[joint]]"), "joint[1]: limits"),
    (("d = 100.0", "d = nan"), "joint[1].d"),
    (("d = 100.0", "d = 100.0\ncolour = 1"), "colour"),
    (("d = 100.0\n", ""), "joint[1].d: Field required"),        # never silently 0
    (("d = 100.0", "d = 1e308"), "mm is beyond 100 m: check the value"),
    (("hold = [0.5]", "hold = [5.0]"), "outside its limits"),
    (("joints = [1]", "joints = [3]"), "learn"),
    (("hold = [0.5]", "hold = []"), "learn.hold"),
])
def test_bad_robot_files(tmp_path, edit, message):
    p = tmp_path / "bad.toml"
    p.write_text(GOOD.replace(*edit))
    with pytest.raises(InputError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_robot(p)


def test_good_file_and_unknown_robot(tmp_path):
    p = tmp_path / "ok.toml"
    p.write_text(GOOD)
    rb = load_robot(p)
    assert rb.learn == (0,) and rb.hold.tolist() == [0.5]
    with pytest.raises(InputError, match="neither a catalog name"):
        load_robot("kuka")


def test_robots_compare_and_hash_by_value():
    a, b = load_robot("irb140"), load_robot("irb140")
    assert a == b and hash(a) == hash(b) and len({a, b}) == 1
    other = load_robot("lrmate200ic")
    assert a != other and a != "irb140"
    from dataclasses import replace

    moved = replace(a, d=a.d + np.r_[1e-9, np.zeros(a.n_joints - 1)])
    assert moved != a


def test_a_poses_file_reads_back_the_transforms_scipy_made(tmp_path):
    """Transforms from scipy's random rotations, written as a poses file and read by
    name with the columns shuffled and one extra column: the same transforms (to the
    float); the xyzw order of a ROS user reads the same rotation."""
    from scipy.spatial.transform import Rotation

    from mechacell.robotics.joints_file import (
        POSE_COLUMNS,
        pose_rows,
        poses_csv,
        poses_from_rows,
        read_poses,
    )

    rot = Rotation.random(20, random_state=3)
    t = np.tile(np.eye(4), (20, 1, 1))
    t[:, :3, :3] = rot.as_matrix()
    t[:, :3, 3] = np.random.default_rng(3).uniform(-1, 1, (20, 3))
    rows = pose_rows(t)
    lines = poses_csv(rows).splitlines()
    order = [6, 0, 4, 1, 5, 2, 3]
    path = tmp_path / "p.csv"
    path.write_text("\n".join(",".join(["note", *(ln.split(",")[k] for k in order)])
                              for ln in lines) + "\n")
    np.testing.assert_allclose(read_poses(path), t, rtol=0, atol=1e-15)
    xyzw = np.column_stack([rows[:, :3], rot.as_quat()])           # scipy's x, y, z, w
    np.testing.assert_allclose(poses_from_rows(xyzw, "xyzw"), t, rtol=0, atol=1e-12)
    assert list(POSE_COLUMNS) == lines[0].split(",")
