"""Run the bench twins (thesis Chapter 5) and set them beside Tables 6, 8, 10 and 11.

``python -m mechacell.scenarios.spindle.bench`` redoes the calibrations that
``data/devices/spindle_benches.toml`` records and prints the fitted values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache

import numpy as np

from ...control.blocks import PIDParams
from ...control.graph import ControllerGraph
from ...devices.spindle.bench import BenchAxis, load_benches, thesis_bench_data
from ...errors import InputError
from ...sim.analysis import sine_amplitudes
from ...sim.disturbances import RampIn, Sines
from ...sim.engine import DEFAULT_FS, DEFAULT_SUBSTEPS, simulate
from ...sim.result import LimitEvent, SimResult
from .controllers import biased_feedback

__all__ = ["BenchResult", "BenchRow", "bench_graph", "run_bench", "run_thesis_test",
           "step_tests", "run_step_test", "step_rows", "all_rows",
           "run_coupling_test", "bench_rows", "coupling_rows", "bench_tests",
           "coupling_tests", "bench_markdown", "amplifier_monitor_ratio"]

#: derivative filter of the thesis's PD (not given; chosen)
PD_FILTER_N = 10.0


def bench_graph(twin: BenchAxis, controller: str, dt: float = 1.0 / DEFAULT_FS):
    """The thesis's P or PD on the eddy sensor's voltage, around mid-stroke."""
    if controller not in twin.gains:
        raise InputError(f"the {twin.bench}-frequency bench's {twin.axis_name} axis has "
                         f"controllers {', '.join(twin.gains)}, not {controller!r}")
    kp, kd = twin.gains[controller]
    # the gains act on sensor volts; the controller reads metres (the sensor's units)
    kp, kd = kp * twin.sensor_gain, kd * twin.sensor_gain
    ax = twin.axis
    k = ax.amplifier.gain
    bias, lo, hi = ax.mid_voltage / k, ax.voltage_min / k, ax.voltage_max / k
    g = ControllerGraph(1, dt=dt)
    # u = bias - kp (0 - y) - kd d(0 - y)/dt: stretching the stack with the structure's
    # displacement (the platform acts as a larger mass)
    par = PIDParams(kp=-kp, td=kd / kp if kd else 0.0, n=PD_FILTER_N, c=0.0,
                    u_min=lo - bias, u_max=hi - bias)
    g.set_outputs([biased_feedback(g, g.measurement(0), par, bias)])
    return g


@dataclass
class BenchResult:
    bench: str
    axis: str
    controller: str
    freqs_hz: list[float]
    volts: list[float]
    open_loop: np.ndarray       # m
    closed_loop: np.ndarray     # m
    events: list[LimitEvent] = field(default_factory=list)
    series: SimResult | None = None

    def side_peak(self, window=None, guard_hz: float = 4.0):
        """The largest spectral line of the closed loop away from the disturbance lines
        (``(freq_hz, amplitude_m)``): the P controller's "new peaks" (§5.5)."""
        from ...sim.analysis import spectrum

        if self.series is None:
            raise InputError("run with keep_series=True to look at the spectrum")
        t0 = (window or load_benches().analysis_window_s)[0]
        f, amp = spectrum(self.series.t, self.series.output("x1"), t_start=t0)
        keep = (f > 5.0) & (f < 400.0)
        for fd in self.freqs_hz:
            keep &= np.abs(f - fd) > guard_hz
        i = int(np.argmax(np.where(keep, amp, 0.0)))
        return float(f[i]), float(amp[i])

    def containment(self) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            return 100.0 * (1.0 - self.closed_loop / self.open_loop)

    def as_dict(self) -> dict:
        comps = [{"freq_hz": f, "disturbance_v": v, "ol_um": float(o * 1e6),
                  "cl_um": float(c * 1e6),
                  "containment_pct": float(p) if np.isfinite(p) else None}
                 for f, v, o, c, p in zip(self.freqs_hz, self.volts, self.open_loop,
                                          self.closed_loop, self.containment(), strict=True)]
        return {"bench": self.bench, "axis": self.axis, "controller": self.controller,
                "components": comps, "limit_events": [e.as_dict() for e in self.events]}


