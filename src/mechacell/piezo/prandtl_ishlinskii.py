"""Prandtl–Ishlinskii hysteresis: a weighted sum of play operators, and its exact inverse.

``x = x0 + Σ_i w_i F_{r_i}[v]`` with play operators
``F_r[v](t) = max(v(t) - r, min(v(t) + r, F_r[v](t-1)))`` and thresholds
``0 = r_0 < r_1 < ... < r_{n-1}`` (the r = 0 operator is the input itself, the linear
part). With ``w_0 > 0`` and every other weight ``≥ 0`` the model is strictly increasing
in the present input for any history, so it has an exact inverse: per sample the output
is a piecewise-linear increasing function of the new input, solved between its
breakpoints ``z_i ± r_i`` (:func:`pi_inverse`). The weights enter linearly, so a fit is
one constrained linear least-squares problem (Kuhnen 2003). :class:`PIModel` adds an
asymmetric (polynomial input function) and a rate-dependent (input lag) form.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..errors import InputError
from .hysteresis import HysteresisModel

__all__ = ["PrandtlIshlinskii", "PIModel", "PIHysteresis", "pi_run", "pi_inverse",
           "play_matrix", "lag_input", "unlag_input", "pi_chain_step", "MAX_PLAYS"]


@njit(cache=True)
def _advance(r, z, v):
    """Move every play operator's state to the input ``v`` (in place)."""
    for i in range(r.size):
        if z[i] < v - r[i]:
            z[i] = v - r[i]
        elif z[i] > v + r[i]:
            z[i] = v + r[i]


@njit(cache=True)
def play_matrix(r, z0, v):
    """Every play operator's output over the record: shape (len(v), len(r))."""
    out = np.empty((v.size, r.size))
    z = z0.copy()
    for k in range(v.size):
        _advance(r, z, v[k])
        out[k] = z
    return out


@njit(cache=True)
def pi_run(r, w, z0, v):
    """The model's output (without offset) and the final operator states."""
    y = np.empty(v.size)
    z = z0.copy()
    for k in range(v.size):
        _advance(r, z, v[k])
        y[k] = np.dot(w, z)
    return y, z


@njit(cache=True)
def _output_at(r, w, z, v):
    acc = 0.0
    for i in range(r.size):
        zi = z[i]
        if zi < v - r[i]:
            zi = v - r[i]
        elif zi > v + r[i]:
            zi = v + r[i]
        acc += w[i] * zi
    return acc


@njit(cache=True)
def pi_inverse(r, w, z0, y):
    """The input that makes the model give ``y`` (without offset), sample by sample, and
    the final states: exact, by solving the piecewise-linear increasing output between
    its breakpoints."""
    n = r.size
    v = np.empty(y.size)
    z = z0.copy()
    bp = np.empty(2 * n)
    fb = np.empty(2 * n)
    for k in range(y.size):
        for i in range(n):
            bp[2 * i] = z[i] - r[i]
            bp[2 * i + 1] = z[i] + r[i]
        bp.sort()
        for j in range(2 * n):
            fb[j] = _output_at(r, w, z, bp[j])
        target = y[k]
        slope_lo = 0.0
        slope_hi = 0.0
        for i in range(n):
            slope_hi += w[i]       # beyond every breakpoint each play follows v
            slope_lo += w[i]
        if target <= fb[0]:
            vk = bp[0] + (target - fb[0]) / slope_lo
        elif target >= fb[2 * n - 1]:
            vk = bp[2 * n - 1] + (target - fb[2 * n - 1]) / slope_hi
        else:
            j = 0
            while fb[j + 1] < target:
                j += 1
            span = fb[j + 1] - fb[j]
            vk = bp[j] if span <= 0 else bp[j] + (target - fb[j]) / span * (bp[j + 1] - bp[j])
        _advance(r, z, vk)
        v[k] = vk
    return v, z


@dataclass(frozen=True, eq=False)
class PrandtlIshlinskii:
    """Classical PI: thresholds [V], weights [m/V], offset [m], initial operator states.

    The initial states default to the first input (the actuator at rest at ``v[0]``).
    """

    thresholds: np.ndarray
    weights: np.ndarray
    offset: float = 0.0
    z0: np.ndarray | None = field(default=None)

    def __post_init__(self):
        r = np.ascontiguousarray(self.thresholds, dtype=float)
        w = np.ascontiguousarray(self.weights, dtype=float)
        if r.ndim != 1 or r.shape != w.shape or r.size < 1:
            raise InputError("thresholds and weights must be 1-D and of one length")
        if not (np.all(np.isfinite(r)) and np.all(np.isfinite(w))):
            raise InputError("thresholds and weights must be finite")
        if r[0] != 0 or np.any(np.diff(r) <= 0):
            raise InputError("thresholds must start at 0 and increase")
        object.__setattr__(self, "thresholds", r)
        object.__setattr__(self, "weights", w)

    @property
    def invertible(self) -> bool:
        return bool(self.weights[0] > 0 and np.all(self.weights[1:] >= 0))

    def _z0(self, v0: float) -> np.ndarray:
        if self.z0 is not None:
            return np.ascontiguousarray(self.z0, dtype=float)
        return np.full(self.thresholds.size, float(v0))

    def run(self, v) -> np.ndarray:
        """Displacement [m] for voltage samples ``v`` [V]."""
        v = np.ascontiguousarray(v, dtype=float)
        y, _ = pi_run(self.thresholds, self.weights, self._z0(v[0]), v)
        return self.offset + y

    def inverse(self, x, v0: float | None = None) -> np.ndarray:
        """The voltage [V] that makes the model follow ``x`` [m] exactly (feedforward),
        the operators starting at rest at ``v0`` (default: the inverse's first input)."""
        if not self.invertible:
            raise InputError("this PI model has a non-positive weight: not invertible")
        x = np.ascontiguousarray(x, dtype=float) - self.offset
        if v0 is None:     # at rest: every state at the input, so x0 = Σw v0
            v0 = float(x[0] / self.weights.sum())
        v, _ = pi_inverse(self.thresholds, self.weights, self._z0(v0), x)
        return v


