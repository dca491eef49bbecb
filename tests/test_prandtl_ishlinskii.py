"""Prandtl-Ishlinskii models, their exact inverses, and models judged on held-out data."""

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from mechacell.cli.main import app
from mechacell.io.measurements import loop_from_arrays, read_loop
from mechacell.piezo.model_choice import (
    MODELS,
    PI_MODELS,
    choose_model,
    fit_model,
    warmup_s,
)
from mechacell.piezo.prandtl_ishlinskii import (
    Envelope,
    PIModel,
    PrandtlIshlinskii,
    lag_input,
)

DATA = Path(__file__).parent.parent / "examples" / "data" / "hysteresis"
DT = 1e-3


def _truth(n=12, seed=0, span=100.0):
    rng = np.random.default_rng(seed)
    r = np.arange(n) * span / (2 * n)
    w = np.r_[0.2e-6, rng.uniform(0, 0.1e-6, n - 1)]
    return PrandtlIshlinskii(r, w, 1e-6)


def _input(seed=0, n=6000):
    """A sine whose amplitude wanders: minor loops inside major ones."""
    t = np.arange(n) * DT
    env = 0.6 + 0.4 * np.sin(2 * np.pi * 0.13 * t + seed)
    return t, 50 + 50 * env * np.sin(2 * np.pi * 1.0 * t)


@given(seed=st.integers(0, 10_000))
@settings(max_examples=25, deadline=None)
def test_inverse_is_exact(seed):
    pi = _truth(seed=seed)
    rng = np.random.default_rng(seed)
    v = np.cumsum(rng.normal(0, 2.0, 3000))          # any history, reversals everywhere
    x = pi.run(v)
    assert np.allclose(pi.inverse(x, v0=v[0]), v, atol=1e-9)


@pytest.mark.parametrize("kind", ["pi-asymmetric", "pi-rate"])
def test_family_inverses_are_exact(kind):
    t, v = _input()
    pi = _truth()
    m = PIModel(kind, pi, c2=2e-10 if kind == "pi-asymmetric" else 0.0,
                c3=-1e-13 if kind == "pi-asymmetric" else 0.0, vc=50.0,
                tau=0.01 if kind == "pi-rate" else 0.0, v_range=(0.0, 100.0))
    x = m.run(v, DT)
    back = m.inverse(x, DT)
    assert np.max(np.abs(back - v)[10:]) < 1e-6 * np.ptp(v)


#: a generalized truth inside the fit's search ranges: saturating, asymmetric branches
#: (the falling offset at 0, where the fit holds it)
TRUE_ENVELOPE = dict(b_rise=1.2, c_rise=0.1, a_fall=1.1, b_fall=0.8, c_fall=-0.1,
                     e_fall=0.0)


def _generalized_truth(v, seed=3):
    """A generalized PI on the thresholds its fit uses for the input ``v``."""
    span = float(np.ptp(v))
    base = _truth(n=20, seed=seed, span=span)
    env = Envelope(float(v.min() + span / 2), span / 2, **TRUE_ENVELOPE)
    return PrandtlIshlinskii(base.thresholds, base.weights, base.offset, envelope=env)


@given(seed=st.integers(0, 10_000))
@settings(max_examples=15, deadline=None)
def test_generalized_inverse_reaches_the_output(seed):
    """Along any history the inverse's voltage makes the generalized model give the
    asked displacement (where a play is dead between its envelopes the output is flat
    in the input, so the output, not the input, is what must come back)."""
    rng = np.random.default_rng(seed)
    v = np.clip(50 + np.cumsum(rng.normal(0, 2.0, 3000)), 0, 100)
    pi = _generalized_truth(np.r_[0.0, 100.0, v])
    m = PIModel("pi-generalized", pi, v_range=(0.0, 100.0))
    x = m.run(v, DT)
    back = m.inverse(x, DT)
    assert np.max(np.abs(m.run(back, DT) - x)) < 1e-9 * np.ptp(x)


def test_generalized_plays_saturate_and_keep_an_asymmetric_loop():
    """The envelopes bend the loop: the slope falls towards the ends of the range, and
    the falling branch is not the rising one turned about the centre."""
    t, v = _input()
    v = 50 + 50 * np.sin(2 * np.pi * t)
    pi = _generalized_truth(np.r_[0.0, 100.0])
    x = pi.run(v)
    classical = PrandtlIshlinskii(pi.thresholds, pi.weights, pi.offset).run(v)
    # on the rising branch, late enough that every play moves in both models: the slope
    # against the classical one's is the envelope's, smaller near the top than midway
    k_mid, k_top = 2000, 2200                         # v = 50 and 90, rising
    ratio = [(x[k + 1] - x[k]) / (classical[k + 1] - classical[k]) for k in (k_mid, k_top)]
    assert ratio[1] < 0.8 * ratio[0]
    assert np.ptp(x - classical) > 0.05 * np.ptp(classical)


