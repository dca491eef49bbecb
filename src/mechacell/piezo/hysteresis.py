"""Bouc-Wen hysteresis family for piezo stacks (thesis Section I §3.1.2, eqs. 9–11).

The hysteresis acts as a voltage modifier ahead of the linear PEA (thesis §4.2.1): the
input voltage ``v_in`` becomes an effective voltage ``y`` that the linear model turns into
displacement. The same operator also works in displacement units (``y`` in metres) when
it is fitted straight to measured loops; the parameters then scale as
:meth:`BoucWen.rescaled_output` says.

Equations used, with ``'`` for d/dt::

    tau * u' = v_in - u                                                  (1)
    h'       = u' * [(alpha + delta*u) - beta*sign(u')*|h|^(n-1)*h - gamma*|h|^n]  (2)
    y        = k1 * u + h                                                (3)

* ``k1`` [-] weight of the linear path; ``alpha`` [-] hysteresis amplitude; ``beta``,
  ``gamma`` [V^-n] loop shape; ``n`` [-] smoothness (the thesis takes n = 1).
  Eq. 9 is (2)-(3) with ``delta = 0`` and ``tau = 0`` (then ``u = v_in``).
* Asymmetry (eq. 10). The printed term ``delta*v_in*sign(v_in')`` has units of V/s with
  ``delta`` in 1/s; it would add hysteresis in proportion to the *time* spent moving, so
  a slow loop would grow without bound. We scale it by |v_in'|, which gives
  ``delta*v_in*v_in'``: the hysteresis gain ``alpha`` grows with voltage, which is the
  thesis's stated cause (higher voltage, stiffer stack, larger hysteretic component at
  the top of the loop). ``delta`` is in 1/V.
* Rate dependence (eq. 11). ``(k1/tau) e^(-t/tau) v_in(t)`` is read as a convolution,
  the impulse response of a first-order lag ``1/(tau s + 1)``: the stack responds to its
  applied voltage through a polarisation that relaxes with time constant ``tau`` [s],
  eq. (1). At low frequency the loop is the rate-independent one; as frequency rises the
  effective voltage loses amplitude and gains phase, so the loop widens and the stroke
  shrinks, as the thesis measured (Figures 20, 28, 34, 44). The lag is put ahead of the
  whole operator, not on the linear path alone as eq. 11 prints it: with the hysteretic
  part instantaneous and the linear part lagged, a fast voltage step first moves a piezo
  (``alpha < 0``, below) the wrong way and the model has no stable inverse.

Loop direction. With ``alpha > 0``, ``h`` leads the input: a clockwise loop, as a
dissipative restoring force draws it. A piezo's displacement lags its voltage, a
counterclockwise loop, so piezo parameters have ``alpha < 0`` (and ``delta`` of the same
sign): the hysteretic voltage is subtracted, as eq. 12 subtracts ``v_H`` from
``k_amp v``. The substitution ``h -> -h`` maps ``(alpha, beta, gamma, delta)`` to
``(-alpha, beta, -gamma, -delta)``, so everything below holds for both signs.

Bound: with ``A = alpha + delta*v_in`` of one sign over the input range, ``beta > 0`` and
``beta + sign(A)*gamma > 0``, ``|h|`` never exceeds
``max(|h0|, (max|A| / (beta + sign(A)*gamma))^(1/n))`` (:meth:`BoucWen.h_bound`).
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, fields, replace

import numpy as np

from ..errors import ConvergenceError, InputError, require_finite, require_positive
from .boucwen_kernel import N_STATE, bw_inverse_run, bw_run

__all__ = ["HysteresisModel", "BoucWen", "VARIANTS", "as_samples"]


def as_samples(name: str, values, *, min_len: int = 1) -> np.ndarray:
    """A 1-D contiguous float64 array of finite values, or an :class:`InputError`."""
    arr = np.ascontiguousarray(np.asarray(values, dtype=np.float64).ravel())
    if arr.size < min_len:
        raise InputError(f"{name} needs at least {min_len} samples, got {arr.size}")
    bad = ~np.isfinite(arr)
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(f"{name} has a non-finite value {arr[i]!r} at sample {i}")
    return arr


class HysteresisModel(abc.ABC):
    """An operator from an input-voltage sequence to an effective output, with memory.

    Life of a model in a simulation:

    1. construct it with its parameters (validated there);
    2. :meth:`initial_state` once, at the first input sample;
    3. :meth:`run` on consecutive chunks of samples, passing the state it returned, so a
       long record can be processed in pieces with the same result as in one go;
    4. optionally :meth:`inverse` for a feedforward compensator.

    Compiled engines use :meth:`param_vector` and the state array directly.
    """

    @abc.abstractmethod
    def param_vector(self) -> np.ndarray:
        """The parameters as the float64 vector the compiled kernel takes."""

    @abc.abstractmethod
    def initial_state(self, v0: float = 0.0) -> np.ndarray:
        """State at rest with input ``v0`` (no hysteretic component yet)."""

    @abc.abstractmethod
    def run(self, v, dt: float, state: np.ndarray | None = None):
        """Return ``(y, state)`` for input samples ``v`` spaced ``dt`` seconds."""

    def inverse(self, y, dt: float, state: np.ndarray | None = None):
        """Return ``(v_in, state)`` that makes the model output ``y``; optional."""
        raise NotImplementedError(f"{type(self).__name__} has no inverse")

    def rest_output(self, v0: float) -> float:
        """The output at rest at input ``v0`` (no hysteretic part yet)."""
        return float(self.param_vector()[0] * v0)


#: Which parameters each named variant frees; the others stay at their neutral value.
VARIANTS: dict[str, tuple[str, ...]] = {
    "generalized": ("k1", "alpha", "beta", "gamma", "n"),
    "asymmetric": ("k1", "alpha", "beta", "gamma", "n", "delta"),
    "rate-dependent": ("k1", "alpha", "beta", "gamma", "n", "delta", "tau"),
}


@dataclass(frozen=True)
class BoucWen(HysteresisModel):
    """Generalized, asymmetric and rate-dependent Bouc-Wen model (module docstring).

    Parameters
    ----------
    k1, alpha, beta, gamma, n : float
        Linear weight, hysteresis amplitude, shape parameters and smoothness exponent.
    delta : float, default 0
        Asymmetry coefficient [1/V of input]; 0 gives the symmetric model.
    tau : float, default 0
        Time constant of the lag on the linear path [s]; 0 gives a rate-independent model.

    Examples
    --------
    >>> import numpy as np
    >>> bw = BoucWen(k1=1.0, alpha=-0.2, beta=0.016, gamma=-0.0107, n=1.0)
    >>> t = np.arange(0, 0.05, 1e-4)
    >>> y, state = bw.run(75 + 75 * np.sin(2 * np.pi * 50 * t), 1e-4)
    """

    k1: float
    alpha: float
    beta: float
    gamma: float
    n: float = 1.0
    delta: float = 0.0
    tau: float = 0.0

    def __post_init__(self):
        for f in fields(self):
            object.__setattr__(self, f.name, require_finite(f"bouc-wen {f.name}",
                                                            getattr(self, f.name)))
        require_positive("bouc-wen n", self.n)
        require_positive("bouc-wen tau", self.tau, allow_zero=True)

    @property
    def variant(self) -> str:
        """The smallest named variant that holds these parameters."""
        if self.tau > 0:
            return "rate-dependent"
        return "asymmetric" if self.delta != 0 else "generalized"

    def param_vector(self) -> np.ndarray:
        return np.array([self.k1, self.alpha, self.beta, self.gamma, self.n,
                         self.delta, self.tau], dtype=np.float64)

    def initial_state(self, v0: float = 0.0) -> np.ndarray:
        v0 = require_finite("initial input", v0)
        state = np.zeros(N_STATE)
        state[0] = v0
        state[2] = v0
        return state

    def _state(self, state, v):
        if state is None:
            return self.initial_state(v[0])
        state = np.array(state, dtype=np.float64)
        if state.shape != (N_STATE,) or not np.all(np.isfinite(state)):
            raise InputError(f"bouc-wen state must be {N_STATE} finite numbers, got {state!r}")
        return state

    def run(self, v, dt: float, state: np.ndarray | None = None):
        v = as_samples("input voltage", v)
        dt = require_positive("dt", dt)
        state = self._state(state, v)
        y = np.empty_like(v)
        bw_run(self.param_vector(), state, v, dt, y)
        return y, state

    def inverse(self, y, dt: float, state: np.ndarray | None = None, *, tol: float = 1e-10):
        """Input voltages that make the model output follow ``y`` (feedforward).

        The model must be invertible on the path: ``k1 + dh/dv_in > 0``, true for the
        physical parameter ranges (``k1 > 0`` and the bound of :meth:`h_bound`).
        Raises :class:`~mechacell.errors.ConvergenceError` when some sample has no
        solution.
        """
        y = as_samples("target output", y)
        dt = require_positive("dt", dt)
        if state is None:
            # start at rest where the linear path alone gives the first target
            if self.k1 <= 0:
                raise InputError("bouc-wen k1 must be > 0 to invert the model")
            state = self.initial_state(y[0] / self.k1)
        else:
            state = self._state(state, y)
        v = np.empty_like(y)
        scale = max(float(np.max(np.abs(y))), 1e-300)
        failures = bw_inverse_run(self.param_vector(), state, y, dt, v, tol * scale, 60)
        if failures:
            raise ConvergenceError(f"bouc-wen inverse did not converge on {failures} of {y.size} "
                             "samples: the model is not invertible there (k1 + dh/dv <= 0)")
        return v, state

    def h_bound(self, v_min: float, v_max: float, h0: float = 0.0) -> float:
        """Analytic bound of |h| for inputs in [v_min, v_max] (module docstring)."""
        a_lo = self.alpha + self.delta * v_min
        a_hi = self.alpha + self.delta * v_max
        sign = 1.0 if a_lo > 0 else -1.0
        shape = self.beta + sign * self.gamma
        if a_lo * a_hi <= 0 or self.beta <= 0 or shape <= 0:
            raise InputError("the bound needs alpha + delta*v_in of one sign over the input "
                             "range, beta > 0 and beta + sign(alpha)*gamma > 0")
        return max(abs(h0), (max(abs(a_lo), abs(a_hi)) / shape) ** (1.0 / self.n))

    def rescaled_output(self, scale: float) -> BoucWen:
        """The same operator with its output multiplied by ``scale`` (e.g. volts to metres).

        ``k1``, ``alpha``, ``delta`` and ``h`` scale with ``scale``; ``beta`` and ``gamma``
        with ``scale**(1-n)``.
        """
        s = require_positive("scale", scale)
        return replace(self, k1=self.k1 * s, alpha=self.alpha * s, delta=self.delta * s,
                       beta=self.beta * s ** (1 - self.n), gamma=self.gamma * s ** (1 - self.n))

    def rescaled_input(self, scale: float) -> BoucWen:
        """The operator ``B'`` with ``B'(scale * v) == B(v)`` (e.g. normalised to volts).

        ``k1``, ``alpha``, ``beta`` and ``gamma`` divide by ``scale``, ``delta`` by
        ``scale**2``; ``tau`` and ``h`` are unchanged.
        """
        s = require_positive("scale", scale)
        return replace(self, k1=self.k1 / s, alpha=self.alpha / s, delta=self.delta / (s * s),
                       beta=self.beta / s, gamma=self.gamma / s)

    def as_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}
