"""Steady-state hysteresis loops of a catalog actuator at several frequencies."""

from __future__ import annotations

import numpy as np

from ..errors import InputError, require_positive
from .catalog import Actuator

__all__ = ["steady_loop", "loop_metrics", "MIN_STROKE_SHARE"]

#: a loop whose stroke is below this share of the quasi-static stroke is refused: it is
#: then the rate term's lag ellipse, not hysteresis, and its gap over stroke means nothing
MIN_STROKE_SHARE = 0.25


def steady_loop(actuator: Actuator, amplitude: float, freq: float, *, offset: float | None = None,
                samples_per_cycle: int = 400, settle_cycles: int = 4) -> dict:
    """One steady cycle of ``v = offset + amplitude sin(2 pi f t)`` through the actuator.

    ``offset`` defaults to ``amplitude`` (the stack driven from 0 V up, as the thesis
    drives it). Returns ``{"freq_hz", "v", "x", "x_linear"}`` with x in metres.
    """
    amplitude = require_positive("amplitude", amplitude)
    freq = require_positive("frequency", freq)
    offset = amplitude if offset is None else offset
    lo, hi = offset - amplitude, offset + amplitude
    if lo < actuator.voltage_min - 1e-9 or hi > actuator.voltage_max + 1e-9:
        raise InputError(f"voltage {lo:g}..{hi:g} V is outside {actuator.name}'s range "
                         f"{actuator.voltage_min:g}..{actuator.voltage_max:g} V")
    dt = 1.0 / (freq * samples_per_cycle)
    n = samples_per_cycle * (settle_cycles + 1) + 1
    t = np.arange(n) * dt
    # start from rest at 0 V and ramp to the offset so the loop has a physical history
    v = offset + amplitude * np.sin(2 * np.pi * freq * t - np.pi / 2)
    x = actuator.free_displacement(v, dt)
    last = slice(n - samples_per_cycle - 1, n)
    stroke, linear = float(np.ptp(x[last])), actuator.linear.d33 * 2 * amplitude
    if not stroke >= MIN_STROKE_SHARE * linear:
        raise InputError(f"at {freq:g} Hz {actuator.name}'s model strokes "
                         f"{stroke * 1e6:.3g} µm, under {100 * MIN_STROKE_SHARE:g} % of its "
                         f"quasi-static {linear * 1e6:.3g} µm: the model's rate term has "
                         "filtered the drive out and a hysteresis figure would mean nothing; "
                         "use a lower frequency")
    return {"freq_hz": freq, "v": v[last], "x": x[last],
            "x_linear": actuator.linear.d33 * v[last]}


def loop_metrics(loop: dict) -> dict:
    """Stroke (peak to peak) and the widest gap between the branches, in µm."""
    v, x = loop["v"], loop["x"]
    stroke = float(np.ptp(x))
    i_top = int(np.argmax(v))
    up, down = (v[: i_top + 1], x[: i_top + 1]), (v[i_top:][::-1], x[i_top:][::-1])
    grid = np.linspace(v.min(), v.max(), 200)[1:-1]
    order_up = np.argsort(up[0])
    order_dn = np.argsort(down[0])
    gap = np.abs(np.interp(grid, up[0][order_up], up[1][order_up])
                 - np.interp(grid, down[0][order_dn], down[1][order_dn]))
    return {"stroke_um": stroke * 1e6, "max_gap_um": float(gap.max()) * 1e6,
            "hysteresis_pct": 100.0 * float(gap.max()) / stroke if stroke else 0.0}
