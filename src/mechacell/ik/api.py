"""Train, evaluate and apply learned IK models (what the ``mechacell ik`` commands call)."""

from __future__ import annotations

from ..errors import InputError
from ..robotics.robot import Robot, pose_features
from ..robotics.trajectories import validation_trajectories
from ..robotics.wrist import has_spherical_wrist
from .base import IKModel
from .dataset import SPLIT, IKDataset, make_dataset
from .metrics import cartesian_metrics, joint_metrics
from .models import GlobalIK, SequentialIK, parse_layers
from .path import tool_path_metrics
from .training import TrainConfig
from .wrist_ik import WristIK

__all__ = ["SCHEMES", "DEFAULT_LAYERS", "baseline_layers", "build_model", "dataset_for",
           "default_scheme", "evaluate_model"]

SCHEMES = ("sequential-base", "sequential-tcp", "global", "wrist")
#: Small networks that Levenberg-Marquardt trains to ~1e-5 rad (see ik/training.py).
DEFAULT_LAYERS = {"sequential": "20,20,20", "global": "30,30,30"}

def baseline_layers(scheme: str) -> list[int]:
    """The default hidden sizes of one network of ``scheme`` (what a GA search starts from)."""
    kind = "global" if scheme == "global" else "sequential"
    return [int(n) for n in DEFAULT_LAYERS[kind].split(",")]


def default_scheme(robot: Robot) -> str:
    """``wrist`` for a robot that learns all six joints of an arm with a spherical wrist
    (the better of the two full-pose schemes, docs/ik.md), else ``sequential-base``."""

    whole = len(robot.learn) == robot.n_joints == 6
    return "wrist" if whole and has_spherical_wrist(robot) else "sequential-base"


def build_model(scheme: str, n_joints: int, layers: str | None = None,
                config: TrainConfig | None = None, teacher: str = "predicted", *,
                robot: Robot | None = None, branch: str = "wrist+", arm_order: str = "base"):
    """An untrained model for ``scheme`` (``sequential-base``, ``sequential-tcp``,
    ``global``, or ``wrist``: learned J1-J3 on the wrist centre, a sequential chain in
    ``arm_order`` (``base`` or ``tcp``), with the wrist in closed form; it needs ``robot``
    and takes ``branch``)."""
    if scheme not in SCHEMES:
        raise InputError(f"unknown scheme {scheme!r}; choose from {', '.join(SCHEMES)}")
    if scheme == "wrist":
        if robot is None:
            raise InputError("the wrist scheme needs the robot")
        arm = SequentialIK(parse_layers(layers or DEFAULT_LAYERS["sequential"], 3),
                           order=arm_order, teacher=teacher, config=config)
        return WristIK(robot, arm, branch)
    if scheme == "global":
        return GlobalIK(parse_layers(layers or DEFAULT_LAYERS["global"], 1)[0], config)
    return SequentialIK(parse_layers(layers or DEFAULT_LAYERS["sequential"], n_joints),
                        order=scheme.split("-")[1], teacher=teacher, config=config)


def dataset_for(model: IKModel, robot: Robot, n: int = 10_000, seed: int = 0,
                split=SPLIT) -> IKDataset:
    """The data set ``model`` trains on: ``robot``'s learned ranges, or for the wrist
    scheme its own (J1-J3 a little wider, one branch)."""
    return make_dataset(model.data_robot_for(robot), n=n, seed=seed, split=split,
                        keep=model.keeps_sample())


def evaluate_model(model: IKModel, robot: Robot, dataset: IKDataset | None = None,
                   trajectories=None) -> dict:
    """Joint-space metrics on train/val/test and Cartesian errors on the trajectories.

    A model that learns every joint is judged on the trajectories as tool paths
    (:func:`~mechacell.ik.path.tool_path_metrics`: one tool axis per path, the turn about
    it chosen along the path); one that holds joints, as the thesis's, on the positions
    of the trajectories' reference joints."""
    out: dict = {}
    if dataset is not None:
        for part in ("train", "val", "test"):
            x, q = dataset.part(part)
            out[part] = joint_metrics(model.predict(x), q,
                                      turns=model.turn_joints)
    trajectories = trajectories or validation_trajectories(robot)
    rows = []
    for tr in trajectories:
        name = {"name": tr.name, "level": tr.level}
        if not robot.held:
            # every joint learned: the path is a milling tool's, its turn free
            rows.append(name | tool_path_metrics(model, robot, tr))
            continue
        q_pred = model.predict(pose_features(robot.fk(tr.q)))
        p_pred = robot.position(robot.full_joints(q_pred))
        rows.append(name | cartesian_metrics(p_pred, tr.points))
    out["trajectories"] = rows
    return out


def trajectory_summary(rows) -> dict:
    nominal = [r for r in rows if r["level"] == "nominal"]
    return {"mae_mm_min": min(r["mae_mm"] for r in nominal),
            "mae_mm_max": max(r["mae_mm"] for r in nominal),
            "maxe_mm": max(r["maxe_mm"] for r in rows)}


