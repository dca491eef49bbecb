"""Make ``lobe_reference.json``: converged borders from the independent semi-discretization
(``tests/sd_reference.py``) for the lobe tests.

Cases: the outside check's three asymmetric cuts (issue: under-resolved higher mode, an
unstable island below the border, an island missed at 40-80 steps) and 50 random small
structures (seed 37: 1-4 modes along x, y or oblique, 400-2000 Hz, ζ 0.01-0.05,
k 5e6-5e7 N/m; 2-4 teeth; up, down or slot; one speed in 3000-20000 rpm). Run
``python tests/data/make_lobe_reference.py [WORKERS]`` (about 15 minutes on two cores).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import sd_reference  # noqa: E402

ASYM = [[1.0, 0.0, 700.0, 0.03, 8e6], [1.0, 0.0, 1300.0, 0.02, 1.2e7],
        [0.0, 1.0, 900.0, 0.02, 1e7]]
KT, KN = 6e8, 2e8


def cases():
    out = [
        {"name": "higher mode under-resolved", "modes": ASYM, "teeth": 4, "immersion": 0.5,
         "milling": "up", "rpm": 8875.0},
        {"name": "island below the border", "modes": ASYM, "teeth": 3, "immersion": 0.25,
         "milling": "down", "rpm": 6865.0},
        {"name": "narrow island", "modes": ASYM, "teeth": 2, "immersion": 0.5,
         "milling": "up", "rpm": 9250.0},
    ]
    rng = np.random.default_rng(37)
    for i in range(50):
        modes = []
        for _ in range(int(rng.integers(1, 5))):
            kind = rng.choice(["x", "y", "xy"])
            ang = {"x": 0.0, "y": math.pi / 2}.get(kind, float(rng.uniform(0, math.pi)))
            modes.append([round(math.cos(ang), 6), round(math.sin(ang), 6),
                          round(float(rng.uniform(400, 2000)), 1),
                          round(float(rng.uniform(0.01, 0.05)), 4),
                          float(f"{rng.uniform(5e6, 5e7):.3g}")])
        style = rng.choice(["up", "down", "slot"])
        out.append({"name": f"random {i}", "modes": modes,
                    "teeth": int(rng.integers(2, 5)),
                    "immersion": 1.0 if style == "slot"
                    else round(float(rng.uniform(0.05, 0.6)), 3),
                    "milling": "down" if style == "slot" else str(style),
                    "rpm": round(float(rng.uniform(3000, 20000)), 0)})
    return out


def solve(c):
    depth, err, levels = sd_reference.border(
        c["modes"], c["rpm"], c["teeth"], KT, KN, c["immersion"], c["milling"])
    return c | {"kt": KT, "kn": KN, "depth_m": depth if math.isfinite(depth) else None,
                "error_m": err, "levels_m": [float(x) for x in levels]}


def main():
    from multiprocessing import Pool

    path = Path(__file__).with_name("lobe_reference.json")
    done = json.loads(path.read_text()) if path.exists() else {}
    todo = [c for c in cases() if c["name"] not in done]
    with Pool(int(sys.argv[1]) if len(sys.argv) > 1 else 1) as pool:
        for c in pool.imap_unordered(solve, todo):
            done[c["name"]] = c
            path.write_text(json.dumps(done, indent=1))
            print(c["name"], c["depth_m"], c["error_m"], flush=True)


if __name__ == "__main__":
    main()
