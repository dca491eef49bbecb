"""The two small computations the controller design searches repeat 10^3-10^5 times, each
against the peer it replaced, on the same inputs:

* the unit-circle test of a discrete characteristic polynomial (the holder's rejection
  PID search, about 117,000 calls per design): ``mechacell.eigen.roots_inside_unit_circle``
  against ``np.all(np.abs(np.roots(p)) < 1)``, on the characteristic polynomials of the
  thesis holder's modal loops under random PID sets from the search's bounds;
* a frequency sweep of a sampled loop (the spindle PD search's sensitivity sweep, about
  3000 per design): ``mechacell.control.response.frequency_response`` against
  ``control.frequency_response`` (python-control, without slycot), on random stable
  20-state systems sampled at 10 kHz over the search's 300-point grid.

Both answers are compared as well as timed (the test suite holds them to the same peers:
``tests/test_eigen.py``). BLAS threads pinned to 1. Run:
``python benchmarks/tuning_kernels.py [--calls 20000]``.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402


def _best(fn, repeat: int = 3) -> float:
    """The best of ``repeat`` runs of ``fn()`` [s]."""
    out = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        out = min(out, time.perf_counter() - t)
    return out


def _holder_polynomials(calls: int) -> list[np.ndarray]:
    """Characteristic polynomials of the thesis holder's modal loops (sampled at the
    controller's rate, as the search samples them) under random PID sets drawn from the
    search's bounds."""
    import control

    from mechacell.control.blocks import PIDParams
    from mechacell.devices.awh.geometry import DOFS
    from mechacell.scenarios.awh.campaign import AWHCampaign
    from mechacell.scenarios.awh.tuning import hysteresis_lowpass, modal_plant

    camp = AWHCampaign()
    awh, spec = camp.awh, camp.spec
    h = 1.0 / spec.fs_hz
    rj = spec.controller.rejection
    lp = hysteresis_lowpass(awh, rj.lowpass_fit_amplitude_v, rj.band_hz)
    plants = []
    for dof in DOFS:
        tf = control.ss2tf(control.sample_system(modal_plant(awh, dof, lp), h, method="zoh"))
        plants.append((np.atleast_1d(np.squeeze(tf.num[0][0])),
                       np.atleast_1d(np.squeeze(tf.den[0][0]))))
    rng = np.random.default_rng(0)
    out = []
    for i in range(calls):
        pid = PIDParams(kp=math.exp(rng.uniform(-7, 2)), ti=math.exp(rng.uniform(-11, -4)),
                        td=math.exp(rng.uniform(-16, -7)), n=math.exp(rng.uniform(1, 3)))
        num, den = plants[i % len(plants)]
        nc, dc = pid.polynomials(h)
        out.append(np.polyadd(np.convolve(dc, den), np.convolve(nc, num)))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--calls", type=int, default=20000)
    args = ap.parse_args()

    import control

    from mechacell.control.response import frequency_response
    from mechacell.eigen import roots_inside_unit_circle

    polys = _holder_polynomials(args.calls)
    roots_inside_unit_circle(polys[0])            # compiled (or read from the cache) first
    ours = [roots_inside_unit_circle(p) for p in polys]
    peer = [bool(np.all(np.abs(np.roots(p)) < 1.0)) for p in polys]
    t_ours = _best(lambda: [roots_inside_unit_circle(p) for p in polys])
    t_peer = _best(lambda: [np.all(np.abs(np.roots(p)) < 1.0) for p in polys])
    print(f"unit-circle test, {len(polys)} holder polynomials of degree "
          f"{min(p.size for p in polys) - 1}-{max(p.size for p in polys) - 1} "
          f"({sum(ours)} stable): mechacell {t_ours / len(polys) * 1e6:.1f} us, np.roots "
          f"{t_peer / len(polys) * 1e6:.1f} us a call, {t_peer / t_ours:.1f}x; "
          f"answers differing: {sum(a != b for a, b in zip(ours, peer, strict=True))}")

    np.random.seed(1)  # noqa: NPY002 (control.rss draws from numpy's global state)
    systems = []
    while len(systems) < 20:
        s = control.sample_system(control.rss(20, 1, 1), 1e-4)
        if np.all(np.abs(np.linalg.eigvals(s.A)) < 1.0):
            systems.append(s)
    w = 2 * np.pi * np.geomspace(1.0, 4990.0, 300)
    worst = max(float(np.max(np.abs(frequency_response(s, w)
                                    - control.frequency_response(s, w, squeeze=False).complex)
                             / np.abs(control.frequency_response(s, w, squeeze=False).complex)))
                for s in systems)
    t_ours = _best(lambda: [frequency_response(s, w) for s in systems])
    t_peer = _best(lambda: [control.frequency_response(s, w) for s in systems])
    print(f"frequency sweep, {len(systems)} sampled 20-state systems x {w.size} points: "
          f"mechacell {t_ours / len(systems) * 1e3:.2f} ms, python-control "
          f"{t_peer / len(systems) * 1e3:.2f} ms a sweep, {t_peer / t_ours:.1f}x; worst "
          f"relative difference {worst:.1e}")


if __name__ == "__main__":
    main()
