"""The compiled sampled-data loop: plant sub-steps, actuator chains, sensors, controller.

One call simulates a whole run. Per controller sample k (period T = m h):

1. sensors read the plant outputs (noise, resolution, ADC; a band limit is a state of
   the plant, :meth:`Plant.with_sensor_states`);
2. references and measurements go on the controller bus; the graph is evaluated;
3. the DAC commands are clipped and quantised, and held (optionally one sample late);
4. m sub-steps of the actuator chains: amplifier, Bouc-Wen, Prandtl-Ishlinskii and creep
   (the chains do not read the plant);
5. the plant over the sample under the chains' voltages: the *drive*'s part
   (:mod:`.drive`). Recorded disturbances take one lifted product (:func:`.engine.simulate`);
   the milling force, which depends on where the tool is, sub-step by sub-step
   (:mod:`mechacell.machining.cut_drive`). Both run in this loop: one engine, compiled
   once per drive.

Logged at the sample instants (before the update): outputs, measurements, DAC, amplifier
and stack voltages, and limit flags; the monitors are checked after every sub-step. A
non-finite or exploding state, or a drive that stops, ends the loop and returns the
sample index so the caller can say when and where.
"""

from __future__ import annotations

import math

import numpy as np

from ..control.kernels import controller_step
from ..jit import njit
from ..piezo.amplifier_kernel import FLAG_CURRENT, FLAG_RANGE, amp_advance
from ..piezo.boucwen_kernel import bw_advance
from ..piezo.prandtl_ishlinskii import envelope_pair, play_clamp
from .drive import drive_advance, drive_rest, drive_sample
from .layout import (
    AMP_C_LOAD,
    AMP_ON,
    AMP_P,
    AMP_SETTLE,
    AMP_SOURCE,
    BW_LAG_A,
    BW_LAG_B,
    BW_ON,
    BW_P,
    CREEP_DECAY,
    CREEP_GAIN,
    CREEP_K0,
    CREEP_N,
    DAC_HI,
    DAC_LO,
    DAC_STEP,
    MON_HI,
    MON_LO,
    PI_C2,
    PI_C3,
    PI_ENV,
    PI_LAG_A,
    PI_LAG_B,
    PI_N,
    PI_ON,
    PI_R,
    PI_VC,
    PI_W,
    S_AMP_V,
    S_BW_H,
    S_BW_U,
    S_BW_VIN,
    S_CREEP,
    S_PI_U,
    S_PI_VIN,
    S_PI_Z,
    SENS_ADC_HI,
    SENS_ADC_LO,
    SENS_ADC_STEP,
    SENS_GAIN,
    SENS_OUTPUT,
    SENS_RES,
)
from .products import plant_outputs

# the phases (sense_phase, dac_phase, ...) are this loop's own: every loop is this one
__all__ = ["run_loop", "ACT_FLAG_DAC", "ACT_FLAG_RANGE", "ACT_FLAG_CURRENT", "DIVERGE_LIMIT"]

ACT_FLAG_RANGE = FLAG_RANGE
ACT_FLAG_CURRENT = FLAG_CURRENT
ACT_FLAG_DAC = 4
DIVERGE_LIMIT = 1e30


@njit(cache=True, nogil=True)
def _quantise(v, step, lo, hi):
    if v > hi:
        v = hi
    elif v < lo:
        v = lo
    if step > 0.0:
        v = lo + step * math.floor((v - lo) / step + 0.5)
    return v


@njit(cache=True, nogil=True)
def _pi_chain(p, s, a, v):
    """The chain's Prandtl-Ishlinskii step: piezo.prandtl_ishlinskii.pi_chain_step on the
    row's scalars (tests/test_sim_engine.py holds the two equal). Not inlined: a chain
    without it then pays one branch, not the code size, in the hot loop."""
    u0 = s[a, S_PI_U]
    u1 = (p[a, PI_LAG_A] * u0 + (1.0 - p[a, PI_LAG_B]) * v
          - (p[a, PI_LAG_A] - p[a, PI_LAG_B]) * s[a, S_PI_VIN])
    s[a, S_PI_VIN] = v
    s[a, S_PI_U] = u1
    e = PI_ENV
    gl, gr = envelope_pair(u1, p[a, e], p[a, e + 1], p[a, e + 2], p[a, e + 3], p[a, e + 4],
                           p[a, e + 5], p[a, e + 6], p[a, e + 7])
    acc = 0.0
    for i in range(int(p[a, PI_N])):
        r = p[a, PI_R + i]
        z = play_clamp(s[a, S_PI_Z + i], gl - r, gr + r)
        s[a, S_PI_Z + i] = z
        acc += p[a, PI_W + i] * z
    d = u1 - p[a, PI_VC]
    return acc + p[a, PI_C2] * d * d + p[a, PI_C3] * d * d * d


