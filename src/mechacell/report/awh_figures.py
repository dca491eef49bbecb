"""Figures of the workpiece holder: test time plots, steps, coupling Bode, containment."""

from __future__ import annotations

import numpy as np

from .figures import plt

__all__ = ["plot_test", "plot_step", "plot_coupling", "plot_containment"]

_SCALE = {"z": ("z [µm]", 1e6), "theta_x": ("θx [µrad]", 1e6), "theta_y": ("θy [µrad]", 1e6)}


def plot_test(result, window=None):
    """DOFs (left) and actuators (right), OL grey and CL coloured (Figures 50–59)."""
    cl, ol = result.closed, result.open
    fig, axes = plt.subplots(3, 2, figsize=(11, 7), sharex=True)
    for j, name in enumerate(("z", "theta_x", "theta_y")):
        label, s = _SCALE[name]
        axes[j, 0].plot(ol.t, ol.output(name) * s, color="0.6", lw=0.6, label="OL")
        axes[j, 0].plot(cl.t, cl.output(name) * s, lw=0.6, label="CL")
        axes[j, 0].set_ylabel(label)
    for i, a in enumerate("ABC"):
        axes[i, 1].plot(ol.t, ol.output(f"z_{a}") * 1e6, color="0.6", lw=0.6, label="OL")
        axes[i, 1].plot(cl.t, cl.output(f"z_{a}") * 1e6, lw=0.6, label="CL")
        axes[i, 1].set_ylabel(f"PEA {a} [µm]")
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
        if window is not None:
            ax.axvspan(*window, color="tab:green", alpha=0.06)
    axes[0, 0].legend(loc="upper right")
    axes[-1, 0].set_xlabel("time [s]")
    axes[-1, 1].set_xlabel("time [s]")
    fig.suptitle(f"AWH test {result.test}: " + ", ".join(f"{f:g} Hz" for f in result.freqs_hz))
    fig.tight_layout()
    return fig


def plot_step(step):
    """The three DOFs during a step test (Figures 47–49)."""
    res = step.result
    fig, axes = plt.subplots(3, 1, figsize=(8, 6), sharex=True)
    for ax, name in zip(axes, ("z", "theta_x", "theta_y"), strict=True):
        label, s = _SCALE[name]
        ax.plot(res.t, res.output(name) * s)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"AWH step on {step.axis}: 2 % settling {step.settling_time_s * 1e3:.1f} ms")
    fig.tight_layout()
    return fig


def plot_coupling(freqs, mag, phase):
    """|z_i / f_j| in µm/kN and phase for every pair (Figure 43)."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, zi in enumerate("ABC"):
        for j, fj in enumerate("ABC"):
            ls = "-" if i == j else "--"
            a1.semilogx(freqs, 20 * np.log10(mag[i, j] * 1e9), ls, label=f"z{zi}/f{fj}")
            a2.semilogx(freqs, phase[i, j], ls)
    a1.set_ylabel("magnitude [dB re 1 µm/kN]")
    a2.set_ylabel("phase [deg]")
    a2.set_xlabel("frequency [Hz]")
    a1.legend(ncol=3, fontsize=7)
    for ax in (a1, a2):
        ax.grid(alpha=0.3, which="both")
    fig.suptitle("AWH coupling: line force to line elongation")
    fig.tight_layout()
    return fig


def plot_containment(freqs, curves: dict, points=None):
    """Containment [%] against frequency (Figure 46b), with measured points if given."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for label, c in curves.items():
        ax.semilogx(freqs, c, label=label)
    if points:
        for label, (f, c) in points.items():
            ax.semilogx(f, c, "o", label=label)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("containment [%]")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.tight_layout()
    return fig
