"""What a design is asked for: the cut it must hold and how its lobes are drawn, checked
once, before any stage runs (both devices' designs start here)."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ...errors import InputError, require_int, require_positive
from ...machining.gain import DeviceGain, device_gain
from ...machining.process import Process, static_force_harmonics

log = logging.getLogger(__name__)

__all__ = ["CutRequest", "METHODS"]

#: the lobes' methods a design can draw them with
METHODS = ("zoa", "sdm")


@dataclass(frozen=True)
class CutRequest:
    """The cut (``process`` at ``rpm`` [rpm] and ``depth_m`` [m]), the tooth-passing
    harmonics the budget counts, and the lobes' speeds [rpm] (None: 0.5 to 1.5 times
    ``rpm``) and method. Each value is checked here and a bad one named by its
    parameter."""

    process: Process
    rpm: float
    depth_m: float
    harmonics: int = 5
    lobe_rpm: tuple[float, ...] | None = None
    method: str = "zoa"

    def __post_init__(self):
        object.__setattr__(self, "rpm", require_positive("rpm", self.rpm))
        object.__setattr__(self, "depth_m", require_positive("depth_m", self.depth_m))
        object.__setattr__(self, "harmonics", require_int("harmonics", self.harmonics,
                                                          low=1))
        if self.method not in METHODS:
            raise InputError(f"method must be one of {', '.join(METHODS)}, got "
                             f"{self.method!r}", parameter="method")
        if self.lobe_rpm is not None:
            speeds = np.asarray(self.lobe_rpm, dtype=float).ravel()
            if speeds.size == 0 or not np.all(np.isfinite(speeds) & (speeds > 0)):
                raise InputError("lobe_rpm must be finite speeds > 0 [rpm], got "
                                 f"{list(self.lobe_rpm)!r}", parameter="lobe_rpm")
            object.__setattr__(self, "lobe_rpm", tuple(float(v) for v in speeds))

    @property
    def speeds(self) -> np.ndarray:
        """The lobes' speeds [rpm]: ``lobe_rpm``, or 0.5 to 1.5 times ``rpm`` at 61."""
        return (np.linspace(0.5 * self.rpm, 1.5 * self.rpm, 61) if self.lobe_rpm is None
                else np.asarray(self.lobe_rpm, dtype=float))

    def lobes(self, structures: dict, device: str) -> DeviceGain:
        """The lobes of the ``device``'s configurations ``structures`` at :attr:`speeds`
        by :attr:`method`, what it buys in depth (the stage is logged)."""
        speeds = self.speeds
        log.info(f"lobes at {speeds.size} speeds ({self.method}): the {device} absent, "
                 "passive and active")
        return device_gain(structures, self.process, speeds, self.method)

    def force_harmonics(self):
        """The rigid tool's mean force (Fx, Fy) [N] and ``(freq_hz, |Fx|, |Fy|)`` of the
        harmonics (:func:`~mechacell.machining.process.static_force_harmonics`)."""
        return static_force_harmonics(self.process, self.rpm, self.depth_m, self.harmonics)
