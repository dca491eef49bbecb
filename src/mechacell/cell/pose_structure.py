"""The robot-held spindle at a pose as one structure: the arm's low modes from the
joint-space eigenproblem, plus the spindle and tool's own (pose-independent) modes, seen at
the tool point in the cutting plane.

At a pose ``q`` the arm's small motions obey ``M(q) θ̈ + K θ = Jᵀ F`` (joint springs
``K``, rigid links); its modes solve ``K φ = ω² M φ`` (scaled so ``φᵀ M φ = 1``), and
mode ``r`` moves the tool point by ``u_r = J φ_r`` per unit of its coordinate. With
modal damping ``ζ`` the tool point's receptance is ``Σ_r u_r u_rᵀ / (ω_r² − ω² + 2iζω_rω)``,
exactly: each mode is one of :class:`~mechacell.structures.Mode`'s, along the
projection of ``u_r`` on the cutting plane, of mass ``1 / |u_r|²``. The cutting plane is
the plane normal to the tool axis (the tool frame's z); its x is the feed, at ``feed_angle``
from the tool frame's x about z, as the milling models take it (:mod:`mechacell.machining`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import eigh

from ..errors import InputError
from ..machining.process import static_force_harmonics
from ..structures import ModalStructure, Mode
from .arm import ArmDynamics
from .stiffness import JointStiffness, modal_damping

__all__ = ["ArmModes", "arm_modes", "tool_compliance", "structure_at", "PlaneStiffness",
           "plane_stiffness"]

#: a mode that moves the tool point less than this share of the largest mode's motion in
#: the cutting plane is left out (it moves along the tool axis, which the 2-D cut ignores)
MIN_SHARE = 1e-6


@dataclass(frozen=True)
class ArmModes:
    """The arm's modes at a pose: natural frequencies [Hz] (ascending), joint shapes
    (n, n; column r, mass-normalised), the tool point's motion per mode (3, n; tool
    frame) and each mode's damping ratio."""

    freq_hz: np.ndarray
    joint_shapes: np.ndarray
    tool_motion: np.ndarray
    damping_ratio: np.ndarray


def _checked(arm: ArmDynamics, stiffness: JointStiffness) -> np.ndarray:
    k = stiffness.stiffness
    if k.size != arm.n_joints:
        raise InputError(f"{k.size} joint stiffnesses for an arm of {arm.n_joints} joints "
                         f"({', '.join(arm.joint_names)})", parameter="stiffness")
    return k


def arm_modes(arm: ArmDynamics, stiffness: JointStiffness, q) -> ArmModes:
    """The arm's modes at pose ``q`` (:class:`ArmModes`)."""
    k = _checked(arm, stiffness)
    m = arm.mass_matrix(q)
    w2, phi = eigh(np.diag(k), m)                    # K φ = ω² M φ, φᵀ M φ = I
    w = np.sqrt(np.clip(w2, 0.0, None))
    zeta = modal_damping(stiffness, phi, w)
    if not np.all(np.isfinite(zeta) & (zeta > 0) & (zeta < 1)):
        r = int(np.flatnonzero(~(np.isfinite(zeta) & (zeta > 0) & (zeta < 1)))[0])
        raise InputError(f"the joints' damping gives mode {r + 1} ({w[r] / (2 * np.pi):.3g} Hz) "
                         f"a damping ratio of {zeta[r]:.3g} at this pose: the modal model "
                         "needs each in (0, 1) (an undamped joint the mode bends alone, or "
                         "one damped past critical)", parameter="stiffness")
    j = arm.jacobian(q)[:3]
    return ArmModes(w / (2 * np.pi), phi, j @ phi, zeta)


def tool_compliance(arm: ArmDynamics, stiffness: JointStiffness, q) -> np.ndarray:
    """The tool point's static compliance ``J K⁻¹ Jᵀ`` [m/N] (3, 3), tool frame."""
    k = _checked(arm, stiffness)
    j = arm.jacobian(q)[:3]
    return (j / k) @ j.T


