"""Robots from and to URDF (issue 20): exact conversion, round trips, independent FK
oracles (yourdfpy's own scene graph, roboticstoolbox's DH models), refusals."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from mechacell.cli.main import app
from mechacell.errors import InputError
from mechacell.robotics import load_robot
from mechacell.robotics.robot import Robot, rotation_angles
from mechacell.robotics.robot_file import robot_from_toml, robot_to_toml
from mechacell.robotics.urdf import read_urdf, robot_to_urdf

ROOT = Path(__file__).resolve().parent.parent
UR5 = ROOT / "examples" / "data" / "ur5.urdf"
MM = 1e-3


def _same_fk(a: Robot, b: Robot, n: int = 300, seed: int = 0):
    q = np.random.default_rng(seed).uniform(a.limits[:, 0], a.limits[:, 1], (n, a.n_joints))
    ta, tb = a.fk(q), b.fk(q)
    return (float(np.max(np.linalg.norm(ta[:, :3, 3] - tb[:, :3, 3], axis=1))),
            float(np.max(rotation_angles(ta, tb))))


def rtb_robot(model) -> Robot:
    """A roboticstoolbox DH model as a mechacell robot (standard DH, base and tool)."""
    lim = np.array([(-np.pi, np.pi) if lk.qlim is None else lk.qlim for lk in model.links])
    return Robot(model.name, np.array([lk.offset for lk in model.links]),
                 np.array([lk.d for lk in model.links]), np.array([lk.a for lk in model.links]),
                 np.array([lk.alpha for lk in model.links]), lim, base=model.base.A.copy(),
                 tool=model.tool.A[:3, 3].copy(), tool_rotation=model.tool.A[:3, :3].copy())


@pytest.mark.parametrize("name", ["irb140", "lrmate200ic"])
def test_a_urdf_round_trip_keeps_the_fk(name, tmp_path):
    turned = Rotation.from_euler("xyz", [0.3, -0.2, 1.1]).as_matrix()
    rb = replace(load_robot(name), tool=np.array([0.01, -0.02, 0.05]), tool_rotation=turned)
    path = tmp_path / "r.urdf"
    path.write_text(robot_to_urdf(rb))
    back = read_urdf(path).robot
    pos, rot = _same_fk(rb, back)
    assert pos <= 1e-9 * MM and rot <= 1e-12
    # and through the TOML file, tool rotation included
    again = robot_from_toml(robot_to_toml(back), "t")
    pos, rot = _same_fk(rb, again)
    assert pos <= 1e-9 * MM and rot <= 1e-12


@pytest.mark.parametrize("model", ["Puma560", "UR5", "KR5"])
def test_robots_of_another_library_as_toml_and_urdf(model, tmp_path):
    rtb = pytest.importorskip("roboticstoolbox")
    peer = getattr(rtb.models.DH, model)()
    rb = rtb_robot(peer)
    q = np.random.default_rng(1).uniform(rb.limits[:, 0], rb.limits[:, 1], (40, 6))
    ref = np.array([peer.fkine(qi).A for qi in q])
    np.testing.assert_allclose(rb.fk(q), ref, rtol=0, atol=1e-12)
    toml = robot_from_toml(robot_to_toml(rb), "t")
    (tmp_path / "r.urdf").write_text(robot_to_urdf(toml))
    urdf = read_urdf(tmp_path / "r.urdf").robot
    for other in (toml, urdf):
        pos, rot = _same_fk(rb, other)
        assert pos <= 1e-9 * MM and rot <= 1e-12


def test_a_ros_description_equals_its_own_scene_graph():
    """The UR5's URDF (axes along y, rpy origins, two tips): the DH conversion against
    yourdfpy's own forward kinematics, an independent oracle."""
    import yourdfpy

    imp = read_urdf(UR5, tip="tool0")
    assert imp.residual_m < 1e-12 and imp.root == "base_link" and len(imp.joints) == 6
    scene = yourdfpy.URDF.load(str(UR5), load_meshes=False)
    q = np.random.default_rng(2).uniform(-3, 3, (60, 6))
    ref = []
    for qi in q:
        scene.update_cfg(qi)
        ref.append(scene.get_transform("tool0", "base_link"))
    ref = np.array(ref)
    got = imp.robot.fk(q)
    assert np.max(np.abs(got[:, :3, 3] - ref[:, :3, 3])) <= 1e-9 * MM
    assert np.max(rotation_angles(got, ref)) <= 1e-12
    # the other tip is another tool frame on the same flange
    ee = read_urdf(UR5, tip="ee_link").robot
    assert _same_fk(imp.robot, ee)[0] < 1e-12 and _same_fk(imp.robot, ee)[1] > 0.1


