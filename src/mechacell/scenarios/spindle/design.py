"""Controller design for the spindle platform, by the rules of ``data/scenarios/spindle.toml``.

Every design is linear analysis on the device's state space: the controller as a
continuous system from the accelerometers to the stack voltage, the sampling as a
half-period delay (zero-order hold), the loop closed with ``v = C y``. Containment at a
frequency is ``1 - |x1 active| / |x1 primary|`` under the same force.

- Cascade inner PI (§4.2.3): Ti cancels the single real pole that approximates eq. 51
  over the band, Kp sets the gain margin, Tt = 0.9 Ti. Outer P: the gain that maximises
  the design objective over the band with peak sensitivity ``Ms <= max_sensitivity``.
- P/PD (§4.2.4): Kp (and Td) and the band-pass edges maximising the objective with the
  same bound.

Why displacement feedback with a positive sign: stretching the stack with the primary's
displacement makes the moving mass follow the primary more than the spring alone would,
so the platform acts as a larger mass on the primary (above the primary mode a larger
mass moves less under the same force). A virtual mass pulls the primary mode down onto
the sensitivity bound. The inertial actuator's force grows as ``w² v``, so feeding back
the displacement's integral (a first-order low-pass edge below the band) is a force in
phase with the primary's velocity: a virtual damper, which the P/PD search prefers.

The accelerometers the loops read are band-limited (the campaign's anti-alias filter):
a sampled acceleration otherwise aliases the DAC's staircase images, which the stack's
direct force puts on the primary, to low frequency (see ``data/scenarios/spindle.toml``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ...control.filters import filtered_double_integrator, highpass, lowpass
from ...control.response import frequency_response
from ...devices.spindle import INPUTS, OUTPUTS, SpindleAxis
from ...errors import DesignError
from ...sim.plant import Sensor
from .spec import SpindleCampaignSpec

__all__ = ["to_dict", "from_dict", "InnerPI", "CascadeDesign", "PDDesign", "observer_system",
           "tune_inner_pi", "tune_cascade", "tune_pd", "closed_loop", "containment_curve",
           "first_order_pole", "cascade_controller"]


# --- loop analysis ----------------------------------------------------------------------
@lru_cache(maxsize=8)
def sampled_plant(axis: SpindleAxis, dt: float, measured):
    """``[v, f_ext] -> [x1, *measured]`` through the accelerometers' first-order band
    limit, zero-order-hold sampled at ``dt`` (the DAC holds each command): the linear
    part of the plant the simulator runs, its band limits as states
    (:meth:`~mechacell.sim.plant.Plant.with_sensor_states`). Cached: every trial of a
    design search reads the same one; ``measured`` is a tuple."""
    import control


    sensors = [Sensor(OUTPUTS.index(m), bandwidth_hz=axis.accel_bandwidth_hz, name=m)
               for m in measured]
    plant = axis.plant("active", hysteresis=False, creep=False,
                       sensors=sensors).with_sensor_states()
    rows = [OUTPUTS.index("x1")] + [sn.output for sn in plant.sensors]
    cols = [INPUTS.index("v"), INPUTS.index("f_ext")]
    return control.sample_system(plant.system[rows, cols], dt, "zoh")


def discretized(controller, dt: float):
    import control

    c = control.ss(controller)
    if c.dt is None or c.dt == 0:
        return control.sample_system(c, dt, "tustin")   # as LTIBlock discretises it
    return c


def closed_loop(axis: SpindleAxis, controller, dt: float, measured=("aa", "a1")):
    """The sampled loop ``v = C y`` as a discrete ``control.StateSpace``: inputs ``[v,
    f_ext]`` (``v`` an extra voltage), outputs ``[x1, *measured]``. ``controller`` maps
    ``measured`` to the stack voltage: discrete at ``dt``, or continuous (then sampled
    the way :class:`~mechacell.control.LTIBlock` samples it)."""
    import control

    cd = discretized(controller, dt)
    nm = len(measured)
    k = control.ss(cd.A, np.hstack([np.zeros((cd.nstates, 1)), cd.B]),
                   np.vstack([cd.C, np.zeros((1, cd.nstates))]),
                   np.block([[np.zeros((1, 1)), cd.D], [np.zeros((1, nm + 1))]]), dt)
    return control.feedback(sampled_plant(axis, dt, measured), k, sign=+1)


def _x1_gain(loop, freqs_hz):
    w = 2 * np.pi * np.asarray(freqs_hz, dtype=float)
    return np.abs(frequency_response(loop, w)[0, 1, :])


def containment_curve(axis: SpindleAxis, controller, dt: float, freqs_hz,
                      measured=("aa", "a1")) -> np.ndarray:
    """Linear containment [fraction] of the primary displacement at ``freqs_hz``."""
    active = _x1_gain(closed_loop(axis, controller, dt, measured), freqs_hz)
    primary = np.abs(axis.force_response(freqs_hz, "primary"))
    return 1.0 - active / primary


def _stable_and_ms(axis, controller, dt, measured, freqs_hz):
    """(stable, peak sensitivity over ``freqs_hz``) of the sampled loop ``v = C y``."""
    import control

    loop = closed_loop(axis, controller, dt, measured)
    if np.any(np.abs(control.poles(loop)) >= 1.0):
        return False, math.inf
    g = sampled_plant(axis, dt, measured)[1:, 0]
    lo = discretized(controller, dt) * g
    w = 2 * np.pi * np.asarray(freqs_hz)
    ell = frequency_response(lo, w)[0, 0]
    return True, float(np.max(np.abs(1.0 / (1.0 - ell))))


_MS_GRID = np.geomspace(1.0, 4990.0, 300)


def _score(curve, objective: str) -> float:
    """The design objective over the band: the mean or the worst containment."""
    return float(np.mean(curve) if objective == "mean" else np.min(curve))


# --- cascade ----------------------------------------------------------------------------
@dataclass(frozen=True)
class InnerPI:
    kp: float          # DAC volts per metre of elongation error
    ti: float
    tt: float
    pole_hz: float     # the real pole Ti cancels
    gain_margin_db: float
    phase_margin_deg: float
    filter_hz: float | None = None   # first-order low-pass on the PI's command

    def command_filter(self):
        """The PI's output filter as a continuous system (a unit gain without one)."""
        import control

        return control.ss(_command_filter(self.filter_hz))


