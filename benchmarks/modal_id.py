"""Modal identification: mechacell's picking and refinement against sdypy-EMA's own.

The same 10 random structures as the acceptance test (2-5 modes, a close pair, 0.5 %
noise, a double hit), each through the same tap-test FRF, identified three ways:

* mechacell: ``identify`` (sdypy-EMA's LSCF poles, automatic track picking, local
  least-squares refinement, close-mode splitting);
* mechacell without the refinement (``refine=False``: LSCF poles, linear residues);
* sdypy-EMA alone: its ``select_closest_poles`` given the *true* frequencies (an oracle
  our picking does not get), then its LSFD.

A structure passes when every mode is found with frequency within 0.5 %, damping within
10 % and modal mass within 5 %. Prints the pass count and the median errors of each, and
the time per structure. Run: ``python benchmarks/modal_id.py``.
"""

from __future__ import annotations

import os
import time
import warnings

import numpy as np

os.environ.setdefault("TQDM_DISABLE", "1")      # sdypy-EMA's pole selection prints bars

from mechacell.modal import (
    IdentifySettings,
    identify,
    impact_frf,
    random_modal_structure,
    synthetic_tap_test,
)

BAND = (20.0, 2000.0)


def _sdypy(frf, true_f):
    from sdypy.EMA import Model

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        k = np.rint(frf.freq_hz / frf.df).astype(int)
        f = frf.df * np.arange(k[-1] + 1)
        h = np.zeros(f.size, complex)
        h[k] = frf.as_measured
        m = Model(h[None, :], f, lower=BAND[0], upper=float(f[-1]), pol_order_high=80,
                  frf_form="accelerance")
        m.get_poles(show_progress=False)
        m.select_closest_poles(list(true_f), f_window=20)
        _, a = m.get_constants(method="lsfd")
    shift = 1.0 / frf.window_decay_s
    out = []
    for fn, zeta, ai in zip(m.nat_freq, m.nat_xi, a[0], strict=True):
        w = 2 * np.pi * fn
        p = complex(-zeta * w + shift, w * np.sqrt(1 - zeta ** 2))
        out.append((abs(p) / 2 / np.pi, -p.real / abs(p), -1 / (2 * p.imag * ai.imag)))
    return out


def _ours(frf, refine):
    fit = identify(frf, IdentifySettings(band_hz=BAND, refine=refine))
    return [(m.freq_hz, m.damping, m.mass_kg) for m in fit.modes]


def _score(true, got):
    if len(got) != len(true):
        return False, None
    errs = np.array([(g[0] / t.freq_hz - 1, g[1] / t.damping - 1, g[2] / t.mass_kg - 1)
                     for t, g in zip(true, sorted(got), strict=True)])
    ok = bool(np.all(np.abs(errs) <= [0.005, 0.10, 0.05]))
    return ok, np.abs(errs)


def main() -> None:
    methods = {"mechacell": lambda frf, st: _ours(frf, True),
               "mechacell, no refinement": lambda frf, st: _ours(frf, False),
               "sdypy-EMA, true frequencies given": lambda frf, st:
                   _sdypy(frf, [m.freq_hz for m in st.modes])}
    stats = {k: {"pass": 0, "errs": [], "s": 0.0, "missed": 0} for k in methods}
    for seed in range(10):
        st = random_modal_structure(np.random.default_rng(seed))
        tap = synthetic_tap_test(lambda f, st=st: st.frf(f)[:, 0, 0], fs=5120, hits=5,
                                 spacing_s=2.0, width_s=4e-4, noise=0.005, double_hit=2,
                                 seed=seed)
        frf = impact_frf(tap)
        for name, fn in methods.items():
            t0 = time.perf_counter()
            try:
                got = fn(frf, st)
            except Exception:       # a method that fails on a structure scores a miss
                got = []
            stats[name]["s"] += time.perf_counter() - t0
            ok, errs = _score(st.modes, got)
            stats[name]["pass"] += ok
            if errs is None:
                stats[name]["missed"] += 1
            else:
                stats[name]["errs"].append(errs)
    print(f"{'method':36s} pass  wrong count  median |err| f / zeta / mass   s per structure")
    for name, s in stats.items():
        med = np.median(np.vstack(s["errs"]), axis=0) if s["errs"] else [np.nan] * 3
        print(f"{name:36s} {s['pass']:2d}/10  {s['missed']:2d}          "
              f"{100 * med[0]:.3f} % / {100 * med[1]:.2f} % / {100 * med[2]:.2f} %   "
              f"{s['s'] / 10:.2f}")


if __name__ == "__main__":
    main()
