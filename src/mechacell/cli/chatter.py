"""``mechacell chatter``: stability lobes and time-domain milling."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import typer
from rich.table import Table

from ..errors import InputError
from ._common import FORCE, check_outputs, console, friendly_errors, print_json, styled
from ._common import save_plot as _save_plot

app = typer.Typer(help="Milling chatter: stability lobes, time-domain cuts.",
                  no_args_is_help=True)

_STRUCTURE = typer.Option(..., "--structure", help="structure file (TOML: [[mode]] or [frf])")
_PROCESS = typer.Option(None, "--process", help="process file (TOML); or the options below")
_TEETH = typer.Option(None, "--teeth", help="number of teeth")
_KT = typer.Option(None, "--kt", help="tangential cutting coefficient [N/m²]")
_KN = typer.Option(None, "--kn", "--kr", help="radial (normal) cutting coefficient [N/m²]")
_KTE = typer.Option(0.0, "--kte", help="tangential edge coefficient [N/m]")
_KRE = typer.Option(0.0, "--kre", help="radial edge coefficient [N/m]")
_MATERIAL = typer.Option(None, "--material", help="coefficients by name "
                         "(data/machining/materials.toml), instead of --kt/--kn")
_IMMERSION = typer.Option(None, "--immersion", help="radial immersion ae/D in (0, 1]")
_MILLING = typer.Option("down", "--milling", help="down or up")
_DIAMETER = typer.Option(20.0, "--diameter-mm", help="tool diameter [mm]")
_FEED = typer.Option(0.1, "--feed-mm", help="feed per tooth [mm]")
_JSON = typer.Option(False, "--json", help="print one JSON object")
_TUNED_HZ = typer.Option(None, "--tuned-hz", help="with --controller ara: its frequency "
                         "(default: the primary's first mode) [Hz]")
_CURRENT_LIMIT = typer.Option(False, "--current-limit", help="the device's whole loop with "
                              "the amplifier's current limit into the stack (as on the "
                              "benches)")
_DELAY = typer.Option(False, "--computation-delay", help="on the spindle: the active loop's "
                      "command goes out one sample late")


def _process(process_file, teeth, kt, kn, kte, kre, material, immersion, milling,
             diameter_mm, feed_mm):
    from ..machining import Cutting, Process, Tool
    from ..machining.files import load_process
    from ..machining.files import material as named

    if process_file is not None:
        given = [n for n, v in (("--teeth", teeth), ("--kt", kt), ("--kn", kn),
                                ("--material", material), ("--immersion", immersion))
                 if v is not None]
        if given:
            raise InputError(f"--process holds the cut; drop {', '.join(given)}")
        return load_process(process_file)
    missing = [n for n, v in (("--teeth", teeth), ("--immersion", immersion)) if v is None]
    if material is None and (kt is None or kn is None):
        missing.append("--kt and --kn (or --material)")
    if missing:
        raise InputError(f"give --process FILE or {', '.join(missing)}")
    if material is not None and (kt is not None or kn is not None):
        raise InputError("give --material or --kt/--kn, not both")
    cutting = named(material) if material else Cutting(kt, kn, kte, kre)
    return Process(Tool(teeth, diameter_mm * 1e-3), cutting, immersion, milling,
                   feed_mm * 1e-3)


@app.command("lobes")
@friendly_errors
def lobes_cmd(structure: Path = _STRUCTURE, process_file: Path = _PROCESS,
              teeth: int = _TEETH, kt: float = _KT, kn: float = _KN, kte: float = _KTE,
              kre: float = _KRE, material: str = _MATERIAL, immersion: float = _IMMERSION,
              milling: str = _MILLING, diameter_mm: float = _DIAMETER,
              feed_mm: float = _FEED,
              rpm: str = typer.Option("5000:25000:200", "--rpm",
                                      help="speeds START:STOP:STEP [rpm]"),
              method: str = typer.Option("sdm", "--method", help="sdm (full discretization, "
                                         "Floquet) or zoa (zeroth order, from FRFs)"),
              max_depth_mm: float = typer.Option(50.0, "--max-depth-mm",
                                                 help="search depths up to this"),
              plot: Path = typer.Option(None, "--plot", help="write the lobe diagram here"),
              force: bool = FORCE, json_out: bool = _JSON):
    """Stability lobes: the critical axial depth of cut per spindle speed.

    sdm: per speed, the lowest depth where a Floquet multiplier leaves the unit circle.
    The depth scan starts at the small-gain bound (no depth below it can chatter) and
    steps by at most 1 % of the depth wherever the largest multiplier is within 1 % of
    the circle, so no unstable island at least 1 % of its depth wide is stepped over.
    The steps follow the highest mode that matters; each border is found again with
    twice the steps until the two agree to 0.3 % (depth_error_mm in --json is the
    difference). See docs/chatter.md."""
    from ..machining import lobes, rpm_grid
    from ..structures import load_structure

    check_outputs(force, plots=[plot])
    if method not in ("sdm", "zoa"):
        raise InputError(f"--method must be sdm or zoa, got {method!r}")
    if not (math.isfinite(max_depth_mm) and max_depth_mm > 0):
        raise InputError(f"--max-depth-mm must be a finite number > 0, got {max_depth_mm!r}")
    speeds = rpm_grid(rpm)
    cut = _process(process_file, teeth, kt, kn, kte, kre, material, immersion, milling,
                   diameter_mm, feed_mm)
    struct = load_structure(structure)
    kw = {"max_depth_m": max_depth_mm * 1e-3} if method == "sdm" else {}
    res = lobes(struct, cut, speeds, method, **kw)
    out = res.as_dict()

    def figure():      # matplotlib (most of a start-up) only where a plot is drawn
        from ..report.chatter_figures import plot_lobes

        return plot_lobes({f"{struct.name} ({method})": res})

    _save_plot(out, "plot", plot, figure, force)
    if json_out:
        print_json(out)
        return
    rpm_best, depth_best = res.best_pocket
    tab = Table(title=f"{struct.name}: {res.method}, {len(speeds)} speeds")
    for col in ("quantity", "value"):
        tab.add_column(col)
    low = res.min_critical_depth_m
    tab.add_row("lowest critical depth", "stable to the cap" if math.isinf(low)
                else f"{low * 1e3:.3f} mm")
    tab.add_row("best pocket", f"{depth_best * 1e3:.3f} mm at {rpm_best:.0f} rpm")
    kinds = {k: res.kind.count(k) for k in sorted(set(res.kind))}
    tab.add_row("border kinds", ", ".join(f"{k} {n}" for k, n in kinds.items()))
    if res.error_m is not None and np.any(np.isfinite(res.error_m)):
        rel = np.nanmax(res.error_m / res.critical_depth_m)
        tab.add_row("largest discretization error", f"{100 * rel:.2f} % (estimated)")
    console.print(tab)
    for n in res.notes:
        console.print(f"note: {n}")
    if "plot" in out:
        console.print(f"plot: {out['plot']}")


@app.command("simulate")
@friendly_errors
def simulate_cmd(structure: Path = typer.Option(None, "--structure", help="structure file "
                                                "(TOML: [[mode]]); with --device, the "
                                                "measured primary the device sits on"),
                 process_file: Path = _PROCESS,
                 teeth: int = _TEETH, kt: float = _KT, kn: float = _KN, kte: float = _KTE,
                 kre: float = _KRE, material: str = _MATERIAL,
                 immersion: float = _IMMERSION, milling: str = _MILLING,
                 diameter_mm: float = _DIAMETER, feed_mm: float = _FEED,
                 rpm: float = typer.Option(..., "--rpm", help="spindle speed [rpm]"),
                 depth_mm: float = typer.Option(..., "--depth-mm",
                                                help="axial depth of cut [mm]"),
                 periods: int = typer.Option(300, "--periods",
                                             help="tooth periods to simulate"),
                 device: str = typer.Option(None, "--device", help="spindle or awh: the "
                                            "device's whole loop in the cut (sensors, "
                                            "controller, DAC, amplifier, hysteresis, "
                                            "creep, limits)"),
                 controller: str = typer.Option(None, "--controller",
                                                help="with --device spindle: pd (default), "
                                                "p, cascade or ara"),
                 tuned_hz: float = _TUNED_HZ,
                 configuration: str = typer.Option(None, "--configuration",
                                                   help="with --device: active (default), "
                                                   "passive or absent"),
                 current_limit: bool = _CURRENT_LIMIT,
                 direction: str = typer.Option("x", "--direction", help="with --device "
                                               "and --structure: the device's axis in it"),
                 computation_delay: bool = _DELAY,
                 plot: Path = typer.Option(None, "--plot",
                                           help="write time, spectrum, per-tooth samples"),
                 force: bool = FORCE, json_out: bool = _JSON):
    """Simulate one cut in the time domain (teeth leave the cut) and say if it chatters;
    with --device, the device's loop is the structure and its limit events are listed."""
    from ..machining.timedomain import simulate_milling
    from ..structures import load_structure

    check_outputs(force, plots=[plot])
    _device_options(device, controller=controller, tuned_hz=tuned_hz,
                    configuration=configuration, current_limit=current_limit or None,
                    computation_delay=computation_delay or None)
    controller, configuration = controller or "pd", configuration or "active"
    if direction not in ("x", "y"):
        raise InputError(f"--direction must be x or y, got {direction!r}")
    cut = _process(process_file, teeth, kt, kn, kte, kre, material, immersion, milling,
                   diameter_mm, feed_mm)
    if device is None:
        if structure is None:
            raise InputError("give --structure FILE (or --device spindle)")
        run = simulate_milling(load_structure(structure), cut, rpm, depth_mm * 1e-3,
                               periods=periods)
        out = run.as_dict() | {"rpm": rpm, "depth_mm": depth_mm}
    else:
        loop = _device_loop(device, configuration, controller, structure, direction,
                            current_limit, tuned_hz, computation_delay)
        run = loop.simulate(cut, rpm, depth_mm * 1e-3, periods=periods)
        out = run.as_dict() | {"rpm": 60.0 / (cut.tool.teeth * run.tooth_period_s),
                               "rpm_asked": rpm, "depth_mm": depth_mm, "device": device,
                               "configuration": configuration,
                               "controller": controller if configuration == "active"
                               and device == "spindle" else None,
                               "current_limit": current_limit,
                               "computation_delay": loop.delay}
    def figure():
        from ..report.chatter_figures import plot_milling

        return plot_milling(run)

    _save_plot(out, "plot", plot, figure, force)
    if json_out:
        print_json(out)
        return
    verdict = "CHATTER" if run.chatter else "stable"
    period = "tooth period" if cut.tool.equal_pitch else "revolution"
    console.print(f"{verdict} at {out['rpm']:g} rpm, {depth_mm:g} mm: growth "
                  f"{run.growth_per_period:.4f} per {period}"
                  + (f", chatter at {', '.join(f'{f:.0f}' for f in run.chatter_hz)} Hz"
                     if run.chatter_hz else ""))
    if run.contact_lost > 0 and not run.chatter:
        console.print(styled("note:", "bold yellow",
                             f" the teeth left the chip on {100 * run.contact_lost:.1f} % "
                             "of their cut in the settled run (the forced vibration between "
                             "uneven passes): the linear lobes, which assume they stay in "
                             "it, may not hold here; this verdict is the nonlinear one"))
    if run.events is not None:
        if not run.events:
            console.print("the device hit no limit")
        for e in run.events:
            console.print(f"limit: {e.kind} ({e.channel}) from {e.first_time_s:.3f} s, "
                          f"{100 * e.fraction:.1f} % of the samples")
    if "plot" in out:
        console.print(f"plot: {out['plot']}")


