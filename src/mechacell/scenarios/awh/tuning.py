"""Tuning of the workpiece holder's two PID sets (thesis §4.3.2).

The three loops are identical SISO PIDs on the collocated sensors. With equal stacks the
columns of T are orthogonal, so identical decentralised loops decouple exactly into the
platform's modes: a command pattern along ``z`` (all lines equal) or a tilt only excites
that mode. Each design therefore looks at the *modal* loops, one per DOF, and must suit
all of them.

* **Tracking set**: the plant is quasi-static far below its first mode (> 2 kHz), so
  a PI with set-point weight ``b = 0`` gives a first-order step response: with ``kappa =
  Kp G0`` the closed loop from set point to output is ``1 / (tau s + 1)`` with
  ``tau = Ti (1 + kappa) / kappa``. The file sets the bandwidth ``1 / (2 pi tau)`` and
  ``kappa``; the phase margin of every modal loop is checked against the file's floor.
* **Rejection set**: a PID with an integrator ("an integrator is employed to maintain
  the set point", §4.3.2), its corner ``1 / (2 pi Ti)`` at or above the band's low end,
  that maximises the containment ``1 - |S|`` at the low end of the band (a milling
  force's fundamental) while holding at least the file's floor everywhere in the band on
  every mode, subject to a peak sensitivity ``Ms`` and closed-loop stability, on the
  plant with the hysteresis replaced by a fitted low-pass (the thesis's approach). Where
  the floor cannot be held the search maximises the worst containment instead, and the
  tuning reports what it reached.

All loops are evaluated in discrete time at the controller rate, with the law the
compiled PID runs (:meth:`~mechacell.control.blocks.PIDParams.frequency_response`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import differential_evolution

from ...control.blocks import PIDParams
from ...devices.awh import AWH
from ...devices.awh.geometry import DOFS
from ...devices.awh.model import SENSED_OUTPUT
from ...eigen import roots_inside_unit_circle
from ...errors import DesignError, InputError
from ...piezo.amplifier import LowPass, fit_lowpass
from ...sim.analysis import margins
from .spec import CampaignSpec

__all__ = ["hysteresis_lowpass", "modal_plant", "Tuning", "tune", "containment_curve"]


def hysteresis_lowpass(awh: AWH, amplitude_v: float, band_hz, *, fs: float = 40_000.0,
                       seed: int = 0) -> LowPass:
    """First-order low-pass (gain and corner) fitted to the stacks' Bouc-Wen response to
    a multisine over ``band_hz`` of ``amplitude_v`` peak about mid-voltage."""
    bw = awh.actuator.hysteresis
    if bw is None:
        return LowPass(cutoff_hz=math.inf)
    dt = 1.0 / fs
    mid = 0.5 * (awh.actuator.voltage_min + awh.actuator.voltage_max)
    freqs = np.geomspace(band_hz[0], band_hz[1], 8)
    rng = np.random.default_rng(seed)
    t = np.arange(int(0.2 * fs)) * dt
    ac = sum(np.sin(2 * np.pi * f * t + p) for f, p in zip(
        freqs, rng.uniform(0, 2 * np.pi, freqs.size), strict=True))
    ac *= amplitude_v / np.max(np.abs(ac))
    # reach mid-voltage on the rising branch first, as the positioning phase does
    _, state = bw.run(np.linspace(awh.actuator.voltage_min, mid, 2000), dt)
    y, _ = bw.run(mid + ac, dt, state)
    keep = t >= 0.05
    lp, _ = fit_lowpass(ac[keep], y[keep] - y[keep].mean(), dt, fit_gain=True,
                        cutoff_range=(10.0, 1e5))
    return lp


def pattern_plant(awh: AWH, dof: str):
    """DAC command on the DOF's line pattern to the sensed quantity along it.

    On a rigid base with the gap sensed it is the 1-DOF stage (:meth:`AWH.modal_stage`).
    On a base the SISO plant is the MIMO plant projected on the pattern ``w``,
    ``wᵀ G w`` (the other lines' loops open, the campaign's decentralised rule). A base
    that translates moves every line alike, so it couples to the ``z`` pattern alone and
    the patterns stay decoupled; a base mode that tilts under the feet couples to every
    pattern its shape has a share of."""
    import control


    if not awh.base and awh.sensing == "relative":
        return awh.modal_stage(dof).statespace()[0, 0]
    if dof not in DOFS:
        raise InputError(f"dof must be one of {', '.join(DOFS)}, got {dof!r}")
    w = awh.t[:, DOFS.index(dof)]
    w = w / np.linalg.norm(w)
    sys = awh.statespace()
    first = SENSED_OUTPUT[awh.sensing]
    a, b = np.asarray(sys.A), np.asarray(sys.B)[:, :3] @ w * awh.amplifier.gain
    c = w @ np.asarray(sys.C)[first:first + 3]
    d = w @ np.asarray(sys.D)[first:first + 3, :3] @ w * awh.amplifier.gain
    # the pattern's own states (its charge pattern, its DOF and the base modes with a
    # share of it) span a subspace A leaves invariant where no base mode couples it to
    # another pattern: the other patterns' states are dropped, so that the
    # loop's polynomial stays of the stage's order and its roots accurate
    n = 3 + len(awh.base)
    nq = a.shape[0] - 2 * n                       # states: charges, positions, velocities
    share = awh.base_plane()[DOFS.index(dof)]
    coords = [DOFS.index(dof)] + [3 + k for k, v in enumerate(share) if abs(v) > 1e-12]
    eye = np.eye(a.shape[0])
    cols = ([np.r_[w, np.zeros(a.shape[0] - 3)]] if nq else []) + [
        eye[start + k] for start in (nq, nq + n) for k in coords]
    p = np.column_stack(cols)
    ar = p.T @ a @ p
    if np.linalg.norm(a @ p - p @ ar) > 1e-9 * np.linalg.norm(a):
        return control.ss(a, b[:, None], c[None, :], [[d]])
    return control.ss(ar, p.T @ b[:, None], (c @ p)[None, :], [[d]])


def modal_plant(awh: AWH, dof: str, lowpass: LowPass | None = None):
    """Continuous SISO plant from a DAC command [V] on a mode's pattern to the sensed
    quantity along it [m]: amplifier gain, hysteresis low-pass, stage (on its base),
    sensor."""
    import control

    chain = pattern_plant(awh, dof) * control.tf(
        [1.0], [1 / (2 * math.pi * awh.sensor_bandwidth_hz), 1.0])
    if lowpass is not None:
        if math.isfinite(lowpass.cutoff_hz):
            chain = chain * control.tf([lowpass.gain], [1 / (2 * math.pi * lowpass.cutoff_hz),
                                                         1.0])
        else:
            chain = chain * lowpass.gain
    return control.ss(chain)


@dataclass(frozen=True)
class Tuning:
    """Both PID sets, the low-pass the rejection set was tuned on, and its figures."""

    tracking: PIDParams
    rejection: PIDParams
    lowpass: LowPass
    tracking_phase_margin_deg: dict
    rejection_peak_sensitivity: dict
    fs: float
    #: the rejection set's containment on the low-pass model: worst over the band and
    #: the modes, and at the band's low end (worst mode)
    rejection_min_containment: float
    rejection_low_end_containment: float


class _Loop:
    """A modal plant sampled at the controller rate, ready for fast frequency sweeps."""

    def __init__(self, plant, h: float, freqs_hz):
        import control

        self.h = h
        self.freqs = np.asarray(freqs_hz, dtype=float)
        self.z = np.exp(2j * np.pi * self.freqs * h)
        self.pd = control.sample_system(plant, h, method="zoh")
        self.g = np.squeeze(control.frequency_response(
            self.pd, 2 * np.pi * self.freqs).complex)
        tf = control.ss2tf(self.pd)
        self.num = np.atleast_1d(np.squeeze(tf.num[0][0]))
        self.den = np.atleast_1d(np.squeeze(tf.den[0][0]))

    def sensitivity(self, pid: PIDParams) -> np.ndarray:
        return 1.0 / (1.0 + pid.response_at(self.z, self.h) * self.g)

    def stable(self, pid: PIDParams) -> bool:
        nc, dc = pid.polynomials(self.h)
        return roots_inside_unit_circle(np.polyadd(np.convolve(dc, self.den),
                                                   np.convolve(nc, self.num)))


#: how far below the file's bandwidth the tracking set may go (halving) to keep its
#: phase margin: positioning may be slower, never less damped
TRACKING_HALVINGS = 5


def _tracking(awh, spec: CampaignSpec, plants, h) -> tuple[PIDParams, dict]:
    """The tracking PI at the file's bandwidth; where a modal loop's phase margin falls
    short (a base mode near the bandwidth breaks the quasi-static plant the rule
    assumes), at half of it, and so on ``TRACKING_HALVINGS`` times."""
    import control


    tr = spec.controller.tracking
    lo, hi = spec.controller.command_limits_v
    g0 = float(np.real(np.squeeze(plants["z"].dcgain())))
    kappa = tr.proportional_ratio
    if kappa == 0:
        raise InputError("proportional_ratio must be > 0 (the ISA form needs Kp)")
    sampled = {dof: control.sample_system(p, h, method="zoh") for dof, p in plants.items()}
    for k in range(TRACKING_HALVINGS + 1):
        tau = 1.0 / (2 * math.pi * tr.bandwidth_hz / 2**k)
        pid = PIDParams(kp=kappa / g0, ti=tau * kappa / (1 + kappa), b=tr.b, c=tr.c,
                        u_min=lo, u_max=hi)
        pm = {dof: margins(pid.transfer_function(h) * p)["phase_margin_deg"]
              for dof, p in sampled.items()}
        short = [d for d, v in pm.items() if not v >= tr.min_phase_margin_deg]
        if not short:
            return pid, pm
    d = short[0]
    raise DesignError(f"tracking PID leaves the {d} loop a phase margin of {pm[d]:.1f} deg, "
                      f"below the {tr.min_phase_margin_deg} asked, even at "
                      f"{tr.bandwidth_hz / 2**TRACKING_HALVINGS:.3g} Hz")


def _rejection(spec: CampaignSpec, plants, h, g0) -> tuple[PIDParams, dict, np.ndarray]:
    rj = spec.controller.rejection
    lo, hi = spec.controller.command_limits_v
    nyq = 0.5 / h
    band = np.geomspace(rj.band_hz[0], rj.band_hz[1], 12)
    full = np.geomspace(1.0, 0.999 * nyq, 400)
    loops_band = [_Loop(p, h, band) for p in plants.values()]
    loops_full = [_Loop(p, h, full) for p in plants.values()]

    def make(x):
        return PIDParams(kp=math.exp(x[0]) / g0, ti=math.exp(x[1]), td=math.exp(x[2]),
                         n=math.exp(x[3]), b=rj.b, c=rj.c, u_min=lo, u_max=hi)

    def containment(pid):       # (modes, band)
        return np.array([1 - np.abs(lp.sensitivity(pid)) for lp in loops_band])

    def cost(x):
        pid = make(x)
        if not all(lp.stable(pid) for lp in loops_full):
            return 10.0
        ms = max(float(np.max(np.abs(lp.sensitivity(pid)))) for lp in loops_full)
        cont = containment(pid)
        short = max(0.0, rj.min_containment - float(cont.min()))
        return (-float(cont[:, 0].min()) + 10.0 * short
                + 10.0 * max(0.0, ms - rj.max_sensitivity))

    # loop gain kp G0 and Td over the band's time scales and beyond, N in the file's
    # range; Ti up to the band's low end, so the integrator acts in the band (without
    # that bound the search can settle on a near-proportional law, a poorer optimum)
    ti_max = 1.0 / (2 * math.pi * rj.band_hz[0])
    bounds = [(math.log(1e-3), math.log(10.0)), (math.log(1e-5), math.log(ti_max)),
              (math.log(1e-7), math.log(1e-3)), tuple(math.log(x) for x in rj.derivative_filter_n)]
    res = differential_evolution(cost, bounds, seed=0, maxiter=200, tol=1e-8, polish=False)
    pid = make(res.x)
    if not all(lp.stable(pid) for lp in loops_full):
        raise DesignError("no stable rejection PID found within the campaign's bounds")
    ms = {dof: float(np.max(np.abs(lp.sensitivity(pid))))
          for dof, lp in zip(plants, loops_full, strict=True)}
    if max(ms.values()) > rj.max_sensitivity * 1.01:
        raise DesignError(f"the rejection PID cannot meet Ms <= {rj.max_sensitivity}: "
                         f"best {max(ms.values()):.2f}")
    return pid, ms, containment(pid)


def _distinct_modes(awh: AWH) -> list[str]:
    """The DOFs whose modal loops differ (theta_y joins theta_x when Ix = Iy)."""
    if math.isclose(awh.inertia_x, awh.inertia_y, rel_tol=1e-12) and math.isclose(
            awh.damping_ratio[1], awh.damping_ratio[2], rel_tol=1e-12):
        return ["z", "theta_x"]
    return list(DOFS)


def tune(awh: AWH, spec: CampaignSpec) -> Tuning:
    """Both PID sets for ``awh`` under the campaign's design targets."""
    h = 1.0 / spec.fs_hz
    rj = spec.controller.rejection
    lp = hysteresis_lowpass(awh, rj.lowpass_fit_amplitude_v, rj.band_hz)
    plants = {dof: modal_plant(awh, dof, lp) for dof in _distinct_modes(awh)}
    tracking, pm = _tracking(awh, spec, plants, h)
    g0 = float(np.real(np.squeeze(plants["z"].dcgain())))
    rejection, ms, cont = _rejection(spec, plants, h, g0)
    return Tuning(tracking, rejection, lp, pm, ms, spec.fs_hz, float(cont.min()),
                  float(cont[:, 0].min()))


def containment_curve(awh: AWH, tuning: Tuning, freqs_hz, *, dof: str = "z",
                      hysteresis: bool = True) -> np.ndarray:
    """Linear containment [%] of the rejection set at ``freqs_hz`` (Figure 46b): with the
    fitted hysteresis low-pass, or with the stacks taken as linear."""
    lp = tuning.lowpass if hysteresis else None
    loop = _Loop(modal_plant(awh, dof, lp), 1.0 / tuning.fs, freqs_hz)
    return 100.0 * (1.0 - np.abs(loop.sensitivity(tuning.rejection)))
