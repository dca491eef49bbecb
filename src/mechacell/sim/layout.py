"""The layout of the flat arrays the compiled loop reads: one name per column.

:meth:`Plant.actuator_arrays`, :meth:`Plant.sensor_arrays` and
:meth:`Plant.monitor_arrays` fill rows by these names and :mod:`.kernel` reads them by
the same names, so neither side writes a column number. The values are plain ints:
Numba freezes module-level ints into the compiled code, so a name costs nothing.

The records at the end group the loop's arguments by what they describe (the plant, the
actuator chains, the sensors, ...); Numba passes named tuples of arrays as they are.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["MAX_LAGS", "MAX_PLAYS", "AMP_PARAMS", "BW_PARAMS", "ACT_LEN", "ACT_STATE", "SENS_LEN",
           "MON_LEN", "PlantArrays", "ChainArrays", "SensorArrays", "GraphArrays",
           "LogArrays"]

#: creep lags an actuator chain may have (the state and parameter rows hold this many)
MAX_LAGS = 4
#: play operators of a PI hysteresis (:data:`mechacell.piezo.prandtl_ishlinskii.MAX_PLAYS`)
MAX_PLAYS = 24
#: values of :meth:`Amplifier.param_vector` and :meth:`BoucWen.param_vector`
AMP_PARAMS = 6
BW_PARAMS = 7

# --- an actuator chain's parameter row ---------------------------------------------------
DAC_STEP, DAC_LO, DAC_HI = 0, 1, 2            # the DAC: quantisation step and range [V]
AMP_ON = 3                                    # 1.0 when the chain has an amplifier
AMP_P = 4                                     # AMP_PARAMS amplifier parameters
AMP_C_LOAD = AMP_P + AMP_PARAMS               # the capacitance it drives [F]
BW_ON = AMP_C_LOAD + 1                        # 1.0 when the chain has Bouc-Wen hysteresis
BW_P = BW_ON + 1                              # BW_PARAMS Bouc-Wen parameters (tau last)
CREEP_N = BW_P + BW_PARAMS                    # number of creep lags (0: no creep)
CREEP_K0 = CREEP_N + 1                        # the instantaneous share (1.0 without creep)
CREEP_GAIN = CREEP_K0 + 1                     # MAX_LAGS lag gains
CREEP_DECAY = CREEP_GAIN + MAX_LAGS           # MAX_LAGS per-sub-step decays exp(-h/tau)
# per-sub-step constants computed once instead of an exp per sub-step:
BW_LAG_A = CREEP_DECAY + MAX_LAGS             # the Bouc-Wen rate lag's two coefficients
BW_LAG_B = BW_LAG_A + 1
AMP_SETTLE = BW_LAG_B + 1                     # the amplifier's settling factor
# Prandtl-Ishlinskii hysteresis (a chain has it or Bouc-Wen, not both)
PI_ON = AMP_SETTLE + 1                        # 1.0 when the chain has PI hysteresis
PI_N = PI_ON + 1                              # play operators in use
PI_LAG_A, PI_LAG_B = PI_N + 1, PI_N + 2       # its input lag's two coefficients
PI_C2, PI_C3, PI_VC = PI_N + 3, PI_N + 4, PI_N + 5   # the asymmetric polynomial
PI_R = PI_VC + 1                              # MAX_PLAYS thresholds [V]
PI_W = PI_R + MAX_PLAYS                       # MAX_PLAYS weights
PI_ENV = PI_W + MAX_PLAYS                     # ENV_LEN envelope slots (generalized plays;
ENV_LEN = 8                                   # piezo.prandtl_ishlinskii.ENV_LEN)
AMP_SOURCE = PI_ENV + ENV_LEN                 # 1.0 when the plant's stage holds R0
ACT_LEN = AMP_SOURCE + 1

# --- an actuator chain's state row --------------------------------------------------------
S_AMP_V = 0                                   # amplifier output voltage [V]
S_BW_VIN, S_BW_H, S_BW_U = 1, 2, 3            # Bouc-Wen: last input, h, lagged input
S_CREEP = 4                                   # MAX_LAGS creep lag states
S_PI_VIN = S_CREEP + MAX_LAGS                 # PI: last input, lagged input, plays
S_PI_U = S_PI_VIN + 1
S_PI_Z = S_PI_U + 1
ACT_STATE = S_PI_Z + MAX_PLAYS

# --- a sensor's row -----------------------------------------------------------------------
SENS_OUTPUT, SENS_GAIN, SENS_RES, SENS_NOISE = 0, 1, 2, 3
SENS_ADC_STEP, SENS_ADC_LO, SENS_ADC_HI = 4, 5, 6
SENS_LEN = 7

# --- a monitor's row ----------------------------------------------------------------------
MON_OUTPUT, MON_LO, MON_HI = 0, 1, 2
MON_LEN = 3


class PlantArrays(NamedTuple):
    """The linear plant's outputs, C and D, and its state (updated); how the state moves
    over a sample is the drive's (:mod:`.drive`)."""

    cmat: np.ndarray
    dmat: np.ndarray
    x: np.ndarray


class ChainArrays(NamedTuple):
    """The actuator chains: parameter rows, state rows (updated), initial stack output."""

    params: np.ndarray
    state: np.ndarray
    stack0: np.ndarray


class SensorArrays(NamedTuple):
    """Sensor rows and their noise per sample (n_steps, n_sensors)."""

    params: np.ndarray
    noise: np.ndarray


class GraphArrays(NamedTuple):
    """The compiled controller graph: its bus size, its block arrays
    (:meth:`CompiledGraph.arrays`, in that order), its state (updated) and the bus slots
    that drive the actuators."""

    n_bus: int
    blocks: tuple
    state: np.ndarray
    outputs: np.ndarray


class LogArrays(NamedTuple):
    """What the loop logs per sample (filled in place)."""

    y: np.ndarray
    meas: np.ndarray
    dac: np.ndarray
    amp: np.ndarray
    stack: np.ndarray
    act_flags: np.ndarray
    ctrl_flags: np.ndarray
    mon_flags: np.ndarray

    @classmethod
    def empty(cls, n: int, n_outputs: int, n_sensors: int, n_actuators: int,
              n_blocks: int, n_monitors: int) -> LogArrays:
        """The logs of ``n`` samples, to be filled by the loop (the flags at nought)."""
        f = (n, n_actuators)
        return cls(np.empty((n, n_outputs)), np.empty((n, n_sensors)), np.empty(f),
                   np.empty(f), np.empty(f), np.zeros(f, dtype=np.int64),
                   np.zeros((n, n_blocks), dtype=np.int64),
                   np.zeros((n, n_monitors), dtype=np.int64))
