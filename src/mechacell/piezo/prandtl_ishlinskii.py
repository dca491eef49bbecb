"""Prandtl–Ishlinskii hysteresis: a weighted sum of play operators, and its exact inverse.

``x = x0 + Σ_i w_i F_{r_i}[v]`` with play operators
``F_r[v](t) = max(v(t) - r, min(v(t) + r, F_r[v](t-1)))`` and thresholds
``0 = r_0 < r_1 < ... < r_{n-1}`` (the r = 0 operator is the input itself, the linear
part). With ``w_0 > 0`` and every other weight ``≥ 0`` the model is strictly increasing
in the present input for any history, so it has an exact inverse: per sample the output
is a piecewise-linear increasing function of the new input, solved between its
breakpoints ``z_i ± r_i`` (:func:`pi_inverse`). The weights enter linearly, so a fit is
one constrained linear least-squares problem (Kuhnen 2003). :class:`PIModel` adds an
asymmetric (polynomial input function), a rate-dependent (input lag) and a generalized
form (plays on two envelopes, :class:`Envelope`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..io.files import toml_text
from ..jit import njit
from .boucwen_kernel import lag_coeffs
from .hysteresis import HysteresisModel

__all__ = ["PrandtlIshlinskii", "PIModel", "PIHysteresis", "Envelope", "pi_run",
           "pi_inverse", "play_matrix", "lag_input", "unlag_input", "pi_chain_step",
           "rest_states", "envelope_at", "envelope_pair", "play_clamp", "MAX_PLAYS",
           "NO_ENVELOPE", "ENV_LEN"]


#: the envelope's slots: centre and half-range of the input [V], then the rising branch's
#: steepness and shift and the falling branch's scale, steepness, shift and offset
#: (:class:`Envelope`); a half-range of 0 is no envelope (the classical play)
ENV_LEN = 8
#: the classical play's envelope slots
NO_ENVELOPE = np.zeros(ENV_LEN)


@njit(cache=True, inline="always")
def _branch(v, vc, h, a, b, c, e):
    return vc + h * (a * np.tanh(b * ((v - vc) / h - c)) / np.tanh(b) + e)


@njit(cache=True, inline="always")
def envelope_pair(v, vc, h, b_rise, c_rise, a_fall, b_fall, c_fall, e_fall):
    """The rising and falling envelopes at the input ``v`` (both ``v`` for ``h = 0``)."""
    if h <= 0.0:
        return v, v
    return (_branch(v, vc, h, 1.0, b_rise, c_rise, 0.0),
            _branch(v, vc, h, a_fall, b_fall, c_fall, e_fall))


@njit(cache=True, inline="always")
def envelope_at(env, v):
    """:func:`envelope_pair` with the envelope as its :data:`ENV_LEN` slots."""
    return envelope_pair(v, env[0], env[1], env[2], env[3], env[4], env[5], env[6], env[7])


@njit(cache=True, inline="always")
def play_clamp(z, lo, hi):
    """A play's state moved into its band [lo, hi]: min then max, so where the two
    branches cross (lo > hi) the rising one wins."""
    if z > hi:
        z = hi
    if z < lo:
        z = lo
    return z


@njit(cache=True)
def rest_states(r, env, v0):
    """The plays at rest at ``v0``: each midway between its envelopes, moved into its
    band (a fixed point of the play at ``v0``; every state ``v0`` without envelope)."""
    gl, gr = envelope_at(env, v0)
    z = np.empty(r.size)
    for i in range(r.size):
        z[i] = play_clamp(0.5 * (gl + gr), gl - r[i], gr + r[i])
    return z


@njit(cache=True)
def _advance(r, z, v, env):
    """Move every play operator's state to the input ``v`` (in place)."""
    gl, gr = envelope_at(env, v)
    for i in range(r.size):
        z[i] = play_clamp(z[i], gl - r[i], gr + r[i])


@njit(cache=True)
def play_matrix(r, z0, v, env):
    """Every play operator's output over the record: shape (len(v), len(r)); ``env`` the
    envelope (:data:`NO_ENVELOPE` for the classical play)."""
    out = np.empty((v.size, r.size))
    z = z0.copy()
    for k in range(v.size):
        _advance(r, z, v[k], env)
        out[k] = z
    return out


@njit(cache=True)
def pi_run(r, w, z0, v, env):
    """The model's output (without offset) and the final operator states."""
    y = np.empty(v.size)
    z = z0.copy()
    for k in range(v.size):
        _advance(r, z, v[k], env)
        y[k] = np.dot(w, z)
    return y, z


@njit(cache=True)
def _output_at(r, w, z, v, env):
    gl, gr = envelope_at(env, v)
    acc = 0.0
    for i in range(r.size):
        acc += w[i] * play_clamp(z[i], gl - r[i], gr + r[i])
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
    none = np.zeros(ENV_LEN)
    for k in range(y.size):
        for i in range(n):
            bp[2 * i] = z[i] - r[i]
            bp[2 * i + 1] = z[i] + r[i]
        bp.sort()
        for j in range(2 * n):
            fb[j] = _output_at(r, w, z, bp[j], none)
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
        _advance(r, z, vk, none)
        v[k] = vk
    return v, z


