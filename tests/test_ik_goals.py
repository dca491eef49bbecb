"""The full learned-IK runs against the issue's goals (slow: minutes each)."""

import numpy as np
import pytest

from mechacell.ik import make_dataset
from mechacell.ik.api import build_model, evaluate_model
from mechacell.ik.refine import solve_poses
from mechacell.ik.training import TrainConfig
from mechacell.robotics import load_robot


@pytest.mark.slow
@pytest.mark.parametrize("name", ["irb140", "lrmate200ic"])
def test_sequential_from_base_meets_the_goals(name):
    rb = load_robot(name)
    ds = make_dataset(rb, 10_000, 0)
    model = build_model("sequential-base", 3, None, TrainConfig(epochs=1000)).fit(ds)
    ev = evaluate_model(model, rb, ds)
    assert ev["test"]["rmse_rad"] <= 2e-4                      # thesis: 1.3e-3 rad
    assert max(r["mae_mm"] for r in ev["trajectories"]) <= 0.05  # thesis: 0.42-0.50 mm
    x, q = ds.part("test")
    sol = solve_poses(model, rb, rb.fk(rb.full_joints(q)), refine=True)
    assert np.max(sol.position_error[sol.ok]) * 1e3 <= 1e-3 and sol.ok.mean() > 0.99
