"""What the spindle platform must deliver against a disturbance: stroke, voltage,
current and stack force, per disturbance harmonic and in total.

The budget is the linear device (``SpindleAxis.statespace("active")``, the amplifier's
R0 and the stack's charge dynamics included) asked to bring the primary's motion at each
frequency down to ``1 − containment`` of what the primary alone would do under the same
force. That fixes the stack voltage at each frequency,
``v = ((1 − κ) x1_primary − G_x1,F F) / G_x1,v``, and with it the elongation, the stack
force, the voltage at the terminals and the amplifier current ``(v_stack − v_pea)/R0``.
Harmonics add in the worst case (their peaks can meet), so the totals are sums of
amplitudes, each set against its limit:

- stroke: ``2 Σ|e|`` against the elongation the used voltage range gives against the
  flexures (``SpindleAxis.stroke``);
- voltage: ``Σ|v|`` against half the used range (a sine about its middle);
- current: ``Σ|i|`` against the amplifier's peak current;
- current_rms (where the amplifier has a continuous rating): ``sqrt(Σ|i|²/2)`` against it;
- current_step (with the controller's sample period ``dt``): the command is held for a
  sample and steps at the next, and the amplifier charges the stack through R0, so a
  step of ``Δv`` asks ``Δv/R0`` at once; the largest step of the harmonics,
  ``Σ|v| 2 sin(ω dt/2)``, against ``R0 × peak current`` (where the amplifier model's
  current limit cuts in, :mod:`mechacell.piezo.amplifier_kernel`);
- force: ``Σ|f_pea|`` against the stack's blocking force;
- tension: the same ``Σ|f_pea|`` against the compression the stack sits under at the
  operating point, its own preload (a casing's prestress, none for a bare stack) plus
  what the flexures push back with at the mid-range bias, ``Tem v_mid k_f / (k_p + k_f)``
  (:attr:`~mechacell.devices.spindle.SpindleAxis.bias_compression`): a stack must not
  go into tension, and the softer the flexures, the less they hold it.

With a designed loop, the steps the accelerometers' noise puts on the command through
it are added (``noise_step_v``). What the budget leaves out: start-up transients and
hysteresis; hence the sizing's margin.

A usage above 1 is a limit the device will hit; the simulation's limit events say where.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...devices.spindle import SpindleAxis
from ...devices.spindle.model import response, responses
from ...errors import InputError

__all__ = ["Budget", "BudgetLine", "budget"]

LIMITS = ("stroke", "voltage", "current", "current_rms", "current_step", "force",
          "tension")


@dataclass(frozen=True)
class BudgetLine:
    """One disturbance harmonic: frequency [Hz], force [N] and the amplitudes the device
    needs there: elongation [m], stack voltage [V], current [A], stack force [N], and the
    largest change of the held command from one sample to the next [V]."""

    freq_hz: float
    force_n: float
    elongation_m: float
    voltage_v: float
    current_a: float
    stack_force_n: float
    step_v: float = 0.0


@dataclass
class Budget:
    """The lines, the limits they are set against, and the usage of each limit."""

    lines: list[BudgetLine]
    containment: np.ndarray
    limits: dict[str, float]
    notes: list[str] = field(default_factory=list)
    noise_step_v: float = 0.0

    @property
    def usage(self) -> dict[str, float]:
        """Fraction of each limit the disturbance takes (worst case: amplitudes add)."""
        force = sum(x.stack_force_n for x in self.lines)
        need = {"stroke": 2 * sum(x.elongation_m for x in self.lines),
                "voltage": sum(x.voltage_v for x in self.lines),
                "current": sum(x.current_a for x in self.lines),
                "current_rms": float(np.sqrt(sum(x.current_a ** 2 for x in self.lines) / 2)),
                "current_step": sum(x.step_v for x in self.lines) + self.noise_step_v,
                "force": force, "tension": force}
        return {k: need[k] / self.limits[k] for k in LIMITS if self.limits.get(k)}

    @property
    def exceeded(self) -> list[str]:
        return [k for k, u in self.usage.items() if u > 1.0]

    def depth_at_limit(self, depth_m: float) -> tuple[float, str]:
        """The depth of cut [m] at which the first limit is reached, and that limit,
        for a budget made at ``depth_m``: the cut's force grows with the depth, and so
        does every need (a linear estimate: the noise's steps, which do not grow, and
        a mean force's offset, which eats the room, make it a little optimistic)."""
        use = self.usage
        limit = max(use, key=use.get)
        return (depth_m / use[limit] if use[limit] > 0 else float("inf")), limit

    def as_dict(self) -> dict:
        return {"containment_pct": (100 * self.containment).tolist(),
                "lines": [{"freq_hz": x.freq_hz, "force_n": x.force_n,
                           "elongation_um": x.elongation_m * 1e6, "voltage_v": x.voltage_v,
                           "current_ma": x.current_a * 1e3,
                           "stack_force_n": x.stack_force_n, "step_v": x.step_v}
                          for x in self.lines],
                "limits": {"stroke_um": self.limits["stroke"] * 1e6,
                           "voltage_v": self.limits["voltage"],
                           "current_ma": self.limits["current"] * 1e3,
                           "current_rms_ma": None if self.limits.get("current_rms") is None
                           else self.limits["current_rms"] * 1e3,
                           "current_step_v": self.limits.get("current_step"),
                           "force_n": self.limits["force"],
                           "tension_n": self.limits.get("tension")},
                "noise_step_v": self.noise_step_v,
                "usage_pct": {k: 100 * u for k, u in self.usage.items()},
                "exceeded": self.exceeded, "notes": list(self.notes)}


def budget(axis: SpindleAxis, components, containment, dt: float | None = None, *,
           noise_step_v: float = 0.0) -> Budget:
    """The device's budget against a disturbance.

    Parameters
    ----------
    axis
        The device on its primary.
    components
        ``(freq_hz, force_n)`` amplitudes of the disturbance on the primary.
    containment
        Fraction κ of the primary's motion the device is to take away, in (0, 1]: one
        for every component, or one per component (what a designed loop reaches at
        each frequency; a value at or below 0 is budgeted as 0, the primary moving as it
        would without the device).
    dt
        The controller's sample period [s]; None leaves the held command's steps out.
    noise_step_v
        The command's sample-to-sample change [V] that sensor noise adds round a
        designed loop (:func:`~mechacell.scenarios.spindle.machine.noise_step_v`), added
        to the harmonics' steps.

    Returns
    -------
    Budget
    """
    comps = [(float(f), float(a)) for f, a in components]
    if not comps:
        raise InputError("the disturbance has no component")
    kappa = np.asarray(containment, dtype=float)
    if kappa.ndim == 0:
        if not (np.isfinite(kappa) and 0.0 < kappa <= 1.0):
            raise InputError(f"containment must be in (0, 1], got {containment!r}")
        kappa = np.full(len(comps), float(kappa))
    elif kappa.shape != (len(comps),):
        raise InputError(f"{kappa.size} containments for {len(comps)} components")
    if not np.all(np.isfinite(kappa) & (kappa <= 1.0)):
        raise InputError(f"containments must be finite and at most 1, got {kappa.tolist()}")
    kappa = np.clip(kappa, 0.0, 1.0)
    for f, a in comps:
        if not (np.isfinite(f) and f > 0 and np.isfinite(a) and a >= 0):
            raise InputError(f"a disturbance component needs a frequency > 0 and a force "
                             f">= 0, got ({f!r} Hz, {a!r} N)")
    freqs = np.array([f for f, _ in comps])
    force = np.array([a for _, a in comps])
    active = axis.statespace("active")
    prim = response(axis.statespace("primary"), freqs, "x1", "f_ext")
    by_force, by_v = responses(active, freqs, "f_ext"), responses(active, freqs, "v")
    v = ((1 - kappa) * prim - by_force["x1"]) * force / by_v["x1"]

    def phasor(out):
        return by_force[out] * force + by_v[out] * v

    # the current through R0 is the source voltage less the terminal voltage, over R0
    current = (np.abs(phasor("v_stack") - phasor("v_pea")) / axis.r0 if axis.r0 > 0
               else np.zeros(freqs.size))
    e, f_pea = np.abs(phasor("e")), np.abs(phasor("f_pea"))
    step = (np.abs(v) * 2 * np.abs(np.sin(np.pi * freqs * dt)) if dt
            else np.zeros(freqs.size))
    lines = [BudgetLine(f, a, float(e[k]), float(abs(v[k])), float(current[k]),
                        float(f_pea[k]), float(step[k])) for k, (f, a) in enumerate(comps)]
    blocked = axis.actuator.datasheet_blocking_force or axis.tem * (
        axis.voltage_max - axis.voltage_min)
    limits = {"stroke": axis.stroke, "voltage": (axis.voltage_max - axis.voltage_min) / 2,
              "current": axis.amplifier.peak_current, "force": blocked,
              "current_step": axis.r0 * axis.amplifier.peak_current if dt else None,
              "current_rms": axis.amplifier.mean_current,
              "tension": (axis.actuator.prestress or 0.0) + axis.bias_compression}
    notes = []
    if axis.r0 <= 0:
        notes.append("the amplifier has no output resistance: the current is not budgeted")
    return Budget(lines, kappa, limits, notes, float(noise_step_v))
