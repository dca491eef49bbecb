"""The plant side of a sampled-data loop: continuous linear dynamics, the actuator chains
that feed it and the sensors that read it.

Signal path of one actuator channel, every plant sub-step::

    DAC (held, quantised) -> amplifier (gain, range, current limit into C_load)
        -> Bouc-Wen voltage modifier -> creep lags -> plant input

and of one sensor, every controller sample::

    plant output -> first-order band limit -> + seeded noise -> resolution -> ADC -> bus

Inputs of the continuous system are the actuator channels first, then the disturbances.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np

from ..errors import InputError, require_finite, require_positive
from ..piezo.amplifier import Amplifier
from ..piezo.amplifier_kernel import settle_factor
from ..piezo.boucwen_kernel import lag_coeffs
from ..piezo.creep import CreepLags
from ..piezo.hysteresis import BoucWen, HysteresisModel
from ..piezo.prandtl_ishlinskii import ENV_LEN, MAX_PLAYS, PIHysteresis
from . import layout as L

__all__ = ["with_acceleration_outputs", "Quantizer", "ActuatorChannel", "Sensor", "Monitor",
           "Plant", "parallel_plants", "ADC_12BIT", "DAC_16BIT", "MAX_LAGS"]

MAX_LAGS = L.MAX_LAGS


def with_acceleration_outputs(system, velocity_states, names):
    """Append outputs equal to the derivatives of ``velocity_states`` (accelerometers).

    An accelerometer reads ``x_dot[i] = A[i] x + B[i] u``, so its rows of C and D are the
    state's rows of A and B.
    """
    import control

    sys = control.ss(system)
    idx = [list(sys.state_labels).index(s) if isinstance(s, str) else int(s)
           for s in velocity_states]
    if len(names) != len(idx):
        raise InputError("one name per acceleration output")
    c = np.vstack([sys.C, sys.A[idx]])
    d = np.vstack([sys.D, sys.B[idx]])
    return control.ss(sys.A, sys.B, c, d, inputs=list(sys.input_labels),
                      outputs=list(sys.output_labels) + list(names),
                      states=list(sys.state_labels))


@dataclass(frozen=True)
class Quantizer:
    """A converter: ``bits`` over ``[lo, hi]`` volts (clipping at the ends)."""

    bits: int
    lo: float = -10.0
    hi: float = 10.0

    def __post_init__(self):
        if not 1 <= self.bits <= 32:
            raise InputError(f"converter bits must be 1..32, got {self.bits}")
        if not self.lo < self.hi:
            raise InputError(f"converter range needs lo < hi, got [{self.lo}, {self.hi}]")

    @property
    def step(self) -> float:
        return (self.hi - self.lo) / (2**self.bits - 1)


#: The dSPACE 1104's converters (thesis Table 5).
ADC_12BIT = Quantizer(12)
DAC_16BIT = Quantizer(16)


@dataclass(frozen=True)
class ActuatorChannel:
    """One DAC-to-plant-input chain; ``None`` parts are bypassed.

    ``amplifier`` needs ``c_load`` [F], the capacitance it drives (for its current limit).
    ``r0_in_plant``: the plant's stage holds the amplifier's output resistance (its charge
    states), so the chain passes on the source voltage behind R0, not the load's: the
    amplifier's target while the current through R0 into ``c_load`` stays below the
    limit (the loop's linear dynamics are then the stage's exactly), the voltage that
    drives the limited current while it does not (see :mod:`.kernel`).
    """

    amplifier: Amplifier | None = None
    c_load: float | None = None
    hysteresis: HysteresisModel | None = None      # BoucWen or PIHysteresis
    creep: CreepLags | None = None
    dac: Quantizer | None = DAC_16BIT
    name: str = ""
    r0_in_plant: bool = False

    def __post_init__(self):
        if self.amplifier is not None:
            if self.c_load is None:
                raise InputError(f"actuator {self.name!r}: an amplifier needs c_load")
            require_positive(f"actuator {self.name!r} c_load", self.c_load)
        if self.creep is not None and len(self.creep.taus) > MAX_LAGS:
            raise InputError(f"actuator {self.name!r}: creep may have at most {MAX_LAGS} lags")


@dataclass(frozen=True)
class Sensor:
    """Reads plant output ``output`` into the controller, in the plant output's units.

    ``gain`` [V per unit] converts to the ADC's volts; ``resolution`` is the sensor's own
    quantisation in output units; ``bandwidth_hz`` a first-order band limit; ``noise_std``
    white noise in output units (seeded per run).
    """

    output: int
    gain: float = 1.0
    resolution: float = 0.0
    bandwidth_hz: float | None = None
    noise_std: float = 0.0
    adc: Quantizer | None = None
    name: str = ""

    def __post_init__(self):
        require_finite(f"sensor {self.name!r} gain", self.gain)
        if self.gain == 0:
            raise InputError(f"sensor {self.name!r}: gain must not be 0")
        require_positive(f"sensor {self.name!r} resolution", self.resolution, allow_zero=True)
        require_positive(f"sensor {self.name!r} noise_std", self.noise_std, allow_zero=True)
        if self.bandwidth_hz is not None:
            require_positive(f"sensor {self.name!r} bandwidth_hz", self.bandwidth_hz)


@dataclass(frozen=True)
class Monitor:
    """A plant output that must stay within ``[lo, hi]`` (e.g. a PEA's elongation)."""

    output: int
    lo: float
    hi: float
    name: str

    def __post_init__(self):
        if not self.lo < self.hi:
            raise InputError(f"monitor {self.name!r} needs lo < hi, got [{self.lo}, {self.hi}]")


@lru_cache(maxsize=32)
def _zoh_cached(a_bytes, b_bytes, shape_a, shape_b, h):
    from scipy.linalg import expm

    a = np.frombuffer(a_bytes).reshape(shape_a)
    b = np.frombuffer(b_bytes).reshape(shape_b)
    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n] = a * h
    big[:n, n:] = b * h
    e = expm(big)
    return np.ascontiguousarray(e[:n, :n]), np.ascontiguousarray(e[:n, n:])


