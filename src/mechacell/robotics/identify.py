"""Automatic DH identification from joint-by-joint jog measurements (thesis Section II §3.2).

Each joint is moved alone while a tool point is tracked. With the joint reading ``q``
known, a revolute joint moves the point on ``p(q) = c + A cos q + B sin q``: a linear
least-squares fit gives the circle's centre ``c`` (a point of the axis) and the axis
direction ``A x B`` (oriented by the right-hand rule with increasing ``q``). A prismatic
joint gives a line ``p(q) = c + q e``. Axes measured with earlier joints away from home
are rotated back to the home configuration. The DH table follows from the common
normals between consecutive axes, case by case (skew, intersecting, parallel,
coincident); the last frame's origin is the tool point, so the identified model's FK is
the tracked point.

Jog file (CSV): ``joint`` (1-based joint that moves in the row), ``q1..qn`` [rad or m],
``x,y,z`` [mm] of the tracked point in the base frame.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import InputError, require_int, require_positive
from ..io.files import read_text
from .robot import Robot

__all__ = ["JogData", "read_jog", "write_jog", "synthetic_jog", "AxisFit", "PairCondition",
           "DHIdentification", "identify_dh", "mean_euclidean_error"]


@dataclass(frozen=True)
class JogData:
    joint: np.ndarray      # (N,) 0-based index of the moving joint
    q: np.ndarray          # (N, n)
    p: np.ndarray          # (N, 3) metres
    prismatic: np.ndarray | None = None

    @property
    def n_joints(self) -> int:
        return self.q.shape[1]


def read_jog(path: str | Path, prismatic=None) -> JogData:
    """Read and check a jog CSV (module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"jog file not found: {path}")
    text = read_text(path, "jog file")
    rows = [r for r in csv.reader(io.StringIO(text, newline=""))
            if r and not r[0].startswith("#")]
    if len(rows) < 2:
        raise InputError(f"{path}: the jog file has no data rows")
    header = [h.strip().lower() for h in rows[0]]
    qcols = sorted((h for h in header if h.startswith("q") and h[1:].isdigit()),
                   key=lambda h: int(h[1:]))
    for col in ["joint", "x", "y", "z"]:
        if col not in header:
            raise InputError(f"{path}: missing column {col!r} (header: {', '.join(header)})")
    if not qcols or [int(h[1:]) for h in qcols] != list(range(1, len(qcols) + 1)):
        raise InputError(f"{path}: joint columns must be q1..qn, got {qcols}")
    try:
        data = np.array([[float(r[header.index(c)]) for c in ["joint", *qcols, "x", "y", "z"]]
                         for r in rows[1:]])
    except (ValueError, IndexError):
        raise InputError(f"{path}: every row needs numbers in joint, q1..q{len(qcols)}, x, y, "
                         "z") from None
    if not np.all(np.isfinite(data)):
        r, c = np.argwhere(~np.isfinite(data))[0]
        name = (["joint", *qcols, "x", "y", "z"])[c]
        raise InputError(f"{path}: column {name!r} row {r + 2} is not finite")
    joint = data[:, 0]
    n = len(qcols)
    if np.any(joint != np.round(joint)) or joint.min() < 1 or joint.max() > n:
        raise InputError(f"{path}: column 'joint' must hold joint numbers 1..{n}")
    return JogData(joint.astype(int) - 1, data[:, 1:1 + n], data[:, 1 + n:] * 1e-3,
                   None if prismatic is None else np.asarray(prismatic, bool))


def write_jog(path: str | Path, jog: JogData) -> None:
    n = jog.n_joints
    with Path(path).open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["joint", *[f"q{i + 1}" for i in range(n)], "x", "y", "z"])
        for j, q, p in zip(jog.joint, jog.q, jog.p * 1e3, strict=True):
            w.writerow([j + 1, *[f"{v:.12g}" for v in q], *[f"{v:.9f}" for v in p]])


