"""Parameter file of the spindle platform (``data/devices/spindle.toml``), validated."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, model_validator

from ...io.files import toml_string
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
    lines = [f"# {c}" for c in comments]
    lines += [f"name = {toml_string(axis.name)}", f"actuator = {toml_string(actuator)}",
              f"amplifier = {toml_string(amplifier)}", "", "[pea]",
              f"voltage_used = [{axis.voltage_min!r}, {axis.voltage_max!r}]",
              f"stroke_um = {stroke_um!r}", "", "[absorber]",
              f"mass_kg = {axis.absorber_mass!r}",
              f"flexure_stiffness_n_per_um = {kf!r}",
              f"flexure_stiffness_fem_n_per_um = {kf!r}",
              f"damping_ratio = {axis.absorber_damping_ratio!r}", "", "[primary]",
              f"mass_kg = {axis.primary_mass!r}",
              f"stiffness_n_per_um = {axis.primary_stiffness / 1e6!r}",
              f"damping_ratio = {axis.primary_damping_ratio!r}", "", "[coupling]",
              f"ratio = {axis.coupling_ratio!r}", "", "[sensors]",
              f"accelerometer_bandwidth_hz = {axis.accel_bandwidth_hz!r}",
              f"accelerometer_noise_m_s2 = {axis.accel_noise!r}"]
    return "\n".join(lines) + "\n"
