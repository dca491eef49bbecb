import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mechacell.control import PID, ControllerGraph, LTIBlock, PIDParams
from mechacell.errors import InputError
from mechacell.piezo.amplifier import Amplifier
from mechacell.piezo.hysteresis import BoucWen
from mechacell.sim import (
    DEFAULT_SUBSTEPS,
    ActuatorChannel,
    Monitor,
    Plant,
    Quantizer,
    Sensor,
    SimulationDiverged,
    simulate,
    simulate_batch,
)
from mechacell.sim.analysis import sine_amplitudes
from mechacell.sim.disturbances import Sines

FS = 10_000.0
H = 1 / FS
M, C, K = 1.0, 60.0, 4e6  # a mass-spring, 318 Hz


def mass_spring(outputs=("x",)):
    a = [[0, 1], [-K / M, -C / M]]
    b = [[0, 0], [1 / M, 1 / M]]
    return control.ss(a, b, [[1, 0]], [[0, 0]], inputs=["f_act", "f_dist"], outputs=outputs,
                      states=["x", "v"])


def pi_graph(kp=2e6, ti=5e-3, td=2e-4, n=10.0, **kw):
    g = ControllerGraph(1, 1, H)
    u = g.add(PID(PIDParams(kp=kp, ti=ti, td=td, n=n, **kw)), g.reference(0),
              g.measurement(0))
    g.set_outputs([u])
    return g


def simple_plant(**sensor):
    return Plant(mass_spring(), [ActuatorChannel(dac=None, name="act")],
                 [Sensor(0, **sensor)])


def test_closed_loop_amplitudes_equal_python_control():
    freq = 125.0
    dur = 0.4
    plant = simple_plant()
    # a disturbance held over each controller period: then the sampled loop is exactly
    # the ZOH-discretised loop python-control builds
    dist = lambda t: np.sin(2 * np.pi * freq * np.floor(t * FS + 1e-9) / FS)  # noqa: E731
    res = simulate(plant, pi_graph(), dur, disturbances=dist, substeps=4)
    amp = sine_amplitudes(res.t, res.output("x"), [freq], t_start=0.2)[0]

    pd = control.sample_system(mass_spring(), H, "zoh")
    z = np.exp(2j * np.pi * freq * H)
    kp, ti, td, n = 2e6, 5e-3, 2e-4, 10.0
    ad = td / (td + n * H)
    # the PID as the kernel discretises it: forward-difference integral, backward-
    # difference filtered derivative on -y (c = 0)
    c_z = kp + kp * H / (ti * (z - 1)) + kp * n * ad * (1 - 1 / z) / (1 - ad / z)
    ref_amp = abs(pd[0, 1](z) / (1 + pd[0, 0](z) * c_z))
    assert amp == pytest.approx(ref_amp, rel=5e-3)


def test_continuous_disturbance_converges_with_substeps():
    freq = 125.0
    dist = lambda t: np.sin(2 * np.pi * freq * t)  # noqa: E731
    amps = [sine_amplitudes(*(lambda r: (r.t, r.output("x")))(
        simulate(simple_plant(), pi_graph(), 0.4, disturbances=dist, substeps=m)),
        [freq], t_start=0.2)[0] for m in (1, 2, 8, 32)]
    diffs = np.abs(np.diff(amps))
    assert diffs[0] > diffs[1] > diffs[2]


def test_second_order_step_is_analytic():
    g = ControllerGraph(1, 0, H)
    zero = g.add(LTIBlock(control.ss([], [], [], [[0.0]])), g.measurement(0))
    g.set_outputs([zero])
    f0 = 3.0
    res = simulate(simple_plant(), g, 0.05, disturbances=lambda t: np.full_like(t, f0))
    wn = math.sqrt(K / M)
    zeta = C / (2 * math.sqrt(K * M))
    wd = wn * math.sqrt(1 - zeta**2)
    t = res.t
    x = f0 / K * (1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(
        1 - zeta**2) * np.sin(wd * t)))
    np.testing.assert_allclose(res.output("x"), x, atol=1e-9 * f0 / K)


