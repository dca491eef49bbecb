"""Figures of the chatter commands: lobe diagrams and a simulated cut."""

from __future__ import annotations

import numpy as np

from .figures import plt

__all__ = ["plot_lobes", "plot_milling"]

_KIND_MARK = {"hopf": ".", "flip": "x", "fold": "+"}


def plot_lobes(curves: dict, title: str = ""):
    """Critical depth [mm] against speed, one curve per entry of ``curves``
    (``{label: Lobes}``); period-doubling (flip) borders marked."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for label, lob in curves.items():
        depth = lob.critical_depth_m * 1e3
        line, = ax.plot(lob.rpm, depth, label=label, lw=1.2)
        flip = np.array([k == "flip" for k in lob.kind])
        if flip.any():
            ax.plot(lob.rpm[flip], depth[flip], "x", ms=3, color=line.get_color())
    ax.set_xlabel("spindle speed [rpm]")
    ax.set_ylabel("critical axial depth [mm]")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(title="x: period doubling", fontsize=8)
    ax.set_title(title or "Stability lobes (stable below the curve)")
    return fig


def plot_milling(run, title: str = ""):
    """A simulated cut: the displacement, its spectrum with the tooth-passing harmonics,
    and the once-per-tooth samples (a fixed point when stable, a cloud in chatter)."""
    from ..sim.analysis import spectrum

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    t, y = run.t, run.displacement * 1e6
    axes[0].plot(t, y[:, 0], lw=0.6, label="x")
    axes[0].plot(t, y[:, 1], lw=0.6, label="y")
    axes[0].set_xlabel("time [s]")
    axes[0].set_ylabel("displacement [µm]")
    axes[0].legend(fontsize=8)
    half = t >= t[len(t) // 2]
    f, amp = spectrum(t[half], np.hypot(y[half, 0], y[half, 1]))
    axes[1].semilogy(f, np.maximum(amp, 1e-9), lw=0.7)
    tooth = 1.0 / run.tooth_period_s
    for k in range(1, int(f.max() / tooth) + 1):
        axes[1].axvline(k * tooth, color="0.8", lw=0.5, zorder=0)
    for hz in run.chatter_hz:
        axes[1].axvline(hz, color="tab:red", lw=0.8, ls="--")
    axes[1].set_xlim(0, min(f.max(), 8 * max(run.chatter_hz + [tooth])))
    axes[1].set_xlabel("frequency [Hz] (grey: tooth passing, red: chatter)")
    axes[1].set_ylabel("amplitude [µm]")
    p = run.per_tooth * 1e6
    n = len(p)
    axes[2].plot(p[n // 2:, 0], p[n // 2:, 1], ".", ms=3)
    axes[2].set_xlabel("x once per tooth [µm]")
    axes[2].set_ylabel("y once per tooth [µm]")
    verdict = "chatter" if run.chatter else "stable"
    fig.suptitle(title or f"{verdict}: growth {run.growth_per_period:.4f} per tooth period")
    fig.tight_layout()
    return fig
