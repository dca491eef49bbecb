"""``mechacell design``: a device on one's own machine, from a tap test or an FRF."""

from __future__ import annotations

import time
from pathlib import Path

import typer

from ..errors import InputError
from ._common import FORCE, console, friendly_errors, print_json
from .modal import _floats, frf_of

app = typer.Typer(help="A device on your machine: tap test or FRF in, the device's "
                       "containment, budget and lobes out.", no_args_is_help=True)

#: the files ``design spindle`` writes into --out
FILES = ("structure.toml", "device.toml", "design.json", "report.html")


@app.command("spindle")
@friendly_errors
def spindle_cmd(tap_test: list[Path] = typer.Option(None, "--tap-test", help="impact "
                                                     "test (CSV/.mat; one per direction)"),
                frf: list[Path] = typer.Option(None, "--frf", help="FRF file (CSV "
                                               "freq_hz,re,im or UFF 58; one per "
                                               "direction)"),
                channel: str = typer.Option(None, "--channel", help="response channel of "
                                            "the tap test"),
                band: str = typer.Option(None, "--band", help="LO,HI fitted [Hz]"),
                modes: str = typer.Option(None, "--modes", help="keep these modes [Hz]"),
                process_file: Path = typer.Option(None, "--process", help="process file "
                                                  "(TOML; default: the packaged "
                                                  "spindle-demo process)"),
                rpm: float = typer.Option(..., "--rpm", help="spindle speed of the cut "
                                          "[rpm]"),
                depth_mm: float = typer.Option(..., "--depth-mm", help="axial depth of "
                                               "the cut [mm]"),
                controller: str = typer.Option("pd", "--controller", help="pd, p or "
                                               "cascade"),
                direction: str = typer.Option("x", "--direction", help="the device's axis "
                                              "(x or y)"),
                lobe_rpm: str = typer.Option(None, "--lobe-rpm", help="START:STOP:STEP of "
                                             "the lobes (default 0.5-1.5 x --rpm)"),
                method: str = typer.Option("zoa", "--method", help="lobes by zoa or sdm"),
                containment_pct: float = typer.Option(50.0, "--containment", help="the "
                                                      "containment the sizing budgets for "
                                                      "[%]"),
                keep_device: bool = typer.Option(False, "--keep-device", help="keep the "
                                                 "device file's stack, amplifier and mass "
                                                 "(no sizing)"),
                device: Path = typer.Option(None, "--device", help="device file (default: "
                                            "the thesis prototype's)"),
                out: Path = typer.Option(..., "--out", help="folder for structure.toml, "
                                         "design.json and report.html"),
                force: bool = FORCE,
                json_out: bool = typer.Option(False, "--json", help="print design.json")):
    """The spindle platform on a measured tool point: modal fit, the device with its loop
    redesigned, containment, the budget of the cut, and the lobes absent/passive/active."""
    from .. import __version__
    from ..io.files import check_output_folder, write_text_new
    from ..machining import rpm_grid
    from ..machining.files import default_process, load_process
    from ..modal import IdentifySettings, identify
    from ..report.design_report import design_files
    from ..scenarios.spindle.machine import design_on_machine

    t0 = time.perf_counter()
    sources = list(tap_test or []) + list(frf or [])
    if not sources or (tap_test and frf):
        raise InputError("give the tool point as --tap-test FILE or --frf FILE (one per "
                         "direction), not both")
    if method not in ("zoa", "sdm"):
        raise InputError(f"--method must be zoa or sdm, got {method!r}")
    if direction not in ("x", "y"):
        raise InputError(f"--direction must be x or y, got {direction!r}")
    for name, v in (("--rpm", rpm), ("--depth-mm", depth_mm)):
        if not (v == v and 0 < v < float("inf")):
            raise InputError(f"{name} must be positive, got {v!r}")
    if not (containment_pct == containment_pct and 0 < containment_pct <= 100):
        raise InputError(f"--containment must be in (0, 100] %, got {containment_pct!r}")
    folder = check_output_folder(out, FILES, force)
    cut = load_process(process_file) if process_file else default_process("spindle-demo")
    settings = IdentifySettings(band_hz=_floats(band, "--band", 2),
                                modes_hz=_floats(modes, "--modes"))
    fits = [identify(frf_of(p, channel if tap_test else None), settings) for p in sources]
    speeds = rpm_grid(lobe_rpm) if lobe_rpm else None
    design = design_on_machine(fits, cut, rpm, depth_mm * 1e-3, controller=controller,
                               direction=direction, lobe_rpm=speeds, method=method,
                               name=sources[0].stem, keep_device=keep_device,
                               target_containment=containment_pct / 100, device=device)
    result = design.as_dict() | {"seconds": time.perf_counter() - t0,
                                 "files": [str(folder / f) for f in FILES]}
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in design_files(design, __version__, result,
                                   ", ".join(map(str, sources))).items():
        write_text_new(folder / name, text, overwrite=force)
    if json_out:
        print_json(result)
        return
    b = result["budget"]
    lob = result["lobes"]
    console.print(f"{design.structure.name}: {len(design.structure.modes)} mode(s); "
                  f"device {result['device']['name']}, {controller}")
    chosen = (result["sizing"] or {}).get("chosen")
    if chosen:
        console.print(f"sized: {chosen['actuator']} + {chosen['amplifier']}, moving mass "
                      f"{chosen['mass_kg']:g} kg (within 80 % of every limit at "
                      f"{containment_pct:g} % containment)")
    console.print("budget: " + ", ".join(f"{k} {u:.0f} %" for k, u in
                                         b["usage_pct"].items()))
    gain = lob["gain"]
    console.print("lowest critical depth: " + ", ".join(
        f"{k} {v['min_critical_depth_mm']:.4g} mm" for k, v in
        lob["configurations"].items()) + f" (active / passive ×{gain:.3g})")
    for n in result["notes"]:
        console.print(f"note: {n}")
    console.print(f"wrote {folder / 'report.html'}, design.json, structure.toml, device.toml "
                  f"({result['seconds']:.0f} s)")
