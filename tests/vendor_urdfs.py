"""Vendor URDFs of the test dependencies, by short name: example-robot-data's UR5, UR10
and Franka Panda (with its hand), and roboticstoolbox's rtb-data KUKAs (from
ROS-Industrial's kuka_experimental: KR16-2, KR210 L150, LBR iiwa 14 R820). Shared by the
tests and ``benchmarks/ik_speed.py``."""

from __future__ import annotations

import importlib.metadata as md
from importlib.resources import files
from pathlib import Path

#: short name: (file, tool link)
ARMS = {"ur5": ("ur5_robot.urdf", "tool0"), "ur10": ("ur10_robot.urdf", "tool0"),
        "panda": ("panda.urdf", "panda_hand"),
        "kr16": ("kuka_kr16/urdf/kr16_2.urdf", "tool0"),
        "kr210": ("kuka_kr210/urdf/kr210l150.urdf", "tool0"),
        "iiwa14": ("kuka_lbr_iiwa/urdf/lbr_iiwa_14_r820.urdf", "tool0")}


def urdf_path(name: str) -> Path:
    """A vendor file: example-robot-data's by file name, rtb-data's KUKAs by their path."""
    if "/" in name:
        return Path(str(files("rtbdata") / "xacro" / "kuka_description" / name))
    return Path(next(f for f in md.files("example-robot-data") if str(f).endswith(
        "/" + name)).locate())