@njit(cache=True)
def _lag(v, a):
    out = np.empty(v.size)
    s = v[0]
    for k in range(v.size):
        s = a * s + (1.0 - a) * v[k]
        out[k] = s
    return out


def lag_input(v, tau: float, dt: float) -> np.ndarray:
    """First-order lag of the input (time constant ``tau``), starting at rest at v[0]."""
    v = np.ascontiguousarray(v, dtype=float)
    return v.copy() if tau <= 0 else _lag(v, float(np.exp(-dt / tau)))


def unlag_input(u, tau: float, dt: float) -> np.ndarray:
    """The exact inverse of :func:`lag_input`: the input whose lag is ``u``."""
    u = np.ascontiguousarray(u, dtype=float)
    if tau <= 0:
        return u.copy()
    a = float(np.exp(-dt / tau))
    v = np.empty_like(u)
    v[0] = u[0]
    v[1:] = (u[1:] - a * u[:-1]) / (1.0 - a)
    return v


@njit(cache=True)
def _poly_inverse(r, w, z0, y, c2, c3, vc, lo, hi):
    """Per sample, the input where the PI plus the polynomial reaches ``y`` (bisection:
    the sum is increasing on [lo, hi] when the fit was accepted)."""
    v = np.empty(y.size)
    z = z0.copy()
    for k in range(y.size):
        a, b = lo, hi
        for _ in range(80):
            mid = 0.5 * (a + b)
            d = mid - vc
            f = _output_at(r, w, z, mid) + c2 * d * d + c3 * d * d * d
            if f < y[k]:
                a = mid
            else:
                b = mid
        vk = 0.5 * (a + b)
        _advance(r, z, vk)
        v[k] = vk
    return v, z


@dataclass(frozen=True, eq=False)
class PIModel:
    """A fitted PI-family model: ``x = x0 + PI[u] + c2 (u - vc)² + c3 (u - vc)³`` with
    ``u`` the input lagged by ``tau``.

    - ``pi``: classical (c2 = c3 = tau = 0);
    - ``pi-asymmetric``: the polynomial input function makes rising and falling
      branches differ in shape (the asymmetric PI of Jiang & Ji, in its polynomial
      form);
    - ``pi-rate``: the input lag widens the loop with frequency (a Hammerstein
      rate-dependent form, not the rate-dependent thresholds of Al Janaideh et al.).

    The inverse is exact: the lag's inverse after the PI's (a per-sample solve).
    """

    kind: str
    pi: PrandtlIshlinskii
    c2: float = 0.0
    c3: float = 0.0
    vc: float = 0.0
    tau: float = 0.0
    v_range: tuple[float, float] = (-np.inf, np.inf)

    def run(self, v, dt: float) -> np.ndarray:
        """Displacement [m] for voltage samples ``v`` [V] at step ``dt`` [s]."""
        u = lag_input(v, self.tau, dt)
        d = u - self.vc
        return self.pi.run(u) + self.c2 * d * d + self.c3 * d * d * d

    def inverse(self, x, dt: float) -> np.ndarray:
        """The voltage [V] that makes the model follow ``x`` [m] exactly."""
        if self.c2 == 0 and self.c3 == 0:
            u = self.pi.inverse(x)
        else:
            from scipy.optimize import brentq

            x = np.ascontiguousarray(x, dtype=float) - self.pi.offset
            lo, hi = self.v_range
            span = hi - lo
            total = float(self.pi.weights.sum())

            def at_rest(v0):          # every operator state at the input
                d = v0 - self.vc
                return total * v0 + self.c2 * d * d + self.c3 * d * d * d - x[0]

            v0 = (self.pi.z0[0] if self.pi.z0 is not None
                  else brentq(at_rest, lo - span, hi + span))
            z0 = self.pi._z0(v0)
            u, _ = _poly_inverse(self.pi.thresholds, self.pi.weights, z0, x, self.c2,
                                 self.c3, self.vc, lo - span, hi + span)
        return unlag_input(u, self.tau, dt)


#: play operators a simulator chain can hold (the chain's parameter row has room for them)
MAX_PLAYS = 24


