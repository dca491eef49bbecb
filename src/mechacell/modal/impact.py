"""From a tap test to FRFs: hits found, bad hits rejected, H1/H2 and coherence.

Each hit is cut into a frame that starts a short pre-trigger before the force rises and
ends before the next hit. A frame is rejected, with a note, when

- the force shows a second pulse (a *double hit*: the hammer bounced), which puts a
  second input into the frame and notches the force spectrum;
- the force or a response sits on its extreme value for several samples in a row
  (*clipped*: the amplifier or converter saturated, so the record is not the response).

Every frame is multiplied by one exponential window ``w = exp(-(t - t_hit)/τ)`` on force
and response alike. For an exponential window that is exact, not an approximation:
``(h * f) w = (h w) * (f w)``, so the windowed FRF is the FRF of ``h(t) e^{-t/τ}``,
whose poles are the structure's shifted left by ``1/τ`` and whose residues are
unchanged. The identification moves them back (``FRF.window_decay_s``). τ makes the
window end at ``window_end`` of its start, so the response has decayed at the frame's end
and the FFT's periodic extension adds no leakage.

The estimators average over hits: ``H1 = Gxf / Gff`` (unbiased by noise on the
response, the usual case), ``H2 = Gxx / Gfx`` (unbiased by noise on the force), and the
coherence ``|Gxf|² / (Gff Gxx)``, which is 1 everywhere for a single hit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..notes import note_kind, texts
from .frf import FRF, to_receptance
from .taptest import TapTest

__all__ = ["Hit", "ImpactSettings", "find_hits", "impact_frf", "HIT_REJECTED",
           "USABLE_BAND", "ONE_HIT"]

#: a hit left out of the average, and why (``"double hit"``, ``"clipped (x)"`` ...)
HIT_REJECTED = note_kind("frf.hit_rejected", "hit {hit} at {t_s:.4g} s rejected: {why}")
USABLE_BAND = note_kind(
    "frf.usable_band",
    "the hammer excites within 20 dB of its low-frequency level up to {usable_hz:.4g} Hz; "
    "above it the FRF is noise-dominated")
ONE_HIT = note_kind("frf.one_hit",
                    "one hit: no coherence (average several hits to measure it)")


@dataclass(frozen=True)
class ImpactSettings:
    """How hits are found and windowed.

    Attributes
    ----------
    estimator
        ``"H1"`` or ``"H2"``.
    threshold
        A pulse is a force excursion above this fraction of the record's largest force
        (and above 6 times the force noise).
    double_hit_s
        A second pulse this soon after a hit is that hit's bounce, not a new hit.
    pretrigger_s
        Frame start before the force rises.
    record_s
        Frame length; None: up to the next hit (the shortest such gap for all frames).
    window_end
        The exponential window's value at the frame's end (1: no window).
    clip_samples
        This many consecutive samples on a channel's extreme value mark it clipped.
    """

    estimator: str = "H1"
    threshold: float = 0.1
    double_hit_s: float = 0.1
    pretrigger_s: float = 0.002
    record_s: float | None = None
    window_end: float = 0.01
    clip_samples: int = 4

    def __post_init__(self):
        if self.estimator not in ("H1", "H2"):
            raise InputError(f"estimator must be H1 or H2, got {self.estimator!r}")
        for name in ("threshold", "window_end"):
            v = getattr(self, name)
            if not (np.isfinite(v) and 0 < v <= 1):
                raise InputError(f"{name} must be in (0, 1], got {v!r}")
        for name in ("double_hit_s", "pretrigger_s"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise InputError(f"{name} must be >= 0 s, got {v!r}")
        if self.record_s is not None and not (np.isfinite(self.record_s)
                                              and self.record_s > 0):
            raise InputError(f"record_s must be > 0 s, got {self.record_s!r}")


@dataclass(frozen=True)
class Hit:
    """One hammer hit: sample of its rise and its peak, peak force [N], and why it was
    rejected (empty when used)."""

    start: int
    peak: int
    peak_n: float
    rejected: str = ""


def _noise(x: np.ndarray) -> float:
    """Robust standard deviation (median absolute deviation): hits are too short to
    move it."""
    return 1.4826 * float(np.median(np.abs(x - np.median(x))))


def _pulses(force: np.ndarray, fs: float, threshold: float) -> list[tuple[int, int, float]]:
    """``(start, peak, peak_n)`` of each excursion above the threshold; excursions closer
    than 0.5 ms are one pulse (a tip's contact rings)."""
    f = force - np.median(force)
    thr = max(threshold * float(np.max(np.abs(f))), 6 * _noise(f))
    above = np.abs(f) > thr
    if not above.any():
        return []
    idx = np.flatnonzero(above)
    gap = max(1, int(5e-4 * fs))
    splits = np.flatnonzero(np.diff(idx) > gap) + 1
    out = []
    for run in np.split(idx, splits):
        k = run[int(np.argmax(np.abs(f[run])))]
        out.append((int(run[0]), int(k), float(f[k])))
    return out


def find_hits(tap: TapTest, settings: ImpactSettings = ImpactSettings()) -> list[Hit]:
    """The hits of a tap test, double hits marked rejected.

    Parameters
    ----------
    tap
        The record.
    settings
        Thresholds and timings.

    Returns
    -------
    list of Hit
        In time order; an :class:`~mechacell.errors.InputError` when there is none.
    """
    f = np.asarray(tap.force, dtype=float)
    if float(np.max(np.abs(f - np.median(f)))) <= 6 * _noise(f) or np.ptp(f) == 0:
        raise InputError(f"{tap.source}: no hit: the force never rises clearly above its "
                         "noise")
    pulses = _pulses(f, tap.fs, settings.threshold)
    if not pulses:
        raise InputError(f"{tap.source}: no hit found in the force channel")
    window = int(settings.double_hit_s * tap.fs)
    hits: list[Hit] = []
    for start, peak, peak_n in pulses:
        if hits and start - hits[-1].start <= window:
            last = hits[-1]
            hits[-1] = Hit(last.start, last.peak, last.peak_n,
                           f"double hit ({abs(peak_n):.3g} N pulse "
                           f"{(start - last.start) / tap.fs * 1e3:.1f} ms after the first)")
            continue
        hits.append(Hit(start, peak, peak_n))
    return hits


def _clipped(x: np.ndarray, run: int) -> bool:
    """True when ``x`` holds an extreme value for ``run`` samples in a row. Only the
    extremes far from the signal's median count: a quiet baseline repeats its value too."""
    mid = float(np.median(x))
    span = float(np.max(np.abs(x - mid)))
    if span == 0:
        return False
    for extreme in (float(np.max(x)), float(np.min(x))):
        if abs(extreme - mid) < 0.3 * span:
            continue
        same = np.abs(x - extreme) <= 1e-9 * span
        best = cur = 0
        for s in same:
            cur = cur + 1 if s else 0
            best = max(best, cur)
        if best >= run:
            return True
    return False


def impact_frf(tap: TapTest, channel: str | None = None,
               settings: ImpactSettings = ImpactSettings()) -> FRF:
    """The FRF (receptance) of one response channel from the hits of a tap test.

    Parameters
    ----------
    tap
        The record (force in N, responses in SI).
    channel
        The response channel; None for the only one.
    settings
        Estimator, thresholds and window.

    Returns
    -------
    FRF
        Receptance on ``k fs/N`` (k ≥ 1), coherence when several hits were averaged,
        notes on every rejected hit and on the hammer's usable band.
    """
    ch = tap.channel(channel)
    fs = tap.fs
    hits = find_hits(tap, settings)
    pre = int(round(settings.pretrigger_s * fs))
    starts = [max(0, h.start - pre) for h in hits]
    ends = starts[1:] + [tap.t.size]
    n = min(e - s for s, e in zip(starts, ends, strict=False))
    if settings.record_s is not None:
        n = min(n, int(round(settings.record_s * fs)))
    if n < 16:
        raise InputError(f"{tap.source}: the hits are {n} samples apart; a frame needs "
                         "at least 16")
    notes = list(tap.notes)
    frames = []
    for k, (hit, s) in enumerate(zip(hits, starts, strict=False)):
        why = hit.rejected
        if not why:
            bad = [name for name, x in (("force", tap.force), (ch.name, ch.values))
                   if _clipped(np.asarray(x)[s:s + n], settings.clip_samples)]
            why = f"clipped ({', '.join(bad)})" if bad else ""
        if why:
            notes.append(HIT_REJECTED(hit=k + 1, t_s=float(tap.t[hit.start]), why=why))
            continue
        # the baseline ends where the pulse begins: as far before its first sample above
        # the threshold as the rise to the peak takes
        frames.append((s, max(0, hit.start - s - (hit.peak - hit.start) - 1)))
    if not frames:
        raise InputError(f"{tap.source}: every hit was rejected ({'; '.join(texts(notes))})")
    # where the window starts does not matter: a constant factor cancels in H
    t = np.arange(n) / fs
    tau = t[-1] / np.log(1 / settings.window_end) if settings.window_end < 1 else 0.0
    w = np.exp(-t / tau) if tau else np.ones(n)
    gff = gxx = gxf = 0.0
    for s, lead in frames:
        fr = np.asarray(tap.force[s:s + n], dtype=float)
        xr = np.asarray(ch.values[s:s + n], dtype=float)
        # the level before the hit is the sensor's offset, not response
        if lead > 1:
            fr, xr = fr - np.mean(fr[:lead]), xr - np.mean(xr[:lead])
        ff, xf = np.fft.rfft(fr * w), np.fft.rfft(xr * w)
        gff = gff + np.abs(ff) ** 2
        gxx = gxx + np.abs(xf) ** 2
        gxf = gxf + xf * np.conj(ff)
    freq = np.fft.rfftfreq(n, 1 / fs)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = gxf / gff if settings.estimator == "H1" else gxx / np.conj(gxf)
        coh = np.abs(gxf) ** 2 / (gff * gxx)
    keep = freq > 0
    if not np.all(np.isfinite(h[keep])):
        raise InputError(f"{tap.source}: the force spectrum is zero at some frequency; "
                         "the FRF is undefined there (a square force pulse?)")
    usable = _usable_band(freq, gff)
    if usable is not None:
        notes.append(USABLE_BAND(usable_hz=float(usable)))
    if len(frames) == 1:
        notes.append(ONE_HIT())
    h_rec = to_receptance(freq[keep], h[keep], ch.quantity)
    return FRF(freq[keep], h_rec, coh[keep] if len(frames) > 1 else None, ch.name,
               ch.direction, float(tau), len(frames), usable, notes, ch.quantity)


def _usable_band(freq: np.ndarray, gff: np.ndarray) -> float | None:
    """The first frequency above which the force spectrum stays more than 20 dB below
    its level near 0 Hz (None: it never drops so far)."""
    ref = float(np.median(gff[1:max(2, gff.size // 100)]))
    below = gff < ref * 1e-2
    if not below.any():
        return None
    k = int(np.flatnonzero(below)[0])
    return float(freq[k]) if k > 1 else None
