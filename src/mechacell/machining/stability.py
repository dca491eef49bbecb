"""Stability lobes: the critical axial depth of cut against spindle speed.

Two methods on one force model (:mod:`mechacell.machining.process`):

- ``zoa``, the zeroth-order approximation (Altintas & Budak 1995): the directional matrix
  replaced by its mean H0, so ``det(I + a (1 - e^{-iωτ}) G(iω) H0) = 0``. For an
  eigenvalue λ(ω) of ``G H0`` with Re λ < 0 the border is ``a = -1 / (2 Re λ)`` at
  ``ωτ = 2 arg λ - π + 2πk`` (lobe k); from any FRF, measured ones included.
- ``sdm``, the full-discretization method (Ding, Ding, Ding & Zhu 2010; first order), a
  semi-discretization of the time-periodic delay system: the Floquet multipliers of one
  principal period (a tooth period, or a revolution for unequal pitch) from a state-space
  structure. Per speed the critical depth is the lowest root of ``ρ(a) = 1`` (spectral
  radius), found by the island-safe scan of :mod:`.border` from the small-gain bound and
  checked at twice the steps; the crossing multiplier tells the kind (``hopf`` for a complex pair,
  ``flip`` (period doubling) for a real one below -1) and, with its eigenvector, the
  chatter frequency.

Both take the process's overlap μ (:class:`~mechacell.machining.process.Process`): the
delayed displacement enters as ``μ r(t - τ)``, so the zeroth order solves
``det(I + a (1 - μ e^{-iωτ}) G H0) = 0`` and the discretization scales its delayed terms.
At μ = 0 (no regeneration) the border is where an eigenvalue of ``G H0`` is real and
negative, ``a = -1 / λ``, at every speed: the mode-coupling limit.
"""

from __future__ import annotations

import logging
import math
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from itertools import chain

import numpy as np
from scipy.linalg import expm

from ..errors import InputError
from ..notes import Note, note_kind, notes_json
from ..structures import SampledStructure, Structure
from ..threads import share_of_cores
from .border import ISLAND_RTOL, MAX_REFINEMENTS, RESOLUTION_RTOL, Border, find_border
from .fdm_kernel import moduli_of, multipliers_of, step_products
from .process import (
    Process,
    directional_matrix,
    force_gradient,
    mean_directional_matrix,
    tooth_directional_matrix,
)

__all__ = ["Lobes", "lobes", "zoa_lobes", "sdm_lobes", "rpm_grid", "spectral_radius_at",
           "zoa_floor"]

#: a sampled loop's speeds moved to a whole number of controller samples per tooth
SPEEDS_SNAPPED = note_kind("lobes.speeds_snapped", "speeds moved to whole controller "
                           "samples per tooth period: {distinct} distinct of {asked}")
#: borders whose discretization error did not settle within the doublings allowed
UNSETTLED = note_kind(
    "lobes.unsettled",
    "the discretization did not settle to {rtol:.1%} at {speeds} speed(s) (first "
    "{first_rpm:.0f} rpm) after {doublings} doublings of the steps: their error estimate "
    "is larger")

log = logging.getLogger(__name__)

#: the discretization's least steps over the cutting part of a period, and its steps per
#: chatter cycle (tests/test_machining.py measures the convergence)
DEFAULT_STEPS = 16
DEFAULT_STEPS_PER_CYCLE = 16.0


@dataclass
class Lobes:
    """A stability lobe diagram: per speed, the critical depth, its kind and the chatter
    frequency (``nan`` / ``"none"`` where the cut is stable up to ``max_depth_m``)."""

    rpm: np.ndarray
    critical_depth_m: np.ndarray
    kind: list[str]
    chatter_hz: np.ndarray
    method: str
    structure: str = ""
    max_depth_m: float = math.inf
    notes: list[Note] = field(default_factory=list)
    #: the zeroth-order method's lowest border over all speeds [m] (:func:`zoa_floor`),
    #: which both methods compute on the way
    floor_m: float = math.nan
    #: per speed, the border's estimated discretization error [m] (``sdm``: the change
    #: from the last doubling of the steps; ``nan`` where stable or for ``zoa``)
    error_m: np.ndarray | None = None
    #: per speed, the steps of the period the border was found at (``sdm``)
    steps: np.ndarray | None = None

    @property
    def min_critical_depth_m(self) -> float:
        finite = self.critical_depth_m[np.isfinite(self.critical_depth_m)]
        return float(finite.min()) if finite.size else math.inf

    @property
    def best_pocket(self) -> tuple[float, float]:
        """(rpm, depth [m]) of the deepest stable point on the grid."""
        d = np.where(np.isfinite(self.critical_depth_m), self.critical_depth_m,
                     self.max_depth_m)
        k = int(np.argmax(d))
        return float(self.rpm[k]), float(d[k])

    def as_dict(self) -> dict:
        def mm(x):
            return [None if not math.isfinite(v) else float(v * 1e3) for v in x]

        def hz(x):
            return [None if not math.isfinite(v) else float(v) for v in x]

        m = self.min_critical_depth_m
        return {"rpm": [float(r) for r in self.rpm], "critical_depth_mm": mm(self.critical_depth_m),
                "kind": list(self.kind), "chatter_hz": hz(self.chatter_hz),
                "method": self.method,
                "min_critical_depth_mm": None if not math.isfinite(m) else m * 1e3,
                "structure": self.structure, **notes_json(self.notes),
                "depth_error_mm": (None if self.error_m is None
                                   else mm(np.where(np.isfinite(self.critical_depth_m),
                                                    self.error_m, np.nan))),
                "steps": None if self.steps is None else [int(k) for k in self.steps]}


