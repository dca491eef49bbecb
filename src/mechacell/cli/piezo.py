"""``mechacell piezo``: hysteresis fitting, loops and the piezo demo."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.table import Table

from ._common import FORCE, check_outputs, console, friendly_errors, print_json

app = typer.Typer(help="Piezo stack actuators: hysteresis, creep, amplifiers.",
                  no_args_is_help=True)


@app.command("fit-hysteresis")
@friendly_errors
def fit_hysteresis_cmd(
    data: Path = typer.Argument(..., help="CSV with columns t,v,x (s, V, µm) or a .mat file"),
    model: str = typer.Option("asymmetric", help="generalized | asymmetric | rate-dependent"),
    starts: int = typer.Option(8, help="number of seeded least-squares starts"),
    seed: int = typer.Option(0, help="seed of the random starts"),
    fix_n: float = typer.Option(None, help="hold the exponent n at this value (thesis: 1)"),
    x_unit: str = typer.Option("um", help="unit of x in the file: um, mm, m, nm"),
    t_signal: str = typer.Option("t", help="name of the time vector or dSPACE signal"),
    v_signal: str = typer.Option("v", help="name of the voltage vector or dSPACE signal"),
    x_signal: str = typer.Option("x", help="name of the displacement vector or dSPACE signal"),
    plot: Path = typer.Option(None, help="write the measured and fitted loop to this PNG"),
    force: bool = FORCE,
    json_out: bool = typer.Option(False, "--json", help="print one JSON object"),
):
    """Fit a Bouc-Wen hysteresis model to a measured voltage/displacement record."""
    check_outputs(force, plots=[plot])
    from ..io.measurements import read_loop
    from ..piezo.identify import PARAM_UNITS, fit_hysteresis

    rec = read_loop(data, signals={"t": t_signal, "v": v_signal, "x": x_signal}, x_unit=x_unit)
    fit = fit_hysteresis(rec, model, n_starts=starts, seed=seed,
                         fixed=None if fix_n is None else {"n": fix_n})
    params = fit.params_um()
    result = {"model": fit.variant, "params": params,
              "units": {k: PARAM_UNITS[k] for k in params},
              "rmse_um": fit.rmse * 1e6, "rmse_pct_of_range": fit.rmse_pct_of_range,
              "n_samples": int(rec.t.size), "resampled": fit.resampled}
    if plot is not None:
        from ..report import piezo_figures as figs

        r = rec.resampled()
        figs.save(figs.plot_fit(r.v, r.x, fit.predict(r.v, r.dt),
                                f"{fit.variant} Bouc-Wen fit, RMSE {result['rmse_um']:.3g} µm"),
                  plot, overwrite=force)
        result["plot"] = str(plot)
    if json_out:
        print_json(result)
        return
    table = Table(title=f"{fit.variant} Bouc-Wen fit of {data.name}")
    table.add_column("parameter")
    table.add_column("value", justify="right")
    table.add_column("unit")
    for k, v in params.items():
        table.add_row(k, f"{v:.6g}", PARAM_UNITS[k])
    console.print(table)
    console.print(f"RMSE {result['rmse_um']:.4g} µm = {result['rmse_pct_of_range']:.3g} % of "
                  f"the displacement range ({rec.t.size} samples)")


@app.command("loop")
@friendly_errors
def loop_cmd(
    actuator: str = typer.Option(..., help="catalog id (pst150, pst1000-25, ...) or TOML path"),
    amplitude: float = typer.Option(..., help="voltage amplitude [V]"),
    freq: list[float] = typer.Option(..., help="frequency [Hz]; repeat for several loops"),
    offset: float = typer.Option(None, help="mean voltage [V]; default: the amplitude"),
    out: Path = typer.Option(..., help="PNG file to write"),
    force: bool = FORCE,
    json_out: bool = typer.Option(False, "--json", help="print one JSON object"),
):
    """Draw an actuator's steady hysteresis loops at several frequencies."""
    check_outputs(force, plots=[out])
    from ..piezo.catalog import load_actuator
    from ..piezo.loops import loop_metrics, steady_loop
    from ..report import piezo_figures as figs

    act = load_actuator(actuator)
    loops = [steady_loop(act, amplitude, f, offset=offset) for f in freq]
    figs.save(figs.plot_loops(loops, f"{act.name}, {amplitude:g} V amplitude"), out,
              overwrite=force)
    rows = [{"freq_hz": lp["freq_hz"]} | loop_metrics(lp) for lp in loops]
    if json_out:
        print_json({"actuator": act.name, "loops": rows, "plot": str(out)})
        return
    table = Table(title=f"{act.name} loops ({out})")
    for col in ("freq [Hz]", "stroke [µm]", "branch gap [µm]", "gap / stroke [%]"):
        table.add_column(col, justify="right")
    for r in rows:
        table.add_row(f"{r['freq_hz']:g}", f"{r['stroke_um']:.2f}", f"{r['max_gap_um']:.2f}",
                      f"{r['hysteresis_pct']:.1f}")
    console.print(table)


@app.command("demo")
@friendly_errors
def demo_cmd(
    out: Path = typer.Option(Path("mechacell-demo"), help="folder for the PNG figures"),
    force: bool = FORCE,
    json_out: bool = typer.Option(False, "--json", help="print one JSON object"),
):
    """Loops, creep and amplifier limit of the thesis's actuators, as PNGs and a summary."""
    from ..report.piezo_demo import run_piezo_demo

    summary = run_piezo_demo(out, overwrite=force)
    if json_out:
        print_json(summary)
        return
    table = Table(title="PST 150/10/40 VS15 loops, 0-150 V")
    for col in ("freq [Hz]", "stroke [µm]", "branch gap [µm]"):
        table.add_column(col, justify="right")
    for r in summary["pst150_loops"]:
        table.add_row(f"{r['freq_hz']:g}", f"{r['stroke_um']:.2f}", f"{r['max_gap_um']:.2f}")
    console.print(table)
    c = summary["creep"]
    console.print(f"creep: {c['step_um']:.1f} µm step drifts {c['drift_16s_um_log_law']:.2f} µm "
                  f"in 16 s (log law), {c['drift_16s_um_lags']:.2f} µm (fitted lags)")
    a = summary["amplifier"]
    console.print(
        f"amplifier: {a['amplifier']} into {a['c_load_uf']:g} µF, slew limit "
        f"{a['slew_limit_v_per_s'] / 1e3:.2f} kV/s; a {a['freq_hz']:g} Hz, "
        f"{a['command_amplitude_v']:g} V command comes out as a triangle of "
        f"{a['output_amplitude_v']:.2f} V (fundamental {a['output_fundamental_v']:.2f} V); "
        f"largest undistorted sine {a['max_undistorted_amplitude_v']:.2f} V")
    for f in summary["figures"]:
        console.print(f"wrote {f}")
