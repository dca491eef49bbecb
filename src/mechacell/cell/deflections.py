"""Joint stiffnesses from static deflections: a wrench at the tool point, its displacement
measured, at several poses (Dumas, Caro, Garnier & Furet 2011).

With each joint a spring of compliance ``c_j = 1/k_j`` and the links rigid, the tool
point's small displacement under a wrench ``w`` (force, and a moment where one is applied)
is ``δ = J C Jᵀ w = Σ_j c_j J_j (J_jᵀ w)``: linear in the compliances, so a few poses give
them by (bounded) least squares. Where the rotation is measured too (a laser tracker's
three targets, an inclinometer), it carries the wrist: the wrist's springs move the tool
point little but turn it as much as the shoulder's do, so translations alone leave the
wrist poorly determined. Measured on the UR5 (``tests/test_cell_stiffness.py``'s bench:
10 poses, +-200 N along each axis, 1 % noise, 40 draws): from translations alone the
worst joint is off by 6-8 % in the median draw and 33-38 % in the worst; with the
rotations, 0.9-1.0 % and 3-4 %.

Translations [m] and rotations [rad] are weighed by their own noise, estimated from the
fit's residuals per kind (feasible generalised least squares: one refit), so neither unit
swamps the other.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from .stiffness import StiffnessFit, standard_deviations

__all__ = ["DeflectionData", "identify_stiffness", "identify_arm_stiffness", "read_deflections",
           "deflection_poses", "stiffness_toml", "FORCE_COLUMNS", "MOMENT_COLUMNS", "SHIFT_COLUMNS",
           "TURN_COLUMNS"]

#: the deflection file's columns, base frame: force [N], moment [N m], displacement [µm],
#: rotation [µrad]; moments and rotations may be left out (all three of each)
FORCE_COLUMNS = ("fx_n", "fy_n", "fz_n")
MOMENT_COLUMNS = ("mx_nm", "my_nm", "mz_nm")
SHIFT_COLUMNS = ("dx_um", "dy_um", "dz_um")
TURN_COLUMNS = ("rx_urad", "ry_urad", "rz_urad")


@dataclass(frozen=True)
class DeflectionData:
    """Static deflection measurements: per row a pose ``(n,)`` [rad, m for a sliding
    joint], the wrench at the tool point ``(6,)`` [N, N m] and its displacement ``(3,)``
    [m] or ``(6,)`` [m, rad] where the rotation was measured; all in the base frame."""

    poses: np.ndarray
    wrenches: np.ndarray
    displacements: np.ndarray
    source: str = ""


def _design(jacobians, wrenches, measured: int) -> np.ndarray:
    """The rows ``J_j (J_jᵀ w)`` (their measured part), per pose stacked: (P, m, n)."""
    return np.stack([j[:measured] * (j.T @ w)[None, :]
                     for j, w in zip(jacobians, wrenches, strict=True)])


def identify_stiffness(jacobians, forces, deflections) -> StiffnessFit:
    """Joint stiffnesses from static deflections at several poses.

    Parameters
    ----------
    jacobians : (P, 6, n) or (P, 3, n) each pose's tool-point Jacobian, translational rows
        first, in the frame the wrenches and deflections are measured in.
    forces : (P, 3) the force [N] applied at the tool point, or (P, 6) force then moment
        [N, N m].
    deflections : (P, 3) the measured displacement [m], or (P, 6) displacement then
        rotation [m, rad].

    Returns
    -------
    StiffnessFit : the stiffnesses, their standard deviations, and the residual's rms
        per kind (``residual_rms_m``; ``residual_rms_rad`` where rotations were measured).
    """
    from scipy.optimize import lsq_linear

    d = np.asarray(deflections, dtype=float)
    w = np.asarray(forces, dtype=float)
    jac = np.asarray(jacobians, dtype=float)
    d = d.reshape(-1, 6 if d.ndim == 2 and d.shape[1] == 6 else 3)
    w = w.reshape(-1, 6 if w.ndim == 2 and w.shape[1] == 6 else 3)
    if not (jac.ndim == 3 and jac.shape[0] == w.shape[0] == d.shape[0]):
        raise InputError(f"one wrench and one deflection per pose: {jac.shape[0]} poses, "
                         f"{w.shape[0]} forces, {d.shape[0]} deflections")
    m = d.shape[1]
    if jac.shape[1] < max(m, w.shape[1]):
        raise InputError("moments or rotations need the Jacobian's angular rows (6, n)",
                         parameter="jacobians")
    if not (np.all(np.isfinite(jac)) and np.all(np.isfinite(w)) and np.all(np.isfinite(d))):
        raise InputError("the poses, forces and deflections must be finite")
    w = np.hstack([w, np.zeros((w.shape[0], 6 - w.shape[1]))])[:, :jac.shape[1]]
    a = _design(jac, w, m)
    n = a.shape[2]
    kinds = [slice(0, 3)] + ([slice(3, 6)] if m == 6 else [])
    # each kind weighed by its noise: first by its own size, then by the residual's
    scales = [max(float(np.sqrt(np.mean(d[:, s] ** 2))), 1e-300) for s in kinds]
    for refit in range(2):
        weight = np.concatenate([np.full(3, 1.0 / s) for s in scales])[:m]
        aw = (a * weight[None, :, None]).reshape(-1, n)
        bw = (d * weight[None, :]).reshape(-1)
        # the rank under the first weights is the rank under any (each kind one scale)
        if not refit and (aw.shape[0] <= n or np.linalg.matrix_rank(aw) < n):
            raise InputError(f"these {d.shape[0]} poses and forces do not determine the {n} "
                             "joint compliances (each joint must bend under some force): "
                             "add poses or force directions")
        col = np.linalg.norm(aw, axis=0)
        c = lsq_linear(aw / col, bw, bounds=(0.0, np.inf), method="bvls").x / col
        r = np.einsum("pmn,n->pm", a, c) - d
        rms = [float(np.sqrt(np.mean(r[:, s] ** 2))) for s in kinds]
        # a perfect fit keeps the first weights (no residual to estimate a noise from)
        scales = [max(e, 1e-9 * s) for e, s in zip(rms, scales, strict=True)]
    if np.any(c <= 0):
        raise InputError("a joint shows no compliance in these measurements (its stiffness "
                         "is unbounded): check the signs and units of the deflections")
    c_std = standard_deviations(aw, aw @ c - bw)
    return StiffnessFit(1.0 / c, c_std / c**2, rms[0], d.shape[0],
                        rms[1] if m == 6 else None)


def read_deflections(path: str | Path, joint_names) -> DeflectionData:
    """A deflection file: CSV with a header, one row per measurement; the joints' columns
    named as the arm's joints [rad, m for a sliding joint], then ``fx_n,fy_n,fz_n`` (and
    optionally ``mx_nm,my_nm,mz_nm``), ``dx_um,dy_um,dz_um`` (and optionally
    ``rx_urad,ry_urad,rz_urad``), base frame."""
    from ..io.measurements import csv_table, read_csv_columns

    path = Path(path)
    header, _ = csv_table(path, "deflection file")

    def present(cols):
        have = [c in header for c in cols]
        if any(have) and not all(have):
            raise InputError(f"{path}: give all of {', '.join(cols)} or none (missing "
                             f"{', '.join(c for c, h in zip(cols, have, strict=True) if not h)})")
        return all(have)

    cols = [*joint_names, *FORCE_COLUMNS, *SHIFT_COLUMNS]
    moments, turns = present(MOMENT_COLUMNS), present(TURN_COLUMNS)
    cols += [*(MOMENT_COLUMNS if moments else ()), *(TURN_COLUMNS if turns else ())]
    v = read_csv_columns(path, {c: c for c in cols})
    rows = len(v[FORCE_COLUMNS[0]])
    if rows == 0:
        raise InputError(f"{path}: no measurements under the header")

    def block(names, scale=1.0):
        return np.column_stack([v[c] for c in names]) * scale if names else np.zeros((rows, 3))

    bad = [c for c in cols if not np.all(np.isfinite(v[c]))]
    if bad:
        i = int(np.flatnonzero(~np.isfinite(v[bad[0]]))[0])
        raise InputError(f"{path}: column {bad[0]!r} row {i + 2} is not a finite number")
    wrench = np.hstack([block(FORCE_COLUMNS), block(MOMENT_COLUMNS if moments else ())])
    shift = block(SHIFT_COLUMNS, 1e-6)
    disp = np.hstack([shift, block(TURN_COLUMNS, 1e-6)]) if turns else shift
    return DeflectionData(block(joint_names), wrench, disp, str(path))


def identify_arm_stiffness(arm, data: DeflectionData) -> StiffnessFit:
    """:func:`identify_stiffness` on measurements of ``arm`` (an
    :class:`~mechacell.cell.ArmDynamics`): its base-frame Jacobians at the poses."""
    jac = np.array([arm.jacobian(q, world=True) for q in data.poses])
    return identify_stiffness(jac, data.wrenches, data.displacements)


def deflection_poses(arm, prior, count: int, *, forces=None, rotations: bool = True,
                     candidates: int = 2000, seed: int = 0) -> np.ndarray:
    """Poses to measure: ``count`` of ``candidates`` random poses within the limits,
    chosen one after another to make the fit's worst relative uncertainty smallest under
    equal noise (A-optimal on the log compliances, greedy; the first ones D-optimal, to
    span every joint), for the ``forces`` (rows [N]; default 200 N along each base axis)
    and a prior guess of the stiffnesses. Dumas et al. (2011) choose theirs by the
    design's conditioning for the same reason: most random poses leave some joint hardly
    bent."""
    prior = np.asarray(prior, dtype=float).reshape(-1)
    n = arm.n_joints
    if prior.size != n or not np.all(np.isfinite(prior) & (prior > 0)):
        raise InputError(f"prior needs {n} positive stiffnesses", parameter="prior")
    if not (isinstance(count, int) and count >= 1 and candidates >= count):
        raise InputError("count must be >= 1 and candidates >= count", parameter="count")
    f = 200.0 * np.eye(3) if forces is None else np.asarray(forces, dtype=float).reshape(-1, 3)
    lo, hi = arm.model.lowerPositionLimit, arm.model.upperPositionLimit
    lo, hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
    cand = np.random.default_rng(seed).uniform(lo, hi, (candidates, n))
    m = 6 if rotations else 3
    blocks = []
    for q in cand:
        j = arm.jacobian(q, world=True)
        rows = np.concatenate([_design(j[None], np.r_[fi, 0, 0, 0][None], m)[0] for fi in f])
        blocks.append(rows / prior[None, :])        # sensitivity to log c
    # each kind's rows scaled to the same size, as the fit weighs them
    stacked = np.stack(blocks).reshape(candidates, len(f), m, n)
    for s in ([slice(0, 3), slice(3, 6)] if rotations else [slice(0, 3)]):
        stacked[:, :, s] /= max(float(np.sqrt(np.mean(stacked[:, :, s] ** 2))), 1e-300)
    blocks = stacked.reshape(candidates, -1, n)
    info = np.zeros((n, n))
    chosen: list[int] = []
    for _ in range(count):
        best, best_score = -1, -np.inf
        for i in range(candidates):
            if i in chosen:
                continue
            trial = info + blocks[i].T @ blocks[i]
            sign, logdet = np.linalg.slogdet(trial + 1e-12 * np.trace(trial) * np.eye(n))
            if len(chosen) < 2 or sign <= 0:
                score = logdet
            else:
                score = -float(np.max(np.diag(np.linalg.inv(trial))))
            if score > best_score:
                best, best_score = i, score
        chosen.append(best)
        info += blocks[best].T @ blocks[best]
    return cand[chosen]


def stiffness_toml(fit: StiffnessFit, joint_names, *, damping_ratio: float | None = None,
                   comments=()) -> str:
    """A joint-stiffness file (:func:`~mechacell.cell.load_joint_stiffness` reads it) from
    a fit: each joint's stiffness and its standard deviation; the damping ratio where one
    is given (a static test measures none)."""
    from ..io.files import toml_text

    doc: dict = {}
    if damping_ratio is not None:
        doc["damping_ratio"] = float(damping_ratio)
    doc["joint"] = [{"name": n, "stiffness_nm_per_rad": float(k), "std_nm_per_rad": float(s)}
                    for n, k, s in zip(joint_names, fit.stiffness, fit.stiffness_std,
                                       strict=True)]
    return toml_text(doc, comments)
