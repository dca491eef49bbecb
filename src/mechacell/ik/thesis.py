"""The thesis's learned-IK results (Tables 16-17 for the IRB140, 20-21 for the LR Mate),
shaped like mechacell's metrics so that they stand in the adjacent column."""

from __future__ import annotations

from ..io.thesis import thesis_data

__all__ = ["scheme_name", "thesis_results", "side_by_side"]

_TRAJ_KEYS = ("mae_mm", "mse_mm2", "rmse_mm", "maxe_mm")
_PART_KEYS = ("mse_rad2", "rmse_rad", "maxe_rad")


def scheme_name(model) -> str:
    """``sequential-base``, ``sequential-tcp`` or ``global`` for a fitted model."""
    return "global" if model.scheme == "global" else f"sequential-{model.order}"


def thesis_results(robot_ref: str, scheme: str) -> dict:
    """``{"trajectories": {path: {mae_mm, ...}}, "parts": {train|val|test: {mse_rad2, ...}},
    "sources": {"trajectories": table, "parts": table}}`` for a catalog robot and scheme;
    empty for a robot the thesis did not study."""
    data = thesis_data("ik").get(robot_ref.lower())
    if not isinstance(data, dict) or "trajectories" not in data:
        return {}
    traj = data["trajectories"].get(scheme, {})
    parts = data.get("parts", {}).get(scheme, {})
    return {"trajectories": {p: dict(zip(_TRAJ_KEYS, v, strict=True)) for p, v in traj.items()},
            "parts": {p: dict(zip(_PART_KEYS, v, strict=True)) for p, v in parts.items()},
            "sources": {"trajectories": data.get("source_trajectories", ""),
                        "parts": data.get("source_parts", "")}}


def side_by_side(metrics: dict, thesis: dict) -> dict:
    """Rows of the two thesis tables, ours beside theirs (``None`` where the thesis is
    silent): nominal trajectories (Table 16/20) and train/val/test (Table 17/21)."""
    t_traj, t_parts = thesis.get("trajectories", {}), thesis.get("parts", {})
    traj = [{"name": r["name"]}
            | {k: r[k] for k in _TRAJ_KEYS}
            | {f"thesis_{k}": t_traj.get(r["name"], {}).get(k) for k in _TRAJ_KEYS}
            for r in metrics["trajectories"] if r["level"] == "nominal"]
    parts = [{"part": p}
             | {k: metrics[p][k] for k in _PART_KEYS}
             | {f"thesis_{k}": t_parts.get(p, {}).get(k) for k in _PART_KEYS}
             for p in ("train", "val", "test") if p in metrics]
    return {"trajectories": traj, "parts": parts}
