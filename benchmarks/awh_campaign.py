"""Wall time of the workpiece holder's whole simulated campaign, and a peer comparison.

1. The campaign as ``mechacell awh table`` runs it: tests 1–10, each a 5 s closed loop
   and a 5 s open loop (linear: the stacks are held), plus the three step tests; full
   nonlinear model (three Bouc-Wen stacks with creep, slew-limited amplifiers, 16-bit
   DACs, eddy sensors), PIDs at 10 kHz, 4 plant sub-steps per sample; one thread.
   Prints the multiple of real time (goal >= 100x), best of three runs and the slowest.
2. The positioning loop (tracking PIDs), linear (no hysteresis, no creep, no DAC), one
   plant sub-step, against python-control: the ZOH-discretised plant and the three PIDs joined with
   ``interconnect`` and run by ``input_output_response`` for 0.2 s; both outputs compared.

Run: ``python benchmarks/awh_campaign.py``.
"""

from __future__ import annotations

import time

import control
import numpy as np

from mechacell.scenarios.awh.campaign import AWHCampaign
from mechacell.sim.engine import simulate

PEER_S = 0.2
#: the campaign is timed this many times; the best is the code's speed, the spread is
#: the machine's (a shared VM's timings drift by tens of percent)
REPEATS = 3


def campaign_time():
    camp = AWHCampaign()
    t0 = time.perf_counter()
    _ = camp.tuning
    t_tune = time.perf_counter() - t0
    camp.run_step("z")  # compile the kernels
    walls = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        tests = camp.run_all()
        steps = [camp.run_step(ax) for ax in ("z", "theta_x", "theta_y")]
        walls.append(time.perf_counter() - t0)
    sim = 2 * sum(camp.spec.protocol.duration_s for _ in tests) + 3 * camp.spec.steps.duration_s
    return t_tune, sorted(walls), sim, len(tests), len(steps)


def peer_comparison():
    camp = AWHCampaign(hysteresis=False, creep=False)
    from dataclasses import replace

    plant = camp.awh.plant(hysteresis=False, creep=False)
    plant.actuators = [replace(ch, dac=None, amplifier=None, c_load=None)
                       for ch in plant.actuators]
    plant.sensors = [replace(s, bandwidth_hz=None) for s in plant.sensors]
    h = 1.0 / camp.spec.fs_hz
    gain = camp.awh.amplifier.gain
    ref = np.array([20e-6, 20e-6, 20e-6])
    n = int(PEER_S / h)
    t = np.arange(n) * h
    dist = np.column_stack([3e3 * np.sin(2 * np.pi * 500 * t)] * 3)
    pid = camp.tuning.tracking
    # mechacell: amplifier gain folded into the plant input for a like-for-like loop
    sys = plant.system
    b = sys.B.copy()
    b[:, :3] *= gain
    plant.system = control.ss(sys.A, b, sys.C, sys.D)
    from mechacell.control.blocks import PID
    from mechacell.control.graph import ControllerGraph

    g = ControllerGraph(3, 3, h)
    g.set_outputs([g.add(PID(replace(pid, u_min=-np.inf, u_max=np.inf)), g.reference(i),
                         g.measurement(i)) for i in range(3)])
    simulate(plant, g, 0.01, substeps=1, references=np.tile(ref, (100, 1)))
    t0 = time.perf_counter()
    res = simulate(plant, g, PEER_S, substeps=1, references=np.tile(ref, (n, 1)),
                   disturbances=dist)
    w_m = time.perf_counter() - t0
    y_m = res.outputs[:, :3]

    pd = control.sample_system(plant.system, h, "zoh")
    num, den = pid.polynomials(h)
    c = control.ss(control.tf(num, den, h))
    cmimo = control.append(c, c, c)
    loop = control.interconnect(
        [control.ss(pd.A, pd.B, pd.C[:3], pd.D[:3], h, name="plant",
                    inputs=[f"u{i}" for i in range(3)] + [f"f{i}" for i in range(3)],
                    outputs=[f"y{i}" for i in range(3)]),
         control.ss(cmimo.A, cmimo.B, cmimo.C, cmimo.D, h, name="pid",
                    inputs=[f"e{i}" for i in range(3)], outputs=[f"v{i}" for i in range(3)]),
         control.summing_junction(inputs=["r", "-y"], output="e", dimension=3, name="sum",
                                  dt=h)],
        connections=[[f"plant.u{i}", f"pid.v{i}"] for i in range(3)]
        + [[f"sum.y[{i}]", f"plant.y{i}"] for i in range(3)]
        + [[f"pid.e{i}", f"sum.e[{i}]"] for i in range(3)],
        inplist=[f"sum.r[{i}]" for i in range(3)] + [f"plant.f{i}" for i in range(3)],
        outlist=[f"plant.y{i}" for i in range(3)])
    u = np.vstack([np.tile(ref[:, None], (1, n)), dist.T])
    t0 = time.perf_counter()
    resp = control.input_output_response(loop, t, u)
    w_p = time.perf_counter() - t0
    diff = np.max(np.abs(resp.outputs.T[n // 2:] - y_m[n // 2:])) / np.ptp(y_m[n // 2:, 0])
    return w_m, w_p, diff


def main():
    t_tune, walls, sim, n_tests, n_steps = campaign_time()
    print(f"AWH campaign: {n_tests} disturbance tests (CL + OL) and {n_steps} steps, "
          f"{sim:g} s simulated, full nonlinear model, 10 kHz")
    print(f"  tuning (both PID sets): {t_tune:.2f} s")
    best = walls[0]
    print(f"  simulations: {best:.2f} s wall (best of {len(walls)}; all: "
          f"{', '.join(f'{w:.2f}' for w in walls)} s), {sim / best:.0f}x real time "
          f"(goal >= 100x: {'met' if sim / best >= 100 else 'NOT met'}; slowest run "
          f"{sim / walls[-1]:.0f}x)")
    w_m, w_p, diff = peer_comparison()
    print(f"Linear closed loop, {PEER_S:g} s at 10 kHz, three PIDs")
    print(f"  mechacell simulate:                        {w_m * 1e3:8.2f} ms")
    print(f"  python-control input_output_response:      {w_p * 1e3:8.2f} ms")
    print(f"  ratio {w_p / w_m:.0f}x; outputs agree to {diff:.1e} of the swing")


if __name__ == "__main__":
    main()