def synthetic_jog(robot: Robot, *, tool=(0.05, 0.0, 0.03), home=None, sweep=None,
                  samples: int = 400, noise: float = 2e-5, seed: int = 0) -> JogData:
    """Simulated jogs of every joint of ``robot`` with a tool point offset ``tool`` [m]
    (in the last frame) and Gaussian measurement noise ``noise`` [m] per coordinate.

    Each joint sweeps ``sweep`` (default: its learned range, or +-1 rad about home for
    held joints) while the others stay at ``home`` (default: the middle of the learned
    ranges and the held values).
    """
    rng = np.random.default_rng(seed)
    n = robot.n_joints
    if home is None:
        home = robot.full_joints(robot.learn_ranges.mean(axis=1)[None])[0]
    home = np.asarray(home, dtype=float)
    rows_j, rows_q = [], []
    for i in range(n):
        if sweep is not None:
            lo, hi = sweep[i]
        elif i in robot.learn:
            lo, hi = robot.learn_ranges[robot.learn.index(i)]
        else:
            lo, hi = home[i] - 1.0, home[i] + 1.0
        q = np.tile(home, (samples, 1))
        q[:, i] = np.linspace(lo, hi, samples)
        rows_j.append(np.full(samples, i))
        rows_q.append(q)
    q = np.concatenate(rows_q)
    # the offset in the last DH frame, as the robot's own tool offset (not the URDF tip
    # frame's turn of it)
    t = replace(robot, tool_rotation=np.eye(3)).fk(q)
    p = t[:, :3, 3] + np.einsum("nij,j->ni", t[:, :3, :3], np.asarray(tool, dtype=float))
    p = p + noise * rng.standard_normal(p.shape)
    return JogData(np.concatenate(rows_j), q, p, robot.prismatic.copy())


@dataclass(frozen=True)
class AxisFit:
    """A joint axis at the home configuration: a point, a unit direction, fit quality."""

    joint: int
    point: np.ndarray
    direction: np.ndarray
    radius: float
    rms_residual: float
    samples: int
    sweep: float
    #: the direction's standard error [rad] from the fit's noise and the swept angle (0:
    #: an exact axis, a URDF's)
    direction_sigma: float = 0.0


@dataclass(frozen=True)
class PairCondition:
    """How two consecutive axes relate and how well DH can describe them."""

    joints: tuple[int, int]
    case: str                  # skew | intersecting | parallel | coincident
    angle_deg: float
    distance_mm: float
    warning: str = ""


@dataclass
class DHIdentification:
    robot: Robot
    axes: list[AxisFit]
    pairs: list[PairCondition]
    home: np.ndarray
    warnings: list[str] = field(default_factory=list)
    rms_before: float = float("nan")   # jog-point residual of the geometric model [m]
    rms_after: float = float("nan")    # after calibration [m]
    #: expected rms tool-point error [m] of the calibrated model from the jog's own noise
    #: and coverage (parameter covariance propagated through the FK): over the jogged
    #: ranges and over the joint limits (``expected_error``); empty without calibration
    expected_error: dict = field(default_factory=dict)


def _rotate_about(line_p, line_d, angle, pts):
    """Rotate points (..., 3) about the line through ``line_p`` along unit ``line_d``."""
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_rotvec(line_d * angle).as_matrix()
    return (pts - line_p) @ rot.T + line_p


def _fit_axis(i, q, p, prismatic, min_samples, min_sweep):
    nsamp = q.size
    if nsamp < min_samples:
        raise InputError(f"joint {i + 1}: {nsamp} jog samples, need at least {min_samples}")
    sweep = float(np.ptp(q))
    if sweep < min_sweep:
        unit = "m" if prismatic else "rad"
        raise InputError(f"joint {i + 1} barely moved: it swept {sweep:.4g} {unit}, need at "
                         f"least {min_sweep:.4g} {unit}")
    if prismatic:
        a = np.column_stack([np.ones_like(q), q])
        coef, *_ = np.linalg.lstsq(a, p, rcond=None)
        e = coef[1]
        res = p - a @ coef
        return coef[0], e / np.linalg.norm(e), 0.0, float(np.sqrt(np.mean(res**2))), 0.0
    a = np.column_stack([np.ones_like(q), np.cos(q), np.sin(q)])
    cond = np.linalg.cond(a)
    if cond > 1e8:
        raise InputError(f"joint {i + 1}: the jog does not sweep enough angle to fit a circle")
    coef, *_ = np.linalg.lstsq(a, p, rcond=None)
    c, va, vb = coef
    normal = np.cross(va, vb)
    radius = float(np.sqrt(0.5 * (va @ va + vb @ vb)))
    res = p - a @ coef
    rms = float(np.sqrt(np.mean(np.sum(res**2, axis=1))))
    if np.linalg.norm(normal) < 1e-12 or radius < max(10 * rms, 1e-6):
        raise InputError(f"joint {i + 1}: the tracked points are collinear or do not circle "
                         "the axis (is the tool point on the axis?)")
    # the normal tilts by the fitted cos and sin terms' errors along it over the radius;
    # their variances are the noise's (per coordinate, from the residual) times the
    # least-squares inverse, large where the sweep is short (cos q barely leaves 1)
    sigma = rms / math.sqrt(3.0) * math.sqrt(nsamp / max(nsamp - 3, 1))
    inv = np.linalg.inv(a.T @ a)
    tilt = sigma / radius * math.sqrt(inv[1, 1] + inv[2, 2])
    return c, normal / np.linalg.norm(normal), radius, rms, float(tilt)


