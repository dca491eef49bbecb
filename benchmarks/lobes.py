"""Stability lobes: mechacell's full discretization against a plain NumPy one, and the
cold start of the commands a user runs first.

The work: a 200-speed lobe diagram (5000-25000 rpm) of a 3-mode 2-DOF structure (x:
700 Hz ζ 0.03 k 8e6 and 1300 Hz ζ 0.02 k 1.2e7; y: 900 Hz ζ 0.02 k 1e7 N/m), three
teeth, 25 % down-milling, Kt 6e8, Kn 2e8 N/m² (the outside check's asymmetric case).

* mechacell: ``sdm_lobes`` (second-order full discretization, steps from the highest
  mode, the island-safe depth scan from the small-gain bound, each border checked at
  twice the steps, compiled kernel), on one core and then with the speeds on threads,
  one a core;
* plain: the first-order semi-discretization of ``tests/sd_reference.py`` (Insperger &
  Stépán, written from the papers in NumPy: a matrix exponential per step, the whole
  period map, LAPACK's eigenvalues) with the same island-safe scan and root
  (``mechacell.machining.border.scan_first_crossing``, Brent), at the steps it needs for
  the same accuracy (doubled from 20 until its worst error on the probe speeds is no
  more than mechacell's, at most 320). It is timed on ten neighbouring speeds and the
  time scaled to the grid.

Accuracy is against the converged reference (the semi-discretization at m, 2m, 4m steps
extrapolated) on five probe speeds. BLAS threads pinned to 1 (one a thread). Then the cold
start: ``mechacell --help``, an error path and a one-speed ``chatter lobes``, each a fresh
process, best of three. Run: ``python benchmarks/lobes.py [--speeds 200] [--device]``
(``--device`` also times the spindle platform's active P/PD loop).
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import brentq  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import sd_reference as sd  # noqa: E402

from mechacell.machining import Cutting, ModalStructure, Mode, Process, Tool  # noqa: E402
from mechacell.machining.border import scan_first_crossing  # noqa: E402
from mechacell.machining.stability import sdm_lobes  # noqa: E402
from mechacell.threads import available_cores  # noqa: E402

MODES = [[1.0, 0.0, 700.0, 0.03, 8e6], [1.0, 0.0, 1300.0, 0.02, 1.2e7],
         [0.0, 1.0, 900.0, 0.02, 1e7]]
TEETH, KT, KN, IMM, MILL = 3, 6e8, 2e8, 0.25, "down"
STRUCTURE = ModalStructure(tuple(Mode((ux, uy), f, z, k / (2 * np.pi * f) ** 2)
                                 for ux, uy, f, z, k in MODES), "3-mode 2-DOF")
PROCESS = Process(Tool(TEETH), Cutting(KT, KN), IMM, MILL)


def plain_border(rpm, m, cap=0.05):
    """The plain semi-discretization's border at one speed, m steps a tooth period."""
    mats = sd.modal_matrices(MODES)
    tau = 60.0 / (TEETH * rpm)
    hs = sd.step_means(rpm, TEETH, KT, KN, IMM, MILL, m)

    def moduli(a):
        return np.array([sd.spectral_radius(mats, hs, tau, a)])

    start = sd.small_gain_depth(mats, rpm, TEETH, KT, KN, IMM, MILL)
    br = scan_first_crossing(moduli, start, cap)
    return np.inf if br is None else brentq(lambda a: moduli(a)[0] - 1, *br, rtol=2e-4)


