"""Redo the bench calibrations that ``data/devices/spindle_benches.toml`` records
(``python -m mechacell.scenarios.spindle.bench`` prints the fitted values)."""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from ....devices.spindle import SpindleAxis
from ....devices.spindle.bench import BenchAxis, load_benches, thesis_bench_data
from ....sim.analysis import sine_amplitudes
from ....sim.engine import DEFAULT_FS, DEFAULT_SUBSTEPS
from .runners import run_bench
from .tables import amplifier_monitor_ratio
from .thesis import bench_tests, coupling_tests


def _fit_amplifier(spec):
    from scipy.optimize import minimize_scalar

    rows = np.array(thesis_bench_data()["amplifier_monitor"])
    small = rows[rows[:, 1] <= 22.5]

    def cost(logr):
        s = spec.model_copy(deep=True)
        s.amplifier.output_resistance_ohm = math.exp(logr)
        twin = BenchAxis.build("low", "y", s)
        pred = amplifier_monitor_ratio(twin, small[:, 0])
        return float(np.sum(np.log(pred / (small[:, 2] / small[:, 1])) ** 2))

    res = minimize_scalar(cost, bounds=(math.log(10.0), math.log(1e4)), method="bounded")
    return math.exp(res.x)


@cache
def _moving_mass(device: str) -> float:
    return SpindleAxis.from_file(device).absorber_mass


def _open_loop_rows(bench, axis):
    """Every open-loop reading of the axis's table as (freq, volts, metres); the open
    loop is linear, so the components of a multi-frequency test count alone."""
    comps = [c for t in bench_tests(bench, axis).values() for c in t if c.ol_um > 0]
    return (np.array([c.freq_hz for c in comps]), np.array([c.volts for c in comps]),
            np.array([c.ol_um for c in comps]) * 1e-6)


def _fit_open_loop(spec, bench, axis, free_resonance: bool, second_mode: bool = False):
    """Damping and force per volt (and the resonance, and a second mode's resonance,
    stiffness ratio and damping) to every open-loop reading of the axis's table.

    With the resonance free the starts do not read the file's values (a rerun must give
    the same fit): the first mode from the reading with the most motion per volt, the
    force per volt in closed form for each start."""
    from scipy.optimize import least_squares

    f, v, ol = _open_loop_rows(bench, axis)
    base = getattr(getattr(spec, bench), axis)
    n_res = 1 if free_resonance else 0
    weight = 1.0 / np.maximum(ol, 0.3e-6)   # the sensor reads in 0.3 um steps

    def twin_for(z):
        extra = {"resonance_hz": math.exp(z[2])} if free_resonance else {}
        if second_mode:
            extra["second_mode"] = {"resonance_hz": math.exp(z[2 + n_res]),
                                    "stiffness_ratio": math.exp(z[3 + n_res]),
                                    "damping_ratio": math.exp(z[4 + n_res])}
        a = replace_axis(spec, bench, axis, damping_ratio=math.exp(z[0]),
                         disturbance_n_per_v=math.exp(z[1]), **extra)
        return BenchAxis.build(bench, axis, a)

    def resid(z):
        return (twin_for(z).open_loop(f, v) - ol) * weight

    def with_best_gain(z):
        unit = twin_for(z).open_loop(f, v) / math.exp(z[1])
        g = np.sum(weight**2 * unit * ol) / np.sum(weight**2 * unit**2)
        return [z[0], math.log(g), *z[2:]]

    # a damping ratio below 0.2 % is not a steel structure's (the fit would take it)
    lo, hi = [math.log(0.002), -math.inf], [math.log(0.2), math.inf]
    starts = [[math.log(base.damping_ratio), math.log(base.disturbance_n_per_v)]]
    if free_resonance:
        # within an octave of the liveliest reading, and below what the stiffness can
        # carry with the device's mass on it
        f1 = float(f[np.argmax(ol / v)])
        f_max = 0.95 * math.sqrt(base.stiffness_n_per_um * 1e6 / _moving_mass(spec.device)) / (
            2 * math.pi)
        lo.append(math.log(f1 / 2))
        hi.append(math.log(min(2 * f1, f_max)))
        starts = [[math.log(0.01), 0.0, math.log(min(q * f1, 0.99 * f_max))]
                  for q in (0.9, 1.0, 1.1)]
    if second_mode:
        # the second mode from half to twice the first: start from several places
        lo += [math.log(0.5 * f1), math.log(0.01), math.log(0.002)]
        hi += [math.log(2.0 * f1), math.log(100.0), math.log(0.2)]
        starts = [z + [math.log(r * f1), 0.0, math.log(0.01)] for z in starts
                  for r in (0.7, 0.85, 1.2, 1.4)]
    if free_resonance:
        starts = [with_best_gain(np.clip(z, lo, hi)) for z in starts]
    sols = [least_squares(resid, np.clip(z, lo, hi), bounds=(lo, hi)) for z in starts]
    sol = min(sols, key=lambda s_: s_.cost)
    return sol.x, resid(sol.x)


