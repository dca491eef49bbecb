"""A device on one's own machine, from a tap test to a one-page report.

    python examples/design_from_tap_test.py [--out my-machine] [--controller pd]
    python examples/design_from_tap_test.py --device awh [--sensing absolute] [--feet]

Reads ``examples/data/tap_spindle.csv`` (a recorded-style impact test at a tool point
along x; with ``--device awh``, ``tap_table.csv``, the table under the workpiece holder;
with ``--feet`` too, ``tap_table_feet.csv``, a plate tapped at the holder's three feet, whose
modes' shapes there make the base tilt), fits its modes, sizes the device for a
6000 rpm cut of the packaged spindle-demo process (``--depth-mm``, default 0.1) from the
catalogue, designs its loop, budgets the cut
against its limits, draws the lobes with the device absent, passive and active, and
writes ``report.html``, ``design.json``, ``structure.toml`` and ``device.toml`` (the files
of ``mechacell design spindle|awh``) into a new or empty ``--out``.
"""

import argparse
import os
import tempfile
from pathlib import Path

import numpy as np

from mechacell import __version__
from mechacell.cli.design import FILES
from mechacell.errors import MechacellError
from mechacell.io.files import check_output_folder, write_text_new
from mechacell.machining.files import default_process
from mechacell.modal import IdentifySettings, identify, identify_shapes, impact_frf, read_tap_test
from mechacell.report.design_report import design_files
from mechacell.scenarios.awh import machine as holder
from mechacell.scenarios.spindle import machine as spindle

HERE = Path(__file__).parent


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=None, help="folder (default: a temporary "
                    "one, removed at the end)")
    ap.add_argument("--controller", default="cascade", help="pd, p or cascade")
    ap.add_argument("--depth-mm", type=float, default=0.1)
    ap.add_argument("--device", default="spindle", choices=("spindle", "awh"))
    ap.add_argument("--sensing", default="relative", choices=("relative", "absolute"),
                    help="the holder's sensors: the gap or the platform in space")
    ap.add_argument("--feet", action="store_true", help="with --device awh: the plate "
                    "tapped at the three feet (its tilt)")
    ap.add_argument("--force", action="store_true", help="replace the four files in --out")
    args = ap.parse_args()
    if args.out is not None:
        check_output_folder(args.out, FILES, args.force)
    fast = os.environ.get("MECHACELL_EXAMPLES_FAST") == "1"
    speeds = np.linspace(3000, 9000, 13 if fast else 61)
    cut = default_process("spindle-demo")
    # the record and the band its modes are fitted over
    source, band = {"awh": ("tap_table.csv", (20.0, 1500.0)),
                    "spindle": ("tap_spindle.csv", (10.0, 800.0))}[args.device]
    if args.feet:
        if args.device != "awh":
            raise SystemExit("error: --feet is for --device awh")
        source, band = "tap_table_feet.csv", (20.0, 900.0)
        tap = read_tap_test(HERE / "data" / source)
        # the hammer hit foot A; an accelerometer on each foot
        fit = identify_shapes({foot: impact_frf(tap, foot) for foot in "ABC"}, "A",
                              IdentifySettings(band_hz=band))
    else:
        fit = identify(impact_frf(read_tap_test(HERE / "data" / source)),
                       IdentifySettings(band_hz=band))
    if args.device == "awh":
        design = holder.design_on_machine([fit], cut, 6000.0, args.depth_mm * 1e-3,
                                          sensing=args.sensing, lobe_rpm=speeds,
                                          name=Path(source).stem)
    else:
        design = spindle.design_on_machine([fit], cut, 6000.0, args.depth_mm * 1e-3,
                                           controller=args.controller, lobe_rpm=speeds,
                                           name="tap_spindle")
    res = design.as_dict()
    print("modes: " + ", ".join(f"{m['freq_hz']:.2f} Hz / {m['mass_kg']:.3f} kg"
                                + (" (shape " + ", ".join(f"{p} {v:+.2f}" for p, v in
                                                          m["shape"].items()) + ")"
                                   if "shape" in m else "")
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
    for n in res["notes"]:
        print(f"note: {n}")
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.out or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for name, text in design_files(design, __version__, res, source).items():
            write_text_new(folder / name, text, overwrite=args.force)
        print(f"wrote {folder / 'report.html'}" if args.out else
              "report written and removed (pass --out DIR to keep it)")


if __name__ == "__main__":
    try:
        main()
    except MechacellError as e:
        raise SystemExit(f"error: {e}") from None
