"""Any linear structure given as matrices or a ``control.StateSpace``: the devices with
their controllers included."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .base import Structure

__all__ = ["StateSpaceStructure"]


@dataclass(frozen=True, eq=False)
class StateSpaceStructure(Structure):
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
