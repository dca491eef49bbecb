import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import rich_input, true_model
from typer.testing import CliRunner

from mechacell import __version__
from mechacell.cli.main import app

runner = CliRunner()


def run(*args):
    return runner.invoke(app, list(args))


def loop_csv(tmp_path, variant="asymmetric"):
    t, v = rich_input()
    x, _ = true_model(variant).run(v, t[1] - t[0])
    p = tmp_path / "loop.csv"
    np.savetxt(p, np.column_stack([t, v, x * 1e6]), delimiter=",", header="t,v,x",
               comments="")
    return p


def test_version_and_help():
    res = run("--version")
    assert res.exit_code == 0 and __version__ in res.output
    assert "piezo" in run("--help").output


def test_fit_hysteresis_json(tmp_path):
    res = run("piezo", "fit-hysteresis", str(loop_csv(tmp_path)), "--model", "asymmetric",
              "--starts", "2", "--json", "--plot", str(tmp_path / "fit.png"))
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert {"model", "params", "rmse_um", "rmse_pct_of_range"} <= out.keys()
    assert out["model"] == "asymmetric"
    assert out["rmse_pct_of_range"] < 0.5
    # k1 in µm/V: the PST 150's d33 is 0.222 µm/V
    assert out["params"]["k1"] == pytest.approx(0.2222, rel=0.01)
    assert (tmp_path / "fit.png").stat().st_size > 1000


def test_fit_hysteresis_human_output(tmp_path):
    res = run("piezo", "fit-hysteresis", str(loop_csv(tmp_path)), "--model", "generalized",
              "--starts", "1", "--fix-n", "1")
    assert res.exit_code == 0, res.output
    assert "RMSE" in res.output


def test_loop_and_demo(tmp_path):
    res = run("piezo", "loop", "--actuator", "pst150", "--amplitude", "75", "--freq", "1",
              "--freq", "200", "--out", str(tmp_path / "loops.png"), "--json")
    assert res.exit_code == 0, res.output
    loops = json.loads(res.stdout)["loops"]
    assert loops[0]["stroke_um"] > loops[1]["stroke_um"]
    res = run("piezo", "demo", "--out", str(tmp_path / "demo"), "--json")
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    assert len(summary["figures"]) == 4
    assert all((tmp_path / "demo" / f.split("/")[-1]).exists() for f in summary["figures"])


@pytest.mark.parametrize("content, message", [
    ("t,v\n0,1\n", "missing column 'x'"),
    ("t,v,x\n" + "\n".join(f"{i}e-4,1,{'nan' if i == 3 else 2}" for i in range(20)),
     "non-finite"),
    ("t,v,x\n" + "\n".join(f"{20 - i}e-4,1,2" for i in range(20)), "increase strictly"),
])
def test_bad_data_exits_2_without_traceback(tmp_path, content, message):
    p = tmp_path / "bad.csv"
    p.write_text(content)
    proc = subprocess.run([sys.executable, "-m", "mechacell.cli.main", "piezo",
                           "fit-hysteresis", str(p)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout


def test_bad_actuator_file_and_range(tmp_path):
    p = tmp_path / "neg.toml"
    p.write_text('name = "x"\nstroke_um = 20\nstiffness_n_per_um = 100\ncapacitance_uf = -1\n'
                 'voltage_min = 0\nvoltage_max = 150\n')
    res = run("piezo", "loop", "--actuator", str(p), "--amplitude", "50", "--freq", "10",
              "--out", str(tmp_path / "x.png"))
    assert res.exit_code == 2
    assert "capacitance_uf" in res.output
    res = run("piezo", "loop", "--actuator", "pst150", "--amplitude", "100", "--freq", "10",
              "--out", str(tmp_path / "x.png"))
    assert res.exit_code == 2 and "outside" in res.output
    res = run("piezo", "fit-hysteresis", str(tmp_path / "nothing.csv"))
    assert res.exit_code == 2 and "not found" in res.output
