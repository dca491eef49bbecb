"""Modes along directions: the modal structure a tap test is fitted to and the modal
file's ``[[mode]]`` tables describe."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .base import Structure

__all__ = ["AXES", "Mode", "ModalStructure", "modes_along"]

#: the axes a device may act along
AXES = {"x": (1.0, 0.0), "y": (0.0, 1.0)}


@dataclass(frozen=True)
class Mode:
    """One mode: unit direction (x, y), natural frequency [Hz], damping ratio and modal
    mass [kg] (so the modal stiffness is ``mass (2π f)²``).

    The mode's coordinate is its motion at the structure's point (the tool point, or
    the point a tap test's hammer hit) along ``direction``. ``shape`` optionally gives its
    motion at other named points, per unit of that coordinate: ``(("A", 1.0), ("B",
    0.6), ("C", -0.4))`` for a base measured at a workpiece holder's three feet (a tap
    test at several points, :func:`mechacell.modal.identify_shapes`); empty where only
    the one point was measured.
    """

    direction: tuple[float, float]
    freq_hz: float
    damping: float
    mass_kg: float
    shape: tuple[tuple[str, float], ...] = ()

    def __post_init__(self):
        d = np.asarray(self.direction, dtype=float)
        if d.shape != (2,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0:
            raise InputError(f"a mode's direction must be 'x', 'y' or a nonzero 2-vector, "
                             f"got {self.direction!r}")
        for name, v, lo in (("freq_hz", self.freq_hz, 0.0), ("mass_kg", self.mass_kg, 0.0)):
            if not math.isfinite(v) or v <= lo:
                raise InputError(f"a mode's {name} must be a finite number > 0, got {v!r}")
        if not math.isfinite(self.damping) or not 0.0 <= self.damping < 1.0:
            raise InputError(f"a mode's damping ratio must be in [0, 1), got "
                             f"{self.damping!r}")
        names = [n for n, _ in self.shape]
        if len(set(names)) != len(names) or not all(
                isinstance(n, str) and n and math.isfinite(v) for n, v in self.shape):
            raise InputError(f"a mode's shape must give each point once, by name, with a "
                             f"finite value, got {self.shape!r}")

    @property
    def unit(self) -> np.ndarray:
        d = np.asarray(self.direction, dtype=float)
        return d / np.linalg.norm(d)

    @property
    def stiffness(self) -> float:
        return self.mass_kg * (2 * np.pi * self.freq_hz) ** 2

    def shape_at(self, points) -> np.ndarray | None:
        """The mode's motion at the named ``points`` per unit of its coordinate, or None
        where the shape names none of them; a shape naming some but not all is refused."""
        have = dict(self.shape)
        missing = [p for p in points if p not in have]
        if len(missing) == len(points):
            return None
        if missing:
            raise InputError(f"the mode at {self.freq_hz:.4g} Hz has a shape at "
                             f"{', '.join(have)}, not at {', '.join(missing)}")
        return np.array([have[p] for p in points], dtype=float)


def modes_along(structure: ModalStructure, direction: str = "x") -> list[Mode]:
    """The modes of ``structure`` as seen along the axis ``direction``, lowest first.

    A mode along the unit vector u with modal mass m moves by ``(u·d)`` along d per unit
    of its coordinate, so seen along d it acts as a mass ``m / (u·d)²`` with the same
    frequency and damping (and its shape, per unit of the coordinate seen along d,
    ``1/(u·d)`` times as large). Modes across the axis are left out.

    Parameters
    ----------
    structure
        A :class:`ModalStructure`.
    direction
        ``"x"`` or ``"y"``.

    Returns
    -------
    list of Mode
        Each along ``direction``; empty where no mode moves along it.
    """
    if direction not in AXES:
        raise InputError(f"direction must be x or y, got {direction!r}")
    d = np.asarray(AXES[direction])
    seen = []
    for m in structure.modes:
        c = float(np.dot(np.asarray(m.unit, dtype=float), d))
        if abs(c) >= 1e-6:
            # the coordinate seen along d is c times the mode's: its shape per unit of it
            # is 1/c times as large
            seen.append(Mode(AXES[direction], m.freq_hz, m.damping, m.mass_kg / c**2,
                             tuple((n, v / c) for n, v in m.shape)))
    return sorted(seen, key=lambda m: m.freq_hz)



@dataclass(frozen=True)
class ModalStructure(Structure):
    """Uncoupled modes, each a mass-spring-damper along its direction."""

    modes: tuple[Mode, ...]
    name: str = ""

    def __post_init__(self):
        if not self.modes:
            raise InputError("a structure needs at least one mode")

    def statespace(self):
        n = len(self.modes)
        a, b, c = np.zeros((2 * n, 2 * n)), np.zeros((2 * n, 2)), np.zeros((2, 2 * n))
        for i, m in enumerate(self.modes):
            w = 2 * np.pi * m.freq_hz
            a[2 * i, 2 * i + 1] = 1.0
            a[2 * i + 1, 2 * i] = -w * w
            a[2 * i + 1, 2 * i + 1] = -2 * m.damping * w
            b[2 * i + 1] = m.unit / m.mass_kg
            c[:, 2 * i] = m.unit
        return a, b, c

    def frf(self, freq_hz):
        w = 2 * np.pi * np.asarray(freq_hz, dtype=float).reshape(-1)
        out = np.zeros(w.shape + (2, 2), dtype=complex)
        for m in self.modes:
            wn = 2 * np.pi * m.freq_hz
            h = 1.0 / (m.mass_kg * (wn * wn - w * w + 2j * m.damping * wn * w))
            out += h[:, None, None] * np.outer(m.unit, m.unit)
        return out

    def poles(self):
        # each mode's pair, -ζω ± iω√(1-ζ²), in closed form
        w = np.array([2 * np.pi * m.freq_hz for m in self.modes])
        z = np.array([m.damping for m in self.modes])
        p = -z * w + 1j * w * np.sqrt(1.0 - z * z)
        return np.concatenate([p, p.conj()])

    def require_damped(self):
        for m in self.modes:
            if m.damping <= 0.0:
                raise InputError(f"the mode at {m.freq_hz:.4g} Hz has no damping (damping "
                                 f"= {m.damping!r}): lobes need every mode's damping ratio "
                                 "above 0 (an undamped mode chatters at any depth)")
