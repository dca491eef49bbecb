"""Error measures of the learned IK, in joint space and through the FK in Cartesian space
(thesis eqs. 58–61 and Tables 16–17, 20–21)."""

from __future__ import annotations

import numpy as np

__all__ = ["joint_metrics", "cartesian_metrics", "ga_cost", "COST_ALPHA", "COST_BETA",
           "R2_PENALTY_BELOW", "PENALTY_COST"]

COST_ALPHA, COST_BETA = 0.8, 0.2
R2_PENALTY_BELOW = 0.7
PENALTY_COST = 1e3


def joint_metrics(q_pred, q_true, turns=()) -> dict:
    """MSE [rad^2], MAE, RMSE, MAXE [rad], NRMSE and R^2, over all joints and per joint.

    ``turns``: indices of joints whose answers lie in a window of one turn (a closed-form
    wrist's J4, J6): their error is the angle between answer and truth, since at the
    window's seam the two may sit a whole turn apart for the same pose."""
    p = np.atleast_2d(q_pred)
    t = np.atleast_2d(q_true)
    e = p - t
    for j in turns:
        e[:, j] = np.angle(np.exp(1j * e[:, j]))

    def block(err, truth):
        mse = float(np.mean(err**2))
        span = float(np.ptp(truth)) or 1.0
        ss_res = float(np.sum(err**2))
        ss_tot = float(np.sum((truth - truth.mean(axis=0)) ** 2)) or 1.0
        return {"mse_rad2": mse, "mae_rad": float(np.mean(np.abs(err))),
                "rmse_rad": mse**0.5, "maxe_rad": float(np.max(np.abs(err))),
                "nrmse": mse**0.5 / span, "r2": 1.0 - ss_res / ss_tot}

    out = block(e, t)
    out["per_joint"] = [block(e[:, j], t[:, j]) for j in range(t.shape[1])]
    return out


def cartesian_metrics(p_pred, p_true) -> dict:
    """Position errors through the FK: MAE, MSE, RMSE, MAXE in mm (Euclidean distance)."""
    d = np.linalg.norm(np.asarray(p_pred) - np.asarray(p_true), axis=1) * 1e3
    return {"mae_mm": float(d.mean()), "mse_mm2": float(np.mean(d**2)),
            "rmse_mm": float(np.sqrt(np.mean(d**2))), "maxe_mm": float(d.max())}


def ga_cost(val: dict, train: dict) -> float:
    """Eq. 58: ``0.8 NRMSE_v + 0.2 NRMSE_tr + MAXE_v (1 - R2_v)``, and a large cost when
    the validation R^2 is below 0.7 (the thesis's penalty)."""
    if not np.isfinite(val["r2"]) or val["r2"] < R2_PENALTY_BELOW:
        return PENALTY_COST
    return (COST_ALPHA * val["nrmse"] + COST_BETA * train["nrmse"]
            + val["maxe_rad"] * (1.0 - val["r2"]))
