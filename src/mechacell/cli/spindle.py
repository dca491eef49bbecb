"""``mechacell spindle``: the spindle inertial platform's campaign, force curve and Bode."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import typer
from rich.table import Table

from . import _export_c as _export
from ._common import (
    FORCE,
    check_outputs,
    console,
    friendly_errors,
    print_json,
    save_plot,
    write_markdown,
)

app = typer.Typer(help="Spindle inertial platform: piezo inertial actuator, ARA, cascade, "
                       "P/PD.", no_args_is_help=True)

_JSON = typer.Option(False, "--json", help="print one JSON object")


def _campaign(structure: Path | None = None, direction: str = "x", device: Path | None = None):
    """The thesis campaign, on the prototype (or the device file ``device``) and its
    primary or, with ``structure``, on a measured one (a modal file), the controllers
    redesigned for it by the same rules."""
    from ..devices.spindle import SpindleAxis
    from ..scenarios.spindle.campaign import SpindleCampaign

    if structure is None:
        return SpindleCampaign(SpindleAxis.from_file(device) if device else None)
    from ..structures import load_structure

    return SpindleCampaign.on_structure(load_structure(structure), direction, device=device)


_STRUCTURE = typer.Option(None, "--structure", help="a measured primary: a modal file "
                          "([[mode]], e.g. from mechacell modal identify); the controllers "
                          "are redesigned for it")
_DIRECTION = typer.Option("x", "--direction", help="the device's axis in --structure (x or y)")
_DEVICE = typer.Option(None, "--device", help="device file (default: the thesis prototype; "
                       "e.g. the device.toml of mechacell design spindle)")


@app.command("run")
@friendly_errors
def run_cmd(controller: str = typer.Option(..., help="ara, cascade, pd or p"),
            test: int = typer.Option(..., help="test number (ARA 1-3, others 1-6)"),
            no_hysteresis: bool = typer.Option(False, "--no-hysteresis",
                                               help="linear stack (no Bouc-Wen, no creep)"),
            plot: Path = typer.Option(None, help="write the time, FFT and PEA plots here"),
            c_code: bool = _export.C_CODE, structure: Path = _STRUCTURE,
            direction: str = _DIRECTION, device: Path = _DEVICE,
            force: bool = FORCE, json_out: bool = _JSON):
    """One test: the primary alone, the device passive and active."""
    check_outputs(force, plots=[plot])
    camp = _campaign(structure, direction, device)
    res = camp.run(controller, test, hysteresis=not no_hysteresis, creep=not no_hysteresis,
                   keep_series=plot is not None, c_code=c_code)
    out = res.as_dict()
    from ..report import spindle_figures as figs

    save_plot(out, "plot", plot,
              lambda: figs.plot_test(res, camp.spec.protocol.analysis_window_s), force)
    if json_out:
        print_json(out)
        return
    tab = Table(title=f"{controller} test {test}: primary displacement amplitude [µm]")
    for col in ("Hz", "primary", "passive", "active", f"containment vs {res.reference} [%]"):
        tab.add_column(col, justify="right")
    for c in out["components"]:
        tab.add_row(f"{c['freq_hz']:g}", f"{c['primary_um']:.2f}", f"{c['passive_um']:.2f}",
                    f"{c['active_um']:.2f}", f"{c['containment_pct']:.1f}")
    console.print(tab)
    kinds = sorted({(e["kind"], e["channel"]) for e in out["limit_events"]})
    if kinds:
        console.print("limit events: " + ", ".join(f"{k} on {c}" for k, c in kinds))


@app.command("budget")
@friendly_errors
def budget_cmd(rpm: float = typer.Option(..., "--rpm", help="spindle speed [rpm]"),
               depth_mm: float = typer.Option(..., "--depth-mm",
                                              help="axial depth of cut [mm]"),
               process_file: Path = typer.Option(None, "--process", help="process file "
                                                 "(TOML; default: the packaged "
                                                 "spindle-demo process)"),
               containment_pct: float = typer.Option(50.0, "--containment",
                                                     help="share of the primary's motion "
                                                     "to take away [%]"),
               harmonics: int = typer.Option(5, "--harmonics",
                                             help="tooth-passing harmonics budgeted"),
               structure: Path = _STRUCTURE, direction: str = _DIRECTION,
               device: Path = _DEVICE, json_out: bool = _JSON):
    """Stroke, voltage, current and stack force the device needs against the cutting
    force's tooth-passing harmonics (a rigid tool's force at this speed and depth)."""
    from ..errors import InputError
    from ..machining.files import default_process, load_process
    from ..machining.process import static_force_harmonics
    from ..scenarios.spindle.budget import budget

    if not (np.isfinite(depth_mm) and depth_mm > 0):
        raise InputError(f"--depth-mm must be a finite number > 0, got {depth_mm!r}")
    if not (np.isfinite(containment_pct) and 0 < containment_pct <= 100):
        raise InputError(f"--containment must be in (0, 100] %, got {containment_pct!r}")
    cut = load_process(process_file) if process_file else default_process("spindle-demo")
    _, comps = static_force_harmonics(cut, rpm, depth_mm * 1e-3, harmonics)
    k = 1 if direction == "x" else 2
    camp = _campaign(structure, direction, device)
    axis = camp.axis
    res = budget(axis, [(c[0], c[k]) for c in comps], containment_pct / 100, camp.dt)
    out = res.as_dict() | {"rpm": rpm, "depth_mm": depth_mm, "direction": direction}
    if json_out:
        print_json(out)
        return
    tab = Table(title=f"{axis.name}: budget at {rpm:g} rpm, {depth_mm:g} mm, "
                f"{containment_pct:g} % contained")
    for col in ("Hz", "force [N]", "elongation [µm]", "voltage [V]", "current [mA]",
                "step [V]", "stack force [N]"):
        tab.add_column(col, justify="right")
    for x in out["lines"]:
        tab.add_row(f"{x['freq_hz']:g}", f"{x['force_n']:.3g}", f"{x['elongation_um']:.3g}",
                    f"{x['voltage_v']:.3g}", f"{x['current_ma']:.3g}", f"{x['step_v']:.3g}",
                    f"{x['stack_force_n']:.3g}")
    console.print(tab)
    for name, u in out["usage_pct"].items():
        mark = "  <- beyond the limit" if u > 100 else ""
        console.print(f"{name}: {u:.0f} % of the limit{mark}")
    for n in out["notes"]:
        console.print(f"note: {n}")


@app.command("force-curve")
@friendly_errors
def force_curve_cmd(plot: Path = typer.Option(None, help="write Figures 4 and 13 here"),
                    force: bool = FORCE, json_out: bool = _JSON):
    """Maximum inertial force against frequency: 1, 2, 5 kg at 1 µm and the device."""
    check_outputs(force, plots=[plot])
    from ..devices.spindle import SpindleAxis, max_inertial_force

    ax = SpindleAxis.from_file()
    fem = SpindleAxis.from_file(fem_flexures=True)

    def curves(f):
        out = {f"{m:g} kg, 1 µm": max_inertial_force(f, m, 2e-6) for m in (1, 2, 5)}
        out[f"device, {ax.stroke * 1e6:.1f} µm stroke"] = ax.max_force(f)
        out[f"device (FEM flexures), {fem.stroke * 1e6:.1f} µm"] = fem.max_force(f)
        return out

    freqs = np.array([80.0, 100.0, 150.0, 200.0, 250.0, 300.0])
    table = curves(freqs)
    out = {"freqs_hz": freqs, "force_n": table}
    from ..report import spindle_figures as figs

    fine = np.linspace(80.0, 300.0, 200)
    save_plot(out, "plot", plot, lambda: figs.plot_force_curve(fine, curves(fine)), force)
    if json_out:
        print_json(out)
        return
    tab = Table(title="maximum inertial force [N]")
    tab.add_column("Hz", justify="right")
    for k in table:
        tab.add_column(k, justify="right")
    for i, f in enumerate(freqs):
        tab.add_row(f"{f:g}", *[f"{v[i]:.2f}" for v in table.values()])
    console.print(tab)


@app.command("bode")
@friendly_errors
def bode_cmd(controller: str = typer.Option("pd", help="the active loop: pd, p or cascade"),
             plot: Path = typer.Option(None, help="write Figure 35 here"),
             poles_plot: Path = typer.Option(None, help="write eq. 51's pole map (Figure 25) "
                                                        "here"),
             force: bool = FORCE, json_out: bool = _JSON):
    """External force to primary displacement: primary, passive, active; eq. 51's poles."""
    check_outputs(force, plots=[plot, poles_plot])
    import control

    camp = _campaign()
    freqs = np.geomspace(10.0, 3000.0, 300)
    curves = camp.bode(freqs, controller)
    poles = control.poles(camp.axis.eq51())
    probe = [80.0, 150.0, 200.0, 300.0]
    at = camp.bode(probe, controller)
    out = {"controller": controller,
           "um_per_n": {k: {f"{f:g}": float(v[i] * 1e6) for i, f in enumerate(probe)}
                        for k, v in at.items()},
           "eq51_poles_hz": [{"real": float(p.real / (2 * np.pi)),
                              "imag": float(p.imag / (2 * np.pi))} for p in poles],
           # the design record's fields, a nested record (the inner PI) as its text
           "design": {k: (str(v) if dataclasses.is_dataclass(v) else v)
                      for k, v in vars(camp.design(controller)).items()}}
    from ..report import spindle_figures as figs

    save_plot(out, "plot", plot, lambda: figs.plot_bode(freqs, curves), force)
    save_plot(out, "poles_plot", poles_plot, lambda: figs.plot_poles(poles), force)
    if json_out:
        print_json(out)
        return
    tab = Table(title=f"|x1/F| [µm/N], active = {controller}")
    tab.add_column("Hz", justify="right")
    for k in at:
        tab.add_column(k, justify="right")
    for i, f in enumerate(probe):
        tab.add_row(f"{f:g}", *[f"{at[k][i] * 1e6:.3f}" for k in at])
    console.print(tab)
    console.print("eq. 51 poles [Hz]: " + ", ".join(
        f"{p.real / (2 * np.pi):.0f}{p.imag / (2 * np.pi):+.0f}j" for p in poles))


