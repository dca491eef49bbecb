"""The workpiece holder on one's own machine: a measured base in, what the holder does
there out.

The chain mirrors the spindle platform's (:mod:`mechacell.scenarios.spindle.machine`):
the modal fit of the base's FRF (a tap test on the table or fixture where the holder
stands, along the cut's normal) becomes the holder's base (:meth:`AWH.on_base`); the
stacks and amplifier are sized from the catalogue against the cut's tooth-passing
harmonics at a target containment (:mod:`.budget`); the rejection PID is tuned for the
sized holder on that base by the campaign's rules (:mod:`.tuning`); the budget is made
again on the tuned loop, and the lobes of the base alone, the held holder and the active
one say what it buys in depth of cut.

What a holder on a flexible base can do depends on what its sensors read. The thesis's
eddy sensors read the gap from base to platform: a loop on them holds the gap, and the
workpiece rides the base's modes; the lobes say so. ``sensing="absolute"`` reads the
platform in space, and the loop holds the workpiece against the base's motion with the
stroke that motion needs (the budget says how much).

The campaign's rules carry over to another stack and amplifier as the thesis set them
for its own (:func:`~.campaign.design_spec`).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ...devices.awh import AWH
from ...devices.awh.geometry import ACTUATORS
from ...devices.awh.params import awh_device_toml, load_awh_spec
from ...errors import DesignError, InputError
from ...modal import structure_from_fits
from ...notes import Note, note_kind
from ...piezo.catalog import list_catalog, load_actuator, load_amplifier
from ...sim.disturbances import Constant, Mix, RampIn, Sines
from ...sim.engine import simulate
from ..pipeline import MAX_USAGE, Candidate, DeviceDesign, Sizing
from ..pipeline.request import CutRequest
from ..pipeline.sizing import check_max_usage, closest_note, within_margin
from ..pipeline.stages import (
    KEPT,
    NONE_FITS_KEPT,
    amplified_notes,
    containment_grid,
    over_limit_notes,
)
from .budget import budget
from .campaign import AWHCampaign
from .chatter import awh_structures, base_motion_at, tool_point_maps, unstable_loops
from .spec import CampaignSpec, load_awh_campaign
from .tuning import containment_curve

log = logging.getLogger(__name__)

__all__ = ["HolderDesign", "design_on_machine", "size_awh", "candidate_awh", "PASSED_OVER"]

NO_AMPLIFIER = note_kind("sizing.no_amplifier",
                         "no catalogue amplifier covers {actuator}'s voltage range: left out")
#: a stack within the budget whose loop the campaign's rules cannot tune (``why``)
PASSED_OVER = note_kind("sizing.passed_over", "{actuator} fits the budget, but {why}: "
                        "passed over")
NONE_TUNABLE = note_kind("sizing.none_tunable", "no stack that fits the budget lets the "
                         "campaign's rules tune a loop")
WORKPIECE_MOVES = note_kind(
    "holder.workpiece_moves",
    render=lambda v: f"the {v['mass_kg']:.3g} kg workpiece moves with the platform: its "
                     "modes (stacks short-circuited) fall from "
                     + ", ".join(f"{f:.0f}" for f in v["bare_hz"]) + " Hz to "
                     + ", ".join(f"{f:.0f}" for f in v["loaded_hz"]) + " Hz")
WIDENED = note_kind(
    "holder.widened",
    "the workpiece is {footprint_mm:.4g} mm wide, the platform {side_mm:.4g} mm: the "
    "platform is made that wide (the plate scaled, its thickness kept: "
    "{platform_mass_kg:.3g} kg, the stacks on a {radius_mm:.4g} mm radius)")
SOONER = note_kind(
    "holder.chatters_sooner",
    "the active holder chatters sooner than the held one, at {chatter_hz:.0f} Hz: there "
    "the loop makes the most negative real part of the compliance the cut sees "
    "{active_nm_per_n:.3g} nm/N, against the held holder's {passive_nm_per_n:.3g} (the "
    "zeroth-order border is inversely proportional to it)")
BASE_AT_FEET = note_kind(
    "holder.base_at_feet",
    render=lambda v: "the base was measured at the three feet: at the tool point its modes "
                     "move (per unit at the hammer's foot) "
                     + ", ".join(f"{f:.4g} Hz {c:+.2f}" for f, c in v["modes"]))
NODE_NEAR = note_kind(
    "holder.node_near_tool",
    render=lambda v: "the base's mode(s) at "
                     + ", ".join(f"{f:.4g} Hz" for f in v["freqs_hz"])
                     + " rock the holder with their node near the tool point: the workpiece "
                       "tilts with them there but hardly moves along the cut's normal")
GAP_SENSING = note_kind(
    "holder.gap_sensing",
    "the sensors read the gap from base to platform: the loop holds the gap, and the "
    "workpiece rides the base's modes (sensing = absolute would hold it in space)")

def candidate_awh(awh: AWH, actuator: str, amplifier: str) -> AWH:
    """``awh`` with three other catalogue stacks and another amplifier (the platform,
    sensors and base kept). The amplifier must cover the stack's whole voltage range."""

    act, amp = load_actuator(actuator), load_amplifier(amplifier)
    if amp.v_min > act.voltage_min or amp.v_max < act.voltage_max:
        raise InputError(f"{amp.name} ({amp.v_min:g}..{amp.v_max:g} V) does not cover "
                         f"{act.name}'s {act.voltage_min:g}..{act.voltage_max:g} V")
    return awh.scaled(actuator=act, amplifier=amp, name=f"{act.name} + {amp.name}")


