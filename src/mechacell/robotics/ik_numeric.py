"""Reference numerical inverse kinematics: batched damped least squares (Levenberg-
Marquardt) with joint limits and seeded restarts.

Used for ground truth (trajectory joints), as the baseline the learned IK is measured
against, and to refine a learned guess. Every pose gets a success flag and its residual;
a pose that does not converge is never returned as if it were solved.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .robot import Robot, rotation_angles

__all__ = ["IKResult", "solve_ik", "orientation_error", "rotation_residual"]


@dataclass(frozen=True)
class IKResult:
    """Joints (N, n) with per-pose success, position error [m] and orientation error [rad]."""

    q: np.ndarray
    success: np.ndarray
    position_error: np.ndarray
    orientation_error: np.ndarray
    iterations: int


def orientation_error(r, r_target) -> np.ndarray:
    """Rotation angle [rad] between rotation matrices (N, 3, 3)
    (:func:`~mechacell.robotics.robot.rotation_angles`)."""
    return rotation_angles(r, r_target)


def rotation_residual(r, rd):
    """The rotation vector (N, 3) that turns rotations ``r`` toward ``rd`` (N, 3, 3), for
    Gauss-Newton: ``0.5 sum_i r_i x rd_i``, exact in direction, ``sin`` of the angle in
    length."""
    return 0.5 * (np.cross(r[:, :, 0], rd[:, :, 0]) + np.cross(r[:, :, 1], rd[:, :, 1])
                  + np.cross(r[:, :, 2], rd[:, :, 2]))


_TABLES: dict = {}
_NN_SEEDS = 5
#: restarts side by side for each pose still unsolved, round after round: one batch of
#: several starts pays the Python loop's overhead once where starts one after another
#: pay it each time (the tail of hard poses dominated the time), and widening rounds
#: spend few starts on the many poses that need few
_PARALLEL_STARTS = (1, 1, 2, 4, 8, 16)
#: then the poses still unsolved get this many starts that are never given up
_PATIENT_STARTS = 16
#: a start is given up when its cost has not fallen below this share of itself over
#: this many iterations (on 1000 Panda poses behind a sequential model: 7 and 0.7 solved
#: all 864 it missed, at 2809 poses/s; 10 and 0.8 all at 2534; 5 and 0.6 missed one)
_STALL_ITERATIONS, _STALL_RATIO = 7, 0.7


def _nearest_seeds(robot, joints, bounds, q_fixed, pos_t, rot_t, k, table_size=None):
    """(N, k, n_free) starting guesses: the k nearest table configurations to each target."""
    from scipy.spatial import cKDTree

    key = (robot.source_hash or id(robot), tuple(joints), bounds.tobytes(), q_fixed.tobytes(),
           rot_t is not None)
    if key not in _TABLES:
        # denser in more dimensions: 20k samples cover three joints, 6-D needs ~10x more
        table_size = table_size or (20_000 if len(joints) <= 3 else 200_000)
        rng = np.random.default_rng(12345)
        qs = rng.uniform(bounds[:, 0], bounds[:, 1], (table_size, len(joints)))
        f = np.tile(q_fixed, (table_size, 1))
        f[:, list(joints)] = qs
        t = robot.fk(f)
        feat = t[:, :3, 3]
        if rot_t is not None:
            scale = max(float(np.ptp(feat, axis=0).max()), 1e-3) / np.pi
            feat = np.concatenate([feat, scale * t[:, :3, 0], scale * t[:, :3, 1]], axis=1)
        else:
            scale = 0.0
        _TABLES[key] = (qs, cKDTree(feat), scale)
    qs, tree, scale = _TABLES[key]
    feat = pos_t if rot_t is None else np.concatenate(
        [pos_t, scale * rot_t[:, :, 0], scale * rot_t[:, :, 1]], axis=1)
    _, idx = tree.query(feat, k=k)
    return qs[np.asarray(idx).reshape(pos_t.shape[0], k)]


def _into_bounds(q, bounds, turning):
    """``q`` inside ``bounds``: turned by whole turns where ``turning``, else clipped."""
    lo, hi = bounds[:, 0], bounds[:, 1]
    wrapped = lo + np.mod(q - lo, 2 * np.pi)
    return np.where(turning & ((q < lo) | (q > hi)), np.minimum(wrapped, hi),
                    np.clip(q, lo, hi))


def solve_ik(robot: Robot, targets, *, joints=None, q0=None, q_fixed=None, bounds=None,
             orientation: bool | None = None, max_iter: int = 100, tol: float = 1e-9,
             rot_tol: float = 1e-7, restarts: int = 4, seed: int = 0) -> IKResult:
    """Solve joints for ``targets``: positions (N, 3) [m] or transforms (N, 4, 4).

    Parameters
    ----------
    joints : indices of the joints to solve (default: the robot's learned joints); the
        others stay at ``q_fixed`` (default: the robot's held values).
    q0 : first guesses (N, len(joints)) (a learned model's; NaN: the bounds' middle);
        default the nearest of a table of FK samples. The restarts take the table's
        next nearest, then random joints within the bounds.
    bounds : (len(joints), 2); default the learned ranges for learned joints, else limits.
    orientation : match the orientation too; default only when transforms are given and
        six or more joints are free.
    tol, rot_tol : success thresholds on position [m] and orientation [rad] error.
    restarts : restarts for the poses that did not converge (seeded).
    """
    joints = tuple(robot.learn if joints is None else joints)
    tg = np.asarray(targets, dtype=float)
    if tg.ndim == 1:
        tg = tg[None]
    if tg.ndim == 2 and tg.shape[1] == 3:
        pos_t, rot_t = tg, None
    elif tg.ndim == 3 and tg.shape[1:] == (4, 4):
        pos_t, rot_t = tg[:, :3, 3], tg[:, :3, :3]
    else:
        raise InputError(f"targets must be (N, 3) positions or (N, 4, 4) poses, got {tg.shape}")
    if not np.all(np.isfinite(tg)):
        raise InputError("targets must be finite")
    use_rot = (rot_t is not None and len(joints) >= 6) if orientation is None else orientation
    if use_rot and rot_t is None:
        raise InputError("orientation matching needs (N, 4, 4) targets")
    n = pos_t.shape[0]
    nf = len(joints)
    if bounds is None:
        bounds = np.array([robot.learn_ranges[robot.learn.index(j)] if j in robot.learn
                           else robot.limits[j] for j in joints])
    bounds = np.asarray(bounds, dtype=float)
    full = np.zeros((n, robot.n_joints))
    if q_fixed is not None:
        full[:] = q_fixed
    elif robot.held:
        full[:, list(robot.held)] = robot.hold
    rng = np.random.default_rng(seed)

    def table_seeds(k):
        return _nearest_seeds(robot, joints, bounds, full[0], pos_t,
                              rot_t if use_rot else None, k)

    if q0 is None:
        # start from the nearest of a table of FK samples; restarts take the next nearest
        seeds = table_seeds(min(restarts + 1, _NN_SEEDS))
        q = seeds[:, 0].copy()
    else:
        # the given guess first (a learned model's); restarts from the table as above
        seeds = None
        q = np.array(np.broadcast_to(q0, (n, nf)), dtype=float)
        q[~np.isfinite(q)] = np.broadcast_to(bounds.mean(axis=1), q.shape)[~np.isfinite(q)]
    # a revolute joint whose range spans a whole turn takes any angle: a step past its
    # limit is turned back by 2π (the same pose), not stopped there, where the damped
    # steps would stall against the bound
    turning = ~np.asarray(robot.prismatic, dtype=bool)[list(joints)] & (
        bounds[:, 1] - bounds[:, 0] >= 2 * np.pi)
    q = _into_bounds(q, bounds, turning)

    def residual(qq, idx):
        """Every frame (for the Jacobian) and the residual at joints ``qq`` of targets
        ``idx``."""
        f = full[idx].copy()
        f[:, list(joints)] = qq
        fr = robot.frames(f)
        t = fr[:, -1]
        e = pos_t[idx] - t[:, :3, 3]
        if use_rot:
            e = np.concatenate([e, rotation_residual(t[:, :3, :3], rot_t[idx])], axis=1)
        return fr, e

    total_iter = 0

    def descend(qa, idx, stall=True):
        """Damped least squares from joints ``qa`` (m, n_free) toward the targets ``idx``
        (m,; one target may appear in several rows): each row's final joints. With
        ``stall``, a start whose cost stalls is given up."""
        nonlocal total_iter
        qa = qa.copy()
        out = qa.copy()
        work = np.arange(qa.shape[0])
        lam = np.full(work.size, 1e-3)
        f, e = residual(qa, idx)
        cost = np.einsum("ni,ni->n", e, e)
        before = cost.copy()
        for it in range(max_iter):
            total_iter += 1
            jac = robot.jacobian_of_frames(f)[:, :, list(joints)]
            if not use_rot:
                jac = jac[:, :3]
            # a joint on a hard limit that the descent pushes past it is held there (its
            # column dropped), so the others still move: clipped, the damped step would
            # stall the whole pose against that bound
            g = np.einsum("nki,nk->ni", jac, e)
            pinned = ~turning & (((qa <= bounds[:, 0]) & (g < 0))
                                 | ((qa >= bounds[:, 1]) & (g > 0)))
            jac = np.where(pinned[:, None, :], 0.0, jac)
            g = np.where(pinned, 0.0, g)
            jtj = np.einsum("nki,nkj->nij", jac, jac)
            a = jtj + lam[:, None, None] * (np.eye(nf) + np.einsum(
                "nii->ni", jtj)[:, :, None] * np.eye(nf))
            step = np.linalg.solve(a, g[:, :, None])[:, :, 0]
            q_new = _into_bounds(qa + step, bounds, turning)
            f_new, e_new = residual(q_new, idx[work])
            c_new = np.einsum("ni,ni->n", e_new, e_new)
            better = c_new < cost
            qa[better], f[better], e[better], cost[better] = (q_new[better], f_new[better],
                                                              e_new[better], c_new[better])
            lam = np.where(better, lam / 3, lam * 4).clip(1e-12, 1e12)
            done = np.linalg.norm(e[:, :3], axis=1) < tol
            if use_rot:
                done &= np.linalg.norm(e[:, 3:], axis=1) < rot_tol
            stuck = lam >= 1e12
            if stall and it % _STALL_ITERATIONS == _STALL_ITERATIONS - 1:
                # a start whose cost has not fallen below that share in that many
                # iterations sits in a local minimum (converging, even slowly near a
                # singularity, it falls by orders): the next start is the better use of
                # the time
                stuck |= cost > _STALL_RATIO * before
                before = cost.copy()
            finished = done | stuck
            if finished.any():
                out[work[finished]] = qa[finished]
                keep = ~finished
                work, qa, f, e, cost, lam, before = (work[keep], qa[keep], f[keep], e[keep],
                                                     cost[keep], lam[keep], before[keep])
            if work.size == 0:
                break
        out[work] = qa
        return out

    def reached(qq, idx):
        f = full[idx].copy()
        f[:, list(joints)] = qq
        t = robot.fk(f)
        ok = np.linalg.norm(pos_t[idx] - t[:, :3, 3], axis=1) < tol
        if use_rot:
            ok &= orientation_error(t[:, :3, :3], rot_t[idx]) < rot_tol
        return ok

    def try_starts(starts, active, stall=True):
        """Descend from ``starts`` (len(active), width, n_free), the starts of the poses
        ``active`` side by side; each pose reached takes its first start that reached it.
        The poses still unsolved."""
        width = starts.shape[1]
        rows = np.repeat(active, width)
        got = descend(_into_bounds(starts.reshape(-1, nf), bounds, turning), rows, stall)
        ok = reached(got, rows).reshape(active.size, width)
        hit = ok.any(axis=1)
        first = np.argmax(ok, axis=1)
        q[active[hit]] = got.reshape(active.size, width, nf)[np.flatnonzero(hit), first[hit]]
        return active[~hit]

    q = descend(q, np.arange(n))
    active = np.flatnonzero(~reached(q, np.arange(n)))
    used = rounds = 0
    while active.size and used < restarts:
        # the next starts of every pose still unsolved side by side, in the widening
        # rounds of :data:`_PARALLEL_STARTS` (one batch, not one start after another):
        # the table's next nearest, then random joints (random ones alone do worse over
        # wide limits)
        if seeds is None:
            seeds = np.concatenate([q[:, None], table_seeds(min(restarts, _NN_SEEDS))],
                                   axis=1)
        width = min(_PARALLEL_STARTS[min(rounds, len(_PARALLEL_STARTS) - 1)],
                    restarts - used)
        rounds += 1
        starts = np.stack([seeds[active, a] if a < seeds.shape[1] else
                           rng.uniform(bounds[:, 0], bounds[:, 1], (active.size, nf))
                           for a in range(used + 1, used + 1 + width)], axis=1)
        active = try_starts(starts, active)
        used += width
    if active.size and restarts:
        # the few poses left get starts that are not given up when they stall (a slow
        # descent along a narrow valley, near the limits of a 7-joint arm)
        width = min(_PATIENT_STARTS, restarts)
        try_starts(rng.uniform(bounds[:, 0], bounds[:, 1], (active.size, width, nf)), active,
                   stall=False)
    full[:, list(joints)] = q
    t = robot.fk(full)
    pe = np.linalg.norm(pos_t - t[:, :3, 3], axis=1)
    oe = orientation_error(t[:, :3, :3], rot_t) if rot_t is not None else np.zeros(n)
    success = pe < tol
    if use_rot:
        success &= oe < rot_tol
    return IKResult(full, success, pe, oe, total_iter)