@app.command("table")
@friendly_errors
def table_cmd(markdown: Path = typer.Option(None, help="write the comparison as Markdown"),
              force: bool = FORCE, json_out: bool = _JSON):
    """Every simulated number the thesis publishes beside mechacell's (§4.2)."""
    check_outputs(force, files=[markdown])
    from ..scenarios.spindle.compare import compare, conclusions, to_markdown

    rows = compare(_campaign())
    concl = conclusions(rows)
    text = to_markdown(rows, concl)
    write_markdown(markdown, "# Spindle platform: the thesis's §4.2 beside mechacell\n\n"
                   "Generated by `mechacell spindle table --markdown "
                   "docs/spindle-tables.md`.\n\n" + text, force)
    if json_out:
        print_json({"rows": [r.as_dict() for r in rows],
                    "conclusions": [c.__dict__ for c in concl]})
        return
    console.print(text)


@app.command("bench")
@friendly_errors
def bench_cmd(bench: str = typer.Option(..., help="low or high (Chapter 5's benches)"),
              axis: str = typer.Option(..., help="x or y"),
              test: int = typer.Option(..., help="the thesis's test number (Tables 6-11)"),
              controller: str = typer.Option("p", help="p, or pd on the high bench"),
              coupling: bool = typer.Option(False, "--coupling",
                                            help="the low bench's coupling tests (Tables 7, "
                                                 "9): the other axis's stack as the source"),
              plot: Path = typer.Option(None, help="write the closed loop's time plot here"),
              force: bool = FORCE, json_out: bool = _JSON):
    """One test of a bench's digital twin beside the thesis's measurement."""
    check_outputs(force, plots=[plot])
    from ..devices.spindle.bench import BenchAxis
    from ..scenarios.spindle.bench import (
        bench_tests,
        coupling_tests,
        run_coupling_test,
        run_step_test,
        run_thesis_test,
        step_tests,
    )

    twin = BenchAxis.build(bench, axis)
    steps = step_tests(axis) if bench == "low" and not coupling else {}
    halves = ()
    if coupling:
        res = run_coupling_test(twin, test, keep_series=True)
        measured = [(c.ol_um, c.cl_um) for c in coupling_tests(axis)[test]]
    elif test in steps:
        # an amplitude-step test: one run, read before and after the step
        halves = run_step_test(twin, test, keep_series=True)
        res = halves[0]
        rec = steps[test]
        measured = [(half.ol_um, half.cl_um) for half in (rec.before, rec.after)]
    else:
        res = run_thesis_test(twin, controller, test, keep_series=True)
        measured = [(c.ol_um, c.cl_um(controller)) for c in bench_tests(bench, axis)[test]]
    out = res.as_dict() | {"test": test}
    if halves:
        out["components"] = [dict(c, phase=h) for h, half in zip(("before", "after"), halves,
                                                                  strict=True)
                             for c in half.as_dict()["components"]]
    side_f, side_a = res.side_peak()
    out["side_peak"] = {"freq_hz": side_f, "amplitude_um": side_a * 1e6}
    for comp, (ol, cl) in zip(out["components"], measured, strict=True):
        comp["thesis_ol_um"], comp["thesis_cl_um"] = ol, cl
    if plot is not None:
        from ..report.figures import plt

        def fig():
            f, ax = plt.subplots(2, 1, figsize=(8, 5), constrained_layout=True)
            s = res.series
            ax[0].plot(s.t, s.output("x1") * 1e6, lw=0.6)
            ax[0].set(ylabel="x [µm]", title=f"{bench} bench {axis}, test {test}, {controller}")
            ax[1].plot(s.t, s.amplifier[:, 0], lw=0.6)
            ax[1].set(xlabel="time [s]", ylabel="PEA voltage [V]")
            return f
        save_plot(out, "plot", plot, fig, force)
    if json_out:
        print_json(out)
        return
    tab = Table(title=f"{bench}-frequency bench, {axis} axis, test {test}, {controller}")
    for c in ("Hz", "V", "OL thesis", "OL twin", "CL thesis", "CL twin [µm]"):
        tab.add_column(c, justify="right")
    for c in out["components"]:
        tab.add_row(f"{c['freq_hz']:g}", f"{c['disturbance_v']:g}", f"{c['thesis_ol_um']:.1f}",
                    f"{c['ol_um']:.2f}", f"{c['thesis_cl_um']:.1f}", f"{c['cl_um']:.2f}")
    console.print(tab)
    console.print(f"largest other line in the closed loop: {side_a * 1e6:.2f} µm at "
                  f"{side_f:.1f} Hz")


