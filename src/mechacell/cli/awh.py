"""``mechacell awh``: the active workpiece holder's campaign, steps, Bode and workspace."""

from __future__ import annotations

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
    write_markdown,
)
from ._common import save_plot as _save_plot

app = typer.Typer(help="Active workpiece holder: 3-actuator piezo platform and its PID.",
                  no_args_is_help=True)

_DEVICE = typer.Option("awh", help="device file: catalog id or TOML path")
_JSON = typer.Option(False, "--json", help="print one JSON object")
_NO_HYST = typer.Option(False, "--no-hysteresis", help="linear stacks (no Bouc-Wen, no creep)")


def _campaign(device: str, no_hysteresis: bool = False):
    from ..devices.awh import AWH
    from ..scenarios.awh.campaign import AWHCampaign

    return AWHCampaign(AWH.from_file(device), hysteresis=not no_hysteresis,
                    creep=not no_hysteresis)


def _events_note(events):
    if events:
        kinds = sorted({(e["kind"], e["channel"]) for e in events})
        console.print("limit events: " + ", ".join(f"{k} on {c}" for k, c in kinds))


@app.command("run")
@friendly_errors
def run_cmd(test: int = typer.Option(..., help="disturbance test 1..10 (Table 2)"),
            device: str = _DEVICE, no_hysteresis: bool = _NO_HYST,
            plot: Path = typer.Option(None, help="write the DOF and actuator time plots here"),
            c_code: bool = _export.C_CODE, force: bool = FORCE, json_out: bool = _JSON):
    """Run one disturbance test: open and closed loop, amplitudes and containment."""
    check_outputs(force, plots=[plot])
    camp = _campaign(device, no_hysteresis)
    res = camp.run_test(test, keep_series=plot is not None, c_code=c_code)
    out = res.as_dict()
    from ..report import awh_figures as figs

    _save_plot(out, "plot", plot,
               lambda: figs.plot_test(res, camp.spec.protocol.analysis_window_s), force)
    if json_out:
        print_json(out)
        return
    table = Table(title=f"AWH test {test}")
    for col in ("Hz", "quantity", "OL", "CL", "containment %"):
        table.add_column(col, justify="right")
    for comp in out["components"]:
        for q, v in {**comp["dof"], **comp["actuators"]}.items():
            pct = "–" if v["containment_pct"] is None else f"{v['containment_pct']:.1f}"
            table.add_row(f"{comp['freq_hz']:g}", q, f"{v['ol']:.3f}", f"{v['cl']:.3f}", pct)
    console.print(table)
    _events_note(out["limit_events"])


@app.command("step")
@friendly_errors
def step_cmd(axis: str = typer.Option(..., help="z | theta_x | theta_y"),
             device: str = _DEVICE, no_hysteresis: bool = _NO_HYST,
             plot: Path = typer.Option(None, help="write the step's time plot here"),
             force: bool = FORCE, json_out: bool = _JSON):
    """Step test of the tracking PID (thesis Figures 47–49)."""
    check_outputs(force, plots=[plot])
    camp = _campaign(device, no_hysteresis)
    res = camp.run_step(axis, keep_series=plot is not None)
    out = res.as_dict()
    from ..report import awh_figures as figs

    _save_plot(out, "plot", plot, lambda: figs.plot_step(res), force)
    if json_out:
        print_json(out)
        return
    console.print(f"step on {axis} to {out['target']:.4g} {out['unit']}: 2 % settling "
                  f"{out['settling_time_s'] * 1e3:.2f} ms, overshoot {out['overshoot']:.3g} "
                  f"{out['unit']}, final {out['final']:.4g} {out['unit']}")


@app.command("workspace")
@friendly_errors
def workspace_cmd(device: str = _DEVICE,
                  radius_mm: float = typer.Option(None, help="study another radius [mm]"),
                  json_out: bool = _JSON):
    """Workspace about mid-stroke and the small-angle error at its corners."""
    from ..devices.awh import AWH, small_angle_error

    awh = AWH.from_file(device)
    if radius_mm is not None:
        awh = awh.scaled(radius=radius_mm * 1e-3)
    ws = awh.workspace
    err = small_angle_error(ws)
    hr = ws.half_ranges
    out = {"radius_mm": awh.radius * 1e3, "stroke_um": ws.stroke * 1e6,
           "z_um": hr[0] * 1e6, "theta_x_urad": hr[1] * 1e6, "theta_y_urad": hr[2] * 1e6,
           "small_angle": {"max_actuator_error_um": err["max_travel_error_m"] * 1e6,
                           "max_theta_error_urad": float(np.max(err["max_dof_error"][1:])) * 1e6,
                           "max_lateral_shift_um": err["max_lateral_shift_m"] * 1e6}}
    if json_out:
        print_json(out)
        return
    console.print(f"R = {out['radius_mm']:g} mm, stroke {out['stroke_um']:g} µm: z ±"
                  f"{out['z_um']:.2f} µm, θx ±{out['theta_x_urad']:.2f} µrad, θy ±"
                  f"{out['theta_y_urad']:.2f} µrad about mid-stroke")
    sa = out["small_angle"]
    console.print(f"small-angle map at the corners: actuator error "
                  f"{sa['max_actuator_error_um']:.2e} µm, angle error "
                  f"{sa['max_theta_error_urad']:.2e} µrad, attachment points "
                  f"shift sideways by up to {sa['max_lateral_shift_um']:.3g} µm")


