"""The joints' stiffness of an arm: from a file, or identified from static deflections.

The model is the one of the robotic-machining literature (Abele, Weigold & Rothenbücher
2007; Dumas, Caro, Garnier & Furet 2011): links rigid, each joint a torsion (or axial)
spring ``k_j``, so the tool point's compliance at a pose is ``C = J K⁻¹ Jᵀ`` with
``J`` the translational rows of the tool's Jacobian. A force ``F`` at the tool moves it by
``δ = C F = Σ_j c_j J_j (J_jᵀ F)`` with ``c_j = 1/k_j``: linear in the compliances, so
deflections measured at several poses give them by least squares, with the fit's
covariance from its residuals.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import Field

from ..errors import InputError
from ..schema import StrictModel, load_toml_file

__all__ = ["JointStiffness", "load_joint_stiffness", "StiffnessFit", "static_deflection",
           "identify_from_modes", "standard_deviations"]


@dataclass(frozen=True)
class JointStiffness:
    """Per joint: stiffness [N m/rad, or N/m for a sliding joint]; one modal damping
    ratio for the arm's low modes (joint damping is not separable per joint from tap
    tests at the tool, so the literature states it per mode)."""

    stiffness: np.ndarray
    damping_ratio: float = 0.05
    source: str = ""

    def __post_init__(self):
        k = np.asarray(self.stiffness, dtype=float).reshape(-1)
        if k.size == 0 or not np.all(np.isfinite(k)) or np.any(k <= 0):
            raise InputError(f"joint stiffnesses must be finite and > 0, got {k.tolist()}",
                             parameter="stiffness")
        if not (math.isfinite(self.damping_ratio) and 0 < self.damping_ratio < 1):
            raise InputError(f"damping_ratio must be in (0, 1), got {self.damping_ratio!r}",
                             parameter="damping_ratio")
        object.__setattr__(self, "stiffness", k)


class _Joint(StrictModel):
    name: str
    stiffness_nm_per_rad: float = Field(gt=0)
    # an identified file's standard deviation (mechacell cell identify-stiffness): read, kept
    # with the file, not used by the model
    std_nm_per_rad: float | None = Field(None, ge=0)


class _StiffnessFile(StrictModel):
    damping_ratio: float = Field(0.05, gt=0, lt=1)
    joint: list[_Joint] = Field(min_length=1)


def load_joint_stiffness(path: str | Path, joint_names) -> JointStiffness:
    """A joint-stiffness file (TOML ``[[joint]] name, stiffness_nm_per_rad``;
    ``damping_ratio``) for the arm whose chain has ``joint_names``, in the chain's order."""
    data = load_toml_file(Path(path), "joint-stiffness file", _StiffnessFile)
    names = [j.name for j in data.joint]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputError(f"{path}: joint {twice[0]!r} is given twice")
    given = {j.name: j.stiffness_nm_per_rad for j in data.joint}
    missing = [n for n in joint_names if n not in given]
    extra = [n for n in given if n not in joint_names]
    if missing or extra:
        raise InputError(f"{path}: the arm's joints are {', '.join(joint_names)}; "
                         + (f"missing {', '.join(missing)}" if missing else "")
                         + ("; " if missing and extra else "")
                         + (f"not on the arm: {', '.join(extra)}" if extra else ""))
    return JointStiffness(np.array([given[n] for n in joint_names]), data.damping_ratio,
                          str(path))


def static_deflection(jacobian: np.ndarray, stiffness: np.ndarray, force) -> np.ndarray:
    """``δ = J K⁻¹ Jᵀ F`` [m]: the tool point's deflection under the force ``F`` [N]
    (``jacobian``: the translational rows, (3, n), in the force's frame)."""
    j = np.asarray(jacobian, dtype=float)[:3]
    return j @ ((j.T @ np.asarray(force, dtype=float)) / np.asarray(stiffness, dtype=float))


@dataclass(frozen=True)
class StiffnessFit:
    """Identified joint stiffnesses with their standard deviations (from the fit's
    covariance) and the residual: of the deflections [m] (and of the rotations [rad]
    where they were measured), or the tapped frequencies' relative misfit."""

    stiffness: np.ndarray
    stiffness_std: np.ndarray
    residual_rms_m: float
    measurements: int
    residual_rms_rad: float | None = None

    def as_dict(self, joint_names=None) -> dict:
        names = list(joint_names or [f"joint{k + 1}" for k in range(self.stiffness.size)])
        return {"joints": [{"name": n, "stiffness_nm_per_rad": float(k),
                            "std_nm_per_rad": float(s)}
                           for n, k, s in zip(names, self.stiffness, self.stiffness_std,
                                              strict=True)],
                "residual_rms_um": self.residual_rms_m * 1e6,
                "residual_rms_urad": (None if self.residual_rms_rad is None
                                      else self.residual_rms_rad * 1e6),
                "measurements": self.measurements}


