"""The thesis's learned-IK results (Tables 16-17 for the IRB140, 20-21 for the LR Mate),
shaped like mechacell's metrics so that they stand in the adjacent column."""

from __future__ import annotations

from functools import cache

from pydantic import ValidationError

from ..errors import InputError
from ..io.thesis import thesis_data
from ..schema import StrictModel

__all__ = ["scheme_name", "thesis_results", "side_by_side"]

_TRAJ_KEYS = ("mae_mm", "mse_mm2", "rmse_mm", "maxe_mm")
_PART_KEYS = ("mse_rad2", "rmse_rad", "maxe_rad")


class _Trajectory(StrictModel):
    mae_mm: float
    mse_mm2: float
    rmse_mm: float
    maxe_mm: float


class _Part(StrictModel):
    mse_rad2: float
    rmse_rad: float
    maxe_rad: float


class _RobotResults(StrictModel):
    """One robot's tables (16/17 or 20/21) of data/thesis/ik.toml."""

    global_layers: int
    source_trajectories: str
    source_parts: str
    trajectories: dict[str, dict[str, _Trajectory]]
    parts: dict[str, dict[str, _Part]] = {}


@cache
def _tables() -> dict[str, _RobotResults]:
    raw = thesis_data("ik")
    try:
        return {k: _RobotResults.model_validate(v) for k, v in raw.items()
                if k != "tolerance"}
    except ValidationError as e:
        raise InputError(f"data/thesis/ik.toml: {e}") from None


def scheme_name(model) -> str:
    """``sequential-base``, ``sequential-tcp``, ``global`` or ``wrist`` for a fitted model."""
    return model.scheme if model.scheme in ("global", "wrist") else f"sequential-{model.order}"


def thesis_results(robot_ref: str, scheme: str) -> dict:
    """``{"trajectories": {path: {mae_mm, ...}}, "parts": {train|val|test: {mse_rad2, ...}},
    "sources": {"trajectories": table, "parts": table}}`` for a catalog robot and scheme;
    empty for a robot the thesis did not study."""
    data = _tables().get(robot_ref.lower())
    if data is None:
        return {}
    traj = data.trajectories.get(scheme, {})
    parts = data.parts.get(scheme, {})
    return {"trajectories": {p: v.model_dump() for p, v in traj.items()},
            "parts": {p: v.model_dump() for p, v in parts.items()},
            "sources": {"trajectories": data.source_trajectories,
                        "parts": data.source_parts}}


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
