"""The spindle platform's controllers as exported C: graph, ports and test vectors.

The vectors are the first samples of the campaign's active run of a test (the
disturbance ramping in from rest, then steady cutting), the controller's measurements
as its simulated sensors gave them. The campaign's device builds its two axes alike
(``data/devices/spindle.toml``), so ``x`` and ``y`` export the same law under their own
names.
"""

from __future__ import annotations

from ...codegen import Port, TestVectors, closed_loop_vectors
from ...devices.spindle.bench import BenchAxis
from ...errors import InputError, require_int
from ...sim.disturbances import Sines
from .bench.graphs import bench_graph
from .bench.runners import ramped_disturbance, substep_grid
from .bench.thesis import bench_tests
from .campaign import CONTROLLERS, SpindleCampaign

__all__ = ["export_graph", "bench_export_graph", "AXES", "DEFAULT_VECTOR_SAMPLES"]

AXES = ("x", "y")
DEFAULT_VECTOR_SAMPLES = 4000


def export_graph(camp: SpindleCampaign, controller: str, axis: str = "x",
                 samples: int = DEFAULT_VECTOR_SAMPLES, test_id: int = 1
                 ) -> tuple[object, TestVectors, dict]:
    """``(graph, vectors, ports)`` of one spindle controller on one axis.

    Parameters
    ----------
    camp : the campaign (device, designs, protocol).
    controller : one of ``ara``, ``cascade``, ``pd``, ``p``.
    axis : ``x`` or ``y`` (names only: both axes are built alike).
    samples : length of the vectors (controller samples).
    test_id : the test whose disturbance drives the run (ARA tests for ``ara``).
    """
    if controller not in CONTROLLERS:
        raise InputError(f"controller must be one of {', '.join(CONTROLLERS)}, got "
                         f"{controller!r}")
    if axis not in AXES:
        raise InputError(f"axis must be x or y, got {axis!r}")
    n = require_int("samples", samples, low=100, high=2_000_000)
    setup = camp.active_setup(controller, test_id)
    dist = camp.disturbance(setup.components)
    vectors = closed_loop_vectors(setup.plant, setup.graph, n, disturbances=dist)
    sensors = {"accel_aa": "moving-mass acceleration", "accel_a1": "primary acceleration"}
    ports = {"measurements": [Port(f"{s.name}_{axis}", f"m/s^2, {sensors.get(s.name, '')}")
                              for s in setup.plant.sensors],
             "references": [],
             "outputs": [Port(f"pea_{axis}_dac", f"V, amplifier input (x"
                                                 f"{setup.axis.amplifier.gain:g} at the stack)")]}
    if setup.analog_gain:
        ports["notes"] = [
            f"the resonator's mass term -h x_a'' is an analog path, not in this code: "
            f"{setup.analog_gain:.6g} V per m/s^2 from the {axis} moving-mass "
            "accelerometer summed into the amplifier input (the thesis's continuous "
            "model; sampled, it diverges)"]
    return setup.graph, vectors, ports


def bench_export_graph(bench: str, controller: str, axis: str = "x",
                       samples: int = DEFAULT_VECTOR_SAMPLES) -> tuple[object, TestVectors,
                                                                       dict]:
    """``(graph, vectors, ports)`` of a bench twin's P or PD (the thesis's dSPACE loop on
    the eddy sensor), its axes each with their own gains; the vectors from the bench's
    first thesis test (the disturbance ramping in from rest)."""

    if axis not in AXES:
        raise InputError(f"axis must be x or y, got {axis!r}")
    n = require_int("samples", samples, low=100, high=2_000_000)
    twin = BenchAxis.build(bench, axis)
    graph = bench_graph(twin, controller)
    comps = next(iter(bench_tests(bench, axis).values()))
    duration = n * graph.dt
    t = substep_grid(duration)
    force = Sines(tuple(c.freq_hz for c in comps),
                  tuple(twin.disturbance_gain * c.volts for c in comps))(t)
    plant = twin.plant()
    vectors = closed_loop_vectors(plant, graph, n,
                                  disturbances=ramped_disturbance(force, t, duration))
    ports = {"measurements": [Port(f"eddy_{axis}", "m, structure displacement (the eddy "
                                                   f"sensor's {twin.sensor_gain:g} V/m "
                                                   "divided out)")],
             "references": [],
             "outputs": [Port(f"pea_{axis}_dac", f"V, amplifier input (x"
                                                 f"{twin.axis.amplifier.gain:g} at the stack)")]}
    return graph, vectors, ports
