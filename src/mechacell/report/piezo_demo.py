"""The piezo demo: loops, creep and the amplifier limit for the thesis's actuators."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..piezo.catalog import load_actuator, load_amplifier
from ..piezo.loops import loop_metrics, steady_loop
from . import piezo_figures as fig
from .figures import figure_path

__all__ = ["run_piezo_demo", "DEMO_FIGURES"]

#: the files the demo writes into its folder
DEMO_FIGURES = ("loops_pst150.png", "loop_pst1000-25.png", "creep_pst150.png",
                "amplifier_svr150.png")


def _fundamental(t, y, freq):
    a = np.column_stack([np.sin(2 * np.pi * freq * t), np.cos(2 * np.pi * freq * t),
                         np.ones_like(t)])
    c, *_ = np.linalg.lstsq(a, y, rcond=None)
    return float(np.hypot(c[0], c[1]))


def amplifier_sine_test(amp_ref="svr150-3", c_load=14.4e-6, freq=100.0, amplitude=75.0,
                        offset=75.0, dt=1e-5, duration=0.3) -> dict:
    """A sine command through a current-limited amplifier: what comes out in steady state."""
    amp = load_amplifier(amp_ref)
    t = np.arange(0.0, duration, dt)
    expected = offset + amplitude * np.sin(2 * np.pi * freq * t)
    res = amp.run((expected - amp.offset) / amp.gain, dt, c_load, v0=offset)
    keep = t >= duration - 5 / freq  # the last five cycles, after the offset has settled
    y = res.v_out[keep]
    return {
        "amplifier": amp.name, "c_load_uf": c_load * 1e6, "freq_hz": freq,
        "command_amplitude_v": amplitude,
        "output_amplitude_v": float(np.ptp(y) / 2),
        "output_fundamental_v": _fundamental(t[keep], y, freq),
        "slew_limit_v_per_s": amp.slew_limit(c_load),
        "max_undistorted_amplitude_v": float(amp.max_undistorted_amplitude(freq, c_load)),
        "current_limited_fraction": float(res.current_limited[keep].mean()),
        "trace": {"t": t[keep] - t[keep][0], "expected": expected[keep], "actual": y},
    }


def run_piezo_demo(out_dir: str | Path, *, overwrite: bool = False) -> dict:
    """Write the demo figures (:data:`DEMO_FIGURES`) to ``out_dir`` and return the summary
    numbers. Figures already in the folder are refused unless ``overwrite``, before any
    work."""
    from ..io.files import check_folder

    out = check_folder(out_dir, "demo folder")
    for name in DEMO_FIGURES:
        figure_path(out / name, overwrite=overwrite)
    summary: dict = {"figures": []}

    def save(figure, name):
        summary["figures"].append(str(fig.save(figure, out / name, overwrite=overwrite)))

    pst150 = load_actuator("pst150")
    loops = [steady_loop(pst150, 75.0, f) for f in (1.0, 50.0, 100.0, 200.0)]
    summary["pst150_loops"] = [{"freq_hz": lp["freq_hz"]} | loop_metrics(lp) for lp in loops]
    save(
        fig.plot_loops(loops, f"{pst150.name}, 0-150 V (cf. thesis Figure 20)"),
        "loops_pst150.png")

    pst1000 = load_actuator("pst1000-25")
    lp = steady_loop(pst1000, 500.0, 200.0)
    summary["pst1000_loop_200hz"] = loop_metrics(lp)
    save(
        fig.plot_loops([lp], f"{pst1000.name}, 500 V at 200 Hz (cf. thesis Figure 44)"),
        "loop_pst1000-25.png")

    t = np.linspace(0.0, 16.0, 1601)
    y0 = steady_loop(pst150, 75.0, 1.0)["x"].max()  # full-stroke step of the stack
    lags = pst150.creep_lags(t_end=100.0)
    log_curve = pst150.creep.step_response(t, y0)
    lag_curve = y0 * lags.step_response(t) / lags.step_response(pst150.creep.t0)
    summary["creep"] = {"step_um": y0 * 1e6,
                        "drift_16s_um_log_law": pst150.creep.drift(16.0, y0) * 1e6,
                        "drift_16s_um_lags": float(lag_curve[-1] - y0) * 1e6,
                        "lag_time_constants_s": list(lags.taus)}
    save(
        fig.plot_creep(t, {"log law (eq. 8)": log_curve, "sum of lags (fitted)": lag_curve},
                       f"{pst150.name} creep after a {y0 * 1e6:.1f} µm step"),
        "creep_pst150.png")

    amp = load_amplifier("svr150-3")
    freq = np.geomspace(1.0, 2000.0, 200)
    cp = pst150.linear.capacitance
    curves = {f"{cp * 1e6:g} µF (datasheet)": amp.max_undistorted_amplitude(freq, cp),
              f"{2 * cp * 1e6:g} µF (loaded)": amp.max_undistorted_amplitude(freq, 2 * cp)}
    test = amplifier_sine_test(c_load=2 * cp)
    trace = test.pop("trace")
    summary["amplifier"] = test
    save(
        fig.plot_amplifier_limit(freq, curves, trace,
                                 f"{amp.name} into {pst150.name} (cf. thesis Figure 65)"),
        "amplifier_svr150.png")
    return summary
