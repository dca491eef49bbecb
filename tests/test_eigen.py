"""The compiled eigenvalue helpers (mechacell.eigen) against NumPy's."""

import numpy as np

from mechacell.eigen import roots_inside_unit_circle


def test_unit_circle_test_agrees_with_numpys_roots():
    """Oracle: ``np.roots``' moduli, on random polynomials of degree 0-11 (leading and
    trailing zeros, scales 1e-3 to 1e3), half of them scaled to put their largest root
    near the circle; and the degenerate ones."""
    rng = np.random.default_rng(0)
    for _ in range(3000):
        p = rng.normal(size=rng.integers(1, 13)) * rng.choice([1e-3, 1.0, 1e3])
        if p.size > 1 and rng.random() < 0.5:
            big = np.max(np.abs(np.roots(p)))
            if big > 0:
                # p(c x) has the roots r / c: the largest at 0.9-1.1
                c = big / rng.uniform(0.9, 1.1)
                p = p * c ** np.arange(p.size - 1, -1, -1)
        if rng.random() < 0.2:
            p = np.r_[0.0, p]
        if rng.random() < 0.2:
            p = np.r_[p, 0.0]
        assert roots_inside_unit_circle(p) == bool(np.all(np.abs(np.roots(p)) < 1.0)), p
    assert roots_inside_unit_circle([0.0]) and roots_inside_unit_circle([2.0])
    assert roots_inside_unit_circle([1.0, -0.5]) and not roots_inside_unit_circle([1.0, -1.0])
    assert not roots_inside_unit_circle([1.0, np.nan])
