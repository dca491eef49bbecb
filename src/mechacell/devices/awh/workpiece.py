"""The workpiece on the holder's platform: its mass and its inertia about the tilt axes.

The holder moves its platform with the workpiece clamped on it, so the workpiece's mass
adds to the platform's along z and its inertia to the platform's about x and y. The
model's tilt axes lie in the platform (:mod:`.model`); the workpiece, a block standing
on the platform's top face, is taken about axes in that face: ``m (l_y²/12 + l_z²/3)``
about x (its own ``m (l_y² + l_z²)/12`` about its centre, carried down half its height),
``m (l_x²/12 + l_z²/3)`` about y. The half plate thickness between that face and the
platform's mid-plane is left out (6 mm on the prototype's 12 mm plate, against a
workpiece's height of tens of millimetres).

A workpiece wider than the platform asks for a larger one: :meth:`AWH.with_workpiece`
scales the platform to the workpiece's footprint (the prototype's proportions, its
thickness kept), so that every point of the workpiece's top lies over the platform.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...errors import InputError

__all__ = ["Workpiece"]


@dataclass(frozen=True)
class Workpiece:
    """A block clamped on the platform; SI units.

    Parameters
    ----------
    mass
        Its mass [kg].
    size
        ``(l_x, l_y, l_z)`` [m]: its footprint along the platform's x and y, its height.
    """

    mass: float
    size: tuple[float, float, float]

    def __post_init__(self):
        if not (isinstance(self.mass, (int, float)) and math.isfinite(self.mass)
                and self.mass > 0):
            raise InputError(f"the workpiece's mass must be a positive number of kg, got "
                             f"{self.mass!r}")
        size = tuple(self.size)
        if len(size) != 3 or not all(isinstance(v, (int, float)) and math.isfinite(v)
                                     and v > 0 for v in size):
            raise InputError("the workpiece's size must be three positive lengths (x, y, "
                             f"height), got {self.size!r}")
        object.__setattr__(self, "mass", float(self.mass))
        object.__setattr__(self, "size", tuple(float(v) for v in size))

    @property
    def inertia_x(self) -> float:
        """About the platform's x axis, in its top face [kg m²]."""
        _, ly, lz = self.size
        return self.mass * (ly**2 / 12 + lz**2 / 3)

    @property
    def inertia_y(self) -> float:
        """About the platform's y axis, in its top face [kg m²]."""
        lx, _, lz = self.size
        return self.mass * (lx**2 / 12 + lz**2 / 3)

    @property
    def footprint(self) -> float:
        """Its larger side on the platform [m]."""
        return max(self.size[0], self.size[1])

    def as_dict(self) -> dict:
        return {"mass_kg": self.mass, "size_mm": [v * 1e3 for v in self.size]}
