"""One measured FRF: a response channel over the hammer force, as receptance [m/N].

The record every later step reads: the impact test writes it, the modal identification
fits it, ``FRF.save`` / :func:`load_frf` carry it through a CSV file
``freq_hz,re,im[,coherence]`` (receptance, m/N) or a UFF type-58 file (receptance,
mobility or accelerance, SI).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.files import write_text_new
from ..io.measurements import read_csv_columns
from ..notes import Note
from ..structures.frf_files import read_frf, uff_quantity
from .taptest import QUANTITIES

__all__ = ["FRF", "load_frf", "to_receptance"]


def to_receptance(freq_hz, h, quantity: str) -> np.ndarray:
    """An FRF of displacement, velocity or acceleration per newton as receptance [m/N].

    Parameters
    ----------
    freq_hz
        Frequencies [Hz], all above 0 (receptance from mobility or accelerance is
        undefined at 0 Hz).
    h
        The FRF in SI (m/N, m/s/N or m/s²/N).
    quantity
        ``"displacement"``, ``"velocity"`` or ``"acceleration"``.

    Returns
    -------
    numpy.ndarray
        ``h / (iω)^p`` with p = 0, 1, 2.
    """
    if quantity not in QUANTITIES:
        raise InputError(f"unknown response quantity {quantity!r} (one of "
                         f"{', '.join(QUANTITIES)})")
    f = np.asarray(freq_hz, dtype=float)
    if QUANTITIES[quantity] and np.any(f <= 0):
        raise InputError("receptance from mobility or accelerance needs frequencies "
                         "above 0 Hz")
    return np.asarray(h, dtype=complex) / (2j * np.pi * f) ** QUANTITIES[quantity]


@dataclass(frozen=True)
class FRF:
    """A direct FRF as receptance.

    Attributes
    ----------
    freq_hz
        Strictly increasing frequencies above 0 [Hz].
    h
        Receptance [m/N], one complex value per frequency.
    coherence
        Ordinary coherence per frequency in [0, 1], or None when not measured (a ready
        FRF, or a single hit: one average has coherence 1 everywhere).
    name
        The response channel.
    direction
        ``"x"``, ``"y"`` or None.
    window_decay_s
        Time constant τ of the exponential window the impact test applied (0: none).
        The window adds ``1/τ`` to every mode's decay rate; the identification removes it.
    n_averages
        Hits averaged.
    usable_to_hz
        Highest frequency the hammer excited well (its force spectrum within 20 dB of
        its low-frequency level), or None.
    measured_as
        The quantity the response was measured as (``"displacement"``, ``"velocity"``,
        ``"acceleration"``): its noise is white in that form, so the fit weighs the FRF
        in it.
    notes
        What was done and what to watch (rejected hits, low coherence).
    """

    freq_hz: np.ndarray
    h: np.ndarray
    coherence: np.ndarray | None = None
    name: str = ""
    direction: str | None = None
    window_decay_s: float = 0.0
    n_averages: int = 1
    usable_to_hz: float | None = None
    notes: list[Note] = field(default_factory=list)
    measured_as: str = "displacement"

    def __post_init__(self):
        f = np.asarray(self.freq_hz, dtype=float)
        h = np.asarray(self.h, dtype=complex)
        where = self.name or "FRF"
        if f.ndim != 1 or f.size < 3:
            raise InputError(f"{where}: an FRF needs at least 3 frequencies, got "
                             f"{f.size if f.ndim == 1 else f.shape}")
        if h.shape != f.shape:
            raise InputError(f"{where}: {h.size} FRF values for {f.size} frequencies")
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(h))):
            raise InputError(f"{where}: the FRF holds NaN or inf")
        if np.any(np.diff(f) <= 0) or f[0] <= 0:
            raise InputError(f"{where}: the frequencies must be above 0 and increase "
                             "strictly")
        if self.coherence is not None:
            c = np.asarray(self.coherence, dtype=float)
            if c.shape != f.shape or not np.all((c >= -1e-9) & (c <= 1 + 1e-9)):
                raise InputError(f"{where}: the coherence must hold one value in [0, 1] "
                                 "per frequency")
            object.__setattr__(self, "coherence", np.clip(c, 0.0, 1.0))
        if self.measured_as not in QUANTITIES:
            raise InputError(f"{where}: measured_as must be one of {', '.join(QUANTITIES)}, "
                             f"got {self.measured_as!r}")
        if self.direction not in (None, "x", "y"):
            raise InputError(f"{where}: direction must be 'x' or 'y', got "
                             f"{self.direction!r}")
        object.__setattr__(self, "freq_hz", f)
        object.__setattr__(self, "h", h)

    @property
    def df(self) -> float:
        return float(np.median(np.diff(self.freq_hz)))

    def is_uniform(self) -> bool:
        """Evenly spaced on a grid of multiples of df (what the LSCF estimator needs)."""
        d = np.diff(self.freq_hz)
        return bool(np.max(np.abs(d - self.df)) <= 1e-6 * self.df)

    def band(self, lo_hz: float, hi_hz: float) -> FRF:
        """The FRF between two frequencies (inclusive)."""
        keep = (self.freq_hz >= lo_hz) & (self.freq_hz <= hi_hz)
        if keep.sum() < 3:
            raise InputError(f"{self.name or 'FRF'}: fewer than 3 frequencies between "
                             f"{lo_hz:g} and {hi_hz:g} Hz")
        coh = None if self.coherence is None else self.coherence[keep]
        return self.replaced(self.freq_hz[keep], self.h[keep], coh)

    def replaced(self, freq_hz, h, coherence) -> FRF:
        """The same record on other frequencies."""
        return FRF(freq_hz, h, coherence, self.name, self.direction, self.window_decay_s,
                   self.n_averages, self.usable_to_hz, list(self.notes), self.measured_as)

    @property
    def as_measured(self) -> np.ndarray:
        """The FRF in the form it was measured (receptance times (iω)^p)."""
        return self.h * (2j * np.pi * self.freq_hz) ** QUANTITIES[self.measured_as]

    def low_coherence(self, threshold: float = 0.8,
                      band: tuple[float, float] | None = None) -> list[tuple[float, float]]:
        """Frequency ranges [Hz] inside ``band`` where the coherence is below
        ``threshold`` (empty without a coherence)."""
        if self.coherence is None:
            return []
        f = self.freq_hz
        inside = np.ones(f.size, bool) if band is None else (f >= band[0]) & (f <= band[1])
        low = inside & (self.coherence < threshold)
        runs, start = [], None
        for k, b in enumerate(low):
            if b and start is None:
                start = k
            if not b and start is not None:
                runs.append((float(f[start]), float(f[k - 1])))
                start = None
        if start is not None:
            runs.append((float(f[start]), float(f[-1])))
        return runs

    def save(self, path: str | Path, *, overwrite: bool = False) -> Path:
        """Write ``freq_hz,re,im[,coherence]`` (receptance, m/N) with ``repr`` precision,
        atomically; an existing file only with ``overwrite``."""

        return write_text_new(path, self.csv_text(), overwrite=overwrite)

    def csv_text(self) -> str:
        """The CSV text :meth:`save` writes."""
        cols = ["freq_hz", "re", "im"] + (["coherence"] if self.coherence is not None else [])
        lines = [f"# receptance [m/N] of {self.name or 'a channel'}"
                 + (f" along {self.direction}" if self.direction else "")
                 + f", {self.n_averages} average(s)"
                 + (f", exponential window tau = {self.window_decay_s!r} s"
                    if self.window_decay_s else "")
                 + f", measured as {self.measured_as}", ",".join(cols)]
        for k, f in enumerate(self.freq_hz):
            row = [repr(float(f)), repr(float(self.h[k].real)), repr(float(self.h[k].imag))]
            if self.coherence is not None:
                row.append(repr(float(self.coherence[k])))
            lines.append(",".join(row))
        return "\n".join(lines) + "\n"


#: what an FRF file's ordinate may be, and the quantity its response was measured as
FILE_QUANTITIES = {"receptance": "displacement", "mobility": "velocity",
                   "accelerance": "acceleration"}


def load_frf(path: str | Path, *, direction: str | None = None,
             window_decay_s: float | None = None, quantity: str | None = None) -> FRF:
    """An FRF file (CSV ``freq_hz,re,im[,coherence]`` or UFF type 58) as an :class:`FRF`.

    Parameters
    ----------
    path
        The file.
    direction
        ``"x"`` / ``"y"``; default: from the file name's last ``_x`` / ``_y``, else None.
    window_decay_s
        The exponential window's τ [s] the FRF was measured with, if any (a file written
        by :meth:`FRF.save` says it in its first line and is read back with it).
    quantity
        What the file's ordinate is: ``"receptance"`` (m/N, the default for a CSV),
        ``"mobility"`` (m/s/N) or ``"accelerance"`` (m/s²/N); converted to receptance.

    Returns
    -------
    FRF
    """

    path = Path(path)
    f, g = read_frf(path)
    coh, tau, measured = None, 0.0, None
    if path.suffix.lower() == ".csv":
        coh, tau, measured = _csv_extras(path)
    if window_decay_s is not None:
        tau = window_decay_s
    if direction is None:
        stem = path.stem.lower()
        direction = next((d for d in ("x", "y") if stem == d or stem.endswith("_" + d)),
                         None)
    if coh is not None:
        coh = coh[-f.size:]         # read_frf drops a 0 Hz row
    if quantity is not None:
        if quantity not in FILE_QUANTITIES:
            raise InputError(f"quantity must be one of {', '.join(FILE_QUANTITIES)}, got "
                             f"{quantity!r}")
        measured = FILE_QUANTITIES[quantity]
        g = to_receptance(f, g, measured)
    return FRF(f, g, coh, path.stem, direction, tau,
               measured_as=measured or _measured_as(path))


def low_frequency_slope(frf: FRF) -> float | None:
    """How |receptance| grows with frequency below the first resonance (the log-log
    slope over a tenth to a half of the first peak's frequency): about 0 for a
    grounded structure's receptance, 1 for a mobility and 2 for an accelerance taken as
    one. None where the record holds too little below its first peak."""
    f1 = first_peak_hz(frf)
    if f1 is None:
        return None
    f = frf.freq_hz
    keep = (f >= max(f[0], f1 / 10)) & (f <= f1 / 2)
    if keep.sum() < 4:
        return None
    return float(np.polyfit(np.log(f[keep]), np.log(np.abs(frf.h[keep])), 1)[0])


def first_peak_hz(frf: FRF) -> float | None:
    """The first local maximum of |h| at least a tenth of the largest (the first mode
    that counts), or None."""
    mag = np.abs(frf.h)
    top = float(mag.max())
    for k in range(1, mag.size - 1):
        if mag[k] >= mag[k - 1] and mag[k] >= mag[k + 1] and mag[k] >= 0.1 * top:
            return float(frf.freq_hz[k])
    return None


def default_band(frf: FRF, min_coherence: float = 0.8) -> tuple[float, float, str]:
    """The band a modal fit takes when none is given, from the data: up to the hammer's
    usable band (or the record's end), from a quarter of the first peak's frequency
    (the record below is the sensor's low cut and the window's leakage, not the
    structure: a fit from 0 Hz spends its terms there) and, where a coherence was
    measured, above its last dip below ``min_coherence`` before the first peak; from the
    record's start where fewer than 20 bins lie below that peak. Returns (lo, hi, why)."""
    f = frf.freq_hz
    hi = float(frf.usable_to_hz or f[-1])
    f1 = first_peak_hz(frf)
    if f1 is None or np.count_nonzero(f < f1) < 20:
        # no peak, or too coarse a record to leave bins out below it (a short record's
        # few bins are all the fit has)
        return float(f[0]), hi, "the whole record"
    lo, why = max(float(f[0]), 0.25 * f1), f"a quarter of the first peak ({f1:.4g} Hz)"
    if frf.coherence is not None:
        low = np.flatnonzero((f < f1) & (frf.coherence < min_coherence))
        if low.size and f[min(low[-1] + 1, f.size - 1)] > lo:
            lo = float(f[min(low[-1] + 1, f.size - 1)])
            why = f"the coherence above {min_coherence} up to the first peak"
    return lo, hi, why


def _measured_as(path: Path) -> str:
    """A UFF file says what its ordinate is; a CSV of receptance is taken as measured as
    displacement."""
    if path.suffix.lower() not in (".uff", ".unv"):
        return "displacement"

    return uff_quantity(path)


def _csv_extras(path: Path) -> tuple[np.ndarray | None, float, str | None]:
    """Coherence column, window τ and measured quantity of a CSV that :meth:`FRF.save`
    wrote (its first line says them); plain CSVs give ``None, 0, None``."""

    text = path.read_text(encoding="utf-8", errors="replace")
    first = text.splitlines()[0] if text else ""
    tau, measured = 0.0, None
    if first.startswith("#") and "tau = " in first:
        try:
            tau = float(first.split("tau = ")[1].split()[0])
        except ValueError:
            tau = 0.0
    if first.startswith("#") and "measured as " in first:
        word = first.split("measured as ")[1].split()[0].strip(",")
        measured = word if word in QUANTITIES else None
    header = next((ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")),
                  "")
    if "coherence" not in [h.strip().lower() for h in header.split(",")]:
        return None, tau, measured
    return read_csv_columns(path, {"c": "coherence"})["c"], tau, measured
