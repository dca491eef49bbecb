"""Which stack, amplifier and moving mass the spindle platform needs on a structure.

Where a tuned absorber would start, and why it cannot here: Den Hartog's passive optimum
for a mass ratio ``μ = ma / m1`` tunes the absorber to ``f1 / (1 + μ)`` with a damping
ratio ``sqrt(3μ / (8 (1 + μ)³))``, which needs an absorber stiffness ``ma (2π f1/(1+μ))²``.
The platform's stack stands in parallel with the flexures, so its stiffness is a floor
on the absorber's: a machine-tool mode of tens of hertz asks for a few tenths of a
newton per micrometre, a stack gives tens. The device is therefore an inertial actuator
working above its own resonance, and what sizes it is the budget: the moving mass, the
stack's stroke and force and the amplifier's voltage and current against the cut's
tooth-passing harmonics at the containment asked for (:mod:`.budget`).

The sizing lists every candidate (catalogue stack × amplifier × moving mass × flexure
stiffness) with its usage of each limit, and picks the lightest candidate whose every
usage stays below ``max_usage`` (80 % by default: a quarter of margin for what the
linear budget leaves out, hysteresis and the loop's own overshoot), the most margin
among equals.

The flexures stand in parallel with the stack, so they cannot make the absorber soft.
Stiffer flexures take stroke, the stack's free elongation shared as ``kp / (kp + kf)``;
softer ones hold the stack under less compression at its bias, ``Tem v_mid kf / (kp +
kf)``, and a bare stack (no casing preload) must not go into tension. The stack's
dynamic force is mostly the flexures' own reaction to its elongation, though, so over
the range measured (a tenth of the stack's stiffness to all of it) the tension's usage
rises with ``kf`` as the stroke's does: the budget alone drives the flexures to the
softest tried, and what bounds them from below (guiding the mass across the axis, its
weight, the flexures' own strength) is not in the model. So the flexures are the device
file's unless ``flexures`` lists others to try.

The stack's stroke is taken over the voltage range both the stack and the amplifier
reach (from 0 V up: the platform's stacks are driven unipolar, as the thesis's).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace

from ...devices.spindle import SpindleAxis
from ...errors import InputError
from ...notes import note_kind
from ...piezo.catalog import list_catalog, load_actuator, load_amplifier
from ...piezo.linear import LinearStack
from ..pipeline import MAX_USAGE, Candidate, Sizing
from ..pipeline.sizing import PAIR_LEFT_OUT, check_max_usage, closest_note, within_margin
from .budget import budget

__all__ = ["SpindleSizing", "den_hartog", "candidate_axis", "size_spindle", "MASSES_KG",
           "INERTIAL"]

#: moving masses tried [kg] (the thesis's 1.109 kg among them, from the device file)
MASSES_KG = (0.25, 0.5, 1.0, 2.0)


def den_hartog(primary_mass: float, primary_hz: float, mass_ratio: float) -> dict:
    """The passive optimum of a tuned absorber on an undamped primary.

    Den Hartog's damping ratio is the absorber's damping over ``2 ma ω1`` (the critical
    damping of the absorber mass at the *primary's* frequency):
    ``c = 2 ma ω1 sqrt(3μ / (8 (1+μ)³))``; over the absorber's own critical damping
    ``2 sqrt(ka ma)`` it is ``(1 + μ)`` times that.

    Returns
    -------
    dict
        ``absorber_mass_kg``, ``tuned_hz``, ``stiffness_n_per_m``, ``damping_n_s_per_m``,
        ``damping_ratio`` (the absorber's own), ``peak_amplification`` (the fixed points'
        height ``sqrt(1 + 2/μ)`` over the static deflection), ``mass_ratio``.
    """
    if not (mass_ratio > 0 and math.isfinite(mass_ratio)):
        raise InputError(f"the mass ratio must be a finite number > 0, got {mass_ratio!r}")
    ma = mass_ratio * primary_mass
    f = primary_hz / (1 + mass_ratio)
    zeta_dh = math.sqrt(3 * mass_ratio / (8 * (1 + mass_ratio) ** 3))
    return {"mass_ratio": mass_ratio, "absorber_mass_kg": ma, "tuned_hz": f,
            "stiffness_n_per_m": ma * (2 * math.pi * f) ** 2,
            "damping_n_s_per_m": 2 * ma * 2 * math.pi * primary_hz * zeta_dh,
            "damping_ratio": zeta_dh * (1 + mass_ratio),
            "peak_amplification": math.sqrt(1 + 2 / mass_ratio)}


def candidate_axis(base: SpindleAxis, actuator: str, amplifier: str,
                   mass_kg: float, flexure_stiffness: float | None = None) -> SpindleAxis:
    """``base`` with another catalogue stack, amplifier, moving mass and (if given)
    flexure stiffness [N/m] (damping, sensors and primary kept)."""
    act, amp = load_actuator(actuator), load_amplifier(amplifier)
    lo = max(0.0, act.voltage_min, amp.v_min)
    hi = min(act.voltage_max, amp.v_max)
    if hi <= lo:
        raise InputError(f"{amp.name} cannot drive {act.name} (its {amp.v_min:g}..{amp.v_max:g} "
                         f"V meets none of {act.voltage_min:g}..{act.voltage_max:g} V)")
    # the stack's own d33 over the range this pair reaches
    stack = LinearStack(act.linear.stiffness, act.linear.d33, act.linear.capacitance)
    kf = base.flexure_stiffness if flexure_stiffness is None else float(flexure_stiffness)
    return replace(base, actuator=act, stack=stack, voltage_min=lo, voltage_max=hi,
                   amplifier=amp, absorber_mass=float(mass_kg), flexure_stiffness=kf,
                   name=f"{act.name} + {amp.name}, {mass_kg:g} kg, {kf / 1e6:.3g} N/µm "
                        "flexures")


#: why the device is an inertial actuator, not a tuned absorber (Den Hartog's optimum
#: against the softest stack)
INERTIAL = note_kind(
    "sizing.inertial",
    "a passive absorber of {absorber_mass_kg:.3g} kg tuned to {tuned_hz:.3g} Hz needs "
    "{stiffness_n_per_um:.3g} N/µm; the stacks alone are stiffer by a factor of "
    "{ratio:.0f} or more: the device works as an inertial actuator, sized by its budget")


@dataclass
class SpindleSizing(Sizing):
    """The platform's sizing, with Den Hartog's passive optimum for its primary (where a
    tuned absorber would start: :func:`den_hartog`)."""

    passive_optimum: dict | None = None

    def as_dict(self) -> dict:
        return {"passive_optimum": self.passive_optimum, **super().as_dict()}


def size_spindle(base: SpindleAxis, components, containment: float, *,
                 actuators=None, amplifiers=None, masses=MASSES_KG, flexures=None,
                 max_usage: float = MAX_USAGE, dt: float | None = None) -> SpindleSizing:
    """Every candidate's budget against ``components`` at ``containment``, and the pick.

    Parameters
    ----------
    base
        The device on its primary (flexures, sensors, primary kept for every candidate).
    components
        ``(freq_hz, force_n)`` of the disturbance.
    containment
        Fraction of the primary's motion to take away.
    actuators, amplifiers
        Catalogue ids (default: every stack and amplifier of the catalogue that can
        drive it unipolar up to at most 200 V, the platform's class).
    masses
        Moving masses [kg].
    flexures
        Flexure stiffnesses to try [N/m] (default: the base's alone).
    max_usage
        The largest usage of any limit a chosen candidate may have.
    dt
        The controller's sample period [s] (budgets the held command's steps).

    Returns
    -------
    SpindleSizing
        The candidates lightest first; ``chosen`` the lightest within every limit (the
        most margin among equals), or None with a note naming the binding limit.
    """
    check_max_usage(max_usage)
    cat = list_catalog()
    acts = actuators or [a for a in cat["actuator"] if load_actuator(a).voltage_max <= 200]
    amps = amplifiers or [a for a in cat["amplifier"] if load_amplifier(a).v_max <= 200]
    f1 = math.sqrt(base.primary_stiffness / base.primary_mass) / (2 * math.pi)
    opt = den_hartog(base.primary_mass, f1, base.absorber_mass / base.primary_mass)
    softest = min(load_actuator(a).linear.stiffness for a in acts)
    notes = [INERTIAL(absorber_mass_kg=opt["absorber_mass_kg"], tuned_hz=opt["tuned_hz"],
                      stiffness_n_per_um=opt["stiffness_n_per_m"] / 1e6,
                      ratio=softest / opt["stiffness_n_per_m"])]
    kfs = sorted(float(k) for k in (flexures or (base.flexure_stiffness,)))
    if not all(math.isfinite(k) and k > 0 for k in kfs):
        raise InputError(f"flexure stiffnesses must be finite numbers > 0, got {list(flexures)!r}")
    cands = []
    for m, a, p, kf in itertools.product(sorted(masses), acts, amps, kfs):
        try:
            ax = candidate_axis(base, a, p, m, kf)
        except InputError as e:        # the pair's voltage ranges: once per pair
            note = PAIR_LEFT_OUT(why=str(e))
            if note not in notes:
                notes.append(note)
            continue
        cands.append(Candidate(a, p, m, budget(ax, components, containment, dt), kf))
    ok = within_margin(cands, max_usage)
    chosen = min(ok, key=lambda c: (c.mass_kg, c.worst)) if ok else None
    if chosen is None and cands:
        notes.append(closest_note(cands, max_usage))
    return SpindleSizing(cands, chosen, max_usage, notes, passive_optimum=opt)
