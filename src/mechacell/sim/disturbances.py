"""Disturbance forces for the simulations: sines, ramp-in, milling, chatter, noise.

Every disturbance is an object with ``__call__(t) -> array`` (one column per plant
disturbance input when combined with :class:`Mix`), so it can be handed to
:func:`~mechacell.sim.engine.simulate` directly. Randomness takes an explicit seed.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError, require_finite, require_positive

__all__ = ["Disturbance", "Constant", "Sines", "RampIn", "Milling", "Chatter", "WhiteNoise",
           "Mix"]


class Disturbance(abc.ABC):
    """A scalar force history ``f(t)`` [N]; evaluated on any time grid."""

    @abc.abstractmethod
    def __call__(self, t) -> np.ndarray:
        """Values at the times ``t`` [s]."""

    def __add__(self, other: Disturbance) -> Disturbance:
        return _Sum(self, other)

    def __mul__(self, envelope: Disturbance) -> Disturbance:
        return _Product(self, envelope)

    def shared_call(self, t, memo: dict) -> np.ndarray:
        """``self(t)``, with equal parts evaluated once through ``memo`` (a sum or product
        overrides it to share its terms)."""
        return self(t)


@dataclass(frozen=True)
class _Sum(Disturbance):
    a: Disturbance
    b: Disturbance

    def __call__(self, t):
        return self.a(t) + self.b(t)

    def shared_call(self, t, memo):
        return _evaluate(self.a, t, memo) + _evaluate(self.b, t, memo)


@dataclass(frozen=True)
class _Product(Disturbance):
    a: Disturbance
    b: Disturbance

    def __call__(self, t):
        return self.a(t) * self.b(t)

    def shared_call(self, t, memo):
        return _evaluate(self.a, t, memo) * _evaluate(self.b, t, memo)


def _evaluate(d, t, memo):
    """``d(t)``, evaluating each equal sub-disturbance once per grid (an envelope shared
    by several lines, the same sines on several inputs)."""
    try:
        hit = memo.get(d)
    except TypeError:           # an unhashable user callable: no sharing
        return d(t)
    if hit is None:
        # a plain callable (a user's force history) is evaluated as it is
        hit = d.shared_call(t, memo) if isinstance(d, Disturbance) else d(t)
        memo[d] = hit
    return hit


@dataclass(frozen=True)
class Constant(Disturbance):
    """A steady force ``value`` [N] (a cut's mean force, under an envelope)."""

    value: float

    def __post_init__(self):
        require_finite("disturbance value", self.value)

    def __call__(self, t):
        return np.full(np.shape(t), float(self.value))


@dataclass(frozen=True)
class Sines(Disturbance):
    """``sum_i A_i sin(2 pi f_i t + phi_i)``; phases in rad."""

    freqs_hz: tuple[float, ...]
    amplitudes: tuple[float, ...]
    phases: tuple[float, ...] = ()

    def __post_init__(self):
        if len(self.freqs_hz) != len(self.amplitudes):
            raise InputError("Sines needs one amplitude per frequency")
        if self.phases and len(self.phases) != len(self.freqs_hz):
            raise InputError("Sines needs one phase per frequency (or none)")
        for f in self.freqs_hz:
            require_positive("disturbance frequency", f)
        for a in self.amplitudes:
            require_finite("disturbance amplitude", a)

    def __call__(self, t):
        return self.shared_call(t, {})

    def shared_call(self, t, memo):
        # unit sines are shared through ``memo`` by every line of a Mix at that frequency
        t = np.asarray(t, dtype=float)
        out = np.zeros_like(t)
        phases = self.phases or (0.0,) * len(self.freqs_hz)
        for f, a, p in zip(self.freqs_hz, self.amplitudes, phases, strict=True):
            key = ("unit sine", f, p)
            if key not in memo:
                memo[key] = np.sin(2 * np.pi * f * t + p)
            out += a * memo[key]
        return out


@dataclass(frozen=True)
class RampIn(Disturbance):
    """Envelope 0 before ``start``, rising smoothly (raised cosine) to 1 over ``rise``,
    and back to 0 over ``rise`` from ``stop`` (the tool entering and leaving the cut)."""

    start: float = 0.0
    rise: float = 0.1
    stop: float = math.inf

    def __post_init__(self):
        require_positive("ramp rise", self.rise)

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        flat = np.atleast_1d(t)
        env = self._edge(flat, self.start, 1.0) * self._edge(flat, self.stop, -1.0)
        if np.ndim(env) == 0:           # no finite edge: always on
            env = np.full(flat.shape, float(env))
        return env.reshape(t.shape)

    def _edge(self, t, at, sign):
        """A raised-cosine step up (``sign`` 1) or down (-1) over ``rise`` from ``at``;
        the cosine only where it moves (a long run is mostly 0 or 1)."""
        if not math.isfinite(at):
            return 1.0
        out = (t >= at + self.rise if sign > 0 else t <= at).astype(float)
        ramp = (t > at) & (t < at + self.rise)
        out[ramp] = 0.5 * (1 - sign * np.cos(np.pi * (t[ramp] - at) / self.rise))
        return out


@dataclass(frozen=True)
class Milling(Disturbance):
    """Feed-direction cutting force of a milling cutter (mechanistic model).

    Each of ``teeth`` flutes, when engaged (angles ``entry``..``exit`` rad), cuts a chip
    ``h = f_z sin(phi)`` and pushes with tangential ``Kt a_p h`` and radial
    ``Kr Kt a_p h``; projected on X. ``runout`` [m] adds a once-per-revolution chip
    variation. Gives the tooth-passing harmonics ``n teeth rpm / 60``.
    """

    rpm: float
    teeth: int
    feed_per_tooth: float          # m
    depth: float                   # axial depth of cut a_p, m
    kt: float = 700e6              # N/m^2 tangential cutting coefficient (steel, typical)
    kr: float = 0.3                # radial / tangential ratio
    entry: float = 0.0
    exit: float = math.pi
    runout: float = 0.0

    def __post_init__(self):
        require_positive("rpm", self.rpm)
        if self.teeth < 1:
            raise InputError(f"teeth must be >= 1, got {self.teeth}")
        require_positive("feed_per_tooth", self.feed_per_tooth)
        require_positive("depth", self.depth)
        require_positive("kt", self.kt)

    @property
    def tooth_passing_hz(self) -> float:
        return self.rpm / 60.0 * self.teeth

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        omega = 2 * np.pi * self.rpm / 60.0
        fx = np.zeros_like(t)
        for j in range(self.teeth):
            phi = np.mod(omega * t + 2 * np.pi * j / self.teeth, 2 * np.pi)
            engaged = (phi >= self.entry) & (phi <= self.exit)
            h = self.feed_per_tooth * np.sin(phi) + self.runout * np.cos(
                2 * np.pi * j / self.teeth) * np.sin(phi)
            h = np.where(engaged, np.maximum(h, 0.0), 0.0)
            ft = self.kt * self.depth * h
            fr = self.kr * ft
            fx += -ft * np.cos(phi) - fr * np.sin(phi)
        return fx


@dataclass(frozen=True)
class Chatter(Disturbance):
    """Non-harmonic components: sines at frequencies unrelated to the spindle, with
    seeded random phases and a slow seeded amplitude modulation (``depth`` 0..1)."""

    freqs_hz: tuple[float, ...]
    amplitudes: tuple[float, ...]
    seed: int = 0
    depth: float = 0.2
    mod_hz: float = 3.0
    _phases: tuple[float, ...] = field(init=False, repr=False, default=())

    def __post_init__(self):
        if len(self.freqs_hz) != len(self.amplitudes):
            raise InputError("Chatter needs one amplitude per frequency")
        rng = np.random.default_rng(self.seed)
        object.__setattr__(self, "_phases", tuple(rng.uniform(0, 2 * np.pi,
                                                              2 * len(self.freqs_hz))))

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        out = np.zeros_like(t)
        n = len(self.freqs_hz)
        for i, (f, a) in enumerate(zip(self.freqs_hz, self.amplitudes, strict=True)):
            env = 1 + self.depth * np.sin(2 * np.pi * self.mod_hz * t + self._phases[n + i])
            out += a * env * np.sin(2 * np.pi * f * t + self._phases[i])
        return out


@dataclass(frozen=True)
class WhiteNoise(Disturbance):
    """Seeded Gaussian noise of standard deviation ``std``, the same for the same grid."""

    std: float
    seed: int = 0

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        return np.random.default_rng(self.seed).standard_normal(t.shape) * self.std


@dataclass(frozen=True)
class Mix:
    """Several disturbances, one per plant disturbance input: ``Mix([fa, fb, fc])(t)``."""

    parts: tuple

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        memo: dict = {}
        return np.column_stack([_evaluate(p, t, memo) if p is not None else np.zeros_like(t)
                                for p in self.parts])
