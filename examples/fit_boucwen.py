"""Fit a Bouc-Wen model to a recorded loop and plot it.

    python examples/fit_boucwen.py [--out fit.png]

Reads ``examples/data/loop.csv`` (t [s], v [V], x [µm]; see examples/data/make_data.py),
fits the asymmetric Bouc-Wen model (the thesis's eqs. 9-11) and draws measured against
fitted. The same as ``mechacell piezo fit-hysteresis examples/data/loop.csv --plot F``.
"""

import argparse
import os
from pathlib import Path

from mechacell.io import read_loop
from mechacell.piezo.identify import fit_hysteresis
from mechacell.report import piezo_figures as figs

HERE = Path(__file__).parent


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="fit_boucwen.png")
    args = ap.parse_args()
    rec = read_loop(HERE / "data" / "loop.csv")
    starts = 2 if os.environ.get("MECHACELL_EXAMPLES_FAST") else 8
    fit = fit_hysteresis(rec, "asymmetric", n_starts=starts, seed=0)
    print(f"{fit.variant} Bouc-Wen: RMSE {fit.rmse * 1e6:.3f} µm "
          f"({fit.rmse_pct_of_range:.2f} % of the range)")
    for k, v in fit.params_um().items():
        print(f"  {k:6s} {v:.5g}")
    r = rec.resampled()
    figs.save(figs.plot_fit(r.v, r.x, fit.predict(r.v, r.dt), "Bouc-Wen fit"), args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
