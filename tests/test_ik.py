import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from mechacell.cli.main import app
from mechacell.errors import InputError
from mechacell.ik import make_dataset
from mechacell.ik.api import build_model, evaluate_model
from mechacell.ik.metrics import PENALTY_COST, ga_cost, joint_metrics
from mechacell.ik.models import SequentialIK, joint_order, parse_layers
from mechacell.ik.persist import load_model, save_model
from mechacell.ik.refine import solve_poses
from mechacell.ik.training import TrainConfig, tanh_inplace
from mechacell.robotics import load_robot

runner = CliRunner()
FAST = TrainConfig(epochs=40, patience=10)


@pytest.fixture(scope="module")
def robot():
    return load_robot("irb140")


@pytest.fixture(scope="module")
def data(robot):
    return make_dataset(robot, n=1500, seed=0)


@pytest.fixture(scope="module")
def seq_model(data):
    return build_model("sequential-base", 3, "8,8", FAST).fit(data)


def test_parse_layers_and_order():
    assert parse_layers("5,5;6;7,7,7", 3) == [[5, 5], [6], [7, 7, 7]]
    assert parse_layers("5,5", 3) == [[5, 5]] * 3
    assert joint_order(3, "tcp") == [2, 1, 0]
    with pytest.raises(InputError):
        parse_layers("5,x", 3)
    with pytest.raises(InputError):
        parse_layers("5;5", 3)


def test_metrics_closed_forms():
    t = np.array([[0.0], [1.0], [2.0], [3.0]])
    m = joint_metrics(t + 0.1, t)
    assert m["rmse_rad"] == pytest.approx(0.1)
    assert m["maxe_rad"] == pytest.approx(0.1)
    assert m["nrmse"] == pytest.approx(0.1 / 3)
    assert m["r2"] == pytest.approx(1 - 0.04 / 5)
    cost = ga_cost(m, m)
    assert cost == pytest.approx(0.8 * 0.1 / 3 + 0.2 * 0.1 / 3 + 0.1 * 0.04 / 5)
    bad = joint_metrics(t[::-1], t)
    assert ga_cost(bad, m) == PENALTY_COST


def test_the_lm_jacobian_is_the_networks_derivative():
    """The in-place per-sample Jacobian of the LM training against central differences of
    the network's output in its flat parameters (two outputs, three layers)."""
    from mechacell.ik.training import forward_acts, init_weights, jacobian

    rng = np.random.default_rng(0)
    net = init_weights([4, 6, 5, 2], rng)
    x = rng.normal(size=(7, 4))
    w = net.flat()
    h = 1e-6
    for k in range(2):
        jac = jacobian(net, forward_acts(net, x), k)
        fd = np.empty_like(jac)
        for p in range(w.size):
            e = np.zeros_like(w)
            e[p] = h
            fd[:, p] = (net.with_flat(w + e)(x)[:, k] - net.with_flat(w - e)(x)[:, k]) / (2 * h)
        np.testing.assert_allclose(jac, fd, atol=1e-8)


def test_lm_stops_at_the_goal_and_not_before():
    """A smooth target a small net fits well: with a goal LM stops at the first iteration
    whose validation MSE is at or below it; without one it runs on to a lower error."""
    from mechacell.ik.training import goal_mse, train_network

    rng = np.random.default_rng(1)
    x = rng.uniform(-1, 1, (600, 2))
    y = np.sin(1.5 * x[:, :1]) * np.cos(x[:, 1:])
    cfg = TrainConfig(epochs=200, seed=0)
    goal = goal_mse(TrainConfig(goal=1e-3), 1.0)
    assert goal == pytest.approx(1e-6)
    _, capped = train_network([8], x[:400], y[:400], x[400:], y[400:], cfg, goal=goal)
    _, free = train_network([8], x[:400], y[:400], x[400:], y[400:], cfg)
    assert capped[-1] <= goal < min(capped[:-1])
    assert len(capped) < len(free) and min(free) < capped[-1]
    # the goal in joint units is met on every output's range: half ranges 2 and 0.5
    assert goal_mse(TrainConfig(goal=1e-3), [2.0, 0.5]) == pytest.approx(
        0.5 * ((1e-3 / 2) ** 2 + (1e-3 / 0.5) ** 2))


