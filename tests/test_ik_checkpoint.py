"""A killed ``ik train`` resumes from the networks it finished. The oracle is the
uninterrupted training with the same settings (training is deterministic), so the
resumed model must equal it to the bit."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from typer.testing import CliRunner

from mechacell.cli.main import app
from mechacell.errors import InputError
from mechacell.ik import make_dataset
from mechacell.ik.api import build_model
from mechacell.ik.checkpoint import TrainingCheckpoint
from mechacell.ik.training import TrainConfig
from mechacell.robotics import load_robot


def test_kept_networks_are_not_trained_again_and_give_the_same_model(tmp_path):
    ds = make_dataset(load_robot("irb140"), n=1500, seed=0)

    def fit(checkpoint, seen):
        model = build_model("sequential-base", 3, "8", TrainConfig(epochs=30, goal=0.0))
        return model.fit(ds, progress=lambda k, it, v: seen.add(k), checkpoint=checkpoint)

    whole = fit(None, set())
    ck = TrainingCheckpoint(tmp_path / "m.checkpoint.npz", "key-1")
    seen = set()
    first = fit(ck, seen)
    assert seen == {0, 1, 2} and (tmp_path / "m.checkpoint.npz").exists()
    # a run that finds all three kept trains none, and answers as the first two
    seen = set()
    again = fit(TrainingCheckpoint(tmp_path / "m.checkpoint.npz", "key-1"), seen)
    assert seen == set()
    x, _ = ds.part("test")
    assert np.array_equal(again.predict(x), first.predict(x))
    assert np.array_equal(first.predict(x), whole.predict(x))
    with pytest.raises(InputError, match="another training"):
        TrainingCheckpoint(tmp_path / "m.checkpoint.npz", "key-2").load()
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(InputError, match="not a training checkpoint"):
        TrainingCheckpoint(tmp_path / "bad.npz", "key-1").load()


def _weights(path):
    with np.load(path) as z:
        return {k: z[k] for k in z.files if k != "meta"}


def test_ik_train_killed_resumes_from_its_checkpoint(tmp_path):
    args = ["ik", "train", "irb140", "--n", "1500", "--layers", "8;8;8", "--epochs",
            "60", "--goal", "0", "--seed", "3"]
    out, kept = tmp_path / "m.npz", tmp_path / "m.checkpoint.npz"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "mechacell.cli.main", *args, "--out",
                             str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 240
        while not kept.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert kept.exists(), "no checkpoint after the first network"
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert not out.exists()
    shutil.copy(kept, tmp_path / "other.checkpoint.npz")
    res = CliRunner().invoke(app, [*args, "--out", str(out)])
    assert res.exit_code == 2 and "--resume" in res.output and not out.exists()
    res = CliRunner().invoke(app, [*args, "--out", str(out), "--resume", "--json"])
    assert res.exit_code == 0, res.output
    assert out.exists() and not kept.exists()
    assert json.loads(res.stdout)["out"] == str(out)
    whole = tmp_path / "whole.npz"
    res = CliRunner().invoke(app, [*args, "--out", str(whole)])
    assert res.exit_code == 0, res.output
    a, b = _weights(out), _weights(whole)
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    # settings of another training are refused, and --resume with nothing kept too
    other = [a if a != "3" else "4" for a in args]
    res = CliRunner().invoke(app, [*other, "--out", str(tmp_path / "other.npz"), "--resume"])
    assert res.exit_code == 2 and "another training" in res.output
    res = CliRunner().invoke(app, [*args, "--out", str(tmp_path / "none.npz"), "--resume"])
    assert res.exit_code == 2 and "nothing to resume" in res.output
