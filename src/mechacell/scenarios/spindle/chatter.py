"""The spindle platform as the structure at the tool point, for the chatter methods.

The spindle platform carries the tool: each of its two axes (x, y; the prototype's axes
share one design) is the primary structure with the inertial device absent (the primary
alone), passive (the absorber mass on its flexures, the stack short-circuited), or
active under a designed controller (P, P/PD, cascade). An active axis is a
:class:`~mechacell.structures.SampledStructure`: the continuous
electromechanical plant with its accelerometer band limits, the controller sampled at
the campaign's rate, its command held. The limits (stroke, voltage, current) are left
out there: the lobes are the linear border. :func:`spindle_milling_loop` is the device's
whole nonlinear loop for the time-domain cut
(:mod:`mechacell.machining.device_milling`), limits, hysteresis and noise included.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import block_diag

from ...control.graph import parallel_graphs
from ...devices.spindle.model import INPUTS, OUTPUTS
from ...errors import InputError, require_positive
from ...machining.device_milling import DeviceLoop
from ...machining.gain import Role
from ...sim.plant import Sensor, parallel_plants
from ...structures import SampledStructure, StateSpaceStructure
from .controllers import ara_controller, held_graph

__all__ = ["spindle_structures", "spindle_milling_loop", "SPINDLE_CONTROLLERS"]

SPINDLE_CONTROLLERS = ("pd", "p", "cascade", "ara")


def _two_axes(a, b, c) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The same axis in x and in y, uncoupled."""
    return block_diag(a, a), block_diag(b, b), block_diag(c, c)


def _passive(axis, configuration: str, name: str) -> StateSpaceStructure:
    ss = axis.statespace(configuration)
    a = np.asarray(ss.A)
    b = np.asarray(ss.B)[:, [INPUTS.index("f_ext")]]
    c = np.asarray(ss.C)[[OUTPUTS.index("x1")]]
    return StateSpaceStructure(*_two_axes(a, b, c), name=name)


def ara_loop(camp, tuned_hz: float):
    """The active resonator as the linear analyses see it: its distributed delay on the
    mass's acceleration as a discrete state space to the stack voltage (the graph's FIR,
    then ``1/(Tem k)`` to the DAC and the amplifier's ``k``), and the analog mass-term
    gain the plant carries."""

    ax = camp.axis_for("ara")
    graph, analog = ara_controller(ax, tuned_hz, camp.dt)
    fir = graph.compile().blocks[0]
    return fir.statespace(camp.dt) * (1.0 / ax.tem), ("aa",), analog


def _active(camp, controller: str, tuned_hz: float | None = None) -> SampledStructure:
    import control


    ax = camp.axis_for(controller)
    analog = 0.0
    if controller == "ara":
        k, measured, analog = ara_loop(camp, tuned_hz)
    else:
        k, measured = camp.loop_controller(controller)
    sensors = [Sensor(OUTPUTS.index(m), bandwidth_hz=ax.accel_bandwidth_hz, name=m)
               for m in measured]
    plant = ax.plant("active", hysteresis=False, creep=False, sensors=sensors,
                     analog_acceleration_gain=analog).with_sensor_states()
    sys = control.ss(plant.system)
    a = np.asarray(sys.A)
    b_u = np.asarray(sys.B)[:, [INPUTS.index("v")]]
    b_f = np.asarray(sys.B)[:, [INPUTS.index("f_ext")]]
    c_r = np.asarray(sys.C)[[OUTPUTS.index("x1")]]
    c_y = np.asarray(sys.C)[[sn.output for sn in plant.sensors]]
    if np.any(np.asarray(sys.D)[[sn.output for sn in plant.sensors]][:, [INPUTS.index("v")]]):
        raise InputError("the measurement reads the command directly; not a sampled loop")
    ak, bk, ck, dk = (np.asarray(x) for x in (k.A, k.B, k.C, k.D))
    a2, bf2, cr2 = _two_axes(a, b_f, c_r)
    bu2 = block_diag(b_u, b_u)
    cy2 = block_diag(c_y, c_y)
    ctrl2 = (block_diag(ak, ak), block_diag(bk, bk), block_diag(ck, ck), block_diag(dk, dk))
    name = controller if controller != "ara" else f"ara {tuned_hz:g} Hz"
    return SampledStructure(a2, bf2, bu2, cr2, cy2, ctrl2, camp.dt,
                            name=f"spindle platform, active ({name})")


