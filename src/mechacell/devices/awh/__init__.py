"""The three-actuator piezo active workpiece holder (thesis Section I §2.3, §3.3)."""

from .geometry import (
                       ACTUATORS,
                       DOFS,
                       Workspace,
                       exact_actuator_travel,
                       exact_dof,
                       small_angle_error,
                       t_inverse,
                       t_matrix,
                       workspace,
)
from .model import AWH
from .params import AWHSpec, load_awh_spec

__all__ = ["ACTUATORS", "DOFS", "Workspace", "exact_actuator_travel", "exact_dof",
           "small_angle_error", "t_inverse", "t_matrix", "workspace", "AWH", "AWHSpec",
           "load_awh_spec"]