def size_awh(awh: AWH, spec: CampaignSpec, components, containment: float, *,
             mean_force_n: float = 0.0, point=(0.0, 0.0), actuators=None, amplifiers=None,
             max_usage: float = MAX_USAGE) -> Sizing:
    """Every catalogue stack and amplifier budgeted against the cut, and the pick.

    Parameters
    ----------
    awh
        The holder on its base (platform, sensors, base kept for every candidate).
    spec
        The campaign's rules.
    components
        ``(freq_hz, force_n)`` of the cut's normal force.
    containment
        The containment every sensed line is budgeted for.
    mean_force_n, point
        The cut's mean normal force [N] and the tool point [m].
    actuators, amplifiers
        Catalogue ids (default: all).
    max_usage
        The largest usage of any limit a chosen candidate may have.

    Returns
    -------
    Sizing
        Candidates by blocking force, smallest first; ``chosen`` the smallest stack
        within every limit (the most margin among its amplifiers) whose loop the
        campaign's rules can tune to their containment floor, or None with a note.
    """

    check_max_usage(max_usage)
    cat = list_catalog()
    acts = sorted(actuators or cat["actuator"],
                  key=lambda a: load_actuator(a).datasheet_blocking_force
                  or load_actuator(a).blocked_force)
    notes, cands, camps = [], [], {}
    for a in acts:
        fitted = False
        for p in amplifiers or cat["amplifier"]:
            try:
                dev = candidate_awh(awh, a, p)
            except InputError:
                continue
            fitted = True
            camps[a, p] = AWHCampaign.for_device(dev, spec)
            b = budget(camps[a, p], components, containment=containment,
                           mean_force_n=mean_force_n, point=point)
            cands.append(Candidate(a, p, dev.mass, b))
        if not fitted:
            notes.append(NO_AMPLIFIER(actuator=load_actuator(a).name))
    ok = within_margin(cands, max_usage)
    # the smallest stack first, its amplifiers by margin; a stack whose loop the
    # campaign's rules cannot make reach their containment floor is passed over (the
    # amplifier scales out of the normalised loop gain: one try per stack)
    ok.sort(key=lambda c: (acts.index(c.actuator), c.worst))
    chosen, failed = None, set()
    floor = spec.controller.rejection.min_containment
    for c in ok:
        if c.actuator in failed:
            continue
        camp = camps[c.actuator, c.amplifier]
        dev = camp.awh
        try:
            reached = camp.tuning.rejection_min_containment
        except DesignError as e:
            reached, why = -math.inf, str(e)
        else:
            why = (f"its rejection loop reaches {round(100 * reached)} % containment "
                   f"over the band, below the rules' {100 * floor:.0f} % (the platform's "
                   "first mode: "
                   f"{dev.scaled(base=()).natural_frequencies_hz()[0]:.0f} Hz)")
        if reached >= floor - 1e-3:
            growing = unstable_loops(camp)
            if not growing:
                chosen = c
                break
            why = _unstable_why(growing)
        failed.add(c.actuator)
        notes.append(PASSED_OVER(actuator=dev.actuator.name, why=why))
    if ok and chosen is None:
        notes.append(NONE_TUNABLE())
    elif not ok and cands:
        notes.append(closest_note(cands, max_usage))
    return Sizing(cands, chosen, max_usage, notes)


