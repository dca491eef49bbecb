"""The milling cell as one machine: a robot-held spindle whose structure changes with the
pose (:mod:`.pose_structure`), from the arm's URDF (:mod:`.arm`, pinocchio) and its joints'
stiffness (:mod:`.stiffness`), given, or identified from static deflections
(:mod:`.deflections`) or tap tests."""

from .arm import ArmDynamics
from .deflections import (
    DeflectionData,
    deflection_poses,
    identify_arm_stiffness,
    identify_stiffness,
    read_deflections,
    stiffness_toml,
)
from .pose_chatter import PoseChatter, chatter_at, chatter_of
from .pose_structure import (
    ArmModes,
    PlaneStiffness,
    arm_modes,
    plane_stiffness,
    structure_at,
    tool_compliance,
)
from .posture import PathPlan, Posture, best_sequence, plan_path, solve_tool_pose, tool_frames
from .stiffness import (
    DampingFit,
    JointStiffness,
    StiffnessFit,
    identify_damping,
    identify_from_modes,
    load_joint_stiffness,
    static_deflection,
)

__all__ = ["ArmDynamics", "ArmModes", "arm_modes", "structure_at", "tool_compliance",
           "JointStiffness", "StiffnessFit", "identify_stiffness", "load_joint_stiffness",
           "static_deflection", "PathPlan", "Posture", "best_sequence", "plan_path",
           "solve_tool_pose", "tool_frames", "PlaneStiffness", "plane_stiffness",
           "identify_from_modes", "DeflectionData", "deflection_poses",
           "identify_arm_stiffness", "read_deflections", "stiffness_toml", "PoseChatter",
           "chatter_at", "chatter_of", "DampingFit", "identify_damping"]
