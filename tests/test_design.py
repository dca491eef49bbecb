"""``mechacell design spindle``: a measured tool point in, one page and its numbers out."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest
from typer.testing import CliRunner

from mechacell.cli.main import app
from mechacell.devices.spindle import SpindleAxis
from mechacell.structures import load_structure

TAP = Path(__file__).resolve().parent.parent / "examples" / "data" / "tap_spindle.csv"


def _run(*args):
    return CliRunner().invoke(app, ["design", "spindle", *map(str, args)])


@pytest.mark.slow
def test_design_spindle_writes_the_page_the_numbers_and_a_structure_file(tmp_path):
    out = tmp_path / "d"
    r = _run("--tap-test", TAP, "--band", "10,800", "--rpm", 6000, "--depth-mm", 1,
             "--lobe-rpm", "3000:9000:300", "--keep-device", "--out", out, "--json")
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    assert json.loads((out / "design.json").read_text())["budget"] == res["budget"]
    modes = [m["freq_hz"] for m in res["structure"]["modes"]]
    assert modes == pytest.approx([73.0, 410.0], rel=0.005)
    assert load_structure(out / "structure.toml").modes[0].freq_hz == pytest.approx(modes[0])
    assert set(res["budget"]["usage_pct"]) == {"stroke", "voltage", "current",
                                               "current_step", "force", "tension"}
    assert "current" in res["budget"]["exceeded"]            # 60 mA at 400 Hz
    assert any(r["code"] == "design.over_limit" and r["values"]["limit"] == "current"
               for r in res["note_records"])
    assert set(res["lobes"]["configurations"]) == {"absent", "passive", "active (pd)"}
    page = (out / "report.html").read_text()
    assert page.count("data:image/png") == 3 and "Budget at 6000 rpm" in page
    kept = SpindleAxis.from_file(out / "device.toml")
    proto = SpindleAxis.from_file().with_primary(*_first_mode(out))
    assert res["sizing"] is None and replace(kept, name=proto.name) == proto
    again = _run("--tap-test", TAP, "--rpm", 6000, "--depth-mm", 1, "--out", out)
    assert again.exit_code == 2 and "holds files" in " ".join(again.output.split())


def _first_mode(out):
    m = load_structure(out / "structure.toml").modes[0]
    return m.mass_kg, m.stiffness, m.damping


@pytest.mark.slow
def test_design_spindle_sizes_a_device_within_its_limits(tmp_path):
    """A light cut on the demo tool point: the sizing picks a catalogue stack, amplifier
    and mass within 80 % of every limit; the device file it writes reads back to it, and
    the budget at the designed loop's containment is reported with it."""
    out = tmp_path / "d"
    r = _run("--tap-test", TAP, "--band", "10,800", "--rpm", 6000, "--depth-mm", 0.1,
             "--lobe-rpm", "4000:8000:1000", "--out", out, "--json")
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    pick = res["sizing"]["chosen"]
    chosen = [c for c in res["sizing"]["candidates"] if c["actuator"] == pick["actuator"]
              and c["amplifier"] == pick["amplifier"] and c["mass_kg"] == pick["mass_kg"]]
    assert max(chosen[0]["usage_pct"].values()) <= 80
    dev = SpindleAxis.from_file(out / "device.toml")
    assert dev.absorber_mass == pick["mass_kg"]
    assert res["device"]["absorber_mass_kg"] == pick["mass_kg"]
    assert "Sizing" in (out / "report.html").read_text()


def test_design_spindle_refuses_bad_input_before_any_work(tmp_path):
    r = _run("--rpm", 6000, "--depth-mm", 1, "--out", tmp_path / "a")
    assert r.exit_code == 2 and "--tap-test FILE or --frf FILE" in r.output
    r = _run("--tap-test", TAP, "--frf", TAP, "--rpm", 6000, "--depth-mm", 1, "--out",
             tmp_path / "b")
    assert r.exit_code == 2
    r = _run("--tap-test", TAP, "--rpm", "nan", "--depth-mm", 1, "--out", tmp_path / "c")
    assert r.exit_code == 2 and "--rpm must be a finite number > 0" in " ".join(r.output.split())
    r = _run("--tap-test", TAP, "--rpm", 6000, "--depth-mm", 1, "--method", "x", "--out",
             tmp_path / "d")
    assert r.exit_code == 2
    r = _run("--tap-test", TAP, "--rpm", 6000, "--depth-mm", 1, "--modes", "5000", "--out",
             tmp_path / "e")
    assert r.exit_code == 2 and "no stable pole" in r.output
    assert not (tmp_path / "e").exists()
