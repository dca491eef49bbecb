"""Piezo stack actuators: IEEE linear model, electromechanical stage, Bouc-Wen hysteresis,
creep, amplifiers, catalog and identification."""

from .amplifier import Amplifier, LowPass, fit_lowpass
from .catalog import Actuator, list_catalog, load_actuator, load_amplifier
from .creep import CreepLags, LogCreep, fit_creep_lags, fit_log_creep
from .hysteresis import VARIANTS, BoucWen, HysteresisModel
from .identify import HysteresisFit, fit_hysteresis
from .linear import LinearStack
from .stage import PiezoStage, eq51_transfer_function

__all__ = ["Amplifier", "LowPass", "fit_lowpass", "Actuator", "list_catalog", "load_actuator",
           "load_amplifier", "CreepLags", "LogCreep", "fit_creep_lags", "fit_log_creep",
           "VARIANTS", "BoucWen", "HysteresisModel", "HysteresisFit", "fit_hysteresis",
           "LinearStack", "PiezoStage", "eq51_transfer_function"]