def run_bench(twin: BenchAxis, controller: str, components, *, duration: float | None = None,
              window=None, hysteresis: bool = True, keep_series: bool = False,
              seed: int = 0, source: str = "external") -> BenchResult:
    """One bench test: ``components`` = ``[(freq_hz, volts), ...]`` on the external stack
    (``source="external"``), or commanded to the other axis's stack, whose force reaches
    this axis through the bench's coupling (``source="coupling"``, the low bench)."""
    spec = load_benches()
    duration = duration or spec.duration_s
    t0, t1 = window or spec.analysis_window_s
    freqs = [float(f) for f, _ in components]
    volts = [float(v) for _, v in components]
    if not freqs:
        raise InputError("a bench test needs at least one disturbance component")
    t = _substep_grid(duration)
    if source == "external":
        force = Sines(tuple(freqs), tuple(twin.disturbance_gain * v for v in volts))(t)
        ol = twin.open_loop(freqs, volts)
    elif source == "coupling":
        if twin.coupling_gain is None:
            raise InputError(f"the {twin.bench}-frequency bench has no coupling twin")
        v_src = twin.source_voltage(freqs, volts, t)
        force = twin.coupling_gain * v_src
        real = sine_amplitudes(t, v_src, freqs, t_start=t0, t_end=t1)
        ol = twin.open_loop(freqs, real, gain=twin.coupling_gain)
    else:
        raise InputError(f"source must be 'external' or 'coupling', got {source!r}")
    res = _closed_loop(twin, controller, force, t, duration, hysteresis, seed)
    cl = res.amplitudes("x1", freqs, t_start=t0, t_end=t1)
    return BenchResult(twin.bench, twin.axis_name, controller, freqs, volts, ol, cl,
                       res.events, res if keep_series else None)


def _substep_grid(duration):
    n = int(round(duration * DEFAULT_FS)) * DEFAULT_SUBSTEPS
    return np.arange(n) / (DEFAULT_FS * DEFAULT_SUBSTEPS)


def _closed_loop(twin, controller, force, t, duration, hysteresis, seed) -> SimResult:
    """The twin under ``force`` on the structure, ramped in as the thesis's tests start."""
    dist = np.zeros((t.size, 2))
    dist[:, 0] = force * RampIn(0.1, 0.2, duration + 1.0)(t)
    return simulate(twin.plant(hysteresis=hysteresis), bench_graph(twin, controller),
                    duration, disturbances=dist, seed=seed)


def step_tests(axis: str) -> dict[int, dict]:
    """Tables 6 (x) and 8 (y), the amplitude-step tests: ``{test: record}``."""
    out = {int(r["id"]): r for r in thesis_bench_data()["step_test"] if r["axis"] == axis}
    if not out:
        raise InputError(f"no amplitude-step tests for axis {axis!r}")
    return out


def run_step_test(twin: BenchAxis, test: int, *, hysteresis: bool = True,
                  keep_series: bool = False, seed: int = 0) -> tuple[BenchResult, BenchResult]:
    """One of the low bench's amplitude-step tests (P controller): the disturbance runs
    at the ``before`` amplitude for the bench's usual duration, then steps at once (the
    function generator's knob; chosen) to ``after`` for as long again; each amplitude is
    read over the usual window of its half. Returns ``(before, after)``, both carrying
    the whole run's limit events."""
    tests = step_tests(twin.axis_name)
    if twin.bench != "low" or test not in tests:
        raise InputError(f"no amplitude-step test {test} on the {twin.bench}-frequency "
                         f"bench's {twin.axis_name} axis; the low bench's have "
                         f"{', '.join(map(str, tests))}")
    rec = tests[test]
    spec = load_benches()
    half = spec.duration_s
    t0, t1 = spec.analysis_window_s
    f, v0, v1 = float(rec["freq_hz"]), float(rec["before"][0]), float(rec["after"][0])
    t = _substep_grid(2 * half)
    volts = np.where(t < half, v0, v1)
    force = twin.disturbance_gain * volts * np.sin(2 * np.pi * f * t)
    res = _closed_loop(twin, "p", force, t, 2 * half, hysteresis, seed)
    out = []
    for v, start in ((v0, 0.0), (v1, half)):
        win = (start + t0, start + t1)
        cl = res.amplitudes("x1", [f], t_start=win[0], t_end=win[1])
        # the limit events are the whole run's (one simulation)
        out.append(BenchResult(twin.bench, twin.axis_name, "p", [f], [v],
                               twin.open_loop([f], [v]), cl, res.events,
                               res if keep_series else None))
    return out[0], out[1]