def _device_options(device, **given) -> None:
    """Refuse a device option that the cut would silently ignore: given without
    ``--device``, or for a device that has no such thing (the holder has one controller
    and no tuned resonator)."""
    from ..scenarios.devices import DEVICES

    if device is not None and device not in DEVICES:
        raise InputError(f"--device must be {' or '.join(DEVICES)}, got {device!r}")
    for key, value in given.items():
        if value is None:
            continue
        flag = "--" + key.replace("_", "-")
        if device is None:
            raise InputError(f"{flag} is an option of a device's loop: give --device "
                             "spindle (or awh), or leave it out")
        if key not in DEVICES[device].options:
            takers = [d for d, dev in DEVICES.items() if key in dev.options]
            raise InputError(f"{flag} is for --device {' or '.join(takers)}; the "
                             f"{DEVICES[device].label} has no such option")


def _loops(device, controller, structure, direction, current_limit, tuned_hz=None,
           delay=False, device_file=None):
    """``(loop factory by configuration, campaign)`` of a device for the cut
    (:mod:`mechacell.scenarios.devices`): on the thesis's structure or a measured one,
    the device the thesis's or ``device_file`` (e.g. the one ``mechacell design``
    wrote)."""
    from ..scenarios.devices import device as cut_device

    dev = cut_device(device)
    campaign = dev.campaign(structure, direction, device_file)
    return (lambda conf: dev.milling_loop(campaign, conf, controller,
                                          current_limit=current_limit, tuned_hz=tuned_hz,
                                          delay=delay)), campaign


