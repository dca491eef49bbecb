"""What the workpiece holder must deliver against a cut: stroke, voltage, current and
stack force, per tooth-passing harmonic, on the worst of its three lines.

The cut's normal force (the milling model's y, the holder's z) acts at the tool point
and spreads over the three lines (:func:`~.chatter.loop_matrices`). Two ways to the
stacks' voltages:

- **a target containment κ** (sizing, before a loop exists): the linear holder on its
  base (R0 and the stacks' charge included) is asked to bring each sensed line to
  ``1 − κ`` of what it does with the stacks held, ``v = −κ G_yv⁻¹ G_yf f``;
- **the designed loop**: the sampled closed loop's steady state at each harmonic, exact
  at the sample instants. The force's own response is the continuous one sampled; the
  command is held between samples (zero-order hold of the plant and the stacks'
  low-pass), ``U = (I − K C_y G_d)⁻¹ K C_y X_f`` with ``G_d(z) = (zI − A_d)⁻¹ B_d``.

Per harmonic each quantity is the largest of the three lines (worst case: another line
may peak), and harmonics add in the worst case, as in the spindle platform's budget
(:mod:`mechacell.scenarios.spindle.budget`; the record is both devices' one,
:class:`mechacell.scenarios.pipeline.Budget`). The cut's mean force
is a static offset: it uses up stroke and voltage on one side, so it comes off the room
the harmonics have. The limits: the stroke and the voltage about the platform's
mid-stroke, the amplifier's peak, continuous and step currents (``R0 × I_peak`` for a
held command's step, where the current limit cuts in) and the stack's blocking force.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from ...devices.awh.geometry import ACTUATORS
from ...errors import InputError
from ...notes import note_kind
from ..pipeline import Budget, BudgetLine
from .chatter import loop_matrices

__all__ = ["budget", "MEAN_FORCE_HOLDS", "MEAN_FORCE_TAKES_ALL"]

MEAN_FORCE_HOLDS = note_kind(
    "budget.mean_force_holds",
    "the cut's mean force ({mean_force_n:.3g} N) holds {stroke_um:.2f} µm of the stroke "
    "and {command_v:.2f} V of the command")
MEAN_FORCE_TAKES_ALL = note_kind(
    "budget.mean_force_takes_all",
    "the cut's mean force alone takes the whole stroke or voltage room")

#: the frequency standing in for the static case [Hz] (the PID's integrator is
#: singular at 0)
STATIC_HZ = 1e-3


def _zoh(a, b, h):
    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = a * h, b * h
    e = expm(big)
    return e[:n, :n], e[:n, n:]


def _loop_states(m, freqs, forces):
    """State phasors (n, k), commands (3, k) and the states with the stacks held
    (n, k) of the sampled closed loop."""
    n = m.a.shape[0]
    ad, bd = _zoh(m.a, m.b_u, m.h)
    ak, bk, ck, dk = m.controller
    xs, us, held = [], [], []
    for f, amp in zip(freqs, forces, strict=True):
        w = 2 * np.pi * f
        z = np.exp(1j * w * m.h)
        xf = np.linalg.solve(1j * w * np.eye(n) - m.a, m.b_f[:, 1] * amp)
        gd = np.linalg.solve(z * np.eye(n) - ad, bd)
        k = ck @ np.linalg.solve(z * np.eye(ak.shape[0]) - ak, bk) + dk
        u = np.linalg.solve(np.eye(3) - k @ m.c_y @ gd, k @ m.c_y @ xf)
        xs.append(xf + gd @ u)
        us.append(u)
        held.append(xf)
    return np.array(xs).T, np.array(us).T, np.array(held).T


def _target_states(m, freqs, forces, kappa, lowpass):
    """State phasors, commands and the states with the stacks held, the stacks asked
    for a containment ``kappa`` (continuous plant; the command through the stacks'
    low-pass, where there is one)."""
    n, nx = m.n_plant, m.a.shape[0]
    a, c_y = m.a[:n, :n], m.c_y[:, :n]
    xs, us, held = [], [], []
    for f, amp, kap in zip(freqs, forces, kappa, strict=True):
        w = 2 * np.pi * f
        res = np.linalg.inv(1j * w * np.eye(n) - a)
        xf = res @ m.b_f[:n, 1] * amp
        gv = c_y @ res @ m.b_v
        v = -kap * np.linalg.solve(gv, c_y @ xf)       # the stacks' volts
        x = xf + res @ m.b_v @ v
        if nx > n:                                      # the low-pass's states are v
            x = np.concatenate([x, v])
            xf = np.concatenate([xf, np.zeros(3)])
        held.append(xf)
        # the amplifier's output that gives v through the low-pass
        lag = 1 + 1j * w / (2 * np.pi * lowpass.cutoff_hz) if nx > n else 1.0
        xs.append(x)
        us.append(v * lag / lowpass.gain)
    return np.array(xs).T, np.array(us).T, np.array(held).T


def budget(campaign, components, *, containment=None, mean_force_n: float = 0.0,
               point=(0.0, 0.0)) -> Budget:
    """The holder's budget against the cut's normal force.

    Parameters
    ----------
    campaign
        The holder and its tuned loop (:class:`~.campaign.AWHCampaign`).
    components
        ``(freq_hz, force_n)`` amplitudes of the normal force at the tool point.
    containment
        None: the designed loop. A fraction in (0, 1]: the containment every sensed
        line is asked for (sizing).
    mean_force_n
        The cut's mean normal force [N] (a static offset).
    point
        The tool point on the platform (x, y) [m].

    Returns
    -------
    Budget
        Its ``containment`` the sensed lines' containment the budget was made at.
    """

    comps = [(float(f), float(a)) for f, a in components]
    if not comps:
        raise InputError("the disturbance has no component")
    for f, a in comps:
        if not (np.isfinite(f) and f > 0 and np.isfinite(a) and a >= 0):
            raise InputError(f"a disturbance component needs a frequency > 0 and a force "
                             f">= 0, got ({f!r} Hz, {a!r} N)")
    if containment is not None and not (np.isfinite(containment) and 0 < containment <= 1):
        raise InputError(f"containment must be in (0, 1], got {containment!r}")
    awh = campaign.awh
    m = loop_matrices(campaign, point, controller=containment is None)
    lp = m.lowpass
    freqs = np.array([STATIC_HZ] + [f for f, _ in comps])
    forces = np.array([float(mean_force_n)] + [a for _, a in comps])
    if containment is None:
        x, u, x_held = _loop_states(m, freqs, forces)
    else:
        kappa = np.r_[1.0, np.full(len(comps), float(containment))]  # the integrator's 1
        x, u, x_held = _target_states(m, freqs, forces, kappa, lp)
    sensed = np.max(np.abs(m.c_y @ x), axis=0)[1:]
    held = np.max(np.abs(m.c_y @ x_held), axis=0)[1:]
    reached = 1 - sensed / np.where(held > 0, held, 1.0)
    gap = np.abs(m.output_rows([f"z_{k}" for k in ACTUATORS]) @ x)
    f_pea = np.abs(m.output_rows([f"F_{k}" for k in ACTUATORS]) @ x)
    # a stack's current is its charge's rate (the charges are the plant's first states)
    q = x[:3] if awh.r0 > 0 else np.zeros((3, freqs.size))
    current = np.abs(1j * 2 * np.pi * freqs * q)
    volts = np.abs(u)
    step = volts * 2 * np.abs(np.sin(np.pi * freqs * m.h))
    worst = [np.max(v, axis=0) for v in (gap, volts, current, f_pea, step)]
    lines = [BudgetLine(float(freqs[k]), float(forces[k]), *(float(v[k]) for v in worst))
             for k in range(1, freqs.size)]
    act = awh.actuator
    mid = 0.5 * awh.stroke
    lo = max(act.voltage_min, awh.amplifier.v_min)
    hi = min(act.voltage_max, awh.amplifier.v_max)
    e0, v0 = worst[0][0], worst[1][0]    # the static offsets about mid-stroke
    room_e = mid - e0
    room_v = 0.5 * (hi - lo) - v0
    notes = [MEAN_FORCE_HOLDS(mean_force_n=float(mean_force_n), stroke_um=float(e0 * 1e6),
                              command_v=float(v0))] if mean_force_n and (
        e0 > 1e-3 * mid or v0 > 1e-3 * (hi - lo)) else []
    if room_e <= 0 or room_v <= 0:
        notes.append(MEAN_FORCE_TAKES_ALL())
    limits = {"stroke": 2 * max(room_e, 1e-12), "voltage": max(room_v, 1e-9),
              "current": awh.amplifier.peak_current,
              "force": act.datasheet_blocking_force or act.transformer_ratio * (hi - lo),
              "current_step": awh.r0 * awh.amplifier.peak_current or None,
              "current_rms": awh.amplifier.mean_current}
    return Budget(lines, reached, limits, notes)