def nonlinear_plant():
    amp = Amplifier(gain=15.0, offset=0.0, v_min=-30.0, v_max=150.0, peak_current=0.06,
                    output_resistance=4.42)
    bw = BoucWen(1.0, -0.2, 0.016, -0.0107, 1.0, delta=-2.67e-4, tau=1e-4)
    tem = 13.33
    a = [[0, 1], [-K / M, -C / M]]
    b = [[0, 0], [tem / M, 1 / M]]
    sys = control.ss(a, b, [[1, 0]], [[0, 0]], inputs=["v", "f"], outputs=["x"],
                     states=["x", "v"])
    return Plant(sys, [ActuatorChannel(amp, c_load=14.4e-6, hysteresis=bw, name="pea")],
                 [Sensor(0, gain=1e5, resolution=0.3e-6, adc=Quantizer(12))],
                 [Monitor(0, -5e-6, 5e-6, "x")])


def nonlinear_graph():
    g = ControllerGraph(1, 1, H)
    u = g.add(PID(PIDParams(kp=2e5, ti=2e-3, u_min=-10.0, u_max=10.0)), g.reference(0),
              g.measurement(0))
    g.set_outputs([u])
    return g


def test_default_substep_is_converged():
    dist = lambda t: 400.0 * np.sin(2 * np.pi * 180.0 * t)  # noqa: E731
    amps = {}
    for m in (1, 2, DEFAULT_SUBSTEPS, 16):
        r = simulate(nonlinear_plant(), nonlinear_graph(), 0.3, disturbances=dist, substeps=m)
        amps[m] = sine_amplitudes(r.t, r.output("x"), [180.0], t_start=0.15)[0]
    ref = amps[16]
    assert abs(amps[DEFAULT_SUBSTEPS] - ref) < 2e-3 * ref
    assert abs(amps[1] - ref) > abs(amps[DEFAULT_SUBSTEPS] - ref)


def test_limit_events_are_reported():
    dist = lambda t: 2e4 * np.sin(2 * np.pi * 180.0 * t)  # noqa: E731
    r = simulate(nonlinear_plant(), nonlinear_graph(), 0.1, disturbances=dist)
    kinds = {e.kind for e in r.events}
    assert {"amplifier_current_limit", "limit_exceeded", "controller_saturation"} <= kinds
    ev = r.events_of("limit_exceeded")[0]
    assert ev.channel == "x" and 0 <= ev.first_time_s <= ev.last_time_s <= 0.1


def test_sensor_quantisation_and_seeded_noise():
    plant = simple_plant(resolution=0.3e-6, noise_std=0.1e-6)
    kw = dict(disturbances=lambda t: 20.0 * np.sin(2 * np.pi * 50 * t))
    a = simulate(plant, pi_graph(), 0.05, seed=3, **kw)
    b = simulate(plant, pi_graph(), 0.05, seed=3, **kw)
    c = simulate(plant, pi_graph(), 0.05, seed=4, **kw)
    np.testing.assert_array_equal(a.measurements, b.measurements)
    assert not np.array_equal(a.measurements, c.measurements)
    steps = a.measurements[:, 0] / 0.3e-6
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-6)


def test_batch_equals_sequential():
    jobs = [dict(plant=simple_plant(), controller=pi_graph(), duration=0.05,
                 disturbances=Sines((f,), (1.0,)))
            for f in (50.0, 100.0, 200.0)]
    seq = [simulate(**j) for j in jobs]
    par = simulate_batch(jobs, workers=2)
    for s, p in zip(seq, par, strict=True):
        np.testing.assert_array_equal(s.outputs, p.outputs)


def test_computation_delay_shifts_the_command():
    g = pi_graph()
    r0 = simulate(simple_plant(), g, 0.01, references=lambda t: np.full((t.size, 1), 1e-6))
    r1 = simulate(simple_plant(), g, 0.01, references=lambda t: np.full((t.size, 1), 1e-6),
                  delay=True)
    assert r1.dac[0, 0] == 0.0 and r0.dac[0, 0] != 0.0


