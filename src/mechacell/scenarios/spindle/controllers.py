"""The spindle controllers as sampled graphs (measurements ``[aa, a1]``, one DAC output).

Every loop works about mid-stroke: the command's bias puts the stack at half its
voltage range, and the controller's own limits keep the DAC within the range used
(0..150 V at the stack), so limit hits show up as controller-saturation events.

The active resonator's mass term ``-h x_a''`` is not sampled: fed through one sample of
delay, a force that is ``h/Ma`` (6.8 at 500 Hz) times the inertia it measures diverges
(``tests/test_spindle_campaign.py`` shows it). It is realised as a continuous path from
the accelerometer to the amplifier input (the plant's ``analog_acceleration_gain``), as
the thesis's continuous Simulink model has it; the distributed delay, the part that
needs memory, runs at 10 kHz.
"""

from __future__ import annotations

import numpy as np

from ...control.ara import ActiveResonator
from ...control.blocks import FIR, PID, Linear, LTIBlock, PIDParams
from ...control.filters import filtered_double_integrator
from ...control.graph import ControllerGraph
from ...devices.spindle import SpindleAxis
from .design import CascadeDesign, PDDesign, observer_system

__all__ = ["ara_controller", "cascade_graph", "pd_graph", "held_graph", "biased_feedback",
           "N_MEASUREMENTS"]

N_MEASUREMENTS = 2   # [aa, a1]


def _dac(axis: SpindleAxis):
    """(gain, bias, lo, hi) of the DAC command for the used stack-voltage range."""
    k = axis.amplifier.gain
    return k, axis.mid_voltage / k, axis.voltage_min / k, axis.voltage_max / k


def biased_feedback(g: ControllerGraph, measured, params: PIDParams, bias: float,
                    name: str = "feedback"):
    """``bias + PID(0 - measured)``: a feedback about an operating point (mid-stroke),
    its limits (``params.u_min/u_max``, relative to the bias) flagged when hit."""
    zero = g.add(Linear(np.zeros((1, 1))), measured, name=f"{name}_setpoint")
    dev = g.add(PID(params), zero, measured, name=name)
    return g.add(Linear(np.eye(1), bias=[bias]), dev, name=f"{name}_bias")


def held_graph(axis: SpindleAxis, dt: float, command: float | None = None
               ) -> ControllerGraph:
    """A constant DAC command (mid-stroke by default): the passive configuration."""
    _, bias, _, _ = _dac(axis)
    g = ControllerGraph(N_MEASUREMENTS, dt=dt)
    u = g.add(Linear(np.zeros((1, 1)), bias=[bias if command is None else command]),
              g.measurement(0), name="hold")
    g.set_outputs([u])
    return g


def ara_controller(axis: SpindleAxis, tuned_hz: float, dt: float):
    """``(graph, analog_gain)``: the distributed delay on the mass's accelerometer and
    the analog ``-h/Tem`` path [V per m/s²] for the plant.

    The resonator cancels all of the absorber's damping: the mechanical ``ca`` and the
    ``R0 Tem²`` the amplifier's output resistance adds (eq. 51); with ``ca`` alone
    (eq. 50 as printed) the 500 Hz test contains 40 % instead of 53 %.

    The delay's window allows for the DAC's hold (half a sample), so the sampled loop has
    the thesis's continuous delay at the tuned frequency: without that the 1300 Hz test
    (the window only 3.85 samples long) amplifies instead of containing.
    """
    ara = ActiveResonator(axis.absorber_mass, axis.ca + axis.ca_electrical, axis.ka,
                          tuned_hz)
    k, bias, lo, hi = _dac(axis)
    g = ControllerGraph(N_MEASUREMENTS, dt=dt)
    force = g.add(FIR(ara.weights(dt, with_mass_term=False, hold=True)), g.measurement(0),
                  name="distributed_delay")
    u = g.add(Linear(np.array([[1.0 / (axis.tem * k)]]), bias=[bias]), force,
              name="force_to_dac")
    g.set_outputs([u])
    return g, -ara.h / axis.tem


def pd_graph(axis: SpindleAxis, design: PDDesign, dt: float) -> ControllerGraph:
    """Band-passed double integration of ``a1``, then the P/PD law, limited."""
    k, bias, lo, hi = _dac(axis)
    g = ControllerGraph(N_MEASUREMENTS, dt=dt)
    x1 = g.add(LTIBlock(design.controller() * (1.0 / k)), g.measurement(1),
               name="pd_law")
    # a unit P block for the limits and saturation flags: u = bias - (0 - x1)
    g.set_outputs([biased_feedback(g, x1, PIDParams(kp=-1.0, u_min=lo - bias,
                                                    u_max=hi - bias), bias, "limit")])
    return g


def cascade_graph(axis: SpindleAxis, design: CascadeDesign, dt: float) -> ControllerGraph:
    """Outer P on the double-integrated ``a1``; inner PI on the observed elongation,
    through its command filter; the observer is told the voltage commanded one sample
    earlier."""

    k, bias, lo, hi = _dac(axis)
    e_mid = axis.stroke / 2
    g = ControllerGraph(N_MEASUREMENTS, dt=dt)
    prev = g.previous()
    v_prev = g.add(Linear(np.array([[k]])), prev, name="stack_voltage")
    e_hat = g.add(LTIBlock(observer_system(axis, design.observer_pole_hz)), v_prev,
                  g.measurement(1), g.measurement(0), name="observer")
    x1 = g.add(LTIBlock(filtered_double_integrator(design.integrator_corner_hz)),
               g.measurement(1), name="double_integrator")
    e_ref = biased_feedback(g, x1, PIDParams(kp=-design.outer_kp, u_min=-e_mid,
                                             u_max=e_mid), e_mid, "outer_p")
    inner = design.inner
    u = g.add(PID(PIDParams(kp=inner.kp, ti=inner.ti, tt=inner.tt, u_min=lo, u_max=hi)),
              e_ref, e_hat, name="inner_pi")
    if inner.filter_hz:
        # a unit-gain first-order low-pass keeps a limited command within its limits
        u = g.add(LTIBlock(inner.command_filter()), u, name="command_filter")
    g.close(prev, u)
    g.set_outputs([u])
    return g
