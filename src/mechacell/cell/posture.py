"""The posture that cuts deepest along a toolpath.

A milling tool is symmetric about its axis, so at each point of a path the arm may turn
the tool frame freely about the tool axis: each rotation (sampled) and each IK branch is
a posture, with its own structure and so its own critical depth. The plan picks one
posture per point to maximise the path's smallest critical depth, with every joint
moving at most ``max_step`` between consecutive points: a bottleneck path through the
layered graph of postures, solved exactly by dynamic programming (value of a posture =
the best, over the postures of the previous point it can be reached from, of the smaller
of that one's value and its own depth).

The IK is damped least squares on pinocchio's Jacobian from several starts (the previous
point's postures first, then fixed spread starts), every answer checked by the arm's FK
and kept only within the joint limits; distinct answers are the arm's branches that the
starts found (a numeric solver gives no guarantee of finding every branch).
"""

from __future__ import annotations

import contextlib
import logging
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..errors import InputError
from ..machining import lobes
from ..threads import available_cores, limit_threads
from .arm import ArmDynamics
from .pose_structure import structure_at

log = logging.getLogger(__name__)

__all__ = ["solve_tool_pose", "tool_frames", "best_sequence", "Posture", "PathPlan",
           "plan_path", "critical_at"]

#: position [m] and orientation [rad] an IK answer must reach to count
IK_TOL = 1e-7


def solve_tool_pose(arm: ArmDynamics, target: np.ndarray, q0, *, iterations: int = 200,
                    damping: float = 1e-3) -> np.ndarray | None:
    """Joint values putting the tool point at ``target`` (4x4, base frame) from ``q0``, or
    ``None`` (no convergence, or outside the joint limits)."""
    import pinocchio as pin

    lo = np.asarray(arm.model.lowerPositionLimit, dtype=float)
    hi = np.asarray(arm.model.upperPositionLimit, dtype=float)
    q = np.clip(np.asarray(q0, dtype=float), lo, hi)
    for it in range(iterations):
        t, j = arm.pose_and_jacobian(q)
        e = np.r_[target[:3, 3] - t[:3, 3], pin.log3(target[:3, :3] @ t[:3, :3].T)]
        if np.linalg.norm(e[:3]) < IK_TOL and np.linalg.norm(e[3:]) < IK_TOL:
            return q if np.all((q >= lo) & (q <= hi)) else None
        if it == iterations // 4 and np.linalg.norm(e) > 1e-2:
            return None                  # stuck far away (a limit, a singularity): give up
        dq = j.T @ np.linalg.solve(j @ j.T + damping**2 * np.eye(6), e)
        q = np.clip(q + dq, lo, hi)
    return None


