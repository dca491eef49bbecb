"""Discrete controller blocks: PID family, LTI filters, moving sums, linear maps.

Each block is a small object that only stores its settings; a
:class:`~mechacell.control.graph.ControllerGraph` lays the blocks out as flat arrays
that one compiled function steps (:mod:`mechacell.control.kernels`). Every block can
also be run on its own over a sequence of inputs with :meth:`Controller.run`.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, require_finite, require_positive
from . import kernels as K
from . import layout as L

__all__ = ["Controller", "PIDParams", "PID", "P", "PD", "PI", "LTIBlock", "FIR", "Linear"]


class Controller(abc.ABC):
    """A block of a discrete controller.

    Life of a block:

    1. construct it with its settings (validated there);
    2. a graph calls :meth:`layout` once with the sample period ``h`` to get the
       compiled kind, the flat parameter vector and the initial state;
    3. the compiled graph steps it every sample; :meth:`run` does the same for the
       block alone, from its initial state.

    Hooks with defaults: :attr:`n_inputs`, :attr:`n_outputs`.
    """

    n_inputs: int = 1
    n_outputs: int = 1

    @property
    @abc.abstractmethod
    def kind(self) -> int:
        """The block kind of :mod:`~mechacell.control.kernels`."""

    @abc.abstractmethod
    def params(self, h: float) -> np.ndarray:
        """The flat parameter vector for sample period ``h`` [s]."""

    @abc.abstractmethod
    def initial_state(self) -> np.ndarray:
        """State at rest."""

    def layout(self, h: float):
        return self.kind, np.asarray(self.params(h), dtype=np.float64), np.asarray(
            self.initial_state(), dtype=np.float64)


@dataclass(frozen=True)
class PIDParams:
    """One parameter set of the ISA PID (eq. 52).

    ``u = Kp[(b SP - Y) + Td s/(1 + Td s/N) (c SP - Y) + 1/(Ti s) (SP - Y)]`` with output
    limits and back-calculation of time constant ``tt`` (``None``: ``sqrt(Ti Td)`` for a
    PID, ``Ti`` for a PI; ``inf``: no back-calculation). ``ti = inf`` removes the integral,
    ``td = 0`` the derivative.
    """

    kp: float
    ti: float = math.inf
    td: float = 0.0
    n: float = 10.0
    b: float = 1.0
    c: float = 0.0
    tt: float | None = None
    u_min: float = -math.inf
    u_max: float = math.inf

    def __post_init__(self):
        require_finite("kp", self.kp)
        if not (self.ti > 0):
            raise InputError(f"ti must be > 0 (inf for no integral), got {self.ti!r}")
        require_positive("td", self.td, allow_zero=True)
        require_positive("n", self.n)
        require_finite("b", self.b)
        require_finite("c", self.c)
        if self.tt is not None and not self.tt > 0:
            raise InputError(f"tt must be > 0 (inf for no back-calculation), got {self.tt!r}")
        if math.isnan(self.u_min) or math.isnan(self.u_max) or self.u_min >= self.u_max:
            raise InputError(f"PID limits need u_min < u_max, got [{self.u_min}, {self.u_max}]")

    @property
    def tracking_time(self) -> float:
        if self.tt is not None:
            return self.tt
        if math.isinf(self.ti):
            return 0.0
        return math.sqrt(self.ti * self.td) if self.td > 0 else self.ti

    def frequency_response(self, freqs_hz, h: float) -> np.ndarray:
        """Complex gain from the error ``-Y`` to ``u`` of the discrete law the kernel runs
        (set point held), at ``freqs_hz`` for sample period ``h``: ::

            C(z) = Kp [1 + (h/Ti) / (z - 1) + N a (z - 1) / (z - a)],  a = Td / (Td + N h)
        """
        return self.response_at(np.exp(2j * np.pi * np.asarray(freqs_hz, dtype=float) * h), h)

    def response_at(self, z, h: float) -> np.ndarray:
        """:meth:`frequency_response` at the points ``z = exp(j w h)`` (a search that
        evaluates many sets on one grid computes them once)."""
        c = np.ones_like(z)
        if math.isfinite(self.ti):
            c = c + (h / self.ti) / (z - 1)
        if self.td > 0:
            a = self.td / (self.td + self.n * h)
            c = c + self.n * a * (z - 1) / (z - a)
        return self.kp * c

    def polynomials(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """Numerator and denominator of :meth:`frequency_response`'s ``C(z)``, highest
        power first."""
        integ = math.isfinite(self.ti)
        num, den = np.array([1.0]), np.array([1.0])
        if integ:                       # 1 + (h/Ti)/(z - 1)
            num, den = np.array([1.0, -1.0 + h / self.ti]), np.array([1.0, -1.0])
        if self.td > 0:                 # + N a (z - 1)/(z - a)
            a = self.td / (self.td + self.n * h)
            pole = np.array([1.0, -a])
            # np.convolve, not np.polymul: the same products without polymul's poly1d
            # objects, which cost more than the arithmetic (a tuning search calls this
            # about 10^5 times); both terms have the same length here
            deriv = self.n * a * np.convolve([1.0, -1.0], den)
            num = np.convolve(num, pole) + deriv
            den = np.convolve(den, pole)
        return self.kp * num, den

    def transfer_function(self, h: float):
        """The same law as a discrete ``control.TransferFunction`` (period ``h``)."""
        import control

        num, den = self.polynomials(h)
        return control.tf(num, den, h)

    def vector(self, h: float) -> list[float]:
        """The set as the compiled PID reads it at sample period ``h``
        (:data:`.layout.PID_SET` slots, filled by name)."""
        tt = self.tracking_time
        has_i = self.ti > 0 and not math.isinf(self.ti)
        ki = self.kp * h / self.ti if has_i else 0.0
        ad = self.td / (self.td + self.n * h) if self.td > 0 else 0.0
        relax = 1.0 - math.exp(-h / tt) if has_i and tt > 0 and not math.isinf(tt) else 0.0
        out = [0.0] * L.PID_SET
        for slot, v in ((L.KP, self.kp), (L.KI, ki), (L.AD, ad), (L.BD, self.kp * self.n * ad),
                        (L.B_WEIGHT, self.b), (L.C_WEIGHT, self.c), (L.RELAX, relax),
                        (L.U_MIN, self.u_min), (L.U_MAX, self.u_max),
                        (L.HAS_I, 1.0 if has_i else 0.0)):
            out[slot] = float(v)
        return out


class PID(Controller):
    """ISA PID with bumpless switching between two parameter sets.

    Inputs ``[set point, measurement]``. ``switch_times`` [s] toggle between ``params``
    and ``alternate``; at each switch the integral is set so the output carries on from
    its last value (bumpless transfer).

    Examples
    --------
    >>> pid = PID(PIDParams(kp=2.0, ti=0.01, td=1e-3, n=10, b=1.0, c=0.0))
    >>> from mechacell.control import run_block
    >>> u, flags = run_block(pid, [[1.0, 0.0]] * 5, h=1e-4)
    """

    n_inputs = 2
    kind = K.PID

    def __init__(self, params: PIDParams, alternate: PIDParams | None = None,
                 switch_times=()):
        self.params_a = params
        self.params_b = alternate if alternate is not None else params
        times = [require_finite("switch time", t) for t in switch_times]
        if any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise InputError(f"switch times must increase, got {times}")
        if times and alternate is None:
            raise InputError("switch times need an alternate parameter set")
        self.switch_times = tuple(times)
        self.switchable = alternate is not None

    def params(self, h):
        return self.params_a.vector(h) + self.params_b.vector(h) + [
            len(self.switch_times), *self.switch_times]

    def initial_state(self):
        return np.zeros(K.PID_NSTATE)


def P(kp: float, **limits) -> PID:
    """Proportional controller (a PID without integral and derivative)."""
    return PID(PIDParams(kp=kp, **limits))


def PD(kp: float, td: float, n: float = 10.0, c: float = 1.0, **limits) -> PID:
    """Proportional-derivative controller with derivative filter ``N``."""
    return PID(PIDParams(kp=kp, td=td, n=n, c=c, **limits))


def PI(kp: float, ti: float, tt: float | None = None, **limits) -> PID:
    """Proportional-integral controller with back-calculation time ``tt``."""
    return PID(PIDParams(kp=kp, ti=ti, tt=tt, **limits))


class LTIBlock(Controller):
    """A linear filter, observer or compensator given as a python-control system.

    A continuous system is discretised at the graph's period (``method``: ``"tustin"``
    by default, or any method of ``control.sample_system``); a discrete one must have
    the graph's period.
    """

    kind = K.LTI

    def __init__(self, system, method: str = "tustin"):
        import control

        self.system = control.ss(system)
        self.method = method
        self.n_inputs = self.system.ninputs
        self.n_outputs = self.system.noutputs

    def discrete(self, h: float):
        import control

        sys = self.system
        if sys.nstates == 0:
            return sys  # a static gain is the same in any time base
        if sys.dt is None or control.isctime(sys, strict=True):
            return control.sample_system(sys, h, method=self.method)
        if not math.isclose(sys.dt, h, rel_tol=1e-9):
            raise InputError(f"discrete block has dt = {sys.dt}, graph has {h}")
        return sys

    def params(self, h):
        d = self.discrete(h)
        return L.lti_pack(d.A, d.B, d.C, d.D)

    def initial_state(self):
        return np.zeros(2 * self.system.nstates)  # state and a scratch copy


class FIR(Controller):
    """Weighted moving sum ``y_k = sum_i w_i u_(k-i)`` (a distributed delay)."""

    kind = K.FIR

    def __init__(self, weights):
        w = np.asarray(weights, dtype=float).ravel()
        if w.size == 0 or not np.all(np.isfinite(w)):
            raise InputError("FIR weights must be a non-empty finite vector")
        self.weights = w

    def params(self, h):
        return np.concatenate([[self.weights.size], self.weights])

    def initial_state(self):
        return np.zeros(1 + self.weights.size)

    def statespace(self, h: float):
        """The same sum as a discrete ``control.StateSpace`` (period ``h``): a shift
        register of the last ``len(w) - 1`` inputs."""
        import control

        w = self.weights
        n = w.size - 1
        if n == 0:
            return control.ss([], [], [], [[w[0]]], h)
        a = np.eye(n, k=-1)
        b = np.zeros((n, 1))
        b[0, 0] = 1.0
        return control.ss(a, b, w[1:][None, :], [[w[0]]], h)


class Linear(Controller):
    """Static map ``y = clip(W u + bias, lo, hi)``: sums, gains, kinematic transforms."""

    kind = K.LIN

    def __init__(self, matrix, bias=None, lo=None, hi=None):
        w = np.atleast_2d(np.asarray(matrix, dtype=float))
        if not np.all(np.isfinite(w)):
            raise InputError("Linear matrix must be finite")
        self.matrix = w
        self.n_outputs, self.n_inputs = w.shape
        self.bias = np.zeros(self.n_outputs) if bias is None else np.asarray(bias, float)
        self.lo = np.full(self.n_outputs, -np.inf) if lo is None else np.asarray(lo, float)
        self.hi = np.full(self.n_outputs, np.inf) if hi is None else np.asarray(hi, float)
        if np.any(self.lo >= self.hi):
            raise InputError("Linear limits need lo < hi")

    def params(self, h):
        return L.lin_pack(self.matrix, self.bias, self.lo, self.hi)

    def initial_state(self):
        return np.zeros(0)
