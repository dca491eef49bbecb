"""FK model validation on the four trajectories and the workflow of thesis Figure 100.

The mean Euclidean error (eq. 57) between a model and the reference along every
trajectory, at nominal size and at -20 % / +20 % (reported, like Table 14, as the MEE
and its change at the perturbed sizes). With a jog file the DH model is identified
first; if its MEE exceeds the threshold the workflow says so and falls back to the
reference DH table (the "repeat with more points, or give the DH table" branch).

A jog tracks a tool point, so the identified model's FK is that point, not the flange.
The reference is compared with it at the same point: the robot file's ``[tool]`` offset
where it gives one, else the offset in the last frame that best maps the reference's FK
onto the jog's measurements (linear least squares), reported with its residual (a large
one says the jog is not of this robot, or not in its base frame).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .identify import JogData, identify_dh, mean_euclidean_error
from .ik_numeric import solve_ik
from .robot import Robot
from .trajectories import validation_trajectories

__all__ = ["fk_validation", "validation_workflow", "jog_tool_point"]


def jog_tool_point(reference: Robot, jog: JogData) -> tuple[np.ndarray, float]:
    """The tool point (last frame, m) that best maps ``reference``'s FK onto the jog's
    tracked positions, and the rms residual [m] of that fit.

    With flange transforms ``(R_k, p_k)`` and measurements ``m_k``, ``m_k = p_k + R_k t``
    is linear in ``t``: one least-squares solve over every sample.
    """
    # the last DH frame, where a robot's tool offset applies (Robot.tool), not the tool
    # frame a URDF's tip turns it into: fitted in one and applied in the other, a UR5's
    # perfect jog missed by twice the offset
    flange = replace(reference, tool=np.zeros(3), tool_rotation=np.eye(3)).fk(jog.q)
    r, p = flange[:, :3, :3], flange[:, :3, 3]
    t, *_ = np.linalg.lstsq(r.reshape(-1, 3), (jog.p - p).reshape(-1), rcond=None)
    residual = jog.p - p - np.einsum("nij,j->ni", r, t)
    return t, float(np.sqrt(np.mean(np.sum(residual**2, axis=1))))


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
    identify_kw.setdefault("limits", reference.limits)
    ident = identify_dh(jog, name=f"{reference.name} (identified)", **identify_kw)
    tool, tool_rms = jog_tool_point(reference, jog)
    if np.any(reference.tool):
        tool_source = "robot file"
        tool = reference.tool
        tool_rms = float(np.sqrt(np.mean(np.sum(
            (jog.p - reference.position(jog.q))**2, axis=1))))
    else:
        tool_source = "fitted to the jog"
    at_tool = replace(reference, tool=np.asarray(tool, dtype=float))
    model = replace(ident.robot, learn=reference.learn, learn_ranges=reference.learn_ranges,
                    hold=reference.hold, trajectory_tilt=reference.trajectory_tilt)
    rows = fk_validation(at_tool, model, trajectories)
    worst_mee = max(r["mee_mm"] for r in rows)
    report.update({
        "identification": {
            "pairs": [p.__dict__ for p in ident.pairs], "warnings": ident.warnings,
            "jog_rms_mm_geometric": ident.rms_before * 1e3,
            "jog_rms_mm_calibrated": ident.rms_after * 1e3,
            "expected_error_mm": {k: v * 1e3 for k, v in ident.expected_error.items()}},
        "tool_point": {"offset_mm": (np.asarray(tool) * 1e3).tolist(),
                       "source": tool_source, "jog_rms_mm": tool_rms * 1e3},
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
