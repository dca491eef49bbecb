"""A continuous plant under a sampled controller: the active devices' loops, stepped at
the controller's rate."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np
from scipy.linalg import expm, matrix_balance, schur

from ..errors import InputError
from .base import Structure

__all__ = ["SampledStructure"]


@dataclass(frozen=True, eq=False)
class SampledStructure(Structure):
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
    sampled: ClassVar[bool] = True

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
        phis, m0, _, _ = self.step_pattern(1)
        # balanced (the loop's entries span 1e-12 .. 1e12: metres against volts per
        # m/s²), then the Schur form once (A_d = D Z T Z^H D^-1, T triangular; stable
        # where eigenvectors are not, as for a delay line's nilpotent block), and one
        # triangular solve per frequency instead of a dense one: a back substitution
        # row by row over every frequency at once (a Python loop of solves per frequency
        # cost 3 s on a 150-state loop's 4000-point grid)
        a_b, scale = matrix_balance(phis[0], permute=False)
        t_mat, z_mat = schur(a_b, output="complex")
        b_t = z_mat.conj().T @ np.linalg.solve(scale, m0 @ self.b_full)
        c_t = self.c_full @ scale @ z_mat
        z = np.exp(2j * np.pi * np.asarray(freq_hz, dtype=float).ravel() * self.dt)
        n = t_mat.shape[0]
        # (z I - T) x = b, T upper triangular: x_k = (b_k + T[k, k+1:] x[k+1:]) / (z - T_kk)
        x = np.empty((n, z.size, b_t.shape[1]), dtype=complex)
        for k in range(n - 1, -1, -1):
            acc = np.tensordot(t_mat[k, k + 1:], x[k + 1:], axes=1) + b_t[k]
            x[k] = acc / (z - t_mat[k, k])[:, None]
        # the displacement after the update-and-advance step: one sample's lag, as read
        return np.einsum("ck,knp->ncp", c_t, x)

    @property
    def band_limit_hz(self) -> float:
        return 0.5 / self.dt

    @property
    def natural_freqs_hz(self) -> np.ndarray:
        # the plant's modes: the loop's poles hold the controller's and filters' too,
        # which the discretization need not follow as a mode
        lam = np.linalg.eigvals(self.a)
        return np.sort(np.abs(lam[lam.imag > 0])) / (2 * np.pi)

    def poles(self) -> np.ndarray:
        """The closed loop's poles as continuous equivalents ``ln z / T``."""
        phis, _, _, _ = self.step_pattern(1)
        z = np.linalg.eigvals(phis[0])
        z = z[np.abs(z) > 1e-12]
        return np.log(z.astype(complex)) / self.dt
