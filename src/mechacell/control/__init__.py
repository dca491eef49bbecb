"""Discrete controllers: PID family with bumpless switching, filters, active resonator,
observers and margin-based tuning."""

from .blocks import FIR, PD, PI, PID, Controller, Linear, LTIBlock, P, PIDParams
from .graph import CompiledGraph, ControllerGraph, Signal, run_block

__all__ = ["Controller", "PIDParams", "PID", "P", "PD", "PI", "LTIBlock", "FIR", "Linear",
           "ControllerGraph", "CompiledGraph", "Signal", "run_block"]
