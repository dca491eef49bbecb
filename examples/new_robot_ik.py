"""Describe a new robot in TOML, identify it from a jog file and train its IK.

    python examples/new_robot_ik.py [--out demo_arm_ik.npz]

1. ``examples/data/demo_arm.toml`` describes the arm (standard DH, mm, the joints to learn).
2. ``examples/data/demo_arm_jog.csv`` holds joint-by-joint jogs of a tracked tool point;
   the automatic DH identification recovers a model and the FK validation checks it on the
   four trajectories (mean Euclidean error).
3. A sequential network (base to TCP) learns joints 1-3; its errors on the test set and
   the trajectories are printed, and the model file is written.
"""

import argparse
import os
from dataclasses import replace
from pathlib import Path

import numpy as np

from mechacell.ik.api import build_model, evaluate_model, trajectory_summary
from mechacell.ik.dataset import make_dataset
from mechacell.ik.persist import save_model
from mechacell.ik.training import TrainConfig
from mechacell.robotics import load_robot
from mechacell.robotics.identify import identify_dh, read_jog
from mechacell.robotics.robot_file import read_robot_text
from mechacell.robotics.validation import fk_validation

HERE = Path(__file__).parent / "data"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="demo_arm_ik.npz")
    args = ap.parse_args()
    fast = bool(os.environ.get("MECHACELL_EXAMPLES_FAST"))
    arm = load_robot(HERE / "demo_arm.toml")
    ident = identify_dh(read_jog(HERE / "demo_arm_jog.csv"), name="demo arm (identified)")
    model = replace(ident.robot, learn=arm.learn, learn_ranges=arm.learn_ranges, hold=arm.hold)
    truth = replace(arm, tool=np.array([0.05, 0.0, 0.03]))
    for row in fk_validation(truth, model):
        print(f"FK check {row['name']:9s}: MEE {row['mee_mm'] * 1e3:.2f} um")
    n, epochs = (600, 20) if fast else (10_000, 1000)
    ds = make_dataset(arm, n=n, seed=0)
    ik = build_model("sequential-base", len(arm.learn), None, TrainConfig(epochs=epochs, seed=0))
    ik.fit(ds)
    m = evaluate_model(ik, arm, ds)
    tr = trajectory_summary(m["trajectories"])
    print(f"learned IK: test RMSE {m['test']['rmse_rad']:.2e} rad, trajectory MAE "
          f"{tr['mae_mm_min']:.3f}-{tr['mae_mm_max']:.3f} mm")
    out = Path(args.out)
    if out.exists():
        raise SystemExit(f"{out} exists; choose another --out")
    save_model(ik, out, robot_toml=read_robot_text(str(HERE / "demo_arm.toml"))[0],
               robot_sha256=arm.source_hash, dataset_meta=ds.meta, metrics=m)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