@dataclass(kw_only=True)
class HolderDesign(DeviceDesign):
    """The holder on a measured base: its sizing, loop, containment, budget and lobes;
    the cut's mean normal force [N] and the tool point on the platform [m]."""

    campaign: AWHCampaign
    controller: str = "rejection PID"
    mean_force_n: float = 0.0
    point: tuple[float, float] = (0.0, 0.0)
    title: ClassVar[str] = "the workpiece holder"
    measured: ClassVar[str] = "base"
    command: ClassVar[str] = "design awh"
    contained: ClassVar[str] = "sensed lines' motion (z pattern)"
    structure_role: ClassVar[str] = "its base: structure.toml, the modes along the holder's z"

    def device_rows(self, d: dict) -> list[tuple[str, str]]:
        awh = self.campaign.awh
        wp = awh.workpiece
        rows = [("device", awh.name),
                ("stacks / amplifier", f"3 × {awh.actuator.name} / {awh.amplifier.name}"),
                ("platform", f"{awh.platform_mass:.4g} kg, radius {awh.radius * 1e3:.4g} mm"
                 + ("" if awh.side is None else f", {awh.side * 1e3:.4g} mm square"))]
        if wp is not None:
            rows.append(("workpiece", f"{wp.mass:.4g} kg, "
                         + " × ".join(f"{v * 1e3:.4g}" for v in wp.size) + " mm"))
        return rows + [
            ("platform modes", ", ".join(f"{f:.4g} Hz" for f in d["platform_modes_hz"])),
            ("stroke", f"{d['stroke_um']:.4g} µm (held at half)"),
            ("sensors read", "the gap from base to platform" if awh.sensing == "relative"
             else "the platform in space"),
            ("base (from the fit)", ", ".join(
                f"{m.mass_kg:.4g} kg at {m.freq_hz:.4g} Hz"
                + (" (feet " + ", ".join(f"{p} {v:+.2f}" for p, v in m.shape) + ")"
                   if m.shape else "") for m in awh.base)),
            ("controller", self.controller)]

    def device_dict(self) -> dict:
        awh = self.campaign.awh
        return {"name": awh.name, "actuator": awh.actuator.name,
                  "amplifier": awh.amplifier.name, "platform_mass_kg": awh.platform_mass,
                  "moving_mass_kg": awh.mass,
                  "workpiece": None if awh.workpiece is None else awh.workpiece.as_dict(),
                  "side_mm": None if awh.side is None else awh.side * 1e3,
                  "radius_mm": awh.radius * 1e3, "stroke_um": awh.stroke * 1e6,
                  "sensing": awh.sensing,
                  "platform_modes_hz": [float(f) for f in
                                        awh.scaled(base=()).natural_frequencies_hz()],
                  "base": [{"freq_hz": m.freq_hz, "damping": m.damping,
                            "mass_kg": m.mass_kg, "feet": dict(zip(ACTUATORS, map(float, f),
                                                                   strict=True))}
                           for m, f in zip(awh.base, awh.base_feet().T, strict=True)]}

    def loop_dict(self) -> dict:
        tu = self.campaign.tuning
        rej = tu.rejection
        return {"kp": rej.kp, "ti_s": rej.ti, "td_s": rej.td, "n": rej.n,
                "peak_sensitivity": tu.rejection_peak_sensitivity,
                "min_containment_pct": 100 * tu.rejection_min_containment,
                "low_end_containment_pct": 100 * tu.rejection_low_end_containment,
                "lowpass": {"gain": tu.lowpass.gain,
                            "cutoff_hz": _finite(tu.lowpass.cutoff_hz)}}

    def cut_dict(self) -> dict:
        return {"mean_normal_force_n": self.mean_force_n,
                "tool_point_mm": [v * 1e3 for v in self.point]}

    def simulate(self, *, hysteresis: bool = True, creep: bool = True):
        """The designed holder through the campaign's protocol (positioned to half
        stroke, the rejection loop switched in) under the cut it was designed for: the
        normal force's mean and budgeted harmonics (in phase: a peak below the budget's
        worst case), spread over the lines, ramped in and out as the protocol's cut.

        Returns
        -------
        SimResult
            Its ``events`` are the limits the holder met.
        """

        camp, p = self.campaign, self.campaign.spec.protocol
        lines, _ = tool_point_maps(camp.awh, self.point)
        env = RampIn(p.disturbance_start_s, p.disturbance_rise_s, p.disturbance_stop_s)
        force = (Sines(tuple(x.freq_hz for x in self.budget.lines),
                       tuple(x.force_n for x in self.budget.lines))
                 + Constant(self.mean_force_n)) * env
        # the workpiece takes the reaction of the tool's normal force
        dist = Mix(tuple(force * Constant(-float(w)) for w in lines))
        mid = np.array([p.mid_stroke_um * 1e-6, 0.0, 0.0])
        home = np.array([p.home_um * 1e-6, 0.0, 0.0])
        refs = camp.references([(0.0, mid), (p.return_home_s, home)])
        return simulate(camp.awh.plant(hysteresis=hysteresis, creep=creep),
                        camp.controller(p.switch_times_s), p.duration_s,
                        disturbances=dist, references=refs, fs=camp.spec.fs_hz)

    def device_toml(self, comments=()) -> str:
        return awh_device_toml(self.campaign.awh.scaled(base=()), *self.device_ids,
                               comments=comments)