def _closest_points(pa, da, pb, db):
    w0 = pa - pb
    b = da @ db
    den = 1 - b * b
    d, e = da @ w0, db @ w0
    sa = (b * e - d) / den
    sb = (e - b * d) / den
    return pa + sa * da, pb + sb * db


def _signed_angle(u, v, axis):
    return math.atan2(float(np.cross(u, v) @ axis), float(u @ v))


#: the least samples per joint's jog by default: a circle fit needs three; ten leave it
#: overdetermined. A person jogging a robot records 15-30.
DEFAULT_MIN_SAMPLES = 10
#: fewer samples than this on any joint get a warning with the expected accuracy
FEW_SAMPLES = 100


#: below this span of the tracked point over a whole jog [m], the positions are likely in
#: another unit (metres read as mm make a robot a thousand times smaller)
SMALLEST_JOG_SPAN_M = 0.01


def identify_dh(jog: JogData, *, name: str = "identified robot",
                min_samples: int = DEFAULT_MIN_SAMPLES, min_sweep: float = 0.5,
                limits=None, parallel_tol: float = 1e-3,
                intersect_tol: float = 1e-5, warn_angle_deg: float = 2.0,
                moving_tol: float = 1e-6, refine: bool = True) -> DHIdentification:
    """Identify a standard DH model whose FK is the tracked tool point.

    Parameters
    ----------
    min_samples, min_sweep : the least a joint's jog must have (samples, and swept angle
        [rad] or travel [m]).
    parallel_tol : axes closer than this angle [rad] are treated as parallel.
    intersect_tol : axes closer than this distance [m] are treated as intersecting.
    warn_angle_deg : consecutive axes within this angle of parallel get a conditioning
        warning (the DH offsets of nearly parallel axes are ill-conditioned).
    refine : after the geometric identification, calibrate every parameter on all jog
        points together (the residuals before and after are reported), and estimate the
        calibrated model's expected error from the jog's noise and coverage.
    limits : joint limits (n, 2) over which to state the expected error (default: the
        jogged ranges widened to +-180 deg, the identified table's placeholders).
    """
    min_samples = require_int("min_samples", min_samples, low=3)
    min_sweep = require_positive("min_sweep", min_sweep)
    n = jog.n_joints
    pris = np.zeros(n, bool) if jog.prismatic is None else jog.prismatic
    home = np.empty(n)
    for j in range(n):
        held = jog.q[jog.joint != j, j]
        if held.size == 0:
            raise InputError(f"joint {j + 1}: no rows where it is held still")
        home[j] = np.median(held)
    axes: list[AxisFit] = []
    for i in range(n):
        rows = jog.joint == i
        if not rows.any():
            raise InputError(f"joint {i + 1} has no jog rows")
        qi = jog.q[rows]
        others = np.delete(qi, i, axis=1)
        if np.any(np.ptp(others, axis=0) > moving_tol):
            k = int(np.argmax(np.ptp(others, axis=0) > moving_tol))
            k = k if k < i else k + 1
            raise InputError(f"joint {k + 1} moves during the jog of joint {i + 1}; jog one "
                             "joint at a time")
        c, direction, radius, rms, tilt = _fit_axis(i, qi[:, i], jog.p[rows], pris[i],
                                                    min_samples, min_sweep)
        # bring the axis back to the home configuration of the joints before it
        pts = np.array([c, c + direction])
        for j in range(i):
            delta = qi[0, j] - home[j]
            if delta == 0:
                continue
            if pris[j]:
                pts = pts - delta * axes[j].direction
            else:
                pts = _rotate_about(axes[j].point, axes[j].direction, -delta, pts)
        d = pts[1] - pts[0]
        axes.append(AxisFit(i, pts[0], d / np.linalg.norm(d), radius, rms, int(rows.sum()),
                            float(np.ptp(qi[:, i])), tilt))
    # the tool point at home, from the last joint's jog
    last = jog.joint == n - 1
    ql = jog.q[last]
    k0 = int(np.argmin(np.abs(ql[:, n - 1] - home[n - 1])))
    tool = jog.p[last][k0].copy()
    tool_pts = tool[None]
    if not pris[n - 1]:
        tool_pts = _rotate_about(axes[n - 1].point, axes[n - 1].direction,
                                 home[n - 1] - ql[k0, n - 1], tool_pts)
    for j in range(n - 1):
        delta = ql[0, j] - home[j]
        if delta:
            tool_pts = (tool_pts - delta * axes[j].direction) if pris[j] else _rotate_about(
                axes[j].point, axes[j].direction, -delta, tool_pts)
    tool = tool_pts[0]
    ident = dh_from_axes(name, axes, tool, home, pris, parallel_tol, intersect_tol,
                          warn_angle_deg, extent=float(np.linalg.norm(np.ptp(jog.p, axis=0))))
    if refine:
        frozen = [k for k, pc in enumerate(ident.pairs) if pc.case in ("parallel",
                                                                          "coincident")]
        ident.robot, ident.rms_before, ident.rms_after, fit = _refine(ident.robot, jog,
                                                                      frozen)
        ranges = {"jogged": np.column_stack([jog.q.min(axis=0), jog.q.max(axis=0)]),
                  "limits": ident.robot.limits if limits is None else np.asarray(limits)}
        ident.expected_error = {k: fit.expected_error(r) for k, r in ranges.items()}
        few = [(a.joint + 1, a.samples) for a in axes if a.samples < FEW_SAMPLES]
        if few:
            shown = ", ".join(f"joint {j}: {k}" for j, k in few)
            ident.warnings.append(
                f"few jog samples ({shown}): from the jog's noise "
                f"({ident.rms_after * 1e3:.3g} mm rms) and coverage, expect the model to err "
                f"about {ident.expected_error['jogged'] * 1e3:.3g} mm rms within the jogged "
                f"ranges and {ident.expected_error['limits'] * 1e3:.3g} mm over the joint "
                f"limits; jog more samples or wider sweeps for better")
    span = float(np.max(np.ptp(jog.p, axis=0)))
    if span < SMALLEST_JOG_SPAN_M:
        ident.warnings.insert(0, f"the tracked point moves only {span * 1e3:.3g} mm over the "
                              "whole jog: a robot's tool sweeps hundreds; are the positions "
                              "in metres? (the jog file's x,y,z are read in mm)")
    return ident