@njit(cache=True, nogil=True, inline="always")
def _source_behind_r0(p, a, cmd, v0, v1, current, flags):
    """The voltage of the amplifier's ideal source when the plant's stage holds its R0.

    The chain's own load (the capacitance it charges through R0) only decides when the
    current limit acts: below it the source is the amplifier's target, so the loop's
    linear dynamics are the stage's exactly; while it acts the source sits R0 times the
    limited mean current above the load's mid-sub-step voltage, which drives that current
    through the stage's R0."""
    if flags & FLAG_CURRENT:
        return 0.5 * (v0 + v1) + p[a, AMP_P + 5] * current
    target = p[a, AMP_P] * cmd + p[a, AMP_P + 1]
    return min(max(target, p[a, AMP_P + 2]), p[a, AMP_P + 3])


@njit(cache=True, nogil=True, inline="always")
def actuator_substep(p, s, a, cmd, h):
    """One sub-step of actuator chain ``a`` (rows of ``p``, ``s``; :mod:`.layout`); returns
    (voltage into the plant, flags). Scalars only: array views per sub-step cost more
    than the maths."""
    flags = 0
    v = cmd
    if p[a, AMP_ON] > 0.0:
        v0 = s[a, S_AMP_V]
        v, cur, fl = amp_advance(p[a, AMP_P], p[a, AMP_P + 1], p[a, AMP_P + 2],
                                 p[a, AMP_P + 3], p[a, AMP_P + 4], p[a, AMP_P + 5], v0, cmd,
                                 h, p[a, AMP_C_LOAD], p[a, AMP_SETTLE])
        s[a, S_AMP_V] = v
        flags |= fl
        if p[a, AMP_SOURCE] > 0.0:
            v = _source_behind_r0(p, a, cmd, v0, v, cur, fl)
    if p[a, BW_ON] > 0.0:
        y, hh, u = bw_advance(p[a, BW_P], p[a, BW_P + 1], p[a, BW_P + 2], p[a, BW_P + 3],
                              p[a, BW_P + 4], p[a, BW_P + 5], s[a, S_BW_VIN], s[a, S_BW_H],
                              s[a, S_BW_U], v, p[a, BW_LAG_A], p[a, BW_LAG_B])
        s[a, S_BW_VIN] = v
        s[a, S_BW_H] = hh
        s[a, S_BW_U] = u
        v = y
    if p[a, PI_ON] > 0.0:
        v = _pi_chain(p, s, a, v)
    nl = int(p[a, CREEP_N])
    if nl > 0:
        out = p[a, CREEP_K0] * v
        for i in range(nl):
            c = p[a, CREEP_DECAY + i]
            s[a, S_CREEP + i] = c * s[a, S_CREEP + i] + (1.0 - c) * v
            out += p[a, CREEP_GAIN + i] * s[a, S_CREEP + i]
        v = out
    return v, flags


@njit(cache=True, nogil=True)
def sense_phase(k, y, sens_p, noise, bus, log_meas):
    """Phase 1 of sample ``k``: each sensor reads its plant output (noise, resolution,
    ADC) onto the controller bus and the log."""
    for s in range(sens_p.shape[0]):
        val = y[int(sens_p[s, SENS_OUTPUT])]
        val += noise[k, s]
        res = sens_p[s, SENS_RES]
        if res > 0.0:
            val = res * math.floor(val / res + 0.5)
        g = sens_p[s, SENS_GAIN]
        if sens_p[s, SENS_ADC_STEP] > 0.0 or not math.isinf(sens_p[s, SENS_ADC_LO]):
            val = _quantise(val * g, sens_p[s, SENS_ADC_STEP], sens_p[s, SENS_ADC_LO],
                            sens_p[s, SENS_ADC_HI]) / g
        bus[s] = val
        log_meas[k, s] = val


@njit(cache=True, nogil=True)
def dac_phase(k, bus, outputs, act_p, delay, dac, dac_prev, act_flags, log_dac):
    """Phase 3 of sample ``k``: each DAC command clipped, quantised and held (one sample
    late with ``delay``)."""
    for a in range(act_p.shape[0]):
        raw = bus[outputs[a]]
        q = _quantise(raw, act_p[a, DAC_STEP], act_p[a, DAC_LO], act_p[a, DAC_HI])
        if raw > act_p[a, DAC_HI] or raw < act_p[a, DAC_LO]:
            act_flags[k, a] |= ACT_FLAG_DAC
        if delay:
            dac[a] = dac_prev[a]
            dac_prev[a] = q
        else:
            dac[a] = q
        log_dac[k, a] = dac[a]


