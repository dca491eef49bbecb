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

On a flexible base (``base``: the machine table's or fixture's modes at the holder, along
its z, e.g. from a tap test), each base mode is a modal mass on its modal stiffness; the
stacks push between it and the platform, so a line's elongation is the platform's travel
there less the base's at its foot, ``Σ_b φ_ib q_b``, and the stack forces act on each
base mode through the same shape, ``−Σ_i φ_ib F_i``. ``φ_ib`` is the mode's motion at
foot i (A, B, C) per unit of its coordinate: its shape at the feet where a tap test at
the three feet measured it (:func:`mechacell.modal.identify_shapes`), so that the base
tilts under the holder; 1 at every foot (the base translates) where one point was
measured. The platform's damping acts on its motion relative to the plane through the
feet. The eddy sensors measure the elongation (the gap from
base to platform): ``sensing = "relative"``, the thesis's. They cannot see the base move,
so a loop on them holds the gap and lets the workpiece ride the base's modes;
``sensing = "absolute"`` reads the platform's travel along each line in space (a sensor
referenced to the machine frame, e.g. an integrated accelerometer or a probe from the
spindle head), which a loop can hold still against the base's motion, at the cost of the
stroke that motion needs.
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
from ...structures import modes_along
from .geometry import ACTUATORS, DOFS, Workspace, t_matrix, workspace
from .params import load_awh_spec
from .workpiece import Workpiece

#: the largest stack-circle radius accepted [m]: a bound far beyond a holder (the
#: thesis's is 54 mm), so a unit slip (metres typed as mm) is refused, not studied
MAX_RADIUS_M = 1.0

__all__ = ["AWH", "SENSING"]

