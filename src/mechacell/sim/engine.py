"""Run a sampled-data loop: a :class:`~mechacell.sim.plant.Plant` under a controller graph."""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..control.graph import CompiledGraph, ControllerGraph
from ..control.kernels import FLAG_SATURATED
from ..errors import InputError, require_positive
from . import layout as L
from .drive import recorded_drive
from .kernel import ACT_FLAG_CURRENT, ACT_FLAG_DAC, ACT_FLAG_RANGE, run_loop
from .plant import Plant
from .result import LimitFlags, SimResult, SimulationDiverged

__all__ = ["simulate", "simulate_batch", "prepare_run", "PreparedRun", "limit_events",
           "limit_flags",
           "checked_graph", "DEFAULT_SUBSTEPS", "DEFAULT_FS"]

DEFAULT_FS = 10_000.0
#: Plant sub-steps per controller period; chosen by tests/test_sim_engine.py's
#: convergence test (the Bouc-Wen + current-limited amplifier loop changes by < 0.2 %
#: of its amplitude from 4 to 16 sub-steps).
DEFAULT_SUBSTEPS = 4


def _chain_output(plant: Plant, act_s):
    """Each actuator chain's output at rest (what the plant input starts at)."""
    out = np.zeros(len(plant.actuators))
    for i, ch in enumerate(plant.actuators):
        v = act_s[i, L.S_AMP_V] if ch.amplifier is not None else 0.0
        if ch.hysteresis is not None:
            v = ch.hysteresis.rest_output(v)
        if ch.creep is not None:
            v = ch.creep.static_gain * v
        out[i] = v
    return out


def simulate(plant: Plant, controller: ControllerGraph | CompiledGraph, duration: float, *,
             disturbances=None, references=None, fs: float = DEFAULT_FS,
             substeps: int = DEFAULT_SUBSTEPS, delay: bool = False, seed: int = 0
             ) -> SimResult:
    """Simulate the closed loop for ``duration`` seconds.

    Parameters
    ----------
    plant : the continuous plant with its actuator chains, sensors and monitors.
    controller : a graph whose measurements are the plant's sensors (in order) and whose
        outputs are the actuator channels' DAC commands.
    disturbances : callable ``f(t) -> (len(t), n_dist)`` evaluated on the sub-step grid,
        or an array of that shape; ``None`` for none.
    references : callable ``r(t) -> (len(t), n_ref)`` on the controller grid, or an array.
    fs : controller sample rate [Hz]; ``substeps`` plant sub-steps per sample.
    delay : hold the DAC one extra sample (computation delay).
    seed : seed of the sensor noise.

    Raises
    ------
    SimulationDiverged : when a state stops being finite (an unstable loop), naming the
        time and the state.
    """
    fs = require_positive("fs", fs)
    duration = require_positive("duration", duration)
    if int(substeps) != substeps or substeps < 1:
        raise InputError(f"substeps must be a whole number >= 1 (the plant sub-step must "
                         f"divide the controller period), got {substeps!r}")
    substeps = int(substeps)
    graph = checked_graph(plant, controller, fs)
    big_t = 1.0 / fs
    n_act, n_sens = len(plant.actuators), len(plant.sensors)
    h = big_t / substeps
    n = int(round(duration * fs))
    t = np.arange(n) * big_t
    t_sub = np.arange(n * substeps) * h
    dist = _series("disturbances", disturbances, t_sub, plant.n_disturbances)
    refs = _series("references", references, t, graph.n_ref)

    ny_plant, y_labels = plant.system.noutputs, list(plant.system.output_labels)
    run = prepare_run(plant, h, n, seed)
    plant, sys, x = run.plant, run.plant.system, run.x
    cmat = np.ascontiguousarray(sys.C, dtype=float)
    dmat = np.ascontiguousarray(sys.D, dtype=float)
    act_p, act_s, stack0, sens_p, noise = run.act_p, run.act_s, run.stack0, run.sens_p, run.noise
    mon_p = plant.monitor_arrays()

    logs = L.LogArrays.empty(n, sys.noutputs, n_sens, n_act, graph.kinds.size,
                             len(plant.monitors))
    cstate = graph.initial_state()
    k_fail = run_loop(
        n, substeps, h, delay, L.PlantArrays(cmat, dmat, x),
        L.ChainArrays(act_p, act_s, stack0),
        L.SensorArrays(sens_p, np.ascontiguousarray(noise)), mon_p,
        recorded_drive(plant, h, substeps, dist, refs),
        L.GraphArrays(graph.n_bus, graph.arrays, cstate, graph.outputs),
        logs)
    if k_fail >= 0:
        names = list(sys.state_labels)
        bad = int(np.argmax(~(np.abs(x) < 1e30)))
        raise SimulationDiverged(
            f"the simulation diverged at t = {k_fail * big_t:.6g} s: state {names[bad]!r} "
            f"reached {x[bad]:.3g} (is the loop unstable?)")
    flags = limit_flags(t, plant, graph, logs.act_flags, logs.ctrl_flags, logs.mon_flags)
    return SimResult(t, logs.y[:, :ny_plant], y_labels, logs.meas, logs.dac, logs.amp,
                     logs.stack, refs, flags.events(), big_t, flags)


