"""The loop's two products, without temporaries: ``mat @ z`` and a plant's outputs."""

from __future__ import annotations

from ..jit import njit

__all__ = ["matvec", "plant_outputs"]


@njit(cache=True, nogil=True, fastmath={"contract", "reassoc", "nsz", "arcp"})
def matvec(mat, z, out):
    """out = mat @ z without temporaries. Reassociation lets the sums vectorise; no
    nnan/ninf, so a diverging state still reaches the loop's divergence check."""
    for i in range(out.shape[0]):
        acc = 0.0
        for j in range(z.shape[0]):
            acc += mat[i, j] * z[j]
        out[i] = acc


@njit(cache=True, nogil=True)
def plant_outputs(cmat, dmat, x, u, y):
    """y = C x + D u in place."""
    matvec(cmat, x, y)
    for q in range(y.shape[0]):
        acc = 0.0
        for p in range(u.shape[0]):
            acc += dmat[q, p] * u[p]
        y[q] += acc
