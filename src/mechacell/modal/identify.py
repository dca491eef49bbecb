"""Modal identification of a direct FRF: poles by LSCF (sdypy-EMA), physical poles picked
automatically from the stabilisation diagram, refined with their residues by least
squares.

Why sdypy-EMA: it is the maintained open implementation of the industry's
least-squares complex-frequency estimator, pure NumPy. Its own pole picking is
interactive or needs the frequencies (and snaps close modes onto one pole), and its
LSFD residues on LSCF's noise-biased poles miss the damping of close modes (measured in
``benchmarks/modal_id.py``), so the rest is ours:

1. LSCF gives poles at every model order up to ``max_order``;
2. a pole is *stable* when the previous order has one within ``freq_tol`` in frequency
   and ``damping_tol`` in damping ratio (the classic stabilisation criteria);
3. stable poles are tracked through the orders, each linked to the nearest track of the
   order before: one track per physical mode, so two close modes stay two tracks;
4. a track present in at least ``min_presence`` of the orders is a mode; its pole is the
   member nearest the track's median;
5. each mode's pole is moved to the least-squares optimum of the FRF in its own window
   (:func:`_refine`), a second mode added where the residual shows one (:func:`_split`);
6. the residues and the lower/upper residual terms are the linear least-squares fit for
   those poles (the LSFD step, :func:`linear_fit`); a mode whose residue cannot belong
   to a driving-point receptance (a positive imaginary part: negative modal mass) or
   that adds less than ``min_contribution`` of the FRF at its own frequency is dropped,
   and the rest refitted.

``--modes 73,410`` replaces steps 4–6's choice: the track nearest each given frequency
(within 5 %), or an error naming the stable frequencies there are.

The exponential window of the impact test shifts every pole left by ``1/τ`` and leaves the
residues alone (see :mod:`mechacell.modal.impact`); the poles reported are moved back.

Modal mass from a residue: a mode of a driving-point receptance is
``1 / (m (ω_n² − ω² + 2iζω_nω)) = A/(iω − λ) + A*/(iω − λ*)`` with ``A = −i / (2 m ω_d)``,
so ``m = −1 / (2 ω_d Im A)``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..notes import Note, note_kind, notes_json
from ..structures import AXES, Mode
from .frf import FRF, default_band, low_frequency_slope
from .taptest import QUANTITIES

__all__ = ["IdentifySettings", "FittedMode", "Stabilisation", "ModalFit", "identify",
           "POLE_DROPPED", "SECOND_MODE", "SUSPECT_QUANTITY"]

FLIPPED = note_kind("fit.flipped", "the FRF's sign turned over before the fit (flip_sign)")
BAND_CHOSEN = note_kind("fit.band_chosen",
                        "band {low_hz:.4g}–{high_hz:.4g} Hz chosen from the data (from {why})")
_HELD = {"accelerance": "an accelerance (m/s²/N)", "mobility": "a mobility (m/s/N)"}
#: the receptance's low-frequency slope says the data is another quantity (``held``)
SUSPECT_QUANTITY = note_kind(
    "fit.suspect_quantity",
    render=lambda v: f"the receptance rises as f^{v['slope']:.1f} below its first "
                     f"resonance, as {_HELD[v['held']]} read as a receptance does: declare "
                     "the file's quantity")
RESAMPLED = note_kind("fit.resampled",
                      "the FRF was resampled onto a uniform {df_hz:g} Hz grid for LSCF")
ORDER_CAPPED = note_kind("fit.order_capped", "the LSCF order is capped at {order}: the "
                         "band's {bins} bins from 0 Hz allow no more")
BY_HAND = note_kind("fit.by_hand", render=lambda v: "modes chosen by hand: " + ", ".join(
    f"{f:g}" for f in v["modes_hz"]) + " Hz")
SECOND_MODE = note_kind(
    "fit.second_mode",
    "a second mode next to {near_hz:.4g} Hz ({low_hz:.4g} and {high_hz:.4g} Hz): the "
    "squared error there falls {error_drop_pct:.0f} %")
_DROPPED = {"negative_mass": "negative modal mass",
            "negative_mass_cross": "negative modal mass: a cross FRF? (not a driving point)",
            "small": "too small a contribution"}
#: a pole left out of the fit, and why (``negative_mass``, ``negative_mass_cross``,
#: ``small``)
POLE_DROPPED = note_kind("fit.pole_dropped", render=lambda v: f"pole at {v['freq_hz']:.4g} "
                         f"Hz dropped ({_DROPPED[v['why']]})")
UNDAMPED = note_kind("fit.undamped", "the mode at {freq_hz:.4g} Hz is damped less than the "
                     "window; its damping is not measured (set to 0)")

_FORMS = {"displacement": "receptance", "velocity": "mobility",
          "acceleration": "accelerance"}


@dataclass(frozen=True)
class IdentifySettings:
    """How poles are estimated and picked.

    Attributes
    ----------
    band_hz
        ``(lo, hi)`` fitted; None: chosen from the data (:func:`~.frf.default_band`: from
        a quarter of the first peak, above the coherence's dips, to the hammer's usable
        band).
    max_order
        Highest LSCF model order.
    freq_tol, damping_tol
        Relative change between orders for a stable pole.
    min_presence
        Fraction of the orders a mode's track must be stable in.
    min_contribution
        A mode whose own term is less than this fraction of the FRF's magnitude at its
        frequency is dropped (noise fitted as a pole).
    modes_hz
        Frequencies of the modes to keep (manual override), or None.
    driving_point
        The response was measured where the hammer hit, along its line (the tool-point
        FRF a chatter model needs): every residue must then have a negative imaginary
        part (positive modal mass), and poles without it are dropped. False for a cross
        FRF: residues of both signs are kept, and a mode's mass is the signed
        ``−1/(2 ω_d Im A)`` (a modal constant, not a mass).
    refine
        Move the LSCF poles to the FRF's least-squares optimum (False: LSCF poles and
        linear least-squares residues as they come).
    """

    band_hz: tuple[float, float] | None = None
    max_order: int = 80
    freq_tol: float = 0.01
    damping_tol: float = 0.1
    min_presence: float = 0.3
    min_contribution: float = 0.1
    modes_hz: tuple[float, ...] | None = None
    refine: bool = True
    driving_point: bool = True
    #: the FRF's sign turned over before the fit (an accelerometer mounted facing the
    #: other way, or a hammer channel of the opposite sign convention)
    flip_sign: bool = False

    def __post_init__(self):
        if not 4 <= int(self.max_order) <= 200:
            raise InputError(f"max_order must be in [4, 200], got {self.max_order!r}")
        if self.band_hz is not None:
            lo, hi = self.band_hz
            if not (np.isfinite(lo) and np.isfinite(hi) and 0 <= lo < hi):
                raise InputError(f"the band must be LO,HI with 0 <= LO < HI [Hz], got "
                                 f"{self.band_hz!r}")
        if self.modes_hz is not None:
            if not self.modes_hz or not all(np.isfinite(f) and f > 0 for f in self.modes_hz):
                raise InputError(f"modes_hz must list positive frequencies [Hz], got "
                                 f"{self.modes_hz!r}", parameter="modes_hz")


@dataclass(frozen=True)
class FittedMode:
    """One identified mode.

    Attributes
    ----------
    freq_hz, damping
        Undamped natural frequency [Hz] and viscous damping ratio (window removed).
    residue
        LSFD modal constant A [m/N/s] of ``A/(iω − λ) + conj``.
    mass_kg
        Modal mass from the residue (driving point).
    presence
        Fraction of the orders the mode was stable in.
    """

    freq_hz: float
    damping: float
    residue: complex
    mass_kg: float
    presence: float

    @property
    def pole(self) -> complex:
        w = 2 * np.pi * self.freq_hz
        return complex(-self.damping * w, w * np.sqrt(1 - self.damping ** 2))


@dataclass(frozen=True)
class Stabilisation:
    """The stabilisation diagram: per order, the poles' frequencies [Hz], damping ratios
    and whether each is stable."""

    orders: list[int]
    freq_hz: list[np.ndarray]
    damping: list[np.ndarray]
    stable: list[np.ndarray]


@dataclass
class ModalFit:
    """A modal model of one FRF and how well it fits.

    Attributes
    ----------
    frf
        The FRF fitted (its band).
    modes
        Identified modes, ascending frequency.
    lower_residual, upper_residual
        Residual terms ``−LR/ω² + UR`` [m/N·(rad/s)², m/N] for modes outside the band.
    fit_error
        Relative RMS error of the model against the FRF over the band.
    stabilisation
        The diagram the poles came from.
    notes
        Dropped poles, overrides and warnings.
    """

    frf: FRF
    modes: tuple[FittedMode, ...]
    lower_residual: complex
    upper_residual: complex
    fit_error: float
    stabilisation: Stabilisation
    notes: list[Note] = field(default_factory=list)

    def reconstruct(self, freq_hz=None, *, residuals: bool = True) -> np.ndarray:
        """The model's receptance at ``freq_hz`` (default: the FRF's), window removed."""
        f = self.frf.freq_hz if freq_hz is None else np.asarray(freq_hz, dtype=float)
        return _synth(f, [(m.pole, m.residue) for m in self.modes],
                      self.lower_residual if residuals else 0,
                      self.upper_residual if residuals else 0)

    def modes_along(self, direction=None) -> list:
        """The modes as :class:`~mechacell.structures.Mode` records along
        ``direction`` (``"x"``, ``"y"``, a 2-vector; default: the FRF's own, else x).

        Only a driving-point fit has modal masses; a mode with a negative or infinite
        one (a cross FRF's) is refused."""

        d = direction or self.frf.direction or "x"
        vec = AXES.get(d, d) if isinstance(d, str) else d
        out = []
        for m in self.modes:
            if not (np.isfinite(m.mass_kg) and m.mass_kg > 0):
                raise InputError(f"the mode at {m.freq_hz:.4g} Hz has no positive modal "
                                 "mass (a cross FRF?): a structure file needs the "
                                 "driving-point FRF at the tool")
            out.append(Mode(tuple(vec), m.freq_hz, m.damping, m.mass_kg))
        return out

    def as_dict(self) -> dict:
        return {"channel": self.frf.name, "direction": self.frf.direction,
                "band_hz": [float(self.frf.freq_hz[0]), float(self.frf.freq_hz[-1])],
                "fit_error_pct": 100 * self.fit_error,
                "modes": [{"freq_hz": m.freq_hz, "damping": m.damping,
                           "mass_kg": m.mass_kg, "stiffness_n_per_m":
                           m.mass_kg * (2 * np.pi * m.freq_hz) ** 2,
                           "residue": [m.residue.real, m.residue.imag],
                           "presence": m.presence} for m in self.modes],
                "lower_residual": [self.lower_residual.real, self.lower_residual.imag],
                "upper_residual": [self.upper_residual.real, self.upper_residual.imag],
                **notes_json(self.notes)}


def _synth(f, poles_residues, lr, ur) -> np.ndarray:
    jw = 2j * np.pi * np.asarray(f, dtype=float)
    h = np.zeros(jw.shape, complex)
    for p, a in poles_residues:
        h += a / (jw - p) + np.conj(a) / (jw - np.conj(p))
    with np.errstate(divide="ignore", invalid="ignore"):
        return h + (lr / jw ** 2 if lr else 0) + ur


def _uniform(frf: FRF) -> tuple[FRF, list[Note]]:
    """LSCF needs a uniform grid of multiples of df: resample a ready FRF onto one."""
    if frf.is_uniform() and abs(frf.freq_hz[0] / frf.df - round(frf.freq_hz[0] / frf.df)) \
            < 1e-6:
        return frf, []
    df = float(np.min(np.diff(frf.freq_hz)))
    f = np.arange(np.ceil(frf.freq_hz[0] / df), np.floor(frf.freq_hz[-1] / df) + 1) * df
    # a cubic spline through the samples: a resonance a few samples wide is curved, and
    # straight lines between its samples (0.7 % off at a 2 % mode sampled at a fifth of
    # its half-power width) read to LSCF as a second pole beside it
    from scipy.interpolate import CubicSpline

    h = CubicSpline(frf.freq_hz, frf.h)(f)
    coh = None if frf.coherence is None else np.interp(f, frf.freq_hz, frf.coherence)
    return frf.replaced(f, h, coh), [RESAMPLED(df_hz=df)]


def _lscf(frf: FRF, max_order: int) -> list[np.ndarray]:
    """LSCF poles per order (sdypy-EMA), fitted to the FRF in the form it was measured
    (its noise is white there; receptance from an accelerometer weighs the noisy low
    end a million times more); only the stable-looking half (negative real part,
    positive imaginary part) is kept."""
    from sdypy.EMA.EMA import Model

    # sdypy pads the grid down to 0 Hz itself with np.arange, which can gain or lose a
    # bin to rounding and shift every pole by df: hand it the grid from 0 Hz instead
    df = frf.df
    k = np.rint(frf.freq_hz / df).astype(int)
    f = df * np.arange(k[-1] + 1)
    h = np.zeros(f.size, complex)
    h[k] = frf.as_measured
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = Model(h[None, :], f, lower=float(frf.freq_hz[0]), upper=float(f[-1]),
                      pol_order_high=int(max_order), frf_form=_FORMS[frf.measured_as])
        model.get_poles(method="lscf", show_progress=False)
    return [p[(p.real < 0) & (p.imag > 0)] for p in model.all_poles]


def _tracks(per_order: list[np.ndarray], freq_tol: float, damping_tol: float):
    """Stable poles linked through the orders: a list of tracks, each a list of
    ``(order_index, pole)``, and the per-order stable flags."""
    tracks: list[list[tuple[int, complex]]] = []
    stable_flags = []
    prev = np.array([], complex)
    for k, poles in enumerate(per_order):
        fn = np.abs(poles) / (2 * np.pi)
        zeta = -poles.real / np.abs(poles)
        stable = np.zeros(poles.size, bool)
        if prev.size:
            pf = np.abs(prev) / (2 * np.pi)
            pz = -prev.real / np.abs(prev)
            for i in range(poles.size):
                ok = (np.abs(fn[i] - pf) <= freq_tol * fn[i]) & \
                     (np.abs(zeta[i] - pz) <= damping_tol * max(zeta[i], 1e-12))
                stable[i] = bool(ok.any())
        stable_flags.append(stable)
        taken = set()
        for i in np.argsort(fn):
            if not stable[i]:
                continue
            best, best_d = None, None
            for j, tr in enumerate(tracks):
                if j in taken or tr[-1][0] < k - 2:
                    continue
                last = tr[-1][1]
                d = abs(abs(last) - abs(poles[i])) / abs(poles[i])
                if d <= freq_tol and (best_d is None or d < best_d):
                    best, best_d = j, d
            if best is None:
                tracks.append([(k, complex(poles[i]))])
                taken.add(len(tracks) - 1)
            else:
                tracks[best].append((k, complex(poles[i])))
                taken.add(best)
        prev = poles
    return tracks, stable_flags


def _merge_fragments(tracks, freq_tol: float, damping_tol: float):
    """Tracks that are pieces of one pole's: the same frequency and damping within the
    stability tolerances, at (nearly) disjoint orders. A spurious pole that comes and
    goes next to a physical one breaks its track where it takes the link; the pieces,
    each shorter than the presence asked, would lose the mode. Two modes closer than
    the tolerance show at the same orders, and stay apart."""
    out = sorted(tracks, key=lambda tr: abs(_representative(tr)))
    merged = True
    while merged:
        merged = False
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                a, b = _representative(out[i]), _representative(out[j])
                if abs(abs(a) - abs(b)) > freq_tol * abs(a):
                    break
                za, zb = -a.real / abs(a), -b.real / abs(b)
                orders_a = {k for k, _ in out[i]}
                orders_b = {k for k, _ in out[j]}
                shared = len(orders_a & orders_b)
                if (abs(za - zb) <= damping_tol * max(za, 1e-12)
                        and shared <= 0.2 * min(len(orders_a), len(orders_b))):
                    keep = {k: p for k, p in out[j]} | {k: p for k, p in out[i]}
                    out[i] = sorted(keep.items())
                    del out[j]
                    merged = True
                    break
            if merged:
                break
    return out


def _representative(track) -> complex:
    poles = np.array([p for _, p in track])
    med = complex(np.median(poles.real), np.median(poles.imag))
    return complex(poles[int(np.argmin(np.abs(poles - med)))])


def _basis(f: np.ndarray, poles, power: int) -> np.ndarray:
    """Real least-squares basis of the measured-form FRF: per mode the columns for Re A
    and Im A of ``A/(iω − λ) + conj``, then Re/Im of the residual terms ``−LR/ω² + UR``,
    all times ``(iω)^power``; rows are the real parts, then the imaginary parts."""
    jw = 2j * np.pi * f
    cols = []
    for p in poles:
        a, b = 1 / (jw - p), 1 / (jw - np.conj(p))
        cols += [a + b, 1j * (a - b)]
    cols += [-1 / (2 * np.pi * f) ** 2, -1j / (2 * np.pi * f) ** 2, np.ones_like(jw),
             1j * np.ones_like(jw)]
    m = np.stack(cols, axis=1) * (jw ** power)[:, None]
    return np.vstack([m.real, m.imag])


def linear_fit(frf: FRF, poles):
    """Residues and residual terms for fixed poles (the LSFD step), and the residual
    vector, in the measured form."""
    power = QUANTITIES[frf.measured_as]
    m = _basis(frf.freq_hz, poles, power)
    y = np.concatenate([frf.as_measured.real, frf.as_measured.imag])
    scale = np.linalg.norm(m, axis=0)
    scale[scale == 0] = 1.0
    x = np.linalg.lstsq(m / scale, y, rcond=None)[0] / scale
    n = len(poles)
    a = x[0:2 * n:2] + 1j * x[1:2 * n:2]
    return a, complex(x[2 * n], x[2 * n + 1]), complex(x[2 * n + 2], x[2 * n + 3]), m @ x - y


def _refine_on(frf: FRF, poles: list[complex], free=None) -> list[complex]:
    """Poles (those indexed by ``free``, default all) moved to the least-squares optimum
    of ``frf`` (variable projection: residues and residual terms solved linearly)."""
    from scipy.optimize import least_squares

    free = list(range(len(poles))) if free is None else list(free)
    wn0 = np.array([abs(poles[i]) for i in free])
    z0 = np.clip([-poles[i].real / abs(poles[i]) for i in free], 1e-5, 0.5)
    x0 = np.column_stack([np.log(wn0), np.log(z0)]).ravel()
    lo = np.column_stack([np.log(wn0 / 1.5), np.full(len(free), np.log(1e-6))]).ravel()
    hi = np.column_stack([np.log(wn0 * 1.5), np.full(len(free), np.log(0.7))]).ravel()

    def poles_of(x):
        out = list(poles)
        for j, i in enumerate(free):
            w, z = np.exp(x[2 * j]), np.exp(x[2 * j + 1])
            out[i] = complex(-z * w, w * np.sqrt(1 - z * z))
        return out

    def res(x):
        r = linear_fit(frf, poles_of(x))[3]
        return r if np.all(np.isfinite(r)) else np.full(r.shape, 1e150)

    sol = least_squares(res, x0, bounds=(lo, hi), x_scale="jac", max_nfev=30 * len(x0))
    return poles_of(sol.x) if sol.cost <= 0.5 * np.sum(res(x0) ** 2) else list(poles)


def _window(frf: FRF, f_lo: float, f_hi: float) -> FRF | None:
    keep = (frf.freq_hz >= f_lo) & (frf.freq_hz <= f_hi)
    if keep.sum() < 10:
        return None
    return frf.replaced(frf.freq_hz[keep], frf.h[keep],
                        None if frf.coherence is None else frf.coherence[keep])


def _refine(frf: FRF, poles: list[complex], sweeps: int = 2) -> list[complex]:
    """Each pole moved to the least-squares optimum of the FRF within its own ±20 %
    window, together with any pole within 5 % of it (a close pair moves as one), the
    other poles in and near the window held and the rest of the FRF there taken by residual terms
    (a local MDOF fit); two sweeps. LSCF's poles are biased by noise, most in the damping
    of close modes; this removes the bias where the data can tell, at a cost that grows
    with the modes, not with the band."""
    poles = list(poles)
    for _ in range(sweeps):
        for k in sorted(range(len(poles)), key=lambda i: abs(poles[i])):
            f0 = abs(poles[k])
            win = _window(frf, f0 / (2 * np.pi) / _LOCAL, f0 / (2 * np.pi) * _LOCAL)
            if win is None:
                continue
            # modes just outside the window still shape its edges: held in the fit
            inside = [i for i in range(len(poles))
                      if f0 / _LOCAL ** 2 <= abs(poles[i]) <= f0 * _LOCAL ** 2]
            free = [j for j, i in enumerate(inside) if abs(abs(poles[i]) - f0) <= 0.05 * f0]
            moved = _refine_on(win, [poles[i] for i in inside], free)
            for i, p in zip(inside, moved, strict=False):
                poles[i] = p
    return poles


def _distinct(poles: list[complex], rel: float = 0.003) -> list[complex]:
    """Poles that converged onto one mode (two LSCF tracks of it) kept once."""
    out: list[complex] = []
    for p in sorted(poles, key=abs):
        if not out or abs(p - out[-1]) > rel * abs(p):
            out.append(p)
    return out


def _split(frf: FRF, poles: list[complex]) -> tuple[list[complex], list[Note]]:
    """A mode added where the fit leaves a resonance-like residual next to a mode.

    A wide band spends LSCF's order on the whole range, so two modes a few percent apart
    at its low end can come out as one stable pole; the data still show two. Where the
    residual within ±10 % of a mode peaks above ``_SPLIT_LEVEL`` of the FRF there (and
    ``_SPLIT_FLOOR`` times the band's median residual, the noise), a pole is placed at
    that peak and the group refitted there; it is kept when the squared error of the
    local fit falls by more than ``_SPLIT_GAIN`` (noise cannot do that with two more
    parameters over ten or more bins)."""
    notes = []
    f = frf.freq_hz
    r = np.abs(linear_fit(frf, poles)[3])
    r = np.hypot(r[:f.size], r[f.size:])
    floor = float(np.median(r))
    for k in range(len(poles)):
        p = poles[k]
        f0 = abs(p) / (2 * np.pi)
        near = np.flatnonzero((f >= f0 / _LOCAL) & (f <= f0 * _LOCAL))
        if near.size < 10:
            continue
        if r[near].max() < max(_SPLIT_LEVEL * np.max(np.abs(frf.as_measured[near])),
                               _SPLIT_FLOOR * floor):
            continue
        f_new = f[near[int(np.argmax(r[near]))]]
        if abs(f_new - f0) < 0.005 * f0:
            continue
        lo, hi = min(f0, f_new) / _LOCAL, max(f0, f_new) * _LOCAL
        group = [i for i in range(len(poles))
                 if lo / _LOCAL <= abs(poles[i]) / (2 * np.pi) <= hi * _LOCAL]
        win = _window(frf, lo, hi)
        if win is None:
            continue
        z = -p.real / abs(p)
        w = 2 * np.pi * f_new
        base = [poles[i] for i in group]
        trial = _refine_on(win, base + [complex(-z * w, w * np.sqrt(1 - z * z))],
                           [group.index(k), len(base)])
        before = float(np.sum(linear_fit(win, base)[3] ** 2))
        after = float(np.sum(linear_fit(win, trial)[3] ** 2))
        pair = sorted([abs(trial[group.index(k)]), abs(trial[-1])])
        if after < (1 - _SPLIT_GAIN) * before and pair[1] - pair[0] > 0.005 * pair[0]:
            notes.append(SECOND_MODE(near_hz=float(f0), low_hz=float(pair[0] / 2 / np.pi),
                                     high_hz=float(pair[1] / 2 / np.pi),
                                     error_drop_pct=100 * (1 - after / before)))
            for i, q in zip(group, trial, strict=False):
                poles[i] = q
            poles.append(trial[-1])
    return sorted(poles, key=abs), notes


#: the half-width of a mode's own window, as a frequency ratio
_LOCAL = 1.2
#: a residual peak above this fraction of the FRF near a mode is tried as a second mode
_SPLIT_LEVEL = 0.02
_SPLIT_FLOOR = 5.0
#: ... and kept when it cuts the squared fit error there by this fraction
_SPLIT_GAIN = 0.2


def _suspect_quantity(frf: FRF) -> Note | None:
    """A note where the receptance's low-frequency slope says the data is another
    quantity than declared (an accelerance read as a receptance rises as f²)."""
    slope = low_frequency_slope(frf)
    if slope is None or slope <= 0.5:
        return None
    return SUSPECT_QUANTITY(slope=float(slope),
                            held="accelerance" if slope > 1.5 else "mobility")


def identify(frf: FRF, settings: IdentifySettings = IdentifySettings()) -> ModalFit:
    """Identify the modes of a direct FRF.

    Parameters
    ----------
    frf
        Receptance, ideally on a uniform grid (resampled otherwise).
    settings
        Band, model order, stability criteria, a manual mode list.

    Returns
    -------
    ModalFit
        Modes (window-corrected), residual terms, fit error and the stabilisation data.
    """
    notes = []
    if settings.flip_sign:
        frf = frf.replaced(frf.freq_hz, -frf.h, frf.coherence)
        notes.append(FLIPPED())
    if settings.band_hz is not None:
        lo, hi = settings.band_hz
    else:
        lo, hi, why = default_band(frf)
        if lo > float(frf.freq_hz[0]):
            notes.append(BAND_CHOSEN(low_hz=float(lo), high_hz=float(hi), why=why))
    suspect = _suspect_quantity(frf)
    if suspect:
        notes.append(suspect)
    band = frf.band(max(lo, float(frf.freq_hz[0])), min(hi, float(frf.freq_hz[-1])))
    band, resampled = _uniform(band)
    notes += resampled
    if band.freq_hz.size < 8:
        raise InputError(f"{frf.name or 'FRF'}: {band.freq_hz.size} frequencies in the "
                         "band; a modal fit needs at least 8")
    # LSCF's order must stay below the bins from 0 Hz to the band's top (its correlation
    # has that many lags; one more kept for sdypy's own padding, which can lose a bin)
    bins = int(round(band.freq_hz[-1] / band.df))
    # (the band's 8 frequencies at least keep it at 6 or more)
    order = min(int(settings.max_order), bins - 2)
    if order < settings.max_order:
        notes.append(ORDER_CAPPED(order=order, bins=bins))
    per_order = _lscf(band, order)
    tracks, stable = _tracks(per_order, settings.freq_tol, settings.damping_tol)
    tracks = _merge_fragments(tracks, settings.freq_tol, settings.damping_tol)
    n_orders = len(per_order)
    f_lo, f_hi = float(band.freq_hz[0]), float(band.freq_hz[-1])

    def f_of(track):
        return abs(_representative(track)) / (2 * np.pi)

    tracks = [tr for tr in tracks if f_lo <= f_of(tr) <= f_hi]
    if settings.modes_hz is not None:
        chosen = []
        for want in settings.modes_hz:
            near = [tr for tr in tracks if abs(f_of(tr) - want) <= 0.05 * want]
            if not near:
                have = ", ".join(f"{f_of(tr):.4g}" for tr in
                                 sorted(tracks, key=len, reverse=True)[:8]) or "none"
                raise InputError(f"no stable pole within 5 % of {want:g} Hz in "
                                 f"{f_lo:.4g}–{f_hi:.4g} Hz (stable poles at: {have} Hz)")
            chosen.append(max(near, key=lambda tr: (len(tr), -abs(f_of(tr) - want))))
        notes.append(BY_HAND(modes_hz=[float(f) for f in settings.modes_hz]))
    else:
        need = max(3, int(np.ceil(settings.min_presence * n_orders)))
        chosen = [tr for tr in tracks if len(tr) >= need]
    if not chosen:
        raise InputError(f"{frf.name or 'FRF'}: no mode is stable over "
                         f"{settings.min_presence:.0%} of the orders in "
                         f"{f_lo:.4g}–{f_hi:.4g} Hz (noise, or no resonance in the band)")
    chosen.sort(key=f_of)
    reps = [_representative(tr) for tr in chosen]
    poles = list(reps)
    if settings.refine:
        poles = _distinct(_refine(band, poles))
        if settings.modes_hz is None:
            poles, split = _split(band, poles)
            notes += split
    while True:
        a, lr, ur, _ = linear_fit(band, poles)
        # a mode is judged where it lives: its share of the FRF at its own frequency
        contrib = []
        for p, ai in zip(poles, a, strict=False):
            jw = 1j * abs(p)
            k = int(np.argmin(np.abs(band.freq_hz - abs(p) / (2 * np.pi))))
            own = abs(ai / (jw - p) + np.conj(ai) / (jw - np.conj(p)))
            contrib.append(own / max(abs(band.h[k]), 1e-300))
        wrong_sign = [settings.driving_point and ai.imag >= 0 for ai in a]
        drop = [i for i, (bad, c) in enumerate(zip(wrong_sign, contrib, strict=False))
                if bad or c < settings.min_contribution]
        if settings.modes_hz is not None or not drop or len(drop) == len(poles):
            break
        for i in reversed(drop):
            fz = abs(poles[i]) / (2 * np.pi)
            why = (("negative_mass_cross" if contrib[i] > 0.5 else "negative_mass")
                   if wrong_sign[i] else "small")
            notes.append(POLE_DROPPED(freq_hz=float(fz), why=why))
            del poles[i]
        if settings.refine:
            poles = _distinct(_refine(band, poles))
    if settings.driving_point and settings.modes_hz is None and all(wrong_sign):
        cause = suspect.text if suspect else (
            "the FRF's sign is turned over (an accelerometer facing the other way, or the "
            "force channel's sign): refit with flip_sign")
        raise InputError(f"{frf.name or 'FRF'}: every mode of the driving point has a "
                         f"negative modal mass, which a driving point cannot have; {cause}")
    presence = []
    for p in poles:
        j = int(np.argmin([abs(abs(r) - abs(p)) for r in reps]))
        presence.append(len(chosen[j]) / n_orders
                        if abs(abs(reps[j]) - abs(p)) <= 0.01 * abs(p) else 0.0)
    shift = 1.0 / band.window_decay_s if band.window_decay_s else 0.0
    modes = []
    for p, ai, pr in zip(poles, a, presence, strict=False):
        true = complex(p.real + shift, p.imag)
        wn = abs(true)
        if true.real >= 0:
            notes.append(UNDAMPED(freq_hz=float(wn / 2 / np.pi)))
            true = complex(0.0, true.imag)
        zeta = -true.real / wn
        mass = -1.0 / (2 * true.imag * ai.imag) if ai.imag != 0 else float("inf")
        modes.append(FittedMode(wn / (2 * np.pi), float(zeta), complex(ai), float(mass), pr))
    # judged in the measured form, where the noise is white, on the windowed FRF
    power = (2j * np.pi * band.freq_hz) ** QUANTITIES[band.measured_as]
    fit = _synth(band.freq_hz, list(zip(poles, a, strict=False)), lr, ur) * power
    err = float(np.linalg.norm(fit - band.as_measured) / np.linalg.norm(band.as_measured))
    diagram = Stabilisation(
        [2 * (k + 1) for k in range(n_orders)],
        [np.abs(p) / (2 * np.pi) for p in per_order],
        [-(p.real + shift) / np.abs(p) for p in per_order], stable)
    return ModalFit(band, tuple(modes), lr, ur, err, diagram, notes)
