"""The devices as the structure at the tool: their models, their lobes, checked in time."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from mechacell.cli.main import app
from mechacell.machining import sdm_lobes
from mechacell.machining.files import default_process
from mechacell.machining.gain import device_gain
from mechacell.machining.timedomain import simulate_milling
from mechacell.scenarios.spindle.chatter import spindle_structures


@pytest.fixture(scope="module")
def spindle():
    from mechacell.scenarios.spindle.campaign import SpindleCampaign

    camp = SpindleCampaign()
    return camp, spindle_structures(("pd",), camp)


def test_the_structures_are_the_campaigns_models(spindle):
    """Absent and passive are the axis's own force responses; the active one's sampled
    response is the closed loop the P/PD was designed on (campaign.bode)."""
    camp, s = spindle
    f = np.array([40.0, 66.0, 73.0, 90.0, 150.0, 400.0])
    bode = camp.bode(f, "pd")
    for name, key in (("absent", "primary"), ("passive", "passive"), ("active (pd)", "active")):
        g = s[name].frf(f)
        assert np.allclose(np.abs(g[:, 0, 0]), np.asarray(bode[key]).ravel(), rtol=1e-9)
        # the axes are uncoupled: their cross terms are rounding (the sampled loop's
        # Schur form mixes the two blocks' bases)
        assert np.allclose(g[:, 0, 0], g[:, 1, 1])
        assert np.abs(g[:, 0, 1]).max() <= 1e-6 * np.abs(g[:, 0, 0]).max()


def test_active_lobes_agree_with_the_time_domain(spindle):
    """Ten points 10 % either side of the active device's border: the sampled loop in
    both, its command held between samples."""
    _, s = spindle
    pr = default_process("spindle-demo")
    lob = sdm_lobes(s["active (pd)"], pr, [1800.0, 2600.0, 3300.0, 4200.0, 5500.0])
    verdicts = [simulate_milling(s["active (pd)"], pr, r, f * a).chatter == (f > 1)
                for r, a in zip(lob.rpm, lob.critical_depth_m, strict=True)
                for f in (0.9, 1.1)]
    assert np.mean(verdicts) >= 0.95


def test_gain_is_the_ratio_of_lowest_depths(spindle):
    _, s = spindle
    # five speeds over the range, the lowest border among them (each sampled-loop border
    # costs seconds: more speeds would check the same ratio again)
    res = device_gain(s, default_process("spindle-demo"), np.arange(1500.0, 6001.0, 1125.0))
    out = res.as_dict()
    low = {k: v["min_critical_depth_mm"] for k, v in out["configurations"].items()}
    assert out["gain"] == {"active (pd)": pytest.approx(low["active (pd)"] / low["passive"])}
    assert out["gain_over_absent"] == {
        "active (pd)": pytest.approx(low["active (pd)"] / low["absent"])}
    assert out["gain"]["active (pd)"] > 1.2     # the P/PD raises the lowest border (1.7)


def test_cli_compare_json(tmp_path):
    res = CliRunner().invoke(app, ["chatter", "compare", "--device", "spindle",
                                   "--controller", "pd", "--rpm", "2000:5000:1500",
                                   "--method", "zoa", "--plot", str(tmp_path / "g.png"),
                                   "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert set(out["configurations"]) == {"absent", "passive", "active"}
    for conf in out["configurations"].values():
        assert {"min_critical_depth_mm", "lobes"} <= set(conf)
    assert set(out["gain"]) == {"active"} and isinstance(out["gain"]["active"], float)
    assert (tmp_path / "g.png").exists()
    bad = CliRunner().invoke(app, ["chatter", "compare", "--controller", "lqr"])
    assert bad.exit_code == 2 and "must be one of" in bad.output


@pytest.mark.slow
def test_reproduce_has_a_chatter_section_outside_the_tally(tmp_path):
    from mechacell.report.experiments import chatter

    res = chatter("quick", tmp_path)
    assert res.counts() == (0, 0)                      # not counted in the thesis tally
    by = {(n.case.get("configuration"), n.quantity): n.ours for n in res.numbers}
    assert by[("active (pd)", "gain in lowest depth over passive")] > 1.2
    assert by[(None, "time-domain checks agreeing with the border")] >= 95.0
    # the whole loop: the P/PD command saturates below the depth where it chatters
    assert by[("active", "first limit at")] < by[("active", "chatter from")]
    assert ("passive", "first limit at") not in by
    assert by[("passive", "zeroth-order floor (any speed)")] > 500.0     # the holder
    assert (tmp_path / "chatter_spindle_lobes.png").exists()


def test_a_configurations_lobe_notes_come_through_the_gain_as_records(spindle):
    """Two speeds one controller sample apart per tooth become one on the sampled active
    loop: its lobes say so as a record, and the gain passes it on naming the
    configuration."""
    _, s = spindle
    res = device_gain({k: s[k] for k in ("passive", "active (pd)")},
                      default_process("spindle-demo"), [3000.0, 3000.5], "sdm")
    lob = res.lobes["active (pd)"]
    assert [(n.code, dict(n.values)) for n in lob.notes] == [
        ("lobes.speeds_snapped", {"distinct": 1, "asked": 2})]
    out = res.as_dict()
    assert out["note_records"] == [{"code": "lobes.in_configuration", "values": {
        "configuration": "active (pd)", "code": "lobes.speeds_snapped",
        "values": {"distinct": 1, "asked": 2}}}]
    assert out["notes"] == ["active (pd): " + lob.notes[0].text]
