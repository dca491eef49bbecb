"""Serial robots: DH models, forward kinematics, numerical IK, DH identification,
validation trajectories."""

from .robot import Robot, pose_features, quaternion_to_rotation, rotation_to_quaternion
from .robot_file import CATALOG, load_robot, robot_to_toml

__all__ = ["Robot", "pose_features", "quaternion_to_rotation", "rotation_to_quaternion",
           "CATALOG", "load_robot", "robot_to_toml"]