def _lobe_notes(gain, budget, depth_m: float, structures) -> list[Note]:
    """What the lobes leave out: the limits at the active border's depth, and why an
    active holder can chatter sooner than a held one."""
    out = gain.reach_notes(*budget.depth_at_limit(depth_m), "holder")
    act = gain.lobes["active"]
    if gain.gain("active") < 1:
        f0 = float(act.chatter_hz[int(np.nanargmin(act.critical_depth_m))])
        f = np.linspace(0.7 * f0, 1.3 * f0, 601)
        worst = {k: float(np.min(structures[k].frf(f)[:, 1, 1].real))
                 for k in ("active", "passive")}
        out.append(SOONER(chatter_hz=f0, active_nm_per_n=worst["active"] * 1e9,
                          passive_nm_per_n=worst["passive"] * 1e9))
    return out


def _workpiece_notes(awh: AWH, loaded: AWH) -> list[Note]:
    """What the workpiece does to the platform (``awh`` without it, ``loaded`` with it):
    its modes with and without it, and the platform made wider where the workpiece's
    footprint asks for it."""
    workpiece = loaded.workpiece

    def modes(a):
        return [float(f) for f in sorted(set(np.round(a.natural_frequencies_hz(), 6)))]

    out = [WORKPIECE_MOVES(mass_kg=workpiece.mass, bare_hz=modes(awh),
                           loaded_hz=modes(loaded))]
    if loaded.radius > awh.radius:
        out.append(WIDENED(footprint_mm=workpiece.footprint * 1e3, side_mm=awh.side * 1e3,
                           platform_mass_kg=loaded.platform_mass,
                           radius_mm=loaded.radius * 1e3))
    return out


def _unstable_why(growing: dict[str, float]) -> str:
    """Why a holder's loops, each tuned on its pattern, fail together."""
    sets = " and ".join(f"{k} set (a pole growing at {v:.3g}/s)" for k, v in growing.items())
    return (f"each line pattern's loop meets the rules, but the three together are "
            f"unstable on this base: the {sets}; the base's modes couple the patterns")


def _tilt_notes(awh: AWH, point) -> list[Note]:
    """Where the base was measured at the feet: how much of each mode's motion at the
    hammer's foot reaches the tool point, and the modes with their node near it."""
    if not any(m.shape for m in awh.base):
        return []

    at = base_motion_at(awh, point)
    out = [BASE_AT_FEET(modes=[(float(m.freq_hz), float(c))
                               for m, c in zip(awh.base, at, strict=True)])]
    quiet = [float(m.freq_hz) for m, c in zip(awh.base, at, strict=True) if abs(c) < 0.1]
    if quiet:
        out.append(NODE_NEAR(freqs_hz=quiet))
    return out


def _finite(v: float):
    return float(v) if math.isfinite(v) else None


