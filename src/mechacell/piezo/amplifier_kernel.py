"""Compiled step of a current-limited voltage amplifier driving a capacitive load.

The output stage is an ideal source behind an output resistance ``r``, with its current
clipped at ``i_peak``::

    i      = clip((v_target - v_out) / r, -i_peak, i_peak)
    dv_out = i / c_load

with ``v_target = clip(gain * v_in + offset, v_min, v_max)``. Within one sample the
target is held (zero-order hold, as a DAC does) and the step is solved exactly: the
output slews at ``i_peak / c_load`` until it is within ``r * i_peak`` of the target, then
settles exponentially with time constant ``r * c_load``. ``r = 0`` gives a pure slew-rate
limiter.

    params = [gain, offset, v_min, v_max, i_peak, r]
    flags bit 1: output range clipped the target, bit 2: current limit active
"""

from __future__ import annotations

import math

from ..jit import njit

__all__ = ["amp_step", "amp_step_settle", "amp_advance", "settle_factor", "amp_run", "FLAG_RANGE",
           "FLAG_CURRENT"]

FLAG_RANGE = 1
FLAG_CURRENT = 2


@njit(cache=True)
def settle_factor(params, dt, c_load):
    """``exp(-dt / (r c_load))``: the settling over a whole sample (0 when r = 0)."""
    r = params[5]
    return math.exp(-dt / (r * c_load)) if r > 0.0 else 0.0


@njit(cache=True)
def amp_step(params, v_out, v_in, dt, c_load):
    """Return ``(v_out_new, mean_current, flags)`` after one sample of length ``dt``."""
    return amp_step_settle(params, v_out, v_in, dt, c_load, settle_factor(params, dt, c_load))


@njit(cache=True)
def amp_step_settle(params, v_out, v_in, dt, c_load, settle):
    """:func:`amp_step` with ``settle = settle_factor(params, dt, c_load)`` computed once
    by the caller (a loop with a fixed step saves an exp per sample)."""
    return amp_advance(params[0], params[1], params[2], params[3], params[4], params[5],
                       v_out, v_in, dt, c_load, settle)


@njit(cache=True, inline="always")
def amp_advance(gain, offset, v_min, v_max, i_peak, r, v_out, v_in, dt, c_load, settle):
    """The step on scalars (what compiled loops call, with no array views per step)."""
    flags = 0
    target = gain * v_in + offset
    if target > v_max:
        target = v_max
        flags |= FLAG_RANGE
    elif target < v_min:
        target = v_min
        flags |= FLAG_RANGE
    err = target - v_out
    sgn = 1.0 if err >= 0.0 else -1.0
    slew = i_peak / c_load
    band = r * i_peak  # beyond this error the current is saturated
    over = abs(err) - band
    # the slew lasts over / slew; compared by a product so that no division sits on the
    # output's dependency chain
    if over >= slew * dt:
        v_new = v_out + sgn * slew * dt
        flags |= FLAG_CURRENT
    else:
        if over > 0.0:
            if r > 0.0:
                # with R0 = 0 any step slews at the limit; it only counts when the
                # slew cannot finish within the sample (the branch above)
                flags |= FLAG_CURRENT
            err_lin = sgn * band
            t_lin = dt - over / slew
        else:
            err_lin = err
            t_lin = dt
        if r > 0.0:
            decay = settle if t_lin == dt else math.exp(-t_lin / (r * c_load))
            v_new = target - err_lin * decay
        else:
            v_new = target
    return v_new, c_load * (v_new - v_out) / dt, flags


@njit(cache=True)
def amp_run(params, state, v_in, dt, c_load, v_out, current, flags):
    """Step over the command samples ``v_in``; ``state[0]`` is the output voltage."""
    v = state[0]
    settle = settle_factor(params, dt, c_load)
    for i in range(v_in.shape[0]):
        v, cur, fl = amp_step_settle(params, v, v_in[i], dt, c_load, settle)
        v_out[i] = v
        current[i] = cur
        flags[i] = fl
    state[0] = v