def rpm_grid(spec: str, name: str = "rpm") -> np.ndarray:
    """``"5000:25000:200"`` (start:stop:step, stop included) as speeds [rpm]; ``name``:
    the parameter the text came in, for the messages."""
    try:
        parts = [float(p) for p in spec.split(":")]
    except ValueError:
        raise InputError(f"{name} must be START:STOP:STEP in rpm, got {spec!r}",
                         parameter=name) from None
    if len(parts) == 1:
        parts = [parts[0], parts[0], 1.0]
    if len(parts) != 3 or not all(math.isfinite(p) for p in parts):
        raise InputError(f"{name} must be START:STOP:STEP in rpm, got {spec!r}", parameter=name)
    lo, hi, step = parts
    if lo <= 0 or step <= 0:
        raise InputError(f"{name} needs a positive start and step, got {spec!r}",
                         parameter=name)
    if hi < lo:
        raise InputError(f"{name}'s range is reversed ({lo:g} > {hi:g})", parameter=name)
    n = int(math.floor((hi - lo) / step + 1e-9)) + 1
    if n > 100_000:
        raise InputError(f"{name} asks for {n} speeds; at most 100000", parameter=name)
    return lo + step * np.arange(n)


# --- zeroth order -----------------------------------------------------------------------
def _grid_frf(structure: Structure):
    """The structure's response grid and its FRF there (on a sampled loop of many
    states, tens of thousands of points and seconds: a diagram computes it once)."""
    f = structure.response_grid()
    return f, structure.frf(f)


def _zoa_eigenvalues(structure: Structure, process: Process, grid=None):
    """The frequency grid and the eigenvalues of ``G H0`` on it, in ``eigvals``' order
    (``grid``: :func:`_grid_frf`'s answer, where already computed)."""
    f, g = grid if grid is not None else _grid_frf(structure)
    return f, eigvals_2x2(g @ mean_directional_matrix(process))


def eigvals_2x2(a: np.ndarray) -> np.ndarray:
    """The eigenvalues of a stack of 2×2 matrices (..., 2, 2) in closed form: the larger
    ``m + √(m² - det)`` with the root's sign that avoids cancellation, the other
    ``det / λ₁`` (``m`` half the trace). LAPACK's general solver per matrix costs 20 ms
    on a lobe's grid of 10⁴ frequencies; this, a fraction of a millisecond, equal to
    it within rounding (tested)."""
    if a.shape[-2:] != (2, 2):
        return np.linalg.eigvals(a)
    a = np.asarray(a, dtype=complex)
    m = 0.5 * (a[..., 0, 0] + a[..., 1, 1])
    det = a[..., 0, 0] * a[..., 1, 1] - a[..., 0, 1] * a[..., 1, 0]
    root = np.sqrt(m * m - det)
    root = np.where((m.conjugate() * root).real >= 0, root, -root)
    big = m + root
    with np.errstate(divide="ignore", invalid="ignore"):
        small = np.where(big != 0, det / big, 0.0)
    return np.stack([big, small], axis=-1)


def _zoa_branches(structure: Structure, process: Process):
    """:func:`_zoa_eigenvalues` with each column one branch followed by continuity:
    ``eigvals`` returns them in no fixed order, and a crossing looked for between two
    different eigenvalues is a false border."""
    f, lam = _zoa_eigenvalues(structure, process)
    return f, _follow_branches(lam)


def _follow_branches(lam: np.ndarray) -> np.ndarray:
    """``lam`` (n_freq, n) with each row's eigenvalues reordered to be nearest the
    previous row's (over every permutation: n is the structure's 2 directions).

    Matching row k to the reordered row k - 1 is matching it to the raw row k - 1 and
    then applying row k - 1's order, so each raw match is found for all rows at once and
    only the orders (small integers) are composed row after row."""
    from itertools import permutations

    perms = np.array(list(permutations(range(lam.shape[1]))))
    if lam.shape[0] < 2 or len(perms) == 1:
        return lam.copy()
    cost = np.stack([np.sum(np.abs(lam[1:, p] - lam[:-1]), axis=1) for p in perms])
    if len(perms) == 2:
        # two branches: each row's order is the identity or the swap, so composing the
        # matches is counting the swaps (a tie keeps the order, as argmin does)
        parity = np.concatenate([[0], np.cumsum(cost[1] < cost[0]) % 2])
        order = np.where(parity[:, None] == 1, perms[1], perms[0])
        return np.take_along_axis(lam, order, axis=1)
    match = perms[np.argmin(cost, axis=0)]            # (n_freq - 1, n)
    order = np.empty((lam.shape[0], lam.shape[1]), dtype=np.intp)
    order[0] = np.arange(lam.shape[1])
    for k in range(1, lam.shape[0]):
        order[k] = match[k - 1][order[k - 1]]
    return np.take_along_axis(lam, order, axis=1)


def zoa_floor(structure: Structure, process: Process, grid=None) -> tuple[float, float]:
    """The ZOA's lowest border over all speeds, ``min -1 / (2 Re λ)`` [m], and the
    frequency [Hz] it chatters at there (the least real part over every eigenvalue: the
    branches' order does not matter here, so they are not followed)."""
    depth, hz = _floor(*_zoa_eigenvalues(structure, process, grid), process.overlap)
    return depth, hz if math.isfinite(depth) else float(structure.natural_freqs_hz.max())


