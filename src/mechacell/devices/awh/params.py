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
    lines = [f"# {c}" for c in comments]
    lines += [f"name = {toml_string(awh.name)}", f"radius_mm = {awh.radius * 1e3!r}",
              f"actuator = {toml_string(actuator)}", f"amplifier = {toml_string(amplifier)}", "",
              "[platform]", f"mass_kg = {awh.platform_mass!r}",
              f"inertia_x_kg_m2 = {ix!r}", f"inertia_y_kg_m2 = {iy!r}",
              f"damping_ratio = [{', '.join(repr(float(z)) for z in awh.damping_ratio)}]"]
    if awh.side is not None:
        lines.append(f"side_mm = {awh.side * 1e3!r}")
    if wp is not None:
        lines += ["", "[workpiece]", f"mass_kg = {wp.mass!r}",
                  f"size_mm = [{', '.join(repr(v * 1e3) for v in wp.size)}]"]
    lines += ["", "[full_scheme]", f"rod_stiffness_n_per_um = {awh.rod_stiffness / 1e6!r}",
              f"tip_mass_kg = {awh.tip_mass!r}",
              f"tip_damping_ratio = {awh.tip_damping_ratio!r}", "", "[sensor]",
              f"bandwidth_hz = {awh.sensor_bandwidth_hz!r}",
              f"noise_um = {awh.sensor_noise * 1e6!r}", f"sensing = {toml_string(awh.sensing)}"]
    return "\n".join(lines) + "\n"