def test_sequential_learns_and_chains(seq_model, data, robot):
    x, q = data.part("test")
    m = joint_metrics(seq_model.predict(x), q)
    assert m["r2"] > 0.99
    assert seq_model.chain_ == [0, 1, 2]


def test_fit_reports_progress_per_network(data):
    seen = {}
    build_model("sequential-tcp", 3, "6", TrainConfig(epochs=5, patience=10)).fit(
        data, progress=lambda k, it, v: seen.setdefault(k, []).append((it, v)))
    assert sorted(seen) == [0, 1, 2]
    for calls in seen.values():
        assert [it for it, _ in calls] == list(range(1, len(calls) + 1))
        assert all(v >= 0 for _, v in calls)


def test_training_is_seeded(data):
    a = build_model("global", 3, "6,6", FAST).fit(data)
    b = build_model("global", 3, "6,6", FAST).fit(data)
    x, _ = data.part("val")
    np.testing.assert_array_equal(a.predict(x), b.predict(x))


def test_save_load_roundtrip_and_refusals(seq_model, data, robot, tmp_path):
    path = save_model(seq_model, tmp_path / "m.npz", robot_toml="x", robot_sha256="abc",
                      dataset_meta=data.meta)
    back, meta = load_model(path)
    x, _ = data.part("test")
    np.testing.assert_array_equal(back.predict(x), seq_model.predict(x))
    with pytest.raises(InputError, match="another robot"):
        load_model(path, robot_sha256="def")
    with pytest.raises(InputError, match="exists"):
        save_model(seq_model, path, robot_toml="x", robot_sha256="abc", dataset_meta={})
    broken = tmp_path / "broken.npz"
    broken.write_bytes(path.read_bytes()[:200])
    with pytest.raises(InputError, match="not a readable"):
        load_model(broken)


def test_refinement_reaches_micrometres_and_flags_outside(seq_model, robot, data):
    x, q = data.part("test")
    poses = robot.fk(robot.full_joints(q[:50]))
    raw = solve_poses(seq_model, robot, poses, refine=False)
    ref = solve_poses(seq_model, robot, poses, refine=True)
    assert np.median(ref.position_error) < 1e-6 < np.median(raw.position_error)
    assert ref.ok.mean() > 0.9
    far = poses[:1].copy()
    far[0, :3, 3] = [2.0, 2.0, 2.0]
    out = solve_poses(seq_model, robot, far, refine=True)
    assert not out.ok[0] and "outside" in out.reason[0]


def test_teacher_choice_validated():
    with pytest.raises(InputError, match="teacher"):
        SequentialIK([[5]] * 3, teacher="oracle")


def test_evaluate_has_thesis_shaped_tables(seq_model, robot, data):
    ev = evaluate_model(seq_model, robot, data)
    assert {"train", "val", "test", "trajectories"} <= ev.keys()
    assert len(ev["trajectories"]) == 12
    assert {"mae_mm", "mse_mm2", "rmse_mm", "maxe_mm"} <= ev["trajectories"][0].keys()


def test_thesis_results_follow_the_scheme():
    from mechacell.ik.thesis import thesis_results

    glob = thesis_results("irb140", "global")
    assert glob["trajectories"]["circle"] == {"mae_mm": 1.07, "mse_mm2": 1.17, "rmse_mm": 1.08,
                                              "maxe_mm": 1.32}
    assert glob["parts"] == {}          # the thesis gives no data-set numbers for it
    assert thesis_results("LRMate200iC", "sequential-tcp")["parts"]["test"]["mse_rad2"] == 2.78e-6
    assert thesis_results("my_arm.toml", "sequential-base") == {}


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """One small model trained through the command, shared by the command tests."""
    model = tmp_path_factory.mktemp("cli") / "m.npz"
    res = runner.invoke(app, ["ik", "train", "irb140", "--layers", "8,8", "--n", "800",
                              "--epochs", "30", "--out", str(model), "--json"])
    return model, res


def test_cli_train(trained):
    model, res = trained
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["out"] == str(model) and model.exists()
    assert out["test"]["rmse_rad"] < 0.1 and out["search"] is None


