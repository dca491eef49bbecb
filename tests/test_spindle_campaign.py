"""The spindle campaign: each controller on small cases; the whole comparison is slow."""

import json
from dataclasses import replace

import numpy as np
import pytest
from typer.testing import CliRunner

from mechacell.cli.main import app
from mechacell.control.blocks import Linear
from mechacell.control.graph import ControllerGraph
from mechacell.errors import DesignError, InputError
from mechacell.scenarios.spindle.campaign import SpindleCampaign


@pytest.fixture(scope="module")
def camp():
    return SpindleCampaign()


def test_previous_reads_one_sample_late():
    g = ControllerGraph(1, dt=1e-4)
    prev = g.previous()
    y = g.add(Linear(np.array([[1.0, 1.0]])), g.measurement(0), prev)
    g.close(prev, y)
    g.set_outputs([y])
    out, _ = g.compile().run(np.ones((4, 1)))
    np.testing.assert_allclose(out.ravel(), [1, 2, 3, 4])
    open_ = ControllerGraph(1, dt=1e-4)
    open_.previous()
    open_.set_outputs([open_.measurement(0)])
    with pytest.raises(InputError, match="never closed"):
        open_.compile()


def test_ara_damps_when_tuned_and_amplifies_when_detuned(camp):
    tuned = camp.run("ara", 1)
    assert tuned.passive[0] == pytest.approx(3.0e-6, rel=1e-3)     # the test's definition
    assert tuned.containment()[0] > 25
    detuned = camp.run("ara", 3)                                     # tuned 500, hit at 550
    assert detuned.active[0] > detuned.passive[0]


def test_a_missed_row_states_the_limits_its_own_run_hit(camp):
    """The detuned ARA's rows miss; their cause is the share of samples its run spent on
    each limit, so it changes (or goes) when the run does."""
    from mechacell.comparison import limits_cause
    from mechacell.scenarios.spindle.compare import compare

    run = camp.run("ara", 3)
    rows = [r for r in compare(camp, {("ara", 3, True): run}) if r["test"] == 3
            and r["controller"] == "ara"]
    missed = [r for r in rows if not r.ok]
    assert missed and all(r.cause == limits_cause(run.events) for r in missed)
    worst = max(run.events, key=lambda e: e.fraction)
    assert f"{worst.channel} in {100 * worst.fraction:.0f} %" in missed[0].cause
    assert all(r.cause is None for r in rows if r.ok)
    calm = [r for r in compare(camp, {("ara", 3, True): replace(run, events=[])})
            if r["test"] == 3 and r["controller"] == "ara" and not r.ok]
    assert calm and all(r.cause is None for r in calm)


def test_passive_device_predicts_the_rows_the_calibration_did_not_use(camp):
    """Test 5 (80 and 160 Hz) is not a calibration point: the simulated passive device
    gives the thesis's figures within its 0.1 um reading step, and the primary its
    defining amplitude."""
    from mechacell.devices.spindle.calibrate import CALIBRATION_TESTS, passive_rows

    rows = {f: (prim, pas) for test, f, prim, pas in passive_rows() if test == 5}
    assert 5 not in CALIBRATION_TESTS and len(rows) == 2
    r = camp.run("pd", 5)
    for f, prim_m, pas_m in zip(r.freqs_hz, r.primary, r.passive, strict=True):
        prim, pas = rows[f]
        assert prim_m * 1e6 == pytest.approx(prim, rel=5e-3)
        assert pas_m * 1e6 == pytest.approx(pas, abs=0.1)


@pytest.mark.parametrize("controller", ["cascade", "pd", "p"])
def test_feedback_contains_in_the_band_and_less_at_high_frequency(camp, controller):
    low = camp.run(controller, 1)      # 80 Hz
    high = camp.run(controller, 2)     # 300 Hz
    assert low.containment()[0] > 50
    assert 0 < high.containment()[0] < low.containment()[0]
    assert low.active[0] < low.passive[0]


@pytest.mark.parametrize("controller", ["cascade", "pd", "p"])
def test_linear_runs_match_their_designs(camp, controller):
    """Without hysteresis and creep the simulated loop is the designed one: the design's
    linear containment at 80 and 300 Hz within a point, and at 80 Hz no limit reached
    (at 300 Hz the cascade's inner loop runs into the voltage range, as the thesis's
    did). Before the sensors' band limits were exact states of the plant, a filter
    stepped on the sub-step samples made these loops unstable in simulation."""
    d = camp.design(controller)
    for test, f in ((1, 80.0), (2, 300.0)):
        r = camp.run(controller, test, hysteresis=False, creep=False)
        assert r.containment()[0] == pytest.approx(100 * d.linear_containment[f], abs=1.0)
        if test == 1:     # (the bias's start-up step before the disturbance aside)
            t0 = camp.spec.protocol.disturbance_start_s
            assert not [e for e in r.events if e.last_time_s > t0]


