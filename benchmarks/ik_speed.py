"""Learned IK speed: batched inference and refined solutions against roboticstoolbox
``ik_LM`` and ikpy on the same IRB140 poses.

The poses are FK images of random learned joints (J4-J6 held), so every solver has an
exact answer. mechacell: the learned model's guess for all poses at once (numpy), and
the guess refined by Gauss-Newton on the FK. Peers solve the full 6-joint pose one at a
time (their interface). Success: position error < 1e-3 mm.

The second part is the full pose, all six joints (issue 20): a wrist-scheme model
(learned J1-J3 on the wrist centre, the wrist in closed form) of each robot, on poses of
random joints on its branch, against ``ik_LM`` of the same DH model built in
roboticstoolbox (so both read the same joints). Success there: position within 1e-3 mm
and orientation within 0.01 deg, through mechacell's FK for both.

The first part is vendor URDFs (example-robot-data's UR5, UR10, Panda with its hand;
rtb-data's KUKA KR16-2, KR210 L150 and LBR iiwa 14): ``solve_poses(refine=True)`` (the
default scheme's model, then the numeric stage for what it misses) on random poses within
the limits, beside ``ik_LM`` on the same poses.

Run: ``python benchmarks/ik_speed.py [--model MODEL.npz] [--poses 1000000]
[--full-pose irb140,lrmate200ic,Puma560,KR5,Stanford] [--vendor ur5,kr16,...]``;
without a model a small one is trained first (a minute), and a wrist model per robot
for the second part (a minute or two each).
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace

import numpy as np

from mechacell.ik import make_dataset
from mechacell.ik.api import build_model, dataset_for
from mechacell.ik.persist import load_model
from mechacell.ik.refine import solve_poses
from mechacell.ik.training import TrainConfig
from mechacell.robotics import load_robot
from mechacell.robotics.robot import pose_features

TOL = 1e-6


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=None)
    ap.add_argument("--poses", type=int, default=1_000_000)
    ap.add_argument("--refined-poses", type=int, default=100_000)
    ap.add_argument("--peer-poses", type=int, default=200)
    ap.add_argument("--ikpy-poses", type=int, default=20)
    ap.add_argument("--full-pose", default="irb140,lrmate200ic,Puma560,KR5,Stanford",
                    help="robots of the full-pose part (catalog names or roboticstoolbox "
                    "DH model names); '' skips it")
    ap.add_argument("--full-pose-epochs", type=int, default=300)
    ap.add_argument("--vendor", default="ur5,ur10,panda,kr16,kr210,iiwa14",
                    help="vendor URDFs of the vendor-arm part (tests/vendor_urdfs.py's "
                    "names); '' skips it")
    ap.add_argument("--vendor-poses", type=int, default=1000)
    ap.add_argument("--vendor-epochs", type=int, default=100)
    args = ap.parse_args()
    for name in filter(None, args.vendor.split(",")):
        vendor_arm(name, args)
    if args.vendor and not args.full_pose:
        return
    held_wrist(args)
    for name in filter(None, args.full_pose.split(",")):
        full_pose(name, args)


def vendor_arm(name, args):
    """A vendor's URDF: ``solve_poses --refine`` (the default scheme's model: the wrist
    scheme on a spherical wrist, else a sequential model of every joint; then the
    numeric stage for what it misses) on random poses within the limits, beside
    roboticstoolbox's ``ik_LM`` on the first ``--peer-poses`` of them, both judged by
    mechacell's FK of the imported robot (itself held to pinocchio's by the tests)."""
    import sys
    from pathlib import Path

    from mechacell.ik.api import default_scheme
    from mechacell.robotics.robot import learning_every_joint, rotation_angles
    from mechacell.robotics.urdf import read_urdf

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from vendor_urdfs import ARMS, urdf_path

    fname, tip = ARMS[name]
    path = urdf_path(fname)
    rb = read_urdf(path, tip=tip).robot
    scheme = default_scheme(learning_every_joint(rb))
    t0 = time.perf_counter()
    model = build_model(scheme, rb.n_joints, "20,20,20", TrainConfig(epochs=args.vendor_epochs),
                        robot=learning_every_joint(rb) if scheme == "wrist" else None)
    model.fit(dataset_for(model, rb, 10_000, 0))
    w_train = time.perf_counter() - t0
    n = args.vendor_poses
    q = np.random.default_rng(4).uniform(rb.limits[:, 0], rb.limits[:, 1], (n, rb.n_joints))
    poses = rb.fk(q)
    # the first call builds the numeric stage's FK table (once a process, for the
    # robot and ranges), timed apart; the rate is that of the calls after it
    t0 = time.perf_counter()
    solve_poses(model, rb, poses, refine=True)
    w_first = time.perf_counter() - t0
    t0 = time.perf_counter()
    sol = solve_poses(model, rb, poses, refine=True)
    w_ours = time.perf_counter() - t0
    numeric = sum(st == "numeric" for st in sol.stage)
    closed = sum(st == "analytic" for st in sol.stage)
    ours = n / w_ours
    print(f"{name} ({path.name}, tip {tip}, {rb.n_joints} joints; {scheme} model trained "
          f"in {w_train:.0f} s, {args.vendor_epochs} iterations)")
    print(f"  mechacell --refine   : {ours:11.4g} poses/s  success "
          f"{sol.ok.mean() * 100:6.2f} % of {n}  ({closed} by the closed form, {numeric} "
          f"by the numeric stage; the first call {n / w_first:.4g} poses/s)")
    # ik_LM on the flange: these URDFs' tool0 is turned half a turn about z, and ik_LM
    # with that tool frame on the robot calls answers 180 deg off the asked orientation
    # successes; asked for the flange pose (the same problem) it does not. Its tol is on
    # 0.5 |e|^2, so 1e-14 asks |e| below 1.4e-7 (m, rad), within the 1e-3 mm and 0.01 deg
    # both are judged by.
    peer = _as_rtb(replace(rb, tool=np.zeros(3), tool_rotation=np.eye(3)))
    tool = np.eye(4)
    tool[:3, :3], tool[:3, 3] = rb.tool_rotation, rb.tool
    flange = poses @ np.linalg.inv(tool)
    m = min(args.peer_poses, n)
    qs = np.zeros((m, rb.n_joints))
    t0 = time.perf_counter()
    for i in range(m):
        qs[i] = np.asarray(peer.ik_LM(flange[i], tol=1e-14, joint_limits=True)[0])
    w = time.perf_counter() - t0
    got = rb.fk(qs)
    inside = np.all((qs >= rb.limits[:, 0]) & (qs <= rb.limits[:, 1]), axis=1)
    ok = (inside & (np.linalg.norm(got[:, :3, 3] - poses[:m, :3, 3], axis=1) < TOL)
          & (np.rad2deg(rotation_angles(got, poses[:m])) < 0.01))
    print(f"  roboticstoolbox ik_LM: {m / w:11.4g} poses/s  success {ok.mean() * 100:6.2f} % "
          f"of {m}  (refined mechacell is {ours / (m / w):.1f}x faster)")


def _robot(name):
    """A catalog robot, or a roboticstoolbox DH model as a mechacell robot."""
    from mechacell.robotics.robot import Robot
    from mechacell.robotics.robot_file import CATALOG

    if name in CATALOG:
        return load_robot(name)
    import roboticstoolbox as rtb

    m = getattr(rtb.models.DH, name)()
    lim = np.array([(-np.pi, np.pi) if lk.qlim is None else lk.qlim for lk in m.links])
    return Robot(m.name, np.array([lk.offset for lk in m.links]),
                 np.array([lk.d for lk in m.links]), np.array([lk.a for lk in m.links]),
                 np.array([lk.alpha for lk in m.links]), lim,
                 prismatic=np.array([lk.isprismatic for lk in m.links]), base=m.base.A.copy(),
                 tool=m.tool.A[:3, 3].copy(), tool_rotation=m.tool.A[:3, :3].copy())


def _as_rtb(rb):
    """The same standard-DH robot in roboticstoolbox (joints read alike)."""
    import roboticstoolbox as rtb
    from spatialmath import SE3

    tool = np.eye(4)
    tool[:3, :3], tool[:3, 3] = rb.tool_rotation, rb.tool
    links = [rtb.PrismaticDH(theta=rb.theta_offset[k], a=rb.a[k], alpha=rb.alpha[k],
                             offset=rb.d[k], qlim=rb.limits[k]) if rb.prismatic[k] else
             rtb.RevoluteDH(d=rb.d[k], a=rb.a[k], alpha=rb.alpha[k],
                            offset=rb.theta_offset[k], qlim=rb.limits[k])
             for k in range(rb.n_joints)]
    return rtb.DHRobot(links, base=SE3(rb.base, check=False), tool=SE3(tool, check=False))


def full_pose(name, args):
    from mechacell.robotics.robot import learning_every_joint, rotation_angles
    from mechacell.robotics.wrist import has_spherical_wrist

    rb = _robot(name)
    if not has_spherical_wrist(rb):
        print(f"{rb.name}: no spherical wrist, skipped")
        return
    t0 = time.perf_counter()
    model = build_model("wrist", 6, "20,20,20", TrainConfig(epochs=args.full_pose_epochs),
                        robot=learning_every_joint(rb))
    model.fit(dataset_for(model, rb, 10_000, 0))
    w_train = time.perf_counter() - t0
    rw = model.learning_robot
    q = np.random.default_rng(2).uniform(rw.learn_ranges[:, 0], rw.learn_ranges[:, 1],
                                         (4 * args.refined_poses, 6))
    q = q[model.on_branch(q)][:args.refined_poses]
    poses = rw.fk(q)
    model.predict(pose_features(poses[:100]))
    t0 = time.perf_counter()
    net = solve_poses(model, rw, poses)
    w_net = time.perf_counter() - t0
    t0 = time.perf_counter()
    ref = solve_poses(model, rw, poses, refine=True, steps=3)
    w_ref = time.perf_counter() - t0
    first = slice(0, 1000)
    e_net = net.position_error[first] * 1e3
    within = (e_net <= 0.1) & (np.rad2deg(net.orientation_error[first]) <= 0.1)
    print(f"{rw.name}, all six joints (wrist scheme, trained in {w_train:.0f} s, "
          f"{args.full_pose_epochs} LM iterations)")
    print(f"  net alone            : {len(q) / w_net:11.4g} poses/s  <= 0.1 mm and 0.1 deg on "
          f"{within.mean() * 100:5.1f}"
          f" % of 1000 poses; median {np.median(e_net):.3g} mm, p99 "
          f"{np.quantile(e_net, 0.99):.3g} mm, max orientation "
          f"{np.rad2deg(net.orientation_error[first].max()):.2g} deg")
    print(f"  refined (full pose)  : {len(q) / w_ref:11.4g} poses/s  success "
          f"{ref.ok.mean() * 100:5.1f} %  median {np.median(ref.position_error) * 1e3:.2e} mm, "
          f"max orientation {np.rad2deg(ref.orientation_error[ref.ok].max()):.2g} deg")
    try:
        peer = _as_rtb(rw)
    except ImportError:
        print("  roboticstoolbox not installed")
        return
    n = args.peer_poses
    qs = np.zeros((n, 6))
    t0 = time.perf_counter()
    for i in range(n):
        qs[i] = np.asarray(peer.ik_LM(poses[i], tol=1e-12, joint_limits=True)[0])
    w = time.perf_counter() - t0
    got = rw.fk(qs)
    e = np.linalg.norm(got[:, :3, 3] - poses[:n, :3, 3], axis=1)
    ok = (e < TOL) & (np.rad2deg(rotation_angles(got, poses[:n])) < 0.01)
    print(f"  roboticstoolbox ik_LM: {n / w:11.4g} poses/s  success {ok.mean() * 100:5.1f} %  "
          f"median {np.median(e) * 1e3:.2e} mm  refined mechacell is "
          f"{(len(q) / w_ref) / (n / w):.0f}x faster")


def held_wrist(args):
    rb = load_robot("irb140")
    if args.model:
        model, _ = load_model(args.model, robot_sha256=rb.source_hash)
    else:
        print("training a small sequential model (300 LM iterations per joint)...")
        model = build_model("sequential-base", 3, "20,20,20",
                            TrainConfig(epochs=300)).fit(make_dataset(rb, 10_000, 0))
    rng = np.random.default_rng(1)
    q = rng.uniform(rb.learn_ranges[:, 0], rb.learn_ranges[:, 1], (args.poses, 3))
    poses = rb.fk(rb.full_joints(q))
    x = pose_features(poses)

    model.predict(x[:1000])
    t0 = time.perf_counter()
    guess = np.concatenate([model.predict(x[i:i + 100_000]) for i in range(0, len(x), 100_000)])
    w_inf = time.perf_counter() - t0
    head = slice(0, 100_000)
    err_guess = np.linalg.norm(rb.position(rb.full_joints(guess[head])) - poses[head, :3, 3],
                               axis=1)
    nr = args.refined_poses
    t0 = time.perf_counter()
    sol = solve_poses(model, rb, poses[:nr], refine=True, steps=2, tol=TOL)
    w_ref = time.perf_counter() - t0

    print("IRB140, learned J1-J3 (J4-J6 held)")
    print(f"  mechacell inference : {len(x) / w_inf:12.4g} poses/s  median error "
          f"{np.median(err_guess) * 1e3:.2e} mm  (goal >= 1e6 poses/s: "
          f"{'met' if len(x) / w_inf >= 1e6 else 'NOT met'})")
    print(f"  mechacell refined   : {nr / w_ref:12.4g} poses/s  success "
          f"{sol.ok.mean() * 100:5.1f} %  median error {np.median(sol.position_error) * 1e3:.2e}"
          f" mm  (goal >= 1e5 poses/s: {'met' if nr / w_ref >= 1e5 else 'NOT met'})")
    base = nr / w_ref
    try:
        import roboticstoolbox as rtb

        peer = rtb.models.DH.IRB140()
        n = args.peer_poses
        qs = np.zeros((n, 6))
        t0 = time.perf_counter()
        for i in range(n):
            s = peer.ik_LM(poses[i], tol=1e-12, joint_limits=False)
            qr = np.asarray(s[0])
            qs[i] = [qr[0], -qr[1] - math.pi / 2, -qr[2], qr[3], -qr[4], qr[5]]
        w = time.perf_counter() - t0
        e = np.linalg.norm(rb.position(qs) - poses[:n, :3, 3], axis=1)
        print(f"  roboticstoolbox ik_LM: {n / w:11.4g} poses/s  success "
              f"{(e < TOL).mean() * 100:5.1f} %  median error {np.median(e) * 1e3:.2e} mm  "
              f"refined mechacell is {base / (n / w):.0f}x faster")
    except ImportError:
        print("  roboticstoolbox not installed")
    try:
        import sys
        from pathlib import Path

        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from ik_reference import run_ikpy

        n = args.ikpy_poses
        qs, w = run_ikpy(rb, poses[:n])
        e = np.linalg.norm(rb.position(qs) - poses[:n, :3, 3], axis=1)
        print(f"  ikpy                : {n / w:11.4g} poses/s  success "
              f"{(e < TOL).mean() * 100:5.1f} %  median error {np.median(e) * 1e3:.2e} mm  "
              f"refined mechacell is {base / (n / w):.0f}x faster")
    except ImportError as e:
        print(f"  ikpy not available ({e})")


if __name__ == "__main__":
    main()
