"""The AWH's PID set as exported C: the graph, its ports and realistic test vectors.

The vectors are the first samples of a closed-loop run of the campaign's protocol
compressed into the vectors' length: positioning to mid-stroke with the tracking set from
rest, the switch to the rejection set at 40 % of the run, and a disturbance test's
cutting forces ramping in from 50 % (the thesis's own order, §5.3). The gains and the
plant are the campaign's.
"""

from __future__ import annotations

import numpy as np

from ...codegen import Port, TestVectors, closed_loop_vectors
from ...errors import require_int
from ...sim.disturbances import RampIn
from ...sim.engine import DEFAULT_SUBSTEPS
from .campaign import AWHCampaign

__all__ = ["export_graph", "DEFAULT_VECTOR_SAMPLES"]

DEFAULT_VECTOR_SAMPLES = 4000


def export_graph(camp: AWHCampaign, samples: int = DEFAULT_VECTOR_SAMPLES, test_id: int = 1
                 ) -> tuple[object, TestVectors, dict]:
    """``(graph, vectors, ports)`` of the AWH's three PIDs with their switching.

    Parameters
    ----------
    camp : the campaign (device, tuning, protocol).
    samples : length of the vectors (controller samples).
    test_id : the disturbance test whose forces drive the run.
    """
    n = require_int("samples", samples, low=100, high=2_000_000)
    fs = camp.spec.fs_hz
    span = n / fs
    switch = (0.4 * span,)
    graph = camp.controller(switch)
    p = camp.spec.protocol
    env = RampIn(0.5 * span, min(p.disturbance_rise_s, 0.2 * span), np.inf)
    t_sub = np.arange(n * DEFAULT_SUBSTEPS) / (fs * DEFAULT_SUBSTEPS)
    dist = camp.disturbance(camp.spec.get_test(test_id), env)(t_sub)
    mid = np.array([p.mid_stroke_um * 1e-6, 0.0, 0.0])
    plant = camp.awh.plant(hysteresis=camp.hysteresis, creep=camp.creep)
    vectors = closed_loop_vectors(plant, graph, n, switch_times=switch, disturbances=dist,
                                  references=camp.references([(0.0, mid)]))
    names = [ch.name for ch in plant.actuators]
    ports = {"measurements": [Port(f"{s.name}", "m") for s in plant.sensors],
             "references": [Port(f"z_{a[-1]}_setpoint", "m") for a in names],
             "outputs": [Port(f"{a}_dac", "V, amplifier input") for a in names]}
    return graph, vectors, ports