def _command_filter(filter_hz: float | None):
    """The inner PI's command filter as a transfer function: the one definition that the
    margin tuning, the design model and the controller graph share."""
    import control

    return lowpass(filter_hz, 1) if filter_hz else control.tf([1.0], [1.0])


def first_order_pole(system, band_hz) -> float:
    """The real pole [rad/s] of the first-order ``K/(1 + s/p)`` closest to ``system`` over
    ``band_hz`` (least squares on the complex response)."""
    import control
    from scipy.optimize import minimize_scalar

    w = 2 * np.pi * np.geomspace(band_hz[0], band_hz[1], 40)
    h = control.frequency_response(system, w).complex.ravel()
    k0 = abs(complex(control.evalfr(system, 0.0)))

    def cost(logp):
        return float(np.sum(np.abs(k0 / (1 + 1j * w / math.exp(logp)) - h) ** 2))

    res = minimize_scalar(cost, bounds=(math.log(w[0] / 10), math.log(w[-1] * 1e3)),
                          method="bounded")
    return math.exp(res.x)


def tune_inner_pi(axis: SpindleAxis, dt: float, band_hz, gain_margin_db: float,
                  tt_over_ti: float, phase_margin_deg: float | None = None) -> InnerPI:
    """The thesis's inner PI on eq. 51 (DAC volts in), sampled at ``dt``.

    Ti cancels the real pole, Kp sets the gain margin. With ``phase_margin_deg`` the PI
    drives the DAC through a first-order low-pass (the thesis's filter "to avoid any
    high-frequency unreal activation", its corner not given) whose corner is the one at
    which the PI meets both margins: one gain cannot set two margins, a gain and a
    corner can. The filter takes the absorber resonance's peak out of the loop, so the
    gain margin allows a larger gain.
    """
    import control
    from scipy.optimize import brentq

    plant = axis.eq51(k_amp=axis.amplifier.gain)
    p = first_order_pole(plant, band_hz)
    ti = 1.0 / p
    gd = control.sample_system(plant, dt, "zoh")

    def margins(kp, fc):
        pi = control.tf([kp * ti, kp], [ti, 0.0]) * _command_filter(fc)
        cd = control.sample_system(pi, dt, "tustin")
        gm, pm, *_ = control.stability_margins(cd * gd, method="frd")
        return 20 * math.log10(gm), pm

    def design(fc):
        gm1, _ = margins(1.0, fc)
        kp = 10 ** ((gm1 - gain_margin_db) / 20)
        return kp, *margins(kp, fc)

    fc = None
    if phase_margin_deg is not None:
        nyquist = 0.5 / dt
        lo, hi = 0.01 * nyquist, 0.99 * nyquist
        pm_lo, pm_hi = design(lo)[2], design(hi)[2]
        if not pm_lo < phase_margin_deg < pm_hi:
            raise DesignError(f"no command filter gives the inner PI both a "
                               f"{gain_margin_db} dB gain margin and a {phase_margin_deg} deg "
                              f"phase margin (phase margins {pm_lo:.1f}-{pm_hi:.1f} deg)")
        fc = brentq(lambda f: design(f)[2] - phase_margin_deg, lo, hi, xtol=1e-6)
    kp, gm, pm = design(fc)
    return InnerPI(kp, ti, tt_over_ti * ti, p / (2 * math.pi), gm, float(pm), fc)


