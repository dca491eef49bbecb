"""The spindle platform's model: parameters, closed forms, configurations, calibration."""

import math

import control
import numpy as np
import pytest

from mechacell.control.blocks import Linear
from mechacell.control.graph import ControllerGraph
from mechacell.devices.spindle import SpindleAxis, max_inertial_force
from mechacell.devices.spindle.calibrate import (
    CALIBRATION_TESTS,
    passive_ratio,
    passive_rows,
)
from mechacell.errors import InputError


@pytest.fixture(scope="module")
def axis():
    return SpindleAxis.from_file()


def test_thesis_parameters(axis):
    # kf from the measured 28 um stroke, ka = kp + kf, absorber resonance 1.40 kHz
    assert axis.flexure_stiffness == pytest.approx(25.72e6)
    assert axis.ka == pytest.approx(85.72e6)
    # eq. 44's ka over the moving mass; the thesis rounds it to 1.40 kHz
    ma = axis.absorber_mass
    assert axis.absorber_resonance_hz == pytest.approx(
        math.sqrt((axis.kp + axis.flexure_stiffness) / ma) / (2 * math.pi), rel=1e-12)
    assert round(axis.absorber_resonance_hz / 1e3, 2) == 1.40
    assert axis.stroke == pytest.approx(28.0e-6, rel=1e-3)
    fem = SpindleAxis.from_file(fem_flexures=True)
    assert fem.stroke == pytest.approx(30.2e-6, rel=2e-3)


def test_inertial_force_curve(axis):
    # Figure 4: 1 kg, 1 um (stroke 2 um) at 300 Hz is 3.55 N; Figure 13 with the FEM stroke
    assert max_inertial_force(300.0, 1.0, 2e-6) == pytest.approx(3.553, abs=1e-3)
    fem = SpindleAxis.from_file(fem_flexures=True)
    f80, f300 = fem.max_force([80.0, 300.0])
    assert f80 == pytest.approx(4.23, abs=0.05) and f300 == pytest.approx(59.5, abs=0.5)
    with pytest.raises(InputError):
        max_inertial_force([0.0], 1.0, 1e-6)


def test_eq51_matches_the_state_space(axis):
    # primary clamped (huge k1): voltage -> elongation equals the thesis's eq. 51
    clamped = axis.with_primary(1e6, 1e15)
    sys = clamped.statespace("active")[1, 0]
    w = 2 * np.pi * np.array([10.0, 300.0, 1400.0, 4000.0])
    ours = control.frequency_response(sys, w).complex.ravel()
    thesis = control.frequency_response(axis.eq51(), w).complex.ravel()
    np.testing.assert_allclose(ours, thesis, rtol=1e-3)
    poles = control.poles(axis.eq51())
    assert sum(abs(p.imag) < 1e-6 for p in poles) == 1      # one real pole, one pair


def test_static_limits(axis):
    sys = axis.statespace("active")
    dc = sys.dcgain()
    # at rest the stack's elongation is Tem V / (kp + kf); the primary does not move
    assert dc[1, 0] == pytest.approx(axis.tem / axis.ka, rel=1e-9)
    assert abs(dc[0, 0]) < 1e-15
    # a static force on the primary is carried by k1 alone
    assert dc[0, 1] == pytest.approx(1 / axis.primary_stiffness, rel=1e-9)
    for cfg in ("primary", "passive", "active"):
        assert np.all(np.real(control.poles(axis.statespace(cfg))) < 0)


def test_two_mode_primary_is_a_sum_of_modes(axis):
    """Modes at the mounting point add their compliances; a second mode far stiffer than
    the first changes nothing, and the device's mass lowers both modes."""
    m1, k1 = axis.primary_mass, axis.primary_stiffness
    two = axis.with_primary(m1, k1, 0.02, extra_modes=((2.0, 3e6, 0.02),))
    for cfg in ("primary", "passive", "active"):
        sys = two.statespace(cfg)
        assert np.all(np.real(control.poles(sys)) < 0)
        assert sys.dcgain()[0, 1] == pytest.approx(1 / k1 + 1 / 3e6, rel=1e-9)
    # the primary's resonances are the two modes' own
    fn = sorted(abs(p.imag) / (2 * np.pi) for p in control.poles(two.statespace("primary")))
    expect = sorted([math.sqrt(k1 / m1) / (2 * np.pi), math.sqrt(3e6 / 2.0) / (2 * np.pi)])
    np.testing.assert_allclose(fn[::2], expect, rtol=1e-3)
    # mounted, each structural mode carries part of the moving mass: both go down
    mounted = sorted(abs(p.imag) / (2 * np.pi) for p in control.poles(two.statespace("passive"))
                     if abs(p.imag) / (2 * np.pi) < 1000)[::2]
    assert mounted[0] < expect[0] and mounted[1] < expect[1]
    rigid = axis.with_primary(m1, k1, extra_modes=((1.0, 1e15, 0.02),))
    f = [50.0, 80.0, 300.0, 1400.0]
    for cfg in ("primary", "passive"):
        np.testing.assert_allclose(rigid.force_response(f, cfg), axis.force_response(f, cfg),
                                   rtol=1e-6)
    with pytest.raises(InputError, match="extra mode mass"):
        axis.with_primary(m1, k1, extra_modes=((0.0, 1e6, 0.02),))