@dataclass(frozen=True)
class _Calibration:
    """The calibration's parameters ``x``, the robot they ``build``, their covariance."""

    build: object
    x: np.ndarray
    cov: np.ndarray

    def expected_error(self, ranges, n: int = 256, seed: int = 0) -> float:
        """Rms tool-point error [m] over ``n`` random configurations in ``ranges``:
        ``sqrt(mean trace(J cov J^T))`` with ``J`` the point's derivative by the
        parameters (central differences)."""
        return _expected_error(self.build, self.x, self.cov, ranges, n, seed)


def _expected_error(build, x0, cov, ranges, n: int, seed: int) -> float:
    model = build(x0)
    rng = np.random.default_rng(seed)
    q = rng.uniform(ranges[:, 0], ranges[:, 1], (n, model.n_joints))
    jac = np.empty((n * 3, x0.size))
    for k in range(x0.size):
        h = 1e-7 * max(1.0, abs(x0[k]))
        xp, xm = x0.copy(), x0.copy()
        xp[k] += h
        xm[k] -= h
        jac[:, k] = (build(xp).position(q) - build(xm).position(q)).ravel() / (2 * h)
    var = np.einsum("ij,jk,ik->i", jac, cov, jac)
    return float(np.sqrt(np.sum(var) / n))