def observer_system(axis: SpindleAxis, pole_hz: float):
    """Continuous Luenberger observer of the elongation from the mass's accelerometer.

    Model (primary acceleration as a measured input)::

        e'' = (Tem v - ca e' - ka e)/Ma - a1,     aa = (Tem v - ca e' - ka e)/Ma

    Inputs ``[v, a1, aa]``, output ``e_hat``; error poles a Butterworth pair at
    ``pole_hz``. Built on the linear stack, so with hysteresis it reads the elongation
    the voltage would give, not the smaller one the stack makes.
    """
    import control

    ma, ca, ka, tem = axis.absorber_mass, axis.ca, axis.ka, axis.tem
    a = np.array([[0.0, 1.0], [-ka / ma, -ca / ma]])
    b = np.array([[0.0, 0.0], [tem / ma, -1.0]])
    c = np.array([[-ka / ma, -ca / ma]])
    d = np.array([[tem / ma, 0.0]])
    wo = 2 * math.pi * pole_hz
    poles = wo * np.array([-1 + 1j, -1 - 1j]) / math.sqrt(2)
    ell = control.place(a.T, c.T, poles).T
    ao = a - ell @ c
    bo = np.hstack([b - ell @ d, ell])
    return control.ss(ao, bo, np.array([[1.0, 0.0]]), np.zeros((1, 3)))


@dataclass(frozen=True)
class CascadeDesign:
    inner: InnerPI
    outer_kp: float          # metres of elongation reference per metre of x1
    observer_pole_hz: float
    integrator_corner_hz: float
    max_sensitivity: float
    sensitivity_peak: float
    linear_containment: dict  # freq_hz -> fraction


def cascade_controller(axis: SpindleAxis, inner: InnerPI, outer_kp: float,
                       observer_pole_hz: float, integrator_corner_hz: float, dt: float):
    """The cascade exactly as :func:`~.controllers.cascade_graph` runs it, as one discrete
    linear system ``[aa, a1] -> v`` (limits left out).

    States: the observer's two and the double integrator's two (Tustin, as the graph's
    LTI blocks), the PI's integral (forward difference, as the PID kernel), the command
    filter's (Tustin) and the command of the previous sample, which the observer is told.
    """
    import control

    k_amp = axis.amplifier.gain
    obs = control.sample_system(observer_system(axis, observer_pole_hz), dt, "tustin")
    di = control.sample_system(control.ss(filtered_double_integrator(integrator_corner_hz)),
                               dt, "tustin")
    filt = inner.command_filter()
    if filt.nstates:
        filt = control.sample_system(filt, dt, "tustin")
    no, nd, nf = obs.nstates, di.nstates, filt.nstates
    n = no + nd + nf + 2
    io, idi = slice(0, no), slice(no, no + nd)
    ii, jf, iv = no + nd, slice(no + nd + 1, no + nd + 1 + nf), n - 1
    # error = outer_kp x1_hat - e_hat, in states X and inputs y = [aa, a1]
    ex = np.zeros(n)
    ex[io] = -obs.C[0]
    ex[iv] = -obs.D[0, 0]
    ex[idi] = outer_kp * di.C[0]
    ey = np.array([-obs.D[0, 2], -obs.D[0, 1] + outer_kp * di.D[0, 0]])
    # the PI's command u = kp error + I; the DAC's w = filter(u); v = k_amp w
    ux = inner.kp * ex
    ux[ii] += 1.0
    uy = inner.kp * ey
    wx = float(filt.D[0, 0]) * ux
    wx[jf] += filt.C[0]
    wy = float(filt.D[0, 0]) * uy
    cx, cy = k_amp * wx, k_amp * wy
    a = np.zeros((n, n))
    b = np.zeros((n, 2))
    a[io, io] = obs.A
    a[io, iv] = obs.B[:, 0]
    b[io, 0] = obs.B[:, 2]
    b[io, 1] = obs.B[:, 1]
    a[idi, idi] = di.A
    b[idi, 1] = di.B[:, 0]
    gain = inner.kp * dt / inner.ti
    a[ii] = gain * ex
    a[ii, ii] += 1.0
    b[ii] = gain * ey
    if nf:
        a[jf] = np.outer(filt.B[:, 0], ux)
        a[jf, jf] += filt.A
        b[jf] = np.outer(filt.B[:, 0], uy)
    a[iv] = cx
    b[iv] = cy
    return control.ss(a, b, cx[None, :], cy[None, :], dt)


