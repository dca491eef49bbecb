"""Tables 3 and 4 of the thesis beside mechacell's campaign, with tolerances.

Tolerances (chosen, kept beside the rows in ``data/thesis/awh.toml``): open loop within
±5 %, containment within ±8 percentage points.
The thesis values are read from ``data/thesis/awh.toml``; mechacell's from a campaign run.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

from pydantic import ValidationError, create_model

from ...errors import InputError
from ...io.thesis import thesis_data
from ...schema import StrictModel
from .campaign import TestResult

__all__ = ["Comparison", "Reading", "thesis_tables", "thesis_rows", "compare", "to_markdown",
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
            row = schema.model_validate(raw)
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


@dataclass(frozen=True)
class Comparison:
    table: int
    test: int
    freq_hz: float
    quantity: str
    thesis: Reading
    mechacell: Reading

    @property
    def ol_error_pct(self) -> float:
        return 100.0 * (self.mechacell.ol / self.thesis.ol - 1.0)

    @property
    def pct_error_pp(self) -> float | None:
        if self.mechacell.containment_pct is None:
            return None
        return self.mechacell.containment_pct - self.thesis.containment_pct

    @property
    def ol_ok(self) -> bool:
        return abs(self.ol_error_pct) <= OL_TOL_PCT

    @property
    def pct_ok(self) -> bool:
        return self.pct_error_pp is not None and abs(self.pct_error_pp) <= PCT_TOL_PP

    def as_dict(self) -> dict:
        return {"table": self.table, "test": self.test, "freq_hz": self.freq_hz,
                "quantity": self.quantity,
                "thesis": self.thesis._asdict(), "mechacell": self.mechacell._asdict(),
                "ol_error_pct": self.ol_error_pct, "containment_error_pp": self.pct_error_pp,
                "ol_ok": self.ol_ok, "containment_ok": self.pct_ok}


def compare(results: list[TestResult]) -> list[Comparison]:
    """One comparison per quantity the thesis prints, in table order."""
    by_test = {r.test: r.as_dict() for r in results}
    out = []
    for table, group in ((3, "dof"), (4, "actuators")):
        for test, freq, readings in thesis_rows(table):
            res = by_test.get(test)
            if res is None:
                continue
            comp = next(c for c in res["components"] if c["freq_hz"] == freq)
            for q, thesis in readings.items():
                m = comp[group][q]
                out.append(Comparison(table, test, freq, q, thesis,
                                      Reading(m["ol"], m["cl"], m["containment_pct"])))
    return out


def _fmt(x, nd=2):
    return "–" if x is None else f"{x:.{nd}f}"


def to_markdown(rows: list[Comparison]) -> str:
    lines = []
    for table, title in ((3, "Table 3: axes of motion (z µm, θ µrad)"),
                         (4, "Table 4: actuators (µm)")):
        lines += [f"**{title}**", "",
                  "| test | Hz | quantity | OL thesis | OL mechacell | CL thesis | "
                  "CL mechacell | % thesis | % mechacell | ok |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            if r.table != table:
                continue
            ok = "yes" if r.ol_ok and r.pct_ok else ("OL" if r.ol_ok else "no")
            t, m = r.thesis, r.mechacell
            lines.append(f"| {r.test} | {r.freq_hz:g} | {r.quantity} | {_fmt(t.ol)} | "
                         f"{_fmt(m.ol)} | {_fmt(t.cl)} | {_fmt(m.cl)} | "
                         f"{_fmt(t.containment_pct, 1)} | {_fmt(m.containment_pct, 1)} | {ok} |")
        lines.append("")
    n = len(rows)
    lines.append(f"Open loop within ±{OL_TOL_PCT:g} %: {sum(r.ol_ok for r in rows)}/{n}; "
                 f"containment within ±{PCT_TOL_PP:g} points: {sum(r.pct_ok for r in rows)}/{n}.")
    return "\n".join(lines)
