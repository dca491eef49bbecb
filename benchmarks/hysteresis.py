"""Bouc-Wen stepping throughput: mechacell's compiled kernel against scipy and plain Python.

All three compute the same model (the PST 150 catalog hysteresis, rate-dependent and
asymmetric) for a 100 Hz, 0-150 V sine sampled at 10 kHz:

* mechacell: ``BoucWen.run`` (numba kernel, one core);
* scipy: ``solve_ivp`` (RK45, rtol 1e-9) on the same ODE in time, states ``[u, h]``;
* plain Python: the very same kernel source run with ``NUMBA_DISABLE_JIT=1`` in a child
  process (so the two cannot drift apart).

Then the Prandtl-Ishlinskii kernel (20 play operators) and its exact inverse on the same
sine, beside Bouc-Wen's rate. Prints samples/s, the ratios and the largest output
difference. Run:
``python benchmarks/hysteresis.py [--seconds 10]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

FREQ, FS = 100.0, 10_000.0


def _signal(n):
    t = np.arange(n) / FS
    return t, 75.0 + 75.0 * np.sin(2 * np.pi * FREQ * t - np.pi / 2)


def _model():
    from mechacell.piezo.catalog import load_actuator

    return load_actuator("pst150").hysteresis


def run_kernel(n):
    bw = _model()
    _, v = _signal(n)
    bw.run(v[:100], 1 / FS)  # compile outside the timing
    t0 = time.perf_counter()
    y, _ = bw.run(v, 1 / FS)
    return y, time.perf_counter() - t0


def run_scipy(n):
    from scipy.integrate import solve_ivp

    from mechacell.piezo.boucwen_kernel import bw_slope

    bw = _model()
    w = 2 * np.pi * FREQ
    t, v = _signal(n)

    def vin(tt):
        return 75.0 + 75.0 * np.sin(w * tt - np.pi / 2)

    def rhs(tt, s):
        u, h = s
        ud = (vin(tt) - u) / bw.tau
        return [ud, ud * bw_slope.py_func(h, u, 1.0 if ud >= 0 else -1.0, bw.alpha, bw.beta,
                                          bw.gamma, bw.n, bw.delta)]

    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, t[-1]), [v[0], 0.0], t_eval=t, rtol=1e-9, atol=1e-9,
                    max_step=1 / FS)
    wall = time.perf_counter() - t0
    return bw.k1 * sol.y[0] + sol.y[1], wall


def run_python(n):
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    code = (f"import json,sys; sys.path[:0]=[{root!r}]; import benchmarks.hysteresis as b; "
            f"y,w=b.run_kernel({n}); print(json.dumps({{'wall': w, 'y': y.tolist()}}))")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True)
    res = json.loads(out.stdout.strip().splitlines()[-1])
    return np.array(res["y"]), res["wall"]


def run_pi(n, operators=20):
    """The classical PI kernel (20 play operators) and its exact inverse on the same sine."""
    from mechacell.piezo.prandtl_ishlinskii import PrandtlIshlinskii

    _, v = _signal(n)
    r = np.arange(operators) * 150.0 / (2 * operators)
    pi = PrandtlIshlinskii(r, np.r_[0.2e-6, np.full(operators - 1, 0.01e-6)])
    pi.run(v[:100])
    pi.inverse(pi.run(v[:100]))        # compile outside the timing
    t0 = time.perf_counter()
    x = pi.run(v)
    w_run = time.perf_counter() - t0
    t0 = time.perf_counter()
    back = pi.inverse(x)
    w_inv = time.perf_counter() - t0
    return n / w_run, n / w_inv, float(np.max(np.abs(back - v)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=200.0, help="simulated seconds (kernel)")
    args = ap.parse_args()
    n_kernel = int(args.seconds * FS)
    n_peer = int(min(args.seconds, 0.5) * FS)  # the peers are too slow for long records

    y_k, w_k = run_kernel(n_kernel)
    y_s, w_s = run_scipy(n_peer)
    y_p, w_p = run_python(n_peer)
    scale = np.ptp(y_k[:n_peer])
    rate_k, rate_s, rate_p = n_kernel / w_k, n_peer / w_s, n_peer / w_p
    print(f"Bouc-Wen (PST 150 catalog model), {FREQ:g} Hz sine at {FS:g} Hz")
    print(f"  mechacell kernel : {rate_k:12.4g} samples/s  ({n_kernel} samples)")
    print(f"  scipy solve_ivp  : {rate_s:12.4g} samples/s  ratio {rate_k / rate_s:8.0f}x  "
          f"max diff {np.max(np.abs(y_s - y_k[:n_peer])) / scale:.1e} of range")
    print(f"  plain Python     : {rate_p:12.4g} samples/s  ratio {rate_k / rate_p:8.0f}x  "
          f"max diff {np.max(np.abs(y_p - y_k[:n_peer])) / scale:.1e} of range")
    print(f"  goal >= 1e7 samples/s on one core: {'met' if rate_k >= 1e7 else 'NOT met'}")
    pi_run, pi_inv, err = run_pi(n_kernel)
    print("Prandtl-Ishlinskii (20 play operators), same sine")
    print(f"  mechacell kernel : {pi_run:12.4g} samples/s  ({pi_run / rate_k:.2f}x Bouc-Wen)")
    print(f"  exact inverse    : {pi_inv:12.4g} samples/s  round trip {err:.1e} V")


if __name__ == "__main__":
    main()
