"""The spindle platform on one's own tool point, from a tap test to a one-page report.

    python examples/design_from_tap_test.py [--out my-machine] [--controller pd]

Reads ``examples/data/tap_spindle.csv`` (a recorded-style impact test along x), fits its
modes, sizes the spindle platform for a 6000 rpm cut of the packaged spindle-demo process
(``--depth-mm``, default 0.1) from the catalogue, designs its loop, budgets the cut
against its limits, draws the lobes with the device absent, passive and active, and
writes ``report.html``, ``design.json``, ``structure.toml`` and ``device.toml`` (the files
of ``mechacell design spindle``).
"""

import argparse
import os
import tempfile
from pathlib import Path

import numpy as np

from mechacell import __version__
from mechacell.machining.files import default_process
from mechacell.modal import IdentifySettings, identify, impact_frf, read_tap_test
from mechacell.report.design_report import design_files
from mechacell.scenarios.spindle.machine import design_on_machine

HERE = Path(__file__).parent


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=None, help="folder (default: a temporary "
                    "one, removed at the end)")
    ap.add_argument("--controller", default="cascade", help="pd, p or cascade")
    ap.add_argument("--depth-mm", type=float, default=0.1)
    args = ap.parse_args()
    fast = os.environ.get("MECHACELL_EXAMPLES_FAST") == "1"
    fit = identify(impact_frf(read_tap_test(HERE / "data" / "tap_spindle.csv")),
                   IdentifySettings(band_hz=(10.0, 800.0)))
    speeds = np.linspace(3000, 9000, 13 if fast else 61)
    design = design_on_machine([fit], default_process("spindle-demo"), 6000.0,
                               args.depth_mm * 1e-3,
                               controller=args.controller, lobe_rpm=speeds,
                               name="tap_spindle")
    res = design.as_dict()
    print("modes: " + ", ".join(f"{m['freq_hz']:.2f} Hz / {m['mass_kg']:.3f} kg"
                                for m in res["structure"]["modes"]))
    print(f"device: {res['device']['name']}")
    print("containment at the harmonics: " + ", ".join(
        f"{x['freq_hz']:g} Hz {c:.0f} %" for x, c in
        zip(res["budget"]["lines"], res["budget"]["containment_pct"], strict=True)))
    print("budget: " + ", ".join(f"{k} {u:.0f} %" for k, u in
                                 res["budget"]["usage_pct"].items()))
    print("lowest critical depth: " + ", ".join(
        f"{k} {v['min_critical_depth_mm']:.4g} mm"
        for k, v in res["lobes"]["configurations"].items()))
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.out or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for name, text in design_files(design, __version__, res, "tap_spindle.csv").items():
            (folder / name).write_text(text, encoding="utf-8")
        print(f"wrote {folder / 'report.html'}" if args.out else
              "report written and removed (pass --out DIR to keep it)")


if __name__ == "__main__":
    main()
