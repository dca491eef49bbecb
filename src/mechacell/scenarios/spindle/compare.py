"""The thesis's spindle results (``data/thesis/spindle.toml``) beside mechacell's.

Tolerances (the issue's): an amplitude within +-20 % or +-0.3 um, whichever is larger; a
containment within 10 percentage points. Containment is against the primary for the
cascade and P/PD tests and against the open loop (passive device) for the ARA.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...io.thesis import thesis_data
from .campaign import SpindleCampaign, SpindleResult

__all__ = ["Row", "Conclusion", "thesis_rows", "compare", "conclusions", "to_markdown"]

#: the table's tolerances, from data/thesis/spindle.toml [tolerance]
_TOL = thesis_data("spindle")["tolerance"]
AMP_REL, AMP_ABS_UM, PCT_PP = (float(_TOL[k]) for k in ("amplitude_rel", "amplitude_abs_um",
                                                      "containment_pp"))


@dataclass(frozen=True)
class Row:
    controller: str
    test: int
    hysteresis: bool
    freq_hz: float
    quantity: str          # primary_um | passive_um | active_um | containment_pct
    thesis: float
    mechacell: float
    tolerance: float

    @property
    def ok(self) -> bool:
        return bool(abs(self.mechacell - self.thesis) <= self.tolerance)

    def as_dict(self) -> dict:
        return {"controller": self.controller, "test": self.test,
                "hysteresis": self.hysteresis, "freq_hz": self.freq_hz,
                "quantity": self.quantity, "thesis": self.thesis,
                "mechacell": self.mechacell, "difference": self.mechacell - self.thesis,
                "tolerance": self.tolerance, "pass": self.ok}


def thesis_rows() -> list[dict]:
    return thesis_data("spindle")["row"]


def _pct(ref, act):
    return 100.0 * (1.0 - act / ref)


def compare(campaign: SpindleCampaign | None = None, results=None) -> list[Row]:
    """Every published number beside mechacell's; runs the tests it needs."""
    campaign = campaign or SpindleCampaign()
    cache: dict = {} if results is None else dict(results)
    rows = []
    for entry in thesis_rows():
        ctrl, test = entry["controller"], entry["test"]
        hyst = entry.get("hysteresis", True)
        key = (ctrl, test, hyst)
        if key not in cache:
            cache[key] = campaign.run(ctrl, test, hysteresis=hyst)
        res: SpindleResult = cache[key]
        ref = "passive_um" if ctrl == "ara" else "primary_um"
        for comp in entry["components"]:
            k = res.freqs_hz.index(comp["freq_hz"])
            ours = {"primary_um": res.primary[k] * 1e6, "passive_um": res.passive[k] * 1e6,
                    "active_um": res.active[k] * 1e6}
            for q in ("primary_um", "passive_um", "active_um"):
                if q in comp:
                    rows.append(Row(ctrl, test, hyst, comp["freq_hz"], q, comp[q], ours[q],
                                    max(AMP_REL * comp[q], AMP_ABS_UM)))
            base = comp.get(ref)
            if base is None and ref == "primary_um":
                base = float(ours["primary_um"])   # the test's definition
            if base is not None and "active_um" in comp:
                rows.append(Row(ctrl, test, hyst, comp["freq_hz"], "containment_pct",
                                _pct(base, comp["active_um"]),
                                _pct(ours[ref], ours["active_um"]), PCT_PP))
    return rows


@dataclass(frozen=True)
class Conclusion:
    claim: str
    holds: bool
    detail: str


def conclusions(rows: list[Row]) -> list[Conclusion]:
    """The thesis's qualitative conclusions, checked on mechacell's numbers."""
    act = {(r.controller, r.test, r.freq_hz): r.mechacell for r in rows
           if r.quantity == "active_um" and r.hysteresis}
    pct = {(r.controller, r.test, r.freq_hz): r.mechacell for r in rows
           if r.quantity == "containment_pct" and r.hysteresis}
    pairs = [(k, act[k], act[("cascade",) + k[1:]]) for k in act
             if k[0] == "pd" and ("cascade",) + k[1:] in act]
    ahead = [v <= c for _, v, c in pairs]
    pd = sorted((f, p) for (c, _, f), p in pct.items() if c == "pd")
    fr = np.array([f for f, _ in pd])
    pv = np.array([p for _, p in pd])
    slope = float(np.polyfit(np.log(fr), pv, 1)[0]) if fr.size > 1 else 0.0
    worst = float(pv.min()) if pv.size else float("nan")
    return [
        Conclusion("P/PD ahead of the cascade in every test", all(ahead) and bool(ahead),
                   f"{sum(ahead)}/{len(ahead)} components"),
        Conclusion("containment falls with frequency (P/PD)", slope < 0,
                   f"slope {slope:.1f} points per e-fold of frequency"),
        Conclusion("more than 30 % containment everywhere in 80-300 Hz (P/PD)", worst > 30,
                   f"worst {worst:.1f} %"),
    ]


def to_markdown(rows: list[Row], concl: list[Conclusion] | None = None) -> str:
    lines = ["| controller | test | Hz | quantity | thesis | mechacell | tolerance | ok |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        name = r.controller + ("" if r.hysteresis else " (no hysteresis)")
        lines.append(f"| {name} | {r.test} | {r.freq_hz:g} | {r.quantity} | {r.thesis:.2f} | "
                     f"{r.mechacell:.2f} | ±{r.tolerance:.2f} | {'yes' if r.ok else 'no'} |")
    n_ok = sum(r.ok for r in rows)
    lines.append("")
    lines.append(f"{n_ok} of {len(rows)} numbers within tolerance.")
    if concl:
        lines.append("")
        for c in concl:
            lines.append(f"- {c.claim}: {'holds' if c.holds else 'does not hold'} "
                         f"({c.detail})")
    return "\n".join(lines) + "\n"