def test_bad_input():
    with pytest.raises(InputError, match="substeps"):
        simulate(simple_plant(), pi_graph(), 0.01, substeps=2.5)
    with pytest.raises(InputError, match="non-finite"):
        Plant(control.ss([[np.nan]], [[1.0]], [[1.0]], [[0.0]]), [ActuatorChannel()],
              [Sensor(0)])
    with pytest.raises(InputError, match="c_load"):
        ActuatorChannel(Amplifier(1.0, 0.0, -1.0, 1.0, 1.0))
    with pytest.raises(InputError, match="disturbances"):
        simulate(simple_plant(), pi_graph(), 0.01, disturbances=lambda t: np.full_like(
            t, np.nan))
    with pytest.raises(InputError, match="fs"):
        simulate(simple_plant(), pi_graph(), 0.01, fs=-1.0)


def test_unstable_loop_raises_with_time_and_state():
    # positive feedback through a huge gain
    with pytest.raises(SimulationDiverged, match=r"t = .* state '(x|v)'"):
        simulate(simple_plant(), pi_graph(kp=-5e7), 0.5,
                 references=lambda t: np.full((t.size, 1), 1e-6))


def test_accelerometer_output_is_the_state_derivative():
    from mechacell.sim import with_acceleration_outputs

    sys = with_acceleration_outputs(mass_spring(), ["v"], ["acc"])
    plant = Plant(sys, [ActuatorChannel(dac=None)], [Sensor(0)])
    g = ControllerGraph(1, 0, H)
    zero = g.add(LTIBlock(control.ss([], [], [], [[0.0]])), g.measurement(0))
    g.set_outputs([zero])
    freq = 100.0
    res = simulate(plant, g, 0.3, disturbances=Sines((freq,), (10.0,)), substeps=16)
    x_amp = res.amplitudes("x", [freq], t_start=0.15)[0]
    a_amp = res.amplitudes("acc", [freq], t_start=0.15)[0]
    assert a_amp == pytest.approx((2 * np.pi * freq) ** 2 * x_amp, rel=1e-3)


