"""Chatter of the cell at a pose: regeneration and mode coupling in one stability
analysis (the lobes of :func:`~mechacell.cell.structure_at`'s structure, with the
process's overlap), and the mode-coupling limit alone (overlap 0: the force's direction
against the principal stiffnesses, no delay, the same at every speed), with the cutting
plane's principal stiffnesses that say why."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from ..errors import InputError
from .pose_structure import PlaneStiffness, plane_stiffness, structure_at

__all__ = ["PoseChatter", "chatter_at", "chatter_of"]


@dataclass(frozen=True)
class PoseChatter:
    """At a pose: the critical depth [m] and chatter frequency [Hz] at the speed (with the
    process's overlap; ``None`` where no speed was given), the mode-coupling depth and
    frequency (overlap 0; ``inf`` where the cut cannot couple the modes), and the cutting
    plane's stiffness."""

    depth_m: float | None
    chatter_hz: float | None
    coupling_depth_m: float
    coupling_hz: float
    plane: PlaneStiffness
    overlap: float

    def as_dict(self) -> dict:
        def mm(v):
            return None if v is None or not math.isfinite(v) else v * 1e3

        return {"critical_depth_mm": mm(self.depth_m), "chatter_hz": self.chatter_hz,
                "overlap": self.overlap, "mode_coupling_depth_mm": mm(self.coupling_depth_m),
                "mode_coupling_hz": (None if not math.isfinite(self.coupling_hz)
                                     else self.coupling_hz),
                "cutting_plane": self.plane.as_dict()}


def chatter_of(structure, plane: PlaneStiffness, process, *, rpm: float | None = None,
               method: str = "zoa") -> PoseChatter:
    """:class:`PoseChatter` of a pose's structure (:func:`structure_at`) and its cutting
    plane (:func:`plane_stiffness` with ``process``): at ``rpm`` where given, by
    ``method``; the mode-coupling limit by the zeroth order, exact for it."""
    from ..machining import lobes

    if rpm is not None and not (math.isfinite(rpm) and rpm > 0):
        raise InputError(f"rpm must be a finite number > 0, got {rpm!r}", parameter="rpm")
    coupled = lobes(structure, replace(process, overlap=0.0), [rpm or 3000.0], "zoa")
    depth = hz = None
    if rpm is not None:
        lob = lobes(structure, process, [float(rpm)], method)
        depth, hz = float(lob.critical_depth_m[0]), float(lob.chatter_hz[0])
    return PoseChatter(depth, hz, float(coupled.critical_depth_m[0]),
                       float(coupled.chatter_hz[0]), plane, float(process.overlap))


def chatter_at(arm, stiffness, q, process, *, rpm: float | None = None,
               feed_angle: float = 0.0, tool=None, method: str = "zoa") -> PoseChatter:
    """:class:`PoseChatter` at pose ``q`` for ``process`` (:func:`chatter_of` of the
    pose's structure and cutting plane)."""
    return chatter_of(structure_at(arm, stiffness, q, feed_angle=feed_angle, tool=tool),
                      plane_stiffness(arm, stiffness, q, feed_angle=feed_angle,
                                      process=process),
                      process, rpm=rpm, method=method)
