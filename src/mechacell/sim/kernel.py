"""The compiled sampled-data loop: plant sub-steps, actuator chains, sensors, controller.

One call simulates a whole run. Per controller sample k (period T = m h):

1. sensors read the plant outputs (noise, resolution, ADC; a band limit is a state of
   the plant, :meth:`Plant.with_sensor_states`);
2. references and measurements go on the controller bus; the graph is evaluated;
3. the DAC commands are clipped and quantised, and held (optionally one sample late);
4. m plant sub-steps: amplifier, Bouc-Wen and creep per actuator first (the chains do
   not read the plant), then one *lifted* update: with ``z = [x, u_0 .. u_{m-1}]`` a single
   dense product ``Lift z`` (:meth:`Plant.lifted`) gives the state after the m exact ZOH
   sub-steps ``x = Phi x + Gamma u_j``, the outputs after the last one, and the outputs
   that monitors read after every other one. One long product
   vectorises where m short ones did not (30 % of a campaign's time).

Logged at the sample instants (before the update): outputs, measurements, DAC, amplifier
and stack voltages, and limit flags. A non-finite or exploding state stops the loop and
returns the sample index so the caller can say when and where it diverged.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..control.kernels import graph_step
from ..piezo.amplifier_kernel import FLAG_CURRENT, FLAG_RANGE, amp_advance
from ..piezo.boucwen_kernel import bw_advance

__all__ = ["run_loop", "ACT_FLAG_DAC", "ACT_FLAG_RANGE", "ACT_FLAG_CURRENT", "DIVERGE_LIMIT"]

ACT_FLAG_RANGE = FLAG_RANGE
ACT_FLAG_CURRENT = FLAG_CURRENT
ACT_FLAG_DAC = 4
DIVERGE_LIMIT = 1e30
_MAX_LAGS_OFF = 21  # creep gains start here in an actuator row (see Plant.actuator_arrays)


@njit(cache=True, nogil=True)
def _quantise(v, step, lo, hi):
    if v > hi:
        v = hi
    elif v < lo:
        v = lo
    if step > 0.0:
        v = lo + step * math.floor((v - lo) / step + 0.5)
    return v


@njit(cache=True, nogil=True, fastmath={"contract", "reassoc", "nsz", "arcp"})
def _matvec(mat, z, out):
    """out = mat @ z without temporaries. Reassociation lets the sums vectorise; no
    nnan/ninf, so a diverging state still reaches the loop's divergence check."""
    for i in range(out.shape[0]):
        acc = 0.0
        for j in range(z.shape[0]):
            acc += mat[i, j] * z[j]
        out[i] = acc


@njit(cache=True, nogil=True, inline="always")
def _actuator(p, s, a, cmd, h, max_lags):
    """One sub-step of actuator chain ``a`` (rows of ``p``, ``s``); returns (voltage into
    the plant, flags). Scalars only: array views per sub-step cost more than the maths."""
    flags = 0
    v = cmd
    consts = _MAX_LAGS_OFF + 2 * max_lags   # Plant.ACT_STEP_CONSTS
    if p[a, 3] > 0.0:
        v, _, fl = amp_advance(p[a, 4], p[a, 5], p[a, 6], p[a, 7], p[a, 8], p[a, 9], s[a, 0],
                               cmd, h, p[a, 10], p[a, consts + 2])
        s[a, 0] = v
        flags |= fl
    if p[a, 11] > 0.0:
        y, hh, u = bw_advance(p[a, 12], p[a, 13], p[a, 14], p[a, 15], p[a, 16], p[a, 17],
                              s[a, 1], s[a, 2], s[a, 3], v, p[a, consts], p[a, consts + 1])
        s[a, 1] = v
        s[a, 2] = hh
        s[a, 3] = u
        v = y
    nl = int(p[a, 19])
    if nl > 0:
        out = p[a, 20] * v
        for i in range(nl):
            c = p[a, _MAX_LAGS_OFF + max_lags + i]
            s[a, 4 + i] = c * s[a, 4 + i] + (1.0 - c) * v
            out += p[a, _MAX_LAGS_OFF + i] * s[a, 4 + i]
        v = out
    return v, flags


