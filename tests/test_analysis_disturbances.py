import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mechacell.errors import InputError
from mechacell.sim.analysis import (
    bode,
    containment_pct,
    margins,
    overshoot,
    rms,
    settling_time,
    sine_amplitudes,
    spectrum,
)
from mechacell.sim.disturbances import Chatter, Milling, Mix, RampIn, Sines, WhiteNoise


def test_sine_fit_recovers_components_despite_offset_and_drift():
    t = np.arange(0, 0.2, 1e-4)
    y = 2.0 + 5 * t + 3.0 * np.sin(2 * np.pi * 500 * t + 0.3) + 1.2 * np.cos(2 * np.pi * 1000 * t)
    np.testing.assert_allclose(sine_amplitudes(t, y, [500, 1000]), [3.0, 1.2], rtol=1e-9)


def test_spectrum_peak():
    t = np.arange(0, 1.0, 1e-4)
    f, a = spectrum(t, 2.0 * np.sin(2 * np.pi * 250 * t))
    assert f[np.argmax(a)] == pytest.approx(250, abs=1.0)
    assert a.max() == pytest.approx(2.0, rel=0.02)


def test_containment_matches_thesis_definition():
    assert containment_pct(3.0, 1.2) == pytest.approx(60.0)
    assert containment_pct(1.8, 2.4) < 0
    with pytest.raises(InputError):
        containment_pct(0.0, 1.0)


def test_settling_and_overshoot_closed_forms():
    tau = 2e-3
    t = np.arange(0, 0.05, 1e-6)
    y = 1 - np.exp(-t / tau)
    assert settling_time(t, y, final=1.0, initial=0.0) == pytest.approx(tau * math.log(50),
                                                                        rel=1e-3)
    assert overshoot(t, y, final=1.0, initial=0.0) == 0.0
    zeta, wn = 0.3, 2 * np.pi * 100
    sys = control.tf([wn**2], [1, 2 * zeta * wn, wn**2])
    resp = control.step_response(sys, t)
    os_ = overshoot(resp.time, np.squeeze(resp.outputs), final=1.0, initial=0.0)
    assert os_ == pytest.approx(math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), rel=1e-3)


def test_rms_bode_margins():
    t = np.arange(0, 1, 1e-4)
    assert rms(np.sin(2 * np.pi * 10 * t)) == pytest.approx(1 / math.sqrt(2), rel=1e-3)
    mag, ph = bode(control.tf([1], [1e-3, 1]), [1 / (2 * np.pi * 1e-3)])
    assert mag[0] == pytest.approx(1 / math.sqrt(2), rel=1e-6)
    assert ph[0] == pytest.approx(-45.0, abs=1e-6)
    m = margins(control.tf([1], [1, 1, 0]))
    assert m["phase_margin_deg"] == pytest.approx(51.8, abs=0.1)


def test_ramp_in_envelope():
    env = RampIn(start=0.9, rise=0.2, stop=4.1)
    assert env(np.array([0.0, 0.9]))[1] == 0.0
    assert env(np.array([1.1, 2.0, 4.1]))[0] == pytest.approx(1.0)
    assert env(np.array([4.3, 5.0])).max() == 0.0
    burst = Sines((100.0,), (3000.0,)) * env
    assert np.abs(burst(np.linspace(0, 0.8, 100))).max() == 0.0


def test_milling_force_has_tooth_passing_harmonics():
    # (4 teeth in half immersion give a constant feed force; 3 do not)
    mill = Milling(rpm=6000, teeth=3, feed_per_tooth=0.1e-3, depth=2e-3)
    assert mill.tooth_passing_hz == pytest.approx(300.0)
    t = np.arange(0, 0.5, 1e-5)
    f, a = spectrum(t, mill(t))
    peaks = f[np.argsort(a)[-3:]]
    assert np.min(np.abs(peaks[:, None] - np.array([300.0, 600.0, 900.0])[None, :]),
                  axis=1).max() < 3.0
    # runout brings the spindle frequency (100 Hz) in
    run = Milling(rpm=6000, teeth=3, feed_per_tooth=0.1e-3, depth=2e-3, runout=20e-6)
    f, a = spectrum(t, run(t))
    assert a[np.argmin(np.abs(f - 100.0))] > 10 * a[np.argmin(np.abs(f - 130.0))]


