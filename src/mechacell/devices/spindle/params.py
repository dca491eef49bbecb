"""Parameter file of the spindle platform (``data/devices/spindle.toml``), validated."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, model_validator

from ...io.files import toml_text
from ...piezo.catalog import load_spec
from ...schema import StrictModel

__all__ = ["SpindleSpec", "load_spindle_spec", "device_toml"]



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


def device_toml(axis, actuator: str, amplifier: str, comments=()) -> str:
    """A device file for ``axis`` (a :class:`SpindleAxis`) that ``SpindleAxis.from_file``
    reads back to the same axis: ``actuator`` and ``amplifier`` are catalogue ids. The
    primary written is the axis's first mode; further modes live in the structure file
    (``--structure``)."""
    stroke_um = axis.stack.d33 * (axis.voltage_max - axis.voltage_min) * 1e6
    kf = axis.flexure_stiffness / 1e6
    data = {"name": str(axis.name), "actuator": str(actuator), "amplifier": str(amplifier),
            "pea": {"voltage_used": [float(axis.voltage_min), float(axis.voltage_max)],
                    "stroke_um": float(stroke_um)},
            "absorber": {"mass_kg": float(axis.absorber_mass),
                         "flexure_stiffness_n_per_um": float(kf),
                         "flexure_stiffness_fem_n_per_um": float(kf),
                         "damping_ratio": float(axis.absorber_damping_ratio)},
            "primary": {"mass_kg": float(axis.primary_mass),
                        "stiffness_n_per_um": float(axis.primary_stiffness / 1e6),
                        "damping_ratio": float(axis.primary_damping_ratio)},
            "coupling": {"ratio": float(axis.coupling_ratio)},
            "sensors": {"accelerometer_bandwidth_hz": float(axis.accel_bandwidth_hz),
                        "accelerometer_noise_m_s2": float(axis.accel_noise)}}
    return toml_text(data, comments)
