import control
import numpy as np
import pytest

from mechacell.errors import InputError
from mechacell.piezo.catalog import load_actuator, load_amplifier
from mechacell.piezo.hysteresis import BoucWen
from mechacell.piezo.stage import PiezoStage, eq51_transfer_function

PEA = load_actuator("pst150")
R0 = load_amplifier("svr150-3").output_resistance
MA, CA, KA = 1.109, 60.0, 60e6 + 25.72e6  # the spindle absorber (thesis §3.2)


def inertial_stage(r0=R0, **kw):
    return PiezoStage(k_amp=1.0, r0=r0, cp=PEA.linear.capacitance, tem=PEA.transformer_ratio,
                      mass=MA, damping=CA, stiffness=KA, **kw)


def test_statespace_reproduces_eq51():
    st = inertial_stage()
    tf = control.ss2tf(st.statespace()[0, 0])
    ref = eq51_transfer_function(tem=st.tem, cp=st.cp, r0=st.r0, mass=MA, damping=CA,
                                 stiffness=KA)
    w = np.logspace(1, 5, 60)
    np.testing.assert_allclose(tf(1j * w), ref(1j * w), rtol=1e-6)
    # one real pole and a complex pair (thesis Figure 25)
    poles = control.poles(ref)
    assert sum(abs(p.imag) < 1e-9 for p in poles) == 1


def test_r0_to_zero_limit_is_eq25():
    w = np.logspace(1, 4.5, 40)
    eq25 = control.tf([PEA.transformer_ratio], [MA, CA, KA])
    errs = []
    for r0 in (1.0, 0.1, 0.001):
        g = inertial_stage(r0).statespace()[0, 0]
        errs.append(np.max(np.abs(g(1j * w) / eq25(1j * w) - 1)))
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-3
    g0 = inertial_stage(0.0).statespace()[0, 0]
    np.testing.assert_allclose(g0(1j * w), eq25(1j * w), rtol=1e-12)


def test_simulation_matches_eq25_at_small_r0():
    t = np.linspace(0, 0.01, 501)
    v = 50 * np.sin(2 * np.pi * 300 * t)
    full = inertial_stage(1e-3).simulate(t, v)
    lim = inertial_stage(0.0).simulate(t, v)
    np.testing.assert_allclose(full["x"], lim["x"], atol=1e-4 * np.ptp(lim["x"]))


def test_static_stroke_of_bare_stack_is_d33_v():
    st = PiezoStage(1.0, 1.0, PEA.linear.capacitance, PEA.transformer_ratio, 0.01, 200.0,
                    PEA.linear.stiffness)
    dc = control.dcgain(st.statespace())
    assert dc[0, 0] == pytest.approx(PEA.linear.d33)          # x per volt
    # at rest the generated force (eq. 21) balances the stack's spring: Tem per volt
    assert dc[2, 0] == pytest.approx(PEA.linear.stiffness * PEA.linear.d33)


def test_rhs_jacobian_equals_linear_model():
    st = inertial_stage()
    a = st.statespace().A
    x0 = np.array([1e-6, 1e-7, 1e-4])
    eps = 1e-9
    jac = np.column_stack([(st.rhs(x0 + eps * e, 0.0) - st.rhs(x0 - eps * e, 0.0)) / (2 * eps)
                           for e in np.eye(3)])
    np.testing.assert_allclose(jac, a, rtol=1e-6)


def test_voltage_side_hysteresis_reduces_stroke():
    t = np.linspace(0, 0.05, 5001)
    v = 75 + 75 * np.sin(2 * np.pi * 50 * t - np.pi / 2)
    lin = inertial_stage().simulate(t, v)
    hyst = inertial_stage(hysteresis=PEA.hysteresis).simulate(t, v)
    assert np.ptp(hyst["x"][2500:]) < np.ptp(lin["x"][2500:])


def test_rhs_integration_equals_exact_discretisation():
    # a charge-side element with zero parameters is H = 0: the Radau path through rhs()
    # must then agree with the exact linear path
    null = BoucWen(k1=0.0, alpha=0.0, beta=0.0, gamma=0.0)
    t = np.linspace(0, 0.01, 501)
    v = 75 + 75 * np.sin(2 * np.pi * 200 * t - np.pi / 2)
    ode = inertial_stage(hysteresis=null, hysteresis_input="charge").simulate(t, v)
    exact = inertial_stage().simulate(t, v)
    np.testing.assert_allclose(ode["x"], exact["x"], atol=1e-4 * np.ptp(exact["x"]))


def test_charge_side_hysteresis_and_charge_drive():
    bw = BoucWen(k1=0.0, alpha=-0.2, beta=0.016, gamma=-0.0107)
    st = inertial_stage(hysteresis=bw, hysteresis_input="charge")
    t = np.linspace(0, 0.01, 501)
    v = 75 + 75 * np.sin(2 * np.pi * 200 * t - np.pi / 2)
    out = st.simulate(t, v)
    lin = inertial_stage().simulate(t, v)
    assert np.all(np.isfinite(out["x"]))
    assert np.max(np.abs(out["x"] - lin["x"])) > 1e-3 * np.ptp(lin["x"])
    # charge drive: the stack follows q through eq. 24 alone, no hysteresis term
    q = 1e-4
    xd = st.charge_driven_rhs([0.0, 0.0], q)
    assert xd[1] == pytest.approx(st.tem / st.cp * q / MA)


def test_bad_parameters():
    with pytest.raises(InputError, match="cp"):
        PiezoStage(1.0, 1.0, -1e-6, 10.0, 1.0, 1.0, 1e6)
    with pytest.raises(InputError, match="mass"):
        PiezoStage(1.0, 1.0, 1e-6, 10.0, float("nan"), 1.0, 1e6)
    with pytest.raises(InputError, match="hysteresis_input"):
        PiezoStage(1.0, 1.0, 1e-6, 10.0, 1.0, 1.0, 1e6, hysteresis_input="current")
