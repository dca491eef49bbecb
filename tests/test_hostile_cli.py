"""Issue 39's defects outside the robot files, each the exact input that broke: one line,
exit 2, the message's key words, nothing written, no traceback."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from mechacell.cli.main import app

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


def _refused(args, *words):
    res = runner.invoke(app, [str(a) for a in args])
    said = " ".join(res.output.split())          # rich wraps at the terminal's width
    assert res.exit_code == 2, res.output
    assert "Traceback" not in said and said.count("error") <= 2, said
    # rich wraps at the terminal's width, even inside a long path: compare without spaces
    bare = "".join(res.output.split())
    for w in words:
        assert "".join(w.split()) in bare, said
    return said


def test_a_network_too_large_for_memory_is_refused_before_any_work(tmp_path):
    out = tmp_path / "m.npz"
    _refused(["ik", "train", "irb140", "--n", 300, "--epochs", 3, "--layers",
              "100000000;20;20", "--out", out], "at most 16 hidden layers of at most 4096")
    assert not out.exists()


def test_identify_dh_needs_a_sensible_least_sample_count(tmp_path):
    out = tmp_path / "x.toml"
    _refused(["robot", "identify-dh", ROOT / "examples" / "data" / "demo_arm_jog.csv",
              "--min-samples", -1, "--out", out], "--min-samples", ">= 3")
    assert not out.exists()


def test_a_holder_radius_out_of_any_scale_is_refused():
    _refused(["awh", "workspace", "--radius-mm", "1e9"], "beyond 1000 mm")


@pytest.mark.parametrize("value", ["inf", "nan"])
def test_a_non_finite_depth_is_not_called_negative(value):
    _refused(["spindle", "budget", "--rpm", 3000, "--depth-mm", value], "finite")


def test_quoted_numbers_in_files_are_refused(tmp_path):
    src = (ROOT / "src" / "mechacell" / "data" / "devices" / "spindle.toml").read_text()
    device = tmp_path / "quoted.toml"
    device.write_text("\n".join('stroke_um = "40"' if ln.startswith("stroke_um")
                                else ln for ln in src.splitlines()))
    _refused(["spindle", "budget", "--device", device, "--rpm", 3000, "--depth-mm", 1],
             "stroke_um", "valid number")
    structure = tmp_path / "s.toml"
    structure.write_text('name = "s"\n[[mode]]\ndirection = "x"\nfreq_hz = "922"\n'
                         "damping = 0.02\nmass_kg = 1.0\n")
    process = ROOT / "src" / "mechacell" / "data" / "machining" / "processes" / \
        "spindle-demo.toml"
    _refused(["chatter", "lobes", "--structure", structure, "--process", process, "--rpm",
              "3000:3100:2"], "freq_hz", "valid number")


def test_design_names_the_missing_file_and_the_flag_it_came_in(tmp_path):
    tap = ROOT / "examples" / "data" / "tap_spindle.csv"
    _refused(["design", "spindle", "--tap-test", tmp_path / "nope.csv", "--rpm", 6000,
              "--depth-mm", 1, "--out", tmp_path / "a"], "--tap-test", "nope.csv",
             "no such file")
    said = _refused(["design", "spindle", "--tap-test", tap, "--rpm", 6000, "--depth-mm", 1,
                     "--lobe-rpm", "1:2", "--out", tmp_path / "b"], "--lobe-rpm")
    assert "--rpm " not in said
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_zero_harmonics_is_a_range_error():
    _refused(["spindle", "budget", "--rpm", 3000, "--depth-mm", 1, "--harmonics", 0],
             "--harmonics must be >= 1")


def test_a_folder_given_as_a_figure_is_called_a_folder(tmp_path):
    _refused(["awh", "run", "--test", 1, "--plot", tmp_path], "is a folder")


def test_a_dangling_link_is_not_written_through(tmp_path):
    link = tmp_path / "r.toml"
    link.symlink_to(tmp_path / "elsewhere" / "target.toml")
    _refused(["robot", "import-urdf", ROOT / "examples" / "data" / "ur5.urdf", "--tip",
              "tool0", "--out", link], "symbolic link to a missing file", "--force")
    assert link.is_symlink() and not (tmp_path / "elsewhere").exists()


def test_a_cache_that_is_a_file_is_not_reported_empty(tmp_path, monkeypatch):
    cache = tmp_path / "cachefile"
    cache.write_text("")
    monkeypatch.setenv("MECHACELL_CACHE_DIR", str(cache))
    for command in ("info", "clear"):
        _refused(["cache", command], "is a file")
    assert cache.read_text() == ""


def test_a_mat_variable_that_is_a_matrix_is_named(tmp_path):
    import numpy as np
    from scipy.io import savemat

    t = np.arange(2000) * 1e-4
    path = tmp_path / "m.mat"
    savemat(path, {"t": t, "v": np.c_[t, t], "x": t})
    _refused(["piezo", "fit-hysteresis", path], "'v' is a 2000×2 array")


def test_validating_on_the_fitted_record_is_refused():
    loop = ROOT / "examples" / "data" / "loop.csv"
    _refused(["piezo", "fit-hysteresis", loop, "--validate", loop], "--validate",
             "is the fitted record")


def test_a_check_whose_compiler_fails_says_the_export_is_kept(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "false")           # a compiler that fails every build
    out = tmp_path / "c"
    res = runner.invoke(app, ["spindle", "export-c", "--controller", "p", "--bench", "low",
                              "--out", str(out), "--samples", "200", "--check"])
    said = " ".join(res.output.split())
    assert res.exit_code == 7, said
    assert "did not compile" in said and "kept in" in said and "(--force)" in said
    assert len(list(out.glob("*.c"))) == 2               # the export and its harness


def test_a_name_that_is_not_utf8_is_one_message(tmp_path):
    """A command-line byte that is not UTF-8 arrives as a surrogate: refused, no file."""
    import subprocess
    import sys

    out = tmp_path / "r.toml"
    res = subprocess.run([sys.executable, "-m", "mechacell.cli.main", "robot", "import-urdf",
                          str(ROOT / "examples" / "data" / "ur5.urdf"), "--tip", "tool0",
                          "--name", b"a\xffb", "--out", str(out)], capture_output=True,
                         timeout=120)
    err = res.stderr.decode(errors="replace")
    assert res.returncode == 2 and "not UTF-8 text" in err and "Traceback" not in err, err
    assert not out.exists()


@pytest.mark.parametrize("header", ["t,v,v,x", "t,v,x,x"])
def test_a_column_named_twice_is_refused(tmp_path, header):
    path = tmp_path / "loop.csv"
    path.write_text(header + "\n0,1,1,0\n0.1,2,2,1\n0.2,3,3,2\n")
    _refused(["piezo", "fit-hysteresis", path], "appears twice")


def test_a_prefix_with_a_trailing_newline_is_not_a_c_identifier(tmp_path):
    out = tmp_path / "c"
    _refused(["spindle", "export-c", "--controller", "p", "--bench", "low", "--prefix",
              "abc\n", "--out", out], "is not a C identifier")
    assert not out.exists()