@app.command("bode")
@friendly_errors
def bode_cmd(device: str = _DEVICE,
             plot: Path = typer.Option(None, help="write the coupling Bode (Figure 43) here"),
             containment_plot: Path = typer.Option(None, help="write Figure 46b here"),
             force: bool = FORCE, json_out: bool = _JSON):
    """Coupling Bode, modes, the simplified-vs-full scheme gap and the rejection loop's
    containment curve."""
    check_outputs(force, plots=[plot, containment_plot])
    from ..scenarios.awh.tuning import containment_curve

    camp = _campaign(device)
    awh = camp.awh
    freqs = np.geomspace(10, 10_000, 300)
    mag, ph = awh.coupling_bode(freqs)
    fc = np.geomspace(100, 1000, 31)
    curves = {"without hysteresis": containment_curve(awh, camp.tuning, fc, hysteresis=False),
              "with low-pass hysteresis": containment_curve(awh, camp.tuning, fc)}
    tu = camp.tuning
    out = {"modes_hz": awh.natural_frequencies_hz(),
           "scheme_difference_db": awh.scheme_difference_db(freqs),
           "static_coupling_um_per_kn": mag[:, :, 0] * 1e9,
           "coupling_at_1khz_um_per_kn": mag[:, :, np.argmin(abs(freqs - 1000))] * 1e9,
           "tracking": {**tu.tracking.__dict__,
                        "phase_margin_deg": tu.tracking_phase_margin_deg},
           "rejection": {**tu.rejection.__dict__,
                         "peak_sensitivity": tu.rejection_peak_sensitivity,
                         "min_containment_pct": 100 * tu.rejection_min_containment,
                         "low_end_containment_pct": 100 * tu.rejection_low_end_containment},
           "hysteresis_lowpass": {"gain": tu.lowpass.gain, "cutoff_hz": tu.lowpass.cutoff_hz},
           "containment_curve": {"freq_hz": fc, **curves}}
    from ..report import awh_figures as figs

    _save_plot(out, "plot", plot, lambda: figs.plot_coupling(freqs, mag, ph), force)
    _save_plot(out, "containment_plot", containment_plot,
               lambda: figs.plot_containment(fc, curves), force)
    if json_out:
        print_json(out)
        return
    from ..io.thesis import thesis_claims

    gap = thesis_claims()["awh_scheme_gap"].value
    console.print(f"modes: {', '.join(f'{f:.0f}' for f in out['modes_hz'])} Hz; full vs simplified"
                  f" scheme differ by at most {out['scheme_difference_db']:.2f} dB (thesis < "
                  f"{gap:g})")
    console.print("coupling at 1 kHz [µm/kN]:\n" + np.array2string(
        out["coupling_at_1khz_um_per_kn"], precision=3))
    console.print(f"rejection loop containment: {curves['with low-pass hysteresis'][0]:.1f} % at "
                  f"100 Hz, {curves['with low-pass hysteresis'][-1]:.1f} % at 1 kHz (low-pass "
                  f"hysteresis); {curves['without hysteresis'][0]:.1f} / "
                  f"{curves['without hysteresis'][-1]:.1f} % without")


@app.command("table")
@friendly_errors
def table_cmd(device: str = _DEVICE, json_out: bool = _JSON,
              markdown: Path = typer.Option(None, help="also write the tables as Markdown"),
              force: bool = FORCE):
    """Run tests 1–10 and print the thesis's Tables 3–4 beside mechacell's values."""
    check_outputs(force, files=[markdown])
    from ..scenarios.awh.compare import compare, to_markdown

    camp = _campaign(device)
    rows = compare(camp.run_all())
    md = to_markdown(rows)
    write_markdown(markdown, md + "\n", force)
    if json_out:
        print_json({"rows": [r.as_dict() for r in rows]})
        return
    console.print(md, markup=False, highlight=False)


@app.command("export-c")
@friendly_errors
def export_c_cmd(out: Path = _export.OUT, device: str = _DEVICE,
                 float_: bool = _export.FLOAT, prefix: str = _export.PREFIX,
                 samples: int = _export.SAMPLES, check: bool = _export.CHECK,
                 force: bool = FORCE, json_out: bool = _JSON):
    """Export the 3-axis PID set with its bumpless switching as C99, with test vectors
    and a check harness (docs/deploy.md)."""
    from ..scenarios.awh.deploy import export_graph

    name, prefix = "awh_pid", prefix or "awh"
    _export.prepare(out, name, prefix, force, check)
    graph, vectors, ports = export_graph(_campaign(device), samples)
    _export.run(graph, vectors, ports, out, name, prefix, "float" if float_ else "double",
                force, check, json_out)
