"""How long ``mechacell ik train`` takes, as a user runs it (a fresh process, start-up
included), and whether ``--time-budget`` is kept.

1. The default training (``--n 10000 --epochs 1000``, the goal on) of six-joint arms:
   the KR16-2 of rtb-data (the wrist scheme: three networks) and the UR5 of
   example-robot-data (a sequential model of six). The issue's bound: 5 min on 2 cores.
2. ``--time-budget MIN`` with the goal off and 10^5 iterations (only the patience rule,
   50 iterations without improvement, and the budget stop a network): the command's
   wall time against the budget (the bound: within 10 %).

Run: ``python benchmarks/ik_train.py [--arms kr16,ur5] [--budget-min 1]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from vendor_urdfs import ARMS, urdf_path  # noqa: E402


def _train(name, extra, folder):
    fname, tip = ARMS[name]
    out = Path(folder) / f"{name}-{len(list(Path(folder).iterdir()))}.npz"
    cmd = [sys.executable, "-m", "mechacell.cli.main", "ik", "train", str(urdf_path(fname)),
           "--tip", tip, "--out", str(out), "--json", *extra]
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if res.returncode:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{res.stderr[-2000:]}")
    return wall, json.loads(res.stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arms", default="kr16,ur5")
    ap.add_argument("--budget-min", type=float, default=1.0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        for name in args.arms.split(","):
            wall, doc = _train(name, [], folder)
            print(f"{name}: default ik train ({doc['scheme']}, {len(doc['layers'])} "
                  f"networks) {wall:.0f} s wall ({'within' if wall <= 300 else 'OVER'} "
                  f"5 min); test RMSE {doc['test']['rmse_rad']:.3g} rad")
        name = args.arms.split(",")[-1]
        budget = args.budget_min * 60
        wall, doc = _train(name, ["--time-budget", f"{args.budget_min:g}", "--goal", "0",
                                  "--epochs", "100000"], folder)
        print(f"{name}: --time-budget {args.budget_min:g} min, goal off, 10^5 iterations: "
              f"{wall:.1f} s wall, {100 * (wall - budget) / budget:+.1f} % of the budget "
              f"({'within' if abs(wall - budget) <= 0.1 * budget else 'NOT within'} 10 %)")


if __name__ == "__main__":
    main()