def _zoh(a, b, h):
    """(Phi, Gamma) of (A, B) over ``h``, remembered: a campaign builds the same plant for
    every run, and the matrix exponential is the costliest part of setting one up."""
    a = np.ascontiguousarray(a, dtype=float)
    b = np.ascontiguousarray(b, dtype=float)
    phi, gam = _zoh_cached(a.tobytes(), b.tobytes(), a.shape, b.shape, float(h))
    return phi.copy(), gam.copy()


@dataclass
class Plant:
    """Continuous linear system plus actuator chains, sensors and monitored limits.

    ``system`` is a continuous ``control.StateSpace`` whose inputs are the actuator
    channels (in order) followed by ``n_disturbances`` disturbance inputs.
    """

    system: object
    actuators: list[ActuatorChannel]
    sensors: list[Sensor]
    monitors: list[Monitor] = field(default_factory=list)
    x0: np.ndarray | None = None

    def __post_init__(self):
        import control

        sys = control.ss(self.system)
        if not control.isctime(sys, strict=True):
            raise InputError("the plant must be a continuous-time system")
        for name, mat in (("A", sys.A), ("B", sys.B), ("C", sys.C), ("D", sys.D)):
            if not np.all(np.isfinite(mat)):
                raise InputError(f"plant matrix {name} has non-finite entries")
        self.system = sys
        if len(self.actuators) > sys.ninputs:
            raise InputError(f"{len(self.actuators)} actuators but the plant has only "
                             f"{sys.ninputs} inputs")
        for s in list(self.sensors) + list(self.monitors):
            if not 0 <= s.output < sys.noutputs:
                raise InputError(f"{type(s).__name__.lower()} {s.name!r} reads output "
                                 f"{s.output}; the plant has {sys.noutputs}")
        if self.x0 is None:
            self.x0 = np.zeros(sys.nstates)
        self.x0 = np.asarray(self.x0, dtype=float)
        if self.x0.shape != (sys.nstates,) or not np.all(np.isfinite(self.x0)):
            raise InputError(f"x0 must be {sys.nstates} finite numbers")

    @property
    def n_disturbances(self) -> int:
        return self.system.ninputs - len(self.actuators)

    def with_sensor_states(self) -> Plant:
        """This plant with each band-limited sensor's first-order filter as a continuous
        state, read by that sensor, so that the zero-order-hold sub-steps discretise the
        filter exactly with the structure. A filter stepped on the sub-step samples
        misses what happens between them: the stack force's fast response to each DAC
        step, which a sampled accelerometer aliases to low frequency."""
        import control

        idx = [i for i, sn in enumerate(self.sensors) if sn.bandwidth_hz is not None]
        if not idx:
            return self
        sys = self.system
        nx, ny, nf = sys.nstates, sys.noutputs, len(idx)
        rows = [self.sensors[i].output for i in idx]
        wb = 2 * math.pi * np.array([self.sensors[i].bandwidth_hz for i in idx])
        a = np.block([[sys.A, np.zeros((nx, nf))], [wb[:, None] * sys.C[rows], -np.diag(wb)]])
        b = np.vstack([sys.B, wb[:, None] * sys.D[rows]])
        c = np.block([[sys.C, np.zeros((ny, nf))], [np.zeros((nf, nx)), np.eye(nf)]])
        d = np.vstack([sys.D, np.zeros((nf, sys.ninputs))])
        names = [self.sensors[i].name or f"sensor{i}" for i in idx]
        aug = control.ss(a, b, c, d, inputs=list(sys.input_labels),
                         outputs=list(sys.output_labels) + [f"{n}_filtered" for n in names],
                         states=list(sys.state_labels) + [f"{n}_filter" for n in names])
        sensors = list(self.sensors)
        for k, i in enumerate(idx):
            sensors[i] = replace(sensors[i], output=ny + k, bandwidth_hz=None)
        # a filter starts settled on its input (the structure's part of it)
        x0 = np.concatenate([self.x0, sys.C[rows] @ self.x0])
        return Plant(aug, list(self.actuators), sensors, list(self.monitors), x0)

    def discretise(self, h: float):
        """Exact zero-order-hold matrices (Phi, Gamma) for sub-step ``h``."""
        return _zoh(self.system.A, self.system.B, h)

    def lifted(self, h: float, substeps: int, rows) -> np.ndarray:
        """One controller sample of ``substeps`` ZOH sub-steps as a single linear map.

        With ``z = [x, u_0, .., u_{m-1}]`` (the state at the sample and each sub-step's
        input), ``lifted @ z`` stacks: the state after the m sub-steps, all outputs
        after the last one, and the outputs ``rows`` after each of sub-steps 0 .. m-2.
        Built from powers of Phi, so it is the sub-step recursion itself, rounding
        aside."""
        phi, gam = self.discretise(h)
        c, d = self.system.C, self.system.D
        m = int(substeps)
        nx, nu = gam.shape
        xj = np.hstack([np.eye(nx), np.zeros((nx, m * nu))])   # x after j sub-steps
        blocks_y = []
        for j in range(m):
            xj = phi @ xj
            xj[:, nx + j * nu:nx + (j + 1) * nu] += gam
            yj = c @ xj
            yj[:, nx + j * nu:nx + (j + 1) * nu] += d
            blocks_y.append(yj)
        rows = np.asarray(rows, dtype=np.int64)
        return np.ascontiguousarray(np.vstack([xj, blocks_y[-1]]
                                              + [b[rows] for b in blocks_y[:-1]]))

    # --- flat arrays for the kernel (columns named in .layout) --------------------------
    def actuator_arrays(self, h: float, commands0=None):
        """Per actuator chain a parameter row and a state row (:mod:`.layout`), with the
        per-sub-step constants for sub-step ``h``. The chains start at rest on their
        amplifier's offset, or on ``commands0`` (one DAC command per chain) held."""
        n = len(self.actuators)
        p = np.zeros((n, L.ACT_LEN))
        s = np.zeros((n, L.ACT_STATE))
        for i, ch in enumerate(self.actuators):
            if ch.dac is not None:
                p[i, [L.DAC_STEP, L.DAC_LO, L.DAC_HI]] = (ch.dac.step, ch.dac.lo, ch.dac.hi)
            else:
                p[i, [L.DAC_STEP, L.DAC_LO, L.DAC_HI]] = (0.0, -math.inf, math.inf)
            if ch.amplifier is not None:
                amp = slice(L.AMP_P, L.AMP_P + L.AMP_PARAMS)
                p[i, L.AMP_ON] = 1.0
                p[i, amp] = ch.amplifier.param_vector()
                p[i, L.AMP_C_LOAD] = ch.c_load
                p[i, L.AMP_SETTLE] = settle_factor(p[i, amp], h, ch.c_load)
                p[i, L.AMP_SOURCE] = float(ch.r0_in_plant)
                amp = ch.amplifier
                v0 = amp.offset if commands0 is None else amp.gain * commands0[i] + amp.offset
                s[i, L.S_AMP_V] = float(np.clip(v0, amp.v_min, amp.v_max))
            if ch.hysteresis is not None and not isinstance(ch.hysteresis, BoucWen):
                if (not isinstance(ch.hysteresis, PIHysteresis) or MAX_PLAYS != L.MAX_PLAYS
                        or ENV_LEN != L.ENV_LEN):
                    raise InputError(f"actuator {ch.name!r}: the simulator runs Bouc-Wen or "
                                     f"PI hysteresis, not {type(ch.hysteresis).__name__}")
                pi = ch.hysteresis
                n_pi = pi.w.size
                p[i, L.PI_ON] = 1.0
                p[i, L.PI_N] = n_pi
                p[i, [L.PI_LAG_A, L.PI_LAG_B]] = lag_coeffs(pi.tau, h)
                p[i, [L.PI_C2, L.PI_C3, L.PI_VC]] = (pi.c2, pi.c3, pi.vc)
                p[i, L.PI_R:L.PI_R + n_pi] = pi.r
                p[i, L.PI_W:L.PI_W + n_pi] = pi.w
                p[i, L.PI_ENV:L.PI_ENV + L.ENV_LEN] = pi.env
                s[i, [L.S_PI_VIN, L.S_PI_U, *range(L.S_PI_Z, L.S_PI_Z + n_pi)]] = \
                    pi.initial_state(s[i, L.S_AMP_V])
            elif ch.hysteresis is not None:
                bw = slice(L.BW_P, L.BW_P + L.BW_PARAMS)
                p[i, L.BW_ON] = 1.0
                p[i, bw] = ch.hysteresis.param_vector()
                tau = p[i, L.BW_P + L.BW_PARAMS - 1]
                p[i, [L.BW_LAG_A, L.BW_LAG_B]] = lag_coeffs(tau, h)
                s[i, [L.S_BW_VIN, L.S_BW_H, L.S_BW_U]] = ch.hysteresis.initial_state(
                    s[i, L.S_AMP_V])
            if ch.creep is not None:
                nl = len(ch.creep.taus)
                p[i, L.CREEP_N] = nl
                p[i, L.CREEP_K0] = ch.creep.k0
                p[i, L.CREEP_GAIN:L.CREEP_GAIN + nl] = ch.creep.gains
                p[i, L.CREEP_DECAY:L.CREEP_DECAY + nl] = np.exp(-h / np.asarray(ch.creep.taus))
                s[i, L.S_CREEP:L.S_CREEP + nl] = s[i, L.S_AMP_V]  # settled at the start
            else:
                p[i, L.CREEP_K0] = 1.0
        return p, s

    def sensor_arrays(self) -> np.ndarray:
        """Per sensor ``(output, gain, resolution, noise, ADC step, lo, hi)``; a band limit
        must first become a plant state (:meth:`with_sensor_states`)."""
        p = np.zeros((len(self.sensors), L.SENS_LEN))
        for i, sn in enumerate(self.sensors):
            if sn.bandwidth_hz is not None:
                raise InputError(f"sensor {sn.name!r}: simulate its band limit as a plant "
                                 "state (Plant.with_sensor_states)")
            adc = sn.adc
            p[i, [L.SENS_OUTPUT, L.SENS_GAIN, L.SENS_RES, L.SENS_NOISE]] = (
                sn.output, sn.gain, sn.resolution, sn.noise_std)
            p[i, [L.SENS_ADC_STEP, L.SENS_ADC_LO, L.SENS_ADC_HI]] = (
                (adc.step, adc.lo, adc.hi) if adc else (0.0, -math.inf, math.inf))
        return p

    def monitor_arrays(self):
        p = np.zeros((len(self.monitors), L.MON_LEN))
        for i, m in enumerate(self.monitors):
            p[i, [L.MON_OUTPUT, L.MON_LO, L.MON_HI]] = (m.output, m.lo, m.hi)
        return p


