"""IK along a path (issue 20): turn joints unwrapped, the tool-axis turn chosen along the
whole path, and no answer that jumps between neighbours unless the path must."""

from __future__ import annotations

import itertools
import json
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from mechacell.cli.main import app
from mechacell.ik.api import build_model, dataset_for
from mechacell.ik.path import JUMP, TURN_STEP, solve_path, unwrap_turns, viterbi
from mechacell.ik.refine import solve_poses
from mechacell.ik.tool_axis import solve_tool_axis_free
from mechacell.ik.training import TrainConfig
from mechacell.robotics import load_robot
from mechacell.robotics.robot import learning_every_joint

runner = CliRunner()


def _brute_force(score, window):
    """Every sequence of candidates, scored as the recursion means to: the summed score,
    TURN_STEP per index step within the window, JUMP per step beyond it."""
    n, k = score.shape
    best, arg = -np.inf, None
    for seq in itertools.product(range(k), repeat=n):
        total = sum(score[i, j] for i, j in enumerate(seq))
        for a, b in itertools.pairwise(seq):
            d = min(abs(a - b), k - abs(a - b))
            total -= TURN_STEP * d if d <= window else JUMP
        if total > best:
            best, arg = total, seq
    return best, arg


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 4), st.integers(3, 6), st.integers(1, 2), st.integers(0, 10**6))
def test_the_path_recursion_finds_the_best_sequence(n, k, window, seed):
    rng = np.random.default_rng(seed)
    score = rng.normal(size=(n, k))
    score[rng.random((n, k)) < 0.3] = -np.inf      # turns that are no answer
    score[:, rng.integers(k)] = rng.normal(size=n)  # every pose keeps one answer
    pick, jumps = viterbi(score, window)
    best, _ = _brute_force(score, window)
    steps = [min(abs(a - b), k - abs(a - b)) for a, b in itertools.pairwise(pick)]
    got = sum(score[i, j] for i, j in enumerate(pick)) - sum(
        TURN_STEP * d if d <= window else JUMP for d in steps)
    assert got == pytest.approx(best, rel=1e-12, abs=1e-9)
    assert jumps == [i + 1 for i, d in enumerate(steps) if d > window]


def test_a_pose_without_answers_breaks_the_path_and_the_rest_starts_afresh():
    score = np.array([[0.0, 5.0, -np.inf, 0.0],
                      [-np.inf] * 4,
                      [0.0, -np.inf, 0.0, 9.0]])
    pick, jumps = viterbi(score, 1)
    assert pick.tolist() == [1, 0, 3] and jumps == []


def _irb140_6():
    return learning_every_joint(load_robot("irb140"))


def test_turn_joints_are_unwrapped_within_their_limits_and_jumps_said():
    rb = _irb140_6()            # J6 limits +-2 pi, J4 +-pi
    q = np.zeros((5, 6))
    q[:, 5] = np.deg2rad([170, 178, -176, -170, -160])      # J6 through its window's seam
    q[:, 3] = np.deg2rad([170, 178, -176, -170, -160])      # J4 too, but its limits are one turn
    out, jumps = unwrap_turns(rb, q)
    np.testing.assert_allclose(np.rad2deg(out[:, 5]), [170, 178, 184, 190, 200])
    np.testing.assert_allclose(out[:, 3], q[:, 3])          # no copy within +-180 deg
    assert jumps == [2]
    # the same poses: a revolute joint's FK has period 2 pi
    np.testing.assert_allclose(rb.fk(out), rb.fk(q), atol=1e-12)
    # rows without joints are skipped, not taken as the previous answer
    q[2] = np.nan
    out, _ = unwrap_turns(rb, q)
    assert np.isnan(out[2]).all() and np.rad2deg(out[3, 5]) == pytest.approx(190)


@pytest.fixture(scope="module")
def flange_model():
    rb = load_robot("irb140")
    model = build_model("wrist", 6, "12,12", TrainConfig(epochs=60), robot=rb)
    ds = dataset_for(model, rb, n=2000, seed=1)
    model.fit(ds)
    model.dataset_meta = ds.meta
    return model


def _circle(robot, q0, n=160, radius=0.06):
    p0 = robot.fk(np.asarray(q0, dtype=float)[None])[0]
    u = np.linspace(0, 2 * np.pi, n, endpoint=False)
    poses = np.repeat(p0[None], n, axis=0)
    poses[:, 1, 3] += radius * (np.cos(u) - 1)
    poses[:, 2, 3] += radius * np.sin(u)
    return poses


def test_a_path_through_the_wrist_windows_seam_stays_continuous(flange_model):
    model = flange_model
    rb = model.learning_robot
    t = np.linspace(0, 1, 61)
    q = np.column_stack([0.2 + 0.1 * t, 0.6 + 0 * t, -0.3 + 0.2 * t, 0.5 + 0 * t,
                         0.8 + 0 * t, np.deg2rad(150 + 60 * t)])
    poses = rb.fk(q)
    alone = solve_poses(model, rb, poses, refine=True)
    assert np.max(np.abs(np.diff(alone.q[:, 5]))) > np.pi     # the window's seam
    along = solve_path(model, rb, poses, refine=True)
    assert along.solutions.ok.all() and along.turn_jumps == []
    np.testing.assert_allclose(along.solutions.q, q, atol=1e-9)
    assert np.rad2deg(along.step.max()) < 1.01


