"""FK model validation on the four trajectories and the workflow of thesis Figure 100.

The mean Euclidean error (eq. 57) between a model and the reference along every
trajectory, at nominal size and at -20 % / +20 % (reported, like Table 14, as the MEE
and its change at the perturbed sizes). With a jog file the DH model is identified
first; if its MEE exceeds the threshold the workflow says so and falls back to the
reference DH table (the "repeat with more points, or give the DH table" branch).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .identify import JogData, identify_dh, mean_euclidean_error
from .ik_numeric import solve_ik
from .robot import Robot
from .trajectories import validation_trajectories

__all__ = ["fk_validation", "validation_workflow"]


def fk_validation(reference: Robot, model: Robot, trajectories=None) -> list[dict]:
    """MEE [mm] of ``model`` against ``reference`` on the reference's trajectory joints."""
    trajectories = trajectories or validation_trajectories(reference)
    rows = {}
    for tr in trajectories:
        p_ref = reference.position(tr.q)
        p_mod = model.position(tr.q)
        rows.setdefault(tr.name, {})[tr.level] = (mean_euclidean_error(p_mod, p_ref) * 1e3,
                                                  float(np.max(np.linalg.norm(
                                                      p_mod - p_ref, axis=1))) * 1e3)
    out = []
    for name, lv in rows.items():
        nominal = lv["nominal"][0]

        def change(level, nominal=nominal, lv=lv):
            return 100.0 * (lv[level][0] - nominal) / nominal if nominal > 0 else 0.0

        out.append({"name": name, "mee_mm": nominal, "max_mm": lv["nominal"][1],
                    "mee_low_mm": lv["low"][0], "mee_high_mm": lv["high"][0],
                    "low_change_pct": change("low"), "high_change_pct": change("high")})
    return out


def validation_workflow(reference: Robot, jog: JogData | None = None, *,
                        threshold_mm: float = 0.06, **identify_kw) -> dict:
    """Validate ``reference`` (round trip IK(FK(q)) on the trajectories), and with a jog
    file identify a DH model and accept it only if its MEE is below ``threshold_mm``."""
    trajectories = validation_trajectories(reference)
    report: dict = {"robot": reference.name, "trajectories": [
        {"name": t.name, "level": t.level, "points": int(t.points.shape[0])}
        for t in trajectories]}
    # the reference's own consistency: its IK reproduces the path joints through its FK
    worst = 0.0
    for tr in trajectories:
        res = solve_ik(reference, reference.position(tr.q), bounds=reference.learn_ranges)
        worst = max(worst, float(res.position_error.max()))
    report["round_trip_max_error_mm"] = worst * 1e3
    if jog is None:
        report["decision"] = "reference model validated (no jog data given)"
        report["model"] = "reference"
        return report
    ident = identify_dh(jog, name=f"{reference.name} (identified)", **identify_kw)
    model = replace(ident.robot, learn=reference.learn, learn_ranges=reference.learn_ranges,
                    hold=reference.hold, trajectory_tilt=reference.trajectory_tilt)
    rows = fk_validation(reference, model, trajectories)
    worst_mee = max(r["mee_mm"] for r in rows)
    report.update({
        "identification": {
            "pairs": [p.__dict__ for p in ident.pairs], "warnings": ident.warnings,
            "jog_rms_mm_geometric": ident.rms_before * 1e3,
            "jog_rms_mm_calibrated": ident.rms_after * 1e3},
        "mee": rows, "threshold_mm": threshold_mm, "max_mee_mm": worst_mee})
    if worst_mee <= threshold_mm:
        report["decision"] = (f"identified model accepted: MEE {worst_mee:.4f} mm <= "
                              f"{threshold_mm} mm")
        report["model"] = "identified"
    else:
        report["decision"] = (f"identified model rejected: MEE {worst_mee:.4f} mm > "
                              f"{threshold_mm} mm; repeat the jogs with more points or a "
                              "wider sweep, or use the reference DH table (used now)")
        report["model"] = "reference"
    report["identified_robot"] = model
    return report
