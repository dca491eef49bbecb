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


def test_the_batched_frequency_response_is_python_controls():
    """Oracle: python-control's ``frequency_response`` (its per-frequency solve), on random
    continuous and sampled systems of 1-24 states, 2 inputs and 3 outputs."""
    import control

    from mechacell.control.response import frequency_response

    rng = np.random.default_rng(0)
    w = 2 * np.pi * np.geomspace(1.0, 4000.0, 200)
    for dt in (0.0, 1e-4):
        for _ in range(30):
            s = control.rss(int(rng.integers(1, 25)), 3, 2, strictly_proper=False)
            if dt:
                s = control.sample_system(s, dt)
            ref = control.frequency_response(s, w, squeeze=False).complex
            np.testing.assert_allclose(frequency_response(s, w), ref, rtol=1e-9, atol=0)
    static = control.ss([], [], [], [[2.0]])
    np.testing.assert_array_equal(frequency_response(static, w[:3]), np.full((1, 1, 3), 2.0))
