"""One axis of the spindle inertial platform on its primary structure (thesis Section I
§3.2, eqs. 26–29, with the electromechanical stack of eqs. 23–24).

Coordinates: the primary displacement ``x1`` and the stack elongation ``e = xa - x1``
(eq. 28). With ``k_s = kp + Tem²/Cp`` the stack's open-circuit stiffness::

    (M1 + Ma) x1'' + Ma e'' + c1 x1' + k1 x1 = F_ext + f_c
    Ma x1'' + Ma e'' + ca e' + (kf + k_s) e  = Tem/Cp q + f_c      (eq. 26 with eq. 29)
    R0 Cp q' + q - Tem e = Cp v                                     (eq. 23, linear)

A primary with more than one mode (a test bench's structure) is a sum of modes at the
mounting point, ``x1 = q1 + q2 + ...``, each ``mi qi'' + ci qi' + ki qi`` driven by the
whole force there; with one mode ``q1 = x1`` and the equations above are unchanged.

``f_c`` is the coupling force the other axis puts on the moving mass (the thesis feeds it
as an extra input, §4.2.1). At frequencies well below the R0-Cp corner the charge follows
the voltage and the stack pushes with ``Tem v - kp e`` (eq. 25), so the absorber
stiffness of the thesis's control design is ``ka = kp + kf`` (eq. 44).

Three configurations share one interface (inputs ``v, f_ext, f_c``; outputs ``x1, e,
xa, a1, aa, f_pea, v_stack, v_pea``: ``v_stack`` is the amplifier's source voltage,
``v_pea`` the voltage at the stack's terminals, behind R0): ``primary`` (the structure
alone), ``passive`` and ``active`` (the device mounted; passive is the active plant with
a held command).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ...errors import InputError, require_positive
from ...piezo.amplifier import Amplifier
from ...piezo.catalog import Actuator, load_actuator, load_amplifier
from ...piezo.linear import LinearStack
from ...piezo.stage import eq51_transfer_function
from ...sim.plant import ActuatorChannel, Monitor, Plant, Sensor
from ...structures import modes_along
from .params import load_spindle_spec

__all__ = ["SpindleAxis", "CONFIGURATIONS", "INPUTS", "OUTPUTS", "max_inertial_force",
           "response", "responses"]

CONFIGURATIONS = ("primary", "passive", "active")
INPUTS = ("v", "f_ext", "f_c")
OUTPUTS = ("x1", "e", "xa", "a1", "aa", "f_pea", "v_stack", "v_pea")


def response(system, freqs_hz, output: str, inp: str) -> np.ndarray:
    """Complex ``output / inp`` of a device system at ``freqs_hz``, in the order given
    (``control.frequency_response`` sorts its frequencies)."""
    return responses(system, freqs_hz, inp)[output]


def responses(system, freqs_hz, inp: str) -> dict[str, np.ndarray]:
    """Every output's complex response to ``inp`` at ``freqs_hz``, by output name: one
    solve per frequency serves them all."""
    f = np.atleast_1d(np.asarray(freqs_hz, dtype=float))
    j = INPUTS.index(inp)
    a, b = system.A, system.B[:, j]
    c, d = system.C, system.D[:, j]
    eye = np.eye(a.shape[0])
    h = np.array([c @ np.linalg.solve(2j * np.pi * fk * eye - a, b) + d for fk in f])
    return {name: h[:, k] for k, name in enumerate(OUTPUTS)}


def max_inertial_force(freq_hz, mass: float, stroke: float):
    """Largest inertial force [N] of a mass driven over ``stroke`` (peak to peak) [m]:
    ``M (2 pi f)² stroke/2`` (Figures 4 and 13)."""
    f = np.asarray(freq_hz, dtype=float)
    if np.any(~(f > 0)):
        raise InputError(f"frequencies must be > 0, got {freq_hz!r}")
    require_positive("mass", mass)
    require_positive("stroke", stroke)
    return mass * (2 * math.pi * f) ** 2 * stroke / 2


@dataclass(frozen=True)
class SpindleAxis:
    """One inertial actuator (stack, flexures, moving mass) on a primary structure; SI."""

    actuator: Actuator
    stack: LinearStack
    voltage_min: float
    voltage_max: float
    amplifier: Amplifier
    absorber_mass: float
    flexure_stiffness: float
    absorber_damping_ratio: float
    primary_mass: float
    primary_stiffness: float
    primary_damping_ratio: float
    coupling_ratio: float = 0.0
    accel_bandwidth_hz: float = 10_000.0
    accel_noise: float = 0.0
    name: str = "spindle"
    #: further modes of the primary at the mounting point, (mass, stiffness, damping ratio)
    extra_modes: tuple[tuple[float, float, float], ...] = ()

    def __post_init__(self):
        for f in ("absorber_mass", "flexure_stiffness", "primary_mass", "primary_stiffness",
                  "accel_bandwidth_hz"):
            require_positive(f, getattr(self, f))
        for f in ("absorber_damping_ratio", "primary_damping_ratio", "coupling_ratio",
                  "accel_noise"):
            require_positive(f, getattr(self, f), allow_zero=True)
        for m, k, z in self.extra_modes:
            require_positive("extra mode mass", m)
            require_positive("extra mode stiffness", k)
            require_positive("extra mode damping ratio", z, allow_zero=True)
        if not self.voltage_min < self.voltage_max:
            raise InputError(f"voltage range needs min < max, got [{self.voltage_min}, "
                             f"{self.voltage_max}]")

    @classmethod
    def from_file(cls, ref: str | Path = "spindle", *, fem_flexures: bool = False
                  ) -> SpindleAxis:
        """The device file; ``fem_flexures`` takes the FEM flexure stiffness (19.45 N/µm)
        instead of the measured one."""
        spec = load_spindle_spec(ref)
        act = load_actuator(spec.actuator)
        lo, hi = spec.pea.voltage_used
        stack = LinearStack.from_datasheet(spec.pea.stroke_um * 1e-6, hi - lo,
                                           act.linear.stiffness, act.linear.capacitance)
        a, p = spec.absorber, spec.primary
        kf = a.flexure_stiffness_fem_n_per_um if fem_flexures else a.flexure_stiffness_n_per_um
        return cls(actuator=act, stack=stack, voltage_min=lo, voltage_max=hi,
                   amplifier=load_amplifier(spec.amplifier), absorber_mass=a.mass_kg,
                   flexure_stiffness=kf * 1e6, absorber_damping_ratio=a.damping_ratio,
                   primary_mass=p.mass_kg, primary_stiffness=p.stiffness_n_per_um * 1e6,
                   primary_damping_ratio=p.damping_ratio, coupling_ratio=spec.coupling.ratio,
                   accel_bandwidth_hz=spec.sensors.accelerometer_bandwidth_hz,
                   accel_noise=spec.sensors.accelerometer_noise_m_s2, name=spec.name)

    def with_primary(self, mass: float, stiffness: float, damping_ratio: float | None = None,
                     extra_modes: tuple[tuple[float, float, float], ...] | None = None
                     ) -> SpindleAxis:
        """The same device on another primary structure (benches, calibration)."""
        return replace(self, primary_mass=mass, primary_stiffness=stiffness,
                       primary_damping_ratio=self.primary_damping_ratio
                       if damping_ratio is None else damping_ratio,
                       extra_modes=self.extra_modes if extra_modes is None
                       else tuple(tuple(map(float, m)) for m in extra_modes))

    def on_structure(self, structure, direction: str = "x") -> SpindleAxis:
        """The same device on a measured primary: the modes of ``structure`` (a modal
        model, e.g. the file ``mechacell modal identify`` writes) as seen along the
        device's axis ``direction`` (``"x"`` or ``"y"``).

        The modes are taken as seen along the axis
        (:func:`~mechacell.structures.modes_along`); the lowest becomes the
        primary mode, the others its extra modes.

        Parameters
        ----------
        structure
            A :class:`~mechacell.structures.ModalStructure`.
        direction
            The axis the device acts along.

        Returns
        -------
        SpindleAxis
        """
        seen = [(m.freq_hz, m.mass_kg, m.stiffness, m.damping)
                for m in modes_along(structure, direction)]
        if not seen:
            raise InputError(f"the structure has no mode along {direction}: the device "
                             "would act on nothing")
        (_, m1, k1, z1), rest = seen[0], seen[1:]
        name = structure.name or "measured primary"
        return replace(self.with_primary(m1, k1, z1, tuple((m, k, z) for _, m, k, z in rest)),
                       name=f"{self.name} on {name}")

    # --- derived parameters ------------------------------------------------------------
    @property
    def tem(self) -> float:
        """Transformer ratio [N/V]."""
        return self.stack.transformer_ratio

    @property
    def kp(self) -> float:
        return self.stack.stiffness

    @property
    def cp(self) -> float:
        return self.stack.capacitance

    @property
    def r0(self) -> float:
        return self.amplifier.output_resistance

    @property
    def ka(self) -> float:
        """Absorber stiffness kp + kf (eq. 44)."""
        return self.kp + self.flexure_stiffness

    @property
    def ca(self) -> float:
        return 2 * self.absorber_damping_ratio * math.sqrt(self.ka * self.absorber_mass)

    @property
    def ca_electrical(self) -> float:
        """Damping the amplifier's R0 adds to the absorber, ``R0 Tem²`` [N s/m]: the charge
        lags the elongation through R0, as eq. 51's ``(R0 Tem² + ca + ...) s`` term shows."""
        return self.r0 * self.tem**2

    @property
    def loaded_capacitance(self) -> float:
        """Charge per volt of the stack moving against its flexures, ``Cp + Tem²/ka``
        [F]: what an amplifier charges at low frequency (the thesis measured about twice
        the datasheet's Cp under load, §5.2.4)."""
        return self.cp + self.tem**2 / self.ka

    @property
    def c1(self) -> float:
        return float(self._primary_modes()[1][0])

    def _primary_modes(self):
        """(masses, dampings, stiffnesses) of the primary's modes, the first one first."""
        modes = [(self.primary_mass, self.primary_stiffness, self.primary_damping_ratio),
                 *self.extra_modes]
        m = np.array([x[0] for x in modes])
        k = np.array([x[1] for x in modes])
        c = np.array([2 * x[2] * math.sqrt(x[0] * x[1]) for x in modes])
        return m, c, k

    @property
    def absorber_resonance_hz(self) -> float:
        return math.sqrt(self.ka / self.absorber_mass) / (2 * math.pi)

    @property
    def stroke(self) -> float:
        """Elongation over the used voltage range against the flexures [m] (28 µm)."""
        return self.tem * (self.voltage_max - self.voltage_min) / self.ka

    @property
    def mid_voltage(self) -> float:
        return 0.5 * (self.voltage_min + self.voltage_max)

    @property
    def bias_compression(self) -> float:
        """The stack's compression at the mid-range bias [N], the flexures' push back on
        its elongation: ``Tem v_mid kf / (kp + kf)`` (the static ``f_pea``; no
        compression below 0 V)."""
        return max(0.0, self.tem * self.mid_voltage * self.flexure_stiffness / self.ka)

    def max_force(self, freq_hz):
        """The device's largest inertial force at ``freq_hz`` (Figure 13)."""
        return max_inertial_force(freq_hz, self.absorber_mass, self.stroke)

    def eq51(self, k_amp: float = 1.0):
        """Voltage to stack elongation with the primary held (eq. 51)."""
        return eq51_transfer_function(tem=self.tem, cp=self.cp, r0=self.r0,
                                      mass=self.absorber_mass, damping=self.ca,
                                      stiffness=self.ka, k_amp=k_amp)

    # --- state space ---------------------------------------------------------------------
    def statespace(self, configuration: str = "active", *, electrical: bool = True,
                   analog_acceleration_gain: float = 0.0):
        """The axis as ``control.StateSpace`` (inputs :data:`INPUTS`, outputs :data:`OUTPUTS`).

        ``analog_acceleration_gain`` [V per m/s²] closes a continuous path from the mass's
        acceleration to the stack voltage, ``v_stack = v + g aa``: the active resonator's
        ``-h xa''`` term, which a sampled loop cannot realise (see the ARA scenario).
        """
        import control

        if configuration not in CONFIGURATIONS:
            raise InputError(f"configuration must be one of {', '.join(CONFIGURATIONS)}, "
                             f"got {configuration!r}")
        y = {name: i for i, name in enumerate(OUTPUTS)}   # rows and columns by name
        u = {name: i for i, name in enumerate(INPUTS)}
        pm, pc, pk = self._primary_modes()
        nm = len(pm)
        modes = [f"q{i + 1}" for i in range(nm)] if nm > 1 else ["x1"]
        if configuration == "primary":
            a = np.zeros((2 * nm, 2 * nm))
            a[:nm, nm:] = np.eye(nm)
            a[nm:, :nm] = -np.diag(pk / pm)
            a[nm:, nm:] = -np.diag(pc / pm)
            b = np.zeros((2 * nm, len(INPUTS)))
            b[nm:, u["f_ext"]] = 1 / pm
            c = np.zeros((len(OUTPUTS), 2 * nm))
            c[y["x1"], :nm] = 1.0
            c[y["a1"]] = a[nm:].sum(axis=0)
            d = np.zeros((len(OUTPUTS), len(INPUTS)))
            d[y["a1"]] = b[nm:].sum(axis=0)
            d[y["v_stack"], u["v"]] = d[y["v_pea"], u["v"]] = 1.0
            return control.ss(a, b, c, d, inputs=list(INPUTS), outputs=list(OUTPUTS),
                              states=modes + [f"{q}_dot" for q in modes])
        with_q = electrical and self.r0 > 0
        tem, cp = self.tem, self.cp
        ks = self.kp + (tem**2 / cp if with_q else 0.0)
        ma = self.absorber_mass
        # coordinates: the primary's modes, then e; the moving mass is at sum(q) + e
        ones = np.ones(nm + 1)
        mass = np.diag(np.append(pm, 0.0)) + ma * np.outer(ones, ones)
        stiff = np.diag(np.append(pk, self.flexure_stiffness + ks))
        damp = np.diag(np.append(pc, self.ca))
        minv = np.linalg.inv(mass)
        on_primary = np.append(np.ones(nm), 0.0)
        on_stack = np.append(np.zeros(nm), 1.0)
        nq = 1 if with_q else 0
        ny = nm + 1
        n = nq + 2 * ny
        ie = nq + nm                  # the elongation's coordinate
        a = np.zeros((n, n))
        b = np.zeros((n, len(INPUTS)))
        iy, iv = slice(nq, nq + ny), slice(nq + ny, n)
        a[iy, iv] = np.eye(ny)
        a[iv, iy] = -minv @ stiff
        a[iv, iv] = -minv @ damp
        b[iv, u["f_ext"]] = minv @ on_primary
        b[iv, u["f_c"]] = minv @ ones
        if with_q:
            tau = self.r0 * cp
            a[0, 0] = -1 / tau
            a[0, ie] = tem / tau
            b[0, u["v"]] = 1 / self.r0
            a[iv, 0] = minv @ on_stack * (tem / cp)
        else:
            b[iv, u["v"]] = minv @ on_stack * tem
        acc = slice(nq + ny, nq + ny + nm)    # the modes' accelerations
        c = np.zeros((len(OUTPUTS), n))
        d = np.zeros((len(OUTPUTS), len(INPUTS)))
        x1, e, xa, a1, aa, f_pea, v_stack, v_pea = (y[k] for k in OUTPUTS)
        v = u["v"]
        c[x1, nq:ie] = 1.0
        c[e, ie] = 1.0
        c[xa, iy] = 1.0
        c[a1], d[a1] = a[acc].sum(axis=0), b[acc].sum(axis=0)
        c[aa], d[aa] = c[a1] + a[nq + ny + nm], d[a1] + b[nq + ny + nm]
        c[f_pea, ie] = -ks
        if with_q:
            c[f_pea, 0] = tem / cp
            c[v_pea, 0], c[v_pea, ie] = 1 / cp, -tem / cp    # (q - Tem e) / Cp
        else:
            d[f_pea, v] = tem
            d[v_pea, v] = 1.0
        d[v_stack, v] = 1.0
        g = float(analog_acceleration_gain)
        if g:
            if d[aa, v] != 0 or not with_q:
                raise InputError("the analog acceleration path needs the electrical model "
                                 "(R0 > 0): without it the loop is algebraic")
            # v_stack = v + g aa and aa = C_aa x + D_aa u: fold it into the dynamics
            a = a + g * np.outer(b[:, v], c[aa])
            b = b + g * np.outer(b[:, v], d[aa])
            for row in range(len(OUTPUTS)):
                c[row] = c[row] + g * d[row, v] * c[aa]
                d[row] = d[row] + g * d[row, v] * d[aa]
            c[v_stack] = g * c[aa]
            d[v_stack] = np.eye(len(INPUTS))[v] + g * d[aa]
        coords = modes + ["e"]
        states = (["q"] if with_q else []) + coords + [f"{x}_dot" for x in coords]
        return control.ss(a, b, c, d, inputs=list(INPUTS), outputs=list(OUTPUTS),
                          states=states)

    def force_response(self, freqs_hz, configuration: str = "passive", output: str = "x1"):
        """Complex ``output / F_ext`` at ``freqs_hz`` with the stack voltage held."""
        return response(self.statespace(configuration), freqs_hz, output, "f_ext")

    def force_for_amplitude(self, freq_hz: float, amplitude: float,
                            configuration: str = "primary") -> float:
        """The external force amplitude [N] that moves the primary by ``amplitude`` [m]
        at ``freq_hz`` in ``configuration`` (how the thesis defines its tests)."""
        require_positive("amplitude", amplitude)
        return float(amplitude / abs(self.force_response([freq_hz], configuration)[0]))

    # --- simulation plant --------------------------------------------------------------
    def plant(self, configuration: str = "active", *, hysteresis: bool = True,
              creep: bool = True, current_limit: bool = False, lumped_load: bool = False,
              analog_acceleration_gain: float = 0.0, accel_noise: float | None = None,
              sensors: list[Sensor] | None = None) -> Plant:
        """The sampled-data plant: DAC -> amplifier -> Bouc-Wen -> creep -> stack.

        Sensors (unless given): the accelerometers on the moving mass (``aa``) and on the
        primary (``a1``). Monitors: the stroke, tension beyond the stack's preload, the
        voltage range.

        The amplifier's R0 sits in the stage's charge dynamics (the thesis's §4.2
        simulations: with the stack's capacitance, an ideal 5 kHz low-pass). With
        ``current_limit`` its current is clipped at the peak as well: the chain charges
        the stack's loaded capacitance through R0 to decide when the limit acts, and
        passes the source voltage behind R0 on to the stage, so that below the limit the
        loop is the §4.2 one exactly. ``lumped_load`` (the benches' twins, whose results
        were calibrated so) instead lets the stage follow the amplifier's output voltage
        (eq. 25), the coupling lumped into the loaded capacitance: right at low
        frequency, but above the device's own resonance the moving mass blocks the stack
        and its capacitance falls back towards Cp, so that model lags where a fast loop
        crosses over (a P/PD designed on the §4.2 plant oscillates on it).
        """
        lumped = current_limit and lumped_load
        if current_limit:
            amp, c_load = self.amplifier, self.loaded_capacitance
        else:
            amp = replace(self.amplifier, output_resistance=0.0, peak_current=1e6)
            c_load = self.cp
        act = self.actuator
        chan = ActuatorChannel(amplifier=amp, c_load=c_load,
                               hysteresis=act.hysteresis if hysteresis else None,
                               creep=act.creep_lags() if creep else None, name="PEA",
                               r0_in_plant=current_limit and not lumped)
        noise = self.accel_noise if accel_noise is None else accel_noise
        if sensors is None:
            sensors = [Sensor(output=OUTPUTS.index(o), bandwidth_hz=self.accel_bandwidth_hz,
                              noise_std=noise, name=f"accel_{o}") for o in ("aa", "a1")]
        monitors = []
        if configuration != "primary":
            monitors = [Monitor(OUTPUTS.index("e"), -1e-6, self.stack.d33
                                * (self.voltage_max - self.voltage_min) + 1e-6,
                                "pea_elongation"),
                        Monitor(OUTPUTS.index("f_pea"), -(act.prestress or 0.0), math.inf,
                                "pea_tension"),
                        Monitor(OUTPUTS.index("v_stack"), self.voltage_min - 1.0,
                                self.voltage_max + 1.0, "pea_voltage")]
        return Plant(self.statespace(configuration, electrical=not lumped,
                                     analog_acceleration_gain=analog_acceleration_gain),
                     [chan], sensors, monitors)
