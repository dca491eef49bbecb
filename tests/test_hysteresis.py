import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mechacell.errors import InputError
from mechacell.piezo.catalog import load_actuator
from mechacell.piezo.hysteresis import BoucWen
from mechacell.piezo.loops import loop_metrics, steady_loop

PIEZO = BoucWen(k1=1.0, alpha=-0.2, beta=0.016, gamma=-0.0107, n=1.0)


def sine(freq, amp=75.0, offset=75.0, cycles=8, per_cycle=400):
    dt = 1.0 / (freq * per_cycle)
    t = np.arange(cycles * per_cycle + 1) * dt
    return t, offset + amp * np.sin(2 * np.pi * freq * t - np.pi / 2), dt


def test_loop_closes_after_transient():
    _, v, dt = sine(50.0)
    y, _ = PIEZO.run(v, dt)
    cycle = 400
    # the same phase in the last two cycles gives the same output
    assert np.max(np.abs(y[-cycle - 1:] - y[-2 * cycle - 1:-cycle])) < 1e-9 * np.ptp(y)
    # and the loop is a loop: the branches are apart
    assert loop_metrics({"v": v[-cycle - 1:], "x": y[-cycle - 1:]})["max_gap_um"] > 0


def test_piezo_loop_is_counterclockwise():
    _, v, dt = sine(10.0)
    y, _ = PIEZO.run(v, dt)
    last = slice(-401, None)
    vv, yy = v[last], y[last]
    # at mid-voltage the rising branch (quarter cycle) lies below the falling one
    assert yy[100] < yy[300]
    assert vv[100] == pytest.approx(vv[300])


@settings(max_examples=40, deadline=None)
@given(alpha=st.floats(0.05, 1.0), beta=st.floats(0.005, 0.2), ratio=st.floats(-0.9, 0.9),
       n=st.floats(0.5, 2.5), sign=st.sampled_from([-1.0, 1.0]), seed=st.integers(0, 10_000))
def test_h_stays_within_analytic_bound(alpha, beta, ratio, n, sign, seed):
    bw = BoucWen(k1=0.0, alpha=sign * alpha, beta=beta, gamma=sign * ratio * beta, n=n)
    rng = np.random.default_rng(seed)
    v = np.cumsum(rng.normal(0, 3.0, 3000)).clip(-150, 150)  # random walk, many reversals
    h, _ = bw.run(v, 1e-4)
    assert np.max(np.abs(h)) <= bw.h_bound(v.min(), v.max()) * (1 + 1e-6)


def test_delta_makes_loop_asymmetric():
    def asymmetry(bw):
        _, v, dt = sine(10.0, amp=60.0, offset=0.0)
        y, _ = bw.run(v, dt)
        yy = y[-401:]
        # sample i of the rising branch sits at -v of sample i of the falling one, so
        # point symmetry about the origin means up + down = 0
        up, down = yy[:201], yy[200:]
        return np.max(np.abs(up + down)) / np.ptp(yy)

    sym = asymmetry(PIEZO)
    asym = asymmetry(BoucWen(1.0, -0.2, 0.016, -0.0107, 1.0, delta=-8e-4))
    assert sym < 1e-6
    assert asym > 1e-2


def test_rate_independent_without_tau_and_stroke_loss_with_tau():
    act = load_actuator("pst150")
    from dataclasses import replace

    flat = replace(act, hysteresis=replace(act.hysteresis, tau=0.0))
    s_flat = [loop_metrics(steady_loop(flat, 75, f))["stroke_um"] for f in (1, 100, 500)]
    assert np.ptp(s_flat) < 1e-9
    m = [loop_metrics(steady_loop(act, 75, f)) for f in (1, 100, 200, 500)]
    strokes = [x["stroke_um"] for x in m]
    gaps = [x["max_gap_um"] for x in m]
    # the thesis: more loss of stroke (and a wider loop) as frequency rises
    assert all(a > b for a, b in zip(strokes, strokes[1:], strict=False))
    assert all(a < b for a, b in zip(gaps, gaps[1:], strict=False))


def test_state_carries_across_calls():
    bw = BoucWen(1.0, -0.2, 0.016, -0.0107, 1.3, delta=-2e-4, tau=1e-4)
    _, v, dt = sine(80.0)
    y_all, s_all = bw.run(v, dt)
    y1, s1 = bw.run(v[:777], dt)
    y2, s2 = bw.run(v[777:], dt, s1)
    np.testing.assert_allclose(np.concatenate([y1, y2]), y_all, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s2, s_all)


def test_discrete_h_converges_to_ode():
    # RK4 in the input variable: halving the step changes little and errors shrink fast
    bw = BoucWen(0.0, -0.2, 0.016, -0.0107, 1.0)
    ref = None
    errs = []
    for per_cycle in (800, 100, 50, 25):
        t, v, dt = sine(10.0, cycles=2, per_cycle=per_cycle)
        h, _ = bw.run(v, dt)
        if ref is None:
            ref = (t, h)
            continue
        errs.append(np.max(np.abs(np.interp(t, *ref) - h)))
    assert errs[0] < 1e-2 and errs[0] < errs[1] < errs[2]


@pytest.mark.parametrize("tau", [0.0, 1e-4])
def test_inverse_compensates(tau):
    bw = BoucWen(1.0, -0.2, 0.016, -0.0107, 1.0, delta=-2.67e-4, tau=tau)
    t, _, dt = sine(100.0, cycles=4)
    target = 70 + 60 * np.sin(2 * np.pi * 100 * t - np.pi / 2)
    v, _ = bw.inverse(target, dt)
    y, _ = bw.run(v, dt, bw.initial_state(v[0]))
    np.testing.assert_allclose(y, target, atol=1e-6)
    # without the compensator the same voltages miss the target by the hysteresis
    y_raw, _ = bw.run(target, dt)
    assert np.max(np.abs(y_raw - target)) > 1.0


def test_bad_input():
    with pytest.raises(InputError, match="non-finite"):
        PIEZO.run([0.0, np.nan, 1.0], 1e-4)
    with pytest.raises(InputError, match="dt"):
        PIEZO.run([0.0, 1.0], 0.0)
    with pytest.raises(InputError, match="n"):
        BoucWen(1.0, 0.2, 0.01, 0.0, n=-1.0)
    with pytest.raises(InputError, match="tau"):
        BoucWen(1.0, 0.2, 0.01, 0.0, tau=-1e-3)
    with pytest.raises(InputError, match="alpha"):
        BoucWen(1.0, float("inf"), 0.01, 0.0)


def test_rescaling_is_exact():
    bw = BoucWen(1.0, -0.2, 0.016, -0.0107, 1.4, delta=-2.67e-4, tau=1e-4)
    _, v, dt = sine(30.0, cycles=3)
    y, _ = bw.run(v, dt)
    y_out, _ = bw.rescaled_output(1e-6).run(v, dt)
    np.testing.assert_allclose(y_out, y * 1e-6, rtol=1e-9, atol=1e-18)
    y_in, _ = bw.rescaled_input(150.0).run(v * 150.0, dt)
    np.testing.assert_allclose(y_in, y, rtol=1e-9, atol=1e-9)
