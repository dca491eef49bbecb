"""``mechacell design``: a device on one's own machine, from a tap test or an FRF."""

from __future__ import annotations

import logging
import time
from pathlib import Path

import typer

from ..errors import InputError
from ._common import FORCE, console, friendly_errors, print_json
from .modal import frf_of, parse_floats

log = logging.getLogger(__name__)

app = typer.Typer(help="A device on your machine: tap test or FRF in, the device's "
                       "containment, budget and lobes out.", no_args_is_help=True)

#: the files ``design spindle|awh`` writes into --out
FILES = ("structure.toml", "device.toml", "design.json", "report.html")


#: the options both commands share
_CHANNEL = typer.Option(None, "--channel", help="response channel of the tap test")
_BAND = typer.Option(None, "--band", help="LO,HI fitted [Hz]")
_MODES = typer.Option(None, "--modes", help="keep these modes [Hz]")
_PROCESS = typer.Option(None, "--process", help="process file (TOML; default: the "
                        "packaged spindle-demo process)")
_RPM = typer.Option(..., "--rpm", help="spindle speed of the cut [rpm]")
_DEPTH = typer.Option(..., "--depth-mm", help="axial depth of the cut [mm]")
_LOBE_RPM = typer.Option(None, "--lobe-rpm", help="START:STOP:STEP of the lobes (default "
                         "0.5-1.5 x --rpm)")
_METHOD = typer.Option("zoa", "--method", help="lobes by zoa or sdm")
_DEVICE = typer.Option(None, "--device", help="device file (default: the thesis "
                       "prototype's)")
_OUT = typer.Option(..., "--out", help="folder for structure.toml, device.toml, "
                    "design.json and report.html (new or empty)")
_JSON = typer.Option(False, "--json", help="print design.json")


def _inputs(tap_test, frf, channel, band, modes, process_file, rpm, depth_mm, method,
            direction, containment_pct, lobe_rpm, out, force, feet=None, reference=None):
    """The checked inputs both commands share: sources, output folder, the cut, the
    modal fits and the lobes' speeds."""
    from ..io.files import check_output_folder
    from ..machining import rpm_grid
    from ..machining.files import default_process, load_process
    from ..modal import IdentifySettings, identify

    sources = list(tap_test or []) + list(frf or [])
    if not sources or (tap_test and frf):
        raise InputError("give the measurement as --tap-test FILE or --frf FILE (one per "
                         "direction), not both")
    for flag, paths in (("--tap-test", tap_test or []), ("--frf", frf or [])):
        for p in paths:
            if not Path(p).is_file():
                raise InputError(f"{flag} {p}: no such file")
    if method not in ("zoa", "sdm"):
        raise InputError(f"--method must be zoa or sdm, got {method!r}")
    if direction not in ("x", "y"):
        raise InputError(f"--direction must be x or y, got {direction!r}")
    for name, v in (("--rpm", rpm), ("--depth-mm", depth_mm)):
        if not (v == v and 0 < v < float("inf")):
            raise InputError(f"{name} must be a finite number > 0, got {v!r}")
    if not (containment_pct == containment_pct and 0 < containment_pct <= 100):
        raise InputError(f"--containment must be in (0, 100] %, got {containment_pct!r}")
    folder = check_output_folder(out, FILES, force)
    cut = load_process(process_file) if process_file else default_process("spindle-demo")
    settings = IdentifySettings(band_hz=parse_floats(band, "--band", 2),
                                modes_hz=parse_floats(modes, "--modes"))
    if feet is not None:
        from ..devices.awh.geometry import ACTUATORS
        from .modal import shape_fit_of

        if channel is not None:
            raise InputError("--feet names the channels: leave --channel out")
        # the base's modes with their shapes at the holder's feet
        fits = [shape_fit_of(sources, feet, reference, settings, keys=ACTUATORS,
                             option="--feet")]
    else:
        fits = []
        for p in sources:
            log.info(f"identifying the modes of {p.name}")
            fits.append(identify(frf_of(p, channel if tap_test else None), settings))
    return sources, folder, cut, fits, rpm_grid(lobe_rpm, "lobe_rpm") if lobe_rpm else None


def _write(design, folder, sources, t0, force) -> dict:
    """Write the four files (each atomically; the folder checked before the work)."""
    from .. import __version__
    from ..io.files import write_text_new
    from ..report.design_report import design_files

    result = design.as_dict() | {"seconds": time.perf_counter() - t0,
                                 "files": [str(folder / f) for f in FILES]}
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in design_files(design, __version__, result,
                                   ", ".join(map(str, sources))).items():
        write_text_new(folder / name, text, overwrite=force)
    return result