def test_loops_close_and_rise_with_the_input():
    pi = _truth()
    t = np.arange(4000) * DT
    v = 50 + 50 * np.sin(2 * np.pi * t)
    x = pi.run(v)
    period = 1000
    assert np.allclose(x[period:2 * period], x[2 * period:3 * period], atol=1e-15)
    rising = np.diff(v[1000:1250]) > 0
    assert np.all(np.diff(x[1000:1250])[rising] > 0)
    assert np.ptp(x[1000:2000]) > 0.0
    # the loop has area: the same input gives two outputs
    up = x[1000 + 125]
    down = x[1000 + 375]
    assert v[1000 + 125] == pytest.approx(v[1000 + 375]) and up < down


@pytest.mark.parametrize("model", ["pi", "pi-generalized", "asymmetric"])
def test_synthetic_truth_is_recovered_to_the_noise_floor(model):
    """Each family's own model recovers it on held-out data, minor loops included."""
    t, v = _input(seed=1)
    if model == "pi":       # on the fit's own thresholds: the family can hold it exactly
        x = _truth(n=20, seed=3, span=float(np.ptp(v))).run(v)
    elif model == "pi-generalized":
        x = _generalized_truth(v).run(v)
    else:
        from mechacell.piezo import load_actuator

        x = load_actuator("pst150").free_displacement(v, DT)
    noise = 0.005 * np.ptp(x) / 100          # 0.005 % of the range
    rec = loop_from_arrays(t, v, x + np.random.default_rng(0).normal(0, noise, x.size))
    fit = fit_model(model, rec, n_starts=2)
    assert fit.val_rmse <= 1.5 * noise
    assert fit.fit_rmse <= 1.5 * noise


def test_a_fit_on_its_bound_says_so():
    """A record with no hysteresis at all: the Bouc-Wen's loop terms end on their bound
    (β at 0), and the fit must say so."""
    t, v = _input(seed=2)
    x = 0.2e-6 * v + np.random.default_rng(1).normal(0, 1e-9, v.size)
    fit = fit_model("generalized", loop_from_arrays(t, v, x), n_starts=2)
    assert any("bound" in w for w in fit.warnings), fit.warnings


def test_the_warm_up_is_left_out():
    """A record that starts mid-loop: the model's assumed initial state is wrong there,
    so leaving the first half period out lowers the error."""
    t, v = _input(seed=4)
    x = _truth(seed=5).run(v)
    cut = slice(300, None)                    # start mid-cycle
    rec = loop_from_arrays(t[cut] - t[300], v[cut], x[cut])
    with_warmup = fit_model("pi", rec)
    without = fit_model("pi", rec, warmup=0.0)
    assert with_warmup.fit_rmse < without.fit_rmse


def test_a_rest_before_the_input_moves_is_warm_up():
    """A record that starts at rest after a history it does not show (a measured one of
    this kind: 3 s at 0 V, then a sine): the displacement at rest is that history's
    remanence, which no model can know, so the default warm-up leaves the rest out."""
    t, v = _input(seed=6)
    pi = _truth(n=20, seed=7, span=100.0)
    history = np.r_[np.linspace(0, 100, 500), np.linspace(100, 0, 500)]
    rest = np.zeros(2000)
    x = pi.run(np.r_[history, rest, v])[history.size:]
    vr = np.r_[rest, v]
    rec = loop_from_arrays(np.arange(vr.size) * DT, vr, x)
    assert warmup_s(rec) == pytest.approx(rest.size * DT + 0.5, abs=2 * DT)
    default = fit_model("pi", rec)
    half_period_only = fit_model("pi", rec, warmup=0.5)
    assert default.val_rmse < 0.2 * half_period_only.val_rmse
    assert default.fit_rmse < 0.2 * half_period_only.fit_rmse


def test_on_the_measured_picma_records_a_pi_model_beats_every_bouc_wen():
    """The shipped real records (PICMA P-885, identification and validation): the chosen
    model is a PI one and its validation error is below every Bouc-Wen variant's."""
    rec = read_loop(DATA / "picma_p885_model.csv")
    other = read_loop(DATA / "picma_p885_test.csv")
    chosen, fits = choose_model(rec, validate=other, n_starts=2)
    assert chosen.model in PI_MODELS
    bw = [f for f in fits if f.model not in PI_MODELS]
    assert len(bw) == 3 and all(chosen.val_rmse < f.val_rmse for f in bw)
    assert chosen.val_pct < 0.8                 # measured: 0.68 % (pi-rate)
    assert chosen.seconds < 5


def test_cli_json_contract_and_json_errors(tmp_path):
    args = ["piezo", "fit-hysteresis", str(DATA / "picma_p885_model.csv"), "--validate",
            str(DATA / "picma_p885_test.csv"), "--model", "pi-rate", "--json"]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["model"] == "pi-rate"
    assert {"rmse_um", "rmse_pct_of_range"} <= set(out["validation"])
    assert isinstance(out["warnings"], list) and "rmse_pct_of_range" in out
    bad = CliRunner().invoke(app, ["piezo", "fit-hysteresis", str(tmp_path / "none.csv"),
                                   "--json"])
    assert bad.exit_code == 2
    err = json.loads(bad.stdout)["error"]
    assert err["exit_code"] == 2 and "not found" in err["message"]


