"""Parameter file of the spindle platform (``data/devices/spindle.toml``), validated."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, model_validator

from ...piezo.catalog import load_spec
from ...schema import StrictModel

__all__ = ["SpindleSpec", "load_spindle_spec"]



class _Pea(StrictModel):
    voltage_used: tuple[float, float]
    stroke_um: float = Field(gt=0)

    @model_validator(mode="after")
    def _range(self):
        if not self.voltage_used[0] < self.voltage_used[1]:
            raise ValueError(f"voltage_used must be [low, high] with low < high, got "
                             f"{list(self.voltage_used)}")
        return self


class _Absorber(StrictModel):
    mass_kg: float = Field(gt=0)
    flexure_stiffness_n_per_um: float = Field(gt=0)
    flexure_stiffness_fem_n_per_um: float = Field(gt=0)
    damping_ratio: float = Field(ge=0, lt=1)


class _Primary(StrictModel):
    mass_kg: float = Field(gt=0)
    stiffness_n_per_um: float = Field(gt=0)
    damping_ratio: float = Field(ge=0, lt=1)


class _Coupling(StrictModel):
    ratio: float = Field(ge=0, lt=1)


class _Sensors(StrictModel):
    accelerometer_bandwidth_hz: float = Field(gt=0)
    accelerometer_noise_m_s2: float = Field(ge=0)


class SpindleSpec(StrictModel):
    name: str
    actuator: str
    amplifier: str
    pea: _Pea
    absorber: _Absorber
    primary: _Primary
    coupling: _Coupling
    sensors: _Sensors


def load_spindle_spec(ref: str | Path = "spindle") -> SpindleSpec:
    """A device file by catalog id (``spindle``) or path, validated."""
    spec, _ = load_spec("device", ref, SpindleSpec)
    return spec
