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
from dataclasses import dataclass, field

import numpy as np

from ...errors import InputError
from .budget import Budget, budget
from .campaign import SpindleCampaign

log = logging.getLogger(__name__)

__all__ = ["MachineDesign", "design_on_machine", "linear_containment", "noise_step_v"]

#: a Gaussian's peak in one second of 10 kHz samples: exceeded about once in 16,000
NOISE_PEAK_SIGMAS = 4.0


def linear_containment(camp: SpindleCampaign, controller: str, freqs_hz) -> np.ndarray:
    """The designed loop's containment [fraction] of the primary's motion at
    ``freqs_hz`` (linear, sampled loop, against the primary alone)."""
    from .design import containment_curve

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

    from .design import _sampled_plant

    sigma = camp.axis.accel_noise
    if sigma == 0:
        return 0.0
    k, measured = camp.loop_controller(controller)
    plant = _sampled_plant(camp.axis_for(controller), camp.dt, measured)[1:, 0]  # v -> y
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


@dataclass
class MachineDesign:
    """The device on a measured tool point: its loop, containment, budget and lobes."""

    fits: list
    structure: object
    campaign: SpindleCampaign
    controller: str
    freqs_hz: np.ndarray
    containment: np.ndarray
    budget: Budget
    gain: object
    process: object
    rpm: float
    depth_m: float
    sizing: object = None
    device_ids: tuple[str, str] = ("", "")
    notes: list[str] = field(default_factory=list)
    title = "the spindle platform"
    measured = "tool point"
    command = "design spindle"
    contained = "primary's motion"
    structure_role = ("its primary is the first mode; all modes: structure.toml, the "
                      "structure the lobes are drawn on")

    def device_rows(self, dev: dict) -> list[tuple[str, str]]:
        """The device's table on the page, quantity and value, from ``as_dict()``'s
        ``device``."""
        return [("device", dev["name"]),
                ("stack / amplifier", f"{dev['actuator']} / {dev['amplifier']}"),
                ("moving mass", f"{dev['absorber_mass_kg']:.4g} kg"),
                ("flexures", f"{dev['flexure_stiffness_n_per_um']:.4g} N/µm"),
                ("absorber resonance", f"{dev['absorber_resonance_hz']:.4g} Hz"),
                ("primary (from the fit)", f"{dev['primary_mass_kg']:.4g} kg at "
                 f"{dev['primary_freq_hz']:.4g} Hz"),
                ("controller", self.controller)]

    def device_toml(self, comments=()) -> str:
        from ...devices.spindle.params import device_toml

        return device_toml(self.campaign.axis, *self.device_ids, comments=comments)

    def as_dict(self) -> dict:
        from ..design_record import design_dict
        from .design import to_dict

        ax = self.campaign.axis
        device = {"name": ax.name, "actuator": ax.actuator.name,
                  "amplifier": ax.amplifier.name, "absorber_mass_kg": ax.absorber_mass,
                  "flexure_stiffness_n_per_um": ax.flexure_stiffness / 1e6,
                  "absorber_resonance_hz": ax.absorber_resonance_hz,
                  "primary_mass_kg": ax.primary_mass,
                  "primary_freq_hz": float(np.sqrt(ax.primary_stiffness
                                                   / ax.primary_mass) / 2 / np.pi)}
        return design_dict(self, device, to_dict(self.campaign.design(self.controller)))


def design_on_machine(fits, process, rpm: float, depth_m: float, *,
                      controller: str = "pd", direction: str = "x", lobe_rpm=None,
                      method: str = "zoa", harmonics: int = 5, name: str = "",
                      keep_device: bool = False, target_containment: float = 0.5,
                      device=None, flexures=None) -> MachineDesign:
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
    MachineDesign
    """
    from ...machining.gain import device_gain
    from ...machining.process import static_force_harmonics
    from ...modal import structure_from_fits
    from .chatter import SPINDLE_CONTROLLERS, spindle_structures

    if controller not in SPINDLE_CONTROLLERS:
        raise InputError(f"controller must be one of {', '.join(SPINDLE_CONTROLLERS)}, "
                         f"got {controller!r}", parameter="controller")
    from ...devices.spindle.params import load_spindle_spec
    from .sizing import candidate_axis, size_spindle

    structure = structure_from_fits(fits, name or "measured tool point")
    camp = SpindleCampaign.on_structure(structure, direction, device=device)
    spec = load_spindle_spec(device or camp.spec.device)
    ids = (spec.actuator, spec.amplifier)
    _, comps = static_force_harmonics(process, rpm, depth_m, harmonics)
    k = 1 if direction == "x" else 2
    harm = [(c[0], c[k]) for c in comps]
    sizing = None
    notes = []
    if keep_device:
        notes.append("the stack, amplifier and moving mass are the device file's (kept)")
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
            notes.append("no catalogue candidate fits: the device file's is kept")
    f_harm = np.array([f for f, _ in harm])
    kappa = linear_containment(camp, controller, f_harm)
    b = budget(camp.axis, harm, np.clip(kappa, 0.0, 1.0), camp.dt,
               noise_step_v=noise_step_v(camp, controller))
    freqs = np.geomspace(max(5.0, 0.2 * min(m.freq_hz for m in structure.modes)),
                         min(5000.0, 3 * f_harm.max()), 200)
    curve = linear_containment(camp, controller, freqs)
    speeds = (np.linspace(0.5 * rpm, 1.5 * rpm, 61) if lobe_rpm is None
              else np.asarray(lobe_rpm, dtype=float))
    log.info(f"lobes at {speeds.size} speeds ({method}): the device absent, passive and "
             "active")
    gain = device_gain(spindle_structures((controller,), camp), process, speeds, method)
    notes += [f"the device must deliver {u:.0f} % of its {k} at {rpm:g} rpm and "
              f"{depth_m * 1e3:g} mm: it will hit that limit" for k, u in
              ((k, 100 * u) for k, u in b.usage.items()) if u > 100]
    notes += gain.reach_notes(*b.depth_at_limit(depth_m), "device")
    low = [f"{f:g} Hz" for f, c in zip(f_harm, kappa, strict=True) if c < 0]
    if low:
        notes.append("the loop amplifies the primary's motion at " + ", ".join(low))
    return MachineDesign(list(fits), structure, camp, controller, freqs, curve, b, gain,
                         process, float(rpm), float(depth_m), sizing, ids, notes)
