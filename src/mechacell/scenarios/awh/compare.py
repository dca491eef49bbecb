"""Tables 3 and 4 of the thesis beside mechacell's campaign, with tolerances.

Tolerances (issue 6): open loop within ±5 %, containment within ±8 percentage points.
The thesis values are read from ``data/thesis/awh.toml``; mechacell's from a campaign run.
"""

from __future__ import annotations

from dataclasses import dataclass

from ...io.thesis import thesis_data
from .campaign import TestResult

__all__ = ["Comparison", "thesis_tables", "compare", "to_markdown", "OL_TOL_PCT", "PCT_TOL_PP"]

OL_TOL_PCT = 5.0
PCT_TOL_PP = 8.0


def thesis_tables() -> dict:
    return thesis_data("awh")


@dataclass(frozen=True)
class Comparison:
    table: int
    test: int
    freq_hz: float
    quantity: str
    thesis: tuple[float, float, float]
    mechacell: tuple[float, float, float | None]

    @property
    def ol_error_pct(self) -> float:
        return 100.0 * (self.mechacell[0] / self.thesis[0] - 1.0)

    @property
    def pct_error_pp(self) -> float | None:
        return None if self.mechacell[2] is None else self.mechacell[2] - self.thesis[2]

    @property
    def ol_ok(self) -> bool:
        return abs(self.ol_error_pct) <= OL_TOL_PCT

    @property
    def pct_ok(self) -> bool:
        return self.pct_error_pp is not None and abs(self.pct_error_pp) <= PCT_TOL_PP

    def as_dict(self) -> dict:
        return {"table": self.table, "test": self.test, "freq_hz": self.freq_hz,
                "quantity": self.quantity,
                "thesis": dict(zip(("ol", "cl", "containment_pct"), self.thesis, strict=True)),
                "mechacell": dict(zip(("ol", "cl", "containment_pct"), self.mechacell,
                                      strict=True)),
                "ol_error_pct": self.ol_error_pct, "containment_error_pp": self.pct_error_pp,
                "ol_ok": self.ol_ok, "containment_ok": self.pct_ok}


def compare(results: list[TestResult]) -> list[Comparison]:
    """One comparison per quantity the thesis prints, in table order."""
    by_test = {r.test: r.as_dict() for r in results}
    thesis = thesis_tables()
    out = []
    for table, key, group in ((3, "table3", "dof"), (4, "table4", "actuators")):
        for row in thesis[key]:
            res = by_test.get(row["test"])
            if res is None:
                continue
            comp = next(c for c in res["components"] if c["freq_hz"] == row["freq_hz"])
            for q, vals in row.items():
                if q in ("test", "freq_hz"):
                    continue
                m = comp[group][q]
                out.append(Comparison(table, row["test"], row["freq_hz"], q, tuple(vals),
                                      (m["ol"], m["cl"], m["containment_pct"])))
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
            lines.append(f"| {r.test} | {r.freq_hz:g} | {r.quantity} | {_fmt(r.thesis[0])} | "
                         f"{_fmt(r.mechacell[0])} | {_fmt(r.thesis[1])} | "
                         f"{_fmt(r.mechacell[1])} | {_fmt(r.thesis[2], 1)} | "
                         f"{_fmt(r.mechacell[2], 1)} | {ok} |")
        lines.append("")
    n = len(rows)
    lines.append(f"Open loop within ±{OL_TOL_PCT:g} %: {sum(r.ol_ok for r in rows)}/{n}; "
                 f"containment within ±{PCT_TOL_PP:g} points: {sum(r.pct_ok for r in rows)}/{n}.")
    return "\n".join(lines)
