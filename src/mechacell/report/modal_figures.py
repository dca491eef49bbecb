"""Figures of the modal commands: an FRF with its coherence, and a modal fit over its
stabilisation diagram."""

from __future__ import annotations

import numpy as np

from .figures import plt

__all__ = ["plot_frf", "plot_modal_fit"]


def plot_frf(frf, title: str = ""):
    """|receptance| and phase of one FRF, with its coherence where measured."""
    rows = 3 if frf.coherence is not None else 2
    fig, axes = plt.subplots(rows, 1, figsize=(8, 2.4 * rows), sharex=True)
    axes[0].semilogy(frf.freq_hz, np.abs(frf.h), lw=0.8)
    axes[0].set_ylabel("|receptance| [m/N]")
    axes[1].plot(frf.freq_hz, np.degrees(np.angle(frf.h)), lw=0.8)
    axes[1].set_ylabel("phase [deg]")
    if frf.coherence is not None:
        axes[2].plot(frf.freq_hz, frf.coherence, lw=0.8)
        axes[2].set_ylim(0, 1.05)
        axes[2].set_ylabel("coherence")
    if frf.usable_to_hz:
        for ax in axes:
            ax.axvline(frf.usable_to_hz, color="0.5", ls=":", lw=1)
    axes[-1].set_xlabel("frequency [Hz]")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title(title or f"FRF {frf.name} ({frf.n_averages} hit(s); dotted: the "
                      "hammer's usable band)")
    fig.tight_layout()
    return fig


def plot_modal_fit(fit, title: str = ""):
    """Top: the stabilisation diagram (poles per model order; filled: stable) over the
    FRF's magnitude, the chosen modes marked. Bottom: the FRF against the modal model."""
    frf = fit.frf
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    st = fit.stabilisation
    for order, f, stable in zip(st.orders, st.freq_hz, st.stable, strict=False):
        inside = (f >= frf.freq_hz[0]) & (f <= frf.freq_hz[-1])
        ax.plot(f[inside & ~stable], np.full((inside & ~stable).sum(), order), ".",
                ms=2, color="0.75")
        ax.plot(f[inside & stable], np.full((inside & stable).sum(), order), "o", ms=2.5,
                color="C0")
    ax.set_ylabel("model order")
    for m in fit.modes:
        ax.axvline(m.freq_hz, color="C3", lw=0.8, alpha=0.7)
    mag = ax.twinx()
    mag.semilogy(frf.freq_hz, np.abs(frf.as_measured), color="k", lw=0.7)
    mag.set_ylabel(f"|FRF| ({frf.measured_as} / N)")
    ax.set_title(title or f"{frf.name}: {len(fit.modes)} modes (red), stable poles (blue)")
    power = (2j * np.pi * frf.freq_hz) ** {"displacement": 0, "velocity": 1,
                                           "acceleration": 2}[frf.measured_as]
    shift = 1.0 / frf.window_decay_s if frf.window_decay_s else 0.0
    model = _windowed(fit, shift) * power
    bx.semilogy(frf.freq_hz, np.abs(frf.as_measured), "k", lw=0.8, label="measured")
    bx.semilogy(frf.freq_hz, np.abs(model), "C3--", lw=1.0,
                label=f"modal model ({100 * fit.fit_error:.1f} % error)")
    bx.set_xlabel("frequency [Hz]")
    bx.set_ylabel(f"|FRF| ({frf.measured_as} / N)")
    bx.legend(fontsize=8)
    for a in (ax, bx):
        a.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def _windowed(fit, shift: float) -> np.ndarray:
    """The model as the (windowed) measurement saw it: every pole moved by the window."""
    jw = 2j * np.pi * fit.frf.freq_hz
    h = np.zeros(jw.shape, complex)
    for m in fit.modes:
        p = m.pole - shift
        h += m.residue / (jw - p) + np.conj(m.residue) / (jw - np.conj(p))
    return h - fit.lower_residual / (2 * np.pi * fit.frf.freq_hz) ** 2 + fit.upper_residual
