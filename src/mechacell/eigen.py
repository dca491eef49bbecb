"""Eigenvalues in compiled code: LAPACK's ``dgeev`` called from numba, and the stability
tests built on it.

NumPy's and SciPy's ``eigvals`` hold the GIL and spend more in their checks than in the
arithmetic on the small matrices asked here (a Floquet map of 6-50 states per depth of a
lobe search, a companion matrix of degree 4-10 per trial of a tuning search, each 10^4-10^5
times): called from numba, ``dgeev`` runs without the GIL and at its own cost. The binding
is numba's own (``numba.np.linalg._LAPACK().numba_ez_rgeev``, the one its ``eigvals``
uses), a private API: its import fails loudly if it goes, and a test holds the results to
NumPy's.
"""

from __future__ import annotations

import numpy as np
from numba import types
from numba.np.linalg import _LAPACK, ensure_lapack

from .jit import njit

__all__ = ["eigenvalues", "roots_inside_unit_circle"]

ensure_lapack()
_GEEV = _LAPACK().numba_ez_rgeev(types.float64)
_DOUBLE, _NO_VECTORS = ord("d"), ord("N")


@njit(cache=True, nogil=True)
def eigenvalues(a):
    """(real, imaginary parts, LAPACK's info) of the eigenvalues of the square ``a``
    (overwritten: the eigenvalues of its transpose, its rows as LAPACK's columns, are its
    own). Compiled; call it from compiled code."""
    n = a.shape[0]
    wr, wi = np.empty(n), np.empty(n)
    unused = np.empty(1)
    info = _GEEV(_DOUBLE, _NO_VECTORS, _NO_VECTORS, n, a.ctypes, n, wr.ctypes,
                 wi.ctypes, unused.ctypes, 1, unused.ctypes, 1)
    # .ctypes does not keep an array alive: used after the call, they are
    if a.size + unused.size < 0:
        info = -1
    return wr, wi, info


@njit(cache=True, nogil=True)
def _inside(p):
    """1 if every root of ``p`` lies inside the unit circle, 0 if not, -1 if LAPACK did
    not converge."""
    first, last = 0, p.size - 1
    while first <= last and p[first] == 0.0:
        first += 1
    while last >= first and p[last] == 0.0:
        last -= 1               # trailing zeros are roots at 0, inside
    n = last - first
    if n < 1:
        return 1
    for j in range(first, last + 1):
        if not np.isfinite(p[j]):
            return 0
    a = np.zeros((n, n))
    for j in range(n):
        a[0, j] = -p[first + j + 1] / p[first]
    for i in range(1, n):
        a[i, i - 1] = 1.0
    wr, wi, info = eigenvalues(a)
    if info != 0:
        return -1
    for i in range(n):
        if not wr[i] * wr[i] + wi[i] * wi[i] < 1.0:
            return 0
    return 1


def roots_inside_unit_circle(p) -> bool:
    """Whether every root of the polynomial ``p`` (highest power first) lies strictly
    inside the unit circle (a discrete characteristic polynomial: the loop is stable): the
    eigenvalues of the companion matrix ``np.roots`` builds."""
    p = np.ascontiguousarray(p, dtype=float)
    got = _inside(p)
    if got < 0:
        # LAPACK did not converge: numpy's answer (it raises where LAPACK gives up)
        return bool(np.all(np.abs(np.roots(p)) < 1.0))
    return bool(got)
