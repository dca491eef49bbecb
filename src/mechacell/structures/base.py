"""What a stability method needs of the structure at the tool point: the declared interface
every structure implements (:class:`Structure`), checked over every implementation by
one conformance suite (``tests/structure_checks.py``).

The structure maps the cutting force (Fx, Fy) [N] to the tool point's displacement
(x, y) [m]. The frequency-domain method reads :meth:`Structure.frf` on
:meth:`Structure.response_grid`; the full discretization and the time domain step a
continuous structure's :meth:`Structure.statespace`, or, where :attr:`Structure.sampled`,
a controller's loop at its sample period (:class:`~.sampled.SampledStructure`).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

from ..errors import InputError

__all__ = ["Structure"]


class Structure(ABC):
    """The structure at the tool point (force in, displacement out), as the stability
    methods and the time-domain cut read it."""

    name: str = ""
    #: stepped at a controller's sample period (it has ``dt``, ``step_pattern``,
    #: ``b_full``, ``c_full``) rather than integrated from a continuous state space
    sampled: ClassVar[bool] = False

    @abstractmethod
    def statespace(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, C)`` with ``ẋ = A x + B F``, ``r = C x``; a structure without one
        (measured, sampled) raises :class:`~mechacell.errors.InputError` saying what to
        use instead."""

    def frf(self, freq_hz) -> np.ndarray:
        """G(i 2π f) [m/N], shape ``(n_freq, 2, 2)`` (row: displacement, column: force)."""
        a, b, c = self.statespace()
        s = 2j * np.pi * np.asarray(freq_hz, dtype=float).reshape(-1)
        eye = np.eye(a.shape[0])
        out = np.empty((s.size, c.shape[0], b.shape[1]), dtype=complex)
        for i, si in enumerate(s):
            out[i] = c @ np.linalg.solve(si * eye - a, b)
        return out

    def poles(self) -> np.ndarray:
        """The poles [rad/s] (continuous-time, or a sampled loop's equivalents)."""
        return np.linalg.eigvals(self.statespace()[0]).astype(complex)

    @property
    def natural_freqs_hz(self) -> np.ndarray:
        """The undamped-looking frequencies |λ|/2π of the oscillatory poles, ascending."""
        lam = self.poles()
        return np.sort(np.abs(lam[lam.imag > 0])) / (2 * np.pi)

    @property
    def band_limit_hz(self) -> float:
        """Above this the response is not the structure's own (a sampled loop's Nyquist
        frequency: its response repeats every sample rate); infinite where continuous."""
        return math.inf

    def response_grid(self, n: int = 4000) -> np.ndarray:
        """The frequencies [Hz] the frequency-domain method reads: a linear grid over the
        modes plus a dense cluster across each resonance (within ±20 half-bandwidths),
        where the border's depth runs from infinity down to its lowest in a fraction of a
        hertz; below :attr:`band_limit_hz`."""
        lam = self.poles()
        lam = lam[lam.imag > 0]
        if lam.size == 0:
            raise InputError("the structure has no oscillatory mode to chatter on")
        fn = np.abs(lam) / (2 * np.pi)
        zeta = np.clip(-lam.real / np.abs(lam), 1e-4, 0.5)
        parts = [np.linspace(0.3 * fn.min(), 2.5 * fn.max(), n)]
        x = np.sinh(np.linspace(-np.arcsinh(20.0), np.arcsinh(20.0), 1201))
        for f0, z in zip(fn, zeta, strict=True):
            parts.append(f0 * (1.0 + z * x))
        f = np.unique(np.concatenate(parts))
        return f[(f > 0) & (f < self.band_limit_hz)]

    def snap_rpm(self, rpm: float, teeth: int) -> float:
        """The speed the methods can step nearest ``rpm`` (any, where continuous)."""
        return float(rpm)

    def require_damped(self) -> None:
        """Refuse a structure with an undamped mode: it chatters at any depth at the
        speeds that excite it, and its receptance is infinite there (no lobes to draw).
        Only a modal structure can hold one: a state-space structure is refused when
        built unless strictly stable, and a measured FRF or a sampled loop has no modes
        to name."""
        return None