def _plane(feed_angle: float) -> np.ndarray:
    c, s = np.cos(feed_angle), np.sin(feed_angle)
    return np.array([[c, s, 0.0], [-s, c, 0.0]])     # rows: feed x, normal y (tool frame)


def structure_at(arm: ArmDynamics, stiffness: JointStiffness, q, *, feed_angle: float = 0.0,
                 tool: ModalStructure | None = None, name: str = "") -> ModalStructure:
    """The tool point at pose ``q`` as a :class:`ModalStructure` in the cutting plane.

    Parameters
    ----------
    arm, stiffness : the arm and its joints' stiffness.
    q : the pose (joint values [rad, m]).
    feed_angle : the feed direction's angle from the tool frame's x, about its z [rad].
    tool : the spindle and tool's own modes, in the tool frame's x and y (pose
        independent: they turn with the tool frame, not with the feed).
    name : the structure's name.
    """
    if not np.isfinite(feed_angle):
        raise InputError(f"feed_angle must be finite, got {feed_angle!r}",
                         parameter="feed_angle")
    modes = arm_modes(arm, stiffness, q)
    plane = _plane(float(feed_angle))
    seen = plane @ modes.tool_motion                  # (2, n) in the cutting plane
    size = np.linalg.norm(seen, axis=0)
    out = [Mode(tuple(seen[:, r] / size[r]), float(modes.freq_hz[r]),
                float(modes.damping_ratio[r]),
                float(1.0 / size[r] ** 2))
           for r in range(size.size) if size[r] > MIN_SHARE * size.max()]
    if tool is not None:
        for m in tool.modes:
            d = plane[:, :2] @ np.asarray(m.unit, dtype=float)
            out.append(Mode(tuple(d / np.linalg.norm(d)), m.freq_hz, m.damping, m.mass_kg))
    return ModalStructure(tuple(out), name or f"{arm.tip} at q = "
                          f"{np.round(np.asarray(q, dtype=float), 4).tolist()}")


@dataclass(frozen=True)
class PlaneStiffness:
    """The tool point's static stiffness in the cutting plane at a pose: its principal
    stiffnesses [N/m] (weakest first) and their directions [rad from the feed], and the
    mean cutting force's direction [rad from the feed] where a cut is given. Mode-coupling
    chatter lives in how these lie against each other (Pan, Zhang, Zhang & Tang 2006: a
    force between the weak and the stiff axes, at the right side of the weak one, couples
    the two); the lobes of :func:`structure_at`'s structure include it, as the 2-D model
    couples the directions, and these numbers say why a posture is weak."""

    stiffness_n_per_m: tuple[float, float]
    directions_rad: tuple[float, float]
    force_angle_rad: float | None = None

    def as_dict(self) -> dict:
        return {"principal_stiffness_n_per_um": [k * 1e-6 for k in self.stiffness_n_per_m],
                "principal_directions_deg": [float(np.rad2deg(a))
                                             for a in self.directions_rad],
                "mean_force_direction_deg": None if self.force_angle_rad is None
                else float(np.rad2deg(self.force_angle_rad))}


def plane_stiffness(arm: ArmDynamics, stiffness: JointStiffness, q, *,
                    feed_angle: float = 0.0, process=None) -> PlaneStiffness:
    """:class:`PlaneStiffness` at pose ``q``; with ``process``, the direction of its mean
    cutting force (which depends on neither the depth nor the speed: it is taken at 1 mm
    and 3000 rpm)."""
    p = _plane(float(feed_angle))
    c = p @ tool_compliance(arm, stiffness, q) @ p.T
    w, v = np.linalg.eigh(c)                      # compliances ascending: stiff first
    order = [1, 0]                                # weakest (most compliant) first
    angles = tuple(float(np.arctan2(v[1, k], v[0, k])) for k in order)
    force = None
    if process is not None:
        (fx, fy), _ = static_force_harmonics(process, 3000.0, 1e-3)
        force = float(np.arctan2(fy, fx))
    return PlaneStiffness((float(1 / w[1]), float(1 / w[0])), angles, force)
