"""Tune the workpiece holder's PIDs for a different radius and check containment.

    python examples/awh_radius.py [--radius-mm 40]

Builds the thesis's holder with its three stacks on a smaller circle, retunes both PID
sets by the campaign's rules (nothing hand-set), reports the new modes and workspace and
runs disturbance test 5 (1 kHz tilt pattern) against the 54 mm prototype.
"""

import argparse

from mechacell.devices.awh import AWH
from mechacell.scenarios.awh.campaign import AWHCampaign


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--radius-mm", type=float, default=40.0)
    ap.add_argument("--test", type=int, default=5)
    args = ap.parse_args()
    proto = AWH.from_file("awh")
    small = proto.scaled(radius=args.radius_mm * 1e-3)
    for name, dev in (("prototype", proto), (f"R = {args.radius_mm:g} mm", small)):
        ws = dev.workspace
        camp = AWHCampaign(dev)
        res = camp.run_test(args.test).as_dict()
        comp = res["components"][0]["dof"]["theta_x_urad"]
        print(f"{name}: modes {', '.join(f'{f:.0f}' for f in dev.natural_frequencies_hz())} "
              f"Hz; theta_x range +-{ws.half_ranges[1] * 1e6:.0f} urad; test {args.test}: "
              f"theta_x {comp['ol']:.1f} -> {comp['cl']:.1f} urad "
              f"({comp['containment_pct']:.1f} % contained)")


if __name__ == "__main__":
    main()
