import numpy as np
import pytest

from mechacell.errors import InputError
from mechacell.piezo.catalog import load_actuator
from mechacell.piezo.creep import CreepLags, LogCreep, fit_creep_lags, fit_log_creep


def test_log_law_is_eq8():
    law = LogCreep(gamma=0.02, t0=0.1)
    t = np.array([0.1, 1.0, 10.0, 100.0])
    # one decade adds gamma * y0
    np.testing.assert_allclose(law.step_response(t, 10.0), 10.0 * (1 + 0.02 * np.arange(4)))
    assert law.drift(16.0, 10.0) == pytest.approx(10.0 * 0.02 * np.log10(160.0))


def test_fit_log_creep_recovers_parameters():
    law = LogCreep(gamma=0.015, t0=0.1)
    t = np.linspace(0.1, 20, 500)
    rng = np.random.default_rng(3)
    y = law.step_response(t, 30e-6) + 2e-9 * rng.standard_normal(t.size)
    fitted, y0 = fit_log_creep(t, y, 0.1)
    assert fitted.gamma == pytest.approx(0.015, rel=0.02)
    assert y0 == pytest.approx(30e-6, rel=1e-3)


def test_lags_fit_a_measured_step():
    true = CreepLags(1.0, (0.02, 0.03), (0.5, 8.0))
    t = np.linspace(0, 40, 800)
    model, rmse = fit_creep_lags(t, true.step_response(t), n_lags=2)
    assert rmse < 1e-6
    np.testing.assert_allclose(sorted(model.taus), (0.5, 8.0), rtol=1e-3)
    assert model.static_gain == pytest.approx(1.05, rel=1e-4)


def test_lags_follow_the_log_law_and_the_thesis_drift():
    act = load_actuator("pst150")
    lags = act.creep_lags(t_end=100.0)
    t = np.geomspace(act.creep.t0, 100.0, 200)
    ref = act.creep.step_response(t)
    approx = lags.step_response(t) / lags.step_response(act.creep.t0)
    assert np.max(np.abs(approx - ref)) < 2e-3
    # the catalog law gives the thesis's ~1 µm drift in 16 s after a full 0-150 V step
    step = act.free_displacement(np.array([0.0, 150.0]), 1e-3)[-1]
    assert act.creep.drift(16.0, step) == pytest.approx(1e-6, rel=0.15)


def test_lags_run_matches_step_response_and_statespace():
    import control

    lags = CreepLags(1.0, (0.02, 0.03), (0.05, 0.5))
    dt = 1e-3
    u = np.ones(3000)
    y, _ = lags.run(u, dt)
    t = dt * np.arange(1, 3001)
    np.testing.assert_allclose(y, lags.step_response(t), atol=1e-12)
    assert control.dcgain(lags.statespace()) == pytest.approx(lags.static_gain)


def test_bad_creep_input():
    with pytest.raises(InputError, match="t0"):
        LogCreep(0.01, 0.0)
    with pytest.raises(InputError, match="strictly"):
        fit_creep_lags([0, 1, 1, 2, 3], [1, 1, 1, 1, 1])
    with pytest.raises(InputError, match="non-finite"):
        fit_log_creep([0.1, 1, 2, np.nan], [1, 1, 1, 1], 0.1)