def test_a_spindle_along_the_flange_keeps_its_turn_along_the_path(flange_model):
    """With the tool axis along the flange's, the turn is J6 alone and leaves the
    manipulability as it is: pose by pose the choice hops, along the path it holds."""
    model = flange_model
    rb = model.learning_robot
    poses = _circle(rb, [0.1, 0.5, -0.2, 0.3, 0.9, 0.2])
    alone = solve_tool_axis_free(model, rb, poses, refine=True, n_angles=90)
    assert np.max(np.abs(np.angle(np.exp(1j * np.diff(alone.angle))))) > np.pi / 2
    along = solve_path(model, rb, poses, refine=True, tool_axis_free=True, n_angles=90)
    sol = along.solutions
    assert sol.ok.all() and along.axis_jumps == [] and along.turn_jumps == []
    assert np.ptp(along.tool_axis.angle) == 0
    assert np.rad2deg(along.step.max()) < 1.0
    reached = rb.fk(sol.q)
    np.testing.assert_allclose(reached[:, :3, 3], poses[:, :3, 3], atol=1e-9)
    assert np.min(np.einsum("ni,ni->n", reached[:, :3, 2], poses[:, :3, 2])) > 1 - 1e-12


def test_a_spindle_across_the_flange_follows_the_dexterous_turn_in_small_steps():
    rb = replace(load_robot("irb140"), tool=np.array([0.12, 0.0, 0.08]),
                 tool_rotation=Rotation.from_euler("y", 90, degrees=True).as_matrix())
    model = build_model("wrist", 6, "12,12", TrainConfig(epochs=60), robot=rb)
    model.fit(dataset_for(model, rb, n=2000, seed=1))
    rw = model.learning_robot
    poses = _circle(rw, [0.1, 0.5, -0.2, 0.3, 0.9, 0.2], n=80)
    step = np.deg2rad(4.0)
    along = solve_path(model, rw, poses, refine=True, tool_axis_free=True, n_angles=90,
                       max_turn_step=step)
    assert along.solutions.ok.all() and along.axis_jumps == []
    assert np.max(np.abs(np.angle(np.exp(1j * np.diff(along.tool_axis.angle))))) <= \
        step + 1e-9
    assert np.rad2deg(along.step.max()) < 5
    # the path gives up little dexterity for its continuity
    alone = solve_tool_axis_free(model, rw, poses, refine=True, n_angles=90)
    assert np.mean(along.tool_axis.manipulability) >= 0.9 * np.mean(alone.manipulability)


def test_cli_solves_a_path(flange_model, tmp_path):
    from mechacell.ik.persist import save_model
    from mechacell.robotics.robot import rotation_to_quaternion
    from mechacell.robotics.robot_file import read_robot_text

    model = flange_model
    path = save_model(model, tmp_path / "m.npz", robot_toml=read_robot_text("irb140")[0],
                      robot_sha256=load_robot("irb140").source_hash,
                      dataset_meta=model.dataset_meta)
    poses = _circle(model.learning_robot, [0.1, 0.5, -0.2, 0.3, 0.9, 0.2], n=24)
    quat = rotation_to_quaternion(poses[:, :3, :3])
    lines = ["x,y,z,qw,qx,qy,qz"] + [",".join(f"{v:.12g}" for v in
                                             np.r_[p[:3, 3] * 1e3, qq])
                                    for p, qq in zip(poses, quat, strict=True)]
    (tmp_path / "path.csv").write_text("\n".join(lines) + "\n")
    res = runner.invoke(app, ["ik", "solve", str(path), "--poses", str(tmp_path / "path.csv"),
                              "--refine", "--path", "--tool-axis-free", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert all(s["ok"] for s in out["solutions"])
    (p,) = out["paths"]
    assert p["turn_jumps"] == [] and p["axis_jumps"] == []
    assert p["largest_joint_step_deg"] == max(s["joint_step_deg"] for s in out["solutions"])
    assert len({s["tool_axis_angle_deg"] for s in out["solutions"]}) == 1
    res = runner.invoke(app, ["ik", "solve", str(path), "--poses", str(tmp_path / "path.csv"),
                              "--path", "--tool-axis-free", "--max-turn-step-deg", "0"])
    assert res.exit_code == 2 and "--max-turn-step-deg" in res.output


def test_a_turn_step_beyond_half_a_turn_allows_every_step_and_returns_at_once():
    score = np.random.default_rng(4).normal(size=(50, 8))
    pick, jumps = viterbi(score, 10**9)
    assert np.array_equal(pick, np.argmax(score, axis=1)) and jumps == []