@app.command("bench-table")
@friendly_errors
def bench_table_cmd(markdown: Path = typer.Option(None, help="write the tables as Markdown"),
                    force: bool = FORCE, json_out: bool = _JSON):
    """Tables 6-11 (with the amplitude-step and coupling tests) beside the bench twins."""
    check_outputs(force, files=[markdown])
    from ..scenarios.spindle.bench import all_rows, bench_markdown

    rows = all_rows()
    text = bench_markdown(rows)
    write_markdown(markdown, "# Spindle platform benches: the thesis's Chapter 5 beside the "
                   "digital twins\n\nGenerated by `mechacell spindle bench-table "
                   "--markdown docs/spindle-bench-tables.md`. Amplitudes in ±µm; "
                   "the thesis reads in 0.3 µm steps.\n\n" + text, force)
    if json_out:
        print_json({"rows": [r.as_dict() for r in rows]})
        return
    console.print(text)


@app.command("export-c")
@friendly_errors
def export_c_cmd(controller: str = typer.Option(..., help="pd, cascade, ara or p"),
                 axis: str = typer.Option("x", help="x or y (the campaign's device builds "
                                          "both alike; a bench's axes differ)"),
                 bench: str = typer.Option(None, help="a bench twin's controller instead "
                                           "(low or high; p or pd)"),
                 out: Path = _export.OUT, float_: bool = _export.FLOAT,
                 prefix: str = _export.PREFIX, samples: int = _export.SAMPLES,
                 check: bool = _export.CHECK, force: bool = FORCE, json_out: bool = _JSON):
    """Export one spindle controller as C99, with test vectors and a check harness
    (docs/deploy.md)."""
    from ..errors import InputError
    from ..scenarios.spindle.campaign import CONTROLLERS
    from ..scenarios.spindle.deploy import export_graph

    allowed = ("p", "pd") if bench is not None else CONTROLLERS
    if controller not in allowed:
        raise InputError(f"controller must be one of {', '.join(allowed)}"
                         f"{' on a bench' if bench is not None else ''}, got {controller!r}")
    name = f"spindle_{bench + '_' if bench else ''}{controller}_{axis}"
    prefix = prefix or name
    _export.prepare(out, name, prefix, force, check)
    if bench is not None:
        from ..scenarios.spindle.deploy import bench_export_graph

        graph, vectors, ports = bench_export_graph(bench, controller, axis, samples)
    else:
        graph, vectors, ports = export_graph(_campaign(), controller, axis, samples)
    _export.run(graph, vectors, ports, out, name, prefix, "float" if float_ else "double",
                force, check, json_out)