@app.command("spindle")
@friendly_errors
def spindle_cmd(tap_test: list[Path] = typer.Option(None, "--tap-test", help="impact "
                                                     "test (CSV/.mat; one per direction)"),
                frf: list[Path] = typer.Option(None, "--frf", help="FRF file (CSV "
                                               "freq_hz,re,im or UFF 58; one per "
                                               "direction)"),
                channel: str = _CHANNEL,
                band: str = _BAND,
                modes: str = _MODES,
                process_file: Path = _PROCESS,
                rpm: float = _RPM,
                depth_mm: float = _DEPTH,
                controller: str = typer.Option("pd", "--controller", help="pd, p or "
                                               "cascade"),
                direction: str = typer.Option("x", "--direction", help="the device's axis "
                                              "(x or y)"),
                lobe_rpm: str = _LOBE_RPM,
                method: str = _METHOD,
                containment_pct: float = typer.Option(50.0, "--containment", help="the "
                                                      "containment the sizing budgets for "
                                                      "[%]"),
                keep_device: bool = typer.Option(False, "--keep-device", help="keep the "
                                                 "device file's stack, amplifier and mass "
                                                 "(no sizing)"),
                flexures: str = typer.Option(None, "--flexures", help="flexure "
                                             "stiffnesses the sizing tries [N/µm] "
                                             "(default: the device file's)"),
                device: Path = _DEVICE,
                out: Path = _OUT,
                force: bool = FORCE,
                json_out: bool = _JSON):
    """The spindle platform on a measured tool point: modal fit, the device with its loop
    redesigned, containment, the budget of the cut, and the lobes absent/passive/active."""
    from ..scenarios.spindle.machine import design_on_machine

    t0 = time.perf_counter()
    kfs = parse_floats(flexures, "--flexures")
    if kfs is not None and not all(0 < k < float("inf") for k in kfs):
        raise InputError(f"--flexures must be finite positive stiffnesses [N/µm], got {flexures!r}")
    sources, folder, cut, fits, speeds = _inputs(tap_test, frf, channel, band, modes,
                                                 process_file, rpm, depth_mm, method,
                                                 direction, containment_pct, lobe_rpm, out,
                                                 force)
    design = design_on_machine(fits, cut, rpm, depth_mm * 1e-3, controller=controller,
                               direction=direction, lobe_rpm=speeds, method=method,
                               name=sources[0].stem, keep_device=keep_device,
                               target_containment=containment_pct / 100, device=device,
                               flexures=None if kfs is None else [k * 1e6 for k in kfs])
    result = _write(design, folder, sources, t0, force)
    _summary(result, design, folder, json_out,
             f"sized: {{actuator}} + {{amplifier}}, moving mass {{mass_kg:g}} kg, "
             f"{{flexure_n_per_um:.3g}} N/µm flexures (within {{max_usage_pct:.0f}} % of "
             f"every limit at {containment_pct:g} % containment)")