def _refine(robot: Robot, jog: JogData, frozen_d):
    """Kinematic calibration: the DH parameters and the base pose by least squares on
    every jog point at once, starting from the geometric identification.

    Directions that change nothing are held so the table stays the geometric one where
    data cannot decide: the base's rotation about and shift along axis 1 (the same as
    theta_1 and d_1), and ``d`` after a parallel pair (``frozen_d``: the common normal
    may slide along parallel axes), and the last frame's twist (it only turns the
    tool frame about the tool point)."""
    from dataclasses import replace

    from scipy.optimize import least_squares

    n = robot.n_joints
    free_d = np.ones(n, bool)
    free_d[list(frozen_d)] = False
    nd = int(free_d.sum())
    b0 = robot.base

    def build(x):
        d = robot.d.copy()
        d[free_d] = x[n:n + nd]
        o = n + nd
        rx, ry, tx, ty = x[o + 2 * n - 1:]
        tilt = np.array([[1.0, 0, ry], [0, 1.0, -rx], [-ry, rx, 1.0]])
        u, _, vt = np.linalg.svd(tilt)  # nearest rotation to the small-angle matrix
        b = b0.copy()
        b[:3, :3] = b0[:3, :3] @ (u @ vt)
        b[:3, 3] = b0[:3, 3] + b0[:3, :3] @ np.array([tx, ty, 0.0])
        alpha = np.append(x[o + n:o + 2 * n - 1], robot.alpha[-1])
        wrap = lambda v: np.remainder(v + np.pi, 2 * np.pi) - np.pi  # noqa: E731
        return replace(robot, theta_offset=wrap(x[:n]), d=d, a=x[o:o + n], alpha=wrap(alpha),
                       base=b)

    def resid(x):
        return (build(x).position(jog.q) - jog.p).ravel()

    x0 = np.concatenate([robot.theta_offset, robot.d[free_d], robot.a, robot.alpha[:-1],
                         np.zeros(4)])
    r0 = resid(x0)
    sol = least_squares(resid, x0, method="trf", x_scale="jac", xtol=1e-12, ftol=1e-12,
                        max_nfev=200)
    rms = lambda r: float(np.sqrt(np.mean(r.reshape(-1, 3) ** 2) * 3))  # noqa: E731
    # the parameters' covariance from the residual's variance (Gauss-Newton); the
    # pseudo-inverse leaves out directions the jog cannot see
    dof = max(sol.fun.size - sol.x.size, 1)
    sigma2 = float(sol.fun @ sol.fun) / dof
    cov = sigma2 * np.linalg.pinv(sol.jac.T @ sol.jac, rcond=1e-12)
    return build(sol.x), rms(r0), rms(sol.fun), _Calibration(build, sol.x, cov)


#: consecutive axes are parallel within this many standard errors of their angle
PARALLEL_SIGMAS = 3.0


