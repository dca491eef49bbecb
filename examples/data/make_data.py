"""Regenerate the shipped example data (run from the repository root):

    python examples/data/make_data.py

- ``loop.csv``: a "recorded" loop of the PST 150/10/40 (t [s], v [V], x [µm]): the
  catalog's Bouc-Wen stack driven 0-150 V at 1 Hz for two cycles, sampled at 1 kHz, with
  0.02 µm of Gaussian sensor noise (seed 0). It stands in for a measurement, which the
  thesis does not publish.
- ``demo_arm_jog.csv``: joint-by-joint jogs of ``demo_arm.toml`` with a tracked point
  50 mm / 30 mm off the flange and 0.02 mm measurement noise (seed 0).
- ``tap_spindle.csv``: a "recorded" tap test at a tool point along x (t [s], hammer force
  [N], acceleration [m/s²]) of ``TAP_MODES`` below, 2048 Hz, three hits 1.5 s apart, the
  second a double hit, 0.3 % noise on the accelerometer (seed 0). It stands in for a
  measurement of one's own machine.
- ``tap_table.csv``: the same kind of record on a machine table where a workpiece holder
  would stand, along the cut's normal (``TABLE_MODES``; 4096 Hz, three hits, the second
  a double hit, 0.3 % noise, seed 1).
- ``tap_table_feet.csv``: a tap test of a fixture plate at the three feet A, B, C of a
  workpiece holder, hammer at A, an accelerometer at each foot (``FEET_MODES``: a
  bounce, a rocking about x and one about y; 2048 Hz, three hits, the second a double
  hit, 0.3 % noise, seed 2).
"""

from pathlib import Path

import numpy as np

from mechacell.piezo import load_actuator
from mechacell.robotics import load_robot
from mechacell.robotics.identify import synthetic_jog, write_jog

HERE = Path(__file__).parent

#: the tool point of ``tap_spindle.csv``: (frequency [Hz], damping ratio, modal mass [kg])
TAP_MODES = ((73.0, 0.03, 2.0), (410.0, 0.02, 0.5))


#: the table of ``tap_table.csv``: a fixture plate's modes (frequency [Hz], damping, mass)
TABLE_MODES = ((180.0, 0.04, 60.0), (520.0, 0.03, 25.0))


#: the plate of ``tap_table_feet.csv``: (frequency [Hz], damping, modal mass at A [kg],
#: motion at the feet A, B, C per unit motion at A)
FEET_MODES = ((180.0, 0.04, 60.0, (1.0, 0.9, 1.1)), (260.0, 0.03, 30.0, (1.0, -0.5, -0.5)),
              (330.0, 0.03, 40.0, (1.0, 2.0, -1.5)))


def feet_receptance(foot: int, modes=FEET_MODES):
    """The receptance from a force at A to the motion at foot ``foot`` (0, 1, 2)."""
    def h(f):
        w = 2 * np.pi * np.asarray(f, dtype=float)
        out = np.zeros(w.shape, complex)
        for fn, z, m, shape in modes:
            wn = 2 * np.pi * fn
            out += shape[foot] * shape[0] / (m * (wn**2 - w**2 + 2j * z * wn * w))
        return out
    return h


def tap_structure(modes=TAP_MODES, name="demo tool point"):
    from mechacell.structures import ModalStructure, Mode

    return ModalStructure(tuple(Mode((1.0, 0.0), f, z, m) for f, z, m in modes), name)


def main():
    pst = load_actuator("pst150")
    t = np.arange(0.0, 2.0, 1e-3)
    v = 75.0 - 75.0 * np.cos(2 * np.pi * t)
    x = pst.free_displacement(v, 1e-3) * 1e6
    x += np.random.default_rng(0).normal(0.0, 0.02, x.size)
    np.savetxt(HERE / "loop.csv", np.column_stack([t, v, x]), delimiter=",",
               header="t,v,x", comments="", fmt="%.6g")
    arm = load_robot(HERE / "demo_arm.toml")
    write_jog(HERE / "demo_arm_jog.csv", synthetic_jog(arm, tool=(0.05, 0.0, 0.03),
                                                         noise=2e-5, seed=0))
    from mechacell.modal import synthetic_tap_test

    st = tap_structure()
    tap = synthetic_tap_test(lambda f: st.frf(f)[:, 0, 0], fs=2048.0, hits=3,
                             spacing_s=1.5, noise=0.003, double_hit=1, seed=0)
    np.savetxt(HERE / "tap_spindle.csv",
               np.column_stack([tap.t, tap.force, tap.channels[0].values]), delimiter=",",
               header="t,force_n,x_m_s2", comments="", fmt=["%.10g", "%.7g", "%.7g"])
    table = tap_structure(TABLE_MODES, "demo table")
    tap = synthetic_tap_test(lambda f: table.frf(f)[:, 0, 0], fs=4096.0, hits=3,
                             spacing_s=1.5, noise=0.003, double_hit=1, seed=1)
    np.savetxt(HERE / "tap_table.csv",
               np.column_stack([tap.t, tap.force, tap.channels[0].values]), delimiter=",",
               header="t,force_n,x_m_s2", comments="", fmt=["%.10g", "%.7g", "%.7g"])
    tap = synthetic_tap_test({foot: feet_receptance(i) for i, foot in enumerate("ABC")},
                             fs=2048.0, hits=3, spacing_s=1.5, noise=0.003, double_hit=1,
                             seed=2)
    np.savetxt(HERE / "tap_table_feet.csv",
               np.column_stack([tap.t, tap.force] + [c.values for c in tap.channels]),
               delimiter=",", header="t,force_n,A_m_s2,B_m_s2,C_m_s2", comments="",
               fmt=["%.10g", "%.7g", "%.7g", "%.7g", "%.7g"])


if __name__ == "__main__":
    main()
