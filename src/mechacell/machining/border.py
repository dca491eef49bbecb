"""The critical depth at one speed: the smallest depth where a Floquet multiplier leaves
the unit circle, found so that an unstable island below the main border is not skipped,
and checked against the discretization.

The spectral radius ρ(a) of the period map is not monotone in depth: a flip (real,
below -1) or Hopf pair can leave the unit circle over a short range of depth and return
(an *island*), below the depth where the cut chatters for good. A root search on
ρ(a) = 1 from a bracket may land on any of the roots; the border is the lowest. So:

1. **From a depth that cannot chatter.** The cut is stable below the small-gain bound
   ``a_sg = 1 / (2 ‖G‖∞ max_t ‖H(t)‖)`` (the regenerative operator ``r ↦ a H(t)
   (r(t) - r(t - τ))`` has gain at most ``2 a max‖H‖``; with the structure's ``‖G‖∞``
   the loop gain is below 1 there); the scan starts there.
2. **A scan whose steps shrink as the multipliers near the circle.** From depth a with
   spectral radius ρ the next depth is ``a·e^u`` with ``u = κ (-ln ρ) / s``: s is the
   fastest rate ``d ln|μ| / d ln a`` any of the largest multipliers (sorted moduli, which
   are continuous in a) rose at over the last step, at least 1; κ = 1/2, so at the rate
   seen none can reach the circle within the step. The step is at most ×1.3 and at
   least ×(1 + ``island_rtol``), which it is wherever ρ ≥ 1 - ``island_rtol``: so no
   island at least ``island_rtol`` of its depth wide is stepped over (and a narrower one
   only where a multiplier rises faster than any did before it).
3. **The root**, by the Illinois method in the first step that ends unstable.
4. **The resolution checked after the fact.** The border again with twice the steps (a
   short scan from 5 % below the first border, the full scan where that is already
   unstable); until two successive borders differ by at most ``resolution_rtol`` of the
   depth (at most three doublings). The finer border is reported, with the difference as
   its error estimate (the method converges at least as the step, so the error of the
   finer one is at most the difference).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

__all__ = ["Border", "find_border", "scan_first_crossing", "ISLAND_RTOL", "RESOLUTION_RTOL"]

#: the widest island (a fraction of its depth) the scan may step over
ISLAND_RTOL = 0.01
#: two successive resolutions' borders agree to this (relative), or the steps double
RESOLUTION_RTOL = 0.003
#: at most this many doublings of the steps
MAX_REFINEMENTS = 3
#: the scan's largest step (×) and its safety factor on the rate seen
MAX_GROWTH = 1.3
KAPPA = 0.5
#: the least rate ``d ln|μ| / d ln a`` the step assumes (a multiplier far from the circle
#: barely moves until it takes off; at take-off the ones seen rise at about 1)
RATE_FLOOR = 0.5
#: the largest multipliers whose rates the step is sized for
TRACKED = 6

#: the sorted moduli of the multipliers at a depth, largest first
Moduli = Callable[[float], np.ndarray]


@dataclass(frozen=True)
class Border:
    """One speed's border: the depth [m] (``inf``: stable up to the cap), the estimated
    discretization error [m], the steps it was found at, whether the resolution check
    passed, and the spectral radii evaluated (the search's cost)."""

    depth_m: float
    error_m: float
    steps: int
    converged: bool
    evaluations: int


def scan_first_crossing(moduli: Moduli, start: float, cap: float,
                        island_rtol: float = ISLAND_RTOL,
                        at_start: np.ndarray | None = None) -> tuple[float, float] | None:
    """(stable depth, unstable depth) of the first step of the scan up from the stable
    ``start`` that ends unstable, or None where the cut is stable up to ``cap``
    (``at_start``: the moduli at ``start``, where the caller has them)."""
    a = start
    mu = moduli(a) if at_start is None else at_start
    if mu[0] >= 1.0:
        raise InputError(f"the cut is unstable at {a:.3g} m, below the small-gain bound; "
                         "the structure is unstable without cutting")
    min_u, max_u = math.log1p(island_rtol), math.log(MAX_GROWTH)
    # rates in ln|μ| scale with the period (μ = e^{λT}): the floor is a share of the
    # distance the largest multiplier has to go, as it would rise on the way
    floor = RATE_FLOOR * min(1.0, -math.log(max(mu[0], 1e-300)))
    rate = floor
    while a < cap:
        u = KAPPA * -math.log(max(mu[0], 1e-300)) / rate
        u = min(max(u, min_u), max_u)
        if mu[0] >= 1.0 - island_rtol:
            u = min_u
        nxt = min(a * math.exp(u), cap)
        mu_n = moduli(nxt)
        if mu_n[0] >= 1.0:
            return a, nxt
        k = min(mu.size, mu_n.size)
        with np.errstate(divide="ignore"):
            rise = (np.log(np.maximum(mu_n[:k], 1e-300)) - np.log(np.maximum(mu[:k], 1e-300)))
        step = math.log(nxt / a)
        rate = max(floor, float(np.max(rise)) / step if step > 0 else floor)
        a, mu = nxt, mu_n
    return None


def _root(moduli: Moduli, lo: float, hi: float, rtol: float) -> float:
    """The depth in ``[lo, hi]`` where ρ = 1 (ρ(lo) < 1 <= ρ(hi)), to ``rtol`` of it: the
    Illinois method (false position that halves the weight of an end kept twice, so both
    ends close in, order 1.44). SciPy's Brent does as well, but importing
    ``scipy.optimize`` was 0.18 s of a one-speed lobe's 1.4 s start."""
    f_lo, f_hi = moduli(lo)[0] - 1.0, moduli(hi)[0] - 1.0
    if f_lo >= 0.0 or f_hi < 0.0:
        raise ValueError(f"no sign change of rho - 1 on [{lo!r}, {hi!r}]")
    last = 0                       # the end moved last: +1 hi, -1 lo
    for _ in range(200):
        if hi - lo <= rtol * hi:
            break
        x = hi - f_hi * (hi - lo) / (f_hi - f_lo)
        if not lo < x < hi:        # rounding at a flat end: bisect
            x = 0.5 * (lo + hi)
        fx = moduli(x)[0] - 1.0
        if fx >= 0.0:
            hi, f_hi = x, fx
            if last == 1:          # lo kept twice: its weight halved
                f_lo *= 0.5
            last = 1
        else:
            lo, f_lo = x, fx
            if last == -1:
                f_hi *= 0.5
            last = -1
    return hi - f_hi * (hi - lo) / (f_hi - f_lo)


def find_border(moduli_at: Callable[[int], Moduli], start: float, cap: float,
                island_rtol: float = ISLAND_RTOL, resolution_rtol: float = RESOLUTION_RTOL,
                max_refinements: int = MAX_REFINEMENTS, rtol: float = 2e-4,
                steps_at: Callable[[int], int] = lambda level: level) -> Border:
    """The border at one speed; ``moduli_at(level)`` gives the multipliers' moduli at
    2**level times the base resolution (``steps_at(level)`` its step count)."""
    count = [0]

    def counted(level):
        fn = moduli_at(level)

        def f(a):
            count[0] += 1
            return fn(a)
        return f

    mod = counted(0)
    mu0 = mod(start)
    while mu0[0] >= 1.0:            # the bound is the continuous loop's; a coarse
        start /= 4.0                # discretization may sit a little off it
        if start < 1e-12:
            raise InputError("the structure is unstable without cutting")
        mu0 = mod(start)
    br = scan_first_crossing(mod, start, cap, island_rtol, mu0)
    if br is None and max_refinements == 0:
        return Border(math.inf, 0.0, steps_at(0), True, count[0])
    if br is None:
        # stable up to the cap: checked once at the finer resolution
        fine = counted(1)
        if fine(cap)[0] < 1.0:
            return Border(math.inf, 0.0, steps_at(1), True, count[0])
        br, mod, level0 = scan_first_crossing(fine, start, cap, island_rtol), fine, 1
        if br is None:
            return Border(math.inf, 0.0, steps_at(1), True, count[0])
    else:
        level0 = 0
    # where a finer resolution follows, its secant sets the border: this root need only
    # land inside the finer check's ±resolution_rtol window
    depth = _root(mod, *br, rtol if max_refinements == 0 else max(rtol, resolution_rtol / 3))
    if max_refinements == 0:       # the resolution is the caller's to vouch for
        return Border(depth, math.nan, steps_at(level0), True, count[0])
    err, converged, level = math.inf, False, level0
    for level in range(level0 + 1, level0 + 1 + max_refinements):
        fine = counted(level)
        guard = depth / 1.05
        mu_guard = fine(guard) if guard > start else None
        stable_guard = mu_guard is not None and mu_guard[0] < 1.0
        if stable_guard:      # the cheap check: the finer border within ±resolution_rtol
            lo, hi = depth * (1 - resolution_rtol), depth * (1 + resolution_rtol)
            r_lo, r_hi = fine(lo)[0], fine(hi)[0]
            if r_lo < 1.0 <= r_hi:
                new = lo + (1.0 - r_lo) / (r_hi - r_lo) * (hi - lo)
                err, depth, converged = abs(new - depth), new, True
                break
        br = (scan_first_crossing(fine, guard, cap, island_rtol, mu_guard) if stable_guard
              else scan_first_crossing(fine, start, cap, island_rtol))
        if br is None:        # the finer resolution is stable to the cap
            return Border(math.inf, abs(cap - depth), steps_at(level), False, count[0])
        new = _root(fine, *br, rtol)
        err = abs(new - depth)
        depth = new
        if err <= resolution_rtol * depth:
            converged = True
            break
    return Border(depth, err, steps_at(level), converged, count[0])
