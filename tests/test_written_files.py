"""Every kind of file mechacell writes, written with hostile strings (quotes, backslashes,
newlines, control characters, XML's and TOML's own syntax) as names and comments, and read
back: by mechacell's readers, and by the standard library's TOML and XML parsers as the
independent judge of whether the file is well formed."""

from __future__ import annotations

import dataclasses as dc
import tomllib
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mechacell.devices.awh import AWH
from mechacell.devices.awh.params import awh_device_toml
from mechacell.devices.spindle.model import SpindleAxis
from mechacell.devices.spindle.params import device_toml
from mechacell.piezo.prandtl_ishlinskii import PIHysteresis
from mechacell.robotics import load_robot, robot_to_toml
from mechacell.robotics.robot_file import robot_from_toml
from mechacell.robotics.urdf import read_urdf, robot_to_urdf
from mechacell.structures import ModalStructure, Mode, load_structure, structure_toml

# what has broken files before, and anything else but lone surrogates (not text)
NASTY = ['a"b\\', "a\nb", "\x01", "a<b&\"c'>]]>--", "-->", "x = 1\n[joint]", "''' \"\"\"",
         "\u2028\u0085é中", "#", "\t", "\r\n\r", "\x7f"]
TEXT = st.one_of(st.sampled_from(NASTY),
                 st.text(st.characters(blacklist_categories=("Cs",)), min_size=1,
                         max_size=24))
SETTINGS = settings(max_examples=25, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


def _xml_text(s: str) -> str:
    """What XML can hold of ``s`` (no control character but tab and line ends, and the
    parser reads a raw line end in an attribute as a space... our writer escapes them)."""
    return "".join(ch if ch in "\t\n\r" or ord(ch) >= 0x20 else f"\\u{ord(ch):04X}" for ch in s)


@SETTINGS
@given(name=TEXT, comment=TEXT)
def test_robot_files_keep_any_name_and_comment(name, comment):
    rb = dc.replace(load_robot("irb140"), name=name)
    text = robot_to_toml(rb, comment)
    assert tomllib.loads(text)["name"] == name
    back = robot_from_toml(text, "t")
    assert back.name == name
    q = np.full((1, rb.n_joints), 0.3)
    assert np.allclose(back.fk(q), rb.fk(q), atol=1e-12)


@SETTINGS
@given(name=TEXT)
def test_urdf_files_keep_any_name_and_stay_well_formed(tmp_path_factory, name):
    rb = dc.replace(load_robot("irb140"), name=name)
    text = robot_to_urdf(rb)
    root = ET.fromstring(text.encode())                 # well formed, one root
    assert root.tag == "robot" and root.get("name") == _xml_text(name)
    assert [c.tag for c in root].count("joint") == rb.n_joints + 1   # nothing injected
    path = tmp_path_factory.mktemp("u") / "r.urdf"
    path.write_text(text, encoding="utf-8")
    back = read_urdf(path, tip="tool0").robot
    q = np.full((1, rb.n_joints), 0.3)
    assert np.allclose(back.fk(q), rb.fk(q), atol=1e-9)


@SETTINGS
@given(name=TEXT, point=TEXT, comment=TEXT)
def test_structure_files_keep_any_name_point_and_comment(tmp_path_factory, name, point,
                                                         comment):
    s = ModalStructure([Mode((1.0, 0.0), 900.0, 0.02, 5.0, shape=((point, 1.0),)),
                        Mode((0.6, 0.8), 1300.0, 0.03, 2.0)], name=name)
    path = tmp_path_factory.mktemp("s") / "s.toml"
    path.write_text(structure_toml(s, [comment]), encoding="utf-8")
    back = load_structure(path)
    assert back.name == name
    assert back.modes[0].shape == ((point, 1.0),)
    assert [m.freq_hz for m in back.modes] == [900.0, 1300.0]
    assert np.allclose(back.modes[1].unit, (0.6, 0.8))


@SETTINGS
@given(name=TEXT, comment=TEXT)
def test_device_files_keep_any_name_and_comment(tmp_path_factory, name, comment):
    folder = tmp_path_factory.mktemp("d")
    axis = dc.replace(SpindleAxis.from_file(), name=name)
    path = folder / "spindle.toml"
    path.write_text(device_toml(axis, "pst150-10-40-vs15", "svr150-3", [comment]), encoding="utf-8")
    back = SpindleAxis.from_file(path)
    assert back.name == name
    assert back.primary_mass == axis.primary_mass
    awh = dc.replace(AWH.from_file(), name=name)
    path = folder / "awh.toml"
    path.write_text(awh_device_toml(awh, "pst1000-25-40-vs35", "hv1000", [comment]),
                    encoding="utf-8")
    back = AWH.from_file(path)
    assert back.name == name and back.radius == awh.radius


@SETTINGS
@given(comment=TEXT)
def test_a_hysteresis_section_keeps_any_comment(comment):
    pi = PIHysteresis(np.array([0.0, 10.0, 20.0]), np.array([1.0, 0.2, 0.1]))
    data = tomllib.loads(pi.toml_section(comment))["hysteresis"]
    assert data["model"] == "pi" and data["thresholds_v"] == [0.0, 10.0, 20.0]
    assert data["weights"] == [1.0, 0.2, 0.1]


@pytest.mark.parametrize("comment", ["a\nname = 'x'", "b\r[joint]", "c\x00d"])
def test_a_comment_cannot_add_keys(comment):
    text = robot_to_toml(load_robot("irb140"), comment)
    data = tomllib.loads(text)
    assert "x" not in data and data["name"] == "ABB IRB 140"


@SETTINGS
@given(text=TEXT)
def test_c_identifiers_are_refused_or_plain_identifiers(text):
    """Any string as an export's prefix is refused, or is a plain C identifier (a trailing
    newline once passed: ``$`` matches before it); block names always become distinct
    identifiers."""
    import re

    from mechacell.codegen.emit import c_idents, check_prefix
    from mechacell.errors import InputError

    plain = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
    try:
        assert plain.fullmatch(check_prefix(text))
    except InputError:
        pass
    for name in ("abc\n", "a\nb", "x;int y", "/*", "é"):
        with pytest.raises(InputError):
            check_prefix(name)
    idents = c_idents([text, text, "int", ""])
    assert len(set(idents)) == 4 and all(plain.fullmatch(i) for i in idents)
