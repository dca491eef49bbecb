"""Digital twins of the spindle platform's two test benches (thesis Chapter 5).

A twin is the platform axis (``SpindleAxis``) on the bench's structure, driven through
the SVR150/3 with its measured low-pass (output resistance) and 60 mA current limit into
the stack, read by the eddy sensor (0.3 µm resolution) through the dSPACE's 12-bit ADC,
commanded through its 16-bit DAC, under the external stack's sinusoidal force. The
controllers are the thesis's P and PD on the sensor voltage (V/V), around mid-stroke.

Calibration (``python -m mechacell.scenarios.spindle.bench``) fits, in this order, the
amplifier's resistance to the monitor columns of Tables 7 and 9, each axis's damping
and force per volt to its table's open-loop column, and, for the high-frequency bench
(stiffness not given), its resonance too and the stiffness to one closed-loop row.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from pydantic import Field

from ...errors import InputError
from ...io.thesis import thesis_data
from ...piezo.catalog import load_spec
from ...schema import StrictModel
from ...sim.plant import ADC_12BIT, Sensor
from .model import OUTPUTS, SpindleAxis

__all__ = ["BenchSpec", "BenchAxis", "load_benches", "thesis_bench_data", "BENCHES", "AXES"]

BENCHES = ("low", "high")
AXES = ("x", "y")



class _Amp(StrictModel):
    output_resistance_ohm: float = Field(gt=0)


class _Sensor(StrictModel):
    gain_v_per_um: float = Field(gt=0)
    resolution_um: float = Field(ge=0)
    bandwidth_hz: float = Field(gt=0)


class _Mode(StrictModel):
    """A further mode of a bench's structure at the mounting point: its own resonance
    (without the device) and its modal stiffness as a multiple of the first mode's."""

    resonance_hz: float = Field(gt=0)
    stiffness_ratio: float = Field(gt=0)
    damping_ratio: float = Field(gt=0, lt=1)


class _Axis(StrictModel):
    stiffness_n_per_um: float = Field(gt=0)
    resonance_hz: float = Field(gt=0)
    damping_ratio: float = Field(gt=0, lt=1)
    disturbance_n_per_v: float = Field(gt=0)
    coupling_n_per_v: float | None = Field(None, gt=0)
    p_kp: float = Field(gt=0)
    pd_kp: float | None = Field(None, gt=0)
    pd_kd: float | None = Field(None, ge=0)
    second_mode: _Mode | None = None


class _Bench(StrictModel):
    x: _Axis
    y: _Axis


class BenchSpec(StrictModel):
    device: str
    duration_s: float = Field(gt=0)
    analysis_window_s: tuple[float, float]
    amplifier: _Amp
    sensor: _Sensor
    low: _Bench
    high: _Bench


def load_benches(ref: str | Path = "spindle_benches") -> BenchSpec:
    spec, _ = load_spec("device", ref, BenchSpec)
    return spec


def thesis_bench_data() -> dict:
    """Tables 6-11 as ``data/thesis/spindle_benches.toml`` records them."""
    return thesis_data("spindle_benches")


@dataclass(frozen=True)
class BenchAxis:
    """One axis of one bench: the platform on the bench structure, and its controllers."""

    bench: str
    axis_name: str
    axis: SpindleAxis
    sensor_gain: float          # V/m
    sensor_resolution: float    # m
    sensor_bandwidth_hz: float
    disturbance_gain: float     # N per volt on the external stack
    gains: dict                 # controller -> (kp, kd) on sensor volts
    coupling_gain: float | None = None   # N per volt on the other axis's stack

    @classmethod
    def build(cls, bench: str, axis_name: str, spec: BenchSpec | None = None,
              device: SpindleAxis | None = None) -> BenchAxis:
        if bench not in BENCHES:
            raise InputError(f"bench must be one of {', '.join(BENCHES)}, got {bench!r}")
        if axis_name not in AXES:
            raise InputError(f"axis must be one of {', '.join(AXES)}, got {axis_name!r}")
        spec = spec or load_benches()
        a = getattr(getattr(spec, bench), axis_name)
        dev = device or SpindleAxis.from_file(spec.device)
        dev = replace(dev, amplifier=replace(
            dev.amplifier, output_resistance=spec.amplifier.output_resistance_ohm))
        k1 = a.stiffness_n_per_um * 1e6
        # the resonance is measured with the device mounted: its mass moves along
        m1 = k1 / (2 * math.pi * a.resonance_hz) ** 2 - dev.absorber_mass
        if m1 <= 0:
            raise InputError(f"bench {bench}.{axis_name}: stiffness {a.stiffness_n_per_um} "
                             f"N/um is too low for a {a.resonance_hz} Hz resonance with the "
                             f"device's {dev.absorber_mass} kg")
        extra = ()
        if a.second_mode is not None:
            m = a.second_mode
            k2 = m.stiffness_ratio * k1
            extra = ((k2 / (2 * math.pi * m.resonance_hz) ** 2, k2, m.damping_ratio),)
        gains = {"p": (a.p_kp, 0.0)}
        if a.pd_kp is not None:
            gains["pd"] = (a.pd_kp, a.pd_kd or 0.0)
        return cls(bench, axis_name, dev.with_primary(m1, k1, a.damping_ratio, extra),
                   spec.sensor.gain_v_per_um * 1e6, spec.sensor.resolution_um * 1e-6,
                   spec.sensor.bandwidth_hz, a.disturbance_n_per_v, gains,
                   a.coupling_n_per_v)

    def sensor(self) -> Sensor:
        return Sensor(output=OUTPUTS.index("x1"), gain=self.sensor_gain,
                      resolution=self.sensor_resolution,
                      bandwidth_hz=self.sensor_bandwidth_hz, adc=ADC_12BIT, name="eddy")

    def plant(self, *, hysteresis: bool = True):
        """The twin's sampled plant: the amplifier charges the stack's "loaded"
        capacitance (the stack's plus what the electromechanical coupling adds) through
        R0 with its current limit, and the stage follows its output (the lumped load the
        benches' gains were calibrated on; the twins' eddy loops are far slower than the
        load's corner)."""
        return self.axis.plant("active", hysteresis=hysteresis, creep=hysteresis,
                               current_limit=True, lumped_load=True,
                               sensors=[self.sensor()])

    def open_loop(self, freqs_hz, volts, gain: float | None = None) -> np.ndarray:
        """Open-loop (device passive) amplitude [m] per component under ``gain`` newtons
        per volt (the external stack's by default): the structure is linear, so the
        frequency response gives it exactly."""
        f = np.atleast_1d(np.asarray(freqs_hz, dtype=float))
        v = np.broadcast_to(np.asarray(volts, dtype=float), f.shape)
        g = self.disturbance_gain if gain is None else gain
        return np.abs(self.axis.force_response(f, "passive")) * g * v

    def source_voltage(self, freqs_hz, volts, t) -> np.ndarray:
        """The other axis's stack voltage when its amplifier is commanded ``volts`` at
        ``freqs_hz`` about mid-stroke (the coupling tests' source): the same SVR150/3
        low-pass and current limit, into the same loaded stack."""
        ax = self.axis
        amp = ax.amplifier
        mid = ax.mid_voltage
        cmd = mid + sum(v * np.sin(2 * np.pi * f * t) for f, v in zip(freqs_hz, volts,
                                                                      strict=True))
        dt = float(t[1] - t[0])
        out = amp.run((cmd - amp.offset) / amp.gain, dt, ax.loaded_capacitance, v0=mid)
        return out.v_out - mid
