"""Closed-loop simulation speed: mechacell's engine against python-control.

The loop (the same in both): a two-mass plant (primary structure and inertial absorber)
driven through a current-limited amplifier and a Bouc-Wen PEA, a PID at 10 kHz on the
primary displacement, a 150 Hz disturbance force on the primary, 2 s simulated.

python-control runs it the way its documentation recommends for sampled-data loops:
every block discretised at the controller period (plant by ZOH) and joined with
``interconnect``, then ``input_output_response``. Its nonlinear blocks call mechacell's
own compiled amplifier and Bouc-Wen steps, so its time is a lower bound. mechacell runs
with one plant sub-step for the comparison (the same discretisation) and again with its
default sub-steps. Run: ``python benchmarks/sim_speed.py``.
"""

from __future__ import annotations

import time

import control
import numpy as np

from mechacell.control import PID, ControllerGraph, PIDParams
from mechacell.piezo.amplifier import Amplifier
from mechacell.piezo.amplifier_kernel import amp_step
from mechacell.piezo.boucwen_kernel import bw_step
from mechacell.piezo.hysteresis import BoucWen
from mechacell.sim import DEFAULT_SUBSTEPS, ActuatorChannel, Plant, Sensor, simulate

FS, DURATION, F_DIST, A_DIST = 10_000.0, 2.0, 150.0, 150.0
H = 1 / FS
M1, C1, K1 = 5.0, 300.0, 20e6
MA, CA, KA = 1.109, 60.0, 85.72e6
TEM, CP = 13.33, 14.4e-6
AMP = Amplifier(gain=7.5, offset=75.0, v_min=-30.0, v_max=150.0, peak_current=0.06,
                output_resistance=4.42)
BW = BoucWen(1.0, -0.2, 0.016, -0.0107, 1.0, delta=-2.67e-4, tau=1e-4)
PIDP = PIDParams(kp=-3e5, ti=5e-3, td=1e-4, n=10.0, u_min=-10.0, u_max=10.0)


def two_mass():
    # states x1, v1, xa, va; inputs: stack voltage (PEA force Tem v), disturbance force
    a = np.array([[0, 1, 0, 0],
                  [-(K1 + KA) / M1, -(C1 + CA) / M1, KA / M1, CA / M1],
                  [0, 0, 0, 1],
                  [KA / MA, CA / MA, -KA / MA, -CA / MA]])
    b = np.array([[0, 0], [-TEM / M1, 1 / M1], [0, 0], [TEM / MA, 0]])
    c = np.array([[1.0, 0, 0, 0], [-1.0, 0, 1.0, 0]])
    return control.ss(a, b, c, np.zeros((2, 2)), inputs=["v", "f"], outputs=["x1", "x_pea"],
                      states=["x1", "v1", "xa", "va"])


def disturbance(t):
    return A_DIST * np.sin(2 * np.pi * F_DIST * t)


def run_mechacell(substeps):
    plant = Plant(two_mass(), [ActuatorChannel(AMP, c_load=CP, hysteresis=BW, dac=None)],
                  [Sensor(0)])
    g = ControllerGraph(1, 1, H)
    g.set_outputs([g.add(PID(PIDP), g.reference(0), g.measurement(0))])
    simulate(plant, g, 0.01, substeps=substeps, disturbances=disturbance)  # compile
    t0 = time.perf_counter()
    res = simulate(plant, g, DURATION, substeps=substeps, disturbances=disturbance)
    return res.t, res.output("x1"), time.perf_counter() - t0


def run_python_control():
    pd = control.sample_system(two_mass(), H, "zoh")
    plant = control.ss(pd.A, pd.B, pd.C, pd.D, H, inputs=["v", "f"], outputs=["x1", "x_pea"])
    pa, pbw = AMP.param_vector(), BW.param_vector()

    def act_next(x, cmd):
        v_amp, _, _ = amp_step(pa, x[0], cmd, H, CP)
        s = np.array(x[1:4])
        v = bw_step(pbw, s, v_amp, H)
        return np.concatenate([[v_amp], s]), v

    act = control.nlsys(lambda t, x, u, p: act_next(x, u[0])[0],
                        lambda t, x, u, p: [act_next(x, u[0])[1]], dt=H, states=4,
                        inputs=["cmd"], outputs=["v"], name="actuator")
    kp, ti, td, nf = PIDP.kp, PIDP.ti, PIDP.td, PIDP.n
    ad = td / (td + nf * H)

    def pid_out(x, y):
        d = ad * x[1] - kp * nf * ad * (x[2] - (-y))
        v = kp * (0.0 - y) + x[0] + d
        return min(max(v, PIDP.u_min), PIDP.u_max), v, d

    def pid_update(t, x, u, p):
        u_sat, v, d = pid_out(x, u[0])
        i = x[0] + kp * H / ti * (0.0 - u[0]) + H / PIDP.tracking_time * (u_sat - v)
        return [i, d, -u[0]]

    pid = control.nlsys(pid_update, lambda t, x, u, p: [pid_out(x, u[0])[0]], dt=H, states=3,
                        inputs=["y"], outputs=["cmd"], name="pid")
    loop = control.interconnect(
        [control.ss(plant, name="plant"), act, pid],
        connections=[["actuator.cmd", "pid.cmd"], ["plant.v", "actuator.v"],
                     ["pid.y", "plant.x1"]],
        inplist=["plant.f"], outlist=["plant.x1", "plant.x_pea"])
    n = int(DURATION * FS)
    t = np.arange(n) * H
    # start at rest under the amplifier offset, as mechacell does
    x_plant0 = -np.linalg.solve(two_mass().A, two_mass().B @ [AMP.offset * BW.k1, 0.0])
    x0 = np.concatenate([x_plant0, [AMP.offset, AMP.offset, 0.0, AMP.offset], [0, 0, 0]])
    t0 = time.perf_counter()
    resp = control.input_output_response(loop, t, disturbance(t), X0=x0)
    return t, resp.outputs[0], time.perf_counter() - t0


def main():
    t_m, x_m, w_m1 = run_mechacell(1)
    _, x_md, w_md = run_mechacell(DEFAULT_SUBSTEPS)
    t_p, x_p, w_p = run_python_control()
    scale = np.ptp(x_m[t_m > 0.5])
    diff = np.max(np.abs(x_m - x_p)) / scale
    print(f"Closed loop: two-mass plant, Bouc-Wen PEA, current-limited amplifier, PID at "
          f"{FS:g} Hz, {DURATION:g} s simulated")
    print(f"  python-control interconnect + input_output_response: {w_p:8.3f} s "
          f"({w_p / (DURATION * FS) * 1e6:.1f} µs per step)")
    print(f"  mechacell, 1 sub-step (same discretisation):         {w_m1:8.4f} s   "
          f"ratio {w_p / w_m1:7.0f}x   max diff {diff:.1e} of the response range")
    print(f"  mechacell, {DEFAULT_SUBSTEPS} sub-steps (default):                   "
          f"{w_md:8.4f} s   ratio {w_p / w_md:7.0f}x   {DURATION / w_md:7.0f}x real time")
    print(f"  goals: >= 100x python-control ({'met' if w_p / w_md >= 100 else 'NOT met'}), "
          f">= 100x real time ({'met' if DURATION / w_md >= 100 else 'NOT met'})")


if __name__ == "__main__":
    main()
