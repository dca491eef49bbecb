"""Workpiece-holder controller and campaign on small cases."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from mechacell.cli.main import app
from mechacell.control import PID, PIDParams, run_block
from mechacell.errors import InputError
from mechacell.scenarios.awh.campaign import AWHCampaign
from mechacell.scenarios.awh.tuning import containment_curve


@pytest.fixture(scope="module")
def camp():
    return AWHCampaign()


def test_discrete_pid_law_matches_the_compiled_block():
    p = PIDParams(kp=2.0, ti=3e-3, td=2e-4, n=10)
    h = 1e-4
    t = np.arange(20000) * h
    for f in (50.0, 2000.0):
        y = np.sin(2 * np.pi * f * t)
        u, _ = run_block(PID(p), np.column_stack([np.zeros_like(y), -y]), h)
        keep = t > 1.0
        a = np.column_stack([np.ones(keep.sum()), t[keep] - t[keep].mean(),
                             np.sin(2 * np.pi * f * t[keep]), np.cos(2 * np.pi * f * t[keep])])
        c, *_ = np.linalg.lstsq(a, u[keep], rcond=None)
        assert complex(c[2], c[3]) == pytest.approx(p.frequency_response([f], h)[0], rel=1e-9)
        num, den = p.polynomials(h)
        z = np.exp(2j * np.pi * f * h)
        assert np.polyval(num, z) / np.polyval(den, z) == pytest.approx(
            p.frequency_response([f], h)[0], rel=1e-12)


def test_tuning_predicts_figure_46bs_curve_without_hysteresis(camp):
    """The rejection PID is tuned on the low-pass hysteresis model (its floor and Ms
    calibrated to that curve of Figure 46b); the same PID on the linear stack is a
    prediction of Figure 46b's other curve, within the campaign's 8-point tolerance."""
    from mechacell.io.thesis import thesis_data

    fig = thesis_data("awh")["figure46b"]["without_hysteresis"]
    tu = camp.tuning
    c = containment_curve(camp.awh, tu, [100.0, 1000.0], hysteresis=False)
    mid = containment_curve(camp.awh, tu, np.linspace(300, 400, 11), hysteresis=False)
    assert c[0] == pytest.approx(fig["at_100_hz"], abs=8.0)
    assert mid.min() == pytest.approx(fig["min_300_400_hz"], abs=8.0)
    assert c[1] == pytest.approx(fig["at_1000_hz"], abs=8.0)
    # back-calculation as the thesis sets it, and an integrator acting in the band
    rj = camp.spec.controller.rejection
    assert tu.rejection.tracking_time == pytest.approx(np.sqrt(tu.rejection.ti * tu.rejection.td))
    assert 1 / (2 * np.pi * tu.rejection.ti) >= rj.band_hz[0] * 0.999
    lowpass = containment_curve(camp.awh, tu, [1000.0])
    assert c[1] > lowpass[0]                # the hysteresis lag costs containment at 1 kHz


def test_step_is_first_order_like(camp):
    r = camp.run_step("theta_y")
    assert 0.008 < r.settling_time_s < 0.03
    from mechacell.io.thesis import thesis_data

    assert r.overshoot * 1e6 < thesis_data("awh")["steps"]["theta_y"]["max_overshoot_um"]
    assert r.final == pytest.approx(107e-6, rel=0.01)


def test_out_of_workspace_set_point_is_refused(camp):
    with pytest.raises(InputError, match="outside the workspace"):
        camp.run_step("z", target=(45e-6, 0.0, 0.0))


def test_tilt_test_contains_and_reports_limits(camp):
    r = camp.run_test(5)
    d = r.as_dict()
    comp = d["components"][0]
    tx = comp["dof"]["theta_x_urad"]
    assert tx["ol"] == pytest.approx(145.5, rel=0.05)
    assert 15 < tx["containment_pct"] < 40
    assert comp["dof"]["z_um"]["containment_pct"] is None   # a pure tilt leaves z still
    assert d["limit_events"]                                 # the positioning step slews


def test_cli_json_contracts():
    runner = CliRunner()
    res = runner.invoke(app, ["awh", "step", "--axis", "z", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert {"axis", "target", "settling_time_s", "overshoot", "final"} <= d.keys()
    res = runner.invoke(app, ["awh", "run", "--test", "7", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["test"] == 7 and "limit_events" in d
    comp = d["components"][0]
    assert set(comp["dof"]) == {"z_um", "theta_x_urad", "theta_y_urad"}
    assert set(comp["actuators"]) == {"A_um", "B_um", "C_um"}
    assert {"ol", "cl", "containment_pct"} <= comp["actuators"]["B_um"].keys()
    res = runner.invoke(app, ["awh", "workspace", "--json"])
    assert json.loads(res.stdout)["theta_x_urad"] == pytest.approx(493.83, abs=0.01)


def test_cli_bad_test_is_a_clear_error():
    res = CliRunner().invoke(app, ["awh", "run", "--test", "11"])
    assert res.exit_code == 2
    assert "no test 11" in res.output


@pytest.mark.slow
def test_whole_campaign_against_tables_3_and_4():
    from pathlib import Path

    from mechacell.scenarios.awh.compare import compare, to_markdown

    rows = compare(AWHCampaign().run_all())
    doc = Path(__file__).parents[1] / "docs" / "awh-tables.md"
    assert to_markdown(rows) in doc.read_text(), "regenerate docs/awh-tables.md"
    ol = [r for r in rows if r.quantity == "open loop"]
    pct = [r for r in rows if r.quantity == "containment"]
    assert len(ol) == len(pct) == 56 and len(rows) == 3 * 56
    assert sum(r.ok for r in ol) >= 50
    assert {r.source for r in rows} == {"Table 3", "Table 4"}
    # every containment within 8 points, the 100 Hz rows included (the integrator lifts
    # them to the thesis's ~56 % while 1 kHz stays near 25-30 %)
    assert all(r.ok for r in pct)
    low = [r.ours for r in pct if r["freq_hz"] == 100]
    high = [r.ours for r in pct if r["freq_hz"] == 1000]
    assert min(low) > max(high) + 20
    # a row out of tolerance says why only in the run's own numbers (limits it hit)
    assert all(r.cause is None or r.cause.startswith("the run hit") for r in rows)
