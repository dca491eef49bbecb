"""Learned IK speed: batched inference and refined solutions against roboticstoolbox
``ik_LM`` and ikpy on the same IRB140 poses.

The poses are FK images of random learned joints (J4-J6 held), so every solver has an
exact answer. mechacell: the learned model's guess for all poses at once (numpy), and
the guess refined by Gauss-Newton on the FK. Peers solve the full 6-joint pose one at a
time (their interface). Success: position error < 1e-3 mm.

Run: ``python benchmarks/ik_speed.py [--model MODEL.npz] [--poses 1000000]``; without a
model a small one is trained first (a minute).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from mechacell.ik import make_dataset
from mechacell.ik.api import build_model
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
    args = ap.parse_args()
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