def cold_start() -> dict[str, float]:
    """Best-of-three wall time of three fresh commands [s]."""
    cmd = [sys.executable, "-m", "mechacell.cli.main"]
    with tempfile.TemporaryDirectory() as tmp:
        s = Path(tmp) / "s.toml"
        s.write_text('[[mode]]\ndirection = "x"\nfreq_hz = 922.0\ndamping = 0.011\n'
                     'mass_kg = 0.03993\n')
        cut = ["--teeth", "2", "--kt", "6e8", "--kn", "2e8", "--immersion", "0.05"]
        runs = {"--help": ["--help"],
                "error path": ["chatter", "lobes", "--structure", str(s), *cut, "--rpm",
                               "9000:5000:100"],
                "one-speed lobes": ["chatter", "lobes", "--structure", str(s), *cut,
                                    "--rpm", "10000"]}
        out = {}
        for name, args in runs.items():
            best = np.inf
            for _ in range(3):
                t0 = time.perf_counter()
                subprocess.run(cmd + args, capture_output=True, check=False)
                best = min(best, time.perf_counter() - t0)
            out[name] = best
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--speeds", type=int, default=200)
    ap.add_argument("--device", action="store_true",
                    help="also time the spindle platform's active structure")
    args = ap.parse_args()
    rpm = np.linspace(5000, 25000, args.speeds)
    sdm_lobes(STRUCTURE, PROCESS, rpm[:2])                  # compile outside the timing
    t0 = time.perf_counter()
    ours = sdm_lobes(STRUCTURE, PROCESS, rpm, threads=1)
    t_ours = time.perf_counter() - t0
    cores = available_cores()
    t0 = time.perf_counter()
    on_cores = sdm_lobes(STRUCTURE, PROCESS, rpm, threads=cores)
    t_cores = time.perf_counter() - t0
    same = np.array_equal(ours.critical_depth_m, on_cores.critical_depth_m, equal_nan=True)
    probe_i = np.linspace(0, len(rpm) - 1, 5).astype(int)
    ref = np.array([sd.border(MODES, rpm[i], TEETH, KT, KN, IMM, MILL)[0] for i in probe_i])
    err_ours = float(np.max(np.abs(ours.critical_depth_m[probe_i] / ref - 1)))
    m = 20
    while True:
        plain = np.array([plain_border(rpm[i], m) for i in probe_i])
        err_plain = float(np.max(np.abs(plain / ref - 1)))
        if err_plain <= err_ours or m >= 320:
            break
        m *= 2
    mid = len(rpm) // 2
    block = rpm[max(0, mid - 5):mid + 5]
    t0 = time.perf_counter()
    for r in block:
        plain_border(r, m)
    t_plain = (time.perf_counter() - t0) * len(rpm) / len(block)
    print(f"{STRUCTURE.name}, {TEETH} teeth, a/D = {IMM} {MILL}, {len(rpm)} speeds, one core")
    print(f"  mechacell sdm_lobes        {t_ours:8.2f} s   worst depth error {err_ours:.3%}"
          f"   (steps {int(ours.steps.min())}-{int(ours.steps.max())})")
    print(f"  plain NumPy SD (m = {m:3d})  {t_plain:8.2f} s   worst depth error "
          f"{err_plain:.3%}   (timed on {len(block)} neighbouring speeds, scaled)")
    print(f"  ratio plain / mechacell    {t_plain / t_ours:8.1f}x   (both on one core)")
    print(f"  mechacell on {cores} cores     {t_cores:8.2f} s   (speeds on {cores} threads; "
          f"{'the same' if same else 'NOT the same'} borders as on one)")
    for name, t in cold_start().items():
        print(f"  cold start, {name:16s} {t:6.2f} s")
    if args.device:
        from mechacell.machining.files import default_process
        from mechacell.scenarios.spindle.campaign import SpindleCampaign
        from mechacell.scenarios.spindle.chatter import spindle_structures

        active = spindle_structures(("pd",), SpindleCampaign())["active (pd)"]
        grid = np.linspace(1500, 12000, args.speeds)
        t0 = time.perf_counter()
        lob = sdm_lobes(active, default_process("spindle-demo"), grid)
        print(f"spindle platform, active P/PD ({sum(active.sizes)} states, sampled at "
              f"10 kHz), {lob.rpm.size} speeds in 1500-12000 rpm: "
              f"{time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
