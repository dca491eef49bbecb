"""The thesis's bench measurements (Tables 6-11) as the runners and tables read them."""

from __future__ import annotations

from ....devices.spindle.bench import thesis_bench_data
from ....errors import InputError


def step_tests(axis: str) -> dict[int, dict]:
    """Tables 6 (x) and 8 (y), the amplitude-step tests: ``{test: record}``."""
    out = {int(r["id"]): r for r in thesis_bench_data()["step_test"] if r["axis"] == axis}
    if not out:
        raise InputError(f"no amplitude-step tests for axis {axis!r}")
    return out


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


