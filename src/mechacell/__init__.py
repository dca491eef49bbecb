"""mechacell: piezo active vibration control and learned inverse kinematics for the
robotic milling cell.

The main entry points are importable from here (loaded on first use, so ``import
mechacell`` stays light)::

    from mechacell import load_actuator, fit_hysteresis, simulate, SpindleCampaign
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

#: public name -> the module that defines it
_ENTRY_POINTS = {
    # piezo models and fits
    "load_actuator": "mechacell.piezo", "load_amplifier": "mechacell.piezo",
    "fit_hysteresis": "mechacell.piezo",
    # control and simulation
    "ControllerGraph": "mechacell.control", "PID": "mechacell.control",
    "PIDParams": "mechacell.control", "Plant": "mechacell.sim",
    "ActuatorChannel": "mechacell.sim", "Sensor": "mechacell.sim",
    "simulate": "mechacell.sim",
    # the devices and their campaigns
    "SpindleAxis": "mechacell.devices.spindle", "AWH": "mechacell.devices.awh",
    "SpindleCampaign": "mechacell.scenarios.spindle.campaign",
    "AWHCampaign": "mechacell.scenarios.awh.campaign",
    "load_spindle_campaign": "mechacell.scenarios.spindle.spec",
    "load_awh_campaign": "mechacell.scenarios.awh.spec",
    # robots and learned IK
    "load_robot": "mechacell.robotics", "make_dataset": "mechacell.ik",
    "build_model": "mechacell.ik.api", "run_search": "mechacell.ik.search",
    # the thesis reproduced
    "reproduce": "mechacell.report.reproduce",
    # errors
    "MechacellError": "mechacell.errors", "InputError": "mechacell.errors",
    "DesignError": "mechacell.errors", "ConvergenceError": "mechacell.errors",
    "SimulationDiverged": "mechacell.errors", "SearchWorkerError": "mechacell.errors",
}

__all__ = ["__version__", *_ENTRY_POINTS]


def __getattr__(name: str):
    module = _ENTRY_POINTS.get(name)
    if module is None:
        raise AttributeError(f"module 'mechacell' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(__all__)
