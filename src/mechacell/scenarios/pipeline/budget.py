"""The budget's record: what a device must deliver against a cut, per harmonic and in
total, set against its limits (each device computes its own lines:
:mod:`mechacell.scenarios.spindle.budget`, :mod:`mechacell.scenarios.awh.budget`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...notes import Note, texts

__all__ = ["LIMITS", "Budget", "BudgetLine"]

#: the limits a budget sets the needs against, in the order the tables show them
LIMITS = ("stroke", "voltage", "current", "current_rms", "current_step", "force",
          "tension")


@dataclass(frozen=True)
class BudgetLine:
    """One disturbance harmonic: frequency [Hz], force [N] and the amplitudes the device
    needs there: elongation [m], stack voltage [V], current [A], stack force [N], and the
    largest change of the held command from one sample to the next [V]."""

    freq_hz: float
    force_n: float
    elongation_m: float
    voltage_v: float
    current_a: float
    stack_force_n: float
    step_v: float = 0.0


@dataclass
class Budget:
    """The lines, the containment they were made at, the limits they are set against (by
    :data:`LIMITS` name; a limit that is None or absent is not budgeted), and the usage of
    each limit."""

    lines: list[BudgetLine]
    containment: np.ndarray
    limits: dict[str, float]
    notes: list[Note] = field(default_factory=list)
    noise_step_v: float = 0.0

    @property
    def usage(self) -> dict[str, float]:
        """Fraction of each limit the disturbance takes (worst case: amplitudes add)."""
        force = sum(x.stack_force_n for x in self.lines)
        need = {"stroke": 2 * sum(x.elongation_m for x in self.lines),
                "voltage": sum(x.voltage_v for x in self.lines),
                "current": sum(x.current_a for x in self.lines),
                "current_rms": float(np.sqrt(sum(x.current_a ** 2 for x in self.lines) / 2)),
                "current_step": sum(x.step_v for x in self.lines) + self.noise_step_v,
                "force": force, "tension": force}
        return {k: need[k] / self.limits[k] for k in LIMITS if self.limits.get(k)}

    @property
    def exceeded(self) -> list[str]:
        return [k for k, u in self.usage.items() if u > 1.0]

    @property
    def worst(self) -> float:
        """The largest usage of any limit."""
        return max(self.usage.values())

    def depth_at_limit(self, depth_m: float) -> tuple[float, str]:
        """The depth of cut [m] at which the first limit is reached, and that limit,
        for a budget made at ``depth_m``: the cut's force grows with the depth, and so
        does every need (a linear estimate: the noise's steps, which do not grow, and
        a mean force's offset, which eats the room, make it a little optimistic)."""
        use = self.usage
        limit = max(use, key=use.get)
        return (depth_m / use[limit] if use[limit] > 0 else float("inf")), limit

    def as_dict(self) -> dict:
        lim = self.limits

        def scaled(k, f):
            return None if lim.get(k) is None else lim[k] * f

        return {"containment_pct": (100 * self.containment).tolist(),
                "lines": [{"freq_hz": x.freq_hz, "force_n": x.force_n,
                           "elongation_um": x.elongation_m * 1e6, "voltage_v": x.voltage_v,
                           "current_ma": x.current_a * 1e3,
                           "stack_force_n": x.stack_force_n, "step_v": x.step_v}
                          for x in self.lines],
                "limits": {"stroke_um": lim["stroke"] * 1e6, "voltage_v": lim["voltage"],
                           "current_ma": lim["current"] * 1e3,
                           "current_rms_ma": scaled("current_rms", 1e3),
                           "current_step_v": lim.get("current_step"),
                           "force_n": lim["force"], "tension_n": lim.get("tension")},
                "noise_step_v": self.noise_step_v,
                "usage_pct": {k: 100 * u for k, u in self.usage.items()},
                "exceeded": self.exceeded, "notes": texts(self.notes)}
