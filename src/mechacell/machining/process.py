"""The milling process: tool, cutting coefficients, immersion and the cutting force.

The standard 2-D model (Altintas & Budak 1995; Insperger & Stépán 2004): x is the feed,
y the normal, tooth angles φ are measured clockwise from y. Tooth j's chip thickness is
``h_j = fz sin φ_j + n_jᵀ (r(t) - r(t - τ))`` with ``n_j = (sin φ_j, cos φ_j)`` and r the
tool's displacement relative to the workpiece, and the forces on the tool are
``F_t = Kt a h + Kte a``, ``F_r = Kr a h + Kre a``,
``Fx = -F_t cos φ - F_r sin φ``, ``Fy = F_t sin φ - F_r cos φ``, for a tooth in the cut
(``g(φ_j) = 1`` between the entry and exit angles, and ``h_j > 0`` in the nonlinear model).

Everything is SI: coefficients in N/m² (Kt, Kr) and N/m (Kte, Kre), lengths in m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ..errors import InputError, require_int, require_positive

__all__ = ["Tool", "Cutting", "Process", "directional_matrix", "tooth_directional_matrix",
           "mean_directional_matrix",
           "static_force_harmonics"]


@dataclass(frozen=True)
class Tool:
    """An end mill: number of teeth, diameter [m] and, optionally, unequal pitch.

    ``pitch_deg`` are the angles between successive teeth [deg], summing to 360; equal
    pitch when omitted.
    """

    teeth: int
    diameter_m: float = 0.02
    pitch_deg: tuple[float, ...] | None = None

    def __post_init__(self):
        require_int("the number of teeth", self.teeth, low=1)
        require_positive("the tool diameter", self.diameter_m)
        if self.pitch_deg is not None:
            p = np.asarray(self.pitch_deg, dtype=float)
            if p.size != self.teeth or not np.all(np.isfinite(p)) or np.any(p <= 0) \
                    or abs(p.sum() - 360.0) > 1e-6:
                raise InputError(f"pitch_deg needs {self.teeth} positive angles summing "
                                 f"to 360, got {p.tolist()}")

    def tooth_angles(self) -> np.ndarray:
        """Each tooth's angle behind tooth 0 [rad] at one instant."""
        if self.pitch_deg is None:
            return 2 * np.pi * np.arange(self.teeth) / self.teeth
        return np.radians(np.concatenate([[0.0], np.cumsum(self.pitch_deg)[:-1]]))

    @property
    def equal_pitch(self) -> bool:
        return self.pitch_deg is None or bool(np.allclose(self.pitch_deg,
                                                          360.0 / self.teeth))

    @property
    def teeth_per_period(self) -> int:
        """Tooth periods in the cut's principal period: one for an equal pitch, every
        tooth (a revolution) for an unequal one."""
        return 1 if self.equal_pitch else self.teeth


@dataclass(frozen=True)
class Cutting:
    """Cutting coefficients: tangential and radial (N/m²) and edge (N/m)."""

    kt: float
    kr: float
    kte: float = 0.0
    kre: float = 0.0
    source: str = ""

    def __post_init__(self):
        require_positive("Kt", self.kt)
        for name in ("kr", "kte", "kre"):
            require_positive(name.capitalize(), getattr(self, name), allow_zero=True)


@dataclass(frozen=True)
class Process:
    """A cut: the tool, the coefficients, the radial immersion ae/D and the direction.

    Down-milling cuts from ``φ_st = arccos(2 ae/D - 1)`` to ``φ_ex = π``; up-milling from 0
    to ``arccos(1 - 2 ae/D)``. ``feed_per_tooth_m`` only sets the static force.

    ``overlap`` μ is the share of the dynamic chip the previous tooth's surface sets:
    ``h = n·(μ r(t - τ) - r(t))`` (the overlap factor of Tlusty and of the robotic
    milling literature). 1, milling's usual, is regeneration; 0 leaves the present
    vibration alone, the mode coupling of Tlusty & Polacek and of Pan et al. (2006),
    whose border does not depend on the speed. The linear methods take any μ in
    [0, 1]; the time-domain cut follows the surface it leaves, μ = 1.
    """

    tool: Tool
    cutting: Cutting
    immersion: float
    milling: Literal["down", "up"] = "down"
    feed_per_tooth_m: float = 1e-4
    overlap: float = 1.0
    name: str = field(default="", compare=False)

    def __post_init__(self):
        imm = float(self.immersion)
        if not math.isfinite(imm) or not 0.0 < imm <= 1.0:
            raise InputError(f"the radial immersion ae/D must be in (0, 1], got "
                             f"{self.immersion!r}")
        if self.milling not in ("down", "up"):
            raise InputError(f"milling must be 'down' or 'up', got {self.milling!r}")
        require_positive("the feed per tooth", self.feed_per_tooth_m, allow_zero=True)
        mu = float(self.overlap)
        if not (math.isfinite(mu) and 0.0 <= mu <= 1.0):
            raise InputError(f"the overlap must be in [0, 1], got {self.overlap!r}",
                             parameter="overlap")

    @property
    def angles(self) -> tuple[float, float]:
        """(entry, exit) angle [rad]."""
        if self.milling == "down":
            return math.acos(2 * self.immersion - 1.0), math.pi
        return 0.0, math.acos(1.0 - 2 * self.immersion)

    def tooth_period_s(self, rpm: float) -> float:
        """The regenerative delay τ = 60 / (N n) of equal pitch [s]."""
        return 60.0 / (self.tool.teeth * rpm)

    def in_cut(self, phi) -> np.ndarray:
        """g(φ): 1 where the tooth angle (any real) lies between entry and exit."""
        st, ex = self.angles
        p = np.mod(phi, 2 * np.pi)
        return ((p >= st) & (p <= ex)).astype(float)