def tool_frames(point, axis, feed, rotations) -> tuple[np.ndarray, np.ndarray]:
    """The tool frames at a path point for each rotation about the tool axis [rad], and the
    feed's angle in each (about the tool axis, from the frame's x).

    The frame's z is ``axis`` (from the spindle to the work, as a URDF's tool frame
    points); at rotation 0 its x is the feed's component normal to the axis."""
    z = np.asarray(axis, dtype=float)
    if not np.linalg.norm(z) > 1e-12:
        raise InputError(f"the tool axis must be a nonzero vector, got {z.tolist()}",
                         parameter="axis")
    z = z / np.linalg.norm(z)
    f = np.asarray(feed, dtype=float)
    x0 = f - (f @ z) * z
    if np.linalg.norm(x0) < 1e-9:
        raise InputError("the feed direction is along the tool axis: a plunge, not a "
                         "milling cut", parameter="feed")
    x0 /= np.linalg.norm(x0)
    y0 = np.cross(z, x0)
    frames, angles = [], []
    for psi in rotations:
        x = np.cos(psi) * x0 + np.sin(psi) * y0
        t = np.eye(4)
        t[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        t[:3, 3] = point
        frames.append(t)
        angles.append(-psi)              # the feed, seen from the turned frame's x
    return np.array(frames), np.array(angles)


def best_sequence(values: list[np.ndarray], joints: list[np.ndarray], max_step: float):
    """The bottleneck path: one candidate per point maximising the smallest value, with
    every joint moving at most ``max_step`` between points (the DP of the module).

    Returns ``(choice per point, the path's smallest value)``, or ``(None, -inf)`` when no
    sequence respects the step bound."""
    best = np.asarray(values[0], dtype=float).copy()
    back = []
    for i in range(1, len(values)):
        step = np.max(np.abs(joints[i][:, None, :] - joints[i - 1][None, :, :]), axis=2)
        reach = np.where(step <= max_step, best[None, :], -np.inf)     # (now, before)
        prev = np.argmax(reach, axis=1)
        best = np.minimum(reach[np.arange(prev.size), prev], values[i])
        back.append(prev)
    if not np.isfinite(best.max()):
        return None, -np.inf
    k = int(np.argmax(best))
    choice = [k]
    for prev in reversed(back):
        k = int(prev[k])
        choice.append(k)
    return choice[::-1], float(best.max())


@dataclass(frozen=True)
class Posture:
    """One candidate at a path point."""

    q: np.ndarray
    rotation: float          # about the tool axis [rad]
    feed_angle: float        # the feed in the tool frame [rad]
    depth_m: float           # its critical depth at the plan's speed
    limiting_hz: float       # the chatter frequency at that depth
    index: int = 0           # which sampled rotation


@dataclass(frozen=True)
class PathPlan:
    """The chosen posture per point (``None`` where no posture reaches it), the path's
    smallest depth and where it is reached, and what the choice is worth against a
    planner that holds the rotation about the tool axis fixed."""

    chosen: list[Posture | None]
    candidates: list[int]
    min_depth_m: float
    bottlenecks: list[int]
    #: per point, the deepest and the shallowest of all its postures (what the choice of
    #: posture is worth there, before the step bound); nan where unreachable
    best_m: list[float]
    worst_m: list[float]
    #: the best plan's smallest depth with the rotation held at 0 (the tool frame's x
    #: along the feed) the whole path, and at the best fixed rotation [rad]; -inf where
    #: no such sequence respects the step bound
    fixed_depth_m: float = -math.inf
    best_fixed_rotation: float = math.nan
    best_fixed_depth_m: float = -math.inf

    @property
    def unreachable(self) -> list[int]:
        """The points (from 0) no posture within the joint limits reaches."""
        return [i for i, p in enumerate(self.chosen) if p is None]

    @property
    def shallowest_m(self) -> float:
        """The shallowest posture anywhere on the path: what a careless choice risks."""
        return float(np.nanmin(self.worst_m))

    def as_dict(self) -> dict:
        def mm(v):
            return v * 1e3 if math.isfinite(v) else None

        return {"min_critical_depth_mm": self.min_depth_m * 1e3,
                "fixed_rotation_depth_mm": mm(self.fixed_depth_m),
                "best_fixed_rotation_deg": (float(np.rad2deg(self.best_fixed_rotation))
                                            if math.isfinite(self.best_fixed_rotation)
                                            else None),
                "best_fixed_rotation_depth_mm": mm(self.best_fixed_depth_m),
                "shallowest_posture_depth_mm": self.shallowest_m * 1e3,
                "bottlenecks": self.bottlenecks, "unreachable": self.unreachable,
                "candidates": self.candidates,
                "best_posture_depth_mm": [mm(v) for v in self.best_m],
                "worst_posture_depth_mm": [mm(v) for v in self.worst_m],
                "points": [None if p is None else
                           {"joints_rad": p.q.tolist(), "rotation_deg":
                            float(np.rad2deg(p.rotation)), "critical_depth_mm":
                            p.depth_m * 1e3, "chatter_hz": p.limiting_hz}
                           for p in self.chosen]}


class _Candidate(NamedTuple):
    """A posture found by the IK, not yet scored."""

    q: np.ndarray
    rotation: float
    feed_angle: float
    index: int


#: the spread starts are tried again every this many points (and wherever a branch the
#: previous point had is lost): between, the previous point's postures are continued
#: alone. A point's spread starts that find nothing new cost most of a path's IK (a
#: failed start runs a quarter of its iterations), so looking for new branches at every
#: point tripled the IK's time for the branches it found (measured on the UR5 slot)
RESPREAD = 10


def _postures(arm, point, axis, feed, rotations, before, spread, keep,
              look: bool = True) -> list[_Candidate]:
    """The postures at one point, unscored: per rotation, the previous point's postures at
    the same rotation continued first (a path stays on its branch), then, where ``look``
    or a continued branch was lost, the spread starts, at most ``keep`` distinct ones."""
    frames, angles = tool_frames(point, axis, feed, rotations)
    out = []
    for r, (t, psi, ang) in enumerate(zip(frames, rotations, angles, strict=True)):
        found: list[np.ndarray] = []
        carried = [c.q for c in before if c.index == r]
        for s in carried:
            q = solve_tool_pose(arm, t, s)
            if q is not None and all(np.max(np.abs(q - f)) > 1e-3 for f in found):
                found.append(q)
        if look or len(found) < len(carried) or not carried:
            for s in spread:
                if len(found) >= keep:
                    break
                q = solve_tool_pose(arm, t, s)
                if q is not None and all(np.max(np.abs(q - f)) > 1e-3 for f in found):
                    found.append(q)
        out += [_Candidate(q, float(psi), float(ang), r) for q in found[:keep]]
    return out


def critical_at(structure, process, rpm: float, method: str) -> tuple[float, float]:
    """One posture's critical depth [m] and chatter frequency [Hz] at ``rpm``: the unit
    of work a scheduler runs (a top-level function of picklable arguments)."""

    lob = lobes(structure, process, [float(rpm)], method)
    return float(lob.critical_depth_m[0]), float(lob.chatter_hz[0])


def _critical_in_worker(structures, process, rpm, method):
    """:func:`critical_at` over a chunk of postures in a Dask worker process: one
    single-threaded worker per core, so its BLAS pool is held to one thread (a full pool
    each would oversubscribe). A chunk, not a posture, a task: at 10 ms of work a
    posture, the scheduler's own cost per task (a few ms) and the transfers were more
    than the work."""

    limit_threads(1)
    return [critical_at(s, process, rpm, method) for s in structures]


@contextlib.contextmanager
def _scheduled(scheduler: str | None, process, rpm: float, method: str,
               workers: int | None = None):
    """``(submit, collect)``: ``submit(structures)`` starts the postures' depths
    (:func:`critical_at` at the cut, speed and method) and returns a handle,
    ``collect(handles)`` their answers, in order. Here (``None``, ``"serial"``: at once),
    on a local Dask cluster (``"local"``: one single-threaded worker process per core) or
    on a running one (``"tcp://HOST:PORT"``), where the IK of the next points runs on
    while the workers score the last ones'; the cluster is closed on leaving."""
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise InputError(f"workers must be a whole number >= 1, got {workers!r}",
                         parameter="workers")
    if workers is not None and str(scheduler).startswith("tcp://"):
        raise InputError("workers sets the local cluster's size; a running scheduler has "
                         "its own workers", parameter="workers")
    if scheduler not in (None, "serial", "local") and not str(scheduler).startswith("tcp://"):
        raise InputError(f"scheduler must be serial, local or tcp://HOST:PORT, got "
                         f"{scheduler!r}", parameter="scheduler")
    if scheduler in (None, "serial") or workers == 1:
        yield ((lambda structures: [critical_at(st, process, rpm, method)
                                    for st in structures]),
               (lambda handles: [d for h in handles for d in h]))
        return
    from dask.distributed import Client, LocalCluster


    if scheduler == "local":
        import dask

        # measured on 2 cores, 100 postures a worker: 3.0 s with Dask's defaults, 1.7 s
        # with these, 1.0 s in a plain process pool. Dask's workers trim the heap at every
        # 64 KiB freed (MALLOC_TRIM_THRESHOLD_), which a posture's hundreds of 0.3 MB
        # temporaries pay for in page faults, and sample the task's stack every 10 ms
        with dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_":
                              1 << 27, "distributed.worker.profile.enabled": False}):
            cluster = LocalCluster(n_workers=workers or available_cores(), threads_per_worker=1,
                                   processes=True, dashboard_address=None)
            client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout="5s")
        except OSError as e:
            raise InputError(f"no Dask scheduler answers at {scheduler} ({e})",
                             parameter="scheduler") from None
        cluster = None

    try:
        running = max(1, len(client.scheduler_info().get("workers", {})))

        def submit(structures):
            # a point's postures share the cut: one chunk a worker, one chunk a task
            size = max(1, -(-len(structures) // running))
            chunks = [structures[i:i + size] for i in range(0, len(structures), size)]
            return client.map(_critical_in_worker, chunks, process=process, rpm=rpm,
                              method=method, pure=False)

        def collect(handles):
            return [d for h in handles for part in client.gather(h) for d in part]

        yield submit, collect
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def plan_path(arm: ArmDynamics, stiffness, points, axes, feeds, process, rpm: float, *,
              rotations: int = 36, max_step: float = 0.5, method: str = "zoa", tool=None,
              starts: int = 4, seed: int = 0, scheduler: str | None = None,
              workers: int | None = None) -> PathPlan:
    """The deepest-cutting posture sequence along a path (module docstring).

    Parameters
    ----------
    arm, stiffness : the arm and its joints' stiffness.
    points, axes, feeds : (P, 3) the tool positions [m], tool axes and feed directions
        (base frame).
    process, rpm : the cut and the spindle speed the depths are found at.
    rotations : samples of the rotation about the tool axis over a turn.
    max_step : the largest joint move between consecutive points [rad].
    method : the lobes' method (``zoa`` fast, ``sdm`` exact).
    tool : the spindle and tool's own modes (:class:`ModalStructure`), or ``None``.
    starts : spread IK starts per target, and the most postures kept per rotation.
    seed : of the spread starts.
    scheduler : where the postures' depths are computed: ``None`` or ``"serial"`` here,
        ``"local"`` a Dask cluster on this machine, ``"tcp://HOST:PORT"`` a running one.
    workers : the local cluster's worker processes (default: one per core); 1 runs
        serially. On 2 cores the local cluster was slower than serial (10 points x 72
        rotations on the UR5: 18 s against 15 s; 40 points: 109 s against 92 s), a Dask
        worker scoring a posture 1.7x slower than a plain process: it pays on more cores
        or a remote cluster.
    """

    pts, axs, fds = (np.asarray(a, dtype=float).reshape(-1, 3) for a in (points, axes, feeds))
    if not (pts.shape == axs.shape == fds.shape) or pts.shape[0] == 0:
        raise InputError("one tool axis and one feed direction per path point")
    if not (np.all(np.isfinite(pts)) and np.all(np.isfinite(axs)) and np.all(np.isfinite(fds))):
        raise InputError("the path's points, axes and feeds must be finite")
    for name, v in (("tool axis", axs), ("feed direction", fds)):
        zero = np.flatnonzero(np.linalg.norm(v, axis=1) < 1e-12)
        if zero.size:
            raise InputError(f"path point {zero[0] + 1}: the {name} is a zero vector")
    if not (isinstance(rotations, int) and rotations >= 1):
        raise InputError(f"rotations must be a whole number >= 1, got {rotations!r}",
                         parameter="rotations")
    psi = 2 * np.pi * np.arange(rotations) / rotations
    with _scheduled(scheduler, process, float(rpm), method, workers) as (submit, collect):
        rng = np.random.default_rng(seed)
        lo = np.asarray(arm.model.lowerPositionLimit)
        hi = np.asarray(arm.model.upperPositionLimit)
        spread = [lo + (hi - lo) * u for u in rng.uniform(0.2, 0.8, (starts, arm.n_joints))]
        # the IK runs point after point (each continues the last one's branches); each
        # point's postures are scored where scheduled as soon as they are found
        layers: list[list[_Candidate]] = []
        handles = []
        every = max(1, pts.shape[0] // 20)
        for i in range(pts.shape[0]):
            if i % every == 0:
                log.info(f"path point {i + 1}/{pts.shape[0]}: the IK at {rotations} "
                         f"rotations, the postures' depths at {rpm:g} rpm ({method})")
            layer = _postures(arm, pts[i], axs[i], fds[i], psi, layers[-1] if layers else [],
                              spread, starts, look=i % RESPREAD == 0)
            if not layer:          # said in the plan (unreachable), the rest still planned
                log.info(f"path point {i + 1} ({(pts[i] * 1e3).round(1).tolist()} mm): no "
                         "posture within the joint limits reaches it")
            layers.append(layer)
            handles.append(submit([structure_at(arm, stiffness, c.q, feed_angle=c.feed_angle,
                                                tool=tool) for c in layer]))
        if not any(layers):
            raise InputError("no posture within the joint limits reaches any point of the "
                             "path: check its frame and units (mm) against the arm's reach")
        scored = iter(collect(handles))
    postures = [[Posture(c.q, c.rotation, c.feed_angle, *next(scored), c.index) for c in layer]
                for layer in layers]
    chosen, low, worst = _plan(postures, max_step)
    # a fixed rotation that misses a point the free choice reaches is no plan of the path
    fixed_depth = [_plan([[p for p in layer if p.index == r] for layer in postures],
                         max_step, required=False)[2]
                   if all(any(p.index == r for p in layer) for layer in postures if layer)
                   else -math.inf for r in range(rotations)]
    r_best = int(np.argmax(fixed_depth))
    depths = [[p.depth_m for p in layer] for layer in postures]
    return PathPlan(chosen, [len(layer) for layer in postures], worst, low,
                    [max(d, default=math.nan) for d in depths],
                    [min(d, default=math.nan) for d in depths], fixed_depth[0],
                    float(psi[r_best]) if math.isfinite(fixed_depth[r_best]) else math.nan,
                    fixed_depth[r_best])


def _plan(postures: list[list[Posture]], max_step: float, required: bool = True):
    """The bottleneck plan over each run of consecutive reachable points (an unreachable
    point breaks the path; the runs are planned apart), and the points at the smallest
    depth, and that depth: ``(chosen per point or None, bottlenecks, smallest)``;
    ``(None, [], -inf)`` where a run has no sequence within the step bound and not
    ``required``."""
    chosen: list[Posture | None] = [None] * len(postures)
    i = 0
    while i < len(postures):
        if not postures[i]:
            i += 1
            continue
        j = i
        while j < len(postures) and postures[j]:
            j += 1
        run = postures[i:j]
        choice, _ = best_sequence([np.array([p.depth_m for p in layer]) for layer in run],
                                  [np.array([p.q for p in layer]) for layer in run],
                                  max_step)
        if choice is None:
            if not required:
                return None, [], -math.inf
            raise InputError(f"no posture sequence over points {i + 1}-{j} moves every "
                             f"joint less than {max_step:g} rad between points: allow a "
                             "larger step or sample the path more finely",
                             parameter="max_step")
        for k, c in enumerate(choice):
            chosen[i + k] = run[k][c]
        i = j
    worst = min(p.depth_m for p in chosen if p is not None)
    return chosen, [i for i, p in enumerate(chosen)
                    if p is not None and p.depth_m <= worst * (1 + 1e-9)], worst
