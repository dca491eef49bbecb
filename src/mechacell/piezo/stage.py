"""Electromechanical model of a piezo stage (thesis Section I §3.1.3, eqs. 12–25).

Electrical port (amplifier behind an internal resistance R0)::

    R0 Cp q' + q - Tem x = Cp (k_amp v - H(q))          (eq. 18 / 23)

Mechanical port (stack plus the structure it moves, lumped M, c, k)::

    M x'' + c x' + (k + Tem^2/Cp) x = (Tem/Cp) q - F_ext    (eq. 22 / 24)

``k`` is the stiffness at constant charge minus the electrical part, i.e. the
short-circuit (constant voltage) stiffness: for a bare stack ``k = Km`` and the static
stroke is ``k_amp v Tem / k = d33 k_amp v``. With ``R0 -> 0`` the charge follows
algebraically and the stage reduces to eq. 25::

    M x'' + c x' + k x = Tem (k_amp v - H(q)) - F_ext

The hysteresis element ``H`` may sit where eq. 13 puts it, as a Bouc-Wen operator on
the charge (``hysteresis_input="charge"``, its input ``q/Cp`` in volts and its output the
hysteresis voltage ``v_H``, so use ``k1 = 0``), or where the thesis's simulations put it
(§4.2.1), as a voltage modifier ahead of the stage (``hysteresis_input="voltage"``: the
voltage reaching the stack is ``BW(k_amp v)``).

Charge drive: the charge ``q`` is the input and eq. 24 alone gives x: no hysteresis.

States are ``[q, x, x']`` (plus ``h`` for a charge-side hysteresis); SI throughout.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.integrate import solve_ivp

from ..errors import InputError, require_positive
from .boucwen_kernel import bw_slope
from .hysteresis import BoucWen, as_samples

__all__ = ["PiezoStage", "eq51_transfer_function"]


@dataclass(frozen=True)
class PiezoStage:
    """A voltage- or charge-driven piezo stage.

    Parameters
    ----------
    k_amp : float
        Amplifier voltage gain [V/V].
    r0 : float
        Internal equivalent resistance [Ohm]; 0 selects the algebraic limit (eq. 25).
    cp : float
        Stack capacitance [F].
    tem : float
        Transformer ratio [N/V] (= [C/m]).
    mass, damping, stiffness : float
        Lumped mechanics [kg, N s/m, N/m] (short-circuit stiffness, see module text).
    hysteresis : BoucWen, optional
    hysteresis_input : {"voltage", "charge"}
        Where ``hysteresis`` acts (module docstring).
    """

    k_amp: float
    r0: float
    cp: float
    tem: float
    mass: float
    damping: float
    stiffness: float
    hysteresis: BoucWen | None = None
    hysteresis_input: Literal["voltage", "charge"] = "voltage"

    def __post_init__(self):
        require_positive("k_amp", self.k_amp)
        require_positive("r0", self.r0, allow_zero=True)
        require_positive("cp", self.cp)
        require_positive("tem", self.tem)
        require_positive("mass", self.mass)
        require_positive("damping", self.damping, allow_zero=True)
        require_positive("stiffness", self.stiffness)
        if self.hysteresis_input not in ("voltage", "charge"):
            raise InputError(f"hysteresis_input must be 'voltage' or 'charge', got "
                             f"{self.hysteresis_input!r}")

    @property
    def k_eq(self) -> float:
        """k + Tem^2/Cp, the stiffness with the electrical part (eq. 24)."""
        return self.stiffness + self.tem**2 / self.cp

    @property
    def _charge_hysteresis(self) -> bool:
        return self.hysteresis is not None and self.hysteresis_input == "charge"

    # --- nonlinear right-hand side ----------------------------------------------------
    def rhs(self, state, v: float, f_ext: float = 0.0) -> np.ndarray:
        """d/dt of ``[q, x, x']`` (``[q, x, x', h]`` with charge-side hysteresis), R0 > 0.

        ``v`` is the amplifier input; with voltage-side hysteresis pass the voltage that
        already went through it divided by ``k_amp`` (see :meth:`simulate`).
        """
        if self.r0 == 0:
            raise InputError("rhs needs r0 > 0; use rhs_eq25 for the r0 = 0 limit")
        q, x, xd = state[0], state[1], state[2]
        v_h = state[3] if self._charge_hysteresis else 0.0
        qd = (self.cp * (self.k_amp * v - v_h) - q + self.tem * x) / (self.r0 * self.cp)
        xdd = (self.tem / self.cp * q - self.k_eq * x - self.damping * xd - f_ext) / self.mass
        if not self._charge_hysteresis:
            return np.array([qd, xd, xdd])
        hb = self.hysteresis
        s = 1.0 if qd >= 0 else -1.0
        hd = bw_slope(v_h, q / self.cp, s, hb.alpha, hb.beta, hb.gamma, hb.n,
                      hb.delta) * qd / self.cp
        return np.array([qd, xd, xdd, hd])

    def rhs_eq25(self, state, v: float, f_ext: float = 0.0, v_h: float = 0.0) -> np.ndarray:
        """d/dt of ``[x, x']`` from eq. 25 (the R0 = 0 limit)."""
        x, xd = state[0], state[1]
        force = self.tem * (self.k_amp * v - v_h) - f_ext
        return np.array([xd, (force - self.damping * xd - self.stiffness * x) / self.mass])

    def charge_driven_rhs(self, state, q: float, f_ext: float = 0.0) -> np.ndarray:
        """d/dt of ``[x, x']`` when the charge is imposed (eq. 24, no hysteresis)."""
        x, xd = state[0], state[1]
        return np.array([xd, (self.tem / self.cp * q - self.k_eq * x - self.damping * xd
                              - f_ext) / self.mass])

    def simulate(self, t, v, f_ext=None, *, rtol: float = 1e-8):
        """Simulate the stage for sampled inputs, linear between samples.

        Returns a dict with ``t``, ``x`` [m], ``q`` [C], ``force`` (the PEA force, eq. 21)
        and ``v_stack`` (voltage reaching the stack after a voltage-side hysteresis).
        The stage starts at rest in equilibrium with the first sample. Without a
        charge-side hysteresis the stage is linear in the stack voltage and is stepped
        exactly (first-order hold, uniform samples); with one, a stiff solver (Radau)
        integrates :meth:`rhs`.
        """
        from dataclasses import replace

        from scipy.signal import cont2discrete, dlsim

        t = as_samples("time", t, min_len=2)
        v = as_samples("voltage", v, min_len=2)
        if v.size != t.size:
            raise InputError(f"time has {t.size} samples but voltage {v.size}")
        d = np.diff(t)
        if np.any(d <= 0):
            raise InputError("time must increase strictly")
        f = np.zeros_like(t) if f_ext is None else as_samples("external force", f_ext)
        if f.size != t.size:
            raise InputError(f"time has {t.size} samples but external force {f.size}")
        v_amp = self.k_amp * v
        if self.hysteresis is not None and self.hysteresis_input == "voltage":
            v_amp, _ = self.hysteresis.run(v_amp, float(np.mean(d)))
        drive = v_amp / self.k_amp
        x0 = self.tem * v_amp[0] / self.stiffness
        q0 = self.cp * v_amp[0] + self.tem * x0
        if not self._charge_hysteresis:
            if np.max(np.abs(d - d.mean())) > 1e-6 * d.mean():
                raise InputError("simulate needs uniformly spaced time samples")
            lin = replace(self, hysteresis=None).statespace()
            a_d, b_d, c_d, d_d, _ = cont2discrete((lin.A, lin.B, lin.C, lin.D),
                                                  float(d.mean()), method="foh")
            # the FOH realisation has its own state; start it from rest at the first input
            u = np.column_stack([drive, f])
            n = a_d.shape[0]
            xs0 = np.linalg.solve(np.eye(n) - a_d, b_d @ u[0])
            _, y, _ = dlsim((a_d, b_d, c_d, d_d, float(d.mean())), u, x0=xs0)
            x, q, force = y[:, 0], y[:, 1], y[:, 2]
            return {"t": t, "x": x, "q": q, "force": force, "v_stack": v_amp}

        def interp(series, tt):
            return float(np.interp(tt, t, series))

        if self.r0 == 0:
            raise InputError("charge-side hysteresis needs r0 > 0 (eq. 23 is implicit in q "
                             "when r0 = 0)")
        sol = solve_ivp(lambda tt, y: self.rhs(y, interp(drive, tt), interp(f, tt)),
                        (t[0], t[-1]), [q0, x0, 0.0, 0.0], t_eval=t, method="Radau",
                        rtol=rtol, atol=1e-14)
        if not sol.success:
            raise InputError(f"stage integration failed: {sol.message}")
        q, x = sol.y[0], sol.y[1]
        force = self.tem / self.cp * q - self.tem**2 / self.cp * x
        return {"t": t, "x": x, "q": q, "force": force, "v_stack": v_amp}

    # --- linearisation ----------------------------------------------------------------
    def statespace(self, *, hysteresis_slope: float | None = None):
        """Linearised stage as ``control.StateSpace``.

        Inputs ``[v, F_ext]``; outputs ``[x, q, F_p]``; states ``[q, x, x']`` (``[x, x']``
        when ``r0 = 0``). The hysteresis enters through its small-signal slope: by default
        the virgin slope of the Bouc-Wen operator (``k1 + alpha`` on the voltage side,
        ``alpha`` on the charge side).
        """
        import control

        hb = self.hysteresis
        if hysteresis_slope is None:
            hysteresis_slope = 0.0 if hb is None else (
                hb.alpha if self.hysteresis_input == "charge" else hb.k1 + hb.alpha)
        if hb is None:
            g_v, g_q = 1.0, 0.0
        elif self.hysteresis_input == "voltage":
            g_v, g_q = hysteresis_slope, 0.0
        else:
            g_v, g_q = 1.0, hysteresis_slope  # v_H ~ g_q * q / Cp
        m, c, cp, tem, ka = self.mass, self.damping, self.cp, self.tem, self.k_amp
        if self.r0 == 0:
            if g_q != 0:
                # q = Cp(ka v - g_q q/Cp) + Tem x  ->  q (1 + g_q) = Cp ka v + Tem x
                raise InputError("a charge-side hysteresis slope needs r0 > 0")
            a = np.array([[0, 1], [-self.stiffness / m, -c / m]])
            b = np.array([[0, 0], [tem * ka * g_v / m, -1 / m]])
            # q follows algebraically and the PEA force is Tem ka v (eq. 25)
            cmat = np.array([[1.0, 0], [tem, 0], [0, 0]])
            dmat = np.array([[0, 0], [cp * ka * g_v, 0], [tem * ka * g_v, 0]])
            return control.ss(a, b, cmat, dmat, inputs=["v", "f_ext"],
                              outputs=["x", "q", "f_p"], states=["x", "xdot"])
        tau = self.r0 * cp
        a = np.array([[-(1 + g_q) / tau, tem / tau, 0],
                      [0, 0, 1],
                      [tem / (cp * m), -self.k_eq / m, -c / m]])
        b = np.array([[ka * g_v / self.r0, 0], [0, 0], [0, -1 / m]])
        cmat = np.array([[0, 1, 0], [1, 0, 0], [tem / cp, -tem**2 / cp, 0]])
        return control.ss(a, b, cmat, np.zeros((3, 2)), inputs=["v", "f_ext"],
                          outputs=["x", "q", "f_p"], states=["q", "x", "xdot"])


def eq51_transfer_function(*, tem: float, cp: float, r0: float, mass: float, damping: float,
                           stiffness: float, k_amp: float = 1.0):
    """Eq. 51, voltage to PEA elongation of an inertial actuator, as ``control.TransferFunction``.

    ``X/V = k_amp Tem / [Cp R0 m s^3 + (m + Cp R0 c) s^2 + (R0 Tem^2 + c + Cp R0 k) s + k]``
    (the thesis prints it with ``k_amp = 1``).
    """
    import control

    num = [k_amp * tem]
    den = [cp * r0 * mass, mass + cp * r0 * damping, r0 * tem**2 + damping + cp * r0 * stiffness,
           stiffness]
    return control.tf(num, den)