SENSING = ("relative", "absolute")
#: the most a workpiece's footprint may scale the platform (a plate four times as wide,
#: 16 times as heavy, is as far as the prototype's proportions are a guide)
MAX_PLATFORM_SCALE = 4.0
#: the statespace's first output each sensing reads (z_A.. the gaps, w_A.. in space)
SENSED_OUTPUT = {"relative": 0, "absolute": 9}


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
    #: the base's modes along the holder's z (:class:`~mechacell.structures.Mode`
    #: records, their masses as seen along z, their shapes at the feet ``A, B, C`` where
    #: measured); empty: a rigid base
    base: tuple = ()
    #: what the line sensors read: the elongation (``relative``) or the platform's
    #: travel in space (``absolute``)
    sensing: str = "relative"
    #: the platform's side [m] (a square plate; None: not given, no footprint check)
    side: float | None = None
    #: the workpiece clamped on the platform (:class:`~.workpiece.Workpiece`), already
    #: in ``mass`` and the inertias, which are what moves
    workpiece: Workpiece | None = None

    def __post_init__(self):
        # (tilts shrink as 1/radius: an absurd radius prints a workspace of 0 µrad)
        for f in ("radius", "mass", "inertia_x", "inertia_y", "rod_stiffness", "tip_mass",
                  "sensor_bandwidth_hz"):
            require_positive(f, getattr(self, f))
        if self.radius > MAX_RADIUS_M:
            raise InputError(f"radius {self.radius * 1e3:g} mm is beyond {MAX_RADIUS_M * 1e3:g}"
                             " mm: a holder's stacks sit on a circle of a few centimetres; "
                             "check the value and units", parameter="radius")
        if self.side is not None:
            require_positive("side", self.side)
        if self.sensing not in SENSING:
            raise InputError(f"sensing must be one of {', '.join(SENSING)}, got "
                             f"{self.sensing!r}")

    def with_workpiece(self, workpiece: Workpiece) -> AWH:
        """The holder carrying ``workpiece``: its mass and inertia added to the
        platform's (:mod:`.workpiece`).

        A workpiece whose footprint is wider than the platform's side gets a platform
        that wide: the plate scaled by ``s`` in plan, its thickness kept (mass ``s²``,
        inertia ``s⁴``), the stacks' circle with it (radius ``s``).

        Parameters
        ----------
        workpiece
            The block on the platform.

        Returns
        -------
        AWH
        """
        if self.workpiece is not None:
            raise InputError("the holder already carries a workpiece")
        s = 1.0
        if self.side is not None and workpiece.footprint > self.side:
            s = workpiece.footprint / self.side
            if s > MAX_PLATFORM_SCALE:
                raise InputError(
                    f"a {workpiece.footprint * 1e3:.4g} mm workpiece on a "
                    f"{self.side * 1e3:.4g} mm platform: scaling the platform more than "
                    f"{MAX_PLATFORM_SCALE:g} times is another holder, not this one (give "
                    "a device file with a platform that size)")
        m = workpiece.mass
        return replace(self, radius=self.radius * s,
                       side=None if self.side is None else self.side * s,
                       mass=self.mass * s**2 + m,
                       inertia_x=self.inertia_x * s**4 + workpiece.inertia_x,
                       inertia_y=self.inertia_y * s**4 + workpiece.inertia_y,
                       workpiece=workpiece,
                       name=f"{self.name} with a {m:.3g} kg workpiece")

    @property
    def platform_mass(self) -> float:
        """The platform's own mass, without the workpiece [kg]."""
        return self.mass - (self.workpiece.mass if self.workpiece else 0.0)

    def on_base(self, structure, direction: str = "x", *, sensing: str | None = None) -> AWH:
        """The holder on a measured base: the modes of ``structure`` seen along
        ``direction`` (the structure's axis that is the holder's z).

        Parameters
        ----------
        structure
            A modal model (:class:`~mechacell.structures.ModalStructure`).
        direction
            ``"x"`` or ``"y"``.
        sensing
            ``relative`` or ``absolute`` (default: keep this holder's).

        Returns
        -------
        AWH
        """
        modes = tuple(modes_along(structure, direction))
        if not modes:
            raise InputError(f"the structure has no mode along {direction}: the base "
                             "would be rigid")
        for m in modes:
            m.shape_at(ACTUATORS)          # a shape at some feet only is refused
        name = structure.name or "a measured base"
        return replace(self, base=modes, sensing=sensing or self.sensing,
                       name=f"{self.name} on {name}")

    @classmethod
    def from_file(cls, ref: str | Path = "awh") -> AWH:
        spec = load_awh_spec(ref)
        p, fs = spec.platform, spec.full_scheme
        awh = cls(radius=spec.radius_mm * 1e-3, actuator=load_actuator(spec.actuator),
                  amplifier=load_amplifier(spec.amplifier), mass=p.mass_kg,
                  inertia_x=p.inertia_x_kg_m2, inertia_y=p.inertia_y_kg_m2,
                  damping_ratio=tuple(p.damping_ratio),
                  rod_stiffness=fs.rod_stiffness_n_per_um * 1e6, tip_mass=fs.tip_mass_kg,
                  tip_damping_ratio=fs.tip_damping_ratio,
                  sensor_bandwidth_hz=spec.sensor.bandwidth_hz,
                  sensor_noise=spec.sensor.noise_um * 1e-6, name=spec.name,
                  sensing=spec.sensor.sensing,
                  side=None if p.side_mm is None else p.side_mm * 1e-3)
        if spec.workpiece is None:
            return awh
        w = spec.workpiece
        return replace(awh.with_workpiece(Workpiece(w.mass_kg, tuple(v * 1e-3 for v in
                                                                     w.size_mm))),
                       name=spec.name)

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

    def base_feet(self) -> np.ndarray:
        """``(3, n_base)``: each base mode's motion at the feet A, B, C per unit of its
        coordinate (its shape there; 1 at each foot where it has none)."""
        cols = [b.shape_at(ACTUATORS) for b in self.base]
        return np.array([np.ones(3) if c is None else c for c in cols]).T.reshape(
            3, len(self.base))

    def base_plane(self) -> np.ndarray:
        """``(3, n_base)``: the plane through the feet, ``[z, θx, θy]``, per unit of each
        base mode's coordinate (``T⁻¹`` of its motion at the feet)."""
        return np.linalg.solve(self.t, self.base_feet())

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
        line, m), ``z, theta_x, theta_y`` (the platform in space), the PEA forces ``F_A,
        F_B, F_C`` (N) and ``w_A, w_B, w_C``, the platform's travel along each line in
        space (the elongation plus the base's motion). ``electrical=False`` (or R0 = 0)
        drops the charge states (eq. 25).
        """
        import control

        t = self.t
        ka, tem, cp = self.k_actuator, self.actuator.transformer_ratio, \
            self.actuator.linear.capacitance
        with_q = electrical and self.r0 > 0
        nb = len(self.base)
        if full_scheme and nb:
            raise InputError("the full scheme is the thesis's, on a rigid base")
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
            n = 3 + nb
            m = np.diag([self.mass, self.inertia_x, self.inertia_y]
                        + [b.mass_kg for b in self.base])
            feet = self.base_feet()
            line = np.hstack([t, np.zeros((3, nb))])
            pea = np.hstack([t, -feet])                   # the gap from base to platform
            k_struct = np.diag([0.0] * 3 + [b.stiffness for b in self.base])
            # the platform's damping acts on its motion relative to the base (its DOFs
            # less those of the plane through the feet), as the stacks' stiffness does
            rel = np.hstack([np.eye(3), -self.base_plane()])
            c = rel.T @ self.damping_matrix() @ rel
            for i, b in enumerate(self.base):
                c[3 + i, 3 + i] += 2 * b.damping * math.sqrt(b.stiffness * b.mass_kg)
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
        # the sensors' gap: the platform's line travel less the base's (the tip's travel
        # in the full scheme is the stack's, not the gap's)
        gap = line if full_scheme else pea
        cz = np.hstack([np.zeros((3, nq)), gap, np.zeros((3, n))])
        cs = np.hstack([np.zeros((3, nq)), np.linalg.solve(t, line), np.zeros((3, n))])
        cw = np.hstack([np.zeros((3, nq)), line, np.zeros((3, n))])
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
        cmat = np.vstack([cz, cs, cf, cw])
        dmat = np.vstack([np.zeros((6, 6)), df, np.zeros((3, 6))])
        states = ([f"q_{x}" for x in ACTUATORS] if with_q else []) + \
            [f"s{i}" for i in range(n)] + [f"s{i}_dot" for i in range(n)]
        return control.ss(a, b, cmat, dmat,
                          inputs=[f"v_{x}" for x in ACTUATORS] + [f"f_{x}" for x in ACTUATORS],
                          outputs=[f"z_{x}" for x in ACTUATORS] + list(DOFS)
                          + [f"F_{x}" for x in ACTUATORS] + [f"w_{x}" for x in ACTUATORS],
                          states=states)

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

        The amplifier's R0 is part of the stage (the charge states); its channel keeps
        gain, range and the current limit, which acts when the current through R0 into
        the stack's capacitance would pass the peak (the source behind R0 goes on to
        the stage: below the limit the loop is the linear one exactly). The
        sensors read the gaps or the lines' travel in space (``sensing``); the stroke is
        the gap's.
        """
        act = self.actuator
        lags = act.creep_lags() if creep else None
        chans = [ActuatorChannel(amplifier=self.amplifier, c_load=act.linear.capacitance,
                                 hysteresis=act.hysteresis if hysteresis else None,
                                 creep=lags, name=f"PEA_{x}", r0_in_plant=self.r0 > 0)
                 for x in ACTUATORS]
        first = SENSED_OUTPUT[self.sensing]
        sensors = [Sensor(output=first + i, bandwidth_hz=self.sensor_bandwidth_hz,
                          noise_std=self.sensor_noise, name=f"eddy_{x}")
                   for i, x in enumerate(ACTUATORS)]
        monitors = [Monitor(output=i, lo=0.0, hi=self.stroke, name=f"stroke_{x}")
                    for i, x in enumerate(ACTUATORS)]
        return Plant(self.statespace(), chans, sensors, monitors)
