"""The thesis's spindle results (``data/thesis/spindle.toml``) beside mechacell's.

Tolerances (the issue's): an amplitude within +-20 % or +-0.3 um, whichever is larger; a
containment within 10 percentage points. Containment is against the primary for the
cascade and P/PD tests and against the open loop (passive device) for the ARA.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...comparison import Comparison, limits_cause
from ...io.thesis import SpindleRow, spindle_rows, thesis_data
from .campaign import SpindleCampaign, SpindleResult

__all__ = ["Conclusion", "thesis_rows", "compare", "conclusions", "to_markdown",
           "amplitude_tolerance"]

#: the table's tolerances, from data/thesis/spindle.toml [tolerance]
_TOL = thesis_data("spindle")["tolerance"]
AMP_REL, AMP_ABS_UM, PCT_PP = (float(_TOL[k]) for k in ("amplitude_rel", "amplitude_abs_um",
                                                      "containment_pp"))
#: where each controller's results are printed, from data/thesis/spindle.toml [source]
SOURCES: dict[str, str] = thesis_data("spindle")["source"]
#: the table's quantities: the thesis's column beside the campaign's amplitude
QUANTITIES = ("primary", "passive", "active")


def amplitude_tolerance(thesis_um: float) -> float:
    """The absolute tolerance [µm] of a published amplitude."""
    return max(AMP_REL * thesis_um, AMP_ABS_UM)


def thesis_rows() -> tuple[SpindleRow, ...]:
    return spindle_rows()


def _pct(ref, act):
    return 100.0 * (1.0 - act / ref)


def compare(campaign: SpindleCampaign | None = None, results=None) -> list[Comparison]:
    """Every published number beside mechacell's; runs the tests it needs.

    Each row's case is ``controller, test, hysteresis, freq_hz``; its quantity one of
    ``primary``, ``passive``, ``active`` [µm] or ``containment`` [%]. A row out of
    tolerance carries the limits its run hit as its cause.
    """
    campaign = campaign or SpindleCampaign()
    cache: dict = {} if results is None else dict(results)
    rows = []
    for entry in thesis_rows():
        ctrl, test, hyst = entry.controller, entry.test, entry.hysteresis
        key = (ctrl, test, hyst)
        if key not in cache:
            cache[key] = campaign.run(ctrl, test, hysteresis=hyst)
        res: SpindleResult = cache[key]
        cause = limits_cause(res.events)
        ref = "passive" if ctrl == "ara" else "primary"
        for comp in entry.components:
            k = res.freqs_hz.index(comp.freq_hz)
            case = {"controller": ctrl, "test": test, "hysteresis": hyst,
                    "freq_hz": comp.freq_hz}
            ours = {"primary": res.primary[k] * 1e6, "passive": res.passive[k] * 1e6,
                    "active": res.active[k] * 1e6}
            found = []
            for q in QUANTITIES:
                thesis = getattr(comp, f"{q}_um")
                if thesis is not None:
                    found.append(Comparison(case, q, thesis, float(ours[q]), "µm",
                                            amplitude_tolerance(thesis),
                                            source=SOURCES[ctrl]))
            base = getattr(comp, f"{ref}_um")
            if base is None and ref == "primary":
                base = float(ours["primary"])   # the test's definition
            if base is not None and comp.active_um is not None:
                found.append(Comparison(case, "containment", _pct(base, comp.active_um),
                                        float(_pct(ours[ref], ours["active"])), "%", PCT_PP,
                                        source=SOURCES[ctrl]))
            rows += [r if r.ok else r.with_cause(cause) for r in found]
    return rows


@dataclass(frozen=True)
class Conclusion:
    claim: str
    holds: bool
    detail: str


def conclusions(rows: list[Comparison]) -> list[Conclusion]:
    """The thesis's qualitative conclusions, checked on mechacell's numbers."""
    act = {(r["controller"], r["test"], r["freq_hz"]): r.ours for r in rows
           if r.quantity == "active" and r["hysteresis"]}
    pct = {(r["controller"], r["test"], r["freq_hz"]): r.ours for r in rows
           if r.quantity == "containment" and r["hysteresis"]}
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


def to_markdown(rows: list[Comparison], concl: list[Conclusion] | None = None) -> str:
    lines = ["| controller | test | Hz | quantity | thesis | mechacell | tolerance | ok |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        name = r["controller"] + ("" if r["hysteresis"] else " (no hysteresis)")
        quantity = f"{r.quantity}_{'pct' if r.unit == '%' else 'um'}"
        lines.append(f"| {name} | {r['test']} | {r['freq_hz']:g} | {quantity} | "
                     f"{r.thesis:.2f} | {r.ours:.2f} | ±{r.tolerance:.2f} | "
                     f"{'yes' if r.ok else 'no'} |")
    n_ok = sum(r.ok for r in rows)
    lines.append("")
    lines.append(f"{n_ok} of {len(rows)} numbers within tolerance.")
    if concl:
        lines.append("")
        for c in concl:
            lines.append(f"- {c.claim}: {'holds' if c.holds else 'does not hold'} "
                         f"({c.detail})")
    return "\n".join(lines) + "\n"