def tune_cascade(axis: SpindleAxis, spec: SpindleCampaignSpec) -> CascadeDesign:
    """Inner PI by the thesis's rule, then the outer gain and the double integrator's
    corner that maximise the objective under the sensitivity bound (the corner matters:
    near it the integrator's phase turns the virtual mass into a slowly growing mode)."""
    from scipy.optimize import differential_evolution

    cs = spec.cascade
    dt = 1.0 / spec.fs_hz
    inner = tune_inner_pi(axis, dt, spec.band_hz, cs.inner_gain_margin_db, cs.tt_over_ti,
                          cs.inner_phase_margin_deg)
    band = np.geomspace(spec.band_hz[0], spec.band_hz[1], 8)

    def build(z):
        return cascade_controller(axis, inner, math.exp(z[0]), cs.observer_pole_hz,
                                  math.exp(z[1]), dt)

    def cost(z):
        ctrl = build(z)
        ok, ms = _stable_and_ms(axis, ctrl, dt, ("aa", "a1"), _MS_GRID)
        if not ok:
            return 10.0
        score = _score(containment_curve(axis, ctrl, dt, band), spec.objective)
        return -score + 10.0 * max(0.0, ms - cs.max_sensitivity)

    lo, hi = cs.integrator_corner_hz
    res = differential_evolution(cost, [(math.log(0.05), math.log(50.0)),
                                        (math.log(lo), math.log(hi))],
                                 seed=1, tol=1e-3, maxiter=25, popsize=8, polish=False)
    kappa, corner = math.exp(res.x[0]), math.exp(res.x[1])
    ctrl = build(res.x)
    ok, ms = _stable_and_ms(axis, ctrl, dt, ("aa", "a1"), _MS_GRID)
    if not ok or ms > cs.max_sensitivity * 1.01:
        raise DesignError(f"the cascade design cannot meet Ms <= {cs.max_sensitivity} "
                         f"(best {ms:.2f})")
    freqs = [80.0, 150.0, 200.0, 300.0]
    curve = containment_curve(axis, ctrl, dt, freqs)
    return CascadeDesign(inner, kappa, cs.observer_pole_hz, corner, cs.max_sensitivity, ms,
                         dict(zip(freqs, map(float, curve), strict=True)))


