"""Stability lobes: mechacell's full discretization against a plain NumPy one.

The 1-DOF benchmark of the semi-discretization papers (N = 2, Kt = 6e8, Kn = 2e8 N/m²,
922 Hz, ζ = 0.011, 0.03993 kg; flexible in x) at a/D = 0.05 down-milling, 200 speeds in
5000-25000 rpm. Both compute the critical depth per speed by the same root search
(``stability._bracket``: a geometric bracket from a quarter of the ZOA floor at the first
speed, from the previous speed's border at the next ones; then Brent) on the spectral
radius of a full-discretization monodromy matrix:

* mechacell: ``sdm_lobes`` (second order, exact free flight, nodes at tooth entry and
  exit, displacement-only history, compiled kernel);
* plain: the textbook first-order full discretization (Ding et al. 2010) written here
  in NumPy, as the papers' scripts do it: uniform steps over the tooth period, the whole
  state in the history, the monodromy as a product of dense step matrices; with the
  steps it needs to reach 0.5 % (found by doubling, at most 80, on every tenth speed).
  It is timed on ten neighbouring speeds in the middle of the grid (the search from the
  previous border needs neighbours) and its time scaled to the whole grid (it would take
  many minutes).

Accuracy is against mechacell at a fine discretization. One core (BLAS threads pinned to
1). Prints wall times, worst depth errors and the ratio. Run:
``python benchmarks/lobes.py [--speeds 200] [--immersion 0.05] [--device]`` (``--device``
also times the spindle platform's active P/PD structure, 26 states with its controller).
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy.linalg import expm  # noqa: E402
from scipy.optimize import brentq  # noqa: E402

from mechacell.machining import Cutting, ModalStructure, Mode, Process, Tool  # noqa: E402
from mechacell.machining.process import directional_matrix  # noqa: E402
from mechacell.machining.stability import NEAR, _bracket, sdm_lobes, zoa_floor  # noqa: E402

STRUCTURE = ModalStructure((Mode((1.0, 0.0), 922.0, 0.011, 0.03993),), "1 DOF benchmark")


def plain_lobes(structure, process, rpm, m, max_depth=0.05, rtol=1e-3):
    """First-order FDM, uniform grid, full-state history, NumPy only."""
    a_mat, b_mat, c_mat = structure.statespace()
    n = a_mat.shape[0]
    start = 0.25 * zoa_floor(structure, process)[0]
    out = np.full(len(rpm), np.nan)
    guess = None
    for i, r in enumerate(rpm):
        tau = 60.0 / (process.tool.teeth * r)
        dt = tau / m
        big = np.zeros((3 * n, 3 * n))
        big[:n, :n] = a_mat * dt
        big[:n, n:2 * n] = np.eye(n) * dt
        big[n:2 * n, 2 * n:] = np.eye(n)
        e = expm(big)
        phi, g_all, g1 = e[:n, :n], e[:n, n:2 * n], e[:n, 2 * n:]
        g0 = g_all - g1
        phase = 2 * np.pi * r / 60.0 * dt * np.arange(m + 1)
        kk = [-(b_mat @ h @ c_mat) for h in directional_matrix(process, phase)]

        def rho(a, kk=kk, phi=phi, g0=g0, g1=g1):
            size = n * (m + 1)
            psi = np.eye(size)
            for j in range(m):
                step = np.zeros((size, size))
                lhs = np.linalg.inv(np.eye(n) - a * g1 @ kk[j + 1])
                step[:n, :n] = lhs @ (phi + a * g0 @ kk[j])
                step[:n, n * (m - 1):n * m] = -lhs @ (a * g1 @ kk[j + 1])
                step[:n, n * m:] = -lhs @ (a * g0 @ kk[j])
                step[n:, :n * m] = np.eye(n * m)
                psi = step @ psi
            return np.max(np.abs(np.linalg.eigvals(psi))) - 1.0

        if guess is None:
            lo, hi = _bracket(rho, start, max_depth)
        else:
            lo, hi = _bracket(rho, guess / NEAR, max_depth, first=NEAR * NEAR, down=1.3)
        guess = None if hi is None else brentq(rho, lo, hi, rtol=rtol) if lo < hi else hi
        if guess is not None:
            out[i] = guess
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--speeds", type=int, default=200)
    ap.add_argument("--immersion", type=float, default=0.05)
    ap.add_argument("--device", action="store_true",
                    help="also time the spindle platform's active structure")
    args = ap.parse_args()
    process = Process(Tool(2), Cutting(6e8, 2e8), args.immersion, "down")
    rpm = np.linspace(5000, 25000, args.speeds)
    sdm_lobes(STRUCTURE, process, rpm[:2])                  # compile outside the timing
    ref = sdm_lobes(STRUCTURE, process, rpm, steps=80, steps_per_cycle=60).critical_depth_m
    t0 = time.perf_counter()
    ours = sdm_lobes(STRUCTURE, process, rpm).critical_depth_m
    t_ours = time.perf_counter() - t0
    err_ours = np.nanmax(np.abs(ours / ref - 1))
    probe = rpm[:: max(1, len(rpm) // 10)]
    probe_ref = ref[:: max(1, len(rpm) // 10)]
    m = 20
    while True:                       # the plain method's steps for 0.5 %
        plain = plain_lobes(STRUCTURE, process, probe, m)
        err_plain = np.nanmax(np.abs(plain / probe_ref - 1))
        if err_plain <= 5e-3 or m >= 80:
            break
        m *= 2
    mid = len(rpm) // 2
    block = rpm[max(0, mid - 5):mid + 5]
    t0 = time.perf_counter()
    plain_lobes(STRUCTURE, process, block, m)
    t_plain = (time.perf_counter() - t0) * len(rpm) / len(block)
    print(f"1-DOF benchmark, a/D = {args.immersion}, down, {len(rpm)} speeds, one core")
    print(f"  mechacell sdm_lobes     {t_ours:8.2f} s   worst depth error {err_ours:.2%}")
    print(f"  plain NumPy FDM (m={m:3d}) {t_plain:8.2f} s   worst depth error {err_plain:.2%}"
          f"   (timed on {len(block)} neighbouring speeds, scaled)")
    print(f"  ratio plain / mechacell {t_plain / t_ours:8.1f}x")
    if args.device:
        from mechacell.machining.files import default_process
        from mechacell.scenarios.spindle.chatter import spindle_structures

        active = spindle_structures(("pd",))["active (pd)"]
        n = sum(active.sizes)
        grid = np.linspace(1500, 12000, args.speeds)
        t0 = time.perf_counter()
        lob = sdm_lobes(active, default_process("spindle-demo"), grid)
        print(f"spindle platform, active P/PD ({n} states, sampled at 10 kHz), "
              f"{lob.rpm.size} speeds in 1500-12000 rpm: {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
