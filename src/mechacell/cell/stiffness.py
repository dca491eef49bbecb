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
           "identify_from_modes", "standard_deviations", "DampingFit", "identify_damping",
           "modal_damping"]


@dataclass(frozen=True)
class JointStiffness:
    """Per joint: stiffness [N m/rad, or N/m for a sliding joint] and, where known, a
    viscous damping [N m s/rad, N s/m] (:func:`identify_damping` fits it to tap tests at
    several poses; each mode's ratio then changes with the pose, :func:`modal_damping`);
    else one modal damping ratio for every low mode, as the literature often states it."""

    stiffness: np.ndarray
    damping_ratio: float = 0.05
    source: str = ""
    damping: np.ndarray | None = None

    def __post_init__(self):
        k = np.asarray(self.stiffness, dtype=float).reshape(-1)
        if k.size == 0 or not np.all(np.isfinite(k)) or np.any(k <= 0):
            raise InputError(f"joint stiffnesses must be finite and > 0, got {k.tolist()}",
                             parameter="stiffness")
        if not (math.isfinite(self.damping_ratio) and 0 < self.damping_ratio < 1):
            raise InputError(f"damping_ratio must be in (0, 1), got {self.damping_ratio!r}",
                             parameter="damping_ratio")
        object.__setattr__(self, "stiffness", k)
        if self.damping is not None:
            c = np.asarray(self.damping, dtype=float).reshape(-1)
            if c.size != k.size or not np.all(np.isfinite(c)) or np.any(c < 0):
                raise InputError(f"joint dampings must be {k.size} finite values >= 0, got "
                                 f"{c.tolist()}", parameter="damping")
            object.__setattr__(self, "damping", c)


class _Joint(StrictModel):
    name: str
    stiffness_nm_per_rad: float = Field(gt=0)
    # an identified file's standard deviation (mechacell cell identify-stiffness): read, kept
    # with the file, not used by the model
    std_nm_per_rad: float | None = Field(None, ge=0)
    damping_nms_per_rad: float | None = Field(None, ge=0)


class _StiffnessFile(StrictModel):
    damping_ratio: float | None = Field(None, gt=0, lt=1)
    joint: list[_Joint] = Field(min_length=1)


def load_joint_stiffness(path: str | Path, joint_names) -> JointStiffness:
    """A joint-stiffness file (TOML ``[[joint]] name, stiffness_nm_per_rad`` and optionally
    ``damping_nms_per_rad``, every joint's or none; else ``damping_ratio``, 0.05 where
    absent) for the arm whose chain has ``joint_names``, in the chain's order."""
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
    damped = {j.name: j.damping_nms_per_rad for j in data.joint
              if j.damping_nms_per_rad is not None}
    if damped and len(damped) != len(given):
        raise InputError(f"{path}: give damping_nms_per_rad for every joint or for none "
                         f"(missing for {', '.join(n for n in joint_names if n not in damped)})")
    if damped and data.damping_ratio is not None:
        raise InputError(f"{path}: give the joints' damping_nms_per_rad or one damping_ratio, "
                         "not both (the joints' damping sets each mode's ratio)")
    return JointStiffness(np.array([given[n] for n in joint_names]),
                          0.05 if data.damping_ratio is None else data.damping_ratio,
                          str(path),
                          np.array([damped[n] for n in joint_names]) if damped else None)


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


#: the most a stiffness tapped from modes may move per unit of relative error in the
#: frequencies before the fit is refused as not determined (20: 1 % gives 20 %)
MAX_NOISE_GAIN = 20.0
#: the farthest a tapped stiffness may land from its prior (given within a factor 3)
MAX_FROM_PRIOR = 30.0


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
    # what a 1 % error in every frequency does to each stiffness, in per cent: the rank
    # test passes on fits that are determined in name only (the UR5's 4 lowest modes at
    # 5 poses: 32-18000 here, errors of 25 % to runaway; all 6 modes: 1.2-2.6), and a
    # fit's own standard deviations vanish with its residual on clean data
    gain = np.sqrt(np.clip(np.diag(np.linalg.pinv(jac.T @ jac)), 0.0, None))
    # ... and a stiffness run far from a prior given within a factor of 3 is a fit that
    # found another minimum, not the arm (measured: 4 modes at 1 % noise, wrist 3 at
    # 4e8 times the truth with a 1 % "standard deviation")
    far = np.abs(np.log10(np.exp(sol.x) / guess)) > np.log10(MAX_FROM_PRIOR)
    weak = [arm.joint_names[j] for j in np.flatnonzero((gain > MAX_NOISE_GAIN) | far)]
    if weak:
        raise InputError(f"these poses and modes hardly determine joint(s) {', '.join(weak)} "
                         f"(1 % error in a frequency would move its stiffness by "
                         f"{100 * float(gain.max()):.0f} % or more, or the fit ran more "
                         f"than {MAX_FROM_PRIOR:g} times from the prior): measure more of "
                         "the arm's modes at each pose, or more poses")
    r = sol.fun
    k = np.exp(sol.x)
    return StiffnessFit(k, k * standard_deviations(jac, r), float(np.sqrt(np.mean(r * r))),
                        len(meas))


