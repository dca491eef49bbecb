"""Lobe borders a machinist can cut at: checked against oracles not derived from the code.

- An independent first-order semi-discretization (``tests/sd_reference.py``, written from
  Insperger & Stépán's papers, its own force model, a dense scan of the spectral radius
  from the small-gain bound and a three-level extrapolation): its converged borders are
  stored in ``tests/data/lobe_reference.json`` (``tests/data/make_lobe_reference.py``),
  and one is recomputed here to show the file is that code's output.
- The nonlinear time-domain simulation (teeth leave the cut) either side of a border and
  inside an island.
- A brute-force dense scan of the spectral radius along depth at the border's own
  resolution: no depth below the reported border is unstable.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import sd_reference

from mechacell.errors import InputError
from mechacell.machining import Cutting, ModalStructure, Mode, Process, Tool
from mechacell.machining.border import ISLAND_RTOL, scan_first_crossing
from mechacell.machining.fdm_kernel import (
    monodromy,
    multiplier_moduli,
    multipliers_of,
    spectral_radius,
    step_products,
)
from mechacell.machining.stability import (
    discretized_period,
    resolved_hz,
    sdm_lobes,
    small_gain_depth,
    spectral_radius_at,
)
from mechacell.machining.timedomain import simulate_milling

REFERENCE = json.loads((Path(__file__).parent / "data" / "lobe_reference.json").read_text())
NAMED = ["higher mode under-resolved", "island below the border", "narrow island"]
RANDOM = sorted((k for k in REFERENCE if k.startswith("random")),
                key=lambda k: int(k.split()[1]))


def _case(name):
    c = REFERENCE[name]
    modes = tuple(Mode((ux, uy), f, z, k / (2 * np.pi * f) ** 2)
                  for ux, uy, f, z, k in c["modes"])
    cut = Process(Tool(c["teeth"], 0.02), Cutting(c["kt"], c["kn"]), c["immersion"],
                  c["milling"], 1e-4)
    return ModalStructure(modes, name), cut, c


@pytest.mark.slow
def test_the_reference_file_is_the_reference_codes_output():
    c = REFERENCE["higher mode under-resolved"]
    depth, err, _ = sd_reference.border(c["modes"], c["rpm"], c["teeth"], c["kt"], c["kn"],
                                        c["immersion"], c["milling"])
    assert depth == pytest.approx(c["depth_m"], rel=1e-6)
    # and it converged: the outside check's own reference said 4.2379 mm
    assert depth == pytest.approx(4.2379e-3, rel=2e-4)


def test_there_are_fifty_random_structures_of_every_kind():
    assert len(RANDOM) == 50
    cases = [REFERENCE[k] for k in RANDOM]
    assert {len(c["modes"]) for c in cases} == {1, 2, 3, 4}
    assert {c["teeth"] for c in cases} == {2, 3, 4}
    assert {c["milling"] for c in cases} == {"up", "down"}
    assert any(c["immersion"] == 1.0 for c in cases)
    dirs = {(m[0], m[1]) for c in cases for m in c["modes"]}
    assert (1.0, 0.0) in dirs and (0.0, 1.0) in dirs


@pytest.mark.parametrize("name", NAMED)
def test_the_outside_checks_cases_within_half_a_percent(name):
    """Under-resolved 1300 Hz mode (a flip border was reported that does not exist),
    an island at 3.0-3.6 mm below a 5.55 mm border, and a 3 % wide island at 5.43 mm."""
    structure, cut, c = _case(name)
    lob = sdm_lobes(structure, cut, [c["rpm"]])
    got = lob.critical_depth_m[0]
    assert got == pytest.approx(c["depth_m"], rel=5e-3)
    # the error estimate is honest: the true error within it (and a 0.05 % floor for
    # the reference's own uncertainty)
    assert abs(got - c["depth_m"]) <= lob.error_m[0] + 5e-4 * c["depth_m"]


def test_the_island_below_the_border_is_the_border_and_the_time_domain_agrees():
    structure, cut, c = _case("island below the border")
    a = sdm_lobes(structure, cut, [c["rpm"]]).critical_depth_m[0]
    assert a < 3.1e-3            # not 5.55 mm
    for depth, chatters in ((0.95 * a, False), (1.05 * a, True), (3.3e-3, True),
                            (5.0e-3, False)):      # below, in, above the island
        assert simulate_milling(structure, cut, c["rpm"], depth).chatter is chatters


@pytest.mark.parametrize("name", RANDOM)
def test_random_structures_within_one_percent_and_never_half_a_percent_above(name):
    structure, cut, c = _case(name)
    lob = sdm_lobes(structure, cut, [c["rpm"]])
    got = lob.critical_depth_m[0]
    if c["depth_m"] is None:
        assert not math.isfinite(got) and lob.kind == ["none"]
        return
    assert got == pytest.approx(c["depth_m"], rel=1e-2)
    assert got <= c["depth_m"] * 1.005


#: the dense scan's cases: the three named ones and random ones with a border, the
#: cheapest first (a dense scan is hundreds of spectral radii)
DENSE = NAMED[1:] + [k for k in RANDOM if REFERENCE[k]["depth_m"] is not None
                     and REFERENCE[k]["rpm"] > 9000][:6]


@pytest.mark.parametrize("name", DENSE)
def test_no_depth_below_the_border_is_unstable_on_a_dense_scan(name):
    """A brute-force scan of ρ at the border's own resolution, 0.75 % steps from the
    small-gain bound: the first unstable depth is the reported border (to a step)."""
    structure, cut, c = _case(name)
    lob = sdm_lobes(structure, cut, [c["rpm"]])
    mats = discretized_period(structure, cut, c["rpm"], int(lob.steps[0]) - 1)
    if mats[0].shape[0] != lob.steps[0]:       # a period of 2 stretches: 1 free step
        mats = discretized_period(structure, cut, c["rpm"], int(lob.steps[0]))
    ratio = 1.0075
    depths = small_gain_depth(structure, cut) * ratio ** np.arange(2000)
    depths = depths[depths < 1.02 * lob.critical_depth_m[0]]
    rho = np.array([spectral_radius(*mats[:-2], a) for a in depths])
    assert np.any(rho >= 1)
    first = depths[np.argmax(rho >= 1)]
    assert lob.critical_depth_m[0] <= first * 1.003
    assert lob.critical_depth_m[0] >= first / ratio / 1.003


def test_the_scan_steps_over_no_island_wider_than_its_tolerance():
    """A synthetic ρ(a): stable but for an island 1.2 % wide at 3 mm, where the largest
    multiplier pokes out from 0.995; the main border at 8 mm."""
    def moduli(a):
        island = 1.0 + 0.004 * (1 - ((a - 3.018e-3) / 0.018e-3) ** 2)
        main = 0.6 + 0.4 * a / 8e-3
        return np.array([max(main, island if abs(a - 3.018e-3) < 0.03e-3 else 0.99)])

    lo, hi = scan_first_crossing(moduli, 1e-4, 0.05, ISLAND_RTOL)
    assert 2.99e-3 <= hi <= 3.04e-3


def test_the_json_gives_each_speeds_error_and_steps():
    structure, cut, c = _case("narrow island")
    out = sdm_lobes(structure, cut, [c["rpm"], c["rpm"] + 50]).as_dict()
    assert len(out["depth_error_mm"]) == 2 and len(out["steps"]) == 2
    assert all(e is not None and 0 <= e < 0.01 * d
               for e, d in zip(out["depth_error_mm"], out["critical_depth_mm"], strict=True))


def test_the_steps_follow_the_highest_mode_that_matters():
    structure, cut, _ = _case("higher mode under-resolved")
    assert resolved_hz(structure, cut) == pytest.approx(1300.0, rel=0.01)
    # a mode with a negligible receptance does not drive the step count
    tiny = ModalStructure(structure.modes + (Mode((1.0, 0.0), 9000.0, 0.02, 1e3),))
    assert resolved_hz(tiny, cut) == pytest.approx(1300.0, rel=0.01)


def test_multiplier_moduli_are_sorted_and_the_radius_is_the_first():
    structure, cut, c = _case("narrow island")
    mats = discretized_period(structure, cut, c["rpm"], 40)
    mu = multiplier_moduli(*mats[:-2], 5e-3)
    assert np.all(np.diff(mu) <= 0)
    assert mu[0] == pytest.approx(spectral_radius(*mats[:-2], 5e-3))


def _dense_monodromy(phi, wp, w0, wm, bp, bl, br, c, delays, a):
    """The period map as a product of dense step matrices, written from the scheme's
    formula (``fdm_kernel``'s docstring), not from the kernel's ring buffer: the state
    ``[s_i, r_{i-1}, .., r_{i-1-dmax}]``, each step solving for ``s_{i+1}`` and pushing
    ``r_i = C s_i`` onto the history."""
    p, n = c.shape
    steps, hist = phi.shape[0], int(max(delays)) + 1
    size = n + p * hist

    def slot(k):                        # the columns of r_{i-1-k}
        return slice(n + p * k, n + p * (k + 1))

    total = np.eye(size)
    for i in range(steps):
        lhs = np.eye(n) - a * wp[i] @ br[:, i].sum(0) @ c
        rhs = np.zeros((n, size))
        rhs[:, :n] = phi[i] + a * w0[i] @ bl[:, i].sum(0) @ c
        rhs[:, slot(0)] += a * wm[i] @ bp[:, i].sum(0)
        for j, d in enumerate(delays):
            rhs[:, slot(d - 2)] -= a * wp[i] @ br[j, i]      # r_{i+1-d}
            rhs[:, slot(d - 1)] -= a * w0[i] @ bl[j, i]      # r_{i-d}
            rhs[:, slot(d)] -= a * wm[i] @ bp[j, i]          # r_{i-1-d}
        step = np.zeros((size, size))
        step[:n] = np.linalg.solve(lhs, rhs)
        step[slot(0), :n] = c                                 # r_i = C s_i
        for k in range(1, hist):
            step[slot(k), slot(k - 1)] = np.eye(p)
        total = step @ total
    return total


def _many_modes():
    """The narrow-island case with eight more modes (20 states): above the kernel's
    ``SMALL``, where it multiplies and solves through BLAS and LAPACK."""
    structure, cut, c = _case("narrow island")
    rng = np.random.default_rng(4)
    extra = tuple(Mode((float(np.cos(t)), float(np.sin(t))), f, 0.03, 2e7 / (2 * np.pi * f) ** 2)
                  for t, f in zip(rng.uniform(0, np.pi, 8), rng.uniform(400, 1500, 8),
                                  strict=True))
    return ModalStructure(structure.modes + extra, "many modes"), cut, c


@pytest.mark.parametrize("name", ["narrow island", "island below the border", "many modes"])
def test_the_compiled_period_map_is_the_dense_product_of_its_steps(name):
    """The kernel (depth-free products formed once, a ring-buffer history, its own
    elimination or LAPACK's above ``SMALL`` states, LAPACK's eigensolver called from
    compiled code) against the dense product of step matrices from the formula and
    NumPy's eigenvalues."""
    from mechacell.machining.fdm_kernel import SMALL

    structure, cut, c = _many_modes() if name == "many modes" else _case(name)
    assert (structure.statespace()[0].shape[0] > SMALL) == (name == "many modes")
    for rpm in (c["rpm"], 0.7 * c["rpm"]):
        mats = discretized_period(structure, cut, rpm, 30)
        for a in (1e-3, 4e-3):
            dense = _dense_monodromy(*mats[:-2], a)
            fast = monodromy(*mats[:-2], a)
            assert np.max(np.abs(fast - dense)) <= 1e-10 * np.max(np.abs(dense))
            mu = multipliers_of(step_products(*mats[:-3]), mats[-4], mats[-3], a)
            ref = np.linalg.eigvals(dense)
            ref = ref[np.argsort(-np.abs(ref))][:mu.size]
            assert np.abs(mu) == pytest.approx(np.abs(ref), rel=1e-9, abs=1e-12)


def test_speeds_on_threads_give_the_borders_of_one_thread():
    """Determinism, not correctness: each speed's search is its own."""
    structure, cut, c = _case("island below the border")
    rpm = np.linspace(0.8, 1.2, 7) * c["rpm"]
    one = sdm_lobes(structure, cut, rpm, threads=1)
    two = sdm_lobes(structure, cut, rpm, threads=2)
    assert np.array_equal(one.critical_depth_m, two.critical_depth_m, equal_nan=True)
    assert one.kind == two.kind
    assert np.array_equal(one.error_m, two.error_m, equal_nan=True)


@pytest.mark.parametrize("kw", [{"island_rtol": 0.0}, {"resolution_rtol": float("nan")},
                                {"max_depth_m": -1.0}, {"threads": 0}, {"threads": 1.5}])
def test_bad_search_settings_name_the_parameter(kw):
    structure, cut, c = _case("narrow island")
    with pytest.raises(InputError, match=next(iter(kw))):
        sdm_lobes(structure, cut, [c["rpm"]], **kw)


def test_an_undamped_mode_is_refused_with_its_frequency():
    s = ModalStructure((Mode((1.0, 0.0), 922.0, 0.0, 0.04),))
    cut = Process(Tool(2), Cutting(6e8, 2e8), 0.05, "down")
    for method in (sdm_lobes,):
        with pytest.raises(InputError, match="922 Hz has no damping"):
            method(s, cut, [10000.0])


def test_a_mode_far_above_the_band_is_refused_not_out_of_memory():
    s = ModalStructure((Mode((1.0, 0.0), 1e12, 0.01, 0.04),))
    cut = Process(Tool(2), Cutting(6e8, 2e8), 0.05, "down")
    with pytest.raises(InputError, match="steps a tooth period"):
        sdm_lobes(s, cut, [10000.0])


def test_random_borders_agree_with_the_time_domain_five_percent_either_side():
    """The nonlinear time domain 5 % below (stable) and above (chatter) each border.
    Where ρ moves by less than 0.3 % over those ±5 % (a flat border: random 15's ρ is
    0.998 and 1.0014 there), a 600-period run's growth cannot tell it from 1, so such a
    border is held to the spectral radius's side only."""
    tested = 0
    for name in [k for k in RANDOM if REFERENCE[k]["depth_m"] is not None][:16]:
        structure, cut, c = _case(name)
        a = sdm_lobes(structure, cut, [c["rpm"]]).critical_depth_m[0]
        below, above = (spectral_radius_at(structure, cut, c["rpm"], f * a, steps=80)
                        for f in (0.95, 1.05))
        assert below < 1.0 < above, name
        if min(1.0 - below, above - 1.0) < 3e-3:
            continue
        tested += 1
        assert not simulate_milling(structure, cut, c["rpm"], 0.95 * a, periods=600).chatter, name
        assert simulate_milling(structure, cut, c["rpm"], 1.05 * a, periods=600).chatter, name
    assert tested >= 12
