"""``mechacell design awh``: a measured base in, the workpiece holder sized, tuned and
judged on it (issue 21)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from mechacell.cli.main import app
from mechacell.devices.awh import AWH
from mechacell.machining.files import default_process
from mechacell.machining.gain import BEYOND_REACH
from mechacell.modal import IdentifySettings, identify, impact_frf, read_tap_test
from mechacell.structures import load_structure

TAP = Path(__file__).resolve().parent.parent / "examples" / "data" / "tap_table.csv"

#: the simulator's limit events and the budget's limits that predict them
PREDICTED_BY = {"amplifier_current_limit": {"current", "current_step"},
                "amplifier_output_range": {"voltage"}, "controller_saturation": {"voltage"},
                "dac_saturation": {"voltage"}, "limit_exceeded": {"stroke", "force"}}


def _run(*args):
    return CliRunner().invoke(app, ["design", "awh", *map(str, args)])


@pytest.mark.slow
def test_design_awh_sizes_tunes_and_writes_files_the_other_commands_read(tmp_path):
    """The shipped table (60 kg at 180 Hz, 25 kg at 520 Hz), a light cut: the smallest
    stack whose loop the campaign's rules can tune is taken (the softest SA stack puts
    the platform's tilt at 477 Hz, inside the 100-1000 Hz band: passed over, and said
    so); the budget at the tuned loop stays within 80 %; the lobes carry the base alone;
    the device file reads back to the sized holder."""
    out = tmp_path / "d"
    r = _run("--tap-test", TAP, "--band", "20,1500", "--rpm", 6000, "--depth-mm", 0.5,
             "--lobe-rpm", "4500:7500:500", "--out", out, "--json")
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    base = [m["freq_hz"] for m in res["structure"]["modes"]]
    assert base == pytest.approx([180.0, 520.0], rel=0.005)
    pick = res["sizing"]["chosen"]
    assert pick["actuator"] == "sa070718"
    assert any(r["code"] == "sizing.passed_over" and "SA050536" in r["values"]["actuator"]
               for r in res["note_records"])
    assert res["design"]["min_containment_pct"] >= 27.9          # the rules' floor
    assert max(res["budget"]["usage_pct"].values()) <= 80
    assert set(res["lobes"]["configurations"]) == {"absent", "passive", "active"}
    assert "holder.gap_sensing" in [r["code"] for r in res["note_records"]]
    dev = AWH.from_file(out / "device.toml")
    assert dev.actuator.name == res["device"]["actuator"] and dev.base == ()
    assert load_structure(out / "structure.toml").modes[0].freq_hz == pytest.approx(base[0])
    page = (out / "report.html").read_text()
    assert "The base, measured" in page and page.count("data:image/png") == 3
    lobes = CliRunner().invoke(app, ["chatter", "compare", "--device", "awh", "--structure",
                                     str(out / "structure.toml"), "--device-file",
                                     str(out / "device.toml"), "--rpm", "4500:7500:500",
                                     "--json"])
    assert lobes.exit_code == 0, lobes.output
    again = json.loads(lobes.stdout)["configurations"]
    for k, v in res["lobes"]["configurations"].items():       # the same holder and base
        assert again[k]["min_critical_depth_mm"] == pytest.approx(
            v["min_critical_depth_mm"], rel=1e-3)
    again = _run("--tap-test", TAP, "--rpm", 6000, "--depth-mm", 0.5, "--out", out)
    assert again.exit_code == 2 and "holds files" in " ".join(again.output.split())


def test_design_awh_refuses_bad_input_before_any_work(tmp_path):
    r = _run("--tap-test", TAP, "--rpm", 6000, "--depth-mm", 1, "--sensing", "laser",
             "--out", tmp_path / "a")
    assert r.exit_code == 2 and "--sensing must be one of" in r.output
    r = _run("--tap-test", TAP, "--band", "20,1500", "--rpm", 6000, "--depth-mm", 1,
             "--direction", "y", "--out", tmp_path / "b")
    assert r.exit_code == 2 and "no mode along y" in r.output
    r = _run("--rpm", 6000, "--depth-mm", 1, "--out", tmp_path / "c")
    assert r.exit_code == 2 and "--tap-test FILE or --frf FILE" in r.output
    for i, bad in enumerate(("100,0", "nan,0", "1,2,3")):
        r = _run("--tap-test", TAP, "--band", "20,1500", "--rpm", 6000, "--depth-mm", 1,
                 "--point", bad, "--out", tmp_path / f"p{i}")
        assert r.exit_code == 2 and ("radius 54 mm" in r.output or "2 numbers" in r.output)
    feet = TAP.parent / "tap_table_feet.csv"
    for i, (args, msg) in enumerate([
            (("--feet", "A,B"), "must name 3 different responses"),
            (("--feet", "A,B,C", "--reference", "D"), "--reference must be one of A, B, C"),
            (("--reference", "B"), "give --feet too"),
            (("--feet", "A,B,C", "--channel", "A"), "leave --channel out"),
            (("--feet", "A,B,X"), "no response channel 'X'")]):
        r = _run("--tap-test", feet, "--rpm", 6000, "--depth-mm", 1, *args,
                 "--out", tmp_path / f"f{i}")
        assert r.exit_code == 2 and msg in " ".join(r.output.split()), r.output
    r = _run("--tap-test", TAP, "--tap-test", feet, "--feet", "a,b,c", "--rpm", 6000,
             "--depth-mm", 1, "--out", tmp_path / "g")
    # the message as words: rich wraps it at the terminal's width
    assert r.exit_code == 2 and "give one tap test with a channel per point" in " ".join(
        r.output.split())
    assert not list(tmp_path.iterdir())          # nothing written


@pytest.mark.slow
def test_design_awh_on_a_tap_test_at_the_three_feet(tmp_path):
    """The shipped plate tapped at A with an accelerometer on each foot: the structure
    file carries the shapes (a bounce, two rockings), the holder's base has them at its
    feet, design.json and the page show them, and the file reads back."""
    out = tmp_path / "d"
    r = _run("--tap-test", TAP.parent / "tap_table_feet.csv", "--feet", "A,B,C", "--band",
             "20,900", "--rpm", 6000, "--depth-mm", 0.1, "--lobe-rpm", "4500:7500:500",
             "--out", out, "--json")
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    shapes = [m["shape"] for m in res["structure"]["modes"]]
    assert [round(s["B"], 1) for s in shapes] == [0.9, -0.5, 2.0]
    assert [round(b["feet"]["C"], 1) for b in res["device"]["base"]] == [1.1, -0.5, -1.5]
    assert res["fits"][0]["reference"] == "A"
    back = load_structure(out / "structure.toml")
    assert [m.shape_at("ABC")[2] for m in back.modes] == pytest.approx([1.1, -0.5, -1.5],
                                                                       abs=0.02)
    assert "Mode shapes at A, B, C" in (out / "report.html").read_text()


def test_the_campaign_rules_carry_over_to_the_thesis_holder_unchanged():
    """The design's rules for another stack are the thesis's for its own: on the
    prototype they give back the campaign file's command range, low-pass amplitude and
    mid-stroke exactly (so a design that keeps the device tunes the thesis's loop)."""
    from mechacell.scenarios.awh.campaign import design_spec
    from mechacell.scenarios.awh.spec import load_awh_campaign

    spec = load_awh_campaign()
    assert design_spec(AWH.from_file(), spec) == spec


def _events_in_the_cut(design):
    """The limit kinds the designed holder's simulation meets while the tool is in the
    cut, and those its budget predicted; every kind met must be predicted."""
    run = design.simulate()
    p = design.campaign.spec.protocol
    seen = {e.kind for e in run.events_between(p.disturbance_start_s, p.disturbance_stop_s)}
    predicted = set(design.budget.exceeded)
    for kind in seen:
        assert PREDICTED_BY.get(kind, set()) & predicted, (kind, predicted)
    return seen, predicted


def _fit():
    return identify(impact_frf(read_tap_test(TAP)), IdentifySettings(band_hz=(20, 1500)))


@pytest.mark.slow
@pytest.mark.parametrize("depth_mm, keep, sensing", [(0.5, False, "relative"),
                                                     (1.0, True, "absolute"),
                                                     (2.0, True, "absolute"),
                                                     (12.0, True, "absolute")])
def test_no_limit_event_the_report_did_not_predict(depth_mm, keep, sensing):
    """The designed holder through the campaign's protocol under the cut it was designed
    for (its mean force included, hysteresis and creep on): every limit event while the
    tool is in the cut is one the budget predicted. The sized holder at 0.5 mm: none
    predicted, none met. The thesis's holder kept, absolute sensing: at 1 mm the budget's
    step current is within the HV 1000's (70 %) and the simulation is never current
    limited; at 2 mm it is beyond (140 %) and the simulation is; at 12 mm the budget says
    stroke, voltage and the step current, and the simulation is current limited and
    saturates its command."""
    from mechacell.scenarios.awh.machine import design_on_machine

    design = design_on_machine([_fit()], default_process("spindle-demo"), 6000.0,
                               depth_mm * 1e-3, lobe_rpm=[6000.0], keep_device=keep,
                               sensing=sensing)
    seen, predicted = _events_in_the_cut(design)
    assert ("current_step" in predicted) == ("amplifier_current_limit" in seen)
    if depth_mm > 10:
        assert {"stroke", "voltage"} <= predicted
    elif depth_mm < 1.5:
        assert not predicted and not seen


def _feet_fit():
    from mechacell.modal import identify_shapes

    tap = read_tap_test(TAP.parent / "tap_table_feet.csv")
    return identify_shapes({p: impact_frf(tap, p) for p in "ABC"}, "A",
                           IdentifySettings(band_hz=(20, 900)))


@pytest.mark.slow
def test_on_a_rocking_base_the_loops_are_checked_together():
    """The plate tapped at the three feet (a bounce and two rockings under the holder),
    the tool 30 mm off the centre so that the cut rocks the platform too. With the gap
    sensed, the thesis's holder kept: the three loops together are stable, and the
    simulation in the cut meets no limit the budget did not predict. With absolute
    sensing each pattern's loop meets the rules but the three together are unstable
    (the 330 Hz rocking couples z and the tilt about y; measured: the rejection set's
    pole grows at 34/s, the tracking set's at 1.7/s, and the simulation saturates every
    command): one message, for the kept holder and for the sizing alike."""
    from mechacell.errors import DesignError
    from mechacell.scenarios.awh.chatter import unstable_loops
    from mechacell.scenarios.awh.machine import design_on_machine

    cut, fit = default_process("spindle-demo"), _feet_fit()
    design = design_on_machine([fit], cut, 6000.0, 0.5e-3, lobe_rpm=[6000.0],
                               keep_device=True, sensing="relative",
                               point=(0.0, 0.03))
    assert unstable_loops(design.campaign) == {}
    _events_in_the_cut(design)
    for keep in (True, False):
        with pytest.raises(DesignError, match="the three together are unstable"):
            design_on_machine([fit], cut, 6000.0, 0.5e-3, lobe_rpm=[6000.0],
                              keep_device=keep, sensing="absolute", point=(0.0, 0.03))


@pytest.mark.slow
def test_absolute_sensing_holds_the_workpiece_and_says_where_the_stroke_ends():
    """On the same table and cut, a loop on the platform's motion in space raises the
    lowest border several times over the held holder, where the gap sensors' loop
    cannot; the page says at which depth the stroke runs out."""
    from mechacell.scenarios.awh.machine import design_on_machine

    speeds = np.arange(4500.0, 7501.0, 300.0)
    out = {s: design_on_machine([_fit()], default_process("spindle-demo"), 6000.0,
                                0.5e-3, lobe_rpm=speeds, sensing=s)
           for s in ("relative", "absolute")}
    assert out["relative"].gain.gain("active") < 1.1
    assert out["absolute"].gain.gain("active") > 2
    assert any(n.kind is BEYOND_REACH and n.values["device"] == "holder"
               and n.values["limit"] == "stroke" for n in out["absolute"].notes)


def test_a_holder_no_rule_can_tune_is_one_clear_error(tmp_path):
    """A light fixture (4 kg at 250 Hz) with absolute sensing: the base's mode sits in
    the tracking loop, whose 75° phase margin no catalogue stack keeps, even at 1 Hz.
    One message naming each stack's reason, exit 3, no files."""
    from mechacell.structures import ModalStructure, Mode

    st = ModalStructure((Mode((1.0, 0.0), 250.0, 0.02, 4.0),
                         Mode((1.0, 0.0), 900.0, 0.02, 2.0)), "fixture")
    f = np.arange(20.0, 1500.0, 1.0)
    h = st.frf(f)[:, 0, 0]
    frf = tmp_path / "fixture.csv"
    frf.write_text("freq_hz,re,im\n" + "".join(f"{a:.9g},{b.real:.9g},{b.imag:.9g}\n"
                                               for a, b in zip(f, h, strict=True)))
    r = _run("--frf", frf, "--rpm", 6000, "--depth-mm", 0.5, "--sensing", "absolute",
             "--out", tmp_path / "d")
    assert r.exit_code == 3, r.output
    assert "tune no loop" in r.output and "passed over" in r.output
    assert "Traceback" not in r.output and not (tmp_path / "d").exists()
