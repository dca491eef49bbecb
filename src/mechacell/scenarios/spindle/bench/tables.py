"""The bench twins beside Tables 6-11: comparison rows and their Markdown."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ....devices.spindle.bench import BenchAxis
from .runners import run_coupling_test, run_step_test, run_thesis_test
from .thesis import bench_tests, coupling_tests, step_tests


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
        for ctrl in ("p", "pd"):
            if comps[0].cl_um(ctrl) is None or ctrl not in twin.gains:
                continue
            r = run_thesis_test(twin, ctrl, test, keep_series=True)
            side_f, side_a = r.side_peak()
            for k, c in enumerate(comps):
                rows.append(BenchRow(bench, axis, test, ctrl, c.freq_hz, c.volts, c.ol_um,
                                     float(r.open_loop[k] * 1e6), c.cl_um(ctrl),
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
            v, ol, cl = getattr(rec, half)
            rows.append(BenchRow(f"low (step, {half})", axis, test, "p", rec.freq_hz, v,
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
            rows.append(BenchRow("low (coupling)", axis, test, "p", c.freq_hz, c.expected_v,
                                 c.ol_um, float(r.open_loop[k] * 1e6), c.cl_um,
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


