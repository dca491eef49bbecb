"""The structure at the tool point: force (Fx, Fy) [N] in, displacement (x, y) [m] out.

Three sources, one interface (:meth:`frf` for the frequency-domain method,
:meth:`statespace` for the time-domain ones):

- :class:`ModalStructure`, modes along a direction (the modal file ``[[mode]]``);
- :class:`StateSpaceStructure`, any linear model (a ``control.StateSpace`` or matrices),
  the devices with their controllers included;
- :class:`MeasuredFRF`, FRFs per direction (CSV ``freq_hz,re,im`` in m/N or UFF type 58),
  for the zeroth-order method only: it has no state space.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import InputError

__all__ = ["Mode", "ModalStructure", "StateSpaceStructure", "MeasuredFRF", "modes_along"]

#: the axes a device may act along
AXES = {"x": (1.0, 0.0), "y": (0.0, 1.0)}


@dataclass(frozen=True)
class Mode:
    """One mode: unit direction (x, y), natural frequency [Hz], damping ratio and modal
    mass [kg] (so the modal stiffness is ``mass (2π f)²``).

    The mode's coordinate is its motion at the structure's point (the tool point, or
    the point a tap test's hammer hit) along ``direction``. ``shape`` optionally gives its
    motion at other named points, per unit of that coordinate: ``(("A", 1.0), ("B",
    0.6), ("C", -0.4))`` for a base measured at a workpiece holder's three feet (a tap
    test at several points, :func:`mechacell.modal.identify_shapes`); empty where only
    the one point was measured.
    """

    direction: tuple[float, float]
    freq_hz: float
    damping: float
    mass_kg: float
    shape: tuple[tuple[str, float], ...] = ()

    def __post_init__(self):
        d = np.asarray(self.direction, dtype=float)
        if d.shape != (2,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0:
            raise InputError(f"a mode's direction must be 'x', 'y' or a nonzero 2-vector, "
                             f"got {self.direction!r}")
        for name, v, lo in (("freq_hz", self.freq_hz, 0.0), ("mass_kg", self.mass_kg, 0.0)):
            if not math.isfinite(v) or v <= lo:
                raise InputError(f"a mode's {name} must be positive, got {v!r}")
        if not math.isfinite(self.damping) or not 0.0 <= self.damping < 1.0:
            raise InputError(f"a mode's damping ratio must be in [0, 1), got "
                             f"{self.damping!r}")
        names = [n for n, _ in self.shape]
        if len(set(names)) != len(names) or not all(
                isinstance(n, str) and n and math.isfinite(v) for n, v in self.shape):
            raise InputError(f"a mode's shape must give each point once, by name, with a "
                             f"finite value, got {self.shape!r}")

    @property
    def unit(self) -> np.ndarray:
        d = np.asarray(self.direction, dtype=float)
        return d / np.linalg.norm(d)

    @property
    def stiffness(self) -> float:
        return self.mass_kg * (2 * np.pi * self.freq_hz) ** 2

    def shape_at(self, points) -> np.ndarray | None:
        """The mode's motion at the named ``points`` per unit of its coordinate, or None
        where the shape names none of them; a shape naming some but not all is refused."""
        have = dict(self.shape)
        missing = [p for p in points if p not in have]
        if len(missing) == len(points):
            return None
        if missing:
            raise InputError(f"the mode at {self.freq_hz:.4g} Hz has a shape at "
                             f"{', '.join(have)}, not at {', '.join(missing)}")
        return np.array([have[p] for p in points], dtype=float)


def modes_along(structure, direction: str = "x") -> list[Mode]:
    """The modes of ``structure`` as seen along the axis ``direction``, lowest first.

    A mode along the unit vector u with modal mass m moves by ``(u·d)`` along d per unit
    of its coordinate, so seen along d it acts as a mass ``m / (u·d)²`` with the same
    frequency and damping (and its shape, per unit of the coordinate seen along d,
    ``1/(u·d)`` times as large). Modes across the axis are left out.

    Parameters
    ----------
    structure
        Any object with ``modes``, each with ``unit``, ``freq_hz``, ``damping`` and
        ``mass_kg`` (a :class:`ModalStructure`).
    direction
        ``"x"`` or ``"y"``.

    Returns
    -------
    list of Mode
        Each along ``direction``; empty where no mode moves along it.
    """
    if direction not in AXES:
        raise InputError(f"direction must be x or y, got {direction!r}")
    d = np.asarray(AXES[direction])
    seen = []
    for m in structure.modes:
        c = float(np.dot(np.asarray(m.unit, dtype=float), d))
        if abs(c) >= 1e-6:
            # the coordinate seen along d is c times the mode's: its shape per unit of it
            # is 1/c times as large
            seen.append(Mode(AXES[direction], m.freq_hz, m.damping, m.mass_kg / c**2,
                             tuple((n, v / c) for n, v in getattr(m, "shape", ()))))
    return sorted(seen, key=lambda m: m.freq_hz)


class _Structure:
    name: str = ""

    def statespace(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError

    def frf(self, freq_hz) -> np.ndarray:
        """G(i 2π f) [m/N], shape ``(n_freq, 2, 2)`` (row: displacement, column: force)."""
        a, b, c = self.statespace()
        s = 2j * np.pi * np.asarray(freq_hz, dtype=float)
        eye = np.eye(a.shape[0])
        return np.stack([c @ np.linalg.solve(si * eye - a, b) for si in s])

    @property
    def natural_freqs_hz(self) -> np.ndarray:
        """The undamped-looking frequencies |λ|/2π of the oscillatory poles, ascending."""
        lam = np.linalg.eigvals(self.statespace()[0])
        return np.sort(np.abs(lam[lam.imag > 0])) / (2 * np.pi)


@dataclass(frozen=True)
class ModalStructure(_Structure):
    """Uncoupled modes, each a mass-spring-damper along its direction."""

    modes: tuple[Mode, ...]
    name: str = ""

    def __post_init__(self):
        if not self.modes:
            raise InputError("a structure needs at least one mode")

    def statespace(self):
        n = len(self.modes)
        a, b, c = np.zeros((2 * n, 2 * n)), np.zeros((2 * n, 2)), np.zeros((2, 2 * n))
        for i, m in enumerate(self.modes):
            w = 2 * np.pi * m.freq_hz
            a[2 * i, 2 * i + 1] = 1.0
            a[2 * i + 1, 2 * i] = -w * w
            a[2 * i + 1, 2 * i + 1] = -2 * m.damping * w
            b[2 * i + 1] = m.unit / m.mass_kg
            c[:, 2 * i] = m.unit
        return a, b, c

    def frf(self, freq_hz):
        w = 2 * np.pi * np.asarray(freq_hz, dtype=float)
        out = np.zeros(w.shape + (2, 2), dtype=complex)
        for m in self.modes:
            wn = 2 * np.pi * m.freq_hz
            h = 1.0 / (m.mass_kg * (wn * wn - w * w + 2j * m.damping * wn * w))
            out += h[:, None, None] * np.outer(m.unit, m.unit)
        return out


@dataclass(frozen=True, eq=False)
class StateSpaceStructure(_Structure):
    """A linear structure ``ẋ = A x + B F``, ``r = C x`` (F: 2 forces, r: 2 displacements).

    Build from matrices or from a ``control.StateSpace`` with :meth:`from_lti`. It must be
    strictly proper (no direct force-to-displacement term) and stable.
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    name: str = ""

    def __post_init__(self):
        a, b, c = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (self.a, self.b, self.c))
        n = a.shape[0]
        if a.shape != (n, n) or b.shape != (n, 2) or c.shape != (2, n):
            raise InputError(f"a structure needs A (n x n), B (n x 2: Fx, Fy) and C (2 x n: "
                             f"x, y); got {a.shape}, {b.shape}, {c.shape}")
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b)) and np.all(np.isfinite(c))):
            raise InputError("the structure's matrices hold NaN or inf")
        if np.max(np.linalg.eigvals(a).real) >= 0:
            raise InputError("the structure is not stable on its own (a pole at or right "
                             "of the imaginary axis)")
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "c", c)

    @classmethod
    def from_lti(cls, sys, name: str = "") -> StateSpaceStructure:
        """From a ``control.StateSpace`` (or transfer function) with inputs (Fx, Fy) and
        outputs (x, y)."""
        import control

        ss = control.ss(sys)
        if ss.ninputs != 2 or ss.noutputs != 2:
            raise InputError(f"the structure must map 2 forces to 2 displacements (x, y), "
                             f"got {ss.ninputs} inputs and {ss.noutputs} outputs")
        if ss.dt not in (0, None):
            raise InputError("the structure must be continuous-time")
        if np.any(np.asarray(ss.D) != 0):
            raise InputError("the structure has a direct force-to-displacement term (D != "
                             "0); a mechanical structure's receptance is strictly proper")
        return cls(np.asarray(ss.A), np.asarray(ss.B), np.asarray(ss.C), name)

    def statespace(self):
        return self.a, self.b, self.c