@njit(cache=True, nogil=True)
def run_loop(n_steps, m, h, delay, max_lags,
             lift, cmat, dmat, x,
             act_p, act_s, stack0, sens_p, noise, mon_p, sub_rows, dist, refs,
             n_bus, kinds, p_off, s_off, in_off, n_in, out_off, in_idx, params, cstate,
             outputs,
             log_y, log_meas, log_dac, log_amp, log_stack, act_flags, ctrl_flags, mon_flags):
    """Simulate ``n_steps`` controller samples; returns -1, or the sample that diverged.

    ``lift`` is :meth:`Plant.lifted` for ``m`` and ``sub_rows`` (the outputs monitors read
    between samples)."""
    nx = x.shape[0]
    nu = dmat.shape[1]
    ny = cmat.shape[0]
    n_act = act_p.shape[0]
    n_sens = sens_p.shape[0]
    n_mon = mon_p.shape[0]
    n_dist = nu - n_act
    n_ref = refs.shape[1]
    big_t = m * h

    u = np.zeros(nu)
    y = np.zeros(ny)
    bus = np.zeros(n_bus)
    dac_prev = np.zeros(n_act)
    dac = np.zeros(n_act)
    stack = np.zeros(n_act)
    amp_v = np.zeros(n_act)
    fl_ctrl = np.zeros(kinds.shape[0], dtype=np.int64)
    z = np.zeros(nx + m * nu)
    out = np.zeros(lift.shape[0])
    n_sub = sub_rows.shape[0]
    sub_pos = np.full(ny, -1, dtype=np.int64)   # output -> its place in a sub-step block
    for r in range(n_sub):
        sub_pos[sub_rows[r]] = r

    # plant inputs at rest: the chains' initial outputs, the first disturbance sample
    for a in range(n_act):
        stack[a] = stack0[a]
        u[a] = stack0[a]
        amp_v[a] = act_s[a, 0] if act_p[a, 3] > 0.0 else 0.0
    for d in range(n_dist):
        u[n_act + d] = dist[0, d]
    for i in range(ny):
        acc = 0.0
        for j in range(nx):
            acc += cmat[i, j] * x[j]
        for j in range(nu):
            acc += dmat[i, j] * u[j]
        y[i] = acc

    for k in range(n_steps):
        t = k * big_t
        # 1. sensors
        for s in range(n_sens):
            val = y[int(sens_p[s, 0])]
            val += noise[k, s]
            res = sens_p[s, 2]
            if res > 0.0:
                val = res * math.floor(val / res + 0.5)
            g = sens_p[s, 1]
            if sens_p[s, 4] > 0.0 or not math.isinf(sens_p[s, 5]):
                val = _quantise(val * g, sens_p[s, 4], sens_p[s, 5], sens_p[s, 6]) / g
            bus[s] = val
            log_meas[k, s] = val
        for r in range(n_ref):
            bus[n_sens + r] = refs[k, r]
        # 2. controller
        graph_step(t, big_t, bus, kinds, p_off, s_off, in_off, n_in, out_off, in_idx, params,
                   cstate, fl_ctrl)
        for b in range(kinds.shape[0]):
            ctrl_flags[k, b] = fl_ctrl[b]
        # 3. DAC
        for a in range(n_act):
            raw = bus[outputs[a]]
            q = _quantise(raw, act_p[a, 0], act_p[a, 1], act_p[a, 2])
            if raw > act_p[a, 2] or raw < act_p[a, 1]:
                act_flags[k, a] |= ACT_FLAG_DAC
            if delay:
                dac[a] = dac_prev[a]
                dac_prev[a] = q
            else:
                dac[a] = q
            log_dac[k, a] = dac[a]
        for i in range(ny):
            log_y[k, i] = y[i]
        for a in range(n_act):
            log_amp[k, a] = amp_v[a]
            log_stack[k, a] = stack[a]
        # 4. plant sub-steps: the chains, then the lifted update
        for j in range(m):
            base = nx + j * nu
            for a in range(n_act):
                v, fl = _actuator(act_p, act_s, a, dac[a], h, max_lags)
                act_flags[k, a] |= fl
                z[base + a] = v
            for d in range(n_dist):
                z[base + n_act + d] = dist[k * m + j, d]
        last = nx + (m - 1) * nu
        for a in range(n_act):
            stack[a] = z[last + a]
            amp_v[a] = act_s[a, 0] if act_p[a, 3] > 0.0 else dac[a]
        for i in range(nx):
            z[i] = x[i]
        _matvec(lift, z, out)
        for i in range(nx):
            x[i] = out[i]
        for i in range(ny):
            y[i] = out[nx + i]
        for j in range(m):
            sub = nx + ny + j * n_sub   # outputs after sub-step j (the last: y)
            for mo in range(n_mon):
                r = int(mon_p[mo, 0])
                val = y[r] if j == m - 1 else out[sub + sub_pos[r]]
                if val < mon_p[mo, 1] or val > mon_p[mo, 2]:
                    mon_flags[k, mo] = 1
        # 5. divergence
        for i in range(nx):
            if not (abs(x[i]) < DIVERGE_LIMIT):
                return k
    return -1
