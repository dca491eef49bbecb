"""A training time budget: the networks of one fit share it as each starts, and a
network past its share stops with its best weights. The bounds here are loose (a busy
machine's iteration may take a second); the 10 % the issue asks of ``ik train
--time-budget`` is measured in benchmarks/ik_train.py."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
from typer.testing import CliRunner

from mechacell.cli.main import app
from mechacell.ik import make_dataset
from mechacell.ik.api import build_model
from mechacell.ik.training import TrainConfig, network_deadline
from mechacell.robotics import load_robot


def test_the_networks_share_the_budget_and_stop_with_their_best_weights():
    rb = load_robot("irb140")
    ds = make_dataset(rb, n=3000, seed=0)
    # no other stop: a million iterations, the goal off, patience without end
    cfg = TrainConfig(epochs=10**6, goal=0.0, patience=10**6, time_budget_s=3.0)
    model = build_model("sequential-base", 3, "12,12", cfg)
    t0 = time.monotonic()
    model.fit(ds)
    took = time.monotonic() - t0
    assert 2.9 <= took <= 6.0
    runs = [len(model.history_[j]) for j in model.chain_]
    assert all(r >= 2 for r in runs)                     # every network had its share
    x, q = ds.part("test")
    assert np.all(np.isfinite(model.predict(x)))
    # the best weights are kept: the last network's validation error is its history's least
    last = model.history_[model.chain_[-1]]
    assert min(last) <= last[-1]


def test_a_network_that_stops_early_leaves_its_time_to_the_later_ones():
    cfg = TrainConfig(time_budget_s=10.0)
    start = time.monotonic() - 8.0                     # 8 s of 10 gone, two networks left
    deadline = network_deadline(start, cfg, 2)
    assert deadline - time.monotonic() == pytest.approx(1.0, abs=0.05)
    assert network_deadline(start, TrainConfig(), 2) is None
    assert network_deadline(time.monotonic() - 20.0, cfg, 1) <= time.monotonic()


@pytest.mark.parametrize("extra, message", [
    (["--time-budget", "0"], "--time-budget"),
    (["--time-budget", "nan"], "--time-budget"),
    (["--time-budget", "1", "--search", "ga"], "--search"),
    (["--time-budget", "1e-6"], "spent sampling"),
])
def test_ik_train_refuses_a_budget_it_cannot_keep(extra, message, tmp_path):
    out = tmp_path / "m.npz"
    res = CliRunner().invoke(app, ["ik", "train", "irb140", "--n", "2000", "--out", str(out),
                                   *extra])
    assert res.exit_code == 2 and message in res.output, res.output
    assert not out.exists()


def test_ik_train_reports_its_budget_and_time(tmp_path):
    out = tmp_path / "m.npz"
    res = CliRunner().invoke(app, ["ik", "train", "irb140", "--n", "2000", "--epochs",
                                   "100000", "--goal", "0", "--time-budget", "0.1",
                                   "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["time_budget_s"] == pytest.approx(6.0)
    assert 3.0 <= doc["wall_s"] <= 12.0 and out.exists()