def _loop_borders(res, cut, loops) -> dict:
    """The whole loop's borders (active and passive) at the active lobes' lowest speed,
    searched up to three times the linear border there (or 50 mm where the lobes are
    stable to their cap)."""
    from ..machining.device_milling import loop_border

    name = res.active[0]
    lob = res.lobes[name]
    finite = np.isfinite(lob.critical_depth_m)
    i = int(np.argmin(np.where(finite, lob.critical_depth_m, np.inf))) if finite.any() else 0
    rpm, linear = float(lob.rpm[i]), float(lob.critical_depth_m[i])
    out = {}
    for conf in ("passive", "active"):
        b = loop_border(loops(conf), cut, rpm, 3 * linear if math.isfinite(linear) else 0.05)
        lin = float(res.lobes[name if conf == "active" else conf].critical_depth_m[i])
        out[conf] = b.as_dict() | {"linear_depth_mm": lin * 1e3 if math.isfinite(lin)
                                   else None}
    return out


def _device_loop(device, configuration, controller, structure, direction, current_limit,
                 tuned_hz=None, delay=False):
    """The device's loop for a cut in one configuration."""
    loops, _ = _loops(device, controller, structure, direction, current_limit, tuned_hz,
                      delay)
    return loops(configuration)


@app.command("compare")
@friendly_errors
def compare_cmd(device: str = typer.Option("spindle", "--device",
                                           help="spindle (the platform at the tool) or awh "
                                           "(the workpiece holder, the workpiece side)"),
                controller: str = typer.Option(None, "--controller",
                                               help="pd (default), p, cascade or ara (the active "
                                               "resonator, 136 controller states: its "
                                               "sdm lobes take about 6 s a speed)"),
                tuned_hz: float = _TUNED_HZ,
                process_file: Path = typer.Option(None, "--process", help="process file "
                                                  "(TOML; default: the packaged "
                                                  "spindle-demo process)"),
                rpm: str = typer.Option("1500:6000:150", "--rpm",
                                        help="speeds START:STOP:STEP [rpm]"),
                method: str = typer.Option(None, "--method", help="sdm or zoa (default: "
                                           "sdm on the spindle, zoa on the holder, which "
                                           "is stable to any cap)"),
                plot: Path = typer.Option(None, "--plot", help="write the overlaid lobes"),
                structure: Path = typer.Option(None, "--structure", help="a measured "
                                               "primary, or the holder's base (modal "
                                               "file, e.g. from mechacell modal identify) "
                                               "instead of the thesis's; the controllers "
                                               "are redesigned for it"),
                direction: str = typer.Option("x", "--direction", help="the device's axis "
                                              "in --structure (x or y)"),
                device_file: Path = typer.Option(None, "--device-file", help="the device "
                                                 "(TOML, e.g. the device.toml mechacell "
                                                 "design wrote) instead of the thesis's"),
                limits: bool = typer.Option(False, "--limits", help="also simulate the "
                                            "device's whole loop (limits, hysteresis, "
                                            "noise) in the cut at the active lobes' "
                                            "lowest speed: where chatter starts and "
                                            "where the first limit is hit"),
                current_limit: bool = _CURRENT_LIMIT,
                computation_delay: bool = _DELAY,
                force: bool = FORCE, json_out: bool = _JSON):
    """Lobes with the device absent, passive and active: what the device buys in depth."""
    from ..machining import rpm_grid
    from ..machining.files import default_process, load_process
    from ..machining.gain import Role, device_gain
    from ..scenarios.devices import device as cut_device

    check_outputs(force, plots=[plot])
    _device_options(device, controller=controller, tuned_hz=tuned_hz,
                    computation_delay=computation_delay or None)
    controller = controller or "pd"
    if direction not in ("x", "y"):
        raise InputError(f"--direction must be x or y, got {direction!r}")
    dev = cut_device(device)
    method = method or dev.default_method
    if method not in ("sdm", "zoa"):
        raise InputError(f"--method must be sdm or zoa, got {method!r}")
    speeds = rpm_grid(rpm)
    cut = load_process(process_file) if process_file else default_process("spindle-demo")
    loops, campaign = _loops(device, controller, structure, direction, current_limit,
                             tuned_hz, computation_delay, device_file)
    structures = dev.structures(campaign, controller, tuned_hz=tuned_hz,
                                delay=computation_delay)
    controller = dev.controller_label(controller)
    title = dev.lobes_title(list(structures), controller)
    res = device_gain(structures, cut, speeds, method)
    out = res.as_dict()
    # one configuration per role here: named by it, in the gains too
    for key in ("configurations", "gain", "gain_over_absent"):
        if key in out:
            out[key] = {Role.of(k).value: v for k, v in out[key].items()}
    out["controller"] = controller
    out["computation_delay"] = computation_delay
    if limits:
        out["loop"] = _loop_borders(res, cut, loops)
    def figure():
        from ..report.chatter_figures import plot_lobes

        return plot_lobes(res.lobes, f"{title}, {method}")

    _save_plot(out, "plot", plot, figure, force)
    if json_out:
        print_json(out)
        return
    tab = Table(title=f"{device}, {controller}, {method}: lowest critical depth")
    for col in ("configuration", "lowest depth", "best pocket", "ZOA floor"):
        tab.add_column(col)
    for name, lob in res.lobes.items():
        r, dep = lob.best_pocket
        low = lob.min_critical_depth_m
        floor = res.floors.get(name, math.nan)
        tab.add_row(name, "stable to the cap" if math.isinf(low) else f"{low * 1e3:.3f} mm",
                    "none" if not math.isfinite(dep) else f"{dep * 1e3:.3f} mm at {r:.0f} rpm",
                    f"{floor * 1e3:.4g} mm" if math.isfinite(floor) else "none")
    console.print(tab)
    ratio = (lambda v: "undefined (stable to the cap)" if v is None  # noqa: E731
             else f"{v:.2f}")
    console.print(f"gain (active / passive): {ratio(out['gain']['active'])}"
                  + (f"; over the bare structure: {ratio(out['gain_over_absent']['active'])}"
                     if "gain_over_absent" in out else ""))
    for n in res.notes:
        console.print(n.text)
    for name, b in out.get("loop", {}).items():
        crit, first, lin = (b["critical_depth_mm"], b["first_limit_depth_mm"],
                            b["linear_depth_mm"])
        console.print(f"{name}, whole loop at {b['rpm']:.0f} rpm (linear border "
                      + ("beyond the cap" if lin is None else f"{lin:.3f} mm")
                      + "): chatter from "
                      + ("beyond the depths tried" if crit is None else f"{crit:.3f} mm")
                      + ("; no limit hit" if first is None else
                         f"; first limit at {first:.3f} mm: {b['first_limit']}"))
