"""Frequency responses of state-space systems over a grid in one batched solve.

python-control's ``frequency_response`` (without slycot, which these machines lack) solves
``(xI - A) X = B`` one frequency at a time in a Python loop, most of a spindle controller
search's time (about 3000 such sweeps); the same solves batched over the grid save the
loop's overhead (``benchmarks/tuning_kernels.py`` measures the two on the same systems).
"""

from __future__ import annotations

import numpy as np

__all__ = ["frequency_response"]


def frequency_response(system, omega) -> np.ndarray:
    """(outputs, inputs, N) complex ``C (xI - A)^-1 B + D`` of a python-control system at
    ``omega`` [rad/s], in the given order: ``x = e^{j omega dt}`` for a discrete system,
    ``j omega`` for a continuous one (python-control's own at a pole of the system)."""
    import control

    ss = system if isinstance(system, control.StateSpace) else control.ss(system)
    w = np.asarray(omega, dtype=float).ravel()
    a, b, c, d = (np.asarray(m, dtype=float) for m in (ss.A, ss.B, ss.C, ss.D))
    n = a.shape[0]
    if n == 0:
        return np.repeat(d[:, :, None].astype(complex), w.size, axis=2)
    x = np.exp(1j * w * ss.dt) if ss.isdtime(strict=True) else 1j * w
    lhs = x[:, None, None] * np.eye(n) - a
    try:
        sol = np.linalg.solve(lhs, np.broadcast_to(b.astype(complex), (w.size, *b.shape)))
    except np.linalg.LinAlgError:
        return control.frequency_response(ss, w, squeeze=False).complex
    return np.moveaxis(c @ sol + d, 0, -1)
