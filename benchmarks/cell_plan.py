"""A toolpath plan at path scale: how many postures a second ``plan_path`` scores, where
the time goes (the IK point after point, the postures' depths where scheduled), serially
and on a local Dask cluster, and what a path of 10^4 points x 72 rotations (issue 40's
target: 10 minutes on 2 cores) would take at that rate.

The depths (the zeroth order per posture) run where scheduled; the IK runs on the
calling process, point after point (each point continues the last one's branches), so
it does not scale with the workers. No peer library plans a robot's posture by its
chatter depth, so the numbers are mechacell's alone; the serial and the local cluster's
plans are checked equal.

Run: ``python benchmarks/cell_plan.py [--points 20] [--rotations 72]``.
"""

from __future__ import annotations

import argparse
import importlib.metadata as md
import logging
import time
from pathlib import Path

import numpy as np

from mechacell.cell import ArmDynamics, load_joint_stiffness, plan_path
from mechacell.machining.files import default_process

ROOT = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=20)
    ap.add_argument("--rotations", type=int, default=72)
    args = ap.parse_args()
    logging.getLogger("mechacell").setLevel(logging.WARNING)
    urdf = next(f for f in md.files("example-robot-data")
                if str(f).endswith("ur5_robot.urdf")).locate()
    arm = ArmDynamics.from_urdf(urdf, "tool0", offset=(0, 0, 0.15))
    k = load_joint_stiffness(ROOT / "examples" / "data" / "ur5_joint_stiffness.toml",
                             arm.joint_names)
    n = args.points
    pts = np.column_stack([np.full(n, 0.45), np.linspace(-0.1, 0.1, n), np.full(n, 0.1)])
    axes, feeds = np.tile([0, 0, -1.0], (n, 1)), np.tile([0, 1.0, 0], (n, 1))
    cut = default_process("spindle-demo")
    plans = {}
    for scheduler in ("serial", "local"):
        t0 = time.perf_counter()
        plans[scheduler] = plan_path(arm, k, pts, axes, feeds, cut, 3000.0,
                                     rotations=args.rotations, max_step=0.5,
                                     scheduler=scheduler)
        dt = time.perf_counter() - t0
        count = sum(plans[scheduler].candidates)
        print(f"{scheduler:6s}: {n} points x {args.rotations} rotations, {count} postures in "
              f"{dt:.1f} s: {count / dt:.0f} postures/s; 10^4 points at this rate: "
              f"{dt / n * 1e4 / 3600:.1f} h")
    same = ([p.depth_m for p in plans["serial"].chosen]
            == [p.depth_m for p in plans["local"].chosen])
    print(f"serial and local plans equal: {same}")


if __name__ == "__main__":
    main()
