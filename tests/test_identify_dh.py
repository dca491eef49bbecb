from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from mechacell.cli.main import app
from mechacell.errors import InputError
from mechacell.robotics import load_robot
from mechacell.robotics.identify import (
    JogData,
    identify_dh,
    read_jog,
    synthetic_jog,
    write_jog,
)
from mechacell.robotics.validation import fk_validation, validation_workflow

TOOL = np.array([0.05, 0.0, 0.03])
ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


@pytest.mark.parametrize("name", ["irb140", "lrmate200ic"])
def test_noise_free_jogs_give_the_exact_fk(name):
    rb = load_robot(name)
    ident = identify_dh(synthetic_jog(rb, tool=TOOL, noise=0.0))
    q = np.random.default_rng(0).uniform(-2, 2, (200, 6))
    truth = replace(rb, tool=TOOL)
    np.testing.assert_allclose(ident.robot.position(q), truth.position(q), atol=1e-9)
    # J2 and J3 are parallel on both robots: reported and warned
    cases = [p.case for p in ident.pairs]
    assert cases[1] == "parallel"
    assert any("axes 2 and 3 are parallel" in w for w in ident.warnings)


@pytest.mark.parametrize("name", ["irb140", "lrmate200ic"])
def test_noisy_jogs_meet_the_mee_goal(name):
    # 0.02 mm measurement noise; goal MEE <= 0.02 mm on the validation trajectories
    rb = load_robot(name)
    truth = replace(rb, tool=TOOL)
    ident = identify_dh(synthetic_jog(rb, tool=TOOL, noise=2e-5, seed=1))
    model = replace(ident.robot, learn=rb.learn, learn_ranges=rb.learn_ranges, hold=rb.hold)
    rows = fk_validation(truth, model)
    assert {r["name"] for r in rows} == {"circle", "spiral", "rectangle", "s-shape"}
    assert max(r["mee_mm"] for r in rows) <= 0.02
    assert max(max(r["mee_low_mm"], r["mee_high_mm"]) for r in rows) <= 0.02
    # the calibrated jog residual is at the noise level (sqrt(3) * 0.02 mm)
    assert ident.rms_after == pytest.approx(np.sqrt(3) * 2e-5, rel=0.15)


def test_workflow_accepts_good_and_rejects_poor_identification():
    rb = load_robot("irb140")
    truth = replace(rb, tool=TOOL)
    good = validation_workflow(truth, synthetic_jog(rb, tool=TOOL, noise=2e-5),
                               threshold_mm=0.02)
    assert good["model"] == "identified"
    poor = validation_workflow(truth, synthetic_jog(rb, tool=TOOL, noise=2e-3),
                               threshold_mm=0.02)
    assert poor["model"] == "reference" and "repeat" in poor["decision"]


def test_jog_file_roundtrip(tmp_path):
    jog = synthetic_jog(load_robot("lrmate200ic"), tool=TOOL, noise=0.0)
    p = tmp_path / "jog.csv"
    write_jog(p, jog)
    back = read_jog(p)
    np.testing.assert_allclose(back.p, jog.p, atol=1e-9)
    np.testing.assert_array_equal(back.joint, jog.joint)


def test_bad_jogs():
    rb = load_robot("irb140")
    jog = synthetic_jog(rb, tool=TOOL, noise=0.0)
    # joint 4 barely moves
    q = jog.q.copy()
    rows = jog.joint == 3
    q[rows, 3] = np.linspace(0, 0.01, rows.sum())
    with pytest.raises(InputError, match="joint 4 barely moved"):
        identify_dh(JogData(jog.joint, q, rb.fk(q)[:, :3, 3], None))
    # tool point on the last axis: collinear points
    on_axis = synthetic_jog(rb, tool=(0.0, 0.0, 0.0), noise=0.0)
    with pytest.raises(InputError, match="tool point on the axis"):
        identify_dh(on_axis)
    with pytest.raises(InputError, match="at least 10"):
        identify_dh(synthetic_jog(rb, tool=TOOL, samples=6))
    q2 = jog.q.copy()
    q2[jog.joint == 1, 0] += np.linspace(0, 0.1, (jog.joint == 1).sum())
    with pytest.raises(InputError, match="joint 1 moves during the jog of joint 2"):
        identify_dh(JogData(jog.joint, q2, jog.p, None))


def test_bad_jog_files(tmp_path):
    p = tmp_path / "j.csv"
    p.write_text("joint,q1,q2,x,y\n1,0,0,1,2\n")
    with pytest.raises(InputError, match="missing column 'z'"):
        read_jog(p)
    p.write_text("joint,q1,q2,x,y,z\n1,0,nan,1,2,3\n")
    with pytest.raises(InputError, match="'q2' row 2 is not finite"):
        read_jog(p)
    p.write_text("joint,q1,q2,x,y,z\n7,0,0,1,2,3\n")
    with pytest.raises(InputError, match="joint numbers 1..2"):
        read_jog(p)


