"""Figures of the spindle platform: time and FFT plots per test, force curve, Bode."""

from __future__ import annotations

import numpy as np

from .figures import plt

__all__ = ["plot_test", "plot_force_curve", "plot_bode", "plot_poles"]

_COLOURS = {"primary": "tab:blue", "passive": "tab:red", "active": "tab:green"}


def plot_test(result, window):
    """Primary displacement in time and frequency for the three configurations, and the
    stack's elongation (the thesis's Figures 22-42)."""
    from ..sim.analysis import spectrum

    fig, axes = plt.subplots(3, 1, figsize=(8, 8), constrained_layout=True)
    for name, res in result.series.items():
        axes[0].plot(res.t, res.output("x1") * 1e6, lw=0.7, color=_COLOURS[name], label=name)
        f, amp = spectrum(res.t, res.output("x1"), t_start=window[0])
        keep = f <= 2.5 * max(result.freqs_hz)
        axes[1].plot(f[keep], amp[keep] * 1e6, color=_COLOURS[name], label=name)
    act = result.series["active"]
    axes[2].plot(act.t, act.output("e") * 1e6, lw=0.7, color="tab:green")
    axes[0].set(xlabel="time [s]", ylabel="x1 [µm]",
                title=f"{result.controller} test {result.test}")
    axes[1].set(xlabel="frequency [Hz]", ylabel="amplitude [µm]")
    axes[2].set(xlabel="time [s]", ylabel="PEA elongation [µm]")
    for ax in axes[:2]:
        ax.legend(loc="upper right")
    return fig


def plot_force_curve(freqs_hz, curves: dict):
    """Maximum inertial force against frequency (Figures 4 and 13)."""
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    for label, force in curves.items():
        ax.plot(freqs_hz, force, label=label)
    ax.set(xlabel="frequency [Hz]", ylabel="max. inertial force [N]", yscale="log")
    ax.legend()
    return fig


def plot_bode(freqs_hz, curves: dict):
    """|x1/F| of the three configurations (Figure 35), in µm/N."""
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    for name, mag in curves.items():
        ax.semilogx(freqs_hz, 20 * np.log10(mag * 1e6), color=_COLOURS.get(name), label=name)
    ax.set(xlabel="frequency [Hz]", ylabel="|x1/F| [dB re 1 µm/N]")
    ax.legend()
    return fig


def plot_poles(poles, title: str = "eq. 51 poles"):
    """Pole map of eq. 51 in Hz (Figure 25)."""
    fig, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    p = np.asarray(poles) / (2 * np.pi)
    ax.plot(p.real, p.imag, "x", ms=10, mew=2)
    for z in p:
        ax.annotate(f"{z.real:.0f}{z.imag:+.0f}j Hz", (z.real, z.imag),
                    textcoords="offset points", xytext=(6, 6), fontsize=8)
    ax.axhline(0, color="0.6", lw=0.8)
    ax.axvline(0, color="0.6", lw=0.8)
    ax.set(xlabel="real [Hz]", ylabel="imaginary [Hz]", title=title)
    return fig
