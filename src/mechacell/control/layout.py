"""The layout of the flat arrays the compiled controller blocks read: one name per slot.

:mod:`.blocks` packs a block's parameters by these names, :mod:`.kernels` reads them by
the same names, and the C emitter (:mod:`mechacell.codegen.cblocks`) unpacks them with
the same functions, so no side writes a slot number of its own. Numba freezes
module-level ints into the compiled code: a name costs nothing.
"""

from __future__ import annotations

import numpy as np

from ..jit import njit

__all__ = ["PID_SET", "PID_NSTATE", "PID_SWITCHES", "LTI_HEADER", "LIN_HEADER",
           "lti_offsets", "lti_pack", "lti_unpack", "lin_offsets", "lin_pack", "lin_unpack",
           "pid_sets"]

# --- one PID parameter set, the sample period folded in (``PIDParams.vector``) ----------
KP = 0          # proportional gain
KI = 1          # integral gain Kp h / Ti
AD = 2          # the derivative's pole Td / (Td + N h)
BD = 3          # its gain Kp N Td / (Td + N h)
B_WEIGHT = 4    # set-point weight of the proportional part
C_WEIGHT = 5    # set-point weight of the derivative part
RELAX = 6       # back-calculation 1 - exp(-h / Tt)
U_MIN = 7       # output limits
U_MAX = 8
HAS_I = 9       # 1 where there is integral action (Ti > 0)
PID_SET = 10
#: a PID's parameters: set A, set B, then the number of switches and their times
PID_SWITCHES = 2 * PID_SET

# --- a PID's state -----------------------------------------------------------------------
S_INTEGRAL = 0      # the integral part
S_DERIVATIVE = 1    # the filtered derivative part
S_ERROR = 2         # the previous derivative error c sp - y
S_SET = 3           # the active set (0: A, 1: B)
S_OUTPUT = 4        # the previous output
S_STARTED = 5       # 1 once the first sample has run
S_SWITCH = 6        # the index of the next switch
PID_NSTATE = 7

# --- a discrete state space: [nx, nu, ny, A, B, C, D] (row-major) -----------------------
LTI_HEADER = 3
# --- a clipped linear map: [ny, nu, W, bias, lo, hi] ------------------------------------
LIN_HEADER = 2


@njit(cache=True, nogil=True)
def lti_offsets(nx, nu, ny):
    """Where A, B, C and D start in an LTI block's parameters, and where they end."""
    ao = LTI_HEADER
    bo = ao + nx * nx
    co = bo + nx * nu
    do = co + ny * nx
    return ao, bo, co, do, do + ny * nu


def lti_pack(a, b, c, d) -> np.ndarray:
    """An LTI block's parameters from its matrices."""
    ny, nx = np.shape(c)
    nu = np.shape(b)[1]
    return np.concatenate([[nx, nu, ny], np.ravel(a), np.ravel(b), np.ravel(c),
                           np.ravel(d)])


def lti_unpack(p):
    """``(nx, nu, ny, A, B, C, D)`` of an LTI block's parameters, each matrix flat."""
    nx, nu, ny = (int(v) for v in p[:LTI_HEADER])
    ao, bo, co, do, end = lti_offsets(nx, nu, ny)
    return nx, nu, ny, p[ao:bo], p[bo:co], p[co:do], p[do:end]


@njit(cache=True, nogil=True)
def lin_offsets(ny, nu):
    """Where W, the bias and the limits start in a linear map's parameters."""
    wo = LIN_HEADER
    bo = wo + ny * nu
    lo = bo + ny
    return wo, bo, lo, lo + ny, lo + 2 * ny


def lin_pack(w, bias, lo, hi) -> np.ndarray:
    ny, nu = np.shape(w)
    return np.concatenate([[ny, nu], np.ravel(w), bias, lo, hi])


def lin_unpack(p):
    """``(ny, nu, W, bias, lo, hi)`` of a linear map's parameters, W flat."""
    ny, nu = (int(v) for v in p[:LIN_HEADER])
    wo, bo, lo, ho, end = lin_offsets(ny, nu)
    return ny, nu, p[wo:bo], p[bo:lo], p[lo:ho], p[ho:end]


def pid_sets(p) -> np.ndarray:
    """A PID's two parameter sets (2, :data:`PID_SET`)."""
    return np.asarray(p[:PID_SWITCHES]).reshape(2, PID_SET)
