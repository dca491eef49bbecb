"""Forward kinematics of many joint vectors: the command line, start-up included, and
the library against roboticstoolbox's ``fkine`` on the same vectors.

``mechacell robot fk ROBOT --joints-file Q.csv`` is timed as a user runs it (a fresh
process: interpreter, imports, reading, FK, writing the poses CSV), and one
``robot fk --joints`` call beside it (issue 38: 10^5 vectors under 2 s, one call under
1.5 s). In one process, ``Robot.fk`` (the compiled kernel, its first call excluded) and
roboticstoolbox's ``DHRobot.fkine`` of the same DH model on the same vectors, and the
largest difference between their positions.

Run: ``python benchmarks/fk_batch.py [--robot irb140] [--n 100000]``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from mechacell.robotics import load_robot


def _cli_seconds(args, repeat=3) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "mechacell.cli.main", *args], check=True,
                       capture_output=True)
        best = min(best, time.perf_counter() - t0)
    return best


def _rtb_robot(rb):
    import roboticstoolbox as rtb
    from spatialmath import SE3

    links = [rtb.RevoluteDH(d=rb.d[k], a=rb.a[k], alpha=rb.alpha[k],
                            offset=rb.theta_offset[k]) for k in range(rb.n_joints)]
    tool = np.eye(4)
    tool[:3, :3], tool[:3, 3] = rb.tool_rotation, rb.tool
    return rtb.DHRobot(links, base=SE3(rb.base, check=False), tool=SE3(tool, check=False))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="irb140")
    ap.add_argument("--n", type=int, default=100_000)
    args = ap.parse_args()
    rb = load_robot(args.robot)
    q = np.random.default_rng(0).uniform(rb.limits[:, 0], rb.limits[:, 1],
                                         (args.n, rb.n_joints))
    with tempfile.TemporaryDirectory() as tmp:
        qfile = Path(tmp) / "q.csv"
        with open(qfile, "w") as f:
            f.write(",".join(f"q{k + 1}" for k in range(rb.n_joints)) + "\n")
            np.savetxt(f, q, fmt="%.17g", delimiter=",")
        batch = _cli_seconds(["robot", "fk", args.robot, "--joints-file", str(qfile),
                              "--out", str(Path(tmp) / "p.csv"), "--force"])
        one = _cli_seconds(["robot", "fk", args.robot, "--joints",
                            ",".join("0" for _ in range(rb.n_joints))])
    print(f"command line: {args.n} vectors {batch:.2f} s, one vector {one:.2f} s "
          "(best of 3, start-up included)")
    rb.fk(q[:1])
    for _ in range(16):            # past the first calls, which go through NumPy
        rb.fk(q[:1])
    t0 = time.perf_counter()
    ours = rb.fk(q)
    t_ours = time.perf_counter() - t0
    peer = _rtb_robot(rb)
    t0 = time.perf_counter()
    theirs = peer.fkine(q).A
    t_peer = time.perf_counter() - t0
    theirs = np.asarray(theirs).reshape(-1, 4, 4)
    diff = np.max(np.abs(ours[:, :3, 3] - theirs[:, :3, 3])) * 1e3
    print(f"library: Robot.fk {t_ours * 1e3:.1f} ms, roboticstoolbox fkine "
          f"{t_peer * 1e3:.1f} ms ({t_peer / t_ours:.0f}x), positions within {diff:.2g} mm")


if __name__ == "__main__":
    main()