@dataclass(frozen=True, eq=False)
class MeasuredFRF(_Structure):
    """Direct FRFs per direction on one frequency grid [Hz] (cross terms zero)."""

    freq_hz: np.ndarray
    gxx: np.ndarray | None
    gyy: np.ndarray | None
    name: str = ""

    def __post_init__(self):
        f = np.asarray(self.freq_hz, dtype=float)
        if f.ndim != 1 or f.size < 3 or not np.all(np.isfinite(f)):
            raise InputError("an FRF needs at least 3 finite frequencies")
        if np.any(np.diff(f) <= 0):
            k = int(np.flatnonzero(np.diff(f) <= 0)[0])
            raise InputError(f"the FRF's frequencies must increase strictly: {f[k]:g} Hz "
                             f"is followed by {f[k + 1]:g} Hz")
        if self.gxx is None and self.gyy is None:
            raise InputError("the structure has neither an x nor a y FRF")
        for g in (self.gxx, self.gyy):
            if g is not None and (np.shape(g) != f.shape or not np.all(np.isfinite(g))):
                raise InputError("an FRF must hold one finite complex value per frequency")

    def statespace(self):
        raise InputError("a measured FRF has no state space: use --method zoa, or fit a "
                         "modal model to it")

    def frf(self, freq_hz=None):
        f = np.asarray(self.freq_hz if freq_hz is None else freq_hz, dtype=float)
        out = np.zeros(f.shape + (2, 2), dtype=complex)
        for k, g in ((0, self.gxx), (1, self.gyy)):
            if g is not None:
                out[:, k, k] = (np.interp(f, self.freq_hz, np.real(g))
                                + 1j * np.interp(f, self.freq_hz, np.imag(g)))
        return out

    @property
    def natural_freqs_hz(self) -> np.ndarray:
        peaks = [self.freq_hz[int(np.argmax(np.abs(g)))] for g in (self.gxx, self.gyy)
                 if g is not None]
        return np.sort(np.asarray(peaks))

    @classmethod
    def from_files(cls, x: Path | None, y: Path | None, name: str = "") -> MeasuredFRF:
        """From CSV (``freq_hz,re,im``, m/N) or UFF type-58 files, one per direction, on
        the first file's grid (the other is interpolated onto it)."""
        from .frf_files import read_frf

        read = {k: read_frf(p) for k, p in (("x", x), ("y", y)) if p is not None}
        if not read:
            raise InputError("the structure has neither an x nor a y FRF")
        grid = next(iter(read.values()))[0]
        inside = {}
        for k, (f, g) in read.items():
            if f[0] > grid[0] or f[-1] < grid[-1]:
                grid = grid[(grid >= f[0]) & (grid <= f[-1])]
            inside[k] = (f, g)
        vals = {k: np.interp(grid, f, g.real) + 1j * np.interp(grid, f, g.imag)
                for k, (f, g) in inside.items()}
        return cls(grid, vals.get("x"), vals.get("y"), name)