@dataclass(frozen=True)
class Envelope:
    """The generalized play's two envelopes (Al Janaideh, Rakheja & Su 2009): the play
    rises along ``γ_r(v) - r`` and falls along ``γ_f(v) + r``, with

    ``γ(v) = vc + h (a tanh(b (d - c)) / tanh(b) + e)``, ``d = (v - vc) / h``,

    ``a = 1, e = 0`` on the rising branch (the weights and the offset carry a common scale
    and shift). Small ``b`` is a straight line (the classical play); larger ``b`` bends the
    branch towards saturation, ``c`` moves the bend, and the falling branch's own ``a``
    and ``e`` make the loop asymmetric. Both branches increase with ``v`` for ``a, b > 0``,
    so the model keeps an inverse."""

    vc: float
    h: float
    b_rise: float
    c_rise: float
    a_fall: float
    b_fall: float
    c_fall: float
    e_fall: float

    def __post_init__(self):
        vals = np.array(self.vector)
        if not np.all(np.isfinite(vals)):
            raise InputError("the PI envelope's parameters must be finite")
        if not (self.h > 0 and self.b_rise > 0 and self.b_fall > 0 and self.a_fall > 0):
            raise InputError("the PI envelope needs h, b_rise, b_fall and a_fall > 0 (each "
                             "branch rising with the input)")

    @property
    def vector(self) -> np.ndarray:
        """The kernels' form (:data:`ENV_LEN` slots)."""
        return np.array([self.vc, self.h, self.b_rise, self.c_rise, self.a_fall,
                         self.b_fall, self.c_fall, self.e_fall])


@dataclass(frozen=True, eq=False)
class PrandtlIshlinskii:
    """PI: thresholds [V], weights [m/V], offset [m], initial operator states, and an
    optional :class:`Envelope` (the generalized PI; without it the classical one).

    The initial states default to the actuator at rest at the first input: each play
    midway between its envelopes there (at the input itself, classically).
    """

    thresholds: np.ndarray
    weights: np.ndarray
    offset: float = 0.0
    z0: np.ndarray | None = field(default=None)
    envelope: Envelope | None = None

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

    @property
    def env(self) -> np.ndarray:
        """The envelope in the kernels' form (:data:`NO_ENVELOPE` without one)."""
        return NO_ENVELOPE if self.envelope is None else self.envelope.vector

    def _z0(self, v0: float) -> np.ndarray:
        if self.z0 is not None:
            return np.ascontiguousarray(self.z0, dtype=float)
        return rest_states(self.thresholds, self.env, float(v0))

    def run(self, v) -> np.ndarray:
        """Displacement [m] for voltage samples ``v`` [V]."""
        v = np.ascontiguousarray(v, dtype=float)
        y, _ = pi_run(self.thresholds, self.weights, self._z0(v[0]), v, self.env)
        return self.offset + y

    def inverse(self, x, v0: float | None = None) -> np.ndarray:
        """The voltage [V] that makes the model follow ``x`` [m] exactly (feedforward),
        the operators starting at rest at ``v0`` (default: the inverse's first input)."""
        if not self.invertible:
            raise InputError("this PI model has a non-positive weight: not invertible")
        if self.envelope is not None:
            raise InputError("a generalized PI is inverted through its PIModel (which "
                             "knows the input range to search)")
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
def _bisect_inverse(r, w, z0, y, c2, c3, vc, lo, hi, env):
    """Per sample, the input where the PI (with its envelope) plus the polynomial reaches
    ``y``, by bisection: the sum does not fall with the input on [lo, hi] when the fit
    was accepted."""
    v = np.empty(y.size)
    z = z0.copy()
    for k in range(y.size):
        a, b = lo, hi
        for _ in range(80):
            mid = 0.5 * (a + b)
            d = mid - vc
            f = _output_at(r, w, z, mid, env) + c2 * d * d + c3 * d * d * d
            if f < y[k]:
                a = mid
            else:
                b = mid
        vk = 0.5 * (a + b)
        _advance(r, z, vk, env)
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
      rate-dependent form, not the rate-dependent thresholds of Al Janaideh et al.);
    - ``pi-generalized``: generalized plays on two envelopes (:class:`Envelope`), the
      saturating and asymmetric loops of Al Janaideh et al.

    The inverse is exact: the lag's inverse after the PI's (a per-sample solve). Where a
    generalized model's envelopes leave a play dead between them, the output is flat in
    the input there and the inverse gives one of the inputs that reach it.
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
        if self.c2 == 0 and self.c3 == 0 and self.pi.envelope is None:
            u = self.pi.inverse(x)
        else:
            from scipy.optimize import brentq

            x = np.ascontiguousarray(x, dtype=float) - self.pi.offset
            lo, hi = self.v_range
            span = hi - lo
            env, r, w = self.pi.env, self.pi.thresholds, self.pi.weights

            def at_rest(v0):          # every operator state at rest at the input
                d = v0 - self.vc
                return (w @ rest_states(r, env, v0) + self.c2 * d * d + self.c3 * d * d * d
                        - x[0])

            v0 = None if self.pi.z0 is not None else brentq(at_rest, lo - span, hi + span)
            z0 = self.pi._z0(v0)
            u, _ = _bisect_inverse(r, w, z0, x, self.c2, self.c3, self.vc, lo - span,
                                   hi + span, env)
            if v0 is not None:
                # at rest the first input is v0 itself: where the output is flat in the
                # input the solve may land elsewhere on the flat, with the same weighted
                # states
                u[0] = v0
        return unlag_input(u, self.tau, dt)