def _write(tmp_path, body: str) -> Path:
    p = tmp_path / "x.urdf"
    p.write_text(f'<?xml version="1.0"?><robot name="x">{body}</robot>')
    return p


_REV = '<limit lower="-1" upper="1" effort="0" velocity="0"/>'


@pytest.mark.parametrize("body,match", [
    ('<link name="a"/><link name="b"/><link name="c"/>'
     f'<joint name="j1" type="revolute"><parent link="a"/><child link="b"/>{_REV}</joint>'
     f'<joint name="j2" type="revolute"><parent link="b"/><child link="c"/>{_REV}</joint>'
     f'<joint name="j3" type="revolute"><parent link="a"/><child link="c"/>{_REV}</joint>',
     "closed loop"),
    ('<link name="a"/><link name="b"/><link name="c"/>'
     f'<joint name="j1" type="revolute"><parent link="a"/><child link="b"/>{_REV}</joint>'
     f'<joint name="j2" type="revolute"><parent link="b"/><child link="c"/>{_REV}'
     '<mimic joint="j1"/></joint>', "mimics 'j1'"),
    ('<link name="a"/><link name="b"/>'
     '<joint name="f" type="floating"><parent link="a"/><child link="b"/></joint>',
     "is floating"),
    ('<link name="a"/>'
     f'<joint name="j1" type="revolute"><parent link="a"/><child link="gone"/>{_REV}</joint>',
     "link 'gone', which the file does not define"),
    ('<link name="a"/><link name="b"/>'
     '<joint name="j1" type="revolute"><parent link="a"/><child link="b"/></joint>',
     "has no limits"),
    ('<link name="a"/><link name="b"/>'
     '<joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint>',
     "no moving joint"),
    ("<link", "not well-formed XML"),
])
def test_bad_urdf_files_are_one_clear_message(body, match, tmp_path):
    with pytest.raises(InputError, match=match):
        read_urdf(_write(tmp_path, body))


def test_a_branching_tree_needs_a_tip_that_exists():
    with pytest.raises(InputError, match="branches into 2 tips"):
        read_urdf(UR5)
    with pytest.raises(InputError, match="no link 'flange'"):
        read_urdf(UR5, tip="flange")


def test_urdf_commands(tmp_path):
    runner = CliRunner()
    out = tmp_path / "ur5.toml"
    res = runner.invoke(app, ["robot", "import-urdf", str(UR5), "--tip", "tool0", "--out",
                              str(out), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["dh_residual_mm"] < 1e-9 and doc["tip"] == "tool0"
    res = runner.invoke(app, ["robot", "import-urdf", str(UR5), "--out", str(out)])
    assert res.exit_code == 2 and "exists" in res.output          # never overwritten
    res = runner.invoke(app, ["robot", "import-urdf", str(UR5), "--out",
                              str(tmp_path / "n.toml")])
    assert res.exit_code == 2 and "branches" in res.output
    assert not (tmp_path / "n.toml").exists()
    urdf = tmp_path / "back.urdf"
    res = runner.invoke(app, ["robot", "export-urdf", str(out), "--out", str(urdf), "--json"])
    assert res.exit_code == 0 and json.loads(res.stdout)["round_trip_max_diff"] < 1e-12
    # every robot argument takes the URDF itself
    res = runner.invoke(app, ["robot", "fk", str(urdf), "--joints", "0,0,0,0,0,0", "--json"])
    assert res.exit_code == 0
    pos = np.array(json.loads(res.stdout)["position_mm"])
    np.testing.assert_allclose(pos, [817.25, 191.45, -5.491], atol=1e-9)


def test_a_urdf_robot_goes_through_the_learned_ik(tmp_path):
    """A robot given only as URDF: data set, training (all its joints learned), and
    solve, whose flags judge the full pose."""
    runner = CliRunner()
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(robot_to_urdf(load_robot("irb140")))
    model = tmp_path / "m.npz"
    res = runner.invoke(app, ["ik", "train", str(urdf), "--n", "200", "--epochs", "2",
                              "--out", str(model)])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["ik", "solve", str(model), "--pose",
                              "515,0,712,0.5,0.5,0.5,0.5", "--refine", "--json"])
    assert res.exit_code == 0, res.output
    sol = json.loads(res.stdout)["solutions"][0]
    assert len(sol["joints_rad"]) == 6 and "orientation_error_deg" in sol
    # ok only where both the position and the orientation are within their tolerances
    assert not sol["ok"] or (sol["position_error_mm"] <= 1e-3
                             and sol["orientation_error_deg"] <= 0.01)