@app.command("awh")
@friendly_errors
def awh_cmd(tap_test: list[Path] = typer.Option(None, "--tap-test", help="impact test "
                                                 "of the base where the holder stands "
                                                 "(CSV/.mat)"),
            frf: list[Path] = typer.Option(None, "--frf", help="FRF file of the base (CSV "
                                           "freq_hz,re,im or UFF 58)"),
            channel: str = _CHANNEL,
            band: str = _BAND,
            modes: str = _MODES,
            process_file: Path = _PROCESS,
            rpm: float = _RPM,
            depth_mm: float = _DEPTH,
            direction: str = typer.Option("x", "--direction", help="the measured axis "
                                          "that is the holder's z, the cut's normal (x or "
                                          "y)"),
            sensing: str = typer.Option(None, "--sensing", help="relative (the gap, the "
                                        "thesis's eddy sensors) or absolute (the platform "
                                        "in space); default the device file's"),
            point_mm: str = typer.Option(None, "--point", help="X,Y of the tool point on "
                                         "the platform [mm] (default: its centre)"),
            workpiece_kg: float = typer.Option(None, "--workpiece-kg", help="mass of the "
                                               "workpiece clamped on the platform [kg]"),
            workpiece_mm: str = typer.Option(None, "--workpiece-mm", help="LX,LY,HEIGHT "
                                             "of the workpiece [mm] (with --workpiece-kg)"),
            feet: str = typer.Option(None, "--feet", help="A,B,C: the responses measured "
                                     "at the holder's three feet (the tap test's channels, "
                                     "or the --frf files' names): the base's tilt"),
            reference: str = typer.Option(None, "--reference", help="with --feet, the foot "
                                          "where hammer and sensor met (default A)"),
            lobe_rpm: str = _LOBE_RPM,
            method: str = _METHOD,
            containment_pct: float = typer.Option(30.0, "--containment", help="the "
                                                  "containment the sizing budgets for [%]"),
            keep_device: bool = typer.Option(False, "--keep-device", help="keep the device "
                                             "file's stacks and amplifier (no sizing)"),
            device: Path = _DEVICE,
            out: Path = _OUT,
            force: bool = FORCE,
            json_out: bool = _JSON):
    """The workpiece holder on a measured base: modal fit, the stacks and amplifier sized,
    the rejection loop tuned for them, the budget of the cut, and the lobes of the base
    alone, the held holder and the active one."""
    from ..devices.awh.model import SENSING
    from ..scenarios.awh.machine import design_on_machine

    t0 = time.perf_counter()
    if sensing is not None and sensing not in SENSING:
        raise InputError(f"--sensing must be one of {', '.join(SENSING)}, got {sensing!r}")
    point = tuple(v * 1e-3 for v in parse_floats(point_mm, "--point", 2)) if point_mm else (0, 0)
    workpiece = _workpiece(workpiece_kg, workpiece_mm)
    if reference is not None and feet is None:
        raise InputError("--reference is the hammer's foot of a test at the feet: give "
                         "--feet too")
    sources, folder, cut, fits, speeds = _inputs(tap_test, frf, channel, band, modes,
                                                 process_file, rpm, depth_mm, method,
                                                 direction, containment_pct, lobe_rpm, out,
                                                 force, feet, reference)
    design = design_on_machine(fits, cut, rpm, depth_mm * 1e-3, direction=direction,
                               sensing=sensing, lobe_rpm=speeds, method=method,
                               name=sources[0].stem, keep_device=keep_device,
                               target_containment=containment_pct / 100, device=device,
                               point=point, workpiece=workpiece)
    result = _write(design, folder, sources, t0, force)
    _summary(result, design, folder, json_out,
             f"sized: 3 × {{actuator}} + {{amplifier}} (within {{max_usage_pct:.0f}} % of "
             f"every limit at {containment_pct:g} % containment, the loop tuned to the "
             "rules' floor)")


def _workpiece(mass_kg, size_mm):
    """The workpiece of ``--workpiece-kg`` and ``--workpiece-mm`` (both or neither)."""
    from ..devices.awh.workpiece import Workpiece

    if mass_kg is None and size_mm is None:
        return None
    if mass_kg is None or size_mm is None:
        raise InputError("a workpiece needs both --workpiece-kg and --workpiece-mm "
                         "LX,LY,HEIGHT (its inertia depends on its size)")
    return Workpiece(mass_kg, tuple(v * 1e-3 for v in parse_floats(size_mm, "--workpiece-mm",
                                                                    3)))


def _mm(v) -> str:
    return "stable to the cap" if v is None else f"{v:.4g} mm"


def _summary(result, design, folder, json_out, sized: str):
    if json_out:
        print_json(result)
        return
    b, lob = result["budget"], result["lobes"]
    console.print(f"{design.structure.name}: {len(design.structure.modes)} mode(s); "
                  f"device {result['device']['name']}, {design.controller}")
    chosen = (result["sizing"] or {}).get("chosen")
    if chosen:
        console.print(sized.format(**chosen, max_usage_pct=result["sizing"]["max_usage_pct"]))
    console.print("budget: " + ", ".join(f"{k} {u:.0f} %" for k, u in
                                         b["usage_pct"].items()))
    gain = next(iter(lob["gain"].values()))     # a design has one active configuration
    console.print("lowest critical depth: " + ", ".join(
        f"{k} {_mm(v['min_critical_depth_mm'])}" for k, v in lob["configurations"].items())
        + ("" if gain is None else f" (active / passive ×{gain:.3g})"))
    for n in result["notes"]:
        console.print(f"note: {n}")
    console.print(f"wrote {folder / 'report.html'}, design.json, structure.toml, device.toml "
                  f"({result['seconds']:.0f} s)")
