"""Tables 3 and 4 of the thesis beside mechacell's campaign, with tolerances.

Tolerances (chosen, kept beside the rows in ``data/thesis/awh.toml [tolerance]``).
The thesis values are read from ``data/thesis/awh.toml``; mechacell's from a campaign run.
"""

from __future__ import annotations

from typing import NamedTuple

from pydantic import ValidationError, create_model

from ...comparison import Comparison, limits_cause
from ...errors import InputError
from ...io.thesis import thesis_data
from ...schema import StrictModel, validate_data
from .campaign import TestResult

__all__ = ["Reading", "thesis_tables", "thesis_rows", "compare", "to_markdown",
           "OL_TOL_PCT", "PCT_TOL_PP"]


class Reading(NamedTuple):
    """One quantity of one test: open loop, closed loop (µm or µrad) and containment [%]
    (``None`` where mechacell has none: a quantity at rest in the open loop)."""

    ol: float
    cl: float
    containment_pct: float | None


def _row_schema(name: str, quantities: tuple[str, ...]):
    """A table row: test, frequency and an optional (OL, CL, %) triple per quantity."""
    triple = (tuple[float, float, float] | None, None)
    return create_model(name, __base__=StrictModel, test=(int, ...), freq_hz=(float, ...),
                        **dict.fromkeys(quantities, triple))


_SCHEMAS = {3: _row_schema("Table3Row", ("z_um", "theta_x_urad", "theta_y_urad")),
            4: _row_schema("Table4Row", ("A_um", "B_um", "C_um"))}


def thesis_rows(table: int) -> list[tuple[int, float, dict[str, Reading]]]:
    """Table 3 or 4 as ``(test, freq_hz, {quantity: Reading})`` rows, validated; a
    quantity the thesis leaves blank is absent."""
    schema = _SCHEMAS[table]
    out = []
    for raw in thesis_data("awh")[f"table{table}"]:
        try:
            row = validate_data(schema, raw)
        except ValidationError as e:
            raise InputError(f"data/thesis/awh.toml, table{table}: {e}") from None
        readings = {q: Reading(*v) for q, v in row.model_dump(exclude={"test", "freq_hz"},
                                                               exclude_none=True).items()}
        out.append((row.test, row.freq_hz, readings))
    return out

#: the tables' tolerances, from data/thesis/awh.toml [tolerance]: open loop [%] and
#: containment [percentage points]
_TOL = thesis_data("awh")["tolerance"]
OL_TOL_PCT, PCT_TOL_PP = float(_TOL["open_loop_pct"]), float(_TOL["containment_pp"])


def thesis_tables() -> dict:
    return thesis_data("awh")


#: a table quantity's key in awh.toml: the signal and its unit
_SIGNAL_UNITS = {"um": "µm", "urad": "µrad"}


def _signal(key: str) -> tuple[str, str]:
    """``"theta_x_urad"`` as ``("theta_x", "µrad")``."""
    name, _, unit = key.rpartition("_")
    return name, _SIGNAL_UNITS[unit]


def compare(results: list[TestResult]) -> list[Comparison]:
    """Three rows per quantity the thesis prints, in table order: the open loop (judged
    within ±OL_TOL_PCT %), the closed loop (shown, not judged: the containment judges it)
    and the containment (±PCT_TOL_PP points; mechacell has none for a signal the pattern
    leaves still). Each row's case is ``table, test, freq_hz, signal``; a row out of
    tolerance carries the limits its run hit as its cause."""
    by_test = {r.test: r for r in results}
    out = []
    for table, group in ((3, "dof"), (4, "actuators")):
        for test, freq, readings in thesis_rows(table):
            res = by_test.get(test)
            if res is None:
                continue
            cause = limits_cause(res.events)
            comp = next(c for c in res.as_dict()["components"] if c["freq_hz"] == freq)
            for q, thesis in readings.items():
                m = comp[group][q]
                name, unit = _signal(q)
                case = {"table": table, "test": test, "freq_hz": freq, "signal": name}
                source = f"Table {table}"
                found = [Comparison(case, "open loop", thesis.ol, m["ol"], unit,
                                    abs(thesis.ol) * OL_TOL_PCT / 100, source=source),
                         Comparison(case, "closed loop", thesis.cl, m["cl"], unit,
                                    source=source),
                         Comparison(case, "containment", thesis.containment_pct,
                                    m["containment_pct"], "%", PCT_TOL_PP, source=source)]
                out += [r if r.ok is not False else r.with_cause(cause) for r in found]
    return out


def _fmt(x, nd=2):
    return "–" if x is None else f"{x:.{nd}f}"


def to_markdown(rows: list[Comparison]) -> str:
    """Tables 3 and 4, one line per signal and test (its open loop, closed loop and
    containment rows side by side)."""
    lines = []
    by_case: dict = {}
    for r in rows:
        by_case.setdefault(tuple(r.case.items()), {})[r.quantity] = r
    for table, title in ((3, "Table 3: axes of motion (z µm, θ µrad)"),
                         (4, "Table 4: actuators (µm)")):
        lines += [f"**{title}**", "",
                  "| test | Hz | quantity | OL thesis | OL mechacell | CL thesis | "
                  "CL mechacell | % thesis | % mechacell | ok |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for case, q in by_case.items():
            c = dict(case)
            if c["table"] != table:
                continue
            ol, cl, pct = q["open loop"], q["closed loop"], q["containment"]
            ok = "yes" if ol.ok and pct.ok else ("OL" if ol.ok else "no")
            unit = "um" if ol.unit == "µm" else "urad"
            lines.append(f"| {c['test']} | {c['freq_hz']:g} | {c['signal']}_{unit} | "
                         f"{_fmt(ol.thesis)} | {_fmt(ol.ours)} | {_fmt(cl.thesis)} | "
                         f"{_fmt(cl.ours)} | {_fmt(pct.thesis, 1)} | {_fmt(pct.ours, 1)} | "
                         f"{ok} |")
        lines.append("")
    n = len(by_case)
    n_ol = sum(bool(r.ok) for r in rows if r.quantity == "open loop")
    n_pct = sum(bool(r.ok) for r in rows if r.quantity == "containment")
    lines.append(f"Open loop within ±{OL_TOL_PCT:g} %: {n_ol}/{n}; "
                 f"containment within ±{PCT_TOL_PP:g} points: {n_pct}/{n}.")
    return "\n".join(lines)
