"""The bench twins beside Tables 6-11: comparison rows and their Markdown.

Each published reading gives two :class:`~mechacell.comparison.Comparison` rows with the
case ``bench, axis, test, controller, freq_hz, volts``: ``open loop, calibrated`` (the
twin's open loop was fitted to this table) or ``open loop, predicted``, and ``closed
loop``, both in µm within the spindle table's amplitude tolerance. Each external test adds
the twin's largest closed-loop line away from the disturbance (``side peak`` [µm] and
``side peak frequency`` [Hz], case without frequency and volts; the thesis has no value).
"""

from __future__ import annotations

import numpy as np

from ....comparison import Comparison
from ....devices.spindle.bench import BenchAxis
from ..compare import amplitude_tolerance
from .runners import run_coupling_test, run_step_test, run_thesis_test
from .thesis import bench_tests, coupling_tests, step_tests, table_number

OPEN_LOOP = ("open loop, calibrated", "open loop, predicted")


def reading_pair(case: dict, thesis_ol, twin_ol, thesis_cl, twin_cl, source: str,
             calibrated: bool = True) -> list[Comparison]:
    return [Comparison(case, OPEN_LOOP[0 if calibrated else 1], thesis_ol, float(twin_ol),
                       "µm", amplitude_tolerance(thesis_ol), source=source),
            Comparison(case, "closed loop", thesis_cl, float(twin_cl), "µm",
                       amplitude_tolerance(thesis_cl), source=source)]


def bench_rows(bench: str, axis: str, twin: BenchAxis | None = None) -> list[Comparison]:
    """Every component of the bench axis's table, thesis beside twin."""
    twin = twin or BenchAxis.build(bench, axis)
    source = f"Table {table_number('external', axis, bench)}"
    rows = []
    for test, comps in bench_tests(bench, axis).items():
        for ctrl in ("p", "pd"):
            if comps[0].cl_um(ctrl) is None or ctrl not in twin.gains:
                continue
            r = run_thesis_test(twin, ctrl, test, keep_series=True)
            for k, c in enumerate(comps):
                case = {"bench": bench, "axis": axis, "test": test, "controller": ctrl,
                        "freq_hz": c.freq_hz, "volts": c.volts}
                rows += reading_pair(case, c.ol_um, r.open_loop[k] * 1e6, c.cl_um(ctrl),
                                 r.closed_loop[k] * 1e6, source)
            side_f, side_a = r.side_peak()
            case = {"bench": bench, "axis": axis, "test": test, "controller": ctrl}
            rows += [Comparison(case, "side peak", None, side_a * 1e6, "µm", source=source),
                     Comparison(case, "side peak frequency", None, side_f, "Hz",
                                source=source)]
    return rows


def step_rows(axis: str, twin: BenchAxis | None = None) -> list[Comparison]:
    """The amplitude-step tests of Table 6 (x) or 8 (y), each half a reading, thesis
    beside twin (``bench`` says which half)."""
    twin = twin or BenchAxis.build("low", axis)
    source = f"Table {table_number('step', axis)}"
    rows = []
    for test, rec in step_tests(axis).items():
        for half, r in zip(("before", "after"), run_step_test(twin, test), strict=True):
            v, ol, cl = getattr(rec, half)
            case = {"bench": f"low (step, {half})", "axis": axis, "test": test,
                    "controller": "p", "freq_hz": rec.freq_hz, "volts": v}
            rows += reading_pair(case, ol, r.open_loop[0] * 1e6, cl, r.closed_loop[0] * 1e6,
                             source, calibrated=False)
    return rows


def coupling_rows(axis: str, twin: BenchAxis | None = None) -> list[Comparison]:
    """Every component of Table 7 (x) or 9 (y), thesis beside twin (``volts`` is the
    expected amplitude on the source stack)."""
    twin = twin or BenchAxis.build("low", axis)
    source = f"Table {table_number('coupling', axis)}"
    rows = []
    for test, comps in coupling_tests(axis).items():
        r = run_coupling_test(twin, test)
        for k, c in enumerate(comps):
            case = {"bench": "low (coupling)", "axis": axis, "test": test,
                    "controller": "p", "freq_hz": c.freq_hz, "volts": c.expected_v}
            rows += reading_pair(case, c.ol_um, r.open_loop[k] * 1e6, c.cl_um,
                             r.closed_loop[k] * 1e6, source)
    return rows


def all_rows() -> list[Comparison]:
    """Every published bench reading beside the twin: Tables 6, 8, 10, 11 (with the
    amplitude-step tests), then the coupling Tables 7 and 9."""
    return ([r for b, a in (("low", "x"), ("low", "y"), ("high", "x"), ("high", "y"))
             for r in bench_rows(b, a)] + [r for a in ("x", "y") for r in step_rows(a)]
            + [r for a in ("x", "y") for r in coupling_rows(a)])


def readings(rows: list[Comparison]) -> list[tuple[dict, Comparison, Comparison]]:
    """The rows as ``(case, open loop, closed loop)`` per published reading, in order."""
    by_case: dict = {}
    for r in rows:
        if r.quantity in OPEN_LOOP or r.quantity == "closed loop":
            key = "ol" if r.quantity in OPEN_LOOP else "cl"
            by_case.setdefault(tuple(r.case.items()), {})[key] = r
    return [(dict(k), v["ol"], v["cl"]) for k, v in by_case.items()]


def bench_markdown(rows: list[Comparison]) -> str:
    lines = ["| bench | axis | test | ctrl | Hz | V | OL thesis | OL twin | CL thesis | "
             "CL twin | containment thesis % | containment twin % |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def pct(ol, cl):
        return f"{100 * (1 - cl / ol):.0f}" if ol > 0.15 else "-"

    for c, ol, cl in readings(rows):
        lines.append(f"| {c['bench']} | {c['axis']} | {c['test']} | {c['controller']} | "
                     f"{c['freq_hz']:g} | {c['volts']:g} | {ol.thesis:.1f} | {ol.ours:.2f} | "
                     f"{cl.thesis:.1f} | {cl.ours:.2f} | {pct(ol.thesis, cl.thesis)} | "
                     f"{pct(ol.ours, cl.ours)} |")
    return "\n".join(lines) + "\n"


def amplifier_monitor_ratio(twin: BenchAxis, freqs_hz) -> np.ndarray:
    """Small-signal |output / commanded voltage| of the twin's amplifier: R0 into the
    stack's loaded capacitance."""
    ax = twin.axis
    w = 2 * np.pi * np.asarray(freqs_hz, dtype=float)
    return 1.0 / np.abs(1.0 + 1j * w * ax.r0 * ax.loaded_capacitance)


