"""Bad input, tried as a hostile new user would: one row per case, each must give one clear
message and its exit code (2 for bad input), no traceback, and leave every file that was
there untouched. The rows began as the defects a review found (issue 17, §7)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from mechacell.cli.main import app

ROOT = Path(__file__).parent.parent
DEMO = ROOT / "examples" / "data"
KEEP = b"an earlier result: must survive\n"
EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "data"
_DEMO_TEXT = (DEMO / "demo_arm.toml").read_text()
#: a joints file of one vector (robot fk --joints-file)
_JOINTS = "q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0\n"
_DEMO_RANGES = _DEMO_TEXT[_DEMO_TEXT.index("ranges = "):_DEMO_TEXT.index("\nhold")]


def _loop_rows(x_scale=0.1, header="t,v,x\n"):
    t = np.arange(0.0, 0.1, 1e-4)
    v = 75 + 75 * np.sin(2 * np.pi * 50 * t)
    rows = (f"{a:.6g},{b:.6g},{b * x_scale:.6g}\n" for a, b in zip(t, v, strict=True))
    return header + "".join(rows)


def _robot_text(**edits) -> str:
    text = (DEMO / "demo_arm.toml").read_text()
    for old, new in edits.values():
        assert old in text
        text = text.replace(old, new, 1)
    return text


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory):
    """A model trained for seconds: the damaged copies below are made from it."""
    path = tmp_path_factory.mktemp("model") / "tiny.npz"
    res = CliRunner().invoke(app, ["ik", "train", "irb140", "--n", "200", "--epochs", "2",
                                   "--out", str(path), "--json"])
    assert res.exit_code == 0, res.output
    return path


def _damaged(src: Path, dst: Path, how: str) -> None:
    z = dict(np.load(src, allow_pickle=False))
    if how == "shape":
        z["net0_w1"] = z["net0_w1"][:, :7]
    else:
        z["net0_w0"] = np.full_like(z["net0_w0"], np.nan)
    np.savez(dst, **z)


_MODE = '[[mode]]\ndirection = "x"\nfreq_hz = 922.0\ndamping = 0.011\nmass_kg = 0.03993\n'
_CUT = ["--teeth", "2", "--kt", "6e8", "--kn", "2e8", "--immersion", "0.05",
        "--rpm", "5000:6000:500"]

# each row: (id, files to make {name: bytes|str}, args, exit code, words of the message)
CASES = [
    # --- nothing overwritten -------------------------------------------------------
    ("markdown-exists", {"notes.md": KEEP}, ["spindle", "table", "--markdown", "notes.md"],
     2, "notes.md exists"),
    ("plot-exists", {"loops.png": KEEP},
     ["piezo", "loop", "--actuator", "pst150", "--amplitude", "75", "--freq", "1", "--out",
      "loops.png"], 2, "exists"),
    ("poles-plot-exists", {"p.png": KEEP},
     ["spindle", "bode", "--poles-plot", "p.png"], 2, "p.png exists"),
    ("awh-plot-exists", {"t.png": KEEP}, ["awh", "run", "--test", "1", "--plot", "t.png"],
     2, "t.png exists"),
    ("demo-figure-exists", {"demo/creep_pst150.png": KEEP}, ["piezo", "demo", "--out", "demo"],
     2, "creep_pst150.png exists"),
    ("demo-out-is-file", {"demo": KEEP}, ["piezo", "demo", "--out", "demo"], 2,
     "is a file, not a folder"),
    ("reproduce-out-is-file", {"r": KEEP}, ["reproduce", "--only", "piezo", "--out", "r"], 2,
     "is a file, not a folder"),
    ("reproduce-into-foreign-folder", {"r/thesis.docx": KEEP},
     ["reproduce", "--only", "piezo", "--out", "r"], 2, "holds other files"),
    ("reproduce-broken-results", {"r/results.json": b"{not json"},
     ["reproduce", "--only", "piezo", "--out", "r"], 2, "not a mechacell results file"),
    ("identify-out-exists", {"r.toml": KEEP},
     ["robot", "identify-dh", str(DEMO / "demo_arm_jog.csv"), "--out", "r.toml"], 2,
     "r.toml exists"),
    ("dataset-out-exists", {"d.npz": KEEP},
     ["ik", "dataset", "irb140", "--n", "100", "--out", "d.npz"], 2, "d.npz exists"),
    ("figure-format", {}, ["spindle", "bode", "--plot", "bode.xyz"], 2, "cannot write a figure"),
    # --- text that is not UTF-8 ------------------------------------------------------
    ("robot-toml-binary", {"r.toml": _robot_text().encode() + b"\n# \xff\xfe\n"},
     ["robot", "fk", "r.toml", "--joints", "0,0,0,0,0,0"], 2, "not UTF-8 text"),
    ("robot-toml-latin1-comment", {"r.toml": "# r\xe9sum\xe9\n".encode("latin-1")
                                   + _robot_text().encode()},
     ["robot", "fk", "r.toml", "--joints", "0,0,0,0,0,0"], 2, "line 1"),
    ("jog-binary", {"j.csv": b"joint,q1\n\xff\n"}, ["robot", "identify-dh", "j.csv"], 2,
     "not UTF-8 text"),
    # a Latin-1 export is read (tests/test_modal_checks.py); a binary file is not text
    ("loop-binary", {"l.csv": b"\x00\xff\xfe" + _loop_rows().encode()},
     ["piezo", "fit-hysteresis", "l.csv"], 2, "not UTF-8 text"),
    ("actuator-binary", {"a.toml": b"name = \"\xff\"\n"},
     ["piezo", "loop", "--actuator", "a.toml", "--amplitude", "1", "--freq", "1", "--out",
      "x.png"], 2, "not UTF-8 text"),
    ("fk-joints-file-binary", {"q.csv": b"q1,q2\n\xff\n"},
     ["robot", "fk", "irb140", "--joints-file", "q.csv"], 2, "not UTF-8 text"),
    ("fk-poses-exist", {"p.csv": KEEP, "q.csv": _JOINTS},
     ["robot", "fk", "irb140", "--joints-file", "q.csv", "--out", "p.csv"], 2, "p.csv exists"),
    # --- values that would give a silent wrong result ------------------------------
    ("robot-missing-d", {"r.toml": _robot_text(d=("d = 300.0\n", ""))},
     ["robot", "fk", "r.toml", "--joints", "0,0,0,0,0,0"], 2, "joint[1].d: Field required"),
    ("robot-d-huge", {"r.toml": _robot_text(d=("d = 300.0", "d = 1e308"))},
     ["robot", "fk", "r.toml", "--joints", "0,0,0,0,0,0"], 2, "beyond 100 m"),
    ("fk-joints-file-columns", {"q.csv": "q1,q2,q3\n0,0,0\n"},
     ["robot", "fk", "irb140", "--joints-file", "q.csv"], 2, "missing column(s) q4, q5, q6"),
    ("fk-joints-file-nan", {"q.csv": _JOINTS + "0,0,nan,0,0,0\n"},
     ["robot", "fk", "irb140", "--joints-file", "q.csv"], 2, "joint vector 2: q3 is not finite"),
    ("fk-joints-file-word", {"q.csv": _JOINTS + "0,zero,0,0,0,0\n"},
     ["robot", "fk", "irb140", "--joints-file", "q.csv"], 2, "line 3 needs a number"),
    ("fk-joints-file-short-row", {"q.csv": _JOINTS + "0,0,0\n"},
     ["robot", "fk", "irb140", "--joints-file", "q.csv"], 2, "line 3 needs a number"),
    ("fk-joints-file-beyond-limit", {"q.csv": _JOINTS + "0,0,0,0,0,9\n"},
     ["robot", "fk", "irb140", "--joints-file", "q.csv"], 2, "joint vector 2: joint 6 = 9 rad"),
    ("fk-joints-file-header-only", {"q.csv": "q1,q2,q3,q4,q5,q6\n"},
     ["robot", "fk", "irb140", "--joints-file", "q.csv"], 2, "no joint vectors"),
    ("fk-joints-and-file", {"q.csv": _JOINTS},
     ["robot", "fk", "irb140", "--joints-file", "q.csv", "--joints", "0,0,0,0,0,0"], 2,
     "exactly one of --joints or --joints-file"),
    ("validate-threshold-nan", {},
     ["robot", "validate", "irb140", "--threshold", "nan"], 2, "--threshold must be finite"),
    ("validate-threshold-negative", {},
     ["robot", "validate", "irb140", "--threshold", "-1"], 2, "--threshold must be > 0"),
    ("train-epochs-0", {}, ["ik", "train", "irb140", "--n", "100", "--epochs", "0", "--out",
                            "m.npz"], 2, "--epochs must be >= 1"),
    ("train-epochs-negative", {}, ["ik", "train", "irb140", "--n", "100", "--epochs", "-1",
                                   "--out", "m.npz"], 2, "--epochs must be >= 1"),
    ("train-goal-nan", {}, ["ik", "train", "irb140", "--n", "100", "--goal", "nan",
                            "--out", "m.npz"], 2, "--goal must be finite"),
    ("train-goal-negative", {}, ["ik", "train", "irb140", "--n", "100", "--goal", "-1e-5",
                                 "--out", "m.npz"], 2, "--goal must be >= 0"),
    ("fit-x-huge", {"l.csv": _loop_rows(1e300)}, ["piezo", "fit-hysteresis", "l.csv"], 2,
     "check the unit of x"),
    ("fit-v-huge", {"l.csv": _loop_rows().replace("\n0,75,", "\n0,1e30,", 1)},
     ["piezo", "fit-hysteresis", "l.csv"], 2, "beyond any piezo amplifier"),
    ("mat-x-string", {"x.mat": "mat:x-string"}, ["piezo", "fit-hysteresis", "x.mat"], 2,
     "'x' is not numeric"),
    ("loop-freq-absurd", {}, ["piezo", "loop", "--actuator", "pst150", "--amplitude", "75",
                              "--freq", "1e9", "--out", "l.png"], 2, "would mean nothing"),
    # --- what cannot fit, or would never end ---------------------------------------
    ("dataset-n-too-big", {}, ["ik", "dataset", "irb140", "--n", "1000000000000", "--out",
                               "d.npz"], 2, "ask for fewer"),
    ("dataset-seed-negative", {}, ["ik", "dataset", "irb140", "--n", "100", "--seed", "-1",
                                   "--out", "d.npz"], 2, "seed must be >= 0"),
    ("train-seed-negative", {}, ["ik", "train", "irb140", "--seed", "-1", "--out", "m.npz"], 2,
     "--seed must be >= 0"),
    ("dataset-ranges-too-narrow",
     {"r.toml": _robot_text(learn=("joints = [1, 2, 3]", "joints = [1]"),
                            ranges=(_DEMO_RANGES, "ranges = [[0.0, 1e-322]]"),
                            hold=("hold = [0.0, 0.0, 0.0]", "hold = [0.0, 0.0, 0.0, 0.0, 0.0]"))},
     ["ik", "dataset", "r.toml", "--n", "100", "--out", "d.npz"], 2,
     "fewer distinct joint vectors"),
    # --- a search storage that cannot be used ---------------------------------------
    ("storage-unknown-scheme", {}, ["ik", "train", "irb140", "--n", "100", "--search", "ga",
                                    "--storage", "foo://bar", "--out", "m.npz"], 2,
     "unknown search storage"),
    ("storage-sqlite-missing-folder", {},
     ["ik", "train", "irb140", "--n", "100", "--search", "ga", "--storage",
      "sqlite:///no/such/dir/s.db", "--out", "m.npz"], 2, "does not exist"),
    ("storage-postgresql-unreachable", {},
     ["ik", "train", "irb140", "--n", "100", "--search", "ga", "--storage",
      "postgresql+psycopg2://u:secret@127.0.0.1:1/db", "--out", "m.npz"], 2,
     "cannot open the search storage"),
    ("search-unknown", {}, ["ik", "train", "irb140", "--search", "grid", "--out", "m.npz"], 2,
     "--search takes 'ga'"),
    # --- an output that cannot be written fails before the work ---------------------
    ("train-out-unwritable", {}, ["ik", "train", "irb140", "--n", "100", "--out",
                                  "/proc/m.npz"], 2, "cannot write"),
    # --- chatter (issue 18) -----------------------------------------------------------
    *[(f"chatter-{name}", {"s.toml": _MODE, **files}, ["chatter", "lobes", "--structure", "s.toml",
       *_CUT, *extra], 2, message) for name, files, extra, message in (
        ("immersion-zero", {}, ["--immersion", "0"], "immersion ae/D must be in (0, 1]"),
        ("immersion-above-one", {}, ["--immersion", "1.5"], "must be in (0, 1]"),
        ("teeth-zero", {}, ["--teeth", "0"], "number of teeth must be >= 1"),
        ("teeth-negative", {}, ["--teeth", "-2"], "number of teeth must be >= 1"),
        ("kt-negative", {}, ["--kt", "-6e8"], "Kt must be > 0"),
        ("kn-nan", {}, ["--kn", "nan"], "Kr must be finite"),
        ("rpm-reversed", {}, ["--rpm", "9000:5000:100"], "range is reversed"),
        ("rpm-empty", {}, ["--rpm", "5000:9000:0"], "positive start and step"),
        ("rpm-garbage", {}, ["--rpm", "fast"], "START:STOP:STEP"),
        ("method-unknown", {}, ["--method", "fem"], "sdm or zoa"),
        ("frf-repeated", {"s.toml": '[frf]\nx = "x.csv"\n',
                          "x.csv": "freq_hz,re,im\n100,1e-7,0\n200,1e-7,0\n200,1e-7,0\n"},
         ["--method", "zoa"], "must increase strictly"),
        ("frf-decreasing", {"s.toml": '[frf]\nx = "x.csv"\n',
                            "x.csv": "freq_hz,re,im\n300,1e-7,0\n200,1e-7,0\n100,1e-7,0\n"},
         ["--method", "zoa"], "must increase strictly"),
        ("frf-with-sdm", {"s.toml": '[frf]\nx = "x.csv"\n',
                          "x.csv": "freq_hz,re,im\n100,1e-7,0\n200,1e-7,0\n300,1e-7,0\n"},
         [], "has no state space"),
        ("structure-without-modes", {"s.toml": 'name = "empty"\n'}, [],
         "give [[mode]] tables or an [frf] table"),
        ("structure-bad-direction", {"s.toml": _MODE.replace('"x"', '"z"')}, [],
         "direction"),
        ("structure-not-utf8", {"s.toml": b"name = '\xff'\n"}, [], "not UTF-8 text"),
    )],
    ("chatter-simulate-negative-depth", {"s.toml": _MODE},
     ["chatter", "simulate", "--structure", "s.toml", *_CUT, "--rpm", "12000", "--depth-mm",
      "-1"], 2, "depth of cut must be zero or positive"),
    ("chatter-plot-exists", {"s.toml": _MODE, "l.png": KEEP},
     ["chatter", "lobes", "--structure", "s.toml", *_CUT, "--plot", "l.png"], 2,
     "l.png exists"),
    # --- chatter and modal, the hostile round of issue 37 -----------------------------
    ("chatter-undamped-mode", {"s.toml": _MODE.replace("0.011", "0.0")},
     ["chatter", "lobes", "--structure", "s.toml", *_CUT], 2, "922 Hz has no damping"),
    ("chatter-undamped-mode-zoa", {"s.toml": _MODE.replace("0.011", "0.0")},
     ["chatter", "lobes", "--structure", "s.toml", *_CUT, "--method", "zoa"], 2,
     "922 Hz has no damping"),
    ("chatter-terahertz-mode", {"s.toml": _MODE.replace("922.0", "1e12")},
     ["chatter", "lobes", "--structure", "s.toml", *_CUT], 2, "steps a tooth period"),
    *[(f"chatter-simulate-{flag.strip('-')}-without-device", {"s.toml": _MODE},
       ["chatter", "simulate", "--structure", "s.toml", *_CUT[:-2], "--rpm", "12000",
        "--depth-mm", "1", flag, value], 2, f"{flag} is an option of a device's loop")
      for flag, value in (("--controller", "ara"), ("--tuned-hz", "500"),
                          ("--configuration", "passive"))],
    ("chatter-simulate-awh-controller", {},
     ["chatter", "simulate", *_CUT[:-2], "--rpm", "12000", "--depth-mm", "1", "--device",
      "awh", "--controller", "p"], 2, "--controller is for --device spindle"),
    ("chatter-compare-awh-tuned", {},
     ["chatter", "compare", "--device", "awh", "--tuned-hz", "300"], 2,
     "--tuned-hz is for --device spindle"),
    ("chatter-compare-direction-z", {}, ["chatter", "compare", "--direction", "z"], 2,
     "--direction must be x or y"),
    ("modal-identify-same-file-twice", {"a.csv": (EXAMPLES / "tap_spindle.csv").read_bytes()},
     ["modal", "identify", "a.csv", "./a.csv"], 2, "is given twice"),
    ("modal-duplicated-column", {"d.csv": "t,force_n,x_m_s2,x_m_s2\n0,0,1,1\n1e-4,1,2,2\n"},
     ["modal", "frf", "d.csv"], 2, "column 'x_m_s2' appears twice"),
    *[(f"modal-min-coherence-{v}", {"a.csv": (EXAMPLES / "tap_spindle.csv").read_bytes()},
       ["modal", "frf", "a.csv", "--min-coherence", v], 2, "--min-coherence must be in [0, 1]")
      for v in ("2", "-1", "nan")],
    ("modal-huge-force", {"a.csv": "t,force_n,x_m_s2\n0,1e300,0\n1e-4,0,1\n2e-4,0,0\n"},
     ["modal", "frf", "a.csv"], 2, "beyond 1e+12 in its unit"),
    ("modal-quantity-of-a-tap-test", {"a.csv": (EXAMPLES / "tap_spindle.csv").read_bytes()},
     ["modal", "identify", "a.csv", "--quantity", "mobility"], 2,
     "--quantity is for FRF files"),
]


def _make(tmp_path: Path, files: dict) -> dict[Path, bytes]:
    made = {}
    for name, content in files.items():
        p = tmp_path / name
        p.parent.mkdir(parents=True, exist_ok=True)
        if content == "mat:x-string":
            from scipy.io import savemat

            t = np.arange(0, 0.1, 1e-4)
            savemat(p, {"t": t, "v": t, "x": "hello"})
        else:
            p.write_bytes(content.encode() if isinstance(content, str) else content)
        made[p] = p.read_bytes()
    return made


@pytest.mark.parametrize("files, args, code, message",
                         [pytest.param(*c[1:], id=c[0]) for c in CASES])
def test_bad_input_gives_one_clear_message(tmp_path, monkeypatch, files, args, code,
                                           message):
    monkeypatch.chdir(tmp_path)
    before = _make(tmp_path, files)
    res = CliRunner().invoke(app, args)
    assert res.exit_code == code, res.output
    assert isinstance(res.exception, SystemExit), res.exception   # no traceback
    text = " ".join(res.output.split())
    assert message in text, text
    assert "secret" not in text                                   # passwords stay hidden
    for p, content in before.items():
        assert p.read_bytes() == content, f"{p.name} was changed"
    assert not list(tmp_path.rglob(".*part*")), "a partial file was left behind"


@pytest.mark.parametrize("command", ["solve", "eval", "export"])
@pytest.mark.parametrize("how, message", [("shape", "layer 2 has weights"),
                                          ("nan", "non-finite weights")])
def test_a_damaged_model_file_is_refused(tiny_model, tmp_path, command, how, message):
    bad = tmp_path / "bad.npz"
    _damaged(tiny_model, bad, how)
    extra = {"solve": ["--pose", "500,0,600,1,0,0,0"], "eval": [],
             "export": ["--onnx", str(tmp_path / "m.onnx")]}[command]
    res = CliRunner().invoke(app, ["ik", command, str(bad), *extra])
    assert res.exit_code == 2, res.output
    assert message in " ".join(res.output.split())
    assert not (tmp_path / "m.onnx").exists()


def test_poses_file_that_is_not_utf8(tiny_model, tmp_path):
    p = tmp_path / "poses.csv"
    p.write_bytes(b"x,y,z,qw,qx,qy,qz\n\xff,1,1,1,0,0,0\n")
    res = CliRunner().invoke(app, ["ik", "solve", str(tiny_model), "--poses", str(p)])
    assert res.exit_code == 2 and "not UTF-8 text" in res.output


def test_reproduce_merges_runs_and_marks_an_unfinished_one(tmp_path, monkeypatch):
    """A run of one experiment into a folder keeps the others' results; while a run is
    under way the folder says so (the marker is gone once the results are written)."""
    from mechacell.comparison import Comparison
    from mechacell.report import experiments, reproduce
    from mechacell.report.results import ExperimentResult

    def fake(name, value):
        def run(profile, out):
            res = ExperimentResult(name, name)
            res.numbers.append(Comparison({"subject": name}, "x", 1.0, value,
                                          tolerance=0.5))
            if name == "b":
                assert (out.parent / reproduce.MARKER).exists()
            return res
        return run

    monkeypatch.setattr(experiments, "EXPERIMENTS", {"a": fake("a", 1.0), "b": fake("b", 9.0)})
    monkeypatch.setattr(reproduce, "EXPERIMENTS", experiments.EXPERIMENTS)
    reproduce.reproduce(tmp_path, only=["a"])
    reproduce.reproduce(tmp_path, only=["b"], profile="full")
    doc = json.loads((tmp_path / "results.json").read_text())
    assert [e["name"] for e in doc["experiments"]] == ["a", "b"]
    assert doc["profile"] == "mixed: a quick, b full"
    assert doc["summary"]["judged"] == 2 and doc["summary"]["passed"] == 1
    assert not (tmp_path / reproduce.MARKER).exists()
    assert 'id="a"' in (tmp_path / "report.html").read_text()


def test_validate_compares_at_the_jogs_tool_point():
    """The demo jog tracks a point 50/0/30 mm off the flange: the identified model is that
    point's, and validation must compare the reference at the same point (it rejected a
    good model with an MEE of exactly the offset, 58.31 mm)."""
    res = CliRunner().invoke(app, ["robot", "validate", str(DEMO / "demo_arm.toml"), "--jog",
                                   str(DEMO / "demo_arm_jog.csv"), "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["model"] == "identified" and out["max_mee_mm"] < 0.01
    np.testing.assert_allclose(out["tool_point"]["offset_mm"], [50.0, 0.0, 30.0], atol=0.01)
    assert out["tool_point"]["jog_rms_mm"] < 0.1        # the jog's noise, not a misfit


def test_ctrl_c_during_a_search_ends_cleanly(tmp_path):
    """SIGINT to the whole process group, as a terminal sends it: exit 130, one line, no
    worker traceback, no model file, and the journal keeps what finished."""
    out = tmp_path / "m.npz"
    # the child takes Ctrl-C as a terminal's foreground job does, however this test was
    # started: a shell's background job (``cmd &`` without job control) ignores SIGINT,
    # and an ignored signal stays ignored through exec
    start = ("import runpy, signal; signal.signal(signal.SIGINT, signal.default_int_handler);"
             " runpy.run_module('mechacell.cli.main', run_name='__main__')")
    cmd = [sys.executable, "-c", start, "ik", "train", "irb140", "--n", "300",
           "--scheme", "global", "--search", "ga", "--trials", "50", "--workers", "2",
           "--search-epochs", "30", "--epochs", "3", "--out", str(out), "--json"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    journal = tmp_path / "m.search.log"
    deadline = time.time() + 60
    # both workers inside trials: each has beaten its heartbeat into the journal
    while time.time() < deadline and not (
            journal.exists() and journal.read_text().count("heartbeat_unix_s") >= 2):
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    err = err.decode()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err
    assert not out.exists()
