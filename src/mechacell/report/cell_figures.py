"""Figures of the cell: the critical depth along a planned toolpath."""

from __future__ import annotations

import numpy as np

from .figures import plt

__all__ = ["plot_path_plan"]


def plot_path_plan(plan, rpm: float):
    """The chosen posture's critical depth per path point, within the band from the
    point's shallowest to its deepest posture, the bottlenecks marked."""
    chosen = np.array([np.nan if p is None else p.depth_m for p in plan.chosen]) * 1e3
    x = np.arange(1, chosen.size + 1)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.fill_between(x, np.array(plan.worst_m) * 1e3, np.array(plan.best_m) * 1e3,
                    color="0.85", label="all postures at the point")
    ax.plot(x, chosen, "-o", ms=3, label="the plan (joint steps bounded)")
    low = np.array(plan.bottlenecks) + 1
    ax.plot(low, chosen[low - 1], "rv", label="bottleneck")
    if np.isfinite(plan.fixed_depth_m):
        ax.axhline(plan.fixed_depth_m * 1e3, color="C1", ls="--", lw=1,
                   label="rotation held at 0: its plan's least")
    gone = np.array(plan.unreachable, dtype=int) + 1
    if gone.size:
        ax.plot(gone, np.zeros(gone.size), "kx", label="unreachable")
    ax.set_xlabel("path point")
    ax.set_ylabel("critical depth [mm]")
    ax.set_title(f"Critical depth along the path at {rpm:g} rpm")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
