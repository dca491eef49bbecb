"""Parameter files of the workpiece holder (``data/devices/*.toml``), validated."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field

from ...errors import InputError
from ...io.files import toml_text
from ...piezo.catalog import load_spec
from ...schema import StrictModel

__all__ = ["AWHSpec", "load_awh_spec", "awh_device_toml"]



class _Platform(StrictModel):
    mass_kg: float = Field(gt=0)
    inertia_x_kg_m2: float = Field(gt=0)
    inertia_y_kg_m2: float = Field(gt=0)
    damping_ratio: tuple[float, float, float]
    #: the square plate's side (what a workpiece's footprint is checked against)
    side_mm: float | None = Field(None, gt=0)


class _Workpiece(StrictModel):
    mass_kg: float = Field(gt=0)
    #: along the platform's x and y, and its height
    size_mm: tuple[float, float, float]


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
    #: the workpiece the holder was designed for (added to the platform's mass and
    #: inertia when the file is read)
    workpiece: _Workpiece | None = None


def load_awh_spec(ref: str | Path = "awh") -> AWHSpec:
    """A device file by catalog id (``awh``) or path, validated."""
    spec, source = load_spec("device", ref, AWHSpec)
    for i, z in enumerate(spec.platform.damping_ratio):
        if not 0 <= z < 5:
            raise InputError(f"device file {source}: platform.damping_ratio[{i}] must be in "
                             f"[0, 5), got {z}")
    if spec.workpiece is not None and not all(v > 0 for v in spec.workpiece.size_mm):
        raise InputError(f"device file {source}: workpiece.size_mm must be three positive "
                         f"lengths, got {list(spec.workpiece.size_mm)}")
    return spec


def awh_device_toml(awh, actuator: str, amplifier: str, comments=()) -> str:
    """A device file for ``awh`` (an :class:`~mechacell.devices.awh.AWH`) that
    ``AWH.from_file`` reads back to the same holder on a rigid base: ``actuator`` and
    ``amplifier`` are catalogue ids. A measured base lives in the structure file; the
    workpiece, if any, in its own section (the platform's numbers are the platform's
    own)."""
    wp = awh.workpiece
    ix = awh.inertia_x - (wp.inertia_x if wp else 0.0)
    iy = awh.inertia_y - (wp.inertia_y if wp else 0.0)
    platform = {"mass_kg": float(awh.platform_mass), "inertia_x_kg_m2": float(ix),
                "inertia_y_kg_m2": float(iy),
                "damping_ratio": [float(z) for z in awh.damping_ratio]}
    if awh.side is not None:
        platform["side_mm"] = float(awh.side * 1e3)
    data = {"name": str(awh.name), "radius_mm": float(awh.radius * 1e3),
            "actuator": str(actuator), "amplifier": str(amplifier), "platform": platform}
    if wp is not None:
        data["workpiece"] = {"mass_kg": float(wp.mass),
                             "size_mm": [float(v * 1e3) for v in wp.size]}
    data["full_scheme"] = {"rod_stiffness_n_per_um": float(awh.rod_stiffness / 1e6),
                           "tip_mass_kg": float(awh.tip_mass),
                           "tip_damping_ratio": float(awh.tip_damping_ratio)}
    data["sensor"] = {"bandwidth_hz": float(awh.sensor_bandwidth_hz),
                      "noise_um": float(awh.sensor_noise * 1e6), "sensing": str(awh.sensing)}
    return toml_text(data, comments)
