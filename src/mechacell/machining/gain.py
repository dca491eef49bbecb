"""What a device buys in depth of cut: lobes per configuration of one structure family
and the ratios of their lowest critical depths (the devices' structures come from
``scenarios``, e.g. :mod:`mechacell.scenarios.spindle.chatter`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

from ..notes import Note, declared, note_kind, notes_json
from .process import Process
from .stability import Lobes, lobes

__all__ = ["DeviceGain", "device_gain", "Role", "BEYOND_REACH"]


class Role(StrEnum):
    """What a configuration of a device's structure family is: the structure without the
    device, the device held (its loop open), or the device's loop closed. A
    configuration is named by its role, an active one with its controller after it:
    ``"absent"``, ``"passive"``, ``"active"``, ``"active (pd)"``."""

    ABSENT = "absent"
    PASSIVE = "passive"
    ACTIVE = "active"

    @classmethod
    def of(cls, name: str) -> Role:
        """The role of the configuration ``name``."""
        return cls(name.split(" (", 1)[0])

    def named(self, controller: str | None = None) -> str:
        """The configuration's name: the role, and the controller where given."""
        return self.value if controller is None else f"{self.value} ({controller})"


def _beyond_reach(v) -> str:
    tail = (f"; below that depth the {v['device']} held is stable already: the loop buys "
            "no depth here" if v["held_stable"] else "")
    return (f"{v['configuration']}: the lowest border ({v['border_mm']:.3g} mm) lies "
            f"beyond the {v['device']}'s reach: at about {v['reach_mm']:.3g} mm the cut "
            f"takes all of its {v['limit']} (the budget grows with the depth){tail}")


#: a configuration's own lobe note (``code``, ``values``), said of it
IN_CONFIGURATION = note_kind(
    "lobes.in_configuration",
    render=lambda v: f"{v['configuration']}: {declared(v['code']).text(v['values'])}")

#: an active configuration whose lowest border is deeper than the device can cut
BEYOND_REACH = note_kind("lobes.beyond_reach", render=_beyond_reach)


@dataclass
class DeviceGain:
    """Lobes per configuration and the lowest critical depth's ratios."""

    lobes: dict[str, Lobes]
    process: Process
    method: str
    notes: list[Note] = field(default_factory=list)
    #: the zeroth-order method's lowest border over all speeds [m] per configuration
    #: (how far a structure is from chatter at all, where its lobes are off the cap)
    floors: dict[str, float] = field(default_factory=dict)

    def min_depth_m(self, name: str) -> float:
        return self.lobes[name].min_critical_depth_m

    def gain(self, name: str, over: str = "passive") -> float:
        return self.min_depth_m(name) / self.min_depth_m(over)

    @property
    def active(self) -> list[str]:
        """The active configurations' names."""
        return [k for k in self.lobes if Role.of(k) is Role.ACTIVE]

    def reach_notes(self, cap_m: float, limit: str, device: str = "device") -> list[Note]:
        """A note for each active configuration whose lowest border lies deeper than
        ``cap_m``, the depth at which the device reaches its ``limit`` (the linear lobes
        know no limit)."""
        active = self.active
        held = min((lob.min_critical_depth_m for k, lob in self.lobes.items()
                    if k not in active), default=0.0)
        return [BEYOND_REACH(configuration=k, border_mm=lob.min_critical_depth_m * 1e3,
                             device=device, reach_mm=cap_m * 1e3, limit=limit,
                             held_stable=bool(cap_m < held))
                for k, lob in self.lobes.items() if k in active
                and math.isfinite(lob.min_critical_depth_m)
                and lob.min_critical_depth_m > cap_m]

    def as_dict(self) -> dict:
        """``{"configurations": {name: {"min_critical_depth_mm", "best_pocket",
        "lobes"}}, "gain": {active name: over passive}, "gain_over_absent": {active name:
        over absent}, ...}``: ``gain`` maps every active configuration to its ratio, one
        or several (a ratio is ``None`` where both are stable to the cap);
        ``gain_over_absent`` only where the family has an absent configuration."""
        conf = {k: {"min_critical_depth_mm": lob.as_dict()["min_critical_depth_mm"],
                    "best_pocket": {"rpm": lob.best_pocket[0],
                                    "depth_mm": _mm(lob.best_pocket[1])},
                    "zoa_floor_mm": _mm(self.floors.get(k, math.nan)),
                    "lobes": lob.as_dict()} for k, lob in self.lobes.items()}
        active = self.active

        def ratio(k, over):
            g = self.gain(k, over)      # inf / inf where both are stable to the cap
            return float(g) if math.isfinite(g) else None

        out = {"method": self.method, "configurations": conf,
               "gain": {k: ratio(k, "passive") for k in active}, **notes_json(self.notes)}
        if "absent" in self.lobes:
            out["gain_over_absent"] = {k: ratio(k, "absent") for k in active}
        return out


def device_gain(structures: dict, process: Process, rpm, method: str = "sdm",
                **kw) -> DeviceGain:
    """The lobes of every configuration on one speed grid and the gains of the active
    ones over the passive device and over the bare structure."""
    out = {name: lobes(s, process, rpm, method, **kw) for name, s in structures.items()}
    notes = [IN_CONFIGURATION(configuration=k, code=n.code, values=dict(n.values))
             for k, lob in out.items() for n in lob.notes]
    floors = {name: lob.floor_m for name, lob in out.items()}
    return DeviceGain(out, process, method, notes, floors)


def _mm(v: float):
    return float(v) * 1e3 if math.isfinite(v) else None
