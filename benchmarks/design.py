"""The whole ``design spindle`` (or ``design awh``) chain on a 5-mode structure, stage by
stage, from an empty design cache (the controller design search is cached on disk after
its first run).

A synthetic tap test of a 5-mode structure (with a close pair: 73 and 80 Hz at the tool
point, 180 and 195 Hz under the holder),
five hits at 4 kHz with 0.5 % noise; then the FRF, the identification, the device on the
structure with its loop designed, the containment curve, the budget of a 6000 rpm, 1 mm
cut and the lobes over 61 speeds (zeroth order), and the report. Prints seconds per stage.
``--device awh`` takes the structure as the workpiece holder's base: the sizing (every
catalogue stack budgeted, the loops tuned stack by stack until one meets the campaign's
rules), the budget on the tuned loop, the lobes of the base, the held and the active
holder.
Run: ``python benchmarks/design.py [--controller pd] [--device awh]``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

#: (frequency [Hz], damping, modal mass [kg]) of the tool point, and of the holder's base
#: (a machine table: heavier, the thesis's holder standing on it)
MODES = {"spindle": ((73.0, 0.02, 5.0), (80.0, 0.015, 9.0), (410.0, 0.02, 1.5),
                     (930.0, 0.015, 2.0), (1650.0, 0.02, 3.0)),
         "awh": ((180.0, 0.04, 60.0), (195.0, 0.03, 80.0), (520.0, 0.03, 25.0),
                 (930.0, 0.02, 30.0), (1650.0, 0.02, 40.0))}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--controller", default="pd")
    ap.add_argument("--device", default="spindle", choices=("spindle", "awh"))
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as cache:
        os.environ["MECHACELL_CACHE_DIR"] = cache
        _run(args.controller, args.device)


def _run(controller: str, device: str) -> None:
    t = {"start": time.perf_counter()}

    def mark(name):
        t[name] = time.perf_counter()

    import numpy as np

    from mechacell import __version__
    from mechacell.machining.files import default_process
    from mechacell.modal import IdentifySettings, identify, impact_frf, synthetic_tap_test
    from mechacell.report.design_report import render_design_report
    from mechacell.structures import ModalStructure, Mode

    mark("imports")
    st = ModalStructure(tuple(Mode((1.0, 0.0), f, z, m) for f, z, m in MODES[device]),
                        "five modes")
    tap = synthetic_tap_test(lambda f: st.frf(f)[:, 0, 0], fs=4096, hits=5, spacing_s=2.0,
                             noise=0.005, seed=1)
    frf = impact_frf(tap)
    mark("tap test and FRF")
    fit = identify(frf, IdentifySettings(band_hz=(10.0, 1900.0)))
    mark("identification")
    found = [round(m.freq_hz, 1) for m in fit.modes]
    if device == "awh":
        from mechacell.scenarios.awh.machine import design_on_machine

        design = design_on_machine([fit], default_process("spindle-demo"), 6000.0,
                                   1e-3, lobe_rpm=np.linspace(3000, 9000, 61))
        mark("sizing and tuning, budget, lobes absent/passive/active")
    else:
        design = _spindle(fit, controller, mark)
    render_design_report(design, __version__)
    mark("report")
    names = list(t)
    true = ", ".join(f"{m[0]:g}" for m in MODES[device])
    print(f"modes found: {found} Hz (true {true})")
    if device == "awh":
        print(f"sized: {design.campaign.awh.name}")
    for a, b in zip(names, names[1:], strict=False):
        print(f"{b:55s} {t[b] - t[a]:6.1f} s")
    print(f"{'total':55s} {t[names[-1]] - t['start']:6.1f} s")


def _spindle(fit, controller, mark):
    import numpy as np

    from mechacell.machining.files import default_process
    from mechacell.modal import structure_from_fits
    from mechacell.scenarios.spindle import machine
    from mechacell.scenarios.spindle.campaign import SpindleCampaign

    SpindleCampaign.on_structure(structure_from_fits([fit])).design(controller)
    mark(f"loop design ({controller} search, then cached)")
    design = machine.design_on_machine([fit], default_process("spindle-demo"), 6000.0,
                                       1e-3, controller=controller,
                                       lobe_rpm=np.linspace(3000, 9000, 61))
    mark("containment, budget, lobes absent/passive/active")
    return design


if __name__ == "__main__":
    main()
