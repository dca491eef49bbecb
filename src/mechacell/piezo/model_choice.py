"""Which hysteresis model fits a measured record best, judged on data the fit did not see.

Every model is fitted on the identification data and scored on held-out data: the later
part of the record (``split``, default 70 % / 30 %) or another record (``validate``). The
warm-up (every model starts from an assumed state) is left out of both errors: the
input's rest before it first moves and the first half period of its motion. ``auto``
fits every model and keeps the one with the lowest validation error, a tie (within
``TIE``) going to the one with fewer parameters.

Each fit says when not to trust it (``warnings``): a Bouc-Wen parameter on the edge of
its search range (the best fit lies beyond it, the parameters mean nothing physically), a
negative linear gain, a residual that drifts or follows the input's rate (a lag or creep
the model does not have).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import lsq_linear

from ..errors import InputError
from ..io.measurements import LoopData
from .identify import bounds_reached, fit_hysteresis
from .prandtl_ishlinskii import (
    NO_ENVELOPE,
    Envelope,
    PIModel,
    PrandtlIshlinskii,
    lag_input,
    play_matrix,
    rest_states,
)

log = logging.getLogger(__name__)

__all__ = ["ModelFit", "MODELS", "fit_model", "choose_model", "fit_pi", "warmup_s", "TIE",
           "Compensation", "compensation_check"]

#: the models, simplest first (parameters: PI's weights and offset; Bouc-Wen's in
#: ``hysteresis.VARIANTS`` plus x0 and k1)
MODELS = ("generalized", "asymmetric", "rate-dependent", "pi", "pi-asymmetric", "pi-rate",
          "pi-generalized")
PI_MODELS = ("pi", "pi-asymmetric", "pi-rate", "pi-generalized")
#: validation errors within this share of each other are a tie
TIE = 0.02
#: play operators of the PI fit
PI_OPERATORS = 20
#: the input is at rest until it leaves its first value by this share of its range
#: (above a sensor's noise, below any deliberate motion)
REST_SHARE = 0.01
#: the generalized PI's fitted envelope parameters (:class:`Envelope`; ``e_fall`` held
#: at 0, see :func:`_fit_envelope`) and their search ranges; a steepness at its lower end
#: is the straight branch (the classical play), not a bound the fit is pressed on
ENVELOPE_BOUNDS = {"b_rise": (0.01, 3.0), "c_rise": (-1.0, 1.0), "a_fall": (0.5, 2.0),
                   "b_fall": (0.01, 3.0), "c_fall": (-1.0, 1.0)}
#: where the search starts: nearly straight, symmetric branches (the classical PI), on
#: at most this many samples
ENVELOPE_START = {"b_rise": 0.3, "c_rise": 0.0, "a_fall": 1.0, "b_fall": 0.3,
                  "c_fall": 0.0}
ENVELOPE_SAMPLES = 2000


@dataclass
class ModelFit:
    """One model fitted and judged: errors in m and % of the displacement range."""

    model: str
    n_params: int
    params: dict
    fit_rmse: float
    fit_pct: float
    val_rmse: float
    val_pct: float
    seconds: float
    warnings: list[str] = field(default_factory=list)
    predictor: object = None
    #: the validation record's sensor zero re-referenced (another record only) [m]
    val_offset: float = 0.0
    #: ``inverter(x, dt) -> v``: the model's exact inverse, for feedforward
    inverter: object = None
    #: the fitted object: a :class:`PIModel`, or a Bouc-Wen :class:`HysteresisFit`
    fitted: object = None

    def as_dict(self) -> dict:
        return {"model": self.model, "n_params": self.n_params,
                "rmse_um": self.fit_rmse * 1e6, "rmse_pct_of_range": self.fit_pct,
                "validation": {"rmse_um": self.val_rmse * 1e6,
                               "rmse_pct_of_range": self.val_pct,
                               "offset_removed_um": self.val_offset * 1e6},
                "seconds": self.seconds, "warnings": list(self.warnings)}


def warmup_s(rec: LoopData) -> float:
    """Seconds left out at the start of every error: the input's rest before it first
    moves (the actuator's state then is whatever its history left, which no model sees),
    then half a period of the input's strongest frequency, at most a fifth of the moving
    part."""
    span = float(np.ptp(rec.v))
    moving = np.flatnonzero(np.abs(rec.v - rec.v[0]) > REST_SHARE * span) if span else []
    i0 = max(int(moving[0]) - 1, 0) if len(moving) else 0
    v = rec.v[i0:] - rec.v[i0:].mean()
    spec = np.abs(np.fft.rfft(v * np.hanning(v.size)))
    f = np.fft.rfftfreq(v.size, rec.dt)
    spec[0] = 0.0
    f_dom = f[int(np.argmax(spec))] if np.any(spec > 0) else 0.0
    rest = float(rec.t[i0] - rec.t[0])
    run = float(rec.t[-1] - rec.t[i0])
    return rest + float(min(0.5 / f_dom if f_dom > 0 else 0.0, run / 5))


def _rmse(err) -> float:
    return float(np.sqrt(np.mean(err ** 2)))


def fit_pi(v: np.ndarray, x: np.ndarray, mask: np.ndarray,
           n_operators: int = PI_OPERATORS, poly: bool = False,
           envelope: Envelope | None = None):
    """PI by non-negative least squares on the samples ``mask`` selects: the thresholds
    spread evenly over half the input range, the linear weight kept above zero and the
    others at or above it, so the fit is invertible. With ``poly`` the quadratic and
    cubic input terms of the asymmetric form are fitted too (free sign); with
    ``envelope`` the plays are the generalized ones.

    Returns the :class:`PrandtlIshlinskii` part and ``(c2, c3, vc)``."""
    pi, poly_terms, _ = _pi_least_squares(v, x, mask, n_operators, poly, envelope)
    return pi, poly_terms


def _pi_least_squares(v, x, mask, n_operators: int = PI_OPERATORS, poly: bool = False,
                      envelope: Envelope | None = None):
    """:func:`fit_pi`, and the fitted displacement at every sample: the design matrix
    times the solution, so a search that scores many trials runs no model again."""
    if n_operators < 2:
        raise InputError("a PI model needs at least 2 operators")
    v = np.ascontiguousarray(v, dtype=float)
    span = float(np.ptp(v))
    if span == 0 or np.ptp(x) == 0:
        raise InputError("the record has no voltage or no displacement variation to fit")
    r = np.arange(n_operators) * span / (2 * n_operators)
    env = NO_ENVELOPE if envelope is None else envelope.vector
    z0 = rest_states(r, env, float(v[0]))
    cols = [play_matrix(r, z0, v, env), np.ones((v.size, 1))]
    vc = float(v.min() + span / 2)
    if poly:
        d = (v - vc) / span
        cols.append(np.column_stack([d * d, d * d * d]))
    design = np.hstack(cols)
    a = design[mask]
    n_extra = 2 if poly else 0
    scale_x = float(np.ptp(x))
    lo = np.r_[1e-9 * scale_x / span, np.zeros(n_operators - 1), -np.inf,
               np.full(n_extra, -np.inf)]
    # the same bounded problem on the triangle of a's QR: ||a w - x|| = ||R w - Qᵀx||
    # plus a constant, and the bounded solver's work no longer grows with the samples;
    # Qᵀx is the last column of the augmented matrix's triangle (Q is never formed)
    tri = np.linalg.qr(np.column_stack([a, x[mask]]), mode="r")
    m = a.shape[1]
    sol = lsq_linear(tri[:m, :m], tri[:m, m], bounds=(lo, np.full(lo.size, np.inf)),
                     method="bvls")
    w = sol.x[:n_operators]
    c2, c3 = (sol.x[-2] / span ** 2, sol.x[-1] / span ** 3) if poly else (0.0, 0.0)
    return (PrandtlIshlinskii(r, w, float(sol.x[n_operators]), z0, envelope),
            (c2, c3, vc), design @ sol.x)


def _fit_envelope(v, x, mask) -> tuple[Envelope, list[str]]:
    """The generalized PI's envelopes by bounded least squares, the weights solved
    exactly for each trial (variable projection). The plays are rate-independent, so
    the search runs on every k-th sample of a long record.

    The falling branch's offset ``e_fall`` is held at 0: the error is many-valleyed in
    it (moving it by two threshold steps nearly maps the plays onto their neighbours;
    a search from one start found the truth in 4 of 8 random cases, from three in 5 of
    8 at 5-12 s). Without it, one start found 7 of 8 in about a second, and ``a_fall``
    and ``c_fall`` still make the loop asymmetric."""
    from scipy.optimize import least_squares

    if np.ptp(v) == 0 or np.ptp(x) == 0:
        raise InputError("the record has no voltage or no displacement variation to fit")
    vc, h = float(v.min() + np.ptp(v) / 2), float(np.ptp(v) / 2)
    names = list(ENVELOPE_BOUNDS)
    lo = np.array([ENVELOPE_BOUNDS[k][0] for k in names])
    hi = np.array([ENVELOPE_BOUNDS[k][1] for k in names])
    k = -(-int(np.count_nonzero(mask)) // ENVELOPE_SAMPLES)        # at most that many
    vs, xs, ms = v[::k], x[::k], mask[::k]
    scale = float(np.ptp(x))

    def resid(p):
        fitted = _pi_least_squares(vs, xs, ms, envelope=Envelope(vc, h, *p, 0.0))[2]
        return (fitted - xs)[ms] / scale

    best = least_squares(resid, [ENVELOPE_START[n] for n in names], bounds=(lo, hi),
                         diff_step=1e-3, max_nfev=100)
    natural = {(n, ENVELOPE_BOUNDS[n][0]) for n in ("b_rise", "b_fall")}
    warns = [f"the envelope's {n} ended at its search bound ({edge:g}): the best fit "
             "lies beyond the range searched, so the error depends on that limit"
             for n, edge in bounds_reached(ENVELOPE_BOUNDS, best.x, natural)]
    return Envelope(vc, h, *map(float, best.x), 0.0), warns


def fit_pi_model(kind: str, v, x, mask, dt: float) -> tuple[PIModel, list[str]]:
    """A PI-family model (:data:`PI_MODELS`) fitted on the samples ``mask`` selects, and
    its warnings; the rate form's lag by a bounded scalar search around the linear fit,
    the generalized form's envelopes by :func:`_fit_envelope`."""
    from scipy.optimize import minimize_scalar

    rng = (float(np.min(v)), float(np.max(v)))
    if kind == "pi-generalized":
        env, warns = _fit_envelope(v, x, mask)
        pi, _ = fit_pi(v, x, mask, envelope=env)
        return PIModel(kind, pi, 0.0, 0.0, 0.0, 0.0, rng), warns
    if kind != "pi-rate":
        pi, (c2, c3, vc) = fit_pi(v, x, mask, poly=kind == "pi-asymmetric")
        return PIModel(kind, pi, c2, c3, vc, 0.0, rng), []

    def cost(log_tau):
        fitted = _pi_least_squares(lag_input(v, float(np.exp(log_tau)), dt), x, mask)[2]
        return float(np.mean((fitted - x)[mask] ** 2))

    lo, hi = np.log(dt), np.log(max(50 * dt, 0.05 * (dt * v.size)))
    best = minimize_scalar(cost, bounds=(lo, hi), method="bounded",
                           options={"xatol": 0.05, "maxiter": 25})
    tau = float(np.exp(best.x))
    if cost(lo) <= best.fun:          # no lag helps
        tau = 0.0
    pi, _ = fit_pi(lag_input(v, tau, dt), x, mask)
    warns = ["no input lag improves the fit: the rate form is the classical PI here"] \
        if tau == 0 else []
    return PIModel(kind, pi, 0.0, 0.0, 0.0, tau, rng), warns


def _residual_warnings(err: np.ndarray, t: np.ndarray, v: np.ndarray, rms: float) -> list:
    out = []
    if rms == 0 or err.size < 10:
        return out
    slope = np.polyfit(t - t[0], err, 1)[0]
    drift = abs(slope) * (t[-1] - t[0])
    if drift > rms:
        out.append(f"the residual drifts by {drift * 1e6:.3g} µm over the record "
                   f"(more than its RMS, {rms * 1e6:.3g} µm): creep or a slow change the "
                   "model does not have")
    dv = np.gradient(v, t)
    if np.std(dv) > 0:
        c = float(np.corrcoef(err, dv)[0, 1])
        if abs(c) > 0.5:
            out.append(f"the residual follows the input's rate (correlation {c:.2f}): a "
                       "lag or rate effect the model does not have")
    return out


def _same_record(a: LoopData, b: LoopData) -> bool:
    """The same samples (the same file given twice, or a copy of it)."""
    return a.t.shape == b.t.shape and all(np.array_equal(p, q) for p, q in
                                          ((a.t, b.t), (a.v, b.v), (a.x, b.x)))


def fit_model(model: str, rec: LoopData, *, validate: LoopData | None = None,
              split: float = 0.7, warmup: float | None = None, n_starts: int = 4,
              seed: int = 0, fixed: dict | None = None) -> ModelFit:
    """Fit ``model`` (one of :data:`MODELS`) and judge it on held-out data.

    Parameters
    ----------
    model
        ``pi`` or a Bouc-Wen variant.
    rec
        The identification record (uniformly sampled).
    validate
        A second record to validate on; else the last ``1 - split`` of ``rec``.
    split
        Share of ``rec`` fitted when there is no ``validate`` record.
    warmup
        Seconds left out at the start of every error (default :func:`warmup_s`).
    n_starts, seed, fixed
        The Bouc-Wen fit's starts and held parameters (:func:`fit_hysteresis`).

    Returns
    -------
    ModelFit
    """
    if model not in MODELS:
        raise InputError(f"unknown model {model!r}; choose from {', '.join(MODELS)} or auto")
    if not 0.2 <= split <= 0.95:
        raise InputError(f"split must be in [0.2, 0.95], got {split!r}")
    log.info(f"fitting the {model} model to {rec.t.size} samples")
    if validate is not None and _same_record(rec, validate):
        raise InputError("the validation record is the fitted record, so its error would "
                         "not be a held-out one; give another record, or none to hold out "
                         "the last part of this one", parameter="validate")
    rec = rec.resampled()
    w_s = warmup_s(rec) if warmup is None else float(warmup)
    if not (math.isfinite(w_s) and w_s >= 0):
        raise InputError(f"warmup must be zero or positive, got {warmup!r}",
                         parameter="warmup")
    t, v, x = rec.t, rec.v, rec.x
    ident = np.ones(t.size, bool) if validate is not None else \
        t <= t[0] + split * (t[-1] - t[0])
    if validate is None and np.count_nonzero(~ident) < 20:
        raise InputError("the record is too short to hold out a validation part")
    keep = t >= t[0] + w_s
    if np.count_nonzero(ident & keep) < 20:
        why = ": the input's rest, then half a period of its motion" if warmup is None else ""
        raise InputError(f"the warm-up ({w_s:g} s{why}) leaves too few samples to fit; "
                         "a shorter one leaves more (warmup)", parameter="warmup")
    scale = float(np.ptp(x))
    t0 = time.perf_counter()
    if model in PI_MODELS and fixed:
        raise InputError(f"{model} has no {', '.join(fixed)} to hold (a Bouc-Wen option)")
    if model in PI_MODELS:
        pim, warns = fit_pi_model(model, v, x, ident & keep, rec.dt)

        def predict(vv, dt):
            return pim.run(vv, dt)

        def invert(xx, dt):
            return pim.inverse(xx, dt)

        pi = pim.pi
        params = {"thresholds_V": pi.thresholds.tolist(),
                  "weights_um_per_V": (pi.weights * 1e6).tolist(), "x0_um": pi.offset * 1e6}
        n_params = pi.weights.size + 1
        if model == "pi-asymmetric":
            params |= {"c2_um_per_V2": pim.c2 * 1e6, "c3_um_per_V3": pim.c3 * 1e6,
                       "vc_V": pim.vc}
            n_params += 2
            d = np.linspace(*pim.v_range, 200) - pim.vc
            slope = pi.weights[0] + 2 * pim.c2 * d + 3 * pim.c3 * d * d
            if np.any(slope <= 0):
                warns.append("the polynomial term makes the model fall with the input "
                              "somewhere in the range: its inverse is not unique there")
        if model == "pi-rate":
            params["tau_s"] = pim.tau
            n_params += 1
        if pi.envelope is not None:
            params["envelope"] = dataclasses.asdict(pi.envelope)
            n_params += len(ENVELOPE_BOUNDS)
    else:
        part = LoopData(t[ident], v[ident], x[ident], rec.source)
        bw = fit_hysteresis(part, model, n_starts=n_starts, seed=seed, warmup_s=w_s,
                            fixed=fixed)

        def predict(vv, dt):
            return bw.predict(vv, dt)

        def invert(xx, dt):
            return bw.model.inverse(np.asarray(xx) - bw.offset, dt)[0]

        params = bw.params_um()
        n_params = len(params)
        warns = list(bw.warnings)
    seconds = time.perf_counter() - t0
    y = predict(v, rec.dt)
    fit_err = (y - x)[ident & keep]
    fit_rmse = _rmse(fit_err)
    val_offset = 0.0
    if validate is None:
        val_err = (y - x)[~ident]
        val_t, val_v = t[~ident], v[~ident]
    else:
        other = validate.resampled()
        keep_o = other.t >= other.t[0] + (warmup_s(other) if warmup is None else w_s)
        val_err = (predict(other.v, other.dt) - other.x)[keep_o]
        # another record's sensor zero is its own: the constant offset is not hysteresis
        val_offset = float(np.mean(val_err))
        val_err = val_err - val_offset
        val_t, val_v = other.t[keep_o], other.v[keep_o]
        scale = max(scale, float(np.ptp(other.x)))
    val_rmse = _rmse(val_err)
    warns += _residual_warnings(val_err, val_t, val_v, val_rmse)
    return ModelFit(model, n_params, params, fit_rmse, 100 * fit_rmse / np.ptp(x),
                    val_rmse, 100 * val_rmse / scale, seconds, warns, predict,
                    val_offset if validate is not None else 0.0, invert,
                    pim if model in PI_MODELS else bw)


def choose_model(rec: LoopData, models=MODELS, **kw) -> tuple[ModelFit, list[ModelFit]]:
    """Fit every model; the chosen one has the lowest validation error, ties to fewer
    parameters. A held parameter (``fixed``) applies to the Bouc-Wen models only."""
    fixed = kw.pop("fixed", None)
    fits = [fit_model(m, rec, fixed=None if m in PI_MODELS else fixed, **kw) for m in models]
    best = min(f.val_rmse for f in fits)
    tied = [f for f in fits if f.val_rmse <= best * (1 + TIE)]
    return min(tied, key=lambda f: (f.n_params, f.val_rmse)), fits


@dataclass(frozen=True)
class Compensation:
    """Feedforward on a record: the displacement-equivalent tracking error [m] with the
    linear inverse and with the model's inverse."""

    model: str
    linear_rmse: float
    model_rmse: float
    gain_m_per_v: float

    def as_dict(self) -> dict:
        return {"model": self.model, "linear_inverse_rmse_um": self.linear_rmse * 1e6,
                "model_inverse_rmse_um": self.model_rmse * 1e6,
                "improvement": self.linear_rmse / self.model_rmse
                if self.model_rmse > 0 else math.inf,
                "gain_um_per_v": self.gain_m_per_v * 1e6}


def compensation_check(fit: ModelFit, ident: LoopData, target: LoopData,
                       warmup: float | None = None) -> Compensation:
    """How well the model's inverse would drive the actuator along ``target``'s measured
    displacement, offline.

    The actuator itself is not here, so the measure is the one a record allows: the
    feedforward voltage for the record's displacement (low-passed well above the input's
    frequency, so the sensor noise is not a reference to follow), against the voltage
    that made it,
    turned into displacement by the actuator's linear gain (a least-squares line on the
    identification record). The baseline is the same measure for the linear inverse
    ``(x - x0) / k`` (no compensation).
    """
    ident, target = ident.resampled(), target.resampled()
    k, b = np.polyfit(ident.v, ident.x, 1)
    if k <= 0:
        raise InputError("the record's displacement does not rise with the voltage")
    keep = target.t >= target.t[0] + (warmup_s(target) if warmup is None else warmup)
    # the trajectory to follow is the record's displacement without its sensor noise (a
    # zero-phase low-pass well above the input's frequency): an inverse with a lag in it
    # differentiates, and would amplify the noise a real reference does not have
    from scipy.signal import butter, sosfiltfilt

    f_dom = 0.5 / max(warmup_s(target), target.dt)
    cut = min(0.4 / target.dt, 20.0 * f_dom)
    x = sosfiltfilt(butter(4, cut, fs=1.0 / target.dt, output="sos"), target.x)
    x = x - (fit.val_offset if fit.val_offset else 0.0)
    v_ff = fit.inverter(x, target.dt)
    v_lin = (target.x - b) / k
    return Compensation(fit.model, k * _rmse((v_lin - target.v)[keep]),
                        k * _rmse((v_ff - target.v)[keep]), float(k))
