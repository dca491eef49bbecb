"""The bench twins (thesis Chapter 5): amplifier, resolution floor, saturation trend."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from mechacell.cli.main import app
from mechacell.devices.spindle.bench import BenchAxis, thesis_bench_data
from mechacell.errors import InputError
from mechacell.scenarios.spindle.bench import (
    amplifier_monitor_ratio,
    run_bench,
    run_thesis_test,
)


@pytest.fixture(scope="module")
def low_x():
    return BenchAxis.build("low", "x")


def test_amplifier_low_pass_matches_the_monitor_columns(low_x):
    rows = np.array(thesis_bench_data()["amplifier_monitor"])
    pred = amplifier_monitor_ratio(low_x, rows[:, 0])
    measured = rows[:, 2] / rows[:, 1]
    small = rows[:, 1] <= 22.5          # what the resistance was fitted to
    assert np.max(np.abs(pred[small] / measured[small] - 1)) < 0.35
    assert np.median(np.abs(pred / measured - 1)) < 0.1
    # the loaded capacitance is the stack's plus the electromechanical part
    ax = low_x.axis
    assert ax.loaded_capacitance == pytest.approx(ax.cp + ax.tem**2 / ax.ka, rel=1e-12)
    # under load the stack takes more charge per volt than the datasheet's Cp (the thesis
    # measured about twice it, §5.2.4; the electromechanical part alone gives 1.4 times)
    assert ax.loaded_capacitance > 1.3 * ax.cp


def test_low_bench_p_contains_to_the_sensor_resolution(low_x):
    r = run_thesis_test(low_x, "p", 1)          # 250 V at the 15.75 Hz resonance
    assert r.open_loop[0] == pytest.approx(2.1e-6, rel=0.15)
    assert r.closed_loop[0] < 0.3e-6            # thesis: 0.3 um (one sensor step)


def test_high_bench_containment_falls_as_the_disturbance_grows():
    """The saturation trend of Tables 10 and 11: the amplifier runs out of current."""
    y = BenchAxis.build("high", "y")
    pct = [run_bench(y, "p", [(130.0, v)]).containment()[0] for v in (100.0, 200.0, 250.0)]
    assert pct[0] > pct[1] > pct[2] > 0
    x = BenchAxis.build("high", "x")
    small, big = (run_bench(x, "p", [(110.0, v)]).containment()[0] for v in (50.0, 100.0))
    assert small > 60 and big < small - 30


@pytest.mark.parametrize("axis", ["x", "y"])
def test_high_bench_two_modes_follow_the_open_loop_readings(axis):
    """Tables 10-11's open-loop readings with the two calibrated modes: within 30 % rms
    (one mode left 41 % on X, 31 % on Y), though the tables' own repeats differ by up
    to 2x."""
    from mechacell.scenarios.spindle.bench import bench_tests

    twin = BenchAxis.build("high", axis)
    assert len(twin.axis.extra_modes) == 1
    comps = [c for t in bench_tests("high", axis).values() for c in t if c.ol_um > 0]
    f, v, ol = (np.array([getattr(c, k) for c in comps]) for k in ("freq_hz", "volts", "ol_um"))
    rel = (twin.open_loop(f, v) * 1e6 - ol) / np.maximum(ol, 0.3)
    assert np.sqrt(np.mean(rel**2)) < 0.3 and np.max(np.abs(rel)) < 0.6


def test_multi_frequency_tests_make_intermodulation_side_peaks():
    """Three lines mix in the loop's limits (the amplifier's current, the voltage range;
    the line stays with hysteresis off): X test 8 (110, 120, 130 Hz) gets a line at
    2 x 110 - 120 = 100 Hz; a single line makes only harmonics."""
    x = BenchAxis.build("high", "x")
    f, a = run_thesis_test(x, "p", 8, keep_series=True).side_peak()
    assert f == pytest.approx(100.0, abs=0.5) and a > 0.1e-6
    f1, a1 = run_thesis_test(x, "p", 5, keep_series=True).side_peak()
    assert a1 < 0.05e-6 and f1 == pytest.approx(360.0, abs=0.5)     # the third harmonic


def test_bad_bench_input(low_x):
    with pytest.raises(InputError, match="bench must be"):
        BenchAxis.build("mid", "x")
    with pytest.raises(InputError, match="not 'pd'"):
        run_thesis_test(low_x, "pd", 1)
    with pytest.raises(InputError, match="no test 9"):
        run_thesis_test(low_x, "p", 9)


def test_bench_cli_json():
    res = CliRunner().invoke(app, ["spindle", "bench", "--bench", "high", "--axis", "y",
                                   "--test", "8", "--controller", "pd", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert [c["freq_hz"] for c in out["components"]] == [120.0, 130.0]
    assert {"ol_um", "cl_um", "thesis_ol_um", "thesis_cl_um"} <= set(out["components"][0])
    assert "side_peak" in out and "limit_events" in out


@pytest.mark.slow
def test_bench_docs_are_current(doc_is_current):
    doc_is_current(["spindle", "bench-table"], "spindle-bench-tables.md")


def test_coupling_twin_reproduces_the_open_loop_and_contains(low_x):
    from mechacell.scenarios.spindle.bench import run_coupling_test

    r = run_coupling_test(low_x, 3)          # 37.5 V expected on the Y stack, 15.75 Hz
    assert r.open_loop[0] == pytest.approx(5.1e-6, rel=0.3)
    assert r.closed_loop[0] < 0.3 * r.open_loop[0]
    off = run_coupling_test(low_x, 9)        # 35 and 50 Hz: the bench filters them out
    assert np.all(off.open_loop < 0.1e-6)


def test_amplitude_step_keeps_the_loop_contained_on_both_sides():
    """Table 8, test 4: the disturbance steps from 62.5 to 250 V (+400 %) under P; the
    loop stays stable and at the sensor's resolution on both sides, as measured."""
    from mechacell.scenarios.spindle.bench import run_step_test

    y = BenchAxis.build("low", "y")
    before, after = run_step_test(y, 4)
    assert after.open_loop[0] == pytest.approx(4 * before.open_loop[0])   # linear structure
    for half, thesis_cl in ((before, 0.0), (after, 0.3e-6)):
        assert half.closed_loop[0] <= max(thesis_cl, 0.3e-6)
        assert half.closed_loop[0] < 0.3 * half.open_loop[0]
    with pytest.raises(InputError, match="amplitude-step test 9"):
        run_step_test(y, 9)
    res = CliRunner().invoke(app, ["spindle", "bench", "--bench", "low", "--axis", "y",
                                   "--test", "4", "--json"])
    assert res.exit_code == 0, res.output
    comps = json.loads(res.stdout)["components"]
    assert [(c["phase"], c["disturbance_v"], c["thesis_ol_um"]) for c in comps] == [
        ("before", 62.5, 0.9), ("after", 250.0, 4.2)]
