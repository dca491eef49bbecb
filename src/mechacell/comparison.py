"""One published number beside mechacell's: the record every scenario emits.

A :class:`Comparison` names what was compared (``case``: the test, controller, frequency
... as keys and values), the quantity, the thesis's value and mechacell's, the unit, the
tolerance and how it is judged, where in the thesis the value is printed, and, when the
run says why it misses, the cause in numbers the run produced. ``results.json``, the HTML
report, the Markdown tables and the tests all read this one record.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Literal

__all__ = ["Comparison", "find", "limits_cause", "case_text"]

Mode = Literal["within", "at_most"]


@dataclass(frozen=True, eq=True)
class Comparison:
    """mechacell's value of one published number.

    Parameters
    ----------
    case
        What was compared, as ordered keys and values (``{"controller": "pd", "test": 4,
        "freq_hz": 80.0}``); see :func:`case_text` for how it reads.
    quantity
        The quantity within the case (``"active"``, ``"open loop"``, ``"MEE"`` ...).
    thesis
        The published value, ``None`` where the thesis gives none (shown, not judged).
    ours
        mechacell's value, ``None`` where mechacell has none (a quantity at rest).
    unit
        The unit both values are in.
    tolerance
        Absolute, in ``unit``; ``None``: not judged.
    mode
        ``"within"``: passes within the tolerance either side; ``"at_most"``: at or below
        the thesis plus the tolerance (a goal to beat, e.g. an error).
    source
        Where the thesis prints the value (``"Table 6"``, ``"§4.2.3, Figures 26-34"``).
    cause
        Why it misses, stated from the run's own numbers; ``None`` when the run gives none.
    """

    case: Mapping[str, object] = field(hash=False)
    quantity: str
    thesis: float | None
    ours: float | None
    unit: str = ""
    tolerance: float | None = None
    mode: Mode = "within"
    source: str = ""
    cause: str | None = None

    @property
    def ok(self) -> bool | None:
        """Within tolerance; ``None`` when there is nothing to judge."""
        if self.thesis is None or self.ours is None:
            return None
        if not math.isfinite(self.ours):
            return False
        if self.mode == "at_most":
            return bool(self.ours <= self.thesis + (self.tolerance or 0.0))
        if self.tolerance is None:
            return None
        return bool(abs(self.ours - self.thesis) <= self.tolerance)

    @property
    def difference(self) -> float | None:
        if self.thesis is None or self.ours is None:
            return None
        return self.ours - self.thesis

    @property
    def relative_difference(self) -> float | None:
        """``ours / thesis - 1``; ``None`` where either is missing or the thesis is 0."""
        if self.difference is None or self.thesis == 0:
            return None
        return self.ours / self.thesis - 1.0

    def __getitem__(self, key: str):
        """A key of the case (``row["test"]``)."""
        return self.case[key]

    def with_cause(self, cause: str | None) -> Comparison:
        return replace(self, cause=cause)

    def label(self) -> str:
        """The case as one line of text."""
        return case_text(self.case)

    def as_dict(self) -> dict:
        return {"case": dict(self.case), "quantity": self.quantity, "unit": self.unit,
                "thesis": self.thesis, "mechacell": self.ours,
                "difference": self.difference, "tolerance": self.tolerance,
                "mode": self.mode, "pass": self.ok, "source": self.source,
                "cause": self.cause}

    @classmethod
    def from_dict(cls, d: dict) -> Comparison:
        """The record back from :meth:`as_dict`; also reads the ``group``/``label`` layout
        of results.json files written before this record existed."""
        case = d["case"] if "case" in d else {"subject": d["group"]}
        quantity = d["quantity"] if "quantity" in d else d["label"]
        return cls(case, quantity, d["thesis"], d["mechacell"], d.get("unit", ""),
                   d.get("tolerance"), d.get("mode", "within"), d.get("source", ""),
                   d.get("cause"))


def _item_text(key: str, value) -> str:
    if key == "hysteresis":
        return "" if value else "no hysteresis"
    if key == "freq_hz":
        return f"{value:g} Hz"
    if key == "volts":
        return f"{value:g} V"
    if key in ("test", "table"):
        return f"{key} {value}"
    return str(value)


def case_text(case: Mapping[str, object]) -> str:
    """``{"controller": "pd", "test": 4, "freq_hz": 80.0}`` as ``"pd, test 4, 80 Hz"``."""
    return ", ".join(t for t in (_item_text(k, v) for k, v in case.items()) if t)


def find(rows: Iterable[Comparison], quantity: str | None = None, **case) -> Comparison:
    """The one row whose quantity and case keys match; a clear error when none or many."""
    hits = [r for r in rows if (quantity is None or r.quantity == quantity)
            and all(r.case.get(k) == v for k, v in case.items())]
    if len(hits) != 1:
        raise LookupError(f"{len(hits)} rows match {quantity!r} {case}")
    return hits[0]


def limits_cause(events, min_fraction: float = 0.01) -> str | None:
    """The limits a run hit, as a cause: ``"the run hit amplifier current limit on x in
    43 % of samples"``.

    Parameters
    ----------
    events
        The run's limit events (objects with ``kind``, ``channel`` and ``fraction``).
    min_fraction
        Events on fewer samples than this share are left out (a single clipped sample
        does not explain a missed amplitude).

    Returns
    -------
    str or None
        ``None`` when the run hit no limit on that share of its samples.
    """
    hits = sorted((e for e in events if e.fraction >= min_fraction),
                  key=lambda e: -e.fraction)
    if not hits:
        return None
    return "the run hit " + "; ".join(
        f"{e.kind.replace('_', ' ')} on {e.channel} in {100 * e.fraction:.0f} % "
        "of samples" for e in hits)
