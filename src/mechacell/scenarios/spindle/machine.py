"""The spindle platform on one's own machine: a measured tool point in, what the device
does there out.

The chain: the modal fit of the tool point's FRF (``mechacell.modal``) becomes the
primary the device sits on (:meth:`SpindleAxis.on_structure`); the feedback loop is
redesigned for it by the campaign's rules; its linear containment is read per
frequency; the budget sets the cutting force's tooth-passing harmonics against the
device's stroke, voltage, current and stack force at the containment the loop reaches
there; and the stability lobes of the tool point with the device absent, passive and
active say what it buys in depth of cut.

Before the loop is designed, the device is sized (:mod:`.sizing`): every catalogue stack,
amplifier and moving mass budgeted against the cut at a target containment, the lightest
within 80 % of every limit taken (``keep_device`` keeps the device file's instead). The
loop is then designed for the chosen device, and the budget is made again at the
containment that loop reaches at each harmonic: that is the budget the report shows.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ...devices.spindle.params import device_toml, load_spindle_spec
from ...errors import InputError
from ...modal import structure_from_fits
from ..pipeline import DeviceDesign
from ..pipeline.request import CutRequest
from ..pipeline.stages import (
    KEPT,
    NONE_FITS_KEPT,
    amplified_notes,
    containment_grid,
    over_limit_notes,
)
from .budget import budget
from .campaign import SpindleCampaign
from .chatter import SPINDLE_CONTROLLERS, spindle_structures
from .design import containment_curve, sampled_plant, to_dict
from .sizing import candidate_axis, size_spindle

log = logging.getLogger(__name__)

__all__ = ["SpindleDesign", "design_on_machine", "linear_containment", "noise_step_v"]

#: a Gaussian's peak in one second of 10 kHz samples: exceeded about once in 16,000
NOISE_PEAK_SIGMAS = 4.0


def linear_containment(camp: SpindleCampaign, controller: str, freqs_hz) -> np.ndarray:
    """The designed loop's containment [fraction] of the primary's motion at
    ``freqs_hz`` (linear, sampled loop, against the primary alone)."""

    k, measured = camp.loop_controller(controller)
    return containment_curve(camp.axis_for(controller), k, camp.dt, freqs_hz, measured)


def noise_step_v(camp: SpindleCampaign, controller: str, samples: int = 20000) -> float:
    """The largest sample-to-sample change of the stack command that the accelerometers'
    noise alone puts there [V] (``NOISE_PEAK_SIGMAS`` standard deviations).

    White noise of standard deviation σ on each accelerometer sample goes round the
    closed loop, ``u = C (y + n)`` with ``y = P u``: the command is ``(1 − C P)⁻¹ C n``, its
    change per sample ``(1 − z⁻¹)`` of that, whose standard deviation is σ times the root
    sum of squares of that system's impulse response (the loop's own amplification of the
    noise included: a light primary under a stiff loop can turn millivolts of sensor noise
    into volt steps)."""
    import control


    sigma = camp.axis.accel_noise
    if sigma == 0:
        return 0.0
    k, measured = camp.loop_controller(controller)
    plant = sampled_plant(camp.axis_for(controller), camp.dt, measured)[1:, 0]  # v -> y
    loop = control.feedback(k, plant, sign=+1)
    a, b, c, d = (np.atleast_2d(np.asarray(x, dtype=float))
                  for x in (loop.A, loop.B, loop.C, loop.D))
    if np.max(np.abs(np.linalg.eigvals(a))) >= 1.0:
        return float("inf")
    total = 0.0
    for j in range(b.shape[1]):
        h = np.empty(samples)
        h[0] = d[0, j]
        x = b[:, j].copy()
        for n in range(1, samples):
            h[n] = c[0] @ x
            x = a @ x
        dh = np.diff(np.concatenate([[0.0], h]))
        total += float(np.sum(dh * dh))
    return NOISE_PEAK_SIGMAS * sigma * float(np.sqrt(total))


@dataclass(kw_only=True)
class SpindleDesign(DeviceDesign):
    """The spindle platform on a measured tool point: its sizing, loop, containment,
    budget and lobes."""

    campaign: SpindleCampaign
    title: ClassVar[str] = "the spindle platform"
    measured: ClassVar[str] = "tool point"
    command: ClassVar[str] = "design spindle"
    contained: ClassVar[str] = "primary's motion"
    structure_role: ClassVar[str] = (
        "its primary is the first mode; all modes: structure.toml, the structure the "
        "lobes are drawn on")

    def device_rows(self, dev: dict) -> list[tuple[str, str]]:
        return [("device", dev["name"]),
                ("stack / amplifier", f"{dev['actuator']} / {dev['amplifier']}"),
                ("moving mass", f"{dev['absorber_mass_kg']:.4g} kg"),
                ("flexures", f"{dev['flexure_stiffness_n_per_um']:.4g} N/µm"),
                ("absorber resonance", f"{dev['absorber_resonance_hz']:.4g} Hz"),
                ("primary (from the fit)", f"{dev['primary_mass_kg']:.4g} kg at "
                 f"{dev['primary_freq_hz']:.4g} Hz"),
                ("controller", self.controller)]

    def device_toml(self, comments=()) -> str:
        return device_toml(self.campaign.axis, *self.device_ids, comments=comments)

    def device_dict(self) -> dict:
        ax = self.campaign.axis
        return {"name": ax.name, "actuator": ax.actuator.name,
                "amplifier": ax.amplifier.name, "absorber_mass_kg": ax.absorber_mass,
                "flexure_stiffness_n_per_um": ax.flexure_stiffness / 1e6,
                "absorber_resonance_hz": ax.absorber_resonance_hz,
                "primary_mass_kg": ax.primary_mass,
                "primary_freq_hz": float(np.sqrt(ax.primary_stiffness
                                                 / ax.primary_mass) / 2 / np.pi)}

    def loop_dict(self) -> dict:
        return to_dict(self.campaign.design(self.controller))


def design_on_machine(fits, process, rpm: float, depth_m: float, *,
                      controller: str = "pd", direction: str = "x", lobe_rpm=None,
                      method: str = "zoa", harmonics: int = 5, name: str = "",
                      keep_device: bool = False, target_containment: float = 0.5,
                      device=None, flexures=None) -> SpindleDesign:
    """The spindle platform on the tool point the fits describe.

    Parameters
    ----------
    fits
        :class:`~mechacell.modal.ModalFit` of the tool point's direct FRFs.
    process
        The cut (:class:`~mechacell.machining.Process`).
    rpm, depth_m
        The spindle speed [rpm] and the axial depth [m] the budget is made for.
    controller
        ``pd``, ``p`` or ``cascade``.
    direction
        The device's axis in the structure.
    lobe_rpm
        Speeds of the lobes (default: 0.5 to 1.5 times ``rpm``, 61 speeds).
    method
        ``zoa`` or ``sdm`` for the lobes.
    harmonics
        Tooth-passing harmonics budgeted.
    name
        The structure's name.
    keep_device
        Keep the device file's stack, amplifier and mass instead of sizing them.
    target_containment
        The containment the sizing budgets for.
    device
        The device file (default: the campaign's, the thesis prototype).
    flexures
        Flexure stiffnesses the sizing tries [N/m] (default: the device file's).

    Returns
    -------
    SpindleDesign
    """

    cut = CutRequest(process, rpm, depth_m, harmonics, lobe_rpm, method)
    if controller not in SPINDLE_CONTROLLERS:
        raise InputError(f"controller must be one of {', '.join(SPINDLE_CONTROLLERS)}, "
                         f"got {controller!r}", parameter="controller")

    structure = structure_from_fits(fits, name or "measured tool point")
    camp = SpindleCampaign.on_structure(structure, direction, device=device)
    spec = load_spindle_spec(device or camp.spec.device)
    ids = (spec.actuator, spec.amplifier)
    _, comps = cut.force_harmonics()
    k = 1 if direction == "x" else 2
    harm = [(c[0], c[k]) for c in comps]
    sizing = None
    notes = []
    if keep_device:
        notes.append(KEPT(parts="stack, amplifier and moving mass"))
    else:
        log.info("sizing the spindle platform from the catalogue")
        sizing = size_spindle(camp.axis, harm, target_containment, dt=camp.dt,
                              flexures=flexures)
        notes += sizing.notes
        if sizing.chosen is not None:
            c = sizing.chosen
            camp = SpindleCampaign(candidate_axis(camp.axis, c.actuator, c.amplifier,
                                                  c.mass_kg, c.flexure_stiffness),
                                   camp.spec)
            ids = (c.actuator, c.amplifier)
        else:
            notes.append(NONE_FITS_KEPT())
    f_harm = np.array([f for f, _ in harm])
    kappa = linear_containment(camp, controller, f_harm)
    b = budget(camp.axis, harm, np.clip(kappa, 0.0, 1.0), camp.dt,
               noise_step_v=noise_step_v(camp, controller))
    freqs = containment_grid(structure, f_harm, 5000.0)
    curve = linear_containment(camp, controller, freqs)
    gain = cut.lobes(spindle_structures((controller,), camp), "device")
    notes += over_limit_notes(b, "device", cut)
    notes += gain.reach_notes(*b.depth_at_limit(cut.depth_m), "device")
    notes += amplified_notes(f_harm, kappa, "primary's motion")
    return SpindleDesign(fits=list(fits), structure=structure, campaign=camp,
                         controller=controller, freqs_hz=freqs, containment=curve, budget=b,
                         gain=gain, process=cut.process, rpm=cut.rpm, depth_m=cut.depth_m,
                         sizing=sizing, device_ids=ids, notes=notes)
