"""Time-domain regenerative milling: the nonlinear process on a linear structure.

Each tooth removes what the previous pass left: the workpiece surface is kept per
angular bin (one bin per time step, the tooth period an integer number of steps), as the
depth ``D = X(t) sin φ + n·r`` the last cutting tooth reached (X the feed travel, n the
radial direction, r the tool-workpiece displacement). A tooth's chip is ``h = d - D``
with its present reach d; where ``h <= 0`` the tooth is out of the material: no force,
and the surface stays (the multiple-regeneration effect the linear methods leave out).
The structure is advanced exactly with the force ramping linearly over each step, its
end value predicted with the force held (predictor-corrector, second order).
The depth ramps up over the first fifth of the run, as a tool entering the part: a cut
engaged at full depth at once kicks the structure hard enough to jump onto the
large-amplitude chatter that coexists with the stable cut just below the linear border
(subcritical Hopf), which is a real hazard but not what the border predicts.

Chatter is told from the once-per-tooth samples: in a stable cut their differences
decay geometrically (at the spectral radius of the linear map), in chatter they grow
until the teeth leave the cut; ``growth_per_period`` is that rate, the largest root of a
linear recurrence fitted to them after the entry. Chatter that has already grown to the
nonlinearity grows no more: it throws teeth out of the chip inside their cutting window,
which a stable cut never does, and its once-per-period differences stay large instead of
dying out; any of these says chatter. The spectrum names the
lines away from the tooth-passing harmonics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..jit import njit
from ..sim.analysis import spectrum
from ..structures import Structure
from .process import Process
from .stability import step_weights

__all__ = ["MillingRun", "simulate_milling", "judge_run", "check_cut", "cutting_forces",
           "MAX_STEPS", "NOISE_MARGIN"]

#: the longest run (its time series hold 40 bytes a step)
MAX_STEPS = 20_000_000
#: cutting steps a tooth period at least holds with unequal pitch: each tooth's angle is
#: rounded to a whole step, within a quarter degree on a 2-tooth cutter
UNEQUAL_PITCH_STEPS = 360
#: a step's count of teeth out of the chip holds those out of a thin chip (a quarter feed
#: or less) in multiples of this, apart from the others
GRAZED = 1 << 16
#: how far above a noisy structure's floor the once-per-tooth differences must stand to
#: be chatter: a stable cut near its border amplifies the noise by 1/sqrt(1 - μ²) for its
#: multiplier μ, 3.2x at 0.95 and 7x at 0.99
NOISE_MARGIN = 10.0


@njit(cache=True)
def cutting_forces(r, k, travel, a_now, surface, update, offsets, bins, kt, kr, kte, kre, st, ex,
            fz, omega_dt):
    """The cutting force (x, y) at step k; with ``update`` the teeth that cut leave their
    reach as the new surface. Returns (fx, fy, teeth in the window out of the chip): out
    of a chip of at least a quarter feed, plus :data:`GRAZED` times those out of a
    thinner one (near an entry or exit, where a small vibration already leaves it)."""
    fx = 0.0
    fy = 0.0
    out = 0
    for j in range(offsets.size):
        b = (k + offsets[j]) % bins      # the tooth's angular bin
        ang = b * omega_dt
        if ang < st or ang > ex:
            continue
        s = math.sin(ang)
        co = math.cos(ang)
        reach = travel * s + s * r[0] + co * r[1]
        if surface[b] < -1e299:       # first pass: the nominal chip
            h = fz * s
        else:
            h = reach - surface[b]
        if h <= 0.0:
            if s > 0.25:      # out of a chip of at least a quarter feed: not an edge case
                out += 1
            elif s > 1e-9:    # not the edge itself, where the nominal chip is nought
                out += GRAZED
            continue
        if update:
            surface[b] = reach
        ft = kt * a_now * h + kte * a_now
        fr = kr * a_now * h + kre * a_now
        fx += -ft * co - fr * s
        fy += ft * s - fr * co
    return fx, fy, out


@njit(cache=True)
def _mill(phis, gam, g0, g1, c, offsets, steps_per_tooth, n_steps, depth, ramp_steps, kt,
          kr, kte, kre, st, ex, fz, omega_dt, x0):
    """Predictor-corrector: the force ramps linearly over each step, its end value from a
    zero-order-hold prediction (second order in the step, where the hold alone lags half
    a step)."""
    bins = steps_per_tooth * offsets.size
    surface = np.full(bins, -1e300)      # nothing cut yet: the first pass cuts the feed
    x = x0.copy()
    out = np.zeros((n_steps, 2))
    force = np.zeros((n_steps, 2))
    jumps = np.zeros(n_steps, dtype=np.int64)    # teeth in the window but out of the chip
    feed_per_step = fz / steps_per_tooth
    f = np.zeros(2)
    f_next = np.zeros(2)
    for k in range(n_steps):
        r = c @ x
        out[k] = r
        a_now = depth * min(1.0, (k + 1.0) / ramp_steps)   # the tool enters the part
        fx, fy, thrown = cutting_forces(r, k, feed_per_step * k, a_now, surface, True, offsets,
                                 bins, kt, kr, kte, kre, st, ex, fz, omega_dt)
        f[0] = fx
        f[1] = fy
        force[k] = f
        jumps[k] = thrown
        phi = phis[k % phis.shape[0]]      # a sampled loop repeats a pattern of steps
        x_pred = phi @ x + gam @ f
        a_next = depth * min(1.0, (k + 2.0) / ramp_steps)
        px, py, _ = cutting_forces(c @ x_pred, k + 1, feed_per_step * (k + 1), a_next, surface,
                            False, offsets, bins, kt, kr, kte, kre, st, ex, fz, omega_dt)
        f_next[0] = px
        f_next[1] = py
        x = phi @ x + g0 @ f + g1 @ f_next
        if not np.all(np.isfinite(x)) or abs(r[0]) + abs(r[1]) > 0.01:
            return out[:k + 1], force[:k + 1], jumps[:k + 1], k   # 10 mm: off the part
    return out, force, jumps, -1


@dataclass
class MillingRun:
    """One simulated cut: time [s], displacement (x, y) [m], force (x, y) [N], and the
    verdict."""

    t: np.ndarray
    displacement: np.ndarray
    force: np.ndarray
    tooth_period_s: float
    steps_per_tooth: int
    chatter: bool
    growth_per_period: float
    chatter_hz: list[float]
    per_tooth: np.ndarray        # once-per-period samples (tooth, or revolution if uneven)
    #: share of the last quarter's steps where a tooth in the window was out of the chip
    thrown_out: float = 0.0
    #: share of the last quarter's tooth-steps in the window where the tooth was out of
    #: the chip, however thin: above 0 the linear lobes' assumption does not hold
    contact_lost: float = 0.0
    #: with a device's sampled loop in the cut: its limit events, and its controller-rate
    #: logs (a :class:`~mechacell.sim.result.SimResult`); ``None`` on a linear structure
    events: list | None = None
    samples: object = None

    def as_dict(self) -> dict:
        out = {"chatter": self.chatter, "growth_per_period": self.growth_per_period,
               "chatter_hz": self.chatter_hz, "tooth_period_s": self.tooth_period_s,
               "max_displacement_um": float(np.max(np.abs(self.displacement)) * 1e6),
               "max_force_n": float(np.max(np.abs(self.force))),
               "teeth_out_of_cut_share": self.thrown_out,
               "contact_lost_share": self.contact_lost}
        if self.events is not None:
            out["limit_events"] = [e.as_dict() for e in self.events]
        return out


def simulate_milling(structure: Structure, process: Process, rpm: float, depth_m: float,
                     periods: int = 300, steps_per_tooth: int | None = None,
                     seed: int = 0) -> MillingRun:
    """Simulate the cut and say whether it chatters.

    Parameters
    ----------
    structure
        Modal, state-space, or a device's sampled loop.
    process
        The cut (unequal pitch allowed: each tooth meets the surface its predecessor left).
    rpm, depth_m
        Spindle speed and axial depth of cut [m].
    periods
        Tooth periods to simulate.
    steps_per_tooth
        Time steps per tooth period (default: 30 per period of the structure's highest
        mode, and at least 60 over the cutting window).
    seed
        Seed of the small initial displacement that starts any chatter.

    Returns
    -------
    MillingRun
    """
    check_cut(process, rpm, depth_m, periods)
    teeth = process.tool.teeth
    sampled = structure.sampled
    rpm = structure.snap_rpm(rpm, teeth)
    tau = process.tooth_period_s(rpm)
    st, ex = process.angles
    if sampled:
        m = int(round(tau / structure.dt))
        window = min(ex - st, 2 * np.pi / teeth) / (2 * np.pi / teeth)
        k = max(1, min(16, int(math.ceil(60 / window / m))))
        if not process.tool.equal_pitch:     # each tooth's angle to a sub-step
            k = max(k, int(math.ceil(UNEQUAL_PITCH_STEPS / m)))
        steps_per_tooth = m * k
        phis, m0, m1, _ = structure.step_pattern(k)
        b_mat, c_mat = structure.b_full, structure.c_full
        phis = np.ascontiguousarray(np.stack(phis))
        gam = np.ascontiguousarray(m0 @ b_mat)
        g0, g1 = np.ascontiguousarray((m0 - m1) @ b_mat), np.ascontiguousarray(m1 @ b_mat)
    elif steps_per_tooth is None:
        f_top = float(structure.natural_freqs_hz.max())
        window = min(ex - st, 2 * np.pi / teeth) / (2 * np.pi / teeth)
        steps_per_tooth = max(int(math.ceil(60 / window)), int(math.ceil(30 * f_top * tau)))
    if not sampled:
        if not process.tool.equal_pitch:     # every pitch a whole number of steps
            steps_per_tooth = max(steps_per_tooth, UNEQUAL_PITCH_STEPS)
        a_mat, b_mat, c_mat = structure.statespace()

        phi, lin, _ = step_weights(a_mat, tau / steps_per_tooth)
        phis = np.ascontiguousarray(phi[None])
        gam = np.ascontiguousarray((lin[0] + lin[1]) @ b_mat)       # M0 B: the hold
        g0, g1 = np.ascontiguousarray(lin[1] @ b_mat), np.ascontiguousarray(lin[0] @ b_mat)
    dt = tau / steps_per_tooth
    n = phis.shape[1]
    per_rev = steps_per_tooth * teeth
    offsets = np.round(process.tool.tooth_angles() / (2 * np.pi) * per_rev).astype(np.int64)
    rng = np.random.default_rng(seed)
    x0 = 1e-9 * rng.standard_normal(n) / max(1.0, float(np.abs(c_mat).max()))
    cut = process.cutting
    n_steps = int(periods) * steps_per_tooth
    if n_steps > MAX_STEPS:
        raise InputError(f"{periods} tooth periods of {steps_per_tooth} steps are "
                         f"{n_steps:.3g} steps; at most {MAX_STEPS:.0e}: ask for fewer "
                         "periods")
    out, force, jumps, fail = _mill(phis, gam, g0, g1,
                                    np.ascontiguousarray(c_mat, dtype=float), offsets,
                                    steps_per_tooth, n_steps, float(depth_m),
                                    max(1, n_steps // 5), cut.kt, cut.kr, cut.kte, cut.kre,
                                    st, ex, process.feed_per_tooth_m,
                                    2 * np.pi * rpm / 60.0 * dt, x0)
    return judge_run(out, force, jumps, fail, dt, tau, steps_per_tooth, process)


def check_cut(process: Process, rpm: float, depth_m: float, periods) -> None:
    """Refuse a speed, depth or run length no cut can have, and an overlap below 1: the
    time-domain cut takes its chip from the surface the last tooth left, whole."""
    if process.overlap != 1.0:
        raise InputError(f"the time-domain cut follows the surface each tooth leaves "
                         f"(overlap 1); overlap {process.overlap:g} is for the lobes "
                         "(zoa, sdm)", parameter="overlap")
    if not (math.isfinite(rpm) and rpm > 0):
        raise InputError(f"the spindle speed must be a finite number > 0, got {rpm!r}")
    if not (math.isfinite(depth_m) and depth_m >= 0):
        raise InputError(f"the depth of cut must be zero or positive, got {depth_m!r}")
    if int(periods) != periods or periods < 20:
        raise InputError(f"simulate at least 20 tooth periods, got {periods!r}")


def judge_run(out, force, jumps, fail: int, dt: float, tau: float, steps_per_tooth: int,
              process: Process, noise_floor: float = 0.0, **extra) -> MillingRun:
    """The verdict on a simulated cut from its per-step displacement, force and teeth
    thrown out of the chip (``fail >= 0``: it left the part, chatter). ``extra`` fields go
    into the :class:`MillingRun` (a device loop's limit events and samples).

    ``noise_floor`` [m] is the rms once-per-tooth difference that the structure's own
    noise keeps up with no cut (a device loop's sensors and DAC steps). Growth is then
    chatter only where the last quarter's differences stand above
    :data:`NOISE_MARGIN` times it: noise that the cut amplifies near its border, and
    does not make grow, is not chatter."""
    t = dt * np.arange(out.shape[0])
    # the response repeats each tooth period, or each revolution for unequal pitch
    per_tooth = out[::steps_per_tooth * process.tool.teeth_per_period]
    if fail >= 0:
        return MillingRun(t, out, force, tau, steps_per_tooth, True, math.inf, [],
                          per_tooth, 1.0, contact_lost=1.0, **extra)
    growth = _growth(per_tooth)
    # in a stable cut every tooth in the window stays in the chip (the periodic response
    # repeats itself each pass); chatter that has grown to the nonlinearity throws them out
    late = jumps[-len(jumps) // 4:]
    thrown = float(np.count_nonzero(late % GRAZED)) / max(len(late), 1)
    # every tooth-step out of the chip, against the tooth-steps in the window: a linear
    # method assumes none (the teeth stay in the chip about the periodic cut)
    st, ex = process.angles
    window = len(late) * process.tool.teeth * min(ex - st, 2 * np.pi) / (2 * np.pi)
    lost = float(np.sum(late // GRAZED + late % GRAZED)) / max(window, 1.0)
    chatter = bool(growth > 1.0 or _saturated(per_tooth, growth, out))
    if chatter and noise_floor > 0.0:
        q = max(len(per_tooth) // 4, 2)
        late = np.linalg.norm(np.diff(per_tooth[-q:], axis=0), axis=1)
        chatter = bool(np.sqrt(np.mean(late ** 2)) > NOISE_MARGIN * noise_floor)
    chatter = chatter or thrown > 0.005
    # the forced lines: the tooth-passing harmonics, or the spindle's with unequal pitch
    forced_hz = 1.0 / (process.tool.teeth_per_period * tau)
    return MillingRun(t, out, force, tau, steps_per_tooth, chatter, growth,
                      _chatter_lines(t, out, forced_hz) if chatter else [], per_tooth,
                      thrown, contact_lost=lost, **extra)


def _growth(per_tooth: np.ndarray) -> float:
    """The growth per tooth period of the once-per-tooth differences after the entry (the
    depth ramps up over the first fifth): the larger of the largest root of a 4th-order
    linear recurrence fitted to them (Prony: it follows a slowly turning multiplier, a
    chatter frequency near a tooth-passing harmonic that beats in the samples, where an
    envelope ratio would not) and the net rate between the first and last quarter (growth
    that met the nonlinearity midway fits no recurrence). A series that has died out to
    rounding has decayed."""
    d = np.diff(per_tooth, axis=0)[len(per_tooth) // 5 + 5:]
    k = int(np.argmax(np.sqrt(np.mean(d ** 2, axis=0))))
    y = d[:, k]
    scale = float(np.max(np.abs(per_tooth)))
    if y.size < 40 or not np.any(y) or np.max(np.abs(y[-20:])) < 1e-12 * max(scale, 1e-300):
        q = max(y.size // 4, 1)
        late = np.sqrt(np.mean(y[-q:] ** 2))
        early = np.sqrt(np.mean(y[:q] ** 2))
        return 0.0 if early == 0 else float((late / early) ** (1.0 / max(y.size - q, 1)))
    order = 4
    rows = np.column_stack([y[order - i - 1:y.size - i - 1] for i in range(order)])
    coef, *_ = np.linalg.lstsq(rows, y[order:], rcond=None)
    prony = float(np.max(np.abs(np.roots(np.concatenate([[1.0], -coef])))))
    # growth that has already met the nonlinearity fits no recurrence: the net change
    # between the first and the last quarter says it grew
    n = np.linalg.norm(d, axis=1)
    q = max(n.size // 4, 1)
    early, late = np.sqrt(np.mean(n[:q] ** 2)), np.sqrt(np.mean(n[-q:] ** 2))
    net = (late / early) ** (1.0 / max(n.size - q, 1)) if early > 0 else 0.0
    return max(prony, float(net))


def _saturated(per_tooth: np.ndarray, growth: float, out: np.ndarray) -> bool:
    """Chatter that has grown to its limit cycle: the once-per-period differences no
    longer decay (growth within 0.5 % of 1) and stay above a thousandth of the
    displacement, where a stable cut's die out towards rounding."""
    q = max(len(per_tooth) // 4, 2)
    d = np.linalg.norm(np.diff(per_tooth[-q:], axis=0), axis=1)
    scale = float(np.max(np.abs(out[-len(out) // 4:])))
    return bool(growth > 0.995 and scale > 0 and np.sqrt(np.mean(d ** 2)) > 1e-3 * scale)


def _chatter_lines(t, y, tooth_hz: float, keep: float = 0.1) -> list[float]:
    """Spectral lines of the last half of the run away from the tooth-passing harmonics,
    above ``keep`` of the largest line (harmonics included): the chatter frequencies
    [Hz], at most five."""

    half = t >= t[len(t) // 2]
    lines = []
    amp_all = None
    for k in range(2):
        f, amp = spectrum(t[half], y[half, k])
        amp_all = amp if amp_all is None else amp_all + amp
    df = f[1] - f[0]
    harmonic = np.abs(f / tooth_hz - np.round(f / tooth_hz)) * tooth_hz <= 2 * df
    cand = np.where(harmonic | (f < 0.05 * tooth_hz), 0.0, amp_all)
    if not np.any(cand > 0):
        return lines
    top = amp_all.max()
    peaks = [i for i in range(1, len(cand) - 1)
             if cand[i] >= keep * top and cand[i] >= cand[i - 1] and cand[i] >= cand[i + 1]]
    return sorted(float(f[i]) for i in sorted(peaks, key=lambda i: -cand[i])[:5])