def test_primary_calibration_predicts_the_passive_rows_it_did_not_fit(axis):
    """Two cascade tests fix the primary's mass and stiffness; every other passive figure
    the thesis publishes (tests 4-6: 80-300 Hz) is a prediction, within half the thesis's
    0.1 um reading step."""
    others = [r for r in passive_rows() if r[0] not in CALIBRATION_TESTS]
    assert len(others) >= 5
    for _test, f, prim, pas in others:
        assert prim * passive_ratio(axis, [f])[0] == pytest.approx(pas, abs=0.05)


def test_force_for_amplitude_inverts_the_response(axis):
    f = axis.force_for_amplitude(200.0, 7.3e-6)
    assert abs(axis.force_response([200.0], "primary")[0]) * f == pytest.approx(7.3e-6)


def test_sampled_mass_term_diverges_and_the_analog_one_is_stable(axis):
    """The ARA's -h a term: through one sample it is an unstable loop (h/Ma ~ 6.8) that
    only the amplifier's voltage range bounds, with no disturbance at all."""
    from mechacell.control.ara import ActiveResonator
    from mechacell.control.blocks import FIR
    from mechacell.sim.engine import simulate

    ara = ActiveResonator(axis.absorber_mass, axis.ca, axis.ka, 500.0)
    assert ara.h / axis.absorber_mass > 6
    k = axis.amplifier.gain
    g = ControllerGraph(2, dt=1e-4)
    f = g.add(FIR([-ara.h]), g.measurement(0))
    u = g.add(Linear(np.array([[1 / (axis.tem * k)]]), bias=[5.0]), f)
    g.set_outputs([u])
    plant = axis.plant("active", hysteresis=False, creep=False, accel_noise=0.0)
    res = simulate(plant, g, 0.05, disturbances=np.zeros((2000, 2)))
    v = res.amplifier[-100:, 0]
    assert np.ptp(v) > 0.9 * (axis.voltage_max - axis.voltage_min)   # bang-bang at 5 kHz
    assert any(ev.kind == "amplifier_output_range" and ev.fraction > 0.3
               for ev in res.events)
    analog = axis.statespace("active", analog_acceleration_gain=-ara.h / axis.tem)
    assert np.all(np.real(control.poles(analog)) < 0)
    # on a clamped primary the analog path moves the absorber resonance to the tuned
    # 500 Hz (Ma -> Ma + h)
    clamped = axis.with_primary(1e6, 1e15).statespace(
        "active", analog_acceleration_gain=-ara.h / axis.tem)
    w = 2 * np.pi * np.linspace(300, 800, 501)
    mag = np.abs(control.frequency_response(clamped[1, 0], w).complex.ravel())
    assert w[np.argmax(mag)] / (2 * math.pi) == pytest.approx(500.0, rel=0.03)


def test_bad_configuration(axis):
    with pytest.raises(InputError, match="configuration"):
        axis.statespace("flying")


def test_two_axis_platform_coupling(axis):
    from dataclasses import replace

    from mechacell.devices.spindle import OUTPUTS, SpindlePlatform

    free = replace(axis, coupling_ratio=0.0)
    plat = SpindlePlatform(free, free)
    assert np.all(plat.cross_talk([80.0, 300.0]) < 1e-12)
    # uncoupled, each axis is the single-axis model
    w = 2 * np.pi * np.array([80.0, 300.0])
    two = control.frequency_response(plat.statespace()[OUTPUTS.index("x1"), 1], w)
    one = control.frequency_response(free.statespace()[OUTPUTS.index("x1"), 1], w)
    np.testing.assert_allclose(two.complex.ravel(), one.complex.ravel(), rtol=1e-9)
    # the leak grows with the ratio (first order for small ratios)
    a, b = (SpindlePlatform(replace(axis, coupling_ratio=r), replace(axis, coupling_ratio=r))
            .cross_talk([300.0])[0] for r in (0.001, 0.002))
    assert b / a == pytest.approx(2.0, rel=0.02)