@njit(cache=True)
def pi_chain_step(r, w, n, z, u0, v0, v1, lag_a, lag_b, c2, c3, vc):
    """One step of the voltage modifier: the lagged input (first-order hold, as the
    Bouc-Wen's), the plays moved to it (``z`` in place), the output. Returns (y, u1)."""
    u1 = lag_a * u0 + (1.0 - lag_b) * v1 - (lag_a - lag_b) * v0
    acc = 0.0
    for i in range(n):
        lo = u1 - r[i]
        hi = u1 + r[i]
        zi = z[i]
        if zi < lo:
            zi = lo
        elif zi > hi:
            zi = hi
        z[i] = zi
        acc += w[i] * zi
    d = u1 - vc
    return acc + c2 * d * d + c3 * d * d * d, u1


class PIHysteresis(HysteresisModel):
    """A PI-family model as the actuator chain's hysteresis: a voltage modifier, its
    output the effective voltage the linear stack sees (a static gain near 1).

    Parameters
    ----------
    thresholds, weights
        Play radii [V] (the first 0) and weights (dimensionless; their sum the static
        gain of the modifier).
    c2, c3, vc
        The asymmetric form's polynomial [1/V, 1/V²] about ``vc`` [V].
    tau
        The rate form's input lag [s].
    """

    def __init__(self, thresholds, weights, c2: float = 0.0, c3: float = 0.0,
                 vc: float = 0.0, tau: float = 0.0):
        pi = PrandtlIshlinskii(thresholds, weights)
        if pi.weights.size > MAX_PLAYS:
            raise InputError(f"a simulator chain holds at most {MAX_PLAYS} play operators, "
                             f"got {pi.weights.size}")
        if not pi.invertible:
            raise InputError("the PI weights must be > 0 (linear) and >= 0 (plays)")
        for name, val in (("c2", c2), ("c3", c3), ("vc", vc), ("tau", tau)):
            if not np.isfinite(val):
                raise InputError(f"PI {name} must be finite, got {val!r}")
        if tau < 0:
            raise InputError(f"PI tau must be >= 0, got {tau!r}")
        self.r, self.w = pi.thresholds, pi.weights
        self.c2, self.c3, self.vc, self.tau = float(c2), float(c3), float(vc), float(tau)

    @classmethod
    def from_fit(cls, model: PIModel, gain_m_per_v: float) -> PIHysteresis:
        """A fitted displacement model (:class:`PIModel`, metres) as a voltage modifier
        for a stack of gain ``gain_m_per_v`` (its offset is the sensor's, dropped)."""
        g = float(gain_m_per_v)
        if not (np.isfinite(g) and g > 0):
            raise InputError(f"the stack gain must be > 0, got {gain_m_per_v!r}")
        return cls(model.pi.thresholds, model.pi.weights / g, model.c2 / g, model.c3 / g,
                   model.vc, model.tau)

    @property
    def static_gain(self) -> float:
        """The modifier's slope at rest (the sum of the weights)."""
        return float(self.w.sum())

    def toml_section(self, comment: str = "") -> str:
        """The ``[hysteresis]`` section of an actuator file that loads this modifier."""
        fmt = ", ".join
        lines = [f"# {ln}" for ln in comment.splitlines()] if comment else []
        lines += ["[hysteresis]", 'model = "pi"',
                  f"thresholds_v = [{fmt(repr(float(v)) for v in self.r)}]",
                  f"weights = [{fmt(repr(float(v)) for v in self.w)}]"]
        for key, val in (("c2_per_v", self.c2), ("c3_per_v2", self.c3), ("vc_v", self.vc),
                         ("tau_s", self.tau)):
            if val:
                lines.append(f"{key} = {float(val)!r}")
        return "\n".join(lines) + "\n"

    def param_vector(self) -> np.ndarray:
        out = np.zeros(5 + 2 * MAX_PLAYS)
        out[:5] = (self.w.size, self.tau, self.c2, self.c3, self.vc)
        out[5:5 + self.r.size] = self.r
        out[5 + MAX_PLAYS:5 + MAX_PLAYS + self.w.size] = self.w
        return out

    def initial_state(self, v0: float = 0.0) -> np.ndarray:
        """``[last input, lagged input, play states...]`` at rest at ``v0``."""
        return np.full(2 + self.w.size, float(v0))

    def rest_output(self, v0: float) -> float:
        d = v0 - self.vc
        return float(self.w.sum() * v0 + self.c2 * d * d + self.c3 * d * d * d)

    def run(self, v, dt: float, state: np.ndarray | None = None):
        from .boucwen_kernel import lag_coeffs

        v = np.ascontiguousarray(v, dtype=float)
        st = self.initial_state(v[0]) if state is None else np.array(state, dtype=float)
        a, b = lag_coeffs(self.tau, dt)
        y = np.empty(v.size)
        z = st[2:].copy()
        v0, u0 = st[0], st[1]
        for k in range(v.size):
            y[k], u0 = pi_chain_step(self.r, self.w, self.w.size, z, u0, v0, v[k], a, b,
                                     self.c2, self.c3, self.vc)
            v0 = v[k]
        return y, np.concatenate([[v0, u0], z])
