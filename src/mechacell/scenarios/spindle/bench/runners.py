"""Running a bench twin: one test, the amplitude-step tests, the coupling tests."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ....devices.spindle.bench import BenchAxis, load_benches
from ....errors import InputError
from ....sim.analysis import sine_amplitudes, spectrum
from ....sim.disturbances import RampIn, Sines
from ....sim.engine import DEFAULT_FS, DEFAULT_SUBSTEPS, simulate
from ....sim.result import LimitEvent, SimResult
from .graphs import bench_graph
from .thesis import bench_tests, coupling_tests, step_tests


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
    t = substep_grid(duration)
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


def substep_grid(duration):
    """The plant's sub-step instants over ``duration`` [s]."""
    n = int(round(duration * DEFAULT_FS)) * DEFAULT_SUBSTEPS
    return np.arange(n) / (DEFAULT_FS * DEFAULT_SUBSTEPS)


def ramped_disturbance(force, t, duration) -> np.ndarray:
    """The plant's disturbance inputs: ``force`` on the structure at ``t``, ramped in as
    the thesis's tests start (from 0.1 s over 0.2 s)."""
    dist = np.zeros((t.size, 2))
    dist[:, 0] = force * RampIn(0.1, 0.2, duration + 1.0)(t)
    return dist


def _closed_loop(twin, controller, force, t, duration, hysteresis, seed) -> SimResult:
    """The twin under ``force`` on the structure, ramped in."""
    return simulate(twin.plant(hysteresis=hysteresis), bench_graph(twin, controller),
                    duration, disturbances=ramped_disturbance(force, t, duration), seed=seed)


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
    f, v0, v1 = rec.freq_hz, rec.before.volts, rec.after.volts
    t = substep_grid(2 * half)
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


def run_coupling_test(twin: BenchAxis, test: int, **kw) -> BenchResult:
    """One of the low bench's coupling tests (Tables 7, 9) on the twin, P controller."""
    tests = coupling_tests(twin.axis_name)
    if test not in tests:
        raise InputError(f"no coupling test {test}; the tables have "
                         f"{', '.join(map(str, tests))}")
    return run_bench(twin, "p", [(c.freq_hz, c.expected_v) for c in tests[test]],
                     source="coupling",
                     **kw)


def run_thesis_test(twin: BenchAxis, controller: str, test: int, **kw) -> BenchResult:
    """One of the thesis's tests (Tables 6, 8, 10, 11) on the twin."""
    tests = bench_tests(twin.bench, twin.axis_name)
    if test not in tests:
        more = (f" (amplitude steps: {', '.join(map(str, step_tests(twin.axis_name)))})"
                if twin.bench == "low" else "")
        raise InputError(f"no test {test} on the {twin.bench}-frequency bench's "
                         f"{twin.axis_name} axis; it has {', '.join(map(str, tests))}{more}")
    return run_bench(twin, controller, [(c.freq_hz, c.volts) for c in tests[test]], **kw)