def modal_damping(stiffness: JointStiffness, shapes: np.ndarray, omega: np.ndarray):
    """Each mode's damping ratio: the joints' damping projected on it,
    ``ζ_r = φ_rᵀ C φ_r / (2 ω_r)`` (``φ`` mass-normalised, the off-diagonal coupling of a
    damping that is not proportional left out: second order in the damping), or the one
    modal ratio where the joints' damping is not given."""
    if stiffness.damping is None:
        return np.full(omega.size, stiffness.damping_ratio)
    with np.errstate(divide="ignore"):
        return _damping_rows(shapes, omega) @ stiffness.damping


def _damping_rows(shapes: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """The linear map from the joints' dampings to the modes' ratios, (modes, joints):
    ``φ_jr² / (2 ω_r)``."""
    return (shapes ** 2).T / (2.0 * omega[:, None])


@dataclass(frozen=True)
class DampingFit:
    """Identified joint dampings [N m s/rad, N s/m] with their standard deviations, the
    ratios' relative misfit (rms) and the count of modes measured."""

    damping: np.ndarray
    damping_std: np.ndarray
    residual_rel_rms: float
    measurements: int


def identify_damping(arm, stiffness: JointStiffness, poses, ratios) -> DampingFit:
    """Joint dampings from the damping ratios of the arm's lowest modes measured at
    several poses (tap tests, each fitted by :mod:`mechacell.modal`), the stiffnesses
    known (:func:`identify_from_modes`, or a static identification).

    The ratio of mode ``r`` at a pose is linear in the dampings (:func:`modal_damping`),
    so they come by bounded least squares on the relative misfits, with standard
    deviations from the fit's covariance.

    Parameters
    ----------
    arm : :class:`~mechacell.cell.ArmDynamics`.
    stiffness : the joints' stiffnesses (its damping is not used).
    poses : (P, n) joint values.
    ratios : P sequences of the measured damping ratios of the lowest modes, in the order
        of their frequencies.
    """
    from scipy.linalg import eigh
    from scipy.optimize import lsq_linear

    poses = np.asarray(poses, dtype=float).reshape(-1, arm.n_joints)
    meas = [np.asarray(z, dtype=float).reshape(-1) for z in ratios]
    n = arm.n_joints
    if len(meas) != poses.shape[0]:
        raise InputError(f"one list of damping ratios per pose: {poses.shape[0]} poses, "
                         f"{len(meas)} lists", parameter="ratios")
    if any(z.size == 0 or z.size > n or not np.all(np.isfinite(z) & (z > 0) & (z < 1))
           for z in meas):
        raise InputError(f"each pose needs 1 to {n} damping ratios in (0, 1)",
                         parameter="ratios")
    rows = []
    for q, z in zip(poses, meas, strict=True):
        w2, phi = eigh(np.diag(stiffness.stiffness), arm.mass_matrix(q))
        w = np.sqrt(np.clip(w2[:z.size], 1e-300, None))
        rows.append(_damping_rows(phi[:, :z.size], w) / z[:, None])
    a = np.concatenate(rows)
    b = np.ones(a.shape[0])
    if a.shape[0] <= n or np.linalg.matrix_rank(a) < n:
        raise InputError(f"{a.shape[0]} measured ratios cannot determine {n} joint dampings: "
                         "measure more modes or poses", parameter="ratios")
    scale = np.linalg.norm(a, axis=0)
    c = lsq_linear(a / scale, b, bounds=(0.0, np.inf), method="bvls").x / scale
    on_bound = [arm.joint_names[j] for j in np.flatnonzero(c <= 0)]
    if on_bound:
        raise InputError(f"the fit puts joint(s) {', '.join(on_bound)} on the bound of no "
                         "damping at all (the ratios ask for less than none there): check "
                         "the ratios' matching to the modes, or measure more of them",
                         parameter="ratios")
    r = a @ c - b
    return DampingFit(c, standard_deviations(a, r), float(np.sqrt(np.mean(r * r))), a.shape[0])
