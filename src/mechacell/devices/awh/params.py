"""Parameter files of the workpiece holder (``data/devices/*.toml``), validated."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field

from ...errors import InputError
from ...piezo.catalog import load_spec
from ...schema import StrictModel

__all__ = ["AWHSpec", "load_awh_spec"]



class _Platform(StrictModel):
    mass_kg: float = Field(gt=0)
    inertia_x_kg_m2: float = Field(gt=0)
    inertia_y_kg_m2: float = Field(gt=0)
    damping_ratio: tuple[float, float, float]


class _FullScheme(StrictModel):
    rod_stiffness_n_per_um: float = Field(gt=0)
    tip_mass_kg: float = Field(gt=0)
    tip_damping_ratio: float = Field(ge=0)


class _Sensor(StrictModel):
    bandwidth_hz: float = Field(gt=0)
    noise_um: float = Field(0.0, ge=0)


class AWHSpec(StrictModel):
    name: str
    radius_mm: float = Field(gt=0)
    actuator: str
    amplifier: str
    platform: _Platform
    full_scheme: _FullScheme
    sensor: _Sensor


def load_awh_spec(ref: str | Path = "awh") -> AWHSpec:
    """A device file by catalog id (``awh``) or path, validated."""
    spec, source = load_spec("device", ref, AWHSpec)
    for i, z in enumerate(spec.platform.damping_ratio):
        if not 0 <= z < 5:
            raise InputError(f"device file {source}: platform.damping_ratio[{i}] must be in "
                             f"[0, 5), got {z}")
    return spec