@dataclass(frozen=True, eq=False)
class SampledStructure(_Structure):
    """A continuous plant under a sampled controller: the active devices.

    Plant ``ẋ = A x + B_f F + B_u u`` with displacement ``r = C_r x`` and measurements
    ``y = C_y x`` (band-limit states included); controller ``x_c+ = A_c x_c + B_c y``,
    ``u = C_c x_c + D_c y`` every ``dt``, its command held (zero-order hold) until the
    next sample. The state is ``[x, x_c, u_held]``. The methods see the hold exactly: the
    discretization steps ``dt / substeps`` and updates the controller on every
    ``substeps``-th node, so a tooth period must hold a whole number of controller samples
    (:meth:`snap_rpm`).
    """

    a: np.ndarray
    b_f: np.ndarray
    b_u: np.ndarray
    c_r: np.ndarray
    c_y: np.ndarray
    ctrl: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    dt: float
    name: str = ""

    @property
    def sizes(self) -> tuple[int, int, int]:
        return self.a.shape[0], self.ctrl[0].shape[0], self.b_u.shape[1]

    def with_delay(self, samples: int = 1) -> SampledStructure:
        """The same loop with the command applied ``samples`` controller periods late (a
        computation that takes the whole period, as the simulator's ``delay=True``): a
        register of the last commands appended to the controller's state."""
        if int(samples) != samples or samples < 0:
            raise InputError(f"the delay must be a whole number of samples >= 0, got "
                             f"{samples!r}")
        ak, bk, ck, dk = (np.atleast_2d(np.asarray(m, dtype=float)) for m in self.ctrl)
        nu = ck.shape[0]
        for _ in range(int(samples)):
            nc = ak.shape[0]
            ak = np.block([[ak, np.zeros((nc, nu))], [ck, np.zeros((nu, nu))]])
            bk = np.vstack([bk, dk])
            ck = np.hstack([np.zeros((nu, nc)), np.eye(nu)])
            dk = np.zeros_like(dk)
        late = f", command {int(samples)} sample{'s' if samples != 1 else ''} late"
        return replace(self, ctrl=(ak, bk, ck, dk),
                       name=self.name + (late if samples else ""))

    def snap_rpm(self, rpm: float, teeth: int) -> float:
        """The speed nearest ``rpm`` whose tooth period is a whole number of samples."""
        m = max(2, round(60.0 / (teeth * rpm * self.dt)))
        return 60.0 / (teeth * m * self.dt)

    def statespace(self):
        raise InputError("a sampled loop has no continuous state space; its methods step "
                         "it at the controller's rate (sdm, the time domain) or read its "
                         "sampled frequency response (zoa)")

    def step_pattern(self, substeps: int):
        """Per sub-step of one controller period: the full-state transition (the first
        one updates the controller, then advances the plant), and the plant's force
        moments M0, M1, M2 over ``dt / substeps`` (from one exponential)."""
        from scipy.linalg import expm

        n, nc, nu = self.sizes
        h = self.dt / substeps
        size = n + nu
        big = np.zeros((size + 3 * n, size + 3 * n))
        big[:n, :n] = self.a * h
        big[:n, n:size] = self.b_u * h
        eye = np.eye(n)
        o = size
        big[:n, o:o + n] = eye * h
        big[o:o + n, o + n:o + 2 * n] = eye
        big[o + n:o + 2 * n, o + 2 * n:o + 3 * n] = 2 * eye
        e = expm(big)
        phi_p, gam_u = e[:n, :n], e[:n, n:size]
        m0, m1, m2 = e[:n, o:o + n], e[:n, o + n:o + 2 * n], e[:n, o + 2 * n:o + 3 * n]
        tot = n + nc + nu
        adv = np.eye(tot)
        adv[:n, :n] = phi_p
        adv[:n, n + nc:] = gam_u
        ac, bc, cc, dc = self.ctrl
        upd = np.eye(tot)
        upd[n:n + nc, :n] = bc @ self.c_y
        upd[n:n + nc, n:n + nc] = ac
        upd[n + nc:, :n] = dc @ self.c_y
        upd[n + nc:, n:n + nc] = cc
        upd[n + nc:, n + nc:] = 0.0
        phis = [adv @ upd] + [adv] * (substeps - 1)

        def full(mat):
            out = np.zeros((tot, tot))
            out[:n, :n] = mat
            return out

        return phis, full(m0), full(m1), full(m2)

    @property
    def b_full(self) -> np.ndarray:
        n, nc, nu = self.sizes
        return np.vstack([self.b_f, np.zeros((nc + nu, self.b_f.shape[1]))])

    @property
    def c_full(self) -> np.ndarray:
        n, nc, nu = self.sizes
        return np.hstack([self.c_r, np.zeros((self.c_r.shape[0], nc + nu))])

    def frf(self, freq_hz):
        """The sampled loop's response to a force held over each sample (the model its
        controllers were designed on), at ``e^{iωT}``."""
        from scipy.linalg import matrix_balance, schur, solve_triangular

        phis, m0, _, _ = self.step_pattern(1)
        # balanced (the loop's entries span 1e-12 .. 1e12: metres against volts per
        # m/s²), then the Schur form once (A_d = D Z T Z^H D^-1, T triangular; stable
        # where eigenvectors are not, as for a delay line's nilpotent block), and one
        # triangular solve per frequency instead of a dense one
        a_b, scale = matrix_balance(phis[0], permute=False)
        t_mat, z_mat = schur(a_b, output="complex")
        b_t = z_mat.conj().T @ np.linalg.solve(scale, m0 @ self.b_full)
        c_t = self.c_full @ scale @ z_mat
        z = np.exp(2j * np.pi * np.asarray(freq_hz, dtype=float) * self.dt)
        diag = np.diag_indices(t_mat.shape[0])
        shifted = -t_mat
        out = np.empty((z.size, c_t.shape[0], b_t.shape[1]), dtype=complex)
        for i, zi in enumerate(z):
            shifted[diag] = zi - t_mat[diag]
            out[i] = c_t @ solve_triangular(shifted, b_t, check_finite=False)
        # the displacement after the update-and-advance step: one sample's lag, as read
        return out

    @property
    def natural_freqs_hz(self) -> np.ndarray:
        lam = np.linalg.eigvals(self.a)
        return np.sort(np.abs(lam[lam.imag > 0])) / (2 * np.pi)

    def poles(self) -> np.ndarray:
        """The closed loop's poles as continuous equivalents ``ln z / T``."""
        phis, _, _, _ = self.step_pattern(1)
        z = np.linalg.eigvals(phis[0])
        z = z[np.abs(z) > 1e-12]
        return np.log(z.astype(complex)) / self.dt
