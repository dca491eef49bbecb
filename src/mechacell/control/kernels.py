"""Compiled steps of the discrete controller blocks and of a whole controller graph.

A controller is a small data-flow graph evaluated once per sample: a *bus* of float64
signals holds the measurements, the references and every block's outputs; each block
reads bus slots and writes its outputs to its own slots. Blocks are stored as flat
arrays (kind, parameter/state offsets, input slots, output slots) so one compiled
function evaluates any graph, and the simulation engine can call it inside its loop.

Block kinds and their parameter layouts (``p`` = this block's parameters):

``LTI``   discrete state space: ``p = [nx, nu, ny, A, B, C, D]`` (row-major),
          ``x+ = A x + B u``, ``y = C x + D u``.
``PID``   ISA PID of eq. 52 with set-point weights, filtered derivative and
          back-calculation, two parameter sets and bumpless switching; inputs
          ``[sp, y]``: see :func:`pid_step`.
``FIR``   weighted moving sum over the last ``n`` inputs: ``p = [n, w0 .. w(n-1)]``
          (the active resonator's distributed delay).
``LIN``   ``y = clip(W u + bias, lo, hi)``: ``p = [ny, nu, W, bias, lo, hi]``.
"""

from __future__ import annotations

import math

from numba import types
from numba.extending import overload

from ..jit import njit
from . import layout as L
from .layout import PID_NSTATE, PID_SET, lin_offsets, lti_offsets

__all__ = ["LTI", "PID", "FIR", "LIN", "PID_SET", "PID_NSTATE", "pid_step", "graph_step",
           "controller_step"]

LTI, PID, FIR, LIN = 0, 1, 2, 3

FLAG_SATURATED = 1


@njit(cache=True, nogil=True)
def pid_step(p, s, sp, y, t, h):
    """One PID sample; returns ``(u, saturated)``.

    ``p = [set A, set B, n_switch, t_switch_1 .. t_switch_n]``; the active set
    toggles at each switch time, and the integral is reset so that the output is the
    same as one sample before (bumpless transfer). A set is :data:`PID_SET` numbers
    (``PIDParams.vector(h)``): no integral action without Ti, no derivative without Td,
    no back-calculation without Tt.

    Discretisation (Astrom and Hagglund): forward difference for the integral, backward
    difference for the filtered derivative ``Td s / (1 + Td s / N)``, an exact first-order
    relaxation for the back-calculation.
    """
    n_switch = int(p[L.PID_SWITCHES])
    switched = False
    k = int(s[L.S_SWITCH])
    while k < n_switch and t >= p[L.PID_SWITCHES + 1 + k] - 1e-12 * h:
        s[L.S_SET] = 1.0 - s[L.S_SET]
        k += 1
        switched = True
    s[L.S_SWITCH] = k
    o = PID_SET * int(s[L.S_SET])
    kp, ki, ad, bd = p[o + L.KP], p[o + L.KI], p[o + L.AD], p[o + L.BD]
    b, c, relax = p[o + L.B_WEIGHT], p[o + L.C_WEIGHT], p[o + L.RELAX]
    umin, umax, has_i = p[o + L.U_MIN], p[o + L.U_MAX], p[o + L.HAS_I]
    ed = c * sp - y
    if s[L.S_STARTED] == 0.0:
        s[L.S_ERROR] = ed
        s[L.S_STARTED] = 1.0
    if ad > 0.0:
        s[L.S_DERIVATIVE] = ad * s[L.S_DERIVATIVE] - bd * (s[L.S_ERROR] - ed)
    else:
        s[L.S_DERIVATIVE] = 0.0
    s[L.S_ERROR] = ed
    prop = kp * (b * sp - y)
    if switched:
        s[L.S_INTEGRAL] = s[L.S_OUTPUT] - prop - s[L.S_DERIVATIVE]
    v = prop + s[L.S_INTEGRAL] + s[L.S_DERIVATIVE]
    u = min(max(v, umin), umax)
    if has_i > 0.0:
        s[L.S_INTEGRAL] += ki * (sp - y)
        # relax toward the limit over tt; 1 - exp(-h/tt) ~ h/tt for tt >> h, and unlike
        # h/tt it never overshoots when tt is shorter than a sample
        s[L.S_INTEGRAL] += relax * (u - v)
    s[L.S_OUTPUT] = u
    return u, u != v


@njit(cache=True, nogil=True)
def _flat_affine(p, m_off, n_off, rows, s, bus, inp, out, out0):
    """out[out0 + i] = M[i] . s + N[i] . bus[inp], M and N stored row-major in ``p``."""
    nx = s.shape[0]
    nu = inp.shape[0]
    for i in range(rows):
        acc = 0.0
        for j in range(nx):
            acc += p[m_off + i * nx + j] * s[j]
        for j in range(nu):
            acc += p[n_off + i * nu + j] * bus[inp[j]]
        out[out0 + i] = acc


