"""Creep of piezo stacks (thesis Section I §3.1.2 eq. 8 and §4.2.1).

Two descriptions of the slow drift after a voltage step:

* :class:`LogCreep`, the logarithmic law ``y(t) = y0 [1 + gamma log10(t / t0)]``
  (eq. 8), valid for ``t >= t0``;
* :class:`CreepLags`, a transfer function ``G(s) = k0 + sum_i k_i / (tau_i s + 1)``, a
  sum of first-order lags, which (unlike the log law) is a linear operator that a
  simulation can step. The thesis fitted such transfer functions (Figure 21: about 1 µm
  of drift in 16 s). :func:`fit_creep_lags` fits one to a measured step response.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares, nnls

from ..errors import InputError, require_finite, require_positive
from .hysteresis import as_samples

__all__ = ["LogCreep", "CreepLags", "fit_log_creep", "fit_creep_lags"]


@dataclass(frozen=True)
class LogCreep:
    """Eq. 8 with rate ``gamma`` [per decade] and reference time ``t0`` [s]."""

    gamma: float
    t0: float

    def __post_init__(self):
        require_finite("creep gamma", self.gamma)
        require_positive("creep t0", self.t0)

    def step_response(self, t, y0: float = 1.0) -> np.ndarray:
        """Displacement after a step at t = 0 that reads ``y0`` at ``t0``.

        Before ``t0`` the law is not defined (it tends to minus infinity); it is held at
        ``y0`` there.
        """
        t = np.maximum(np.asarray(t, dtype=float), self.t0)
        return y0 * (1.0 + self.gamma * np.log10(t / self.t0))

    def drift(self, t_end: float, y0: float = 1.0) -> float:
        """Drift between ``t0`` and ``t_end`` for a step reading ``y0`` at ``t0``."""
        return float(self.step_response(t_end, y0) - y0)

    @functools.lru_cache(maxsize=32)  # noqa: B019 - frozen, hashable, few instances
    def to_lags(self, t_end: float, n_lags: int = 4) -> CreepLags:
        """The sum of lags whose step response follows this law on [t0, t_end].

        Cached: every plant built from a catalog actuator asks for the same fit, and a
        least-squares fit per simulation was a measurable share of a campaign's time."""
        t = np.geomspace(self.t0, require_positive("t_end", t_end), 400)
        return fit_creep_lags(t, self.step_response(t), n_lags=n_lags,
                              tau_range=(self.t0 / 3, 3 * t_end))[0]


@dataclass(frozen=True)
class CreepLags:
    """``G(s) = k0 + sum_i gains[i] / (taus[i] s + 1)``; gains dimensionless, taus in s."""

    k0: float
    gains: tuple[float, ...]
    taus: tuple[float, ...]

    def __post_init__(self):
        require_finite("creep k0", self.k0)
        if len(self.gains) != len(self.taus):
            raise InputError("creep gains and taus must have the same length")
        for g, tau in zip(self.gains, self.taus, strict=True):
            require_finite("creep gain", g)
            require_positive("creep tau", tau)

    @property
    def static_gain(self) -> float:
        return self.k0 + float(np.sum(self.gains))

    def step_response(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        y = np.full_like(t, self.k0)
        for g, tau in zip(self.gains, self.taus, strict=True):
            y += g * (1.0 - np.exp(-t / tau))
        return y

    def normalised(self) -> CreepLags:
        """The same shape with instantaneous gain 1 (what a PEA model multiplies in)."""
        return CreepLags(1.0, tuple(g / self.k0 for g in self.gains), self.taus)

    def statespace(self):
        """The transfer function as a ``control.StateSpace`` (one state per lag)."""
        import control

        a = np.diag([-1.0 / tau for tau in self.taus])
        b = np.array([[1.0 / tau] for tau in self.taus])
        c = np.array([list(self.gains)])
        return control.ss(a, b, c, [[self.k0]])

    def run(self, u, dt: float, state=None):
        """Filter samples ``u`` (zero-order hold, exact); return ``(y, state)``."""
        u = as_samples("creep input", u)
        dt = require_positive("dt", dt)
        taus = np.asarray(self.taus)
        gains = np.asarray(self.gains)
        x = np.zeros(taus.size) if state is None else np.array(state, dtype=float)
        a = np.exp(-dt / taus)
        y = np.empty_like(u)
        for i, ui in enumerate(u):
            x = a * x + (1.0 - a) * ui
            y[i] = self.k0 * ui + gains @ x
        return y, x


def fit_log_creep(t, y, t0: float) -> tuple[LogCreep, float]:
    """Least-squares fit of eq. 8 to a step response; returns the law and ``y0``."""
    t = as_samples("creep time", t, min_len=3)
    y = as_samples("creep displacement", y, min_len=3)
    if t.size != y.size:
        raise InputError(f"creep time has {t.size} samples but displacement {y.size}")
    t0 = require_positive("t0", t0)
    keep = t >= t0
    if keep.sum() < 3:
        raise InputError(f"fewer than 3 samples after t0 = {t0} s")
    lg = np.log10(t[keep] / t0)
    slope, y0 = np.polyfit(lg, y[keep], 1)
    if y0 == 0:
        raise InputError("creep fit: the displacement at t0 is zero")
    return LogCreep(gamma=slope / y0, t0=t0), float(y0)


def fit_creep_lags(t, y, n_lags: int = 3, tau_range: tuple[float, float] | None = None
                   ) -> tuple[CreepLags, float]:
    """Fit a sum of ``n_lags`` first-order lags to a step response; returns ``(model, rmse)``.

    Non-negative least squares on log-spaced time constants gives the start, then all
    gains and time constants are refined together.
    """
    t = as_samples("creep time", t, min_len=4)
    y = as_samples("creep displacement", y, min_len=4)
    if t.size != y.size:
        raise InputError(f"creep time has {t.size} samples but displacement {y.size}")
    if np.any(np.diff(t) <= 0):
        raise InputError("creep time must increase strictly")
    if n_lags < 1:
        raise InputError(f"n_lags must be >= 1, got {n_lags}")
    lo, hi = tau_range or (max(t[t > 0].min(), 1e-6) if np.any(t > 0) else 1e-3, t[-1])
    taus0 = np.geomspace(lo, hi, n_lags)

    def basis(taus):
        return np.column_stack([np.ones_like(t)] + [1 - np.exp(-t / tau) for tau in taus])

    coef, _ = nnls(basis(taus0), y)

    def resid(p):
        taus = np.exp(p[n_lags + 1:])
        return basis(taus) @ p[: n_lags + 1] - y

    p0 = np.concatenate([coef, np.log(taus0)])
    sol = least_squares(resid, p0, method="lm" if y.size > 2 * n_lags + 1 else "trf")
    coef = sol.x[: n_lags + 1]
    taus = np.exp(sol.x[n_lags + 1:])
    order = np.argsort(taus)
    model = CreepLags(float(coef[0]), tuple(float(c) for c in coef[1:][order]),
                      tuple(float(x) for x in taus[order]))
    rmse = float(np.sqrt(np.mean(resid(sol.x) ** 2)))
    return model, rmse
