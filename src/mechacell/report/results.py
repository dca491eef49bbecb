"""The result format every reproduced experiment fills: published numbers beside
mechacell's, figures, and a plain statement of each mismatch.

``results.json`` is ``{"profile", "experiments": [ExperimentResult.as_dict()], "summary"}``;
every number is a :class:`~mechacell.comparison.Comparison` (case, quantity, thesis,
mechacell, difference, tolerance, pass -- ``null`` where there is nothing to judge --,
source and cause).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..comparison import Comparison

__all__ = ["ExperimentResult"]


@dataclass
class ExperimentResult:
    name: str
    title: str
    status: str = "ok"                     # ok | failed
    error: str | None = None
    numbers: list[Comparison] = field(default_factory=list)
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
                   [Comparison.from_dict(x) for x in d.get("numbers", [])],
                   [(f["path"], f["caption"]) for f in d.get("figures", [])],
                   list(d.get("mismatches", [])), list(d.get("notes", [])),
                   float(d.get("seconds", 0.0)), d.get("profile", ""))