def _floor(f, lam, overlap: float = 1.0) -> tuple[float, float]:
    """The lowest border over every speed and its frequency (``inf``, ``nan`` where none).

    At ω the speed sets ``z = 1 - μ e^{-iωτ}`` anywhere on the circle about 1 of radius
    μ, and a border needs ``z = -1 / (a λ)``: the ray of ``-1/λ`` meets that circle at
    ``t = Re d ± √(Re² d - 1 + μ²)`` (``d`` its direction), the depth ``1 / (t |λ|)``
    least at the far point: ``1 / (-Re λ + √(Re² λ - (1 - μ²) |λ|²))``, which is
    ``-1 / (2 Re λ)`` at μ = 1. Below μ = 1 that needs λ near the negative real axis,
    which a grid may step over, so the branches' crossings of it count too
    (``1 / ((1 + μ) |λ|)`` there)."""
    re, mag = lam.real, np.abs(lam)
    disc = re * re - (1.0 - overlap * overlap) * mag * mag
    ok = (re < 0) & (disc >= 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        depth = np.where(ok, 1.0 / (-re + np.sqrt(np.where(ok, disc, 0.0))), np.inf)
    im = lam.imag
    k, b = np.nonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (re[:-1] < 0) & (re[1:] < 0))
    at_hz = f[np.unravel_index(np.argmin(depth), depth.shape)[0]]
    best = float(np.min(depth))
    if k.size and overlap < 1.0:      # at μ = 1 the grid's own least is the method's
        t = im[k, b] / (im[k, b] - im[k + 1, b])
        cross = -(re[k, b] + t * (re[k + 1, b] - re[k, b]))          # |λ| there
        d = 1.0 / ((1.0 + overlap) * cross)
        j = int(np.argmin(d))
        if d[j] < best:
            best, at_hz = float(d[j]), f[k[j]] + t[j] * (f[k[j] + 1] - f[k[j]])
    if not math.isfinite(best):
        return math.inf, math.nan
    return best, float(at_hz)


def zoa_lobes(structure: Structure, process: Process, rpm) -> Lobes:
    """The zeroth-order lobes at the speeds ``rpm``.

    Per speed, the border is where ``a(ω) = -1 / (λ(ω) (1 - μ e^{-iωτ}))`` is real and
    positive (λ an eigenvalue of ``G H0``, μ the overlap); the lowest such a over the
    frequency grid,
    its crossing interpolated between grid points. Solving per speed, rather than
    tracing lobe curves, keeps the cusps where two lobes meet.

    Parameters
    ----------
    structure
        Anything with ``frf(freq_hz)`` (modal, state-space, measured).
    process
        The cut.
    rpm
        Spindle speeds.

    Returns
    -------
    Lobes
        Kind ``hopf`` everywhere (the method cannot see period doubling).
    """
    structure.require_damped()
    rpm = np.asarray(rpm, dtype=float)
    f, lam = _zoa_branches(structure, process)
    w = 2 * np.pi * f
    best = np.full(rpm.shape, np.inf)
    best_hz = np.full(rpm.shape, np.nan)
    usable = np.abs(lam) > 0
    for i, r in enumerate(rpm):
        z = 1.0 - process.overlap * np.exp(-1j * w * process.tooth_period_s(float(r)))
        with np.errstate(divide="ignore", invalid="ignore"):
            a = np.where(usable, -1.0 / (lam * z[:, None]), np.nan)
        im, re = a.imag, a.real
        cross = (np.sign(im[:-1]) != np.sign(im[1:])) & (re[:-1] > 0) & (re[1:] > 0)
        # a sign change through infinity (z or λ passing zero) is not a border
        cross &= np.isfinite(re[:-1]) & np.isfinite(re[1:]) \
            & (np.abs(a[:-1]) < 1.0) & (np.abs(a[1:]) < 1.0)
        k, b = np.nonzero(cross)
        if k.size == 0:
            continue
        t = im[k, b] / (im[k, b] - im[k + 1, b])
        depth = re[k, b] + t * (re[k + 1, b] - re[k, b])
        j = int(np.argmin(depth))
        best[i] = depth[j]
        best_hz[i] = f[k[j]] + t[j] * (f[k[j] + 1] - f[k[j]])
    kind = ["hopf" if math.isfinite(d) else "none" for d in best]
    return Lobes(rpm, best, kind, best_hz, "zoa", structure.name,
                 floor_m=_floor(f, lam, process.overlap)[0])


# --- full discretization ----------------------------------------------------------------
def _cut_steps(process: Process, rpm: float, steps: int, per_cycle: float,
               chatter_hz: float) -> int:
    """Steps over the cutting part of a period: at least ``steps``, and ``per_cycle`` per
    cycle of the chatter frequency (the interpolated forcing must follow it)."""
    st, ex = process.angles
    pitch = 2 * np.pi / process.tool.teeth
    cut_time = min(ex - st, pitch) / (2 * np.pi * rpm / 60.0)
    return max(int(steps), int(math.ceil(per_cycle * chatter_hz * cut_time)))


