import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mechacell.control import (
    PI,
    PID,
    ControllerGraph,
    Linear,
    LTIBlock,
    PIDParams,
    run_block,
)
from mechacell.control.ara import ActiveResonator
from mechacell.control.filters import bandpass, filtered_double_integrator
from mechacell.control.observer import kalman, luenberger
from mechacell.control.tuning import gain_for_phase_margin, pi_cancelling_pole
from mechacell.errors import InputError
from mechacell.piezo.stage import eq51_transfer_function

H = 1e-4


def test_pid_matches_hand_computed_samples():
    p = PIDParams(kp=2.0, ti=0.01, td=1e-3, n=10.0, b=0.5, c=0.0)
    u, _ = run_block(PID(p), [[1.0, 0.0]] * 3, h=H)
    # k=0: P = 2*0.5 = 1, I = 0, D = 0 (no kick on the set point with c = 0)
    assert u[0] == pytest.approx(1.0)
    # integral: Kp h / Ti = 0.02 per sample of unit error
    assert u[1] == pytest.approx(1.02)
    assert u[2] == pytest.approx(1.04)


def test_derivative_filter_step_response():
    p = PIDParams(kp=1.0, td=1e-3, n=10.0, b=0.0, c=0.0)
    y = np.r_[0.0, np.ones(50)]
    u, _ = run_block(PID(p), np.column_stack([np.zeros_like(y), y]), h=H)
    # backward-difference filter: kick -Kp N ad, then decays by ad per sample
    ad = 1e-3 / (1e-3 + 10.0 * H)
    assert u[1] == pytest.approx(-1.0 - 10.0 * ad)
    assert (u[2] + 1.0) == pytest.approx((u[1] + 1.0) * ad)


def test_bumpless_switch_at_steady_state():
    track = PIDParams(kp=0.5, ti=2e-3, td=0.0)
    reject = PIDParams(kp=3.0, ti=5e-4, td=2e-4, n=8.0, b=0.3, c=0.0)
    pid = PID(track, reject, switch_times=[0.05, 0.08])
    n = 1200
    sp = np.full(n, 20e-6)
    y = sp - 1e-7 * np.exp(-np.arange(n) * H / 5e-3)   # settled loop, tiny residual error
    u, _ = run_block(pid, np.column_stack([sp, y]), h=H)
    u_range = 150.0
    k1, k2 = int(0.05 / H), int(0.08 / H)
    for k in (k1, k2):
        assert abs(u[k] - u[k - 1]) < 1e-6 * u_range


def test_back_calculation_prevents_windup():
    # a plant that integrates: x' = u, PI saturated by a large step
    def run(tt):
        pi = PI(kp=50.0, ti=0.02, tt=tt, u_min=-1.0, u_max=1.0)
        g = ControllerGraph(1, 1, H)
        out = g.add(pi, g.reference(0), g.measurement(0))
        g.set_outputs([out])
        cg = g.compile()
        x, xs = 0.0, []
        state = cg.state0.copy()
        bus = np.zeros(cg.n_bus)
        fl = np.zeros(1, dtype=np.int64)
        from mechacell.control.kernels import graph_step

        for k in range(25000):
            bus[0], bus[1] = x, 1.0
            graph_step(k * H, H, bus, *cg.arrays, state, fl)
            x += H * bus[cg.outputs[0]]
            xs.append(x)
        return np.array(xs)

    with_bc = run(None)
    without = run(math.inf)
    assert np.max(with_bc) - 1.0 < 0.02
    assert np.max(without) - 1.0 > 0.2


def test_ara_tuned_nulls_primary_at_omega_and_detuned_does_not():
    ma, ca, ka = 1.109, 60.0, 85.72e6
    m1, c1, k1 = 8.0, 400.0, 60e6

    def primary(ara, f):
        s = 2j * np.pi * f
        a = ca * s + ka
        b = ma * s**2 + ca * s + ka
        d = m1 * s**2 + (c1 + ca) * s + (k1 + ka)
        p = ara.transfer_function(s)
        return abs((b - p) / ((b - p) * d + (p - a) * a))   # eq. 46

    def passive(f):
        s = 2j * np.pi * f
        a, b = ca * s + ka, ma * s**2 + ca * s + ka
        d = m1 * s**2 + (c1 + ca) * s + (k1 + ka)
        return abs(b / (b * d - a * a))

    tuned = ActiveResonator(ma, ca, ka, 500.0)
    assert primary(tuned, 500.0) < 1e-9 * passive(500.0)
    detuned = ActiveResonator(ma, ca, ka, 500.0)
    assert primary(detuned, 550.0) > 0.1 * passive(550.0)


def test_ara_fir_approximates_the_distributed_delay():
    ara = ActiveResonator(1.109, 60.0, 85.72e6, 800.0)
    w = ara.weights(1e-5)
    om = ara.omega
    z = np.exp(-1j * om * 1e-5 * np.arange(w.size))
    fir = np.sum(w * z)
    exact = ara.transfer_function(1j * om) / (1j * om) ** 2
    assert abs(fir - exact) < 0.01 * abs(exact)
    assert w.sum() == pytest.approx(ara.g - ara.h)