def parallel_plants(plants, prefixes) -> Plant:
    """Independent plants side by side as one: the block-diagonal system with every
    plant's actuator inputs first (in turn) and then every plant's disturbances, the
    outputs, states, sensors and monitors of each in turn, names prefixed. How the two
    axes of a device that share one design run in one loop (their coupling, e.g. a
    cutting force, enters through the disturbances).

    Parameters
    ----------
    plants : the plants.
    prefixes : one label prefix per plant.

    Returns
    -------
    Plant
    """
    import control
    from scipy.linalg import block_diag

    plants, prefixes = list(plants), list(prefixes)
    if not plants or len(prefixes) != len(plants):
        raise InputError("parallel_plants needs at least one plant and a prefix per plant")
    systems = [p.system for p in plants]
    n_act = [len(p.actuators) for p in plants]
    cols_act, cols_dist = [], []
    col = 0
    for p, na in zip(plants, n_act, strict=True):
        cols_act += list(range(col, col + na))
        cols_dist += list(range(col + na, col + p.system.ninputs))
        col += p.system.ninputs
    order = cols_act + cols_dist
    b = block_diag(*[s.B for s in systems])[:, order]
    d = block_diag(*[s.D for s in systems])[:, order]

    def labels(attr):
        return [f"{pre}{lab}" for pre, s in zip(prefixes, systems, strict=True)
                for lab in getattr(s, attr)]

    sys = control.ss(block_diag(*[s.A for s in systems]), b,
                     block_diag(*[s.C for s in systems]), d,
                     inputs=[labels("input_labels")[i] for i in order],
                     outputs=labels("output_labels"), states=labels("state_labels"))
    y0 = np.cumsum([0] + [s.noutputs for s in systems])
    actuators, sensors, monitors = [], [], []
    for pre, p, off in zip(prefixes, plants, y0[:-1], strict=True):
        actuators += [replace(ch, name=f"{pre}{ch.name}") for ch in p.actuators]
        sensors += [replace(sn, output=sn.output + int(off), name=f"{pre}{sn.name}")
                    for sn in p.sensors]
        monitors += [replace(m, output=m.output + int(off), name=f"{pre}{m.name}")
                     for m in p.monitors]
    return Plant(sys, actuators, sensors, monitors, np.concatenate([p.x0 for p in plants]))