def test_hysteresis_costs_stroke_at_high_frequency(camp):
    """At 300 Hz (test 2) the Bouc-Wen stack elongates less for the same loop than the
    linear one (the thesis's "10 % contraction" of the force), and the primary, less
    opposed, moves more: containment falls."""
    lin = camp.run("pd", 2, hysteresis=False, keep_series=True)
    hyst = camp.run("pd", 2, keep_series=True)

    def stroke(r):
        return r.series["active"].amplitudes("e", r.freqs_hz, t_start=0.5, t_end=1.0)[0]

    assert stroke(hyst) < 0.95 * stroke(lin)
    assert hyst.active[0] > lin.active[0]
    assert hyst.containment()[0] < lin.containment()[0]


def test_json_contract_and_bad_input(camp):
    runner = CliRunner()
    res = runner.invoke(app, ["spindle", "run", "--controller", "pd", "--test", "5", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert {"test", "controller", "components", "limit_events"} <= set(out)
    assert [c["freq_hz"] for c in out["components"]] == [80.0, 160.0]
    assert {"freq_hz", "primary_um", "passive_um", "active_um", "containment_pct"} <= set(
        out["components"][0])
    bad = runner.invoke(app, ["spindle", "run", "--controller", "pd", "--test", "9"])
    assert bad.exit_code == 2 and "no test 9" in bad.output
    bad = runner.invoke(app, ["spindle", "run", "--controller", "lqr", "--test", "1"])
    assert bad.exit_code == 2 and "controller must be" in bad.output


def test_bode_writes_the_pole_map(tmp_path):
    runner = CliRunner()
    fig = tmp_path / "fig25.png"
    res = runner.invoke(app, ["spindle", "bode", "--poles-plot", str(fig), "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["poles_plot"] == str(fig) and fig.stat().st_size > 1000
    # eq. 51 is stable: every pole in the left half-plane
    assert out["eq51_poles_hz"] and all(p["real"] < 0 for p in out["eq51_poles_hz"])
    bad = runner.invoke(app, ["spindle", "bode", "--poles-plot", str(tmp_path / "f.txt")])
    assert bad.exit_code == 2 and "cannot write a figure" in bad.output
    assert not (tmp_path / "f.txt").exists()


@pytest.mark.slow
def test_docs_table_is_current(doc_is_current):
    doc_is_current(["spindle", "table"], "spindle-tables.md")


def test_designs_round_trip_through_the_cache(camp, tmp_path, monkeypatch):
    from mechacell.io.cache import cached_json
    from mechacell.scenarios.spindle.design import from_dict, to_dict

    for name in ("cascade", "pd", "p"):
        d = camp.design(name)
        assert from_dict(to_dict(d)) == d
    monkeypatch.setenv("MECHACELL_CACHE_DIR", str(tmp_path))
    calls = []
    first = cached_json("t", ["a", 1], lambda: calls.append(1) or {"x": 1.5})
    again = cached_json("t", ["a", 1], lambda: calls.append(1) or {"x": 2.0})
    other = cached_json("t", ["a", 2], lambda: calls.append(1) or {"x": 3.0})
    assert first == again == {"x": 1.5} and other == {"x": 3.0} and len(calls) == 2


def test_a_changed_model_file_gives_a_new_design_not_the_cached_one(camp, tmp_path,
                                                                    monkeypatch):
    """The cache key covers every source and data file: edit one and the design is
    computed again; `mechacell cache clear` empties the folder."""
    import shutil

    from mechacell.io import cache
    from mechacell.scenarios.spindle import campaign as cm

    real = {k: camp.design(k) for k in ("cascade", "pd", "p")}
    root = tmp_path / "pkg"
    shutil.copytree(cache.package_root(), root, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(cache, "package_root", lambda: root)
    monkeypatch.setenv("MECHACELL_CACHE_DIR", str(tmp_path / "cache"))
    calls = []
    monkeypatch.setattr(cm, "tune_cascade",
                        lambda axis, spec: calls.append("cascade") or real["cascade"])
    monkeypatch.setattr(cm, "tune_pd", lambda axis, spec, derivative=True, p_design=None:
                        calls.append("pd") or real["pd" if derivative else "p"])

    def design():
        cm._designs.cache_clear()           # the in-process copy; the disk is what we test
        return SpindleCampaign().design("pd")

    assert design() == real["pd"] and len(calls) == 3
    assert design() == real["pd"] and len(calls) == 3        # served from the disk
    model = root / "devices" / "spindle" / "model.py"
    model.write_text(model.read_text() + "\n# a changed model\n")
    cache.source_fingerprint.cache_clear()
    assert design() == real["pd"] and len(calls) == 6        # a new key: computed again
    res = CliRunner().invoke(app, ["cache", "clear", "--json"])
    assert res.exit_code == 0 and json.loads(res.stdout)["removed"] == 2
    assert cache.cache_entries() == []
    cm._designs.cache_clear()


def test_inner_pi_meets_both_thesis_margins(camp):
    """Kp sets the gain margin; the command filter's corner, solved for, the phase margin.
    Checked on the loop rebuilt here, the filter stepped by Tustin as the graph steps it."""
    import math

    import control

    from mechacell.control.filters import lowpass
    from mechacell.scenarios.spindle.design import tune_inner_pi

    axis, dt = camp.axis, camp.dt
    inner = camp.design("cascade").inner
    plant = control.sample_system(axis.eq51(k_amp=axis.amplifier.gain), dt, "zoh")
    pi = control.tf([inner.kp * inner.ti, inner.kp], [inner.ti, 0.0]) * lowpass(
        inner.filter_hz, 1)
    gm, pm, *_ = control.stability_margins(control.sample_system(pi, dt, "tustin") * plant,
                                           method="frd")
    assert 20 * math.log10(gm) == pytest.approx(12.6, abs=0.05)
    assert pm == pytest.approx(58.7, abs=0.1)
    assert 0 < inner.filter_hz < 0.5 / dt
    # without the filter the same gain margin leaves an almost pure integrator's 90 deg
    plain = tune_inner_pi(axis, dt, camp.spec.band_hz, 12.6, 0.9)
    assert plain.filter_hz is None and plain.phase_margin_deg > 80
    assert plain.kp < inner.kp          # the filter lets the gain margin allow more gain
    with pytest.raises(DesignError, match="no command filter"):
        tune_inner_pi(axis, dt, camp.spec.band_hz, 12.6, 0.9, phase_margin_deg=89.9)


def test_detuned_ara_amplification_is_the_continuous_loops(camp):
    """Tuned to 500 Hz and driven at 550 Hz, the resonator on the continuous, unsampled
    loop (eqs. 47-50 with the exact delay) amplifies as the sampled simulation does: the
    miss against the thesis's 2.4 um is the device model's, not the sampling's."""
    from mechacell.control.ara import ActiveResonator
    from mechacell.devices.spindle.model import response

    ax = camp.axis_for("ara")
    ara = ActiveResonator(ax.absorber_mass, ax.ca + ax.ca_electrical, ax.ka, 500.0)
    sys = ax.statespace("active")
    s = 2j * np.pi * 550.0

    def g(out, inp):
        return response(sys, [550.0], out, inp)[0]

    k = complex(ara.transfer_function(s)) / s**2 / ax.tem        # volts per m/s^2 of aa
    loop = g("x1", "f_ext") + g("x1", "v") * k * g("aa", "f_ext") / (1 - g("aa", "v") * k)
    ratio = abs(loop / ax.force_response([550.0], "passive")[0])
    sim = camp.run("ara", 3)
    assert ratio > 1.5
    assert sim.active[0] / sim.passive[0] == pytest.approx(ratio, rel=0.05)


@pytest.mark.parametrize("controller", ["cascade", "pd"])
def test_stroke_is_not_what_binds_at_300_hz(camp, controller):
    """At 300 Hz (test 2) the feedback designs swing the stack well inside its range: the
    loop's sensitivity bound, not the stroke, limits containment there."""
    r = camp.run(controller, 2, keep_series=True)
    ax = camp.axis_for(controller)
    swing = r.series["active"].amplitudes("v_stack", r.freqs_hz, t_start=0.5, t_end=1.0)[0]
    assert swing < 0.5 * (ax.voltage_max - ax.voltage_min) / 2
    assert 0 < r.containment()[0] < 50


def test_campaign_file_refuses_an_impossible_phase_margin(tmp_path):
    from importlib import resources

    from mechacell.scenarios.spindle.spec import load_spindle_campaign

    text = (resources.files("mechacell") / "data/scenarios/spindle.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("inner_phase_margin_deg = 58.7",
                                "inner_phase_margin_deg = 120"))
    with pytest.raises(InputError, match="inner_phase_margin_deg.*less than 90"):
        load_spindle_campaign(bad)