@settings(max_examples=40, deadline=None)
@given(freq=st.floats(100.0, 2000.0), dt=st.sampled_from([1e-4, 5e-5, 2e-5]))
def test_ara_window_before_a_hold_has_the_continuous_delay(freq, dt):
    """FIR then zero-order hold (half a sample late) equals eqs. 47-50's continuous
    distributed delay at the tuned frequency, in gain and phase."""
    ara = ActiveResonator(1.109, 300.0, 85.72e6, freq)
    w = ara.weights(dt, with_mass_term=False, hold=True)
    om = ara.omega
    fir = np.sum(w * np.exp(-1j * om * dt * np.arange(w.size))) * np.exp(-0.5j * om * dt)
    exact = ara.g * (1 - np.exp(-1j * om * ara.tau)) / (1j * om * ara.tau)
    assert abs(fir - exact) < 1e-9 * abs(exact)
    assert w.size < ara.weights(dt, with_mass_term=False).size + 1    # a shorter window


def test_lti_block_matches_python_control():
    f = filtered_double_integrator(20.0)
    blk = LTIBlock(f)
    u = np.sin(2 * np.pi * 300 * np.arange(4000) * H)
    y, _ = run_block(blk, u, h=H)
    ref = control.forced_response(control.sample_system(f, H, "tustin"),
                                  np.arange(4000) * H, u).outputs
    np.testing.assert_allclose(y, ref, atol=1e-12)
    # above the corner it integrates twice: gain 1/w^2
    g = abs(f(2j * np.pi * 300))
    assert g == pytest.approx(1 / (2 * np.pi * 300) ** 2, rel=0.02)


def test_bandpass_and_linear():
    bp = bandpass(50.0, 500.0)
    assert abs(bp(2j * np.pi * 158.0)) == pytest.approx(1.0, rel=0.05)
    assert abs(bp(2j * np.pi * 5.0)) < 0.02
    lin = Linear([[1.0, -1.0]], lo=[-0.5], hi=[0.5])
    y, _ = run_block(lin, [[2.0, 0.5], [0.1, 0.3]], h=H)
    np.testing.assert_allclose(y, [0.5, -0.2])


def test_observers_converge():
    sys_c = control.ss([[0, 1], [-4e4, -20]], [[0], [1]], [[1, 0]], [[0]])
    sys_d = control.sample_system(sys_c, H)
    for obs in (luenberger(sys_d, [0.9, 0.91]), kalman(sys_d, 1.0, 1e-12)):
        n = 3000
        u = np.sin(2 * np.pi * 20 * np.arange(n) * H)
        resp = control.forced_response(sys_d, np.arange(n) * H, u, X0=[1e-3, 0.0],
                                       return_x=True)
        est = control.forced_response(obs, np.arange(n) * H, np.vstack([u, resp.outputs]))
        assert np.max(np.abs(est.outputs[0, -500:] - resp.states[0, -500:])) < 1e-6


def test_margin_tuning():
    # a slow real pole and two fast ones: the PI zero cancels the slow pole
    g = control.tf([1.0], [1e-2, 1.0]) * control.tf([1.0], [1e-4, 1.0]) ** 2
    kp, ti = pi_cancelling_pole(g, "phase", 58.7)
    assert ti == pytest.approx(1e-2)
    loop = kp * control.tf([ti, 1], [ti, 0]) * g
    gm, pm, _, _, _, _ = control.stability_margins(loop)
    assert pm == pytest.approx(58.7, abs=0.2)
    k = gain_for_phase_margin(control.tf([1], [1, 1, 0]), 45.0)
    _, pm, _, _, _, _ = control.stability_margins(k * control.tf([1], [1, 1, 0]))
    assert pm == pytest.approx(45.0, abs=0.1)
    # eq. 51: the PI cancels its real pole (thesis §4.2.3)
    g51 = eq51_transfer_function(tem=13.33, cp=7.2e-6, r0=4.42, mass=1.109, damping=60.0,
                                 stiffness=85.72e6)
    real = [p for p in control.poles(g51) if abs(p.imag) < 1e-6]
    _, ti51 = pi_cancelling_pole(g51, "gain", 12.6)
    assert ti51 == pytest.approx(-1 / real[0].real)


def test_bad_controller_settings():
    with pytest.raises(InputError, match="ti"):
        PIDParams(kp=1.0, ti=-1.0)
    with pytest.raises(InputError, match="u_min < u_max"):
        PIDParams(kp=1.0, u_min=1.0, u_max=0.0)
    with pytest.raises(InputError, match="alternate"):
        PID(PIDParams(kp=1.0), switch_times=[0.1])
    with pytest.raises(InputError, match="kp"):
        PIDParams(kp=float("nan"))
    g = ControllerGraph(1, 0, H)
    with pytest.raises(InputError, match="takes 2 inputs"):
        g.add(PI(1.0, 1.0), g.measurement(0))
