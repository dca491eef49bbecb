"""Figures of the piezo models: hysteresis loops, fits, creep, amplifier limits."""

from __future__ import annotations

import numpy as np

from .figures import plt, save

__all__ = ["plot_loops", "plot_fit", "plot_creep", "plot_amplifier_limit", "save"]


def plot_loops(loops: list[dict], title: str):
    """``loops``: dicts with ``freq_hz``, ``v`` [V] and ``x`` [m] over whole cycles."""
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    for lp in loops:
        ax.plot(lp["v"], lp["x"] * 1e6, label=f"{lp['freq_hz']:g} Hz")
    if loops and "x_linear" in loops[0]:
        ax.plot(loops[0]["v"], loops[0]["x_linear"] * 1e6, "k--", lw=0.8, label="linear (IEEE)")
    ax.set_xlabel("expected voltage [V]")
    ax.set_ylabel("displacement [µm]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig


def plot_fit(v, x_meas, x_fit, title: str):
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
    ax1.plot(v, x_meas * 1e6, ".", ms=2, alpha=0.5, label="measured")
    ax1.plot(v, x_fit * 1e6, "-", lw=1, label="fitted")
    ax1.set_xlabel("voltage [V]")
    ax1.set_ylabel("displacement [µm]")
    ax1.legend()
    ax1.grid(True, alpha=0.3)
    ax2.plot((x_fit - x_meas) * 1e6, lw=0.6)
    ax2.set_xlabel("sample")
    ax2.set_ylabel("fit error [µm]")
    ax2.grid(True, alpha=0.3)
    fig.suptitle(title)
    return fig


def plot_creep(t, curves: dict[str, np.ndarray], title: str):
    """``curves``: label -> displacement [m] on ``t`` [s]."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for label, y in curves.items():
        ax.plot(t, y * 1e6, label=label)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("displacement [µm]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig


def plot_amplifier_limit(freq, amp_curves: dict[str, np.ndarray], trace: dict | None,
                         title: str):
    """Largest undistorted amplitude vs frequency, and optionally one slew-limited trace."""
    ncols = 2 if trace else 1
    fig, axes = plt.subplots(1, ncols, figsize=(5.6 * ncols, 4.2))
    axes = np.atleast_1d(axes)
    for label, a in amp_curves.items():
        axes[0].loglog(freq, a, label=label)
    axes[0].set_xlabel("frequency [Hz]")
    axes[0].set_ylabel("largest undistorted amplitude [V]")
    axes[0].grid(True, which="both", alpha=0.3)
    axes[0].legend()
    if trace:
        axes[1].plot(trace["t"] * 1e3, trace["expected"], label="expected")
        axes[1].plot(trace["t"] * 1e3, trace["actual"], label="amplifier output")
        axes[1].set_xlabel("time [ms]")
        axes[1].set_ylabel("voltage [V]")
        axes[1].grid(True, alpha=0.3)
        axes[1].legend()
    fig.suptitle(title)
    return fig
