"""Figures of the robotics layer: workspace and validation trajectories in 3-D."""

from __future__ import annotations

import numpy as np

from .figures import plt

__all__ = ["plot_workspace_and_trajectories"]


def plot_workspace_and_trajectories(robot, trajectories, n_workspace: int = 3000, seed: int = 0):
    """The learned joints' workspace (sampled) and the validation paths (cf. thesis
    Figures 101, 104, 110)."""
    rng = np.random.default_rng(seed)
    lo, hi = robot.learn_ranges[:, 0], robot.learn_ranges[:, 1]
    q = robot.full_joints(rng.uniform(lo, hi, (n_workspace, len(robot.learn))))
    ws = robot.position(q) * 1e3
    fig = plt.figure(figsize=(11, 5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.scatter(ws[:, 0], ws[:, 1], ws[:, 2], s=1, alpha=0.15, color="tab:blue")
    for tr in trajectories:
        if tr.level == "nominal":
            p = tr.points * 1e3
            ax.plot(p[:, 0], p[:, 1], p[:, 2], lw=1.5, label=tr.name)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ax.set_title(f"{robot.name}: learned workspace and paths")
    ax.legend(loc="upper left", fontsize=8)
    ax2 = fig.add_subplot(1, 2, 2, projection="3d")
    for tr in trajectories:
        p = tr.points * 1e3
        style = {"low": ":", "nominal": "-", "high": "--"}[tr.level]
        ax2.plot(p[:, 0], p[:, 1], p[:, 2], style, lw=1)
    ax2.set_title("paths at -20 %, nominal, +20 %")
    ax2.set_xlabel("x [mm]")
    ax2.set_ylabel("y [mm]")
    ax2.set_zlabel("z [mm]")
    return fig
