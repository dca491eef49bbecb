"""Dynamics of the active workpiece holder (thesis Section I §3.3, eqs. 37–41).

Simplified scheme (Figure 16b, what the thesis simulates): the platform's DOFs
``S = [z, theta_x, theta_y]`` with ::

    M S'' + C S' + K S = B F_PEA + B F_ext,   M = diag(m, Ix, Iy),  B = Tᵀ,
    K = Tᵀ diag(kA, kB, kC) T

(READING-NOTES: eq. 39 as printed has sign and term errors; this is the consistent
form). Each actuator is the electromechanical stage of eqs. 23–24 acting on its line's
elongation ``Z_i = (T S)_i``: charge ``q_i`` behind the amplifier's output resistance
R0, force ``Tem/Cp q_i - (k + Tem²/Cp) Z_i`` (the stiffness gains Tem²/Cp, as the
thesis says). With R0 = 0 the charge follows the voltage and the force is
``Tem v_i - k Z_i`` (eq. 25).

Full scheme (Figure 16a): each actuator drives its own tip mass against the fixed base,
and a stiff axial rod links the tip to the platform; :meth:`AWH.scheme_difference_db`
measures what the simplification costs (the thesis found < 4.93 dB).

External forces ``f_A, f_B, f_C`` act on the platform along the actuator lines (the
thesis's disturbance tests give them per actuator, in kN).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ...errors import InputError, require_positive
from ...piezo.amplifier import Amplifier
from ...piezo.catalog import Actuator, load_actuator, load_amplifier
from ...piezo.stage import PiezoStage
from ...sim.plant import ActuatorChannel, Monitor, Plant, Sensor
from .geometry import ACTUATORS, DOFS, Workspace, t_matrix, workspace
from .params import load_awh_spec

__all__ = ["AWH"]


@dataclass(frozen=True)
class AWH:
    """The three-actuator workpiece holder; SI units.

    Build it from a device file with :meth:`from_file`, or change a field with
    :meth:`scaled` (a different radius or actuator) to study another design.
    """

    radius: float
    actuator: Actuator
    amplifier: Amplifier
    mass: float
    inertia_x: float
    inertia_y: float
    damping_ratio: tuple[float, float, float]
    rod_stiffness: float
    tip_mass: float
    tip_damping_ratio: float
    sensor_bandwidth_hz: float
    sensor_noise: float = 0.0
    name: str = "AWH"

    def __post_init__(self):
        for f in ("radius", "mass", "inertia_x", "inertia_y", "rod_stiffness", "tip_mass",
                  "sensor_bandwidth_hz"):
            require_positive(f, getattr(self, f))

    @classmethod
    def from_file(cls, ref: str | Path = "awh") -> AWH:
        spec = load_awh_spec(ref)
        p, fs = spec.platform, spec.full_scheme
        return cls(radius=spec.radius_mm * 1e-3, actuator=load_actuator(spec.actuator),
                   amplifier=load_amplifier(spec.amplifier), mass=p.mass_kg,
                   inertia_x=p.inertia_x_kg_m2, inertia_y=p.inertia_y_kg_m2,
                   damping_ratio=tuple(p.damping_ratio),
                   rod_stiffness=fs.rod_stiffness_n_per_um * 1e6, tip_mass=fs.tip_mass_kg,
                   tip_damping_ratio=fs.tip_damping_ratio,
                   sensor_bandwidth_hz=spec.sensor.bandwidth_hz,
                   sensor_noise=spec.sensor.noise_um * 1e-6, name=spec.name)

    def scaled(self, **changes) -> AWH:
        """A copy with some fields changed (``radius=0.03``, ``actuator=...``)."""
        return replace(self, **changes)

    # --- parameters ----------------------------------------------------------------------
    @property
    def stroke(self) -> float:
        return self.actuator.linear.free_stroke(self.actuator.voltage_span)

    @property
    def workspace(self) -> Workspace:
        return workspace(self.radius, self.stroke)

    @property
    def t(self) -> np.ndarray:
        return t_matrix(self.radius)

    @property
    def k_actuator(self) -> float:
        """Short-circuit stiffness of one stack [N/m]."""
        return self.actuator.linear.stiffness

    @property
    def k_electric(self) -> float:
        """Tem²/Cp, the stiffness the open-circuit electrical port adds [N/m]."""
        return self.actuator.transformer_ratio**2 / self.actuator.linear.capacitance

    @property
    def r0(self) -> float:
        return self.amplifier.output_resistance

    def mass_matrix(self) -> np.ndarray:
        return np.diag([self.mass, self.inertia_x, self.inertia_y])

    def stiffness_matrix(self, k=None) -> np.ndarray:
        """``Tᵀ diag(kA, kB, kC) T``; ``k`` defaults to the stacks' short-circuit stiffness."""
        k = np.full(3, self.k_actuator) if k is None else np.asarray(k, dtype=float)
        if k.shape != (3,) or np.any(~(k > 0)):
            raise InputError(f"actuator stiffnesses must be 3 numbers > 0, got {k!r}")
        return self.t.T @ np.diag(k) @ self.t

    def damping_matrix(self) -> np.ndarray:
        """Diagonal C from the modal damping ratios of the DOFs (diagonal K for equal k)."""
        kd = np.diag(self.stiffness_matrix())
        md = np.diag(self.mass_matrix())
        return np.diag(2 * np.asarray(self.damping_ratio) * np.sqrt(kd * md))

    def natural_frequencies_hz(self) -> np.ndarray:
        """Undamped modes of the simplified platform (short-circuit stacks)."""
        from scipy.linalg import eigh

        w2 = eigh(self.stiffness_matrix(), self.mass_matrix(), eigvals_only=True)
        return np.sqrt(w2) / (2 * math.pi)

    def modal_stage(self, dof: str, *, k_amp: float | None = None):
        """One mode seen from its line pattern as a 1-DOF :class:`PiezoStage`.

        The columns of T are orthogonal, so equal stacks driven by the pattern ``T[:, j]``
        move DOF ``j`` alone; along the unit pattern ``w`` the elongation ``e = |T_j| S_j``
        obeys the stage equations with mass ``M_jj / |T_j|²`` and damping
        ``C_jj / |T_j|²``. ``k_amp`` defaults to the amplifier gain (input: DAC volts).
        """
        if dof not in DOFS:
            raise InputError(f"dof must be one of {', '.join(DOFS)}, got {dof!r}")
        j = DOFS.index(dof)
        n2 = float(self.t[:, j] @ self.t[:, j])
        return PiezoStage(k_amp=self.amplifier.gain if k_amp is None else k_amp, r0=self.r0,
                          cp=self.actuator.linear.capacitance,
                          tem=self.actuator.transformer_ratio,
                          mass=self.mass_matrix()[j, j] / n2,
                          damping=self.damping_matrix()[j, j] / n2,
                          stiffness=self.k_actuator)

    # --- state space -----------------------------------------------------------------------
    def statespace(self, *, full_scheme: bool = False, electrical: bool = True):
        """The MIMO plant as ``control.StateSpace``.

        Inputs ``v_A, v_B, v_C`` (stack voltages, V) then ``f_A, f_B, f_C`` (external
        forces on the actuator lines, N). Outputs ``z_A, z_B, z_C`` (elongation at each
        line, m), ``z, theta_x, theta_y`` and the PEA forces ``F_A, F_B, F_C`` (N).
        ``electrical=False`` (or R0 = 0) drops the charge states (eq. 25).
        """
        import control

        t = self.t
        ka, tem, cp = self.k_actuator, self.actuator.transformer_ratio, \
            self.actuator.linear.capacitance
        with_q = electrical and self.r0 > 0
        if full_scheme:
            n = 6
            m = np.diag([self.mass, self.inertia_x, self.inertia_y] + [self.tip_mass] * 3)
            pea = np.hstack([np.zeros((3, 3)), np.eye(3)])   # stack elongation = tip travel
            line = np.hstack([t, np.zeros((3, 3))])          # platform attachment travel
            rod = np.hstack([t, -np.eye(3)])
            k_struct = self.rod_stiffness * rod.T @ rod
            c = np.zeros((n, n))
            c[:3, :3] = self.damping_matrix()
            c[3:, 3:] = np.eye(3) * 2 * self.tip_damping_ratio * math.sqrt(
                (ka + self.rod_stiffness) * self.tip_mass)
        else:
            n = 3
            m = self.mass_matrix()
            pea = line = t
            k_struct = np.zeros((3, 3))
            c = self.damping_matrix()
        k_stack = ka + (self.k_electric if with_q else 0.0)
        k_total = k_struct + k_stack * pea.T @ pea
        minv = np.linalg.inv(m)
        nq = 3 if with_q else 0
        nx = nq + 2 * n
        a = np.zeros((nx, nx))
        b = np.zeros((nx, 6))
        iq, iy, iv = slice(0, nq), slice(nq, nq + n), slice(nq + n, nx)
        a[iy, iv] = np.eye(n)
        a[iv, iy] = -minv @ k_total
        a[iv, iv] = -minv @ c
        b[iv, 3:] = minv @ line.T
        # PEA force on its coordinate: Tem/Cp q - k_stack e (charge), or Tem v - k e
        cz = np.hstack([np.zeros((3, nq)), line, np.zeros((3, n))])
        cs = np.hstack([np.zeros((3, nq)), np.linalg.solve(t, line), np.zeros((3, n))])
        cf = np.zeros((3, nx))
        df = np.zeros((3, 6))
        cf[:, iy] = -k_stack * pea
        if with_q:
            tau = self.r0 * cp
            a[iq, iq] = -np.eye(3) / tau
            a[iq, iy] = tem * pea / tau
            b[iq, :3] = np.eye(3) / self.r0
            a[iv, iq] = minv @ pea.T * (tem / cp)
            cf[:, iq] = np.eye(3) * tem / cp
        else:
            b[iv, :3] = minv @ pea.T * tem
            df[:, :3] = np.eye(3) * tem
        cmat = np.vstack([cz, cs, cf])
        dmat = np.vstack([np.zeros((6, 6)), df])
        states = ([f"q_{x}" for x in ACTUATORS] if with_q else []) + \
            [f"s{i}" for i in range(n)] + [f"s{i}_dot" for i in range(n)]
        return control.ss(a, b, cmat, dmat,
                          inputs=[f"v_{x}" for x in ACTUATORS] + [f"f_{x}" for x in ACTUATORS],
                          outputs=[f"z_{x}" for x in ACTUATORS] + list(DOFS)
                          + [f"F_{x}" for x in ACTUATORS], states=states)

    def force_response(self, freqs_hz, forces, *, full_scheme: bool = False) -> np.ndarray:
        """Complex amplitude of every output for sinusoidal line forces ``forces`` [N]
        (3 numbers, phases by sign) with the stacks held at zero voltage (open loop)."""
        import control

        sys = self.statespace(full_scheme=full_scheme)
        w = 2 * np.pi * np.atleast_1d(np.asarray(freqs_hz, dtype=float))
        h = control.frequency_response(sys, w).complex  # (ny, nu, nw)
        return np.einsum("yuw,u->wy", h[:, 3:, :], np.asarray(forces, dtype=float))

    def coupling_bode(self, freqs_hz, *, full_scheme: bool = False):
        """|z_i / f_j| [m/N] and phase [deg], (3, 3, n_freq): Figure 43's coupling map."""
        import control

        sys = self.statespace(full_scheme=full_scheme)
        w = 2 * np.pi * np.asarray(freqs_hz, dtype=float)
        h = control.frequency_response(sys, w).complex[:3, 3:, :]
        return np.abs(h), np.degrees(np.unwrap(np.angle(h), axis=-1))

    def scheme_difference_db(self, freqs_hz) -> float:
        """Largest |dB| gap between the full and simplified schemes' line-force to
        DOF responses (each DOF driven by its own force pattern) over ``freqs_hz``."""
        patterns = np.linalg.inv(self.t.T)   # line forces producing a unit generalised force
        worst = 0.0
        for j in range(3):
            simple = self.force_response(freqs_hz, patterns[:, j])[:, 3 + j]
            full = self.force_response(freqs_hz, patterns[:, j], full_scheme=True)[:, 3 + j]
            worst = max(worst, float(np.max(np.abs(20 * np.log10(np.abs(full)
                                                                  / np.abs(simple))))))
        return worst

    # --- simulation plant ----------------------------------------------------------------
    def plant(self, *, hysteresis: bool = True, creep: bool = True) -> Plant:
        """The sampled-data plant: DAC -> amplifier -> Bouc-Wen -> creep -> stack, three
        times, eddy sensors on ``z_A..z_C`` and the stroke monitored.

        The amplifier's R0 is part of the stage (the charge states), so its channel
        model keeps only gain, range and the current limit (as a slew limit).
        """
        amp = replace(self.amplifier, output_resistance=0.0)
        act = self.actuator
        lags = act.creep_lags() if creep else None
        chans = [ActuatorChannel(amplifier=amp, c_load=act.linear.capacitance,
                                 hysteresis=act.hysteresis if hysteresis else None,
                                 creep=lags, name=f"PEA_{x}") for x in ACTUATORS]
        sensors = [Sensor(output=i, bandwidth_hz=self.sensor_bandwidth_hz,
                          noise_std=self.sensor_noise, name=f"eddy_{x}")
                   for i, x in enumerate(ACTUATORS)]
        monitors = [Monitor(output=i, lo=0.0, hi=self.stroke, name=f"stroke_{x}")
                    for i, x in enumerate(ACTUATORS)]
        return Plant(self.statespace(), chans, sensors, monitors)