@njit(cache=True, nogil=True)
def _lti_step(p, s, bus, inp, out0):
    nx, nu, ny = int(p[0]), int(p[1]), int(p[2])
    ao, bo, co, do, _ = lti_offsets(nx, nu, ny)
    x = s[:nx]
    _flat_affine(p, co, do, ny, x, bus, inp, bus, out0)
    # x+ = A x + B u, into the scratch copy held after the state, then back
    _flat_affine(p, ao, bo, nx, x, bus, inp, s, nx)
    for i in range(nx):
        s[i] = s[nx + i]


@njit(cache=True, nogil=True)
def _fir_step(p, s, u):
    n = int(p[0])
    pos = int(s[0])
    s[1 + pos] = u
    acc = 0.0
    for i in range(n):
        j = pos - i
        if j < 0:
            j += n
        acc += p[1 + i] * s[1 + j]
    pos += 1
    if pos >= n:
        pos = 0
    s[0] = pos
    return acc


@njit(cache=True, nogil=True)
def _lin_step(p, bus, inp, out0):
    ny, nu = int(p[0]), int(p[1])
    wo, bo, lo, ho, _ = lin_offsets(ny, nu)
    for i in range(ny):
        acc = p[bo + i]
        for j in range(nu):
            acc += p[wo + i * nu + j] * bus[inp[j]]
        bus[out0 + i] = min(max(acc, p[lo + i]), p[ho + i])


@njit(cache=True, nogil=True)
def graph_step(t, h, bus, kinds, p_off, s_off, in_off, n_in, out_off, in_idx, params, state,
               flags):
    """Evaluate every block once, in order; ``flags[b]`` gets the block's limit flags."""
    for b in range(kinds.shape[0]):
        p = params[p_off[b]:p_off[b + 1]]
        s = state[s_off[b]:s_off[b + 1]]
        inp = in_idx[in_off[b]:in_off[b] + n_in[b]]
        kind = kinds[b]
        flags[b] = 0
        if kind == LTI:
            _lti_step(p, s, bus, inp, out_off[b])
        elif kind == PID:
            u, sat = pid_step(p, s, bus[inp[0]], bus[inp[1]], t, h)
            bus[out_off[b]] = u
            if sat:
                flags[b] = FLAG_SATURATED
        elif kind == FIR:
            bus[out_off[b]] = _fir_step(p, s, bus[inp[0]])
        else:
            _lin_step(p, bus, inp, out_off[b])
    return 0


def controller_step(blocks, state, k, t, h, bus, flags):
    """One controller sample inside compiled code, for either kind of controller:

    - ``blocks`` the arrays of a :class:`~mechacell.control.graph.CompiledGraph`: the
      graph is stepped by :func:`graph_step`;
    - ``blocks = (step, switch, read_flags, switch_k, switch_set)`` of exported C code
      (:class:`mechacell.codegen.CController`): ``step(state, bus)`` reads the
      inputs at the start of ``bus`` and writes the outputs after them, ``switch(state,
      set)`` is called at the samples ``switch_k`` (the last word of ``state`` counts the
      switches done), and ``read_flags(state, flags)`` gives the blocks' limit flags.

    The choice is made when the caller is compiled (by the type of ``blocks``), so the
    Python graph's loop pays nothing for the other kind.
    """
    raise NotImplementedError("controller_step runs inside compiled code only")


@overload(controller_step)
def _controller_step(blocks, state, k, t, h, bus, flags):
    if isinstance(blocks, types.BaseTuple) and isinstance(blocks.types[0],
                                                          types.ExternalFunctionPointer):
        def external(blocks, state, k, t, h, bus, flags):
            step, switch, read_flags, switch_k, switch_set = blocks
            last = state.shape[0] - 1
            done = int(state[last])
            while done < switch_k.shape[0] and k >= switch_k[done]:
                switch(state.ctypes, switch_set[done])
                done += 1
            state[last] = done
            step(state.ctypes, bus.ctypes)
            read_flags(state.ctypes, flags.ctypes)
        return external

    def python_graph(blocks, state, k, t, h, bus, flags):
        kinds, p_off, s_off, in_off, n_in, out_off, in_idx, params = blocks
        graph_step(t, h, bus, kinds, p_off, s_off, in_off, n_in, out_off, in_idx, params,
                   state, flags)
    return python_graph


@njit(cache=True, nogil=True)
def state_is_finite(state):
    for v in state:
        if not math.isfinite(v):
            return False
    return True


