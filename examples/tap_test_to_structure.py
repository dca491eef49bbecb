"""From a tap test of one's own tool point to its modal model and its stability lobes.

    python examples/tap_test_to_structure.py

Reads ``examples/data/tap_spindle.csv`` (a recorded-style impact test: hammer force and an
accelerometer along x, a double hit among the hits), builds the H1 FRF, identifies the
modes, writes the structure file the chatter commands read, and compares the lobes of the
identified model with those of the structure the record was made from.
"""

import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from mechacell.machining import lobes, rpm_grid
from mechacell.machining.files import default_process
from mechacell.modal import IdentifySettings, identify, impact_frf, read_tap_test
from mechacell.structures import load_structure, structure_toml

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE / "data"))
from make_data import tap_structure  # noqa: E402


def main():
    tap = read_tap_test(HERE / "data" / "tap_spindle.csv")
    frf = impact_frf(tap)
    print(f"{frf.n_averages} hits averaged; " + "; ".join(n.text for n in frf.notes))
    fit = identify(frf, IdentifySettings(band_hz=(10.0, 800.0)))
    truth = tap_structure()
    for got, true in zip(fit.modes, truth.modes, strict=True):
        print(f"mode {got.freq_hz:7.2f} Hz (true {true.freq_hz:g}), damping "
              f"{100 * got.damping:.2f} % ({100 * true.damping:g}), mass {got.mass_kg:.3f} kg "
              f"({true.mass_kg:g})")
    print(f"fit error against the measured FRF: {100 * fit.fit_error:.2f} %")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "tool_point.toml"
        from mechacell.modal import structure_from_fits

        path.write_text(structure_toml(structure_from_fits([fit], "identified")))
        model = load_structure(path)
    fast = os.environ.get("MECHACELL_EXAMPLES_FAST") == "1"
    speeds = rpm_grid("2000:12000:500" if fast else "2000:12000:50")
    cut = default_process("spindle-demo")
    a = lobes(model, cut, speeds, "zoa").critical_depth_m
    b = lobes(truth, cut, speeds, "zoa").critical_depth_m
    print(f"lowest critical depth: identified {1e3 * np.min(a):.3f} mm, true "
          f"{1e3 * np.min(b):.3f} mm; largest difference over the speeds "
          f"{100 * np.max(np.abs(a / b - 1)):.1f} %")


if __name__ == "__main__":
    main()