# --- P / PD -----------------------------------------------------------------------------
@dataclass(frozen=True)
class PDDesign:
    kp: float            # stack volts per metre of x1 estimate
    td: float            # s (0 for P); signed: > 0 a lead, < 0 acting against velocity
    n: float
    bandpass_hz: tuple[float, float]
    integrator_corner_hz: float
    sensitivity_peak: float
    linear_containment: dict
    lowpass_order: int = 2

    def estimator(self):
        """Primary accelerometer to the displacement estimate: a band-pass (a second-order
        Butterworth high-pass edge, a low-pass edge of ``lowpass_order``), then the
        filtered double integration; kept as a series of sections (one polynomial of the
        whole chain is ill-conditioned)."""
        import control

        lo, hi = self.bandpass_hz
        return (control.ss(highpass(lo, 2)) * control.ss(lowpass(hi, self.lowpass_order))
                * control.ss(filtered_double_integrator(self.integrator_corner_hz)))

    def law(self):
        """Displacement estimate to stack volts: ``Kp (1 + Td s / (1 + |Td| s / N))``."""
        import control

        if self.td == 0:
            return control.tf([self.kp], [1.0])
        tf = abs(self.td) / self.n
        return self.kp * control.tf([self.td + tf, 1.0], [tf, 1.0])

    def controller(self):
        """``a1 -> v`` as one linear system."""
        import control

        return control.ss(self.law()) * self.estimator()


def tune_pd(axis: SpindleAxis, spec: SpindleCampaignSpec, *, derivative: bool = True,
            p_design: PDDesign | None = None) -> PDDesign:
    """The P (``derivative=False``) or PD design; the PD search starts from the P design
    (``p_design`` if already made, so that it is not searched twice)."""
    from scipy.optimize import differential_evolution

    ps = spec.pd
    dt = 1.0 / spec.fs_hz
    band = np.geomspace(spec.band_hz[0], spec.band_hz[1], 8)

    def build(z):
        td = z[1] * 1e-3 if derivative else 0.0
        return PDDesign(math.exp(z[0]), td, ps.derivative_filter_n,
                        (math.exp(z[2]), math.exp(z[3])), ps.integrator_corner_hz, math.nan,
                        {}, ps.bandpass_high_order)

    def cost(z):
        d = build(z)
        ctrl = d.controller()
        ok, ms = _stable_and_ms(axis, ctrl, dt, ("a1",), _MS_GRID)
        if not ok:
            return 10.0
        score = _score(containment_curve(axis, ctrl, dt, band, ("a1",)), spec.objective)
        return -score + 10.0 * max(0.0, ms - ps.max_sensitivity)

    (lo0, lo1), (hi0, hi1) = ps.bandpass_low_hz, ps.bandpass_high_hz
    bounds = [(math.log(1e5), math.log(1e9)), (-3.0, 3.0) if derivative else (0.0, 0.0),
              (math.log(lo0), math.log(lo1)), (math.log(hi0), math.log(hi1))]
    # P is PD with Td = 0: start the PD search from the P design so it can only improve
    x0 = None
    if derivative:
        p = p_design or tune_pd(axis, spec, derivative=False)
        x0 = [math.log(p.kp), 0.0, math.log(p.bandpass_hz[0]), math.log(p.bandpass_hz[1])]
    res = differential_evolution(cost, bounds, seed=1, tol=1e-3, maxiter=25, popsize=8,
                                 polish=False, x0=x0)
    d = build(res.x)
    ok, ms = _stable_and_ms(axis, d.controller(), dt, ("a1",), _MS_GRID)
    if not ok or ms > ps.max_sensitivity * 1.01:
        raise DesignError(f"the P/PD design cannot meet Ms <= {ps.max_sensitivity}")
    freqs = [80.0, 150.0, 200.0, 300.0]
    curve = containment_curve(axis, d.controller(), dt, freqs, ("a1",))
    return PDDesign(d.kp, d.td, d.n, d.bandpass_hz, d.integrator_corner_hz, ms,
                    dict(zip(freqs, map(float, curve), strict=True)), d.lowpass_order)


# --- storage ----------------------------------------------------------------------------
def to_dict(d: CascadeDesign | PDDesign) -> dict:
    """A design as plain JSON types (for the design cache)."""
    from dataclasses import asdict

    out = asdict(d)
    out["linear_containment"] = [[f, c] for f, c in d.linear_containment.items()]
    out["kind"] = type(d).__name__
    return out


def from_dict(raw: dict) -> CascadeDesign | PDDesign:
    raw = dict(raw)
    kind = raw.pop("kind")
    raw["linear_containment"] = {float(f): float(c) for f, c in raw["linear_containment"]}
    if kind == "CascadeDesign":
        raw["inner"] = InnerPI(**raw["inner"])
        return CascadeDesign(**raw)
    raw["bandpass_hz"] = tuple(raw["bandpass_hz"])
    return PDDesign(**raw)
