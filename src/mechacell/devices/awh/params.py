"""Parameter files of the workpiece holder (``data/devices/*.toml``), validated."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field

from ...errors import InputError
from ...io.files import toml_string
from ...piezo.catalog import load_spec
from ...schema import StrictModel

__all__ = ["AWHSpec", "load_awh_spec", "awh_device_toml"]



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
    #: the gap from base to platform (the thesis's eddy sensors) or the platform's
    #: travel in space
    sensing: Literal["relative", "absolute"] = "relative"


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


def awh_device_toml(awh, actuator: str, amplifier: str, comments=()) -> str:
    """A device file for ``awh`` (an :class:`~mechacell.devices.awh.AWH`) that
    ``AWH.from_file`` reads back to the same holder on a rigid base: ``actuator`` and
    ``amplifier`` are catalogue ids. A measured base lives in the structure file."""
    lines = [f"# {c}" for c in comments]
    lines += [f"name = {toml_string(awh.name)}", f"radius_mm = {awh.radius * 1e3!r}",
              f"actuator = {toml_string(actuator)}", f"amplifier = {toml_string(amplifier)}", "",
              "[platform]", f"mass_kg = {awh.mass!r}",
              f"inertia_x_kg_m2 = {awh.inertia_x!r}", f"inertia_y_kg_m2 = {awh.inertia_y!r}",
              f"damping_ratio = [{', '.join(repr(float(z)) for z in awh.damping_ratio)}]",
              "", "[full_scheme]", f"rod_stiffness_n_per_um = {awh.rod_stiffness / 1e6!r}",
              f"tip_mass_kg = {awh.tip_mass!r}",
              f"tip_damping_ratio = {awh.tip_damping_ratio!r}", "", "[sensor]",
              f"bandwidth_hz = {awh.sensor_bandwidth_hz!r}",
              f"noise_um = {awh.sensor_noise * 1e6!r}", f"sensing = {toml_string(awh.sensing)}"]
    return "\n".join(lines) + "\n"
