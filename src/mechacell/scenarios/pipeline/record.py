"""The record of a device designed on a measured machine, and ``design.json``'s layout:
the fields and keys every design has, declared once, and what each device adds."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ...machining.gain import DeviceGain
from ...machining.process import Process
from ...notes import Note, notes_json
from ...structures import ModalStructure
from .budget import Budget
from .sizing import Sizing

__all__ = ["DeviceDesign", "DESIGN_KEYS"]

#: ``design.json``'s keys, in order (the CLI adds ``seconds`` and ``files``)
DESIGN_KEYS = ("structure", "fits", "device", "controller", "design", "containment", "cut",
               "budget", "sizing", "lobes", "notes", "note_records")


@dataclass(kw_only=True)
class DeviceDesign(ABC):
    """A device on a measured structure: the fits it was made from, the structure, its
    campaign (device and loop), the loop's linear containment of the device's
    ``contained`` motion on the grid ``freqs_hz`` [fraction], the budget at the cut
    (``process`` at ``rpm``, ``depth_m``), the lobes (``gain``), the sizing (None: the
    device file's was kept), the catalogue ids of its stack and amplifier and the
    notes.

    A device's design says what is its own: its numbers in ``design.json``
    (:meth:`device_dict`, :meth:`loop_dict`, :meth:`cut_dict`), its table on the page
    (:meth:`device_rows`), its device file (:meth:`device_toml`) and the words the page
    and files use for it (the class variables)."""

    fits: list
    structure: ModalStructure
    campaign: object
    controller: str
    freqs_hz: np.ndarray
    containment: np.ndarray
    budget: Budget
    gain: DeviceGain
    process: Process
    rpm: float
    depth_m: float
    sizing: Sizing | None = None
    device_ids: tuple[str, str] = ("", "")
    notes: list[Note] = field(default_factory=list)

    #: the device, as a page's title says it ("the spindle platform")
    title: ClassVar[str]
    #: what was measured ("tool point", "base")
    measured: ClassVar[str]
    #: the command that designs it ("design spindle")
    command: ClassVar[str]
    #: whose motion the containment is of
    contained: ClassVar[str]
    #: what structure.toml holds, for the device file's comment
    structure_role: ClassVar[str]

    @abstractmethod
    def device_dict(self) -> dict:
        """``design.json``'s ``device``: the device's own numbers (``name``,
        ``actuator``, ``amplifier`` and what else it has)."""

    @abstractmethod
    def loop_dict(self) -> dict:
        """``design.json``'s ``design``: the loop's own numbers."""

    def cut_dict(self) -> dict:
        """Keys the device adds to ``design.json``'s ``cut``."""
        return {}

    @abstractmethod
    def device_rows(self, device: dict) -> list[tuple[str, str]]:
        """The device's table on the page, quantity and value, from
        :meth:`device_dict`."""

    @abstractmethod
    def device_toml(self, comments=()) -> str:
        """The device file of the designed device (what the other commands read)."""

    def as_dict(self) -> dict:
        """``design.json`` (:data:`DESIGN_KEYS`)."""
        s = self.structure
        return {
            "structure": {"name": s.name,
                          "modes": [{"direction": m.unit.tolist(), "freq_hz": m.freq_hz,
                                     "damping": m.damping, "mass_kg": m.mass_kg}
                                    | ({"shape": dict(m.shape)} if m.shape else {})
                                    for m in s.modes]},
            "fits": [f.as_dict() for f in self.fits],
            "device": self.device_dict(),
            "controller": self.controller,
            "design": self.loop_dict(),
            "containment": [{"freq_hz": float(f), "containment_pct": float(100 * c)}
                            for f, c in zip(self.freqs_hz, self.containment, strict=True)],
            "cut": {"process": self.process.name, "rpm": self.rpm,
                    "depth_mm": self.depth_m * 1e3, "teeth": self.process.tool.teeth}
            | self.cut_dict(),
            "budget": self.budget.as_dict(),
            "sizing": None if self.sizing is None else self.sizing.as_dict(),
            "lobes": self.gain.as_dict(),
            **notes_json(self.notes),
        }