def test_every_model_name_is_accepted_and_a_bad_one_refused():
    assert set(MODELS) == {"generalized", "asymmetric", "rate-dependent", "pi",
                           "pi-asymmetric", "pi-rate", "pi-generalized"}
    res = CliRunner().invoke(app, ["piezo", "fit-hysteresis",
                                   str(DATA / "picma_p885_model.csv"), "--model", "preisach"])
    assert res.exit_code == 2 and "unknown model" in res.output


def test_lag_is_the_first_order_filter():
    v = np.r_[np.zeros(5), np.ones(2000)]
    u = lag_input(v, 0.1, DT)
    assert u[5 + 100] == pytest.approx(1 - np.exp(-101 * DT / 0.1), rel=1e-3)


def test_compensation_beats_the_linear_inverse_on_the_validation_record():
    res = CliRunner().invoke(app, ["piezo", "compensate", str(DATA / "picma_p885_model.csv"),
                                   "--validate", str(DATA / "picma_p885_test.csv"),
                                   "--model", "pi", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["model_inverse_rmse_um"] < 0.5 * out["linear_inverse_rmse_um"]  # measured 3.0x


def test_compensation_with_an_uninvertible_fit_says_why():
    """The rate-dependent Bouc-Wen fit of the real record has a negative linear gain (its
    fit warns of it); its inverse is refused, not run into nonsense."""
    res = CliRunner().invoke(app, ["piezo", "compensate", str(DATA / "picma_p885_model.csv"),
                                   "--validate", str(DATA / "picma_p885_test.csv"),
                                   "--model", "rate-dependent", "--starts", "2"])
    assert res.exit_code in (2, 4) and "invert" in res.output


def test_a_fitted_pi_model_becomes_an_actuator_the_devices_run(tmp_path):
    """fit-hysteresis --actuator-section -> an actuator file with a PI [hysteresis] ->
    the AWH built on it: the stack runs the PI chain in the simulator and the tracking
    PID still settles its step; a bad section is one clear message."""
    from mechacell.devices.awh import AWH
    from mechacell.piezo.catalog import load_actuator
    from mechacell.piezo.prandtl_ishlinskii import PIHysteresis
    from mechacell.scenarios.awh.campaign import AWHCampaign

    section = tmp_path / "pi.toml"
    res = CliRunner().invoke(app, ["piezo", "fit-hysteresis", str(DATA / "picma_p885_model.csv"),
                                   "--model", "pi", "--actuator-section", str(section),
                                   "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["actuator_section"] == str(section)
    root = Path(__file__).parent.parent / "src" / "mechacell" / "data"
    base = (root / "actuators" / "pst1000-25-40-vs35.toml").read_text()
    head = base.split("[hysteresis]")[0]
    tail = base.split("[creep]")[1] if "[creep]" in base else ""
    text = section.read_text()
    act = head + text + ("\n[creep]" + tail if tail else "")
    act_path = tmp_path / "pst_pi.toml"
    act_path.write_text(act)
    actuator = load_actuator(act_path)
    assert isinstance(actuator.hysteresis, PIHysteresis)
    assert abs(actuator.hysteresis.static_gain - 1.0) < 1e-12
    device = (root / "devices" / "awh.toml").read_text().replace(
        'actuator = "pst1000-25-40-vs35"', f'actuator = "{act_path}"')
    dev_path = tmp_path / "awh_pi.toml"
    dev_path.write_text(device)
    awh = AWH.from_file(dev_path)
    assert isinstance(awh.actuator.hysteresis, PIHysteresis)
    step = AWHCampaign(awh).run_step("z")
    assert step.settling_time_s is not None and abs(step.final - step.target[0]) < \
        0.05 * step.target[0]
    act_path.write_text(act.replace('model = "pi"', 'model = "preisach"'))
    with pytest.raises(Exception, match="does not match any of the expected tags"):
        load_actuator(act_path)


def test_a_generalized_pi_section_loads_back_into_an_actuator(tmp_path):
    """The generalized form's envelopes go into the actuator file's [hysteresis] section
    and come back, so a device runs the fitted model."""
    from mechacell.piezo.catalog import load_actuator
    from mechacell.piezo.prandtl_ishlinskii import PIHysteresis

    rec = read_loop(DATA / "picma_p885_model.csv")
    fit = fit_model("pi-generalized", rec)
    mod = PIHysteresis.from_fit(fit.fitted, gain_m_per_v=float(fit.fitted.pi.weights.sum()))
    root = Path(__file__).parent.parent / "src" / "mechacell" / "data" / "actuators"
    base = (root / "pst1000-25-40-vs35.toml").read_text().split("[hysteresis]")[0]
    path = tmp_path / "gpi.toml"
    path.write_text(base + mod.toml_section("fitted to the PICMA record"))
    back = load_actuator(path).hysteresis
    np.testing.assert_array_equal(back.env, mod.env)
    v = np.linspace(0, 100, 500)
    np.testing.assert_allclose(back.run(v, DT)[0], mod.run(v, DT)[0], rtol=0, atol=1e-12)
