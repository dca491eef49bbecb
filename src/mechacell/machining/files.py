"""The machining files: structures (modes or measured FRFs), processes and materials.

Structure file::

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

Process file::

    material = "al7075-t6"      # data/machining/materials.toml, or kt/kr/kte/kre [N/m², N/m]
    teeth = 2
    diameter_mm = 20.0
    pitch_deg = [170, 190]      # optional, unequal pitch
    immersion = 0.5             # ae / D in (0, 1]
    milling = "down"            # or "up"
    feed_per_tooth_mm = 0.1
"""

from __future__ import annotations

import tomllib
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import ValidationError, model_validator

from ..errors import InputError
from ..io.files import read_text, toml_string
from ..schema import StrictModel
from .process import Cutting, Process, Tool
from .structure import AXES, MeasuredFRF, ModalStructure, Mode

__all__ = ["load_structure", "structure_toml", "load_process", "materials", "material",
           "default_process"]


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


class _ProcessFile(StrictModel):
    material: str | None = None
    kt: float | None = None
    kr: float | None = None
    kte: float = 0.0
    kre: float = 0.0
    teeth: int
    diameter_mm: float = 20.0
    pitch_deg: list[float] | None = None
    immersion: float
    milling: Literal["down", "up"] = "down"
    feed_per_tooth_mm: float = 0.1

    @model_validator(mode="after")
    def _coefficients(self):
        if (self.material is None) == (self.kt is None):
            raise ValueError("give a material name or kt and kr, not both or neither")
        if self.kt is not None and self.kr is None:
            raise ValueError("kr is missing")
        return self


def _toml(path: Path, what: str) -> dict:
    text = read_text(path, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{path}: not valid TOML ({e})") from None


def _validated(schema, raw: dict, path: Path):
    try:
        return schema.model_validate(raw)
    except ValidationError as e:
        msgs = "; ".join(f"{'.'.join(map(str, err['loc'])) or 'file'}: {err['msg']}"
                         for err in e.errors())
        raise InputError(f"{path}: {msgs}") from None


def load_structure(path: str | Path):
    """A structure file as a :class:`ModalStructure` or :class:`MeasuredFRF`."""
    path = Path(path)
    data = _validated(_StructureFile, _toml(path, "structure file"), path)
    name = data.name or path.stem
    if data.frf is not None:
        base = path.parent
        return MeasuredFRF.from_files(base / data.frf.x if data.frf.x else None,
                                      base / data.frf.y if data.frf.y else None, name)
    modes = []
    for m in data.mode:
        d = AXES.get(m.direction, m.direction)
        w2 = (2 * 3.141592653589793 * m.freq_hz) ** 2
        mass = m.mass_kg if m.mass_kg is not None else m.stiffness_n_per_m / w2
        modes.append(Mode(tuple(d), m.freq_hz, m.damping, mass, tuple(m.shape.items())))
    return ModalStructure(tuple(modes), name)


def structure_toml(structure: ModalStructure, comments: list[str] | None = None) -> str:
    """A :class:`ModalStructure` as the text of a structure file (``repr`` precision, so
    it reads back exactly); ``comments`` go on top."""
    lines = [f"# {c}" for c in comments or []]
    lines.append(f"name = {toml_string(structure.name or 'structure')}")
    for m in structure.modes:
        d = m.unit
        direction = ('"x"' if np.allclose(d, (1, 0)) else '"y"' if np.allclose(d, (0, 1))
                     else f"[{float(d[0])!r}, {float(d[1])!r}]")
        lines += ["", "[[mode]]", f"direction = {direction}",
                  f"freq_hz = {float(m.freq_hz)!r}", f"damping = {float(m.damping)!r}",
                  f"mass_kg = {float(m.mass_kg)!r}"]
        if m.shape:
            lines.append("shape = { " + ", ".join(f"{toml_string(n)} = {float(v)!r}"
                                                  for n, v in m.shape) + " }")
    return "\n".join(lines) + "\n"


@cache
def materials() -> dict[str, Cutting]:
    """The cited cutting coefficients of ``data/machining/materials.toml``, by name."""
    text = (resources.files("mechacell") / "data" / "machining" / "materials.toml").read_text()
    return {k: Cutting(**v) for k, v in tomllib.loads(text).items()}


def material(name: str) -> Cutting:
    table = materials()
    if name not in table:
        raise InputError(f"unknown material {name!r} (known: {', '.join(sorted(table))})")
    return table[name]


def load_process(path: str | Path) -> Process:
    """A process file as a :class:`Process`."""
    path = Path(path)
    p = _validated(_ProcessFile, _toml(path, "process file"), path)
    cutting = material(p.material) if p.material else Cutting(p.kt, p.kr, p.kte, p.kre)
    tool = Tool(p.teeth, p.diameter_mm * 1e-3,
                tuple(p.pitch_deg) if p.pitch_deg is not None else None)
    return Process(tool, cutting, p.immersion, p.milling, p.feed_per_tooth_mm * 1e-3,
                   name=path.stem)


def default_process(name: str) -> Process:
    """A packaged process file, ``data/machining/processes/<name>.toml``."""
    path = resources.files("mechacell") / "data" / "machining" / "processes" / f"{name}.toml"
    if not path.is_file():
        raise InputError(f"no packaged process {name!r}")
    with resources.as_file(path) as p:
        return load_process(p)