def step_weights(a_mat: np.ndarray, dt: float):
    """Φ and the forcing weights (W+, W0, W-) of one step, linear and quadratic, from one
    exponential of a block matrix: its top row holds Φ and the moments
    ``M_k = ∫_0^Δt e^{A(Δt-σ)} (σ/Δt)^k dσ``, k = 0, 1, 2."""
    n = a_mat.shape[0]
    big = np.zeros((4 * n, 4 * n))
    eye = np.eye(n)
    big[:n, :n] = a_mat * dt
    big[:n, n:2 * n] = eye * dt
    big[n:2 * n, 2 * n:3 * n] = eye
    big[2 * n:3 * n, 3 * n:] = 2 * eye
    e = expm(big)
    phi, m0, m1, m2 = e[:n, :n], e[:n, n:2 * n], e[:n, 2 * n:3 * n], e[:n, 3 * n:]
    linear = (m1, m0 - m1, np.zeros((n, n)))
    quadratic = ((m2 + m1) / 2, m0 - m2, (m2 - m1) / 2)
    return phi, linear, quadratic


def _segments(process: Process, steps: int):
    """The principal period of an equal-pitch cutter split where a tooth enters or leaves:
    ``[(start_phase, length, n_steps, cutting)]`` in spindle angle [rad] from tooth 0's
    entry. Every tooth enters and leaves at the same phases modulo the pitch, so there
    are at most two stretches; the cutting ones share ``steps``, a free one is one step."""
    pitch = 2 * np.pi / process.tool.teeth
    st, ex = process.angles
    first = math.fmod(ex - st, pitch)
    if first <= 1e-12 * pitch or ex - st >= pitch * (1 - 1e-12) and first < 1e-9:
        lengths = [pitch]
    else:
        lengths = [first, pitch - first]
    eps = 1e-9 * pitch
    cutting = [bool(process.in_cut(st + sum(lengths[:k]) + eps
                                   + np.array(process.tool.tooth_angles())).any())
               for k in range(len(lengths))]
    cut_len = sum(ln for ln, c in zip(lengths, cutting, strict=True) if c)
    out, at = [], st
    for ln, c in zip(lengths, cutting, strict=True):
        k = max(1, round(steps * ln / cut_len)) if c else 1
        out.append((at, ln, k, c))
        at += ln
    return out


def _step_set(a_mat, lengths_s, quadratic):
    """Φ and the weights of every step (one exponential per distinct length)."""
    cache = {}
    out = ([], [], [], [])
    for dt, quad in zip(lengths_s, quadratic, strict=True):
        key = round(dt, 15)
        if key not in cache:
            cache[key] = step_weights(a_mat, dt)
        phi, lin, qua = cache[key]
        for lst, m in zip(out, (phi, *(qua if quad else lin)), strict=True):
            lst.append(m)
    return tuple(np.ascontiguousarray(np.stack(x)) for x in out)


#: the unequal-pitch grid repeats every common divisor of the pitches; below this many
#: repeats a revolution it is used, else (pitches with no round common divisor) a
#: uniform grid with each delay rounded to a whole step, first order
MAX_PITCH_REPEATS = 72


def _pitch_divisor(pitch_deg) -> float | None:
    """The largest angle [rad] that divides every pitch (so a revolution), to 1e-6 deg,
    or None where a revolution would hold more than :data:`MAX_PITCH_REPEATS` of it."""
    micro = [round(p * 1e6) for p in pitch_deg]
    if any(abs(p * 1e6 - m) > 1e-3 for p, m in zip(pitch_deg, micro, strict=True)):
        return None
    g = math.gcd(*micro, 360_000_000)
    return None if 360_000_000 // g > MAX_PITCH_REPEATS else math.radians(g / 1e6)


def _revolution_nodes(process: Process, steps: int):
    """The nodes [rad] of an unequal-pitch cutter's revolution and each delay in steps.

    The grid repeats every common divisor g of the pitches, so a shift by any pitch maps
    nodes onto nodes and every delay is a whole number of steps; within g the nodes are
    uniform (at least ``steps`` over a tooth's cut) plus every tooth's entry and exit, so
    no step straddles an edge. Without a round g: a uniform grid, the delays rounded."""
    tool = process.tool
    st, ex = process.angles
    window = min(ex - st, 2 * np.pi)
    g = _pitch_divisor(tool.pitch_deg)
    if g is None:
        m = int(math.ceil(steps * 2 * np.pi / window))
        return (2 * np.pi * np.arange(m + 1) / m,
                [max(2, round(p / 360.0 * m)) for p in tool.pitch_deg])
    k = max(1, int(math.ceil(steps * g / window)))
    edges = np.mod(np.concatenate([st - tool.tooth_angles(), ex - tool.tooth_angles()]), g)
    pts = np.sort(np.concatenate([g * np.arange(k) / k, edges]))
    pts = pts[np.r_[True, np.diff(pts) > 1e-9 * g]]
    pts = pts[pts < g * (1 - 1e-9)]
    repeats = int(round(2 * np.pi / g))
    nodes = np.concatenate([pts + i * g for i in range(repeats)] + [[2 * np.pi]])
    return nodes, [int(round(math.radians(p) / g)) * pts.size for p in tool.pitch_deg]