@pytest.mark.parametrize("samples", [15, 30])
def test_a_jog_a_person_records_is_accepted_and_its_expected_error_is_honest(samples):
    """15-30 samples per joint identify the robot with a warning, and the warning's
    expected error (the parameter covariance propagated through the FK) is the true
    error of the identified model within a factor of 2, inside the jogged ranges and
    over the joint limits (3 noise draws, 0.02 mm per coordinate)."""
    rb = load_robot("irb140")
    truth = replace(rb, tool=TOOL)
    rng = np.random.default_rng(7)
    for seed in range(3):
        jog = synthetic_jog(rb, tool=TOOL, samples=samples, noise=2e-5, seed=seed)
        ident = identify_dh(jog, limits=rb.limits)
        assert any("few jog samples" in w and "expect the model to err" in w
                   for w in ident.warnings)
        jogged = np.column_stack([jog.q.min(axis=0), jog.q.max(axis=0)])
        for key, ranges in (("jogged", jogged), ("limits", rb.limits)):
            q = rng.uniform(ranges[:, 0], ranges[:, 1], (2000, 6))
            err = np.linalg.norm(ident.robot.position(q) - truth.position(q), axis=1)
            actual = float(np.sqrt(np.mean(err**2)))
            assert 0.5 < ident.expected_error[key] / actual < 2.0, (key, seed)
    # more samples: no warning, and a smaller expected error
    many = identify_dh(synthetic_jog(rb, tool=TOOL, samples=400, noise=2e-5),
                       limits=rb.limits)
    assert not any("few jog samples" in w for w in many.warnings)
    assert many.expected_error["limits"] < ident.expected_error["limits"]


def test_identify_and_validate_commands_take_a_short_jog(tmp_path):
    import json

    from typer.testing import CliRunner

    from mechacell.cli.main import app

    rb = load_robot("irb140")
    path = tmp_path / "jog.csv"
    write_jog(path, synthetic_jog(rb, tool=TOOL, samples=20, noise=2e-5))
    runner = CliRunner()
    res = runner.invoke(app, ["robot", "identify-dh", str(path), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert any("few jog samples" in w for w in doc["warnings"])
    assert 0 < doc["expected_error_mm"]["jogged"] < doc["expected_error_mm"]["limits"] < 1.0
    res = runner.invoke(app, ["robot", "validate", "irb140", "--jog", str(path), "--json"])
    assert res.exit_code == 0, res.output
    ident = json.loads(res.stdout)["identification"]
    assert ident["expected_error_mm"]["limits"] > 0
    res = runner.invoke(app, ["robot", "validate", "irb140", "--jog", str(path),
                              "--min-samples", "25"])
    assert res.exit_code == 2 and "need at least 25" in res.output
    res = runner.invoke(app, ["robot", "validate", "irb140", "--jog", str(path),
                              "--min-samples", "2"])
    assert res.exit_code == 2 and "--min-samples" in res.output


@pytest.mark.parametrize("samples", [20, 30])
def test_parallel_axes_of_a_short_jog_stay_parallel(tmp_path, samples):
    """Issue 38's UR5 case: jogs of +-15 deg, 20-30 samples a joint at 0.02 mm noise.
    J2-J4 are parallel, but the fit's axes come out up to 0.19 deg apart (their
    uncertainty at such sweeps), and taken as skew they put the common normal tens of
    metres away (d = +-18 m, +-48 m before). Within three standard errors of the fit, or
    with a normal beyond the jog's own size, they are parallel; the oracle is the URDF's
    own chain, which the identified model must follow over the jogged ranges, and the
    written file reads back."""
    from mechacell.robotics.urdf import read_urdf

    ur5 = read_urdf(ROOT / "examples" / "data" / "ur5.urdf", tip="tool0").robot
    home = np.array([0.0, -1.2, 1.0, -1.3, -1.5, 0.3])
    half = np.deg2rad(15.0)
    tool = np.array([0.04, -0.025, 0.1])
    jog = synthetic_jog(ur5, tool=tool, home=home, sweep=[(h - half, h + half) for h in home],
                        samples=samples, noise=2e-5, seed=samples)
    ident = identify_dh(jog, min_sweep=0.1)
    assert [p.case for p in ident.pairs[1:3]] == ["parallel", "parallel"]
    assert np.max(np.abs(ident.robot.d)) < 1.0
    q = np.random.default_rng(1).uniform(home - half, home + half, (200, 6))
    # the jog's tool point is fixed in the last DH frame (synthetic_jog's tool), which
    # this URDF's tool0 turns half a turn
    t = replace(ur5, tool_rotation=np.eye(3)).fk(q)
    truth = t[:, :3, 3] + np.einsum("nij,j->ni", t[:, :3, :3], tool)
    assert np.max(np.linalg.norm(ident.robot.fk(q)[:, :3, 3] - truth, axis=1)) < 2e-4
    path = tmp_path / "j.csv"
    write_jog(path, jog)
    res = runner.invoke(app, ["robot", "identify-dh", str(path), "--min-sweep", "0.1",
                              "--out", str(tmp_path / "r.toml")])
    assert res.exit_code == 0, res.output
    assert load_robot(tmp_path / "r.toml").n_joints == 6