def test_cli_eval_sets_the_thesis_beside_the_model(trained):
    from mechacell.ik.thesis import thesis_results

    model, _ = trained
    res = runner.invoke(app, ["ik", "eval", str(model), "--json"])
    assert res.exit_code == 0, res.output
    ev = json.loads(res.stdout)
    assert {"mse_rad2", "rmse_rad", "maxe_rad"} <= ev["test"].keys()
    assert {"name", "mae_mm", "mse_mm2", "rmse_mm", "maxe_mm"} <= ev["trajectories"][0].keys()
    # Tables 16-17 of the thesis stand beside ours, for the model's own scheme
    thesis = thesis_results("irb140", ev["scheme"])
    rows = {r["name"]: r for r in ev["tables"]["trajectories"]}
    assert rows.keys() == {"circle", "spiral", "rectangle", "s-shape"}
    assert rows["circle"]["thesis_mae_mm"] == thesis["trajectories"]["circle"]["mae_mm"]
    assert rows["circle"]["mae_mm"] == next(r["mae_mm"] for r in ev["trajectories"]
                                            if r["name"] == "circle" and r["level"] == "nominal")
    test_row = ev["tables"]["parts"][2]
    assert test_row["part"] == "test"
    assert test_row["thesis_mse_rad2"] == thesis["parts"]["test"]["mse_rad2"]
    assert test_row["mse_rad2"] == ev["test"]["mse_rad2"]
    res = runner.invoke(app, ["ik", "eval", str(model)])
    assert res.exit_code == 0
    assert f"({thesis['trajectories']['circle']['mae_mm']:.3g})" in res.output
    assert f"({thesis['parts']['test']['mse_rad2']:.3g})" in res.output
    assert "MAE [mm]" in res.output


def test_cli_solve_refines_and_flags_the_unreachable(trained):
    from mechacell.robotics import rotation_to_quaternion

    model, _ = trained
    rb = load_robot("irb140")
    t = rb.fk(rb.full_joints([[0.2, 0.7, -0.3]]))[0]
    qt = rotation_to_quaternion(t[None, :3, :3])[0]
    pose = ",".join(f"{v:.9f}" for v in [*(t[:3, 3] * 1e3), *qt])
    res = runner.invoke(app, ["ik", "solve", str(model), "--pose", pose, "--refine", "--json"])
    assert res.exit_code == 0, res.output
    sol = json.loads(res.stdout)["solutions"][0]
    assert sol["ok"] and sol["position_error_mm"] < 1e-3
    assert sol["joints_rad"][:3] == pytest.approx([0.2, 0.7, -0.3], abs=1e-6)
    res = runner.invoke(app, ["ik", "solve", str(model), "--pose", "5000,0,0,1,0,0,0",
                              "--json"])
    assert res.exit_code == 0 and not json.loads(res.stdout)["solutions"][0]["ok"]


def test_cli_solve_reads_either_quaternion_order_and_refuses_a_non_unit_one(trained):
    from mechacell.robotics import rotation_to_quaternion

    model, _ = trained
    rb = load_robot("irb140")
    t = rb.fk(rb.full_joints([[0.1, 0.6, -0.2]]))[0]
    w, x, y, z = rotation_to_quaternion(t[None, :3, :3])[0]
    at = [*(t[:3, 3] * 1e3)]

    def solve(values, *extra):
        res = runner.invoke(app, ["ik", "solve", str(model), "--pose",
                                  ",".join(f"{v:.9f}" for v in values), "--refine", "--json",
                                  *extra])
        return res

    first = solve([*at, w, x, y, z])
    ros = solve([*at, x, y, z, w], "--quat-order", "xyzw")
    assert first.exit_code == 0 and ros.exit_code == 0, ros.output
    a, b = (json.loads(r.stdout)["solutions"][0] for r in (first, ros))
    assert a["ok"] and b["ok"] and a["stage"] in ("learned", "numeric")
    assert b["joints_rad"] == pytest.approx(a["joints_rad"], abs=1e-9)
    # a norm of 1.118 is no rounding: refused, not normalised in silence
    bad = solve([*at, 1.0, 0.0, 0.0, 0.5])
    assert bad.exit_code != 0 and "norm 1.11803" in bad.output.replace("\n", "")
    assert "Traceback" not in bad.output
    order = solve([*at, w, x, y, z], "--quat-order", "zyxw")
    assert order.exit_code != 0 and "--quat-order" in order.output