def discretized_period(structure: Structure, process: Process, rpm: float, steps: int):
    """The discretized period at one speed: Φ and the weights per step, B̃ at each step's
    previous, left and right node, the delays, the period [s] and the mean step [s]."""
    a_mat, b_mat, c_mat = structure.statespace()
    omega = 2 * np.pi * rpm / 60.0
    tool = process.tool
    kt, kr = process.cutting.kt, process.cutting.kr
    zero = np.zeros((2, 2))
    if tool.equal_pitch:
        period = 60.0 / (tool.teeth * rpm)
        segs = _segments(process, steps)
        one = len(segs) == 1      # always cutting: the forcing is smooth across periods
        dts, quad, prev, left, right = [], [], [], [], []
        for at, ln, k, cutting in segs:
            h_step = ln / k
            eps = 1e-9 * ln
            i = np.arange(k)
            dts += [h_step / omega] * k
            quad += [cutting and (j > 0 or one) for j in range(k)]
            if cutting:       # each step's node before, left and right, one-sided inside
                nodes = at + h_step * (i[:, None] + np.array([-1, 0, 1]))
                nodes[:, 0] += eps if one else np.where(i > 1, eps, 2 * eps)
                nodes[:, 1] += eps
                nodes[:, 2] -= eps
                h = directional_matrix(process, nodes)
                prev.append(h[:, 0])
                left.append(h[:, 1])
                right.append(h[:, 2])
            else:
                for lst in (prev, left, right):
                    lst.append(np.broadcast_to(zero, (k, 2, 2)))
        hp_, hl_, hr_ = ([np.concatenate(prev)], [np.concatenate(left)],
                         [np.concatenate(right)])
        delays = [len(dts)]
    else:
        period = 60.0 / rpm
        nodes, delays = _revolution_nodes(process, steps)
        lengths = np.diff(nodes)
        eps = 1e-9 * float(lengths.min())
        # node i - 1, i, i + 1 of step i (the node before the first: the revolution's last)
        at = np.concatenate([[nodes[-2] - 2 * np.pi], nodes])
        hp_, hl_, hr_, same = [], [], [], []
        for o in tool.tooth_angles():
            right = process.in_cut(at + o + eps)      # in the cut just after a node
            left = process.in_cut(at + o - eps)       # ... and just before it
            h = force_gradient(at + o, kt, kr)
            hp_.append(right[:-2, None, None] * h[:-2])
            hl_.append(right[1:-1, None, None] * h[1:-1])
            hr_.append(left[2:, None, None] * h[2:])
            same.append(right[:-2] == right[1:-1])     # no entry or exit at node i
        # second order where the node before is as far as the next and no tooth enters
        # or leaves between (the Lagrange weights assume even nodes), linear elsewhere
        before = np.r_[lengths[-1], lengths[:-1]]
        even = np.abs(before - lengths) <= 1e-9 * lengths
        quad = list(np.all(same, axis=0) & even)
        dts = list(lengths / omega)

    moving = _moving_directions(c_mat)

    def tilde(hs):
        return np.ascontiguousarray(np.stack([-(b_mat @ h @ moving) for h in hs]))

    phi, wp, w0, wm = _step_set(a_mat, dts, quad)
    return (phi, wp, w0, wm, tilde(hp_), tilde(hl_), tilde(hr_),
            np.ascontiguousarray(moving.T @ c_mat, dtype=float),
            np.asarray(delays, dtype=np.int64), period, period / len(dts))


def _moving_directions(c_mat) -> np.ndarray:
    """(2, p) orthonormal directions in which the tool point can move (the range of C):
    the delayed displacement is kept along these only, so a structure flexible along one
    direction carries one history per step, not two (the discrete map's eigenvalues, most
    of the cost, on about half the size; the dropped ones are exact zeros)."""
    u, sv, _ = np.linalg.svd(np.asarray(c_mat, dtype=float), full_matrices=False)
    keep = sv > 1e-12 * max(float(sv.max(initial=0.0)), np.finfo(float).tiny)
    return np.ascontiguousarray(u[:, keep])