def test_seeded_randomness_and_mix():
    t = np.linspace(0, 0.1, 1000)
    assert np.array_equal(WhiteNoise(1.0, seed=2)(t), WhiteNoise(1.0, seed=2)(t))
    c1, c2 = Chatter((737.0,), (5.0,), seed=1), Chatter((737.0,), (5.0,), seed=2)
    assert not np.allclose(c1(t), c2(t))
    mix = Mix((Sines((50.0,), (1.0,)), None, c1))(t)
    assert mix.shape == (1000, 3) and np.all(mix[:, 1] == 0)


def test_bad_disturbances():
    with pytest.raises(InputError):
        Sines((100.0, 200.0), (1.0,))
    with pytest.raises(InputError, match="disturbance frequency"):
        Sines((-5.0,), (1.0,))
    with pytest.raises(InputError, match="teeth"):
        Milling(rpm=1000, teeth=0, feed_per_tooth=1e-4, depth=1e-3)


def test_sine_fit_of_several_signals_at_once_equals_one_by_one():
    t = np.arange(4000) / 1e4
    y = np.column_stack([2 * np.sin(2 * np.pi * 100 * t) + 0.3, 0.5 * np.cos(2 * np.pi * 300 * t),
                         np.sin(2 * np.pi * 300 * t + 1) + 1e3 * t])
    both = sine_amplitudes(t, y, [100, 300], t_start=0.05)
    assert both.shape == (2, 3)
    for k in range(3):
        np.testing.assert_allclose(both[:, k], sine_amplitudes(t, y[:, k], [100, 300],
                                                               t_start=0.05), atol=1e-12)
    with pytest.raises(InputError, match=r"y \(N,\) or \(N, k\)"):
        sine_amplitudes(t, y[:-1], [100])


def test_mix_evaluates_a_shared_envelope_once():
    calls = []

    class Counted(RampIn):
        def __call__(self, t):
            calls.append(1)
            return super().__call__(t)

    env = Counted(0.01, 0.02)
    lines = (Sines((100.0,), (2.0,)) * env, Sines((100.0,), (2.0,)) * env,
             Sines((300.0,), (1.0,)) * env, None, lambda t: np.ones_like(t))
    t = np.linspace(0, 0.1, 1001)
    out = Mix(lines)(t)
    assert len(calls) == 1
    expect = [(line(t) if line is not None else np.zeros_like(t)) for line in lines]
    np.testing.assert_array_equal(out, np.column_stack(expect))


@settings(max_examples=60, deadline=None)
@given(start=st.floats(-1, 2), rise=st.floats(1e-3, 1), gap=st.floats(-1, 3))
def test_ramp_in_equals_its_closed_form(start, rise, gap):
    env = RampIn(start, rise, start + gap)
    t = np.linspace(-2, 6, 4001)
    up = np.clip((t - env.start) / rise, 0.0, 1.0)
    down = np.clip((env.stop + rise - t) / rise, 0.0, 1.0)
    closed = 0.25 * (1 - np.cos(np.pi * up)) * (1 - np.cos(np.pi * down))
    np.testing.assert_allclose(env(t), closed, atol=1e-12)


def test_sine_fit_of_close_frequencies_on_a_short_window():
    # 100 and 100.001 Hz over 0.1 s: nearly collinear columns (Gram condition 1.3e8), where
    # the normal equations would be off by 3e-8; the fit switches to the SVD solve
    t = np.arange(1000) / 1e4
    f2 = 100.001
    y = 2.0 * np.sin(2 * np.pi * 100 * t) + 0.5 * np.cos(2 * np.pi * f2 * t) + 0.3
    np.testing.assert_allclose(sine_amplitudes(t, y, [100, f2]), [2.0, 0.5], rtol=1e-9)