def test_lifted_update_is_the_substep_recursion():
    # a 3-state, 2-input, 2-output plant with direct feed-through
    rng = np.random.default_rng(3)
    a = np.array([[0, 1, 0], [-K / M, -C / M, 1e3], [0, 0, -2e3]])
    sys = control.ss(a, rng.standard_normal((3, 2)), rng.standard_normal((2, 3)),
                     rng.standard_normal((2, 2)))
    plant = Plant(sys, [ActuatorChannel(dac=None)], [Sensor(1)])
    h, m, rows = 2.5e-5, 3, [1]
    phi, gam = plant.discretise(h)
    x = rng.standard_normal(3)
    us = rng.standard_normal((m, 2))
    lift = plant.lifted(h, m, rows)
    got = lift @ np.concatenate([x, us.ravel()])
    ys = []
    for u in us:
        x = phi @ x + gam @ u
        ys.append(sys.C @ x + sys.D @ u)
    np.testing.assert_allclose(got[:3], x, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(got[3:5], ys[-1], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(got[5:], [ys[0][1], ys[1][1]], rtol=1e-12, atol=1e-12)
    assert lift.shape == (3 + 2 + (m - 1) * len(rows), 3 + m * 2)


def test_sensor_band_limit_is_exact_at_any_substep():
    """The first-order band limit is a state of the plant, discretised with it: the
    measured sine has the filter's analytic gain and phase whatever the sub-step, and a
    step response between samples is not lost."""
    freq, bw = 300.0, 1000.0
    # the actuator force held over each sample (a DAC), so every sub-step sees one input
    g = ControllerGraph(1, 1, H)
    u = g.add(LTIBlock(control.ss([], [], [], [[1.0]])), g.reference(0))
    g.set_outputs([u])
    n = int(0.3 * FS)
    force = 1e3 * np.sin(2 * np.pi * freq * np.arange(n) / FS)
    meas = []
    for sub in (1, 4, 16):
        res = simulate(simple_plant(bandwidth_hz=bw), g, 0.3, references=force[:, None],
                       substeps=sub)
        meas.append(res.measurements[:, 0])
        x = res.output("x")
    np.testing.assert_allclose(meas[0], meas[2], rtol=0, atol=1e-12 * np.max(np.abs(meas[2])))
    np.testing.assert_allclose(meas[1], meas[2], rtol=0, atol=1e-12 * np.max(np.abs(meas[2])))
    t = res.t
    win = t > 0.15
    lp = 1 / (1 + 1j * freq / bw)
    ax_, ay_ = (np.linalg.lstsq(np.column_stack([np.sin(2 * np.pi * freq * t[win]),
                                                 np.cos(2 * np.pi * freq * t[win])]),
                                s[win], rcond=None)[0] for s in (x, meas[2]))
    ratio = complex(ay_[0], ay_[1]) / complex(ax_[0], ax_[1])
    # a sin + b cos has the phasor b - j a = (a + j b) / j: ratios of a + j b are phasor ratios
    assert abs(ratio) == pytest.approx(abs(lp), rel=1e-4)
    assert np.angle(ratio) == pytest.approx(np.angle(lp), abs=1e-4)
    assert res.output_names == ["x"] and res.outputs.shape == (n, 1)


@settings(max_examples=30, deadline=None)
@given(k=st.floats(1e2, 1e8), c=st.floats(0.1, 1e3), bw=st.floats(10.0, 2e4),
       f=st.floats(1.0, 4e3))
def test_sensor_state_is_the_first_order_filter(k, c, bw, f):
    """A band-limited sensor as a plant state reads the output through exactly
    ``1 / (1 + j f / bw)`` at every frequency, and the structure's outputs are untouched."""
    sys = control.ss([[0, 1], [-k, -c]], [[0, 0], [1, 1]], [[1, 0]], [[0, 0]])
    plant = Plant(sys, [ActuatorChannel(dac=None)], [Sensor(0, bandwidth_hz=bw, name="s")])
    aug = plant.with_sensor_states()
    assert aug.sensors[0].bandwidth_hz is None and aug.sensors[0].output == 1
    w = 2 * np.pi * f
    h = control.frequency_response(aug.system, [w], squeeze=False).complex[:, 0, 0]
    h0 = control.frequency_response(sys, [w], squeeze=False).complex[0, 0, 0]
    assert h[0] == pytest.approx(h0, rel=1e-9)
    assert h[1] == pytest.approx(h0 / (1 + 1j * f / bw), rel=1e-9)


@pytest.mark.parametrize("form", ["polynomial and lag", "generalized"])
def test_pi_hysteresis_in_the_chain_is_the_offline_model(form):
    """A Prandtl-Ishlinskii voltage modifier in the compiled chain gives, sub-step by
    sub-step, what the model gives offline on the held DAC commands: the asymmetric and
    rate forms, and the generalized plays on their envelopes."""
    from mechacell.control.blocks import Linear
    from mechacell.piezo.prandtl_ishlinskii import Envelope, PIHysteresis

    r, w = [0.0, 5.0, 10.0, 20.0], [0.6, 0.2, 0.1, 0.1]
    if form == "generalized":
        pi = PIHysteresis(r, w, envelope=Envelope(50.0, 50.0, 1.2, 0.1, 1.1, 0.8, -0.1, 0.05))
    else:
        pi = PIHysteresis(r, w, c2=1e-4, vc=50.0, tau=2e-4)
    plant = Plant(mass_spring(), [ActuatorChannel(dac=None, hysteresis=pi, name="act")],
                  [Sensor(0)])
    g = ControllerGraph(1, 1, H)
    g.set_outputs([g.add(Linear([[1.0]]), g.reference(0))])
    res = simulate(plant, g, 0.1,
                   references=lambda t: (50 + 40 * np.sin(2 * np.pi * 30 * t))[:, None])
    m = DEFAULT_SUBSTEPS
    held = np.repeat(res.dac[:, 0], m)
    y, _ = pi.run(held, H / m, state=pi.initial_state(0.0))
    np.testing.assert_allclose(res.stack[1:, 0], y[m - 1:-1:m], rtol=1e-12, atol=1e-12)
    assert np.ptp(res.stack[:, 0]) > 50          # it moved: not a trivial pass


def _rc_load(r0, cap):
    """A capacitor charged through R0 from the chain's output: the stage holds R0 (as
    the piezo stages' charge states do); outputs the capacitor's voltage and the
    current."""
    a = [[-1 / (r0 * cap)]]
    b = [[1 / r0, 0.0]]
    return control.ss(a, b, [[1 / cap], [-1 / (r0 * cap)]], [[0.0, 0.0], [1 / r0, 0.0]],
                      inputs=["v_src", "f_dist"], outputs=["v_c", "i"], states=["q"])


@pytest.mark.parametrize("step_v", [0.2, 0.5, 20.0])
def test_current_limit_with_r0_in_the_plant(step_v):
    """A source behind R0 into a capacitor, R0 in the plant: a command step below
    R0 x I_peak charges it as the plain RC (to the bit, no event); above it the current
    the plant carries stays at the peak (within the sub-step's averaging) and the charge
    slews at I_peak / C until the error falls below R0 x I_peak, then settles as the RC;
    the limit is flagged exactly when the step exceeds R0 x I_peak."""
    r0, cap, ipk = 4.4, 7.2e-6, 0.06          # R0 x I_peak = 0.264 V
    amp = Amplifier(1.0, 0.0, -200.0, 200.0, ipk, r0)
    g = ControllerGraph(1, 1, H)
    g.set_outputs([g.reference(0)])
    refs = np.full((200, 1), step_v)
    refs[:20] = 0.0

    def run(channel):
        return simulate(Plant(_rc_load(r0, cap), [channel], [Sensor(0)]), g, 0.02,
                        references=refs, substeps=16)

    limited = run(ActuatorChannel(amplifier=amp, c_load=cap, dac=None, r0_in_plant=True))
    plain = run(ActuatorChannel(dac=None))
    i = limited.output("i")
    flagged = any(e.kind == "amplifier_current_limit" for e in limited.events)
    assert flagged == (step_v > r0 * ipk)
    if not flagged:
        assert np.array_equal(limited.outputs, plain.outputs)
        return
    assert np.max(np.abs(i)) <= 1.05 * ipk
    # the slew: from the step until within R0 x I_peak of the target, I_peak / C
    slew_s = (step_v - r0 * ipk) * cap / ipk
    v_c = limited.output("v_c")
    k = 20 + int(0.5 * slew_s * FS)
    if 0.5 * slew_s > 2 * H:
        assert v_c[k] == pytest.approx(ipk / cap * (k - 20) * H, rel=0.05)
    assert v_c[-1] == pytest.approx(step_v, abs=1e-6)


def test_events_between_are_the_windows_samples():
    """The events of a window are made from its samples alone: a limit hit only before
    it is not in it, and the fractions are of the window's samples."""
    amp = Amplifier(1.0, 0.0, -200.0, 200.0, 0.06, 4.4)
    g = ControllerGraph(1, 1, H)
    g.set_outputs([g.reference(0)])
    refs = np.zeros((400, 1))
    refs[10:] = 20.0                      # a step at 1 ms, current-limited for 2.3 ms
    run = simulate(Plant(_rc_load(4.4, 7.2e-6), [ActuatorChannel(
        amplifier=amp, c_load=7.2e-6, dac=None, r0_in_plant=True)], [Sensor(0)]), g, 0.04,
        references=refs)
    whole = run.events_of("amplifier_current_limit")
    assert len(whole) == 1 and whole[0].first_time_s == pytest.approx(1e-3)
    assert run.events_between(0.0, 0.04) == run.events
    assert run.events_between(0.01, 0.04) == []
    early = run.events_between(0.0, 0.01)
    assert early[0].samples == whole[0].samples
    assert early[0].fraction == pytest.approx(whole[0].samples / 100)