def _fit_stiffness(spec, axis):
    """The high bench's stiffness, with the open loop refitted at each trial (the
    device's mass does not scale with the structure, so the open-loop fit depends on
    it), to the P controller's single-frequency closed-loop rows; the PD rows are then
    predictions. Returns what :func:`_apply_open_loop_fit` returns at that stiffness."""
    from scipy.optimize import minimize_scalar

    rows = [(t[0][0], t[0][1], t[0][3]) for t in bench_tests("high", axis).values()
            if len(t) == 1]

    def trial(logk):
        s_k = replace_axis(spec, "high", axis, stiffness_n_per_um=math.exp(logk))
        return _apply_open_loop_fit(s_k, "high", axis)

    def cost(logk):
        twin = BenchAxis.build("high", axis, trial(logk)[0])
        err = 0.0
        for f, v, cl in rows:
            ours = run_bench(twin, "p", [(f, v)]).closed_loop[0] * 1e6
            err += math.log(max(ours, 0.3) / max(cl, 0.3)) ** 2
        return err

    res = minimize_scalar(cost, bounds=(math.log(0.1), math.log(20.0)), method="bounded",
                          options={"xatol": 1e-2})
    return trial(res.x)


def replace_axis(spec, bench, axis, **changes):
    """``spec`` with one bench axis's entries changed, validated (a nested entry may be
    given as a dict)."""
    s = spec.model_copy(deep=True)
    b = getattr(s, bench)
    a = getattr(b, axis)
    setattr(b, axis, type(a).model_validate({**a.model_dump(), **changes}))
    return s


def _fit_coupling(spec, axis):
    """Force per volt of the other axis's stack: linear in the open-loop readings."""
    s = replace_axis(spec, "low", axis, coupling_n_per_v=1.0)
    twin = BenchAxis.build("low", axis, s)
    load = load_benches()
    n = int(round(load.duration_s * DEFAULT_FS)) * DEFAULT_SUBSTEPS
    t = np.arange(n) / (DEFAULT_FS * DEFAULT_SUBSTEPS)
    unit, ol = [], []
    for comps in coupling_tests(axis).values():
        freqs = [c.freq_hz for c in comps]
        v = twin.source_voltage(freqs, [c.expected_v for c in comps], t)
        real = sine_amplitudes(t, v, freqs, t_start=load.analysis_window_s[0])
        per = twin.open_loop(freqs, real, gain=1.0)
        for c, p_ in zip(comps, per, strict=True):
            if c.ol_um > 0:
                unit.append(p_)
                ol.append(c.ol_um * 1e-6)
    unit, ol = np.array(unit), np.array(ol)
    w = 1.0 / np.maximum(ol, 0.3e-6)
    g = float(np.sum(w**2 * unit * ol) / np.sum(w**2 * unit**2))
    return g, (g * unit - ol) / np.maximum(ol, 0.3e-6)


def _apply_open_loop_fit(spec, bench, axis):
    """``spec`` with the axis's open-loop fit in it, the fitted values and residuals."""
    high = bench == "high"
    z, res = _fit_open_loop(spec, bench, axis, free_resonance=high, second_mode=high)
    vals = dict(damping_ratio=math.exp(z[0]), disturbance_n_per_v=math.exp(z[1]))
    if high:
        vals["resonance_hz"] = math.exp(z[2])
        vals["second_mode"] = {"resonance_hz": math.exp(z[3]),
                               "stiffness_ratio": math.exp(z[4]),
                               "damping_ratio": math.exp(z[5])}
    return replace_axis(spec, bench, axis, **vals), vals, res


def main():  # pragma: no cover - a maintenance script
    spec = load_benches()
    r0 = _fit_amplifier(spec)
    print(f"amplifier output resistance {r0:.1f} Ohm")
    spec.amplifier.output_resistance_ohm = r0
    for bench, axis in (("low", "x"), ("low", "y"), ("high", "x"), ("high", "y")):
        if bench == "high":
            spec, vals, res = _fit_stiffness(spec, axis)
            vals["stiffness_n_per_um"] = getattr(spec.high, axis).stiffness_n_per_um
        else:
            spec, vals, res = _apply_open_loop_fit(spec, bench, axis)
        if bench == "low":
            g, res_c = _fit_coupling(spec, axis)
            spec = replace_axis(spec, bench, axis, coupling_n_per_v=g)
            vals["coupling_n_per_v"] = g
            print("  coupling open-loop relative residuals", np.round(res_c, 2))
        print(bench, axis, {k: round(x, 6) if isinstance(x, float)
                            else {kk: round(xx, 6) for kk, xx in x.items()}
                            for k, x in vals.items()},
              "open-loop relative residuals", np.round(res, 2))
    print(spec.model_dump_json(indent=1))

