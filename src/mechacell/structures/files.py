"""The structure file: modes, or measured FRFs beside it.

::

    name = "my spindle"
    [[mode]]                    # any number; or, instead, [frf] below
    direction = "x"             # "x", "y" or a 2-vector [dx, dy]
    freq_hz = 922.0
    damping = 0.011
    mass_kg = 0.03993           # or stiffness_n_per_m
    shape = { A = 1.0, B = 0.62, C = -0.41 }   # optional: its motion at named points
    [frf]                       # measured FRFs, paths relative to this file
    x = "tap_x.csv"             # freq_hz,re,im in m/N, or a UFF type-58 file
    y = "tap_y.uff"
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import model_validator

from ..io.files import toml_text
from ..schema import StrictModel, load_toml_file
from .measured import MeasuredFRF
from .modal import AXES, ModalStructure, Mode

__all__ = ["load_structure", "structure_toml"]


class _Mode(StrictModel):
    direction: Literal["x", "y"] | tuple[float, float]
    freq_hz: float
    damping: float
    mass_kg: float | None = None
    stiffness_n_per_m: float | None = None
    shape: dict[str, float] = {}

    @model_validator(mode="after")
    def _one_of(self):
        if (self.mass_kg is None) == (self.stiffness_n_per_m is None):
            raise ValueError("give mass_kg or stiffness_n_per_m, not both or neither")
        return self


class _Frf(StrictModel):
    x: str | None = None
    y: str | None = None


class _StructureFile(StrictModel):
    name: str = ""
    mode: list[_Mode] = []
    frf: _Frf | None = None

    @model_validator(mode="after")
    def _one_source(self):
        if bool(self.mode) == (self.frf is not None):
            raise ValueError("give [[mode]] tables or an [frf] table (one of them)")
        return self


def load_structure(path: str | Path) -> ModalStructure | MeasuredFRF:
    """A structure file as a :class:`ModalStructure` or :class:`MeasuredFRF`."""
    path = Path(path)
    data = load_toml_file(path, "structure file", _StructureFile)
    name = data.name or path.stem
    if data.frf is not None:
        base = path.parent
        return MeasuredFRF.from_files(base / data.frf.x if data.frf.x else None,
                                      base / data.frf.y if data.frf.y else None, name)
    modes = []
    for m in data.mode:
        d = AXES.get(m.direction, m.direction)
        w2 = (2 * math.pi * m.freq_hz) ** 2
        mass = m.mass_kg if m.mass_kg is not None else m.stiffness_n_per_m / w2
        modes.append(Mode(tuple(d), m.freq_hz, m.damping, mass, tuple(m.shape.items())))
    return ModalStructure(tuple(modes), name)


def structure_toml(structure: ModalStructure, comments: list[str] | None = None) -> str:
    """A :class:`ModalStructure` as the text of a structure file (``repr`` precision, so
    it reads back exactly); ``comments`` go on top."""
    modes = []
    for m in structure.modes:
        d = m.unit
        entry: dict = {"direction": "x" if np.allclose(d, (1, 0)) else "y"
                       if np.allclose(d, (0, 1)) else [float(d[0]), float(d[1])],
                       "freq_hz": float(m.freq_hz), "damping": float(m.damping),
                       "mass_kg": float(m.mass_kg)}
        if m.shape:
            entry["shape"] = {str(n): float(v) for n, v in m.shape}
        modes.append(entry)
    return toml_text({"name": str(structure.name or "structure"), "mode": modes},
                     comments or [])
