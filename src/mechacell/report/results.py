"""The result format every reproduced experiment fills: published numbers beside
mechacell's, figures, and a plain statement of each mismatch.

``results.json`` is ``{"profile", "experiments": [ExperimentResult.as_dict()], "summary"}``;
every number carries the thesis value, mechacell's, the difference, the tolerance and a
pass flag (``null`` where the thesis gives no value to compare with).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ["Number", "ExperimentResult"]


@dataclass(frozen=True)
class Number:
    """One published number and mechacell's value for it.

    ``tolerance`` is absolute (in ``unit``); ``mode="at_most"`` passes when mechacell is at
    or below the thesis (a goal to beat, e.g. an error); ``"within"`` when it is within
    the tolerance either side.
    """

    group: str
    label: str
    thesis: float | None
    mechacell: float
    unit: str = ""
    tolerance: float | None = None
    mode: str = "within"

    @property
    def ok(self) -> bool | None:
        if self.thesis is None or not math.isfinite(self.mechacell):
            return None if self.thesis is None else False
        if self.mode == "at_most":
            return bool(self.mechacell <= self.thesis + (self.tolerance or 0.0))
        if self.tolerance is None:
            return None
        return bool(abs(self.mechacell - self.thesis) <= self.tolerance)

    @classmethod
    def from_dict(cls, d: dict) -> Number:
        """The number back from :meth:`as_dict` (an earlier ``results.json``)."""
        return cls(d["group"], d["label"], d["thesis"], d["mechacell"], d.get("unit", ""),
                   d.get("tolerance"), d.get("mode", "within"))

    def as_dict(self) -> dict:
        diff = None if self.thesis is None else self.mechacell - self.thesis
        return {"group": self.group, "label": self.label, "unit": self.unit,
                "thesis": self.thesis, "mechacell": self.mechacell, "difference": diff,
                "tolerance": self.tolerance, "mode": self.mode, "pass": self.ok}


@dataclass
class ExperimentResult:
    name: str
    title: str
    status: str = "ok"                     # ok | failed
    error: str | None = None
    numbers: list[Number] = field(default_factory=list)
    figures: list[tuple[str, str]] = field(default_factory=list)   # (path, caption)
    mismatches: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    seconds: float = 0.0
    profile: str = ""

    def counts(self) -> tuple[int, int]:
        judged = [n.ok for n in self.numbers if n.ok is not None]
        return sum(judged), len(judged)

    def as_dict(self) -> dict:
        ok, n = self.counts()
        return {"name": self.name, "title": self.title, "status": self.status,
                "profile": self.profile,
                "error": self.error, "seconds": self.seconds, "passed": ok, "judged": n,
                "numbers": [x.as_dict() for x in self.numbers],
                "figures": [{"path": p, "caption": c} for p, c in self.figures],
                "mismatches": self.mismatches, "notes": self.notes}

    @classmethod
    def from_dict(cls, d: dict) -> ExperimentResult:
        """The result back from :meth:`as_dict` (an earlier ``results.json``)."""
        return cls(d["name"], d["title"], d.get("status", "ok"), d.get("error"),
                   [Number.from_dict(x) for x in d.get("numbers", [])],
                   [(f["path"], f["caption"]) for f in d.get("figures", [])],
                   list(d.get("mismatches", [])), list(d.get("notes", [])),
                   float(d.get("seconds", 0.0)), d.get("profile", ""))
