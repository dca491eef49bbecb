"""Wall time of the spindle platform's whole simulated campaign (§4.2).

Every test of every controller (ARA 1-3, cascade 1-6, P/PD 1-6 with hysteresis, P 1-6),
each as three 1 s runs at 10 kHz with 4 plant sub-steps: the primary alone, the device
passive and the device active (Bouc-Wen stack with creep, 16-bit DAC, noisy
accelerometers). The controller designs are timed apart. Prints the multiple of real
time. Run: ``python benchmarks/spindle_campaign.py``.
"""

from __future__ import annotations

import time

from mechacell.scenarios.spindle.campaign import SpindleCampaign


def main():
    camp = SpindleCampaign()
    t0 = time.perf_counter()
    for c in ("cascade", "pd", "p"):
        camp.design(c)
    t_design = time.perf_counter() - t0
    camp.run("pd", 1)  # compile the kernels
    t0 = time.perf_counter()
    results = camp.run_all()
    wall = time.perf_counter() - t0
    simulated = 3 * len(results) * camp.spec.protocol.duration_s
    print(f"controller designs (cascade, P/PD, P): {t_design:.1f} s")
    print(f"campaign: {len(results)} tests x 3 configurations, {simulated:.0f} s simulated "
          f"in {wall:.2f} s = {simulated / wall:.0f}x real time (one thread)")


if __name__ == "__main__":
    main()