@njit(cache=True, nogil=True)
def log_phase(k, y, amp_v, stack, log_y, log_amp, log_stack):
    """What sample ``k`` logs before the plant moves on: outputs, amplifier and stack
    voltages."""
    for i in range(y.shape[0]):
        log_y[k, i] = y[i]
    for a in range(amp_v.shape[0]):
        log_amp[k, a] = amp_v[a]
        log_stack[k, a] = stack[a]


@njit(cache=True, nogil=True)
def loop_buffers(nu, ny, n_bus, n_flags, act_p, act_s, stack0):
    """A loop's working arrays with the chains at rest: ``(u, y, bus, dac_prev, dac,
    stack, amp_v, ctrl_flags)``, the plant inputs' actuator part and the stack outputs
    at the chains' initial outputs, the amplifier voltages at their initial state."""
    n_act = act_p.shape[0]
    u = np.zeros(nu)
    stack = np.zeros(n_act)
    amp_v = np.zeros(n_act)
    for a in range(n_act):
        stack[a] = stack0[a]
        u[a] = stack0[a]
        amp_v[a] = act_s[a, S_AMP_V] if act_p[a, AMP_ON] > 0.0 else 0.0
    return (u, np.zeros(ny), np.zeros(n_bus), np.zeros(n_act), np.zeros(n_act), stack,
            amp_v, np.zeros(n_flags, dtype=np.int64))


@njit(cache=True, nogil=True)
def run_loop(n_steps, m, h, delay, plant, chains, sensors, monitors, drive, graph, logs):
    """Simulate ``n_steps`` controller samples of ``m`` sub-steps ``h``; returns -1, or
    the sample at which the state diverged or the drive stopped the loop.

    The records are :mod:`.layout`'s, ``monitors`` the monitor rows and ``drive`` a
    :mod:`.drive` record (what moves the plant over a sample: recorded disturbances, a
    cutting force); ``plant.x``, ``chains.state``, ``graph.state``, ``logs`` and the
    drive's own arrays are updated in place."""
    cmat, dmat, x = plant
    act_p, act_s, stack0 = chains
    sens_p, noise = sensors
    n_bus, blocks, cstate, outputs = graph
    (log_y, log_meas, log_dac, log_amp, log_stack, act_flags, ctrl_flags,
     mon_flags) = logs
    refs = drive.refs
    nx = x.shape[0]
    nu = dmat.shape[1]
    ny = cmat.shape[0]
    n_act = act_p.shape[0]
    n_sens = sens_p.shape[0]
    n_mon = monitors.shape[0]
    n_ref = refs.shape[1]
    big_t = m * h

    u, y, bus, dac_prev, dac, stack, amp_v, fl_ctrl = loop_buffers(
        nu, ny, n_bus, ctrl_flags.shape[1], act_p, act_s, stack0)
    volts = np.zeros((m, n_act))
    mon_vals = np.zeros((m, n_mon))
    # plant inputs at rest: the chains' initial outputs and the drive's disturbances
    drive_rest(drive, u, n_act)
    plant_outputs(cmat, dmat, x, u, y)

    for k in range(n_steps):
        drive_sample(drive, k, x)
        sense_phase(k, y, sens_p, noise, bus, log_meas)
        for r in range(n_ref):
            bus[n_sens + r] = refs[k, r]
        controller_step(blocks, cstate, k, k * big_t, big_t, bus, fl_ctrl)
        for b in range(fl_ctrl.shape[0]):
            ctrl_flags[k, b] = fl_ctrl[b]
        dac_phase(k, bus, outputs, act_p, delay, dac, dac_prev, act_flags, log_dac)
        log_phase(k, y, amp_v, stack, log_y, log_amp, log_stack)
        # the chains' sub-steps (they do not read the plant), then the drive's plant
        for j in range(m):
            for a in range(n_act):
                v, fl = actuator_substep(act_p, act_s, a, dac[a], h)
                act_flags[k, a] |= fl
                volts[j, a] = v
        for a in range(n_act):
            stack[a] = volts[m - 1, a]
            amp_v[a] = act_s[a, S_AMP_V] if act_p[a, AMP_ON] > 0.0 else dac[a]
        done, stop = drive_advance(drive, k, volts, plant, u, y, monitors, mon_vals)
        for j in range(done):
            for mo in range(n_mon):
                val = mon_vals[j, mo]
                if val < monitors[mo, MON_LO] or val > monitors[mo, MON_HI]:
                    mon_flags[k, mo] = 1
        if stop:
            return k
        for i in range(nx):
            if not (abs(x[i]) < DIVERGE_LIMIT):
                return k
    return -1
