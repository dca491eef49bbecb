"""The spindle's two-axis piezo inertial platform (thesis Section I §2.2, §3.2, Ch. 5)."""

from .model import CONFIGURATIONS, INPUTS, OUTPUTS, SpindleAxis, max_inertial_force
from .params import SpindleSpec, load_spindle_spec
from .platform import SpindlePlatform

__all__ = ["CONFIGURATIONS", "INPUTS", "OUTPUTS", "SpindleAxis", "max_inertial_force",
           "SpindleSpec", "load_spindle_spec", "SpindlePlatform"]
