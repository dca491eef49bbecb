"""The sizing's record: every catalogue candidate budgeted against the cut, the one
picked, and the margin a pick must keep (each device tries its own candidates and picks
by its own rule: :mod:`mechacell.scenarios.spindle.sizing`,
:func:`mechacell.scenarios.awh.machine.size_awh`)."""

from __future__ import annotations

from dataclasses import dataclass, field

from ...errors import InputError
from ...notes import Note, note_kind, texts
from .budget import Budget

__all__ = ["MAX_USAGE", "Candidate", "Sizing", "within_margin", "closest_note",
           "check_max_usage", "NONE_WITHIN", "PAIR_LEFT_OUT"]

#: the largest usage of any limit a picked candidate may have: a quarter of margin for
#: what the linear budget leaves out (hysteresis, start-up transients, the loop's own
#: overshoot)
MAX_USAGE = 0.8

NONE_WITHIN = note_kind(
    "sizing.none_within",
    "no candidate stays below {max_usage_pct:.0f} % of its limits: the closest "
    "({candidate}) needs {usage_pct:.0f} % of its {limit}")
#: a stack and amplifier that cannot be paired, with the reason (a voltage range)
PAIR_LEFT_OUT = note_kind("sizing.pair_left_out", "{why}")


@dataclass(frozen=True)
class Candidate:
    """One catalogue stack and amplifier (and, where the device sizes them, its moving
    mass [kg] and flexures [N/m]; ``flexure_stiffness`` None: not sized) with its
    budget."""

    actuator: str
    amplifier: str
    mass_kg: float
    budget: Budget
    flexure_stiffness: float | None = None

    @property
    def worst(self) -> float:
        return self.budget.worst

    @property
    def label(self) -> str:
        """``stack + amplifier`` and, where sized, the mass and flexures."""
        out = f"{self.actuator} + {self.amplifier}"
        if self.flexure_stiffness is not None:
            out += (f", {self.mass_kg:g} kg, {self.flexure_stiffness / 1e6:.3g} N/µm "
                    "flexures")
        return out

    def ids(self) -> dict:
        out = {"actuator": self.actuator, "amplifier": self.amplifier,
               "mass_kg": self.mass_kg}
        if self.flexure_stiffness is not None:
            out["flexure_n_per_um"] = self.flexure_stiffness / 1e6
        return out


@dataclass
class Sizing:
    """The candidates, the pick (None: none fits) and the margin it kept."""

    candidates: list[Candidate]
    chosen: Candidate | None
    max_usage: float = MAX_USAGE
    notes: list[Note] = field(default_factory=list)

    def as_dict(self) -> dict:
        return {"max_usage_pct": 100 * self.max_usage,
                "candidates": [{**c.ids(),
                                "usage_pct": {k: 100 * u for k, u in c.budget.usage.items()},
                                "within_limits": not c.budget.exceeded}
                               for c in self.candidates],
                "chosen": None if self.chosen is None else self.chosen.ids(),
                "notes": texts(self.notes)}


def check_max_usage(max_usage: float) -> None:
    if not (0 < max_usage <= 1):
        raise InputError(f"max_usage must be in (0, 1], got {max_usage!r}",
                         parameter="max_usage")


def within_margin(candidates, max_usage: float) -> list[Candidate]:
    """The candidates whose every usage stays at or below ``max_usage``."""
    return [c for c in candidates if c.worst <= max_usage]


def closest_note(candidates, max_usage: float) -> Note:
    """Where no candidate keeps the margin: the closest one and the limit it needs most
    of."""
    best = min(candidates, key=lambda c: c.worst)
    limit = max(best.budget.usage, key=best.budget.usage.get)
    return NONE_WITHIN(max_usage_pct=100 * max_usage, candidate=best.label,
                       usage_pct=100 * best.budget.usage[limit], limit=limit)