def period_sampled(structure: SampledStructure, process: Process, rpm: float, steps: int,
                    per_cycle: float, chatter_hz: float):
    """The discretized period of a sampled loop: uniform sub-steps of the controller
    period (the controller updated on the first of each), forcing linear over each.

    An unequal-pitch cutter's period is a revolution, its teeth times the tooth period
    (whole controller samples, :meth:`~mechacell.structures.SampledStructure.snap_rpm`). Each
    tooth sits at its angle rounded to a whole sub-step, and its delay is the step count
    to the tooth ahead: the sub-steps cannot also fall on every edge and pitch, as the
    continuous revolution grid's do, because the controller's samples fix them. The
    rounding moves the border little: on the spindle platform's P/PD loop, 170/190 deg
    at 2400-4400 rpm, by under 0.1 % between this grid (one sub-step a sample there) and
    one of 1440 sub-steps a tooth period (``tests/test_device_milling.py`` checks ρ at
    the border on a grid 7-14 times finer)."""
    tool = process.tool
    tau = process.tooth_period_s(rpm)
    m = int(round(tau / structure.dt))
    st, ex = process.angles
    share = min(ex - st, 2 * np.pi / tool.teeth) / (2 * np.pi / tool.teeth)
    need = max(steps / share, per_cycle * chatter_hz * tau)
    k = max(1, min(16, int(math.ceil(need / m))))
    if not tool.equal_pitch:     # the narrowest pitch at least 3 sub-steps: each delay >= 2
        k = max(k, int(math.ceil(3 * 360.0 / (min(tool.pitch_deg) * tool.teeth * m))))
    phis, m0, m1, _ = structure.step_pattern(k)
    per_tooth = m * k
    total = per_tooth * tool.teeth_per_period
    omega = 2 * np.pi * rpm / 60.0
    h = tau / per_tooth
    eps = 1e-9 * h * omega
    t = np.arange(total)
    left, right = omega * h * t + eps, omega * h * (t + 1) - eps
    if tool.equal_pitch:       # the teeth's sum, one delay of a tooth period
        hl, hr = directional_matrix(process, left)[None], directional_matrix(process, right)[None]
        delays = [total]
    else:                      # one term per tooth, each with its own delay
        at = np.round(tool.tooth_angles() / (2 * np.pi) * total).astype(np.int64)
        delays = np.diff(np.r_[at, total])
        offsets = 2 * np.pi * at / total
        hl = np.stack([tooth_directional_matrix(process, left + o) for o in offsets])
        hr = np.stack([tooth_directional_matrix(process, right + o) for o in offsets])
    b = structure.b_full
    moving = _moving_directions(structure.c_full)

    def tilde(hs):
        return np.ascontiguousarray(-(b @ hs @ moving))

    phi = np.ascontiguousarray(np.tile(np.stack(phis), (total // k, 1, 1)))
    wp = np.ascontiguousarray(np.broadcast_to(m1, (total, *m1.shape)))
    w0 = np.ascontiguousarray(np.broadcast_to(m0 - m1, (total, *m0.shape)))
    wm = np.zeros_like(wp)
    return (phi, wp, w0, wm, tilde(np.zeros_like(hl)), tilde(hl), tilde(hr),
            np.ascontiguousarray(moving.T @ structure.c_full),
            np.asarray(delays, dtype=np.int64), tau * tool.teeth_per_period, h)


def spectral_radius_at(structure: Structure, process: Process, rpm: float, depth_m: float,
                       steps: int = DEFAULT_STEPS,
                       steps_per_cycle: float = DEFAULT_STEPS_PER_CYCLE) -> float:
    """The largest |Floquet multiplier| of the cut at one speed and depth (< 1: stable)."""
    rpm = structure.snap_rpm(rpm, process.tool.teeth)
    mats = _period_mats(structure, process, rpm, steps, steps_per_cycle,
                        resolved_hz(structure, process))
    products = overlapped(step_products(*mats[:-3]), process.overlap)
    return float(moduli_of(products, mats[-4], mats[-3], float(depth_m), 1)[0])


def overlapped(products: tuple, overlap: float) -> tuple:
    """:func:`~.fdm_kernel.step_products`' answer with its delayed terms (the history's
    weights ``W B̃_j``) scaled by the overlap μ: ``q = a B̃ (C s - μ r(t - τ))``. The
    present state's products (``lhs``, ``top``, ``before``) are kept."""
    if overlap == 1.0:
        return products
    phi, lhs, top, before, rp, r0, rm, cutting = products
    return phi, lhs, top, before, rp * overlap, r0 * overlap, rm * overlap, cutting


def _classify(structure: Structure, mu: np.ndarray, period: float) -> tuple[str, float]:
    """Kind and chatter frequency [Hz] of the critical multiplier, the largest of ``mu``.
    The vibration holds the frequencies ``(arg μ / 2π + j) / T`` (j integer); the one the
    structure answers most (largest |G|) dominates, the convention of the
    multiple-chatter-frequency analyses (Insperger, Mann, Stépán & Bayly 2003)."""
    m_k = mu[int(np.argmax(np.abs(mu)))]
    if abs(m_k.imag) <= 1e-9 * abs(m_k):
        kind = "flip" if m_k.real < 0 else "fold"
    else:
        kind = "hopf"
    base = abs(np.angle(m_k)) / (2 * np.pi)
    top = 3.0 * float(structure.natural_freqs_hz.max())
    j = np.arange(0, int(top * period) + 2)
    cand = np.concatenate([(j + base) / period, (j + 1 - base) / period])
    cand = cand[cand > 0]
    gain = np.linalg.norm(structure.frf(cand), ord=2, axis=(1, 2))
    return kind, float(cand[int(np.argmax(gain))])


def resolved_hz(structure: Structure, process: Process, f_ref: float | None = None) -> float:
    """The highest frequency [Hz] the discretization must follow: the highest mode that
    matters (its receptance at resonance at least 2 % of the structure's largest), and
    at least the ZOA floor's chatter frequency ``f_ref`` (a controller's loop may chatter
    off any one mode; computed where not given)."""
    if f_ref is None:
        f_ref = zoa_floor(structure, process)[1]
    fn = np.asarray(structure.natural_freqs_hz, dtype=float)
    fn = fn[fn < structure.band_limit_hz]
    if fn.size == 0:
        return f_ref
    gain = np.linalg.norm(structure.frf(fn), ord=2, axis=(1, 2))
    keep = fn[gain >= 0.02 * float(gain.max())]
    return float(max(f_ref, keep.max()))


def small_gain_depth(structure: Structure, process: Process, grid=None) -> float:
    """``1 / ((1 + μ) ‖G‖∞ max_t ‖H(t)‖)`` [m]: below it no depth can chatter (the
    regenerative feedback's gain is at most ``(1 + μ) a max‖H‖``, μ the overlap), the
    border scan's start."""
    _, frf = grid if grid is not None else _grid_frf(structure)
    g = float(np.max(np.linalg.norm(frf, ord=2, axis=(1, 2))))
    angles = np.linspace(0.0, 2 * np.pi, 4097)
    h = float(np.max(np.linalg.norm(directional_matrix(process, angles), ord=2,
                                    axis=(1, 2))))
    return 1.0 / ((1.0 + process.overlap) * g * h)


#: the most steps a period may take (a mode far above the cut's band would ask for
#: millions and exhaust the memory)
MAX_PERIOD_STEPS = 4000


def _period_mats(structure: Structure, process: Process, rpm: float, steps: int, per_cycle: float,
                 f_top: float):
    """The discretized period at one speed (a sampled loop's or a continuous one's)."""
    if structure.sampled:
        return period_sampled(structure, process, rpm, steps, per_cycle, f_top)
    k = _cut_steps(process, rpm, steps, per_cycle, f_top)
    if k > MAX_PERIOD_STEPS:
        raise InputError(f"the structure's mode at {f_top:.4g} Hz needs {k} steps a tooth "
                         f"period at {rpm:g} rpm (at most {MAX_PERIOD_STEPS}): leave modes "
                         "far above the cut's band out of the structure, or raise the "
                         "speed")
    return discretized_period(structure, process, rpm, k)


@dataclass(frozen=True)
class _SpeedBorder:
    """One speed's answer inside :func:`sdm_lobes`: the border search's, and the kind and
    chatter frequency of its critical multiplier (``none``, nan where stable to the cap)."""

    border: Border
    kind: str
    chatter_hz: float


@dataclass(frozen=True)
class _SpeedSearch:
    """What the border search at each speed shares (its inputs, not its state, so the
    speeds can run on threads side by side)."""

    structure: Structure
    process: Process
    steps: int
    steps_per_cycle: float
    f_top: float
    start: float
    max_depth_m: float
    island_rtol: float
    resolution_rtol: float
    refinements: int
    rtol: float

    def at(self, rpm: float, stop: threading.Event | None = None) -> _SpeedBorder:
        """The border at ``rpm``; :class:`_Stopped` at the next kernel call once ``stop``
        is set (a thread cannot be interrupted: Ctrl-C reaches the main thread only)."""
        mats, products, seen = {}, {}, {}

        def check():
            if stop is not None and stop.is_set():
                raise _Stopped

        def mats_at(level):
            check()
            if level not in mats:
                mats[level] = _period_mats(self.structure, self.process, rpm,
                                           self.steps * 2**level,
                                           self.steps_per_cycle * 2**level, self.f_top)
            return mats[level]

        def products_at(level):
            if level not in products:
                check()
                products[level] = overlapped(step_products(*mats_at(level)[:-3]),
                                             self.process.overlap)
            return products[level]

        def moduli_at(level):
            m = mats_at(level)
            pr, c, delays = products_at(level), m[-4], m[-3]

            def moduli(a):
                # the scan and the root ask again for depths they have seen (the bracket)
                key = (level, float(a))
                if key not in seen:
                    check()
                    seen[key] = multipliers_of(pr, c, delays, float(a))
                return np.abs(seen[key])
            return moduli

        # a sampled loop's sub-steps are fixed by its controller's samples (the tests
        # check them against grids 7-14 times finer); its border is not redone finer
        b = find_border(moduli_at, self.start, self.max_depth_m, self.island_rtol,
                        self.resolution_rtol, self.refinements, rtol=self.rtol,
                        steps_at=lambda lv: int(mats_at(lv)[0].shape[0]))
        if not math.isfinite(b.depth_m):
            return _SpeedBorder(b, "none", math.nan)
        level = max(lv for lv in mats if int(mats[lv][0].shape[0]) == b.steps)
        # the critical multiplier: at the least depth just above the border (1 %: the
        # scan's step there) the search saw unstable at its resolution (the bracket's
        # end), else computed there
        above = [a for lv, a in seen if lv == level and b.depth_m <= a
                 <= b.depth_m * (1 + self.island_rtol) and abs(seen[lv, a][0]) >= 1.0]
        if above:
            mu = seen[level, min(above)]
        else:
            mu = multipliers_of(products_at(level), mats[level][-4], mats[level][-3],
                                b.depth_m * (1 + 2 * self.rtol))
        kind, freq = _classify(self.structure, mu, mats[level][-2])
        return _SpeedBorder(b, kind, freq)


class _Stopped(Exception):
    """A speed's search given up because the others were stopped (Ctrl-C)."""


def _each_speed(search: _SpeedSearch, rpm: list[float], threads: int | None) -> list[_SpeedBorder]:
    """The speeds' borders on ``threads`` threads (None: this process's share of the
    cores). The compiled kernel and LAPACK release the GIL, so threads run side by side;
    each speed's answer does not depend on the others', so the result is the same on any
    number of threads."""
    threads = min(len(rpm), share_of_cores(1) if threads is None else threads)
    if len(rpm) >= PROGRESS_FROM:
        log.info(f"lobes at {len(rpm)} speeds on {threads} thread(s)")
    if threads <= 1:
        return _counted((search.at(r) for r in rpm), len(rpm))
    from threadpoolctl import threadpool_limits

    stop = threading.Event()
    pool = ThreadPoolExecutor(threads)
    try:
        # one BLAS thread under each speed's thread, or each LAPACK call would start a
        # pool per core beside the others
        with threadpool_limits(1):
            # the first speed on this thread: it compiles the kernels where the cache is
            # cold (a minute on a busy machine), and a thread that compiles cannot be
            # stopped, where Ctrl-C stops this one
            first = search.at(rpm[0])
            rest = pool.map(lambda r: search.at(r, stop), rpm[1:])
            return _counted(chain([first], rest), len(rpm))
    finally:
        # on Ctrl-C the speeds not started are dropped and the running ones give up at
        # their next kernel call, rather than run to the end
        stop.set()
        pool.shutdown(wait=True, cancel_futures=True)


#: from this many speeds on, the search says how far it is (a tenth at a time)
PROGRESS_FROM = 50


def _counted(answers, total: int) -> list:
    """The answers in order, a progress line each tenth of them (from PROGRESS_FROM)."""
    out, every = [], max(1, total // 10)
    for a in answers:
        out.append(a)
        if total >= PROGRESS_FROM and len(out) % every == 0 and len(out) < total:
            log.info(f"lobes: {len(out)} of {total} speeds")
    return out


def sdm_lobes(structure: Structure, process: Process, rpm, steps: int = DEFAULT_STEPS,
              max_depth_m: float = 0.05, rtol: float = 2e-4,
              steps_per_cycle: float = DEFAULT_STEPS_PER_CYCLE,
              island_rtol: float = ISLAND_RTOL,
              resolution_rtol: float = RESOLUTION_RTOL, threads: int | None = None) -> Lobes:
    """The full-discretization lobes at the speeds ``rpm``.

    Parameters
    ----------
    structure
        A structure with ``statespace()`` (modal or state-space), or a sampled loop.
    process
        The cut.
    rpm
        Spindle speeds.
    steps
        The least discretization steps over the cutting part of a period.
    steps_per_cycle
        And at least this many per cycle of the highest mode that matters
        (:func:`resolved_hz`); the resolution check doubles both.
    max_depth_m
        Depths above this are not searched (reported as stable, ``nan``).
    rtol
        Relative tolerance of the critical depth's root search.
    island_rtol
        The widest unstable island (a fraction of its depth) the depth scan may step
        over (:mod:`mechacell.machining.border`).
    resolution_rtol
        The steps double until two successive borders agree to this.
    threads
        Speeds searched side by side (None: this process's share of the cores,
        :func:`mechacell.threads.share_of_cores`); the answer does not depend on it.

    Returns
    -------
    Lobes
        With each speed's estimated discretization error and step count.
    """
    if int(steps) != steps or steps < 4:
        raise InputError(f"the discretization needs at least 4 steps per period, got "
                         f"{steps!r}")
    for name, v in (("max_depth_m", max_depth_m), ("island_rtol", island_rtol),
                    ("resolution_rtol", resolution_rtol), ("rtol", rtol)):
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"{name} must be a finite number > 0, got {v!r}")
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int)
                                or threads < 1):
        raise InputError(f"threads must be a whole number >= 1 or None, got {threads!r}")
    structure.require_damped()
    rpm = np.asarray(rpm, dtype=float)
    sampled = structure.sampled
    notes = []
    if sampled:       # a tooth period of whole controller samples
        snapped = np.unique([structure.snap_rpm(float(r), process.tool.teeth) for r in rpm])
        if snapped.size < rpm.size:
            notes.append(SPEEDS_SNAPPED(distinct=int(snapped.size), asked=int(rpm.size)))
        rpm = snapped
    grid = _grid_frf(structure)
    floor, floor_hz = zoa_floor(structure, process, grid)
    f_top = resolved_hz(structure, process, floor_hz)
    start = min(small_gain_depth(structure, process, grid), 0.25 * floor
                if math.isfinite(floor) else math.inf, 0.5 * max_depth_m)
    search = _SpeedSearch(structure, process, steps, steps_per_cycle, f_top, start,
                          max_depth_m, island_rtol, resolution_rtol,
                          0 if sampled else MAX_REFINEMENTS, rtol)
    found = _each_speed(search, [float(r) for r in rpm], threads)
    borders = [f.border for f in found]
    stable = np.array([not math.isfinite(b.depth_m) for b in borders])
    # stable up to the cap: no depth and no error (``nan``), as the JSON says
    depth = np.where(stable, np.nan, [b.depth_m for b in borders])
    error = np.where(stable, np.nan, [b.error_m for b in borders])
    n_steps = np.array([b.steps for b in borders], dtype=int)
    kinds = [f.kind for f in found]
    hz = np.array([f.chatter_hz for f in found])
    unresolved = [float(r) for r, b in zip(rpm, borders, strict=True) if not b.converged]
    if unresolved:
        notes.append(UNSETTLED(rtol=float(resolution_rtol), speeds=len(unresolved),
                               first_rpm=unresolved[0], doublings=MAX_REFINEMENTS))
    return Lobes(rpm, depth, kinds, hz, "sdm", structure.name, max_depth_m,
                 notes, floor, error, n_steps)


def lobes(structure: Structure, process: Process, rpm, method: str = "sdm", **kw) -> Lobes:
    """Lobes by ``method`` (``sdm`` or ``zoa``); a measured FRF allows ``zoa`` only."""
    if method == "zoa":
        return zoa_lobes(structure, process, rpm)
    if method == "sdm":
        return sdm_lobes(structure, process, rpm, **kw)
    raise InputError(f"unknown method {method!r} (sdm or zoa)")