def dh_from_axes(name, axes, tool, home, pris, parallel_tol: float = 1e-3,
                 intersect_tol: float = 1e-5, warn_angle_deg: float = 2.0,
                 extent: float | None = None) -> DHIdentification:
    """The standard DH table whose joint axes are the lines ``axes`` (at the joint values
    ``home``) and whose last frame's origin is ``tool`` [m], with the base transform that
    puts axis 1 in place; consecutive axes closer than ``intersect_tol`` [m] are taken as
    intersecting, and as parallel where their angle is below ``parallel_tol`` [rad] or
    within :data:`PARALLEL_SIGMAS` of its standard error (the axes'
    ``direction_sigma``), or where, taken as skew, their common normal would lie farther
    than ``extent`` [m] (the jog's own size) from the previous origin: a fit that cannot
    tell them from parallel."""
    n = len(axes)
    z0 = axes[0].direction
    o0 = axes[0].point - (axes[0].point @ z0) * z0  # foot of the world origin on axis 1
    x0 = np.array([1.0, 0, 0]) - z0[0] * z0
    if np.linalg.norm(x0) < 1e-6:
        x0 = np.array([0, 1.0, 0]) - z0[1] * z0
    x0 /= np.linalg.norm(x0)
    base = np.eye(4)
    base[:3, 0], base[:3, 1], base[:3, 2], base[:3, 3] = x0, np.cross(z0, x0), z0, o0
    o_prev, x_prev, z_prev = o0, x0, z0
    theta, d, a, alpha = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    pairs, warnings = [], []
    for k in range(n):
        if k < n - 1:
            pb, zb = axes[k + 1].point, axes[k + 1].direction
        else:
            pb, zb = tool, z_prev  # last frame: along the last axis, origin at the tool
        cross = np.cross(z_prev, zb)
        ang = math.asin(min(1.0, float(np.linalg.norm(cross))))
        if z_prev @ zb < 0:
            ang = math.pi - ang
        off = min(ang, math.pi - ang)
        sigma = (math.hypot(axes[k].direction_sigma, axes[k + 1].direction_sigma)
                 if k < n - 1 else 0.0)
        near_par = off < max(parallel_tol, PARALLEL_SIGMAS * sigma)
        feet = None
        if not near_par and k < n - 1:
            feet = _closest_points(o_prev, z_prev, pb, zb)
            # taken as skew, a normal farther away than the jog reaches: the fit
            # cannot tell the axes from parallel
            near_par = extent is not None and float(np.linalg.norm(feet[0] - o_prev)) > extent
        if near_par or k == n - 1:
            foot_a = o_prev
            rel = pb - o_prev
            if k == n - 1:
                d_k = float(rel @ z_prev)
                foot_a = o_prev + d_k * z_prev
                rel = pb - foot_a
            perp = rel - (rel @ zb) * zb if k < n - 1 else rel
            dist = float(np.linalg.norm(perp))
            if dist < intersect_tol:
                case, x_k, a_k = "coincident", x_prev, 0.0
            else:
                case, x_k, a_k = "parallel", perp / dist, dist
            o_k = foot_a + perp
        else:
            foot_a, foot_b = feet
            dist = float(np.linalg.norm(foot_b - foot_a))
            if dist < intersect_tol:
                case, x_k, a_k = "intersecting", cross / np.linalg.norm(cross), 0.0
            else:
                case, x_k, a_k = "skew", (foot_b - foot_a) / dist, dist
            o_k = foot_b
        d[k] = float((foot_a - o_prev) @ z_prev)
        a[k] = a_k
        theta[k] = _signed_angle(x_prev, x_k, z_prev)
        alpha[k] = _signed_angle(z_prev, zb, x_k) if k < n - 1 else 0.0
        if k < n - 1:
            warn = ""
            if min(ang, math.pi - ang) < math.radians(warn_angle_deg):
                kind = "parallel" if near_par else "nearly parallel"
                warn = (f"axes {k + 1} and {k + 2} are {kind} "
                        f"({math.degrees(min(ang, math.pi - ang)):.3g} deg): their DH offsets "
                        "are ill-conditioned")
                if near_par:
                    warn += " (common normal taken through the previous origin, d = 0)"
                warnings.append(warn)
            pairs.append(PairCondition((k + 1, k + 2), case, math.degrees(ang), dist * 1e3, warn))
        o_prev, x_prev, z_prev = o_k, x_k, zb
    theta_offset = theta.copy()
    d_param = d.copy()
    for k in range(n):
        if pris[k]:
            d_param[k] -= home[k]
        else:
            theta_offset[k] = math.remainder(theta[k] - home[k], 2 * math.pi)
    limits = np.tile([-math.pi, math.pi], (n, 1))
    limits[pris] = [-1.0, 1.0]
    robot = Robot(name, theta_offset, d_param, a, alpha, limits, pris.copy(), base=base)
    return DHIdentification(robot, axes, pairs, home, warnings)


def mean_euclidean_error(p_model, p_reference) -> float:
    """Eq. 57: mean 3-D distance between two sets of points (N, 3), same units."""
    e = np.asarray(p_model, dtype=float) - np.asarray(p_reference, dtype=float)
    return float(np.mean(np.linalg.norm(e, axis=1)))