def bench_tests(bench: str, axis: str) -> dict[int, list]:
    """The thesis's tests of a bench axis: ``{test: [component, ...]}``, each component
    ``[freq_hz, volts, ol_um, cl_p_um, cl_pd_um | None]``."""
    out = {}
    for rec in thesis_bench_data()["test"]:
        if rec["bench"] == bench and rec["axis"] == axis:
            out[int(rec["id"])] = [list(c) + [None] * (5 - len(c)) for c in rec["components"]]
    if not out:
        raise InputError(f"no thesis tests for bench {bench!r}, axis {axis!r}")
    return out


def coupling_tests(axis: str) -> dict[int, list]:
    """Tables 7 and 9: ``{test: [[freq_hz, expected_v, real_v, ol_um, cl_um], ...]}``."""
    for rec in thesis_bench_data()["coupling_test"]:
        if rec["axis"] == axis:
            return {int(tid): comps for tid, comps in rec["tests"]}
    raise InputError(f"no coupling tests for axis {axis!r}")


def run_coupling_test(twin: BenchAxis, test: int, **kw) -> BenchResult:
    """One of the low bench's coupling tests (Tables 7, 9) on the twin, P controller."""
    tests = coupling_tests(twin.axis_name)
    if test not in tests:
        raise InputError(f"no coupling test {test}; the tables have "
                         f"{', '.join(map(str, tests))}")
    return run_bench(twin, "p", [(c[0], c[1]) for c in tests[test]], source="coupling",
                     **kw)


def run_thesis_test(twin: BenchAxis, controller: str, test: int, **kw) -> BenchResult:
    """One of the thesis's tests (Tables 6, 8, 10, 11) on the twin."""
    tests = bench_tests(twin.bench, twin.axis_name)
    if test not in tests:
        more = (f" (amplitude steps: {', '.join(map(str, step_tests(twin.axis_name)))})"
                if twin.bench == "low" else "")
        raise InputError(f"no test {test} on the {twin.bench}-frequency bench's "
                         f"{twin.axis_name} axis; it has {', '.join(map(str, tests))}{more}")
    return run_bench(twin, controller, [(c[0], c[1]) for c in tests[test]], **kw)


@dataclass(frozen=True)
class BenchRow:
    bench: str
    axis: str
    test: int
    controller: str
    freq_hz: float
    volts: float
    thesis_ol_um: float
    twin_ol_um: float
    thesis_cl_um: float
    twin_cl_um: float
    ol_calibrated: bool = True      # the twin's OL was fitted to this row's table
    #: the twin's largest closed-loop line away from the disturbance's, in this test
    side_peak_hz: float | None = None
    side_peak_um: float | None = None

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def bench_rows(bench: str, axis: str, twin: BenchAxis | None = None) -> list[BenchRow]:
    """Every component of the bench axis's table, thesis beside twin."""
    twin = twin or BenchAxis.build(bench, axis)
    rows = []
    for test, comps in bench_tests(bench, axis).items():
        for ctrl, col in (("p", 3), ("pd", 4)):
            if comps[0][col] is None or ctrl not in twin.gains:
                continue
            r = run_thesis_test(twin, ctrl, test, keep_series=True)
            side_f, side_a = r.side_peak()
            for k, c in enumerate(comps):
                rows.append(BenchRow(bench, axis, test, ctrl, c[0], c[1], c[2],
                                     float(r.open_loop[k] * 1e6), c[col],
                                     float(r.closed_loop[k] * 1e6), side_peak_hz=side_f,
                                     side_peak_um=side_a * 1e6))
    return rows


