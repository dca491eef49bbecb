import json
import subprocess
import sys
from importlib import resources

import numpy as np
import pytest
from dh_oracle import dh_fk
from typer.testing import CliRunner

from mechacell.cli.main import app
from mechacell.robotics import load_robot
from mechacell.robotics.identify import synthetic_jog, write_jog

runner = CliRunner()


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_fk_json_contract():
    res = run("robot", "fk", "irb140", "--joints", "0,0,0,0,0,0", "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["position_mm"] == pytest.approx([515.0, 0.0, 712.0], abs=1e-9)
    assert np.array(out["rotation"]).shape == (3, 3)
    assert np.linalg.norm(out["quaternion"]) == pytest.approx(1.0)


def test_identify_validate_and_trajectories(tmp_path):
    rb = load_robot("lrmate200ic")
    jog = tmp_path / "jog.csv"
    write_jog(jog, synthetic_jog(rb, tool=(0.05, 0.0, 0.03), noise=2e-5))
    out = tmp_path / "ident.toml"
    res = run("robot", "identify-dh", jog, "--out", out, "--json")
    assert res.exit_code == 0, res.output
    rep = json.loads(res.stdout)
    assert len(rep["dh"]) == 6 and rep["pairs"][1]["case"] == "parallel"
    assert out.exists()
    # never overwrite what is saved
    res = run("robot", "identify-dh", jog, "--out", out)
    assert res.exit_code == 2 and "exists" in res.output
    ref = tmp_path / "ref.toml"
    catalog = resources.files("mechacell") / "data" / "robots" / "lrmate200ic.toml"
    ref.write_text(catalog.read_text() + "\n[tool]\noffset = [50.0, 0.0, 30.0]\n")
    res = run("robot", "validate", ref, "--jog", jog, "--threshold", "0.02", "--json")
    assert res.exit_code == 0, res.output
    rep = json.loads(res.stdout)
    assert rep["model"] == "identified" and rep["max_mee_mm"] <= 0.02
    res = run("robot", "trajectories", "irb140", "--plot", tmp_path / "t.png", "--json")
    assert res.exit_code == 0, res.output
    assert len(json.loads(res.stdout)["trajectories"]) == 12
    assert (tmp_path / "t.png").stat().st_size > 1000


def test_ik_dataset_command(tmp_path):
    res = run("ik", "dataset", "irb140", "--n", "500", "--seed", "1", "--out",
              tmp_path / "d.npz", "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["train"] == 350
    res = run("ik", "dataset", "irb140", "--n", "500", "--out", tmp_path / "d.npz")
    assert res.exit_code == 2 and "exists" in res.output


@pytest.mark.parametrize("args, message", [
    (["robot", "fk", "irb140", "--joints", "0,0,0"], "has 6 joints"),
    (["robot", "fk", "irb140", "--joints", "0,0,nan,0,0,0"], "finite"),
    (["robot", "fk", "irb140", "--joints", "9,0,0,0,0,0"], "outside its limits"),
    (["robot", "fk", "nosuchrobot", "--joints", "0"], "neither a catalog name"),
    (["ik", "dataset", "irb140", "--n", "3", "--out", "x.npz"], "n must be"),
])
def test_bad_input_exits_2_without_traceback(args, message):
    proc = subprocess.run([sys.executable, "-m", "mechacell.cli.main", *args],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr


def test_bad_robot_file_min_above_max(tmp_path):
    p = tmp_path / "r.toml"
    p.write_text('name = "x"\n[[joint]]\na = 100.0\nlimits = [1.0, -1.0]\n')
    res = run("robot", "fk", p, "--joints", "0")
    assert res.exit_code == 2 and "joint[1]" in res.output


def test_fk_of_a_joints_file_is_the_poses_file_ik_solve_reads(tmp_path):
    """``robot fk --joints-file``: every row's pose as the textbook DH product gives it
    (1e-9 mm; the quaternion as SciPy's), the same on stdout and in ``--out``, and a
    file ``ik solve --poses`` reads and solves back to the same poses."""
    from scipy.spatial.transform import Rotation

    rb = load_robot("irb140")
    # J1-J3 in the middle 80 % of the ranges the robot file's model learns (the file is
    # tested here, not the solver at a limit), J4-J6 where it holds them
    mid, half = rb.learn_ranges.mean(axis=1), 0.4 * np.ptp(rb.learn_ranges, axis=1)
    q = rb.full_joints(np.random.default_rng(3).uniform(mid - half, mid + half, (40, 3)))
    qfile = tmp_path / "q.csv"
    # columns in another order, an extra one, a comment and a blank line: read by name
    rows = "\n".join(",".join(f"{v:.17g}" for v in [k, *r[::-1]]) for k, r in enumerate(q))
    qfile.write_text("# joints\nid,q6,q5,q4,q3,q2,q1\n" + rows + "\n\n")
    res = run("robot", "fk", "irb140", "--joints-file", qfile, "--out", tmp_path / "p.csv")
    assert res.exit_code == 0, res.output
    text = (tmp_path / "p.csv").read_text()
    assert text.splitlines()[0] == "x,y,z,qw,qx,qy,qz"
    poses = np.loadtxt(tmp_path / "p.csv", delimiter=",", skiprows=1)
    t = dh_fk(rb, q)
    assert np.max(np.abs(poses[:, :3] - t[:, :3, 3] * 1e3)) <= 1e-9
    xyzw = Rotation.from_matrix(t[:, :3, :3]).as_quat()
    quat = np.c_[xyzw[:, 3:], xyzw[:, :3]] * np.sign(xyzw[:, 3:])
    assert np.max(np.abs(poses[:, 3:] - quat)) <= 1e-12
    piped = run("robot", "fk", "irb140", "--joints-file", qfile)
    assert piped.exit_code == 0 and piped.stdout == text
    js = json.loads(run("robot", "fk", "irb140", "--joints-file", qfile, "--json").stdout)
    assert js["n"] == 40 and np.allclose(js["poses"], poses, rtol=0, atol=1e-12)
    model = tmp_path / "m.npz"
    # a few seconds' model: the solve's numeric stage makes up what it misses
    assert run("ik", "train", "irb140", "--n", "300", "--epochs", "5", "--out", model,
               "--json").exit_code == 0
    res = run("ik", "solve", model, "--poses", tmp_path / "p.csv", "--refine", "--json")
    assert res.exit_code == 0, res.output
    sols = json.loads(res.stdout)["solutions"]
    assert all(s["ok"] for s in sols), [s for s in sols if not s["ok"]][:3]
    back = dh_fk(rb, [s["joints_rad"] for s in sols])
    assert np.max(np.abs(back[:, :3, 3] * 1e3 - poses[:, :3])) <= 1e-3
