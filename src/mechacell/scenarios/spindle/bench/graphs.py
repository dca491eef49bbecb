"""Controller graphs of the bench twins: the thesis's P and PD on the dSPACE loop."""

from __future__ import annotations

from ....control.blocks import PIDParams
from ....control.graph import ControllerGraph
from ....devices.spindle.bench import BenchAxis
from ....errors import InputError
from ....sim.engine import DEFAULT_FS
from ..controllers import biased_feedback

#: derivative filter of the thesis's PD (not given; chosen)
PD_FILTER_N = 10.0


def bench_graph(twin: BenchAxis, controller: str, dt: float = 1.0 / DEFAULT_FS):
    """The thesis's P or PD on the eddy sensor's voltage, around mid-stroke."""
    if controller not in twin.gains:
        raise InputError(f"the {twin.bench}-frequency bench's {twin.axis_name} axis has "
                         f"controllers {', '.join(twin.gains)}, not {controller!r}")
    kp, kd = twin.gains[controller]
    # the gains act on sensor volts; the controller reads metres (the sensor's units)
    kp, kd = kp * twin.sensor_gain, kd * twin.sensor_gain
    ax = twin.axis
    k = ax.amplifier.gain
    bias, lo, hi = ax.mid_voltage / k, ax.voltage_min / k, ax.voltage_max / k
    g = ControllerGraph(1, dt=dt)
    # u = bias - kp (0 - y) - kd d(0 - y)/dt: stretching the stack with the structure's
    # displacement (the platform acts as a larger mass)
    par = PIDParams(kp=-kp, td=kd / kp if kd else 0.0, n=PD_FILTER_N, c=0.0,
                    u_min=lo - bias, u_max=hi - bias)
    g.set_outputs([biased_feedback(g, g.measurement(0), par, bias)])
    return g


