"""Reference numerical IK: mechacell against roboticstoolbox-python's ``ik_LM`` (C++) and
ikpy on the same reachable IRB140 poses (full position and orientation, 6 joints).

Each solver starts from its own default: mechacell from its nearest-neighbour table with
restarts, roboticstoolbox from random restarts (its ``slimit``), ikpy from zeros. Success
means position error < 1e-3 mm and orientation error < 1e-3 deg, both measured with
mechacell's FK on the returned joints (roboticstoolbox's joints mapped back to the
thesis's DH convention). Run: ``python benchmarks/ik_reference.py [--poses 1000]``.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from mechacell.robotics import load_robot
from mechacell.robotics.ik_numeric import orientation_error, solve_ik

POS_TOL, ROT_TOL = 1e-6, math.radians(1e-3)


def _score(rb, q, targets):
    t = rb.fk(q)
    pe = np.linalg.norm(t[:, :3, 3] - targets[:, :3, 3], axis=1)
    oe = orientation_error(t[:, :3, :3], targets[:, :3, :3])
    return (pe < POS_TOL) & (oe < ROT_TOL), pe, oe


def run_mechacell(rb, targets):
    solve_ik(rb, targets[:5], joints=range(6), bounds=rb.limits)  # build the seed table
    t0 = time.perf_counter()
    res = solve_ik(rb, targets, joints=range(6), bounds=rb.limits, tol=POS_TOL / 10,
                   rot_tol=ROT_TOL / 10)
    return res.q, time.perf_counter() - t0


def run_rtb(rb, targets):
    import roboticstoolbox as rtb

    peer = rtb.models.DH.IRB140()
    qs = np.zeros((len(targets), 6))
    t0 = time.perf_counter()
    for i, tg in enumerate(targets):
        sol = peer.ik_LM(tg, tol=1e-12, joint_limits=False)
        qr = np.asarray(sol[0])
        qs[i] = [qr[0], -qr[1] - math.pi / 2, -qr[2], qr[3], -qr[4], qr[5]]
    return qs, time.perf_counter() - t0


def run_ikpy(rb, targets):
    from ikpy.chain import Chain
    from ikpy.link import OriginLink, URDFLink

    links = [OriginLink()]
    prev = (0.0, 0.0, 0.0, 0.0)  # the fixed part G_(k-1) = Rz(theta) Tz(d) Tx(a) Rx(alpha)
    for k in range(rb.n_joints):
        th, d, a, al = prev
        links.append(URDFLink(name=f"j{k + 1}", origin_translation=[a * math.cos(th),
                                                                    a * math.sin(th), d],
                              origin_orientation=[al, 0.0, th], rotation=[0, 0, 1],
                              bounds=tuple(rb.limits[k])))
        prev = (rb.theta_offset[k], rb.d[k], rb.a[k], rb.alpha[k])
    th, d, a, al = prev
    links.append(URDFLink(name="tool", origin_translation=[a * math.cos(th), a * math.sin(th), d],
                          origin_orientation=[al, 0.0, th], joint_type="fixed"))
    chain = Chain(links, active_links_mask=[False] + [True] * rb.n_joints + [False])
    qs = np.zeros((len(targets), 6))
    t0 = time.perf_counter()
    for i, tg in enumerate(targets):
        sol = chain.inverse_kinematics(target_position=tg[:3, 3], target_orientation=tg[:3, :3],
                                       orientation_mode="all")
        qs[i] = sol[1:7]
    return qs, time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=1000)
    ap.add_argument("--ikpy-poses", type=int, default=50, help="ikpy is slow: fewer poses")
    args = ap.parse_args()
    rb = load_robot("irb140")
    rng = np.random.default_rng(0)
    targets = rb.fk(rng.uniform(-1.2, 1.2, (args.poses, 6)))  # reachable by construction
    rows = []
    for name, fn, n in (("mechacell (batched LM)", run_mechacell, args.poses),
                        ("roboticstoolbox ik_LM (C++)", run_rtb, args.poses),
                        ("ikpy", run_ikpy, args.ikpy_poses)):
        try:
            q, wall = fn(rb, targets[:n])
        except ImportError as e:
            print(f"  {name}: not installed ({e})")
            continue
        ok, pe, oe = _score(rb, q, targets[:n])
        rows.append((name, wall / n, ok.mean(), np.median(pe), n))
    base = rows[0][1]
    print(f"Full-pose IK on {args.poses} reachable IRB140 poses (ikpy on {args.ikpy_poses})")
    for name, per, succ, med, _n in rows:
        print(f"  {name:28s} {per * 1e6:10.1f} µs/pose  success {succ * 100:5.1f} %  "
              f"median position error {med * 1e3:.2e} mm  time ratio {per / base:7.1f}x")


if __name__ == "__main__":
    main()
