"""Figures of merit for simulated or measured responses.

Steady-state amplitudes come from a least-squares fit of sines at the known frequencies
over a window after the transient (robust to a DC offset and to several components);
the FFT is for plots. Containment follows the thesis: ``(OL - CL) / OL``.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

__all__ = ["sine_amplitudes", "spectrum", "containment_pct", "settling_time", "overshoot",
           "rms", "bode", "margins"]


def sine_amplitudes(t, y, freqs, *, t_start: float | None = None, t_end: float | None = None,
                    detrend: bool = True) -> np.ndarray:
    """Amplitude of each frequency component of ``y`` over ``[t_start, t_end]``.

    A least-squares fit of ``sum_i a_i sin + b_i cos`` (plus a constant and, with
    ``detrend``, a slope) returns ``sqrt(a_i^2 + b_i^2)``. The window should hold whole
    or many periods of the slowest component. ``y`` of shape (N, k) fits k signals on
    one factorisation and returns (n_freq, k).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or y.shape[:1] != t.shape or y.ndim > 2:
        raise InputError(f"t must be (N,) and y (N,) or (N, k), got {t.shape} and {y.shape}")
    f = np.atleast_1d(np.asarray(freqs, dtype=float))
    if np.any(f <= 0) or not np.all(np.isfinite(f)):
        raise InputError(f"frequencies must be finite and > 0, got {freqs!r}")
    keep = np.ones_like(t, dtype=bool)
    if t_start is not None:
        keep &= t >= t_start
    if t_end is not None:
        keep &= t <= t_end
    tt, yy = t[keep], y[keep]
    if tt.size < 2 * f.size + 3:
        raise InputError("the analysis window holds too few samples")
    k = 2 if detrend else 1
    x = np.empty((tt.size, k + 2 * f.size))
    x[:, 0] = 1.0
    if detrend:
        tc = tt - tt.mean()
        x[:, 1] = tc / max(float(np.sqrt(np.mean(tc * tc))), 1e-300)
    for i, fi in enumerate(f):
        np.sin(2 * np.pi * fi * tt, out=x[:, k + 2 * i])
        np.cos(2 * np.pi * fi * tt, out=x[:, k + 2 * i + 1])
    coef = _least_squares(x, yy)
    return np.hypot(coef[k::2], coef[k + 1::2])


#: Above this condition number of the Gram matrix (close frequencies on a short window)
#: the normal equations lose digits, and the SVD solve is used instead.
_GRAM_COND_MAX = 1e8


def _least_squares(x, y):
    """Least-squares coefficients. The columns (a constant, a unit-RMS slope, sines) are
    close to orthogonal over a long window, so the normal equations are accurate and several
    times faster than an SVD of the tall matrix (a campaign fits hundreds of windows)."""
    gram = x.T @ x
    if np.linalg.cond(gram) < _GRAM_COND_MAX:
        return np.linalg.solve(gram, x.T @ y)
    return np.linalg.lstsq(x, y, rcond=None)[0]


def spectrum(t, y, *, t_start: float | None = None):
    """Single-sided amplitude spectrum ``(freq_hz, amplitude)`` with a Hann window."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t_start is not None:
        y = y[t >= t_start]
        t = t[t >= t_start]
    dt = float(np.median(np.diff(t)))
    w = np.hanning(y.size)
    amp = 2 * np.abs(np.fft.rfft((y - y.mean()) * w)) / w.sum()
    return np.fft.rfftfreq(y.size, dt), amp


def containment_pct(open_loop, closed_loop):
    """``100 (OL - CL) / OL``: positive when the controller reduces the vibration."""
    ol = np.asarray(open_loop, dtype=float)
    cl = np.asarray(closed_loop, dtype=float)
    if np.any(ol <= 0):
        raise InputError("open-loop amplitudes must be > 0")
    return 100.0 * (ol - cl) / ol


def settling_time(t, y, *, t_step: float = 0.0, band: float = 0.02,
                  final: float | None = None, initial: float | None = None) -> float:
    """Time after ``t_step`` from which ``y`` stays within ``band`` of the step size
    around its final value (2 % by default). NaN if it never settles."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    after = t >= t_step
    tt, yy = t[after], y[after]
    y_final = yy[-1] if final is None else final
    y_init = (y[~after][-1] if np.any(~after) else yy[0]) if initial is None else initial
    size = abs(y_final - y_init)
    if size == 0:
        return 0.0
    outside = np.abs(yy - y_final) > band * size
    if outside[-1]:
        return float("nan")
    if not outside.any():
        return 0.0
    last = int(np.flatnonzero(outside)[-1])
    return float(tt[last + 1] - t_step)


def overshoot(t, y, *, t_step: float = 0.0, final: float | None = None,
              initial: float | None = None) -> float:
    """Largest excursion past the final value, in the output's units (>= 0)."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    after = t >= t_step
    yy = y[after]
    y_final = yy[-1] if final is None else final
    y_init = (y[~after][-1] if np.any(~after) else yy[0]) if initial is None else initial
    direction = np.sign(y_final - y_init) or 1.0
    return float(max(0.0, np.max(direction * (yy - y_final))))


def rms(y) -> float:
    y = np.asarray(y, dtype=float)
    return float(np.sqrt(np.mean((y - y.mean()) ** 2)))


def bode(system, freqs_hz):
    """Magnitude and phase [deg] of a python-control system at ``freqs_hz``."""
    import control

    w = 2 * np.pi * np.asarray(freqs_hz, dtype=float)
    resp = control.frequency_response(control.ss(system), w)
    h = np.atleast_1d(np.squeeze(resp.complex))
    return np.abs(h), np.degrees(np.unwrap(np.angle(h)))


def margins(loop) -> dict:
    """Gain margin [dB], phase margin [deg] and their crossover frequencies [Hz]."""
    import warnings

    import control

    with warnings.catch_warnings():
        # python-control falls back from its polynomial method to the frequency
        # response where the loop's polynomial is ill-conditioned (a high-order sampled
        # loop): the fallback is the accurate one, not a fault to report
        warnings.filterwarnings("ignore", message="stability_margins: Falling back")
        gm, pm, _, wpc, wgc, _ = control.stability_margins(loop)
    return {"gain_margin_db": float(20 * np.log10(gm)) if np.isfinite(gm) and gm > 0 else
            float("inf"), "phase_margin_deg": float(pm),
            "phase_crossover_hz": float(wpc / (2 * np.pi)),
            "gain_crossover_hz": float(wgc / (2 * np.pi))}
