"""Time-domain regenerative milling with a device's sampled loop in the cut.

:func:`~mechacell.machining.timedomain.simulate_milling` cuts on a linear structure. Here
the structure is a :class:`~mechacell.sim.plant.Plant` of :mod:`mechacell.sim` under its
controller graph, so everything the device's simulations have is in the cut: the
sensors' band limits, noise and ADC, the controller's own limits, the DAC's range and
steps, the amplifier's voltage range and current limit, the stack's hysteresis and creep,
and the monitors of stroke, tension and voltage. The cutting force drives the plant's
disturbance inputs and the tool-workpiece displacement is read from its outputs, each
through a map (:class:`DeviceLoop`).

The loop is the device simulations' own, :func:`mechacell.sim.kernel.run_loop`, with
the cutting force as its drive (:mod:`.cut_drive`): per controller sample the plant
takes its sub-steps one at a time, because the force depends on where the tool is; each
sub-step is one cutting step, with the chain's output held (zero-order) and the force
ramping linearly to a predicted end value, as :mod:`.timedomain` does. The tooth period
is a whole number of controller samples, so the speed moves to the nearest such one.

The loop first runs without the tool (the lead-in), from rest on the controller's first
command: the cut then starts on the loop's operating point, and the lead-in's second
half measures the noise floor that the sensors and the DAC's steps leave in the
once-per-tooth differences. A kick at full depth starts any chatter. The verdict
(growth above that floor, teeth thrown out, chatter lines) is
:func:`.timedomain.judge_run`'s, and the run also says which limits the device hit and
when (its events).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..sim import layout as L
from ..sim.engine import DEFAULT_FS, DEFAULT_SUBSTEPS, checked_graph, limit_events, prepare_run
from ..sim.kernel import run_loop
from ..sim.plant import Plant
from ..sim.result import SimResult
from .cut_drive import CutDrive, CutGeometry, step_matrices
from .process import Process
from .timedomain import (
    MAX_STEPS,
    UNEQUAL_PITCH_STEPS,
    MillingRun,
    check_cut,
    judge_run,
)

__all__ = ["DeviceLoop", "LoopBorder", "simulate_device_milling", "loop_border",
           "samples_per_tooth", "LEAD_IN_S", "PERTURBATION_M"]

#: the loop's run before the tool reaches the part [s]: the spindle platform's loops
#: settle on mid-stroke within it (their slowest closed-loop poles, at the 66-73 Hz
#: modes with 5 % damping or more, decay by e^-5 in 0.25 s)
LEAD_IN_S = 0.25
#: the initial displacement that starts any chatter [m]: well above the floor that the
#: DAC's steps and the sensors' noise keep the once-per-tooth differences at (about a
#: nanometre on the spindle platform), so that a stable cut is seen to decay from it
PERTURBATION_M = 1e-7


@dataclass(frozen=True)
class DeviceLoop:
    """A device's sampled loop as the structure of a cut.

    ``force_map`` (n_disturbances, 2) gives the plant's disturbance inputs from the
    cutting force on the tool (Fx, Fy) [N]; ``tool_map`` (2, n_outputs) the
    tool-workpiece displacement (x, y) [m] from the plant's outputs (a workpiece-side
    device sees the force's reaction and moves the other way: both maps carry the sign).
    ``references`` are held on the controller's reference inputs, ``fs`` is the
    controller rate [Hz], ``lead_in_s`` how long the loop runs before the tool reaches
    the part and ``delay`` whether the command goes out one sample late
    (:func:`simulate_device_milling`)."""

    plant: Plant
    controller: object
    force_map: np.ndarray
    tool_map: np.ndarray
    fs: float = DEFAULT_FS
    name: str = ""
    references: tuple = ()
    lead_in_s: float = LEAD_IN_S
    delay: bool = False

    @classmethod
    def at(cls, plant: Plant, controller, force_inputs, tool_outputs, **kw) -> DeviceLoop:
        """A loop whose force (Fx, Fy) drives the disturbances ``force_inputs`` (0-based
        among them) and whose displacement (x, y) is the outputs ``tool_outputs``."""
        nd, ny = plant.n_disturbances, plant.system.noutputs
        if len(force_inputs) != 2 or not all(0 <= i < nd for i in force_inputs):
            raise InputError(f"force_inputs must be two of the plant's {nd} disturbances, "
                             f"got {force_inputs!r}")
        if len(tool_outputs) != 2 or not all(0 <= i < ny for i in tool_outputs):
            raise InputError(f"tool_outputs must be two of the plant's {ny} outputs, got "
                             f"{tool_outputs!r}")
        fm = np.zeros((nd, 2))
        tm = np.zeros((2, ny))
        for k in range(2):
            fm[force_inputs[k], k] = 1.0
            tm[k, tool_outputs[k]] = 1.0
        return cls(plant, controller, fm, tm, **kw)

    def simulate(self, process: Process, rpm: float, depth_m: float, **kw) -> MillingRun:
        """:func:`simulate_device_milling` on this loop."""
        return simulate_device_milling(self, process, rpm, depth_m, **kw)


def samples_per_tooth(rpm: float, teeth: int, fs: float) -> int:
    """The whole number of controller samples nearest one tooth period (at least 2)."""
    return max(2, round(60.0 * fs / (teeth * rpm)))


def simulate_device_milling(loop: DeviceLoop, process: Process, rpm: float, depth_m: float,
                            *, periods: int = 300, substeps: int | None = None,
                            delay: bool | None = None, seed: int = 0,
                            lead_in_s: float | None = None) -> MillingRun:
    """Simulate the cut with the device's loop as the structure and say whether it
    chatters and which of the device's limits it hit.

    Parameters
    ----------
    loop
        The plant, its controller and where the force enters and the displacement leaves.
    process
        The cut (unequal pitch allowed: each tooth meets the surface its predecessor
        left, the cutting steps made fine enough for the teeth's angles).
    rpm, depth_m
        Spindle speed (moved to a whole number of controller samples per tooth period)
        and axial depth of cut [m].
    periods
        Tooth periods to simulate.
    substeps
        Plant sub-steps (cutting steps) per controller sample; default: the engine's, and
        at least 60 steps over the cutting window.
    delay
        Hold the DAC one extra sample (a computation delay); default: the loop's.
    seed
        Seed of the sensor noise and of the small initial displacement.
    lead_in_s
        How long the loop runs before the tool reaches the part [s] (default: the
        loop's), so that the cut
        starts on the loop's operating point (the stack at mid-stroke), not on the step
        the controller's first command makes.

    Returns
    -------
    MillingRun
        With ``events`` (the device's limit events) and ``samples`` (the controller-rate
        logs as a :class:`~mechacell.sim.result.SimResult`), both from the tool's entry
        (t = 0) on.
    """
    check_cut(process, rpm, depth_m, periods)
    plant, fs = loop.plant, float(loop.fs)
    graph = checked_graph(plant, loop.controller, fs)
    refs = np.asarray(loop.references, dtype=float).reshape(-1)
    if refs.size != graph.n_ref or not np.all(np.isfinite(refs)):
        raise InputError(f"the controller takes {graph.n_ref} references, the loop holds "
                         f"{refs.size} finite ones")
    n_act = len(plant.actuators)
    nd = plant.n_disturbances
    f_map = np.ascontiguousarray(np.asarray(loop.force_map, dtype=float))
    t_map = np.asarray(loop.tool_map, dtype=float)
    ny = plant.system.noutputs
    if f_map.shape != (nd, 2) or t_map.shape != (2, ny) or not (
            np.all(np.isfinite(f_map)) and np.all(np.isfinite(t_map))):
        raise InputError(f"the force map must be ({nd}, 2) and the tool map (2, {ny}), "
                         f"finite; got {f_map.shape} and {t_map.shape}")
    if np.any(t_map @ np.asarray(plant.system.D)[:, n_act:] @ f_map):
        raise InputError("the tool displacement reads the force directly (D != 0): not a "
                         "structure a cut can be simulated on")
    teeth = process.tool.teeth
    m_samples = samples_per_tooth(rpm, teeth, fs)
    tau = m_samples / fs
    st, ex = process.angles
    window = min(ex - st, 2 * np.pi / teeth) / (2 * np.pi / teeth)
    if substeps is None:
        substeps = max(DEFAULT_SUBSTEPS, int(math.ceil(60 / window / m_samples)))
        if not process.tool.equal_pitch:
            # every tooth's angle a whole number of cutting steps: the linear time
            # domain's resolution, at least 360 steps a tooth period
            substeps = max(substeps, int(math.ceil(UNEQUAL_PITCH_STEPS / m_samples)))
    if int(substeps) != substeps or substeps < 1:
        raise InputError(f"substeps must be a whole number >= 1, got {substeps!r}")
    m = int(substeps)
    steps_per_tooth = m_samples * m
    lead_in_s = loop.lead_in_s if lead_in_s is None else lead_in_s
    delay = loop.delay if delay is None else bool(delay)
    if not (math.isfinite(lead_in_s) and lead_in_s >= 0):
        raise InputError(f"the lead-in must be zero or positive, got {lead_in_s!r}")
    k_lead = int(round(lead_in_s * fs))
    n_cut = int(periods) * m_samples
    n_samples = k_lead + n_cut
    if n_samples * m > MAX_STEPS:
        raise InputError(f"{periods} tooth periods of {steps_per_tooth} steps are "
                         f"{n_samples * m:.3g} steps; at most {MAX_STEPS:.0e}: ask for fewer "
                         "periods")
    h = 1.0 / (fs * m)
    # the loop starts at rest on the controller's first command (mid-stroke), so the
    # lead-in holds only its noise
    first, _ = graph.run(np.zeros((1, graph.n_meas)))
    run = prepare_run(plant, h, n_samples, seed, commands0=first[0])
    sysp = run.plant.system
    cmat = np.ascontiguousarray(sysp.C, dtype=float)
    dmat = np.ascontiguousarray(sysp.D, dtype=float)
    # the sensors' band-limit states are outputs after the plant's own
    t_full = np.hstack([t_map, np.zeros((2, sysp.noutputs - ny))])
    c_tool = np.ascontiguousarray(t_full @ cmat)
    step, pred = step_matrices(run.plant, h, f_map)
    x = run.x.copy()
    rng = np.random.default_rng(seed + 1)
    # the kick comes at full depth (the end of the ramp), so that a stable cut is seen to
    # decay from it towards the noise, and chatter to grow from it
    k_kick = k_lead + n_cut // 5
    kick = (PERTURBATION_M * rng.standard_normal(x.size)
            / max(1.0, float(np.abs(c_tool).max())))
    mon_p = run.plant.monitor_arrays()
    n_sens, nyp = len(run.plant.sensors), sysp.noutputs
    logs = L.LogArrays.empty(n_samples, nyp, n_sens, n_act, graph.kinds.size,
                             len(run.plant.monitors))
    offsets = np.round(process.tool.tooth_angles() / (2 * np.pi)
                       * steps_per_tooth * teeth).astype(np.int64)
    c = process.cutting
    geometry = CutGeometry(offsets, steps_per_tooth, float(depth_m), max(1, n_cut * m // 5),
                           c.kt, c.kr, c.kte, c.kre, st, ex, process.feed_per_tooth_m,
                           2 * np.pi / steps_per_tooth / teeth)
    drive = CutDrive.of(np.tile(refs, (n_samples, 1)), step, pred, c_tool, f_map, k_lead,
                        k_kick, kick, geometry, n_samples, m)
    k_stop = run_loop(n_samples, m, h, delay, L.PlantArrays(cmat, dmat, x),
                      L.ChainArrays(run.act_p, run.act_s, run.stack0),
                      L.SensorArrays(run.sens_p, run.noise), mon_p, drive,
                      L.GraphArrays(graph.n_bus, graph.arrays, graph.initial_state(),
                                    graph.outputs), logs)
    fail = -1 if k_stop < 0 else int(drive.stop[0])
    if k_stop >= 0 and fail < 0:           # diverged at a sample's end, in the lead-in
        fail = max(0, (k_stop - k_lead + 1) * m - 1)
    disp, force, jumps = drive.disp, drive.force, drive.jumps
    n_done = n_cut if fail < 0 else fail // m + 1
    t = np.arange(n_done) / fs
    cut_logs = [arr[k_lead:k_lead + n_done] for arr in logs]
    events = limit_events(t, run.plant, graph, cut_logs[5], cut_logs[6], cut_logs[7])
    samples = SimResult(t, cut_logs[0][:, :ny], list(plant.system.output_labels),
                        cut_logs[1], cut_logs[2], cut_logs[3], cut_logs[4],
                        np.zeros((n_done, 0)), events, 1.0 / fs)
    k_end = fail + 1 if fail >= 0 else n_cut * m
    # what the loop's own noise (sensors, DAC steps) leaves in the once-per-tooth
    # differences with no cut: the lead-in's second half, on the cut's tooth grid
    repeat = steps_per_tooth * process.tool.teeth_per_period
    settled = disp[k_lead * m // 2:k_lead * m:repeat]
    floor = (float(np.sqrt(np.mean(np.sum(np.diff(settled, axis=0) ** 2, axis=1))))
             if len(settled) > 2 else 0.0)
    return judge_run(disp[k_lead * m:][:k_end], force[:k_end], jumps[:k_end], fail, h, tau,
                     steps_per_tooth, process, noise_floor=floor, events=events,
                     samples=samples)


@dataclass(frozen=True)
class LoopBorder:
    """The border of one speed with the device's whole chain in the cut: the smallest
    depth that chatters and the smallest at which the device first hits a limit (both
    [m], ``inf`` when none up to the depth searched), which limit that is, and the depths
    tried with their verdicts."""

    rpm: float
    critical_depth_m: float
    first_limit_depth_m: float
    first_limit: str
    tried: tuple[tuple[float, bool, tuple[str, ...]], ...]

    def as_dict(self) -> dict:
        mm = (lambda v: None if math.isinf(v) else v * 1e3)  # noqa: E731
        return {"rpm": self.rpm, "critical_depth_mm": mm(self.critical_depth_m),
                "first_limit_depth_mm": mm(self.first_limit_depth_m),
                "first_limit": self.first_limit,
                "tried": [{"depth_mm": d * 1e3, "chatter": c, "limits": list(lim)}
                          for d, c, lim in self.tried]}


def _limit_names(run: MillingRun) -> tuple[str, ...]:
    return tuple(sorted({f"{e.kind} ({e.channel})" for e in run.events or []}))


def loop_border(loop: DeviceLoop, process: Process, rpm: float, depth_max_m: float, *,
                rel_tol: float = 0.02, periods: int = 300, seed: int = 0) -> LoopBorder:
    """Where chatter starts, and where the device's first limit is hit, at one speed.

    Each is the smallest depth of a geometric scan from 2 % of ``depth_max_m`` up (8
    depths), refined by bisection to ``rel_tol``: a border of the nonlinear loop, not
    of a linearisation, so it includes what the stroke, voltage and current limits do to
    the device's gain.

    Parameters
    ----------
    loop : the device's loop in the cut.
    process : the cut.
    rpm : spindle speed (moved to whole controller samples per tooth period).
    depth_max_m : the largest depth to try [m].
    rel_tol : relative width of the final brackets.
    periods, seed : as :func:`simulate_device_milling`.

    Returns
    -------
    LoopBorder
    """
    if not (math.isfinite(depth_max_m) and depth_max_m > 0):
        raise InputError(f"the largest depth must be a finite number > 0, got {depth_max_m!r}")
    tried: dict[float, tuple[bool, tuple[str, ...]]] = {}

    def run(d):
        if d not in tried:
            r = simulate_device_milling(loop, process, rpm, d, periods=periods, seed=seed)
            tried[d] = (r.chatter, _limit_names(r))
        return tried[d]

    scan = list(np.geomspace(0.02 * depth_max_m, depth_max_m, 8))

    def border(test):
        lo = 0.0
        for d in scan:
            if test(d):
                hi = d
                break
            lo = d
        else:
            return math.inf
        while hi - lo > rel_tol * hi:
            mid = 0.5 * (lo + hi)
            if test(mid):
                hi = mid
            else:
                lo = mid
        return hi

    crit = border(lambda d: run(d)[0])
    first = border(lambda d: bool(run(d)[1]))
    names = tried[first][1] if first in tried else ()
    m = samples_per_tooth(rpm, process.tool.teeth, loop.fs)
    return LoopBorder(60.0 * loop.fs / (process.tool.teeth * m), crit, first,
                      ", ".join(names),
                      tuple((d, *tried[d]) for d in sorted(tried)))
