"""The machining files: processes and materials (the structure file is
:mod:`mechacell.structures.files`).

Process file::

    material = "al7075-t6"      # data/machining/materials.toml, or kt/kr/kte/kre [N/m², N/m]
    teeth = 2
    diameter_mm = 20.0
    pitch_deg = [170, 190]      # optional, unequal pitch
    immersion = 0.5             # ae / D in (0, 1]
    milling = "down"            # or "up"
    feed_per_tooth_mm = 0.1
    overlap = 1.0               # optional: 1 regeneration, 0 none (mode coupling alone)
"""

from __future__ import annotations

import tomllib
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator

from ..errors import InputError
from ..schema import StrictModel, load_toml_file
from .process import Cutting, Process, Tool

__all__ = ["load_process", "materials", "material", "default_process"]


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
    overlap: float = Field(1.0, ge=0.0, le=1.0)

    @model_validator(mode="after")
    def _coefficients(self):
        if (self.material is None) == (self.kt is None):
            raise ValueError("give a material name or kt and kr, not both or neither")
        if self.kt is not None and self.kr is None:
            raise ValueError("kr is missing")
        return self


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
    p = load_toml_file(path, "process file", _ProcessFile)
    cutting = material(p.material) if p.material else Cutting(p.kt, p.kr, p.kte, p.kre)
    tool = Tool(p.teeth, p.diameter_mm * 1e-3,
                tuple(p.pitch_deg) if p.pitch_deg is not None else None)
    return Process(tool, cutting, p.immersion, p.milling, p.feed_per_tooth_mm * 1e-3,
                   p.overlap, name=path.stem)


def default_process(name: str) -> Process:
    """A packaged process file, ``data/machining/processes/<name>.toml``."""
    path = resources.files("mechacell") / "data" / "machining" / "processes" / f"{name}.toml"
    if not path.is_file():
        raise InputError(f"no packaged process {name!r}")
    with resources.as_file(path) as p:
        return load_process(p)
