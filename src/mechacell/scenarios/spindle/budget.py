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

import numpy as np

from ...devices.spindle import SpindleAxis
from ...devices.spindle.model import response, responses
from ...errors import InputError
from ...notes import note_kind
from ..pipeline import Budget, BudgetLine

__all__ = ["budget"]

#: the amplifier has no output resistance, so the current is not budgeted
NO_R0 = note_kind("budget.no_r0",
                  "the amplifier has no output resistance: the current is not budgeted")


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
    notes = [NO_R0()] if axis.r0 <= 0 else []
    return Budget(lines, kappa, limits, notes, float(noise_step_v))
