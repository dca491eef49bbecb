"""``mechacell piezo``: hysteresis fitting, loops and the piezo demo."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.table import Table

from ..errors import InputError
from ..io.files import require_suffix
from ._common import FORCE, check_outputs, console, friendly_errors, print_json, styled

app = typer.Typer(help="Piezo stack actuators: hysteresis, creep, amplifiers.",
                  no_args_is_help=True)


@app.command("fit-hysteresis")
@friendly_errors
def fit_hysteresis_cmd(
    data: Path = typer.Argument(..., help="CSV with columns t,v,x (s, V, µm) or a .mat file"),
    model: str = typer.Option("auto", help="auto (every model, the best on held-out data) "
                              "| pi | pi-asymmetric | pi-rate | pi-generalized | generalized | "
                              "asymmetric | rate-dependent"),
    validate: Path = typer.Option(None, help="validate on this record instead of the "
                                  "last part of DATA"),
    split: float = typer.Option(0.7, help="share of DATA fitted when there is no "
                                "--validate record (the rest is held out)"),
    warmup: float = typer.Option(None, help="seconds left out of every error at the start "
                                 "(default: the input's rest before it moves, then half "
                                 "a period of its motion)"),
    starts: int = typer.Option(4, help="number of seeded least-squares starts (Bouc-Wen)"),
    seed: int = typer.Option(0, help="seed of the random starts"),
    fix_n: float = typer.Option(None, help="hold the Bouc-Wen exponent n (thesis: 1)"),
    x_unit: str = typer.Option("um", help="unit of x in the file: um, mm, m, nm"),
    t_signal: str = typer.Option("t", help="name of the time vector or dSPACE signal"),
    v_signal: str = typer.Option("v", help="name of the voltage vector or dSPACE signal"),
    x_signal: str = typer.Option("x", help="name of the displacement vector or dSPACE signal"),
    plot: Path = typer.Option(None, help="write the measured and fitted loop to this PNG"),
    actuator_section: Path = typer.Option(None, "--actuator-section", help="write the "
                                          "chosen PI model as an actuator file's "
                                          "[hysteresis] section (TOML) here"),
    force: bool = FORCE,
    json_out: bool = typer.Option(False, "--json", help="print one JSON object (errors "
                                  "too)"),
):
    """Fit hysteresis models to a measured record and judge them on data they did not see."""
    if actuator_section is not None:
        require_suffix(actuator_section, ".toml", "a TOML section")
    check_outputs(force, plots=[plot], files=[actuator_section])
    from ..io.measurements import read_loop
    from ..piezo.identify import PARAM_UNITS
    from ..piezo.model_choice import MODELS, choose_model, fit_model, warmup_s

    if model != "auto" and model not in MODELS:
        raise InputError(f"unknown model {model!r}; choose from auto, {', '.join(MODELS)}")
    from ..piezo.model_choice import PI_MODELS

    if actuator_section is not None and model not in ("auto", *PI_MODELS):
        raise InputError(f"--actuator-section writes PI models ({', '.join(PI_MODELS)}); "
                         f"{model} is a Bouc-Wen variant")
    signals = {"t": t_signal, "v": v_signal, "x": x_signal}
    import logging

    logging.getLogger("mechacell.piezo").info(f"reading {data.name}")
    rec = read_loop(data, signals=signals, x_unit=x_unit)
    other = read_loop(validate, signals=signals, x_unit=x_unit) if validate else None
    kw = {"validate": other, "split": split, "warmup": warmup, "n_starts": starts,
          "seed": seed, "fixed": None if fix_n is None else {"n": fix_n}}
    if model == "auto":
        chosen, fits = choose_model(rec, **kw)
    else:
        chosen = fit_model(model, rec, **kw)
        fits = [chosen]
    params = chosen.params
    units = {k: PARAM_UNITS[k] for k in params if k in PARAM_UNITS}
    result = {"model": chosen.model, "params": params, "units": units,
              "rmse_um": chosen.fit_rmse * 1e6, "rmse_pct_of_range": chosen.fit_pct,
              "validation": chosen.as_dict()["validation"],
              "validated_on": str(validate) if validate else f"the last {1 - split:.0%} of "
                              f"{data.name}",
              "warmup_s": warmup_s(rec.resampled()) if warmup is None else warmup,
              "warnings": chosen.warnings, "models": [f.as_dict() for f in fits],
              "n_samples": int(rec.t.size), "resampled": not rec.is_uniform()}
    if plot is not None:
        from ..report import piezo_figures as figs

        r = rec.resampled()
        figs.save(figs.plot_fit(r.v, r.x, chosen.predictor(r.v, r.dt),
                                f"{chosen.model} fit, validation RMSE "
                                f"{chosen.val_rmse * 1e6:.3g} µm"),
                  plot, overwrite=force)
        result["plot"] = str(plot)
    if actuator_section is not None:
        result["actuator_section"] = str(_write_section(chosen, actuator_section, data,
                                                        force))
    if json_out:
        print_json(result)
        return
    table = Table(title=f"hysteresis models for {data.name}, judged on "
                        f"{result['validated_on']}")
    for col in ("model", "parameters", "fit % of range", "validation % of range",
                "warnings", "s"):
        table.add_column(col, justify="right" if col != "model" else "left")
    for f in sorted(fits, key=lambda f: f.val_rmse):
        mark = " (chosen)" if f is chosen else ""
        table.add_row(f.model + mark, str(f.n_params), f"{f.fit_pct:.3f}",
                      f"{f.val_pct:.3f}", str(len(f.warnings)), f"{f.seconds:.1f}")
    console.print(table)
    scalars = {k: v for k, v in params.items() if not isinstance(v, list | dict)}
    console.print("parameters: " + ", ".join(
        f"{k} = {v:.6g}" + (f" {units[k]}" if k in units else "") for k, v in scalars.items()))
    console.print(f"RMSE {result['rmse_um']:.4g} µm = {result['rmse_pct_of_range']:.3g} % of "
                  f"the displacement range on the fitted data; "
                  f"{chosen.val_rmse * 1e6:.4g} µm = {chosen.val_pct:.3g} % held out "
                  f"({rec.t.size} samples)")
    for w in chosen.warnings:
        console.print(styled("warning:", "bold yellow", f" {w}"))


@app.command("compensate")
@friendly_errors
def compensate_cmd(
    data: Path = typer.Argument(..., help="identification record (CSV t,v,x or .mat)"),
    validate: Path = typer.Option(..., help="the record to track (its measured x)"),
    model: str = typer.Option("auto", help="auto or one model of fit-hysteresis"),
    warmup: float = typer.Option(None, help="seconds left out at the start"),
    starts: int = typer.Option(4, help="Bouc-Wen starts"),
    x_unit: str = typer.Option("um", help="unit of x in the files: um, mm, m, nm"),
    json_out: bool = typer.Option(False, "--json", help="print one JSON object"),
):
    """Feedforward check: the tracking error with the model's inverse against the linear
    inverse, on a record the model did not fit."""
    from ..io.measurements import read_loop
    from ..piezo.model_choice import MODELS, choose_model, compensation_check, fit_model

    if model != "auto" and model not in MODELS:
        raise InputError(f"unknown model {model!r}; choose from auto, {', '.join(MODELS)}")
    rec = read_loop(data, x_unit=x_unit)
    other = read_loop(validate, x_unit=x_unit)
    kw = {"validate": other, "warmup": warmup, "n_starts": starts}
    fit = choose_model(rec, **kw)[0] if model == "auto" else fit_model(model, rec, **kw)
    out = compensation_check(fit, rec, other, warmup).as_dict()
    if json_out:
        print_json(out)
        return
    console.print(f"{out['model']}: tracking error {out['model_inverse_rmse_um']:.3g} µm RMS "
                  f"with its inverse as feedforward, {out['linear_inverse_rmse_um']:.3g} µm "
                  f"with the linear inverse ({out['improvement']:.2f}x); offline: the "
                  f"feedforward voltage against the measured one, times the "
                  f"{out['gain_um_per_v']:.3g} µm/V gain")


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


def _write_section(chosen, path: Path, data: Path, force: bool) -> Path:
    """The chosen PI fit as a voltage modifier of unit static gain (the stack's own
    datasheet gain then sets the stroke), written as a [hysteresis] section."""
    from ..io.files import write_text_new
    from ..piezo.prandtl_ishlinskii import PIHysteresis, PIModel

    if not isinstance(chosen.fitted, PIModel):
        raise InputError(f"the chosen model is {chosen.model}, not a PI model: pass --model "
                         "pi, pi-asymmetric or pi-rate with --actuator-section")
    mod = PIHysteresis.from_fit(chosen.fitted, float(chosen.fitted.pi.weights.sum()))
    note = (f"Fitted by mechacell piezo fit-hysteresis to {data.name} ({chosen.model}; "
            f"validation RMSE {chosen.val_pct:.3g} % of range).\nUnit static gain: the "
            "stack's datasheet stroke sets the displacement.")
    return write_text_new(path, mod.toml_section(note), overwrite=force)