def test_cli_export_is_checked_by_onnxruntime(trained, tmp_path):
    model, _ = trained
    onnx_path = tmp_path / "m.onnx"
    res = runner.invoke(app, ["ik", "export", str(model), "--onnx", str(onnx_path), "--json"])
    assert res.exit_code == 0, res.output
    rep = json.loads(res.stdout)
    assert Path(rep["onnx"]) == onnx_path and onnx_path.exists()
    assert rep["checked"] is True               # onnxruntime is a dependency
    assert rep["max_abs_diff_rad"] < 1e-4
    again = runner.invoke(app, ["ik", "export", str(model), "--onnx", str(onnx_path)])
    assert again.exit_code == 2 and "exists" in again.output


@pytest.mark.parametrize("args, message", [
    (["ik", "solve", "nothing.npz", "--pose", "1,2,3,1,0,0,0"], "not found"),
    (["ik", "train", "irb140", "--scheme", "deep", "--out", "x.npz"], "unknown scheme"),
])
def test_cli_bad_input(args, message, tmp_path):
    res = runner.invoke(app, args)
    assert res.exit_code == 2 and message in res.output


def test_cli_bad_pose(tmp_path, seq_model, data):
    model = save_model(seq_model, tmp_path / "m.npz",
                       robot_toml=(Path(__file__).parents[1] / "src/mechacell/data/robots/"
                                   "irb140.toml").read_text(),
                       robot_sha256=load_robot("irb140").source_hash, dataset_meta=data.meta)
    # units in brackets survive the console (they are not read as markup)
    for pose, msg in (("1,2,3", "7 numbers x,y,z [mm]"), ("1,2,3,0,0,0,0", "non-zero"),
                      ("1,2,nan,1,0,0,0", "finite")):
        res = runner.invoke(app, ["ik", "solve", str(model), "--pose", pose])
        assert res.exit_code == 2 and msg in res.output, res.output


def test_a_pose_whose_orientation_the_held_wrist_cannot_reach_is_never_ok(seq_model, robot,
                                                                         data):
    """Issue 20's case: a valid pose turned about the tool z axis. The position converges
    (the wrist is held, the turn moves no point of the tool), so only the orientation
    check can tell; the answer must say it missed by the turn."""
    from scipy.spatial.transform import Rotation

    _, q = data.part("test")
    poses = robot.fk(robot.full_joints(q[:40]))
    ref = solve_poses(seq_model, robot, poses, refine=True)
    assert ref.ok.mean() > 0.9 and np.rad2deg(ref.orientation_error[ref.ok]).max() <= 0.01
    for turn_deg in (5.0, 10.0, 60.0):
        turned = poses.copy()
        turned[:, :3, :3] = poses[:, :3, :3] @ Rotation.from_euler(
            "z", turn_deg, degrees=True).as_matrix()
        out = solve_poses(seq_model, robot, turned, refine=True)
        assert not out.ok.any()
        # most turned poses leave the learned workspace (its features include the
        # orientation); those inside converge in position and miss by the turn
        conv = np.array(["orientation not reached" in r for r in out.reason])
        assert conv.any() or turn_deg > 30
        np.testing.assert_allclose(np.rad2deg(out.orientation_error[conv]), turn_deg,
                                   atol=0.05)
        raw = solve_poses(seq_model, robot, turned, refine=False)
        assert not raw.ok.any()


def test_the_networks_tanh_is_numpys_to_rounding():
    """The exponential form of tanh the networks run on: within 4e-16 of np.tanh over
    the range a unit sees, the limits exact where the exponential overflows or
    underflows, NaN kept."""
    x = np.concatenate([np.random.default_rng(0).normal(0, 5, 100_000),
                        np.linspace(-40, 40, 8001), [0.0, -0.0, 1e-300, -1e-300]])
    assert np.abs(tanh_inplace(x.copy()) - np.tanh(x)).max() <= 4e-16
    ends = tanh_inplace(np.array([-1e308, -800.0, 800.0, 1e308, -np.inf, np.inf]))
    assert ends.tolist() == [-1.0, -1.0, 1.0, 1.0, -1.0, 1.0]
    assert np.isnan(tanh_inplace(np.array([np.nan])))[0]
