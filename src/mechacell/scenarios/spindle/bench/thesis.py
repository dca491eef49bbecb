"""The thesis's bench measurements (Tables 6-11) as the runners and tables read them.

``data/thesis/spindle_benches.toml`` keeps each table row as the thesis prints it (a short
array per component); the schemas here validate those rows once and name every column,
so no reader indexes a component by position.
"""

from __future__ import annotations

from typing import Literal, NamedTuple

from pydantic import ValidationError

from ....devices.spindle.bench import thesis_bench_data
from ....errors import InputError
from ....schema import StrictModel

__all__ = ["BenchComponent", "CouplingComponent", "StepHalf", "StepTest", "bench_tests",
           "coupling_tests", "step_tests", "table_number"]


class BenchComponent(NamedTuple):
    """One component of a test with the external disturbance stack (Tables 6, 8, 10, 11):
    amplitudes in ±µm; ``cl_pd_um`` only on the high bench."""

    freq_hz: float
    volts: float
    ol_um: float
    cl_p_um: float
    cl_pd_um: float | None = None

    def cl_um(self, controller: str) -> float | None:
        """The closed loop with ``controller`` (``p`` or ``pd``)."""
        return self.cl_p_um if controller == "p" else self.cl_pd_um


class CouplingComponent(NamedTuple):
    """One component of a coupling test (Tables 7, 9): the source stack's expected and
    real (monitored) voltage amplitudes, open and closed loop [±µm]."""

    freq_hz: float
    expected_v: float
    real_v: float
    ol_um: float
    cl_um: float


class StepHalf(NamedTuple):
    """One half of an amplitude-step test: drive [V], open and closed loop [±µm]."""

    volts: float
    ol_um: float
    cl_um: float


class StepTest(NamedTuple):
    """An amplitude-step test of the low bench (Tables 6, 8)."""

    freq_hz: float
    before: StepHalf
    after: StepHalf


class _Test(StrictModel):
    bench: Literal["low", "high"]
    axis: Literal["x", "y"]
    table: int
    id: int
    components: list[tuple[float, float, float, float]
                     | tuple[float, float, float, float, float]]


class _Coupling(StrictModel):
    #: the thesis ran the coupling and step tests on the low bench only
    bench: Literal["low"] = "low"
    axis: Literal["x", "y"]
    table: int
    tests: list[tuple[int, list[tuple[float, float, float, float, float]]]]


class _Step(StrictModel):
    bench: Literal["low"] = "low"      # (as the coupling tests)
    axis: Literal["x", "y"]
    table: int
    id: int
    freq_hz: float
    before: tuple[float, float, float]
    after: tuple[float, float, float]


def _records(key: str, schema):
    try:
        return [schema.model_validate(r) for r in thesis_bench_data()[key]]
    except (KeyError, ValidationError) as e:
        raise InputError(f"data/thesis/spindle_benches.toml, [[{key}]]: {e}") from None


_KINDS = {"external": ("test", _Test), "step": ("step_test", _Step),
          "coupling": ("coupling_test", _Coupling)}


def table_number(kind: str, axis: str, bench: str = "low") -> int:
    """The thesis table that prints a bench axis's ``external``, ``step`` or ``coupling``
    tests (Tables 6-11)."""
    key, schema = _KINDS[kind]
    for r in _records(key, schema):
        if r.axis == axis and r.bench == bench:
            return r.table
    raise InputError(f"no {kind} tests for bench {bench!r}, axis {axis!r}")


def step_tests(axis: str) -> dict[int, StepTest]:
    """Tables 6 (x) and 8 (y), the amplitude-step tests: ``{test: StepTest}``."""
    out = {r.id: StepTest(r.freq_hz, StepHalf(*r.before), StepHalf(*r.after))
           for r in _records("step_test", _Step) if r.axis == axis}
    if not out:
        raise InputError(f"no amplitude-step tests for axis {axis!r}")
    return out


def bench_tests(bench: str, axis: str) -> dict[int, list[BenchComponent]]:
    """The thesis's tests of a bench axis: ``{test: [BenchComponent, ...]}``."""
    out = {r.id: [BenchComponent(*c) for c in r.components]
           for r in _records("test", _Test) if r.bench == bench and r.axis == axis}
    if not out:
        raise InputError(f"no thesis tests for bench {bench!r}, axis {axis!r}")
    return out


def coupling_tests(axis: str) -> dict[int, list[CouplingComponent]]:
    """Tables 7 and 9: ``{test: [CouplingComponent, ...]}``."""
    for rec in _records("coupling_test", _Coupling):
        if rec.axis == axis:
            return {tid: [CouplingComponent(*c) for c in comps] for tid, comps in rec.tests}
    raise InputError(f"no coupling tests for axis {axis!r}")