def step_rows(axis: str, twin: BenchAxis | None = None) -> list[BenchRow]:
    """The amplitude-step tests of Table 6 (x) or 8 (y), each half a row, thesis beside
    twin (``bench`` says which half)."""
    twin = twin or BenchAxis.build("low", axis)
    rows = []
    for test, rec in step_tests(axis).items():
        for half, r in zip(("before", "after"), run_step_test(twin, test), strict=True):
            v, ol, cl = rec[half]
            rows.append(BenchRow(f"low (step, {half})", axis, test, "p", rec["freq_hz"], v,
                                 ol, float(r.open_loop[0] * 1e6), cl,
                                 float(r.closed_loop[0] * 1e6), ol_calibrated=False))
    return rows


def coupling_rows(axis: str, twin: BenchAxis | None = None) -> list[BenchRow]:
    """Every component of Table 7 (x) or 9 (y), thesis beside twin (``volts`` is the
    expected amplitude on the source stack)."""
    twin = twin or BenchAxis.build("low", axis)
    rows = []
    for test, comps in coupling_tests(axis).items():
        r = run_coupling_test(twin, test)
        for k, c in enumerate(comps):
            rows.append(BenchRow("low (coupling)", axis, test, "p", c[0], c[1], c[3],
                                 float(r.open_loop[k] * 1e6), c[4],
                                 float(r.closed_loop[k] * 1e6)))
    return rows


def all_rows() -> list[BenchRow]:
    """Every published bench reading beside the twin: Tables 6, 8, 10, 11 (with the
    amplitude-step tests), then the coupling Tables 7 and 9."""
    return ([r for b, a in (("low", "x"), ("low", "y"), ("high", "x"), ("high", "y"))
             for r in bench_rows(b, a)] + [r for a in ("x", "y") for r in step_rows(a)]
            + [r for a in ("x", "y") for r in coupling_rows(a)])


def bench_markdown(rows: list[BenchRow]) -> str:
    lines = ["| bench | axis | test | ctrl | Hz | V | OL thesis | OL twin | CL thesis | "
             "CL twin | containment thesis % | containment twin % |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def pct(ol, cl):
        return f"{100 * (1 - cl / ol):.0f}" if ol > 0.15 else "-"

    for r in rows:
        lines.append(f"| {r.bench} | {r.axis} | {r.test} | {r.controller} | {r.freq_hz:g} | "
                     f"{r.volts:g} | {r.thesis_ol_um:.1f} | {r.twin_ol_um:.2f} | "
                     f"{r.thesis_cl_um:.1f} | {r.twin_cl_um:.2f} | "
                     f"{pct(r.thesis_ol_um, r.thesis_cl_um)} | "
                     f"{pct(r.twin_ol_um, r.twin_cl_um)} |")
    return "\n".join(lines) + "\n"


def amplifier_monitor_ratio(twin: BenchAxis, freqs_hz) -> np.ndarray:
    """Small-signal |output / commanded voltage| of the twin's amplifier: R0 into the
    stack's loaded capacitance."""
    ax = twin.axis
    w = 2 * np.pi * np.asarray(freqs_hz, dtype=float)
    return 1.0 / np.abs(1.0 + 1j * w * ax.r0 * ax.loaded_capacitance)


# --- calibration ------------------------------------------------------------------------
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
    from ...devices.spindle import SpindleAxis

    return SpindleAxis.from_file(device).absorber_mass


def _open_loop_rows(bench, axis):
    """Every open-loop reading of the axis's table as (freq, volts, metres); the open
    loop is linear, so the components of a multi-frequency test count alone."""
    comps = [c for t in bench_tests(bench, axis).values() for c in t if c[2] > 0]
    return (np.array([c[0] for c in comps]), np.array([c[1] for c in comps]),
            np.array([c[2] for c in comps]) * 1e-6)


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
        freqs = [c[0] for c in comps]
        v = twin.source_voltage(freqs, [c[1] for c in comps], t)
        real = sine_amplitudes(t, v, freqs, t_start=load.analysis_window_s[0])
        per = twin.open_loop(freqs, real, gain=1.0)
        for c, p_ in zip(comps, per, strict=True):
            if c[3] > 0:
                unit.append(p_)
                ol.append(c[3] * 1e-6)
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


if __name__ == "__main__":  # pragma: no cover
    main()
