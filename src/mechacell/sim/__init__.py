"""The sampled-data simulation engine: continuous plants with piezo nonlinearities under
discrete controllers at the board's rate."""

from .engine import DEFAULT_FS, DEFAULT_SUBSTEPS, simulate, simulate_batch
from .plant import (
    ADC_12BIT,
    DAC_16BIT,
    ActuatorChannel,
    Monitor,
    Plant,
    Quantizer,
    Sensor,
    with_acceleration_outputs,
)
from .result import LimitEvent, SimResult, SimulationDiverged

__all__ = ["simulate", "simulate_batch", "Plant", "ActuatorChannel", "Sensor", "Monitor",
           "Quantizer", "ADC_12BIT", "DAC_16BIT", "SimResult", "LimitEvent",
           "SimulationDiverged", "DEFAULT_FS", "DEFAULT_SUBSTEPS", "with_acceleration_outputs"]