def design_on_machine(fits, process, rpm: float, depth_m: float, *,
                          direction: str = "x", sensing: str | None = None, lobe_rpm=None,
                          method: str = "zoa", harmonics: int = 5, name: str = "",
                          keep_device: bool = False, target_containment: float = 0.3,
                          device=None, point=(0.0, 0.0), workpiece=None) -> HolderDesign:
    """The workpiece holder on the base the fits describe.

    Parameters
    ----------
    fits
        :class:`~mechacell.modal.ModalFit` of the base's direct FRF(s) where the holder
        stands.
    process
        The cut (:class:`~mechacell.machining.Process`).
    rpm, depth_m
        The spindle speed [rpm] and the axial depth [m] the budget is made for.
    direction
        The structure's axis that is the holder's z (the cut's normal).
    sensing
        ``relative`` (the thesis's eddy sensors) or ``absolute``; default the device
        file's.
    lobe_rpm
        Speeds of the lobes (default 0.5 to 1.5 times ``rpm``, 61 speeds).
    method
        ``zoa`` or ``sdm`` for the lobes.
    harmonics
        Tooth-passing harmonics budgeted.
    name
        The structure's name.
    keep_device
        Keep the device file's stacks and amplifier instead of sizing them.
    target_containment
        The containment the sizing budgets for (the thesis's holder reaches about 30 %
        over its band).
    device
        The device file (default: the thesis prototype's).
    point
        The tool point on the platform (x, y) [m].
    workpiece
        The :class:`~mechacell.devices.awh.workpiece.Workpiece` clamped on the platform
        (default none): its mass and inertia move with the platform, and a footprint
        wider than the platform gets a platform that wide.

    Returns
    -------
    HolderDesign
    """

    cut = CutRequest(process, rpm, depth_m, harmonics, lobe_rpm, method)
    structure = structure_from_fits(fits, name or "measured base")
    spec0 = load_awh_campaign()
    dev = AWH.from_file(device or spec0.device)
    notes = []
    if workpiece is not None:
        bare, dev = dev, dev.with_workpiece(workpiece)
        notes += _workpiece_notes(bare, dev)
    dev = dev.on_base(structure, direction, sensing=sensing)
    file_spec = load_awh_spec(device or spec0.device)
    ids = (file_spec.actuator, file_spec.amplifier)
    mean, comps = cut.force_harmonics()
    harm = [(c[0], c[2]) for c in comps]        # the normal force: the holder's z
    mean_n = abs(float(mean[1]))
    sizing = None
    if keep_device:
        notes.append(KEPT(parts="stacks and amplifier"))
    else:
        log.info("sizing the workpiece holder from the catalogue")
        sizing = size_awh(dev, spec0, harm, target_containment, mean_force_n=mean_n,
                          point=point)
        notes += sizing.notes
        if sizing.chosen is not None:
            c = sizing.chosen
            dev = candidate_awh(dev, c.actuator, c.amplifier)
            ids = (c.actuator, c.amplifier)
        else:
            notes.append(NONE_FITS_KEPT())
    camp = AWHCampaign.for_device(dev, spec0)
    try:
        _ = camp.tuning          # tuned here, so that a failure names the device
        growing = unstable_loops(camp)
        if growing:
            raise DesignError(_unstable_why(growing))
    except DesignError as e:
        why = "; ".join(n.text for n in notes if n.kind is PASSED_OVER)
        raise DesignError(f"the campaign's rules tune no loop for {dev.name} "
                          f"({dev.sensing} sensing): {e}" + (f" (and: {why})" if why else "")
                          ) from None
    b = budget(camp, harm, mean_force_n=mean_n, point=point)
    f_harm = np.array([f for f, _ in harm])
    freqs = containment_grid(structure, f_harm, 0.45 * camp.spec.fs_hz)
    curve = containment_curve(camp.awh, camp.tuning, freqs) / 100
    structures = awh_structures(camp, point)
    gain = cut.lobes(structures, "holder")
    notes += over_limit_notes(b, "holder", cut)
    notes += b.notes
    notes += amplified_notes(f_harm, b.containment, "sensed motion")
    notes += _lobe_notes(gain, b, cut.depth_m, structures)
    notes += _tilt_notes(camp.awh, point)
    if dev.sensing == "relative":
        notes.append(GAP_SENSING())
    return HolderDesign(fits=list(fits), structure=structure, campaign=camp,
                        freqs_hz=freqs, containment=curve, budget=b, gain=gain,
                        process=cut.process, rpm=cut.rpm, depth_m=cut.depth_m,
                        sizing=sizing, device_ids=ids, notes=notes, mean_force_n=mean_n,
                        point=tuple(float(v) for v in point))