def ara_tuning(campaign, tuned_hz: float | None) -> float:
    """The active resonator's frequency [Hz]: ``tuned_hz``, or the primary's first
    mode (the one the absorber was sized for)."""

    if tuned_hz is None:
        return float(campaign.axis.statespace("primary").poles().imag.max() / (2 * np.pi))
    return require_positive("tuned_hz", tuned_hz)


def spindle_structures(controllers, campaign, tuned_hz: float | None = None,
                       delay: bool = False) -> dict:
    """``{"absent": ..., "passive": ..., "active (pd)": ...}``: the spindle platform's
    primary structure at the tool point in each configuration; the active resonator
    (``"ara"``) tuned to ``tuned_hz`` (default :func:`ara_tuning`'s); with ``delay`` the
    active loops apply their command one sample late (a computation taking the whole
    period)."""
    out = {"absent": _passive(campaign.axis, "primary", "spindle primary, device absent"),
           "passive": _passive(campaign.axis, "passive", "spindle platform, passive")}
    for c in controllers:
        if c not in SPINDLE_CONTROLLERS:
            raise InputError(f"controller must be one of {', '.join(SPINDLE_CONTROLLERS)}"
                             f", got {c!r}", parameter="controller")
        loop = _active(campaign, c, ara_tuning(campaign, tuned_hz) if c == "ara" else None)
        out[Role.ACTIVE.named(c)] = loop.with_delay(1) if delay else loop
    return out




def spindle_milling_loop(campaign, configuration: str = "active", controller: str = "pd",
                         *, hysteresis: bool = True, creep: bool = True,
                         current_limit: bool = False, accel_noise: float | None = None,
                         tuned_hz: float | None = None, delay: bool = False):
    """The spindle platform's two axes as one sampled loop for a cut
    (:class:`~mechacell.machining.device_milling.DeviceLoop`), with the device's whole
    chain: ``configuration`` ``absent`` (the primary alone), ``passive`` (the stack held
    at mid-stroke) or ``active`` under ``controller`` (``pd``, ``p``, ``cascade``: the
    campaign's designs, their limits included; ``ara``, the active resonator tuned to
    ``tuned_hz``, default :func:`ara_tuning`'s, on linear stacks as the thesis runs it).

    ``hysteresis``, ``creep`` and ``current_limit`` are the actuator chain's. Without
    the current limit the amplifier is the thesis's §4.2 one (its range, R0 in the
    stage, no slew); with it, the same with the current through R0 clipped at its peak
    (:meth:`~mechacell.devices.spindle.SpindleAxis.plant`); ``accel_noise`` [m/s² rms]
    overrides the device file's accelerometer noise; ``delay`` sends the command one
    sample late (a computation taking the whole period). The x and y axes share one design,
    each with its own stack, amplifier, sensors and controller."""

    if configuration == "active":
        if controller not in SPINDLE_CONTROLLERS:
            raise InputError(f"controller must be one of {', '.join(SPINDLE_CONTROLLERS)}"
                             f", got {controller!r}", parameter="controller")
        ax = campaign.axis_for(controller)
        tuned = ara_tuning(campaign, tuned_hz) if controller == "ara" else None
        graph, analog, hysteresis, creep = campaign.active_loop(
            controller, tuned, hysteresis=hysteresis, creep=creep)
        name = f"spindle platform, active ({controller}" + (
            f" {tuned:g} Hz)" if tuned else ")")
        plant = ax.plant("active", hysteresis=hysteresis, creep=creep,
                         current_limit=current_limit, accel_noise=accel_noise,
                         analog_acceleration_gain=analog)
    elif configuration in ("absent", "passive"):
        ax = campaign.axis
        graph = held_graph(ax, campaign.dt)
        plant = ax.plant("primary" if configuration == "absent" else "passive",
                         hysteresis=False, creep=False, accel_noise=accel_noise)
        name = ("spindle primary, device absent" if configuration == "absent"
                else "spindle platform, passive")
    else:
        raise InputError(f"configuration must be absent, passive or active, got "
                         f"{configuration!r}")
    both = parallel_plants([plant, plant], ["x_", "y_"])
    n_in = len(INPUTS) - 1            # each axis's disturbances: all inputs but the stack
    f_ext = INPUTS.index("f_ext") - 1
    ny = len(plant.system.output_labels)
    x1 = OUTPUTS.index("x1")
    return DeviceLoop.at(both, parallel_graphs([graph, graph], ["x_", "y_"]),
                         (f_ext, n_in + f_ext), (x1, ny + x1), fs=1.0 / campaign.dt, name=name,
                         delay=delay)
