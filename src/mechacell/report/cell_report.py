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
            f"<p>{made}</p>{fig}</section><section><h2>Points</h2>{html_table(head, rows)}"
            f"</section><p>mechacell {html.escape(version)}</p></main></body></html>")
