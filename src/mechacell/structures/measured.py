"""Measured FRFs per direction (CSV ``freq_hz,re,im`` in m/N or UFF type 58): for the
zeroth-order method only, as they have no state space."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from .base import Structure
from .frf_files import read_frf

__all__ = ["MeasuredFRF"]


@dataclass(frozen=True, eq=False)
class MeasuredFRF(Structure):
    """Direct FRFs per direction on one frequency grid [Hz] (cross terms zero)."""

    freq_hz: np.ndarray
    gxx: np.ndarray | None
    gyy: np.ndarray | None
    name: str = ""

    def __post_init__(self):
        f = np.asarray(self.freq_hz, dtype=float)
        if f.ndim != 1 or f.size < 3 or not np.all(np.isfinite(f)):
            raise InputError("an FRF needs at least 3 finite frequencies")
        if np.any(np.diff(f) <= 0):
            k = int(np.flatnonzero(np.diff(f) <= 0)[0])
            raise InputError(f"the FRF's frequencies must increase strictly: {f[k]:g} Hz "
                             f"is followed by {f[k + 1]:g} Hz")
        if self.gxx is None and self.gyy is None:
            raise InputError("the structure has neither an x nor a y FRF")
        for g in (self.gxx, self.gyy):
            if g is not None and (np.shape(g) != f.shape or not np.all(np.isfinite(g))):
                raise InputError("an FRF must hold one finite complex value per frequency")

    def statespace(self):
        raise InputError("a measured FRF has no state space: use the zeroth-order "
                         "method (method 'zoa'), or fit a modal model to it")

    def poles(self):
        raise InputError("a measured FRF has no poles: fit a modal model to it "
                         "(mechacell.modal) for the methods that need them")

    def response_grid(self, n: int = 4000) -> np.ndarray:
        """The measurement's own grid: between its lines there is nothing measured."""
        return np.asarray(self.freq_hz, dtype=float)

    def frf(self, freq_hz=None):
        f = np.asarray(self.freq_hz if freq_hz is None else freq_hz, dtype=float)
        out = np.zeros(f.shape + (2, 2), dtype=complex)
        for k, g in ((0, self.gxx), (1, self.gyy)):
            if g is not None:
                out[:, k, k] = (np.interp(f, self.freq_hz, np.real(g))
                                + 1j * np.interp(f, self.freq_hz, np.imag(g)))
        return out

    @property
    def natural_freqs_hz(self) -> np.ndarray:
        peaks = [self.freq_hz[int(np.argmax(np.abs(g)))] for g in (self.gxx, self.gyy)
                 if g is not None]
        return np.sort(np.asarray(peaks))

    @classmethod
    def from_files(cls, x: Path | None, y: Path | None, name: str = "") -> MeasuredFRF:
        """From CSV (``freq_hz,re,im``, m/N) or UFF type-58 files, one per direction, on
        the first file's grid (the other is interpolated onto it)."""
        read = {k: read_frf(p) for k, p in (("x", x), ("y", y)) if p is not None}
        if not read:
            raise InputError("the structure has neither an x nor a y FRF")
        grid = next(iter(read.values()))[0]
        inside = {}
        for k, (f, g) in read.items():
            if f[0] > grid[0] or f[-1] < grid[-1]:
                grid = grid[(grid >= f[0]) & (grid <= f[-1])]
            inside[k] = (f, g)
        vals = {k: np.interp(grid, f, g.real) + 1j * np.interp(grid, f, g.imag)
                for k, (f, g) in inside.items()}
        return cls(grid, vals.get("x"), vals.get("y"), name)
