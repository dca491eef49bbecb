"""The page of a toolpath plan (``mechacell cell plan --html``): one self-contained file,
the depth along the path, each point's posture, the bottlenecks marked."""

from __future__ import annotations

import html
import tempfile
from pathlib import Path

import numpy as np

from .cell_figures import plot_path_plan
from .html import CSS, html_figure, html_table

__all__ = ["render_plan_page"]


def render_plan_page(plan, joint_names, rpm: float, sources: dict, version: str) -> str:
    """The page: what was planned from what, the depth along the path, and a row per
    point (its joints, rotation about the tool axis, critical depth, chatter frequency,
    and the range over all its postures)."""
    low = set(plan.bottlenecks)
    rows = []
    for i, p in enumerate(plan.chosen):
        if p is None:
            rows.append([f"{i + 1} <b>unreachable</b>", *([""] * (len(joint_names) + 4))])
            continue
        mark = " <b>bottleneck</b>" if i in low else ""
        rows.append([f"{i + 1}{mark}", *(f"{v:.4f}" for v in p.q),
                     f"{np.rad2deg(p.rotation):.1f}", f"{p.depth_m * 1e3:.3f}",
                     f"{plan.worst_m[i] * 1e3:.3f}–{plan.best_m[i] * 1e3:.3f}",
                     f"{p.limiting_hz:.1f}"])
    head = ["point", *[f"{n} [rad]" for n in joint_names], "rotation [°]",
            "critical depth [mm]", "all postures [mm]", "chatter [Hz]"]
    made = "; ".join(f"{html.escape(k)}: {html.escape(str(v))}" for k, v in sources.items())
    with tempfile.TemporaryDirectory() as tmp:
        fig = html_figure(plot_path_plan(plan, rpm), "The plan's critical depth per point "
                          "(line) within the range of all the point's postures (band)",
                          Path(tmp), "depth")
    return (f"<!doctype html><html><head><meta charset='utf-8'><title>Toolpath plan</title>"
            f"<style>{CSS}</style></head><body><main><h1>Toolpath plan at {rpm:g} rpm</h1>"
            f"<section><p>The path's smallest critical depth: <b>{plan.min_depth_m * 1e3:.3g} "
            f"mm</b>, at point(s) {', '.join(str(i + 1) for i in plan.bottlenecks)}. Each "
            "point's posture (rotation about the tool axis and IK branch) was chosen to "
            "maximise the smallest depth along the path under the joint-step bound.</p>"
            f"<p>{_against(plan)}</p><p>{made}</p>{fig}</section>"
            f"<section><h2>Points</h2>{html_table(head, rows)}"
            f"</section><p>mechacell {html.escape(version)}</p></main></body></html>")


def _against(plan) -> str:
    """The choice beside a planner that holds the rotation and beside the worst posture."""
    def mm(v):
        return f"{v * 1e3:.3g} mm" if np.isfinite(v) else "no plan within the joint step"

    best = ("" if not np.isfinite(plan.best_fixed_rotation) else
            f"; at the best fixed rotation ({np.rad2deg(plan.best_fixed_rotation):.0f}°) "
            f"{mm(plan.best_fixed_depth_m)}")
    text = (f"Holding the rotation about the tool axis at 0° (the tool frame's x along the "
            f"feed) the whole path, the best plan's smallest depth is "
            f"{mm(plan.fixed_depth_m)}{best}; the shallowest posture anywhere on the path "
            f"chatters from {plan.shallowest_m * 1e3:.3g} mm.")
    if plan.unreachable:
        text += (" No posture within the joint limits reaches point(s) "
                 + ", ".join(str(i + 1) for i in plan.unreachable)
                 + ": the path is planned in the runs between them.")
    return text