#: play operators a simulator chain can hold (the chain's parameter row has room for them)
MAX_PLAYS = 24


@njit(cache=True)
def pi_chain_step(r, w, n, z, u0, v0, v1, lag_a, lag_b, c2, c3, vc, env):
    """One step of the voltage modifier: the lagged input (first-order hold, as the
    Bouc-Wen's), the plays moved to it (``z`` in place), the output. Returns (y, u1)."""
    u1 = lag_a * u0 + (1.0 - lag_b) * v1 - (lag_a - lag_b) * v0
    gl, gr = envelope_at(env, u1)
    acc = 0.0
    for i in range(n):
        zi = play_clamp(z[i], gl - r[i], gr + r[i])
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
    envelope
        The generalized form's :class:`Envelope` (in input volts).
    """

    def __init__(self, thresholds, weights, c2: float = 0.0, c3: float = 0.0,
                 vc: float = 0.0, tau: float = 0.0, envelope: Envelope | None = None):
        pi = PrandtlIshlinskii(thresholds, weights, envelope=envelope)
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
        self.r, self.w, self.envelope, self.env = pi.thresholds, pi.weights, envelope, pi.env
        self.c2, self.c3, self.vc, self.tau = float(c2), float(c3), float(vc), float(tau)

    @classmethod
    def from_fit(cls, model: PIModel, gain_m_per_v: float) -> PIHysteresis:
        """A fitted displacement model (:class:`PIModel`, metres) as a voltage modifier
        for a stack of gain ``gain_m_per_v`` (its offset is the sensor's, dropped)."""
        g = float(gain_m_per_v)
        if not (np.isfinite(g) and g > 0):
            raise InputError(f"the stack gain must be > 0, got {gain_m_per_v!r}")
        return cls(model.pi.thresholds, model.pi.weights / g, model.c2 / g, model.c3 / g,
                   model.vc, model.tau, model.pi.envelope)

    @property
    def static_gain(self) -> float:
        """The modifier's slope at rest (the sum of the weights)."""
        return float(self.w.sum())

    def toml_section(self, comment: str = "") -> str:
        """The ``[hysteresis]`` section of an actuator file that loads this modifier."""

        section: dict = {"model": "pi", "thresholds_v": [float(v) for v in self.r],
                         "weights": [float(v) for v in self.w]}
        for key, val in (("c2_per_v", self.c2), ("c3_per_v2", self.c3), ("vc_v", self.vc),
                         ("tau_s", self.tau)):
            if val:
                section[key] = float(val)
        notes = [comment] if comment else []
        if self.envelope is not None:
            # the file's reader names the envelope's entries in this order
            notes.append("envelope: the generalized plays' vc_v, h_v, b_rise, c_rise, "
                         "a_fall, b_fall, c_fall, e_fall")
            section["envelope"] = [float(v) for v in self.env]
        return toml_text({"hysteresis": section}, notes)

    def param_vector(self) -> np.ndarray:
        out = np.zeros(5 + 2 * MAX_PLAYS + ENV_LEN)
        out[:5] = (self.w.size, self.tau, self.c2, self.c3, self.vc)
        out[5:5 + self.r.size] = self.r
        out[5 + MAX_PLAYS:5 + MAX_PLAYS + self.w.size] = self.w
        out[5 + 2 * MAX_PLAYS:] = self.env
        return out

    def initial_state(self, v0: float = 0.0) -> np.ndarray:
        """``[last input, lagged input, play states...]`` at rest at ``v0``."""
        return np.r_[float(v0), float(v0), rest_states(self.r, self.env, float(v0))]

    def rest_output(self, v0: float) -> float:
        d = v0 - self.vc
        return float(self.w @ rest_states(self.r, self.env, float(v0)) + self.c2 * d * d
                     + self.c3 * d * d * d)

    def run(self, v, dt: float, state: np.ndarray | None = None):
        v = np.ascontiguousarray(v, dtype=float)
        st = self.initial_state(v[0]) if state is None else np.array(state, dtype=float)
        a, b = lag_coeffs(self.tau, dt)
        y = np.empty(v.size)
        z = st[2:].copy()
        v0, u0 = st[0], st[1]
        for k in range(v.size):
            y[k], u0 = pi_chain_step(self.r, self.w, self.w.size, z, u0, v0, v[k], a, b,
                                     self.c2, self.c3, self.vc, self.env)
            v0 = v[k]
        return y, np.concatenate([[v0, u0], z])
