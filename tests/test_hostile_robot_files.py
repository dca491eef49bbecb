"""Issue 39's robot-file defects, each the exact input that broke: the exit code, the
message's key words, and that nothing was written where nothing should be."""

from __future__ import annotations

import json
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from typer.testing import CliRunner

from mechacell.cli.main import app

UR5 = Path(__file__).resolve().parents[1] / "examples" / "data" / "ur5.urdf"
runner = CliRunner()


def _urdf(tmp_path, old: str, new: str) -> Path:
    text = UR5.read_text()
    assert old in text
    path = tmp_path / "bad.urdf"
    path.write_text(text.replace(old, new, 1))
    return path


def _import(urdf: Path, out: Path, *extra):
    return runner.invoke(app, ["robot", "import-urdf", str(urdf), "--tip", "tool0", "--out",
                               str(out), *extra])


@pytest.mark.parametrize("old, new, words", [
    ('xyz="0.0 0.0 0.089159"', 'xyz="nan 0 0.3"', ["shoulder_pan_joint", "non-finite"]),
    ('xyz="0.0 0.0 0.089159"', 'xyz="1e6 0 0"', ["shoulder_pan_joint", "beyond 100 m"]),
    ('<joint name="elbow_joint"', '<joint name="shoulder_lift_joint"',
     ["two joints", "shoulder_lift_joint"]),
    ('<link name="ee_link"/>', '<link name="tool0"/>', ["two links", "tool0"]),
    ('lower="-3.141592653589793"', 'lower="nan"', ["elbow_joint", "limits"]),
])
def test_a_broken_urdf_is_refused_naming_the_joint(tmp_path, old, new, words):
    out = tmp_path / "r.toml"
    res = _import(_urdf(tmp_path, old, new), out)
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output
    said = " ".join(res.output.split())
    bare = "".join(res.output.split())          # rich wraps anywhere, even inside a path
    for w in words:
        assert "".join(w.split()) in bare, said
    assert not out.exists()


def test_a_hostile_name_gives_a_robot_file_the_other_commands_read(tmp_path):
    out = tmp_path / "r.toml"
    name = 'a"b\\\n\x01'
    res = _import(UR5, out, "--name", name)
    assert res.exit_code == 0, res.output
    assert tomllib.loads(out.read_text())["name"] == name
    res = runner.invoke(app, ["robot", "fk", str(out), "--joints", "0,0,0,0,0,0", "--json"])
    assert res.exit_code == 0, res.output


def test_a_hostile_name_gives_a_well_formed_urdf(tmp_path):
    toml = tmp_path / "r.toml"
    assert _import(UR5, toml, "--name", "a<b&\"c'>]]>--").exit_code == 0
    urdf = tmp_path / "r.urdf"
    res = runner.invoke(app, ["robot", "export-urdf", str(toml), "--out", str(urdf), "--json"])
    assert res.exit_code == 0, res.output
    root = ET.parse(urdf).getroot()                      # well formed
    assert root.get("name") == "a<b&\"c'>]]>--"
    assert json.loads(res.stdout)["round_trip_max_diff"] < 1e-9


@pytest.mark.parametrize("command, out", [("import-urdf", "r.urdf"),
                                          ("export-urdf", "i.toml")])
def test_an_output_named_for_another_format_is_refused(tmp_path, command, out):
    path = tmp_path / out
    args = ([str(UR5), "--tip", "tool0"] if command == "import-urdf" else ["irb140"])
    res = runner.invoke(app, ["robot", command, *args, "--out", str(path)])
    said = " ".join(res.output.split())          # rich wraps at the terminal's width
    assert res.exit_code == 2 and "must end in" in said, res.output
    assert not path.exists()


@pytest.mark.parametrize("content, words", [
    (b"\x00\x01\x02binary", ["binary file"]),
    (b"hello world\n", ["not well-formed XML", "line 1"]),
    (b'<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY a "aaaa"><!ENTITY b "&a;&a;">]>\n'
     b'<robot name="&b;"><link name="l"/></robot>', ["DTDs and entities are refused"]),
    (b'<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>\n'
     b'<robot name="&x;"><link name="l"/></robot>', ["DTDs and entities are refused"]),
    (UR5.read_bytes().replace(b'<robot name="ur5">',
                              b'<robot name="ur5" xmlns="http://example.org/urdf">'),
     ["namespace", "http://example.org/urdf", "remove the xmlns"]),
    (b'<robot name="a"><link name="b"></robot>', ["not well-formed", "mismatched tag"]),
    (b"<sdf/>", ["root element is <sdf>, not <robot>"]),
])
def test_a_file_that_is_not_a_urdf_says_what_is_wrong(tmp_path, content, words):
    path = tmp_path / "x.urdf"
    path.write_bytes(content)
    out = tmp_path / "r.toml"
    res = _import(path, out)
    said = " ".join(res.output.split())
    assert res.exit_code == 2 and "TypeError" not in said and "root:" not in said, said
    for w in words:
        assert w in said, said
    assert not out.exists()


def test_a_prismatic_joint_takes_millimetres_at_the_command_line(tmp_path):
    import dataclasses as dc

    import numpy as np

    from mechacell.robotics import load_robot, robot_to_toml

    rb = load_robot("irb140")
    limits = rb.limits.copy()
    limits[5] = (0.0, 0.2)                               # 0-200 mm of travel
    rb = dc.replace(rb, prismatic=np.array([False] * 5 + [True]), limits=limits)
    path = tmp_path / "p.toml"
    path.write_text(robot_to_toml(rb))

    def tip(travel):
        res = runner.invoke(app, ["robot", "fk", str(path), "--joints",
                                  f"0,0,0,0,0,{travel}", "--json"])
        assert res.exit_code == 0, res.output
        return np.array(json.loads(res.stdout)["position_mm"])

    assert np.linalg.norm(tip(100) - tip(0)) == pytest.approx(100.0, rel=1e-12)
    res = runner.invoke(app, ["robot", "fk", str(path), "--joints", "0,0,0,0,0,300"])
    said = " ".join(res.output.split())
    assert res.exit_code == 2 and "300 mm is outside its limits [0, 200] mm" in said, said


def test_a_jog_in_metres_is_warned_about(tmp_path):
    import csv

    rows = list(csv.reader((UR5.parent / "demo_arm_jog.csv").open()))
    cols = [rows[0].index(c) for c in ("x", "y", "z")]
    path = tmp_path / "jog_m.csv"
    with path.open("w", newline="") as f:
        csv.writer(f).writerows([rows[0]] + [[str(float(v) / 1e3) if k in cols else v
                                              for k, v in enumerate(r)] for r in rows[1:]])
    res = runner.invoke(app, ["robot", "identify-dh", str(path), "--json"])
    assert res.exit_code == 0, res.output
    warned = json.loads(res.stdout)["warnings"]
    assert warned and "in metres?" in warned[0]
    res = runner.invoke(app, ["robot", "identify-dh", str(UR5.parent / "demo_arm_jog.csv"),
                              "--json"])
    assert not any("metres" in w for w in json.loads(res.stdout)["warnings"])
