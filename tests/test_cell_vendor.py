"""A vendor arm whose URDF has no real inertias (the ROS-Industrial KUKA KR16-2 of
rtb-data): refused as it is, planned with the links' inertias from a file and a spindle
mounted across the flange. Oracles: the planar arm's closed-form mass matrix with the
file's masses, the total mass the file gives, and mechacell's own URDF forward kinematics
for the turned tool frame (not pinocchio's)."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner
from vendor_urdfs import ARMS, urdf_path

from mechacell.cell import ArmDynamics
from mechacell.cli.main import app
from mechacell.errors import InputError
from mechacell.robotics.urdf import read_urdf

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "examples" / "data"
DEMO = ROOT / "src" / "mechacell" / "data" / "machining" / "processes" / "spindle-demo.toml"
SIDE = (0.0, math.pi / 2, 0.0)                    # the spindle's axis along tool0's x
TCP = (0.25, 0.0, 0.10)


def _kr16() -> Path:
    return urdf_path(ARMS["kr16"][0])


def test_placeholder_inertias_are_refused_and_a_file_replaces_them():
    with pytest.raises(InputError, match="inertias are placeholders"):
        ArmDynamics.from_urdf(_kr16(), "tool0")
    arm = ArmDynamics.from_urdf(_kr16(), "tool0", inertias=DATA / "kr16_inertias.toml")
    import tomllib

    import pinocchio as pin

    links = tomllib.loads((DATA / "kr16_inertias.toml").read_text())["link"]
    # the moving links' and the spindle's masses (the fixed base's sit on the universe)
    total = pin.computeTotalMass(arm.model)
    assert total == pytest.approx(sum(lk["mass_kg"] for lk in links), rel=1e-12)
    m = arm.mass_matrix([0.0, -1.2, 1.0, 0.0, 1.0, 0.0])
    assert np.all(np.linalg.eigvalsh(m) > 0) and m[0, 0] > 10.0       # kg m², not 0.01


def test_a_link_inertia_file_sets_the_planar_arms_closed_form(tmp_path):
    """The planar arm of tests/test_cell.py with its point masses replaced by the file's
    (5 kg and 9 kg, at new distances): the mass matrix is the closed form with those."""
    from planar_arm import L1, L2, planar_urdf

    planar_urdf(tmp_path)
    m1, m2, r1, r2 = 5.0, 9.0, 0.3, 0.25
    f = tmp_path / "in.toml"
    f.write_text(f'[[link]]\nname = "link1"\nmass_kg = {m1}\ncom_m = [{r1}, 0, 0]\n'
                 "inertia_kgm2 = [1e-9, 1e-9, 1e-9, 0, 0, 0]\n"
                 f'[[link]]\nname = "link2"\nmass_kg = {m2}\ncom_m = [{r2}, 0, 0]\n'
                 "inertia_kgm2 = [1e-9, 1e-9, 1e-9, 0, 0, 0]\n")
    arm = ArmDynamics.from_urdf(tmp_path / "planar.urdf", "tool0", inertias=f)
    q = np.array([0.4, 0.9])
    c2 = math.cos(q[1])
    m = np.array([[m1 * r1**2 + m2 * (L1**2 + r2**2 + 2 * L1 * r2 * c2),
                   m2 * (r2**2 + L1 * r2 * c2)],
                  [m2 * (r2**2 + L1 * r2 * c2), m2 * r2**2]])
    np.testing.assert_allclose(arm.mass_matrix(q), m, rtol=1e-7)
    assert L2 > r2
    f.write_text('[[link]]\nname = "link9"\nmass_kg = 1\ncom_m = [0, 0, 0]\n'
                 "inertia_kgm2 = [1, 1, 1, 0, 0, 0]\n")
    with pytest.raises(InputError, match="no link 'link9'"):
        ArmDynamics.from_urdf(tmp_path / "planar.urdf", "tool0", inertias=f)
    f.write_text('[[link]]\nname = "link1"\nmass_kg = 1\ncom_m = [0, 0, 0]\n'
                 "inertia_kgm2 = [1, 1, 3, 0, 0, 0]\n")
    with pytest.raises(InputError, match="not a body's"):
        ArmDynamics.from_urdf(tmp_path / "planar.urdf", "tool0", inertias=f)


def test_the_turned_tool_frame_is_the_fks_with_the_mount():
    """The tool point and axis of a spindle across the flange: pinocchio's tool frame
    equals mechacell's URDF FK of tool0 composed with the mount (rpy, offset)."""
    arm = ArmDynamics.from_urdf(_kr16(), "tool0", offset=TCP,
                                inertias=DATA / "kr16_inertias.toml", tool_rpy=SIDE)
    robot = read_urdf(_kr16(), tip="tool0").robot
    mount = np.eye(4)
    mount[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]          # Ry(90°)
    mount[:3, 3] = TCP
    for q in np.random.default_rng(1).uniform(-0.6, 0.6, (5, 6)):
        np.testing.assert_allclose(arm.tool_pose(q), robot.fk(q)[0] @ mount, atol=1e-9)


def test_a_slot_on_the_kr16_is_planned_beside_a_fixed_rotation(tmp_path):
    """`cell plan` on the KR16 with the spindle across the flange: every chosen posture
    puts the tool point on the path with the tool axis down (mechacell's FK), the plan's
    smallest depth is at least the best fixed rotation's, and the shallowest posture
    lies below both (what the choice is worth)."""
    out = tmp_path / "traj.csv"
    res = CliRunner().invoke(app, [
        "cell", "plan", str(_kr16()), "--path", str(DATA / "kr16_slot_path.csv"), "--tip",
        "tool0", "--stiffness", str(DATA / "kr16_joint_stiffness.toml"), "--inertias",
        str(DATA / "kr16_inertias.toml"), "--tool-rpy-deg", "0,90,0", "--offset-mm",
        "250,0,100", "--process", str(DEMO), "--rpm", "3000", "--rotations", "12",
        "--scheduler", "serial", "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    robot = read_urdf(_kr16(), tip="tool0").robot
    mount = np.eye(4)
    mount[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]
    mount[:3, 3] = TCP
    rows = list(csv.DictReader(out.open()))
    path = list(csv.DictReader((DATA / "kr16_slot_path.csv").open()))
    assert len(rows) == len(path) == 5 and doc["unreachable"] == []
    for row, point in zip(rows, path, strict=True):
        q = np.array([float(row[n]) for n in doc["joints"]])
        t = robot.fk(q)[0] @ mount
        want = np.array([float(point[c]) for c in ("x_mm", "y_mm", "z_mm")]) * 1e-3
        np.testing.assert_allclose(t[:3, 3], want, atol=1e-6)
        np.testing.assert_allclose(t[:3, 2], [0, 0, -1.0], atol=1e-6)
    assert doc["best_fixed_rotation_depth_mm"] <= doc["min_critical_depth_mm"] * (1 + 1e-9)
    assert doc["shallowest_posture_depth_mm"] < 0.8 * doc["min_critical_depth_mm"]