def force_gradient(phi, kt, kr):
    """Σ of one tooth's force gradient (Kt t + Kr n) nᵀ, shape (..., 2, 2)."""
    s, c = np.sin(phi), np.cos(phi)
    return np.stack([np.stack([kt * s * c + kr * s * s, kt * c * c + kr * s * c], -1),
                     np.stack([-kt * s * s + kr * s * c, -kt * s * c + kr * c * c], -1)],
                    -2)


def directional_matrix(process: Process, phase) -> np.ndarray:
    """H(t) at spindle angles ``phase`` [rad] (tooth 0's angle): the dynamic force is
    ``F = -a H (r(t) - r(t - τ))`` [N/m² · m]. Shape ``phase.shape + (2, 2)``."""
    phase = np.asarray(phase, dtype=float)
    out = np.zeros(phase.shape + (2, 2))
    for off in process.tool.tooth_angles():
        out += tooth_directional_matrix(process, phase + off)
    return out


def tooth_directional_matrix(process: Process, angle) -> np.ndarray:
    """One tooth's share of H at its own angles ``angle`` [rad]: zero out of the cut.
    Shape ``angle.shape + (2, 2)``."""
    angle = np.asarray(angle, dtype=float)
    return (process.in_cut(angle)[..., None, None]
            * force_gradient(angle, process.cutting.kt, process.cutting.kr))


def mean_directional_matrix(process: Process) -> np.ndarray:
    """H averaged over a revolution, in closed form (the zeroth-order method's H0)."""
    st, ex = process.angles
    kt, kr = process.cutting.kt, process.cutting.kr

    def prim(p):      # antiderivatives of s c, c², s², over one tooth
        sc, cc, ss = -np.cos(2 * p) / 4, p / 2 + np.sin(2 * p) / 4, p / 2 - np.sin(2 * p) / 4
        return np.array([[kt * sc + kr * ss, kt * cc + kr * sc],
                         [-kt * ss + kr * sc, -kt * sc + kr * cc]])

    return process.tool.teeth / (2 * np.pi) * (prim(ex) - prim(st))


def static_force_harmonics(process: Process, rpm: float, depth_m: float,
                           harmonics: int = 5, samples: int = 4096):
    """The cutting force of a rigid tool (no vibration) as spindle-order harmonics.

    Each tooth cuts ``h = fz sin φ`` while in the cut (the standard model of the module:
    ``F_t = Kt a h + Kte a``, ``F_r = Kr a h + Kre a``, ``Fx = −F_t cos φ − F_r sin φ``,
    ``Fy = F_t sin φ − F_r cos φ``), summed over the teeth at their pitch angles, over one
    revolution.

    Parameters
    ----------
    process
        The cut (feed per tooth included).
    rpm
        Spindle speed [rpm].
    depth_m
        Axial depth of cut [m].
    harmonics
        Tooth-passing harmonics returned (for unequal pitch, the spindle orders up to
        ``harmonics`` times the teeth).
    samples
        Angle samples per revolution.

    Returns
    -------
    mean_n, components
        The mean force ``(Fx, Fy)`` [N] and a list of ``(freq_hz, |Fx|, |Fy|)`` [Hz, N]
        amplitudes of the harmonics (tooth-passing multiples for equal pitch).
    """
    require_positive("the spindle speed", rpm)
    require_positive("the depth of cut", depth_m)
    harmonics = require_int("harmonics", harmonics, low=1, high=samples // 4)
    c = process.cutting
    phi = 2 * np.pi * np.arange(samples) / samples
    fx = np.zeros(samples)
    fy = np.zeros(samples)
    for a0 in process.tool.tooth_angles():
        p = phi + a0
        g = process.in_cut(p)
        h = process.feed_per_tooth_m * np.sin(p)
        ft = g * depth_m * (c.kt * h + c.kte)
        fr = g * depth_m * (c.kr * h + c.kre)
        fx += -ft * np.cos(p) - fr * np.sin(p)
        fy += ft * np.sin(p) - fr * np.cos(p)
    sx, sy = np.fft.rfft(fx) / samples, np.fft.rfft(fy) / samples
    n = process.tool.teeth
    orders = range(n, n * harmonics + 1, n) if process.tool.equal_pitch else \
        range(1, n * harmonics + 1)
    f_rev = rpm / 60.0
    comps = [(k * f_rev, 2 * abs(sx[k]), 2 * abs(sy[k])) for k in orders]
    return (float(sx[0].real), float(sy[0].real)), comps