def standard_deviations(jac: np.ndarray, residual: np.ndarray) -> np.ndarray:
    """A least-squares fit's parameter standard deviations: the diagonal of
    ``σ² (JᵀJ)⁻¹`` with ``σ²`` the residual's variance over the degrees of freedom."""
    dof = max(1, residual.size - jac.shape[1])
    cov = (float(residual @ residual) / dof) * np.linalg.inv(jac.T @ jac)
    return np.sqrt(np.clip(np.diag(cov), 0.0, None))


def identify_from_modes(arm, poses, freqs_hz, guess) -> StiffnessFit:
    """Joint stiffnesses from the arm's lowest natural frequencies measured at several
    poses (tap tests at the tool, each fitted by :mod:`mechacell.modal`).

    At each pose ``p`` the ``m_p`` measured frequencies are matched to the model's lowest
    ``m_p`` modes (``K φ = ω² M(q_p) φ``); the stiffnesses minimise the squared relative
    misfits (Gauss-Newton on ``log k``, scipy's ``least_squares``), their standard
    deviations from the fit's covariance. ``residual_rms_m`` is here the relative misfit's
    rms (no length is measured).

    Parameters
    ----------
    arm : :class:`~mechacell.cell.ArmDynamics`.
    poses : (P, n) joint values.
    freqs_hz : P sequences of measured natural frequencies [Hz], ascending.
    guess : the prior stiffnesses (a datasheet's, a static identification's), within a
        factor of about 3 of the truth: the misfit has local minima.
    """
    from scipy.linalg import eigh
    from scipy.optimize import least_squares

    poses = np.asarray(poses, dtype=float).reshape(-1, arm.n_joints)
    meas = [np.sort(np.asarray(f, dtype=float).reshape(-1)) for f in freqs_hz]
    if len(meas) != poses.shape[0]:
        raise InputError(f"one list of frequencies per pose: {poses.shape[0]} poses, "
                         f"{len(meas)} lists")
    if any(f.size == 0 or f.size > arm.n_joints or not np.all(np.isfinite(f) & (f > 0))
           for f in meas):
        raise InputError(f"each pose needs 1 to {arm.n_joints} positive finite "
                         "frequencies")
    n = arm.n_joints
    if sum(f.size for f in meas) < n:
        raise InputError(f"{sum(f.size for f in meas)} measured frequencies cannot "
                         f"determine {n} joint stiffnesses: measure more modes or poses")
    masses = [arm.mass_matrix(q) for q in poses]

    def misfit(logk):
        k = np.exp(np.clip(logk, 0.0, 40.0))     # 1 to 2e17: a start may run away
        out = []
        for m, f in zip(masses, meas, strict=True):
            w2 = eigh(np.diag(k), m, eigvals_only=True)
            out.append(np.sqrt(np.clip(w2[:f.size], 0, None)) / (2 * np.pi) / f - 1.0)
        return np.concatenate(out)

    # the misfit has local minima (modes swap order between poses; measured on the UR5,
    # starts spread over decades land in them): from the prior and seeded starts within
    # a factor 3 of it, the best fit is kept
    guess = np.asarray(guess, dtype=float).reshape(-1)
    if guess.size != n or not np.all(np.isfinite(guess) & (guess > 0)):
        raise InputError(f"guess needs {n} positive stiffnesses (a datasheet's or a static "
                         "identification's)", parameter="guess")
    rng = np.random.default_rng(0)
    starts = [guess] + [guess * 10.0 ** rng.uniform(-0.5, 0.5, n) for _ in range(6)]
    sol = min((least_squares(misfit, np.log(s), method="lm") for s in starts),
              key=lambda s: s.cost)
    jac = sol.jac
    if np.linalg.matrix_rank(jac) < n:
        raise InputError("these poses and modes do not determine every joint's stiffness "
                         "(a joint that no measured mode bends): add poses or modes")
    r = sol.fun
    k = np.exp(sol.x)
    return StiffnessFit(k, k * standard_deviations(jac, r), float(np.sqrt(np.mean(r * r))),
                        len(meas))