def checked_graph(plant: Plant, controller, fs: float) -> CompiledGraph:
    """The controller compiled, checked against the plant (one measurement per sensor,
    one output per actuator) and the sample rate ``fs`` [Hz]."""
    graph = controller.compile() if isinstance(controller, ControllerGraph) else controller
    if not math.isclose(graph.dt, 1.0 / fs, rel_tol=1e-9):
        raise InputError(f"controller period {graph.dt} s does not match fs = {fs} Hz")
    n_act, n_sens = len(plant.actuators), len(plant.sensors)
    if graph.n_meas != n_sens:
        raise InputError(f"controller takes {graph.n_meas} measurements, plant has "
                         f"{n_sens} sensors")
    if graph.outputs.size != n_act:
        raise InputError(f"controller drives {graph.outputs.size} outputs, plant has "
                         f"{n_act} actuators")
    return graph


@dataclass
class PreparedRun:
    """What a compiled loop starts from: the plant with its sensor band limits as states,
    the actuator chains' rows for sub-step ``h``, their rest output, the state at rest,
    the sensor rows and the seeded noise per sample."""

    plant: Plant
    act_p: np.ndarray
    act_s: np.ndarray
    stack0: np.ndarray
    x: np.ndarray
    sens_p: np.ndarray
    noise: np.ndarray


def prepare_run(plant: Plant, h: float, n: int, seed: int, commands0=None) -> PreparedRun:
    """The arrays of a run of ``n`` controller samples with plant sub-step ``h``.

    Parameters
    ----------
    plant : the plant as given (band-limited sensors not yet states).
    h : plant sub-step [s].
    n : controller samples.
    seed : seed of the sensor noise.
    commands0 : the DAC commands (one per chain) the run starts at rest on; default: the
        amplifiers' offsets.

    Returns
    -------
    PreparedRun
    """
    plant = plant.with_sensor_states()
    sys = plant.system
    act_p, act_s = plant.actuator_arrays(h, commands0)
    stack0 = _chain_output(plant, act_s)
    x = plant.x0.copy()
    if not np.any(x):
        # at rest under the actuators' initial output (an amplifier offset); the
        # disturbances start acting at t = 0
        u0 = np.concatenate([stack0, np.zeros(plant.n_disturbances)])
        try:
            x = -np.linalg.solve(sys.A, sys.B @ u0) if np.any(u0) else x
        except np.linalg.LinAlgError:
            pass
    sens_p = plant.sensor_arrays()
    n_sens = len(plant.sensors)
    if np.any(sens_p[:, L.SENS_NOISE] > 0):
        noise = (np.random.default_rng(seed).standard_normal((n, n_sens))
                 * sens_p[:, L.SENS_NOISE])
    else:
        noise = np.zeros((n, n_sens))
    return PreparedRun(plant, act_p, act_s, stack0, np.ascontiguousarray(x, dtype=float),
                       sens_p, np.ascontiguousarray(noise))


def limit_flags(t, plant: Plant, graph: CompiledGraph, act_flags, ctrl_flags,
                mon_flags) -> LimitFlags:
    """The loop's limit flags per sample, named: amplifier range and current, DAC
    saturation, controller saturation, monitored limits."""
    act_names = [ch.name or f"actuator{i}" for i, ch in enumerate(plant.actuators)]
    return LimitFlags(t, (
        (act_flags, act_names, {ACT_FLAG_RANGE: "amplifier_output_range",
                                ACT_FLAG_CURRENT: "amplifier_current_limit",
                                ACT_FLAG_DAC: "dac_saturation"}),
        (ctrl_flags, list(graph.names), {FLAG_SATURATED: "controller_saturation"}),
        (mon_flags, [m.name for m in plant.monitors], {1: "limit_exceeded"})))


def limit_events(t, plant: Plant, graph: CompiledGraph, act_flags, ctrl_flags, mon_flags):
    """The limit events of a run from the loop's flags per sample (:func:`limit_flags`)."""
    return limit_flags(t, plant, graph, act_flags, ctrl_flags, mon_flags).events()


def _series(name, source, grid, width):
    if width == 0:
        return np.zeros((grid.size, 0))
    if source is None:
        return np.zeros((grid.size, width))
    arr = source(grid) if callable(source) else source
    arr = np.asarray(arr, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.shape != (grid.size, width):
        raise InputError(f"{name} must have shape ({grid.size}, {width}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} contain non-finite values")
    return np.ascontiguousarray(arr)


def simulate_batch(jobs, *, workers: int | None = None) -> list[SimResult]:
    """Run many ``simulate`` calls (dicts of its arguments) on parallel threads.

    The compiled loop releases the GIL, so threads use every core without copying data.
    """
    jobs = list(jobs)
    workers = workers or min(len(jobs), os.cpu_count() or 1)

    def one(job):
        job = dict(job)
        return simulate(job.pop("plant"), job.pop("controller"), job.pop("duration"), **job)

    if workers <= 1:
        return [one(j) for j in jobs]
    with ThreadPoolExecutor(max_workers=workers) as ex:
        return list(ex.map(one, jobs))
