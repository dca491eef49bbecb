import numpy as np
import pytest

from mechacell.errors import InputError
from mechacell.piezo.amplifier import Amplifier, LowPass, fit_lowpass
from mechacell.piezo.catalog import load_amplifier
from mechacell.report.piezo_demo import amplifier_sine_test


def test_svr150_slew_limited_triangle():
    # READING-NOTES: 100 Hz, 75 V sine into 14.4 µF -> slew-limited at I/C ~ 4.2 kV/s, a
    # triangle of ~10.4 V amplitude (fundamental ~8.4 V); largest clean sine ~6.6 V
    res = amplifier_sine_test("svr150-3", c_load=14.4e-6, freq=100.0, amplitude=75.0)
    assert res["slew_limit_v_per_s"] == pytest.approx(4167, rel=1e-3)
    assert res["output_amplitude_v"] == pytest.approx(10.4, rel=0.02)
    assert res["output_fundamental_v"] == pytest.approx(8 / np.pi**2 * 10.42, rel=0.02)
    assert res["max_undistorted_amplitude_v"] == pytest.approx(6.63, rel=0.01)
    assert res["current_limited_fraction"] > 0.9


def test_sine_below_the_limit_passes_undistorted():
    amp = load_amplifier("svr150-3")
    c = 14.4e-6
    a_max = float(amp.max_undistorted_amplitude(100.0, c))
    res = amplifier_sine_test("svr150-3", c_load=c, freq=100.0, amplitude=0.9 * a_max)
    assert res["output_fundamental_v"] == pytest.approx(0.9 * a_max, rel=0.01)
    assert res["current_limited_fraction"] == 0.0
    over = amplifier_sine_test("svr150-3", c_load=c, freq=100.0, amplitude=1.1 * a_max)
    assert over["current_limited_fraction"] > 0.0


def test_range_clipping_and_events():
    amp = Amplifier(gain=15.0, offset=0.0, v_min=-30.0, v_max=150.0, peak_current=10.0)
    res = amp.run(np.linspace(0, 12, 200), 1e-4, 1e-9)
    assert res.v_out.max() == pytest.approx(150.0)
    kinds = {e["kind"] for e in res.limit_events()}
    assert "amplifier_output_range" in kinds


def test_small_signal_corner_is_r0_c():
    amp = load_amplifier("svr150-3")
    assert amp.small_signal_cutoff(7.2e-6) == pytest.approx(5000.0, rel=0.01)
    # a small step settles with time constant R0*C, no current limit
    dt = 1e-6
    res = amp.run(np.full(400, 0.01), dt, 7.2e-6, v0=0.0)
    tau = amp.output_resistance * 7.2e-6
    t = dt * np.arange(1, 401)
    np.testing.assert_allclose(res.v_out, 0.15 * (1 - np.exp(-t / tau)), rtol=1e-9)


def test_fit_lowpass_recovers_cutoff():
    dt = 1e-4
    t = np.arange(0, 0.5, dt)
    expected = 20 * np.sin(2 * np.pi * 30 * t) + 8 * np.sin(2 * np.pi * 250 * t)
    measured = LowPass(180.0, 0.97).response(expected, dt)
    lp, rmse = fit_lowpass(expected, measured, dt, fit_gain=True)
    assert lp.cutoff_hz == pytest.approx(180.0, rel=1e-3)
    assert lp.gain == pytest.approx(0.97, rel=1e-4)
    assert rmse < 1e-3


def test_fit_lowpass_to_the_current_limit_gives_the_thesis_view():
    # what the thesis did: a low-pass fitted to expected vs measured voltage of the
    # loaded SVR150/3; the current limit makes a large command look like a low-pass
    amp = load_amplifier("svr150-3")
    dt = 1e-5
    t = np.arange(0, 0.2, dt)
    expected = 75 + 20 * np.sin(2 * np.pi * 60 * t)
    out = amp.run(expected / amp.gain, dt, 14.4e-6, v0=75.0).v_out
    lp, _ = fit_lowpass(expected - 75, out - 75, dt)
    assert 10.0 < lp.cutoff_hz < 200.0


def test_bad_amplifier():
    with pytest.raises(InputError, match="v_min < v_max"):
        Amplifier(15.0, 0.0, 150.0, -30.0, 0.06)
    with pytest.raises(InputError, match="peak_current"):
        Amplifier(15.0, 0.0, -30.0, 150.0, -0.06)
    with pytest.raises(InputError, match="load capacitance"):
        load_amplifier("svr150-3").run(np.zeros(5), 1e-4, 0.0)
