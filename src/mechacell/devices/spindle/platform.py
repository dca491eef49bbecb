"""The two-axis platform: an X and a Y inertial actuator on one primary, coupled.

Each axis is a :class:`SpindleAxis` with the other axis's influence as its coupling
input ``f_c`` (the thesis's approach, §4.2.1): a share ``coupling_ratio`` of one stack's
force reaches the other axis's moving mass. :meth:`SpindlePlatform.statespace` closes
both coupling paths, so the single-axis campaign (coupling input left at zero) can be
checked against the coupled platform.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import InputError
from .model import INPUTS, OUTPUTS, SpindleAxis

__all__ = ["SpindlePlatform"]


@dataclass(frozen=True)
class SpindlePlatform:
    x: SpindleAxis
    y: SpindleAxis

    @classmethod
    def from_file(cls, ref="spindle") -> SpindlePlatform:
        axis = SpindleAxis.from_file(ref)
        return cls(axis, axis)

    def statespace(self, configuration: str = "active"):
        """Both axes with the coupling closed: inputs ``v_x, f_ext_x, v_y, f_ext_y``,
        outputs the axis outputs suffixed ``_x`` and ``_y``."""
        import control

        if configuration == "primary":
            raise InputError("the primary alone has no device, hence no coupling")
        sx, sy = self.x.statespace(configuration), self.y.statespace(configuration)
        both = control.append(sx, sy)            # inputs [v,f,fc]x2, outputs [...]x2
        no, ni = len(OUTPUTS), len(INPUTS)
        fp, fc = OUTPUTS.index("f_pea"), INPUTS.index("f_c")
        k = np.zeros((2 * ni, 2 * no))
        k[fc, no + fp] = self.y.coupling_ratio   # Y's stack force onto X's mass
        k[ni + fc, fp] = self.x.coupling_ratio
        gain = control.ss(np.zeros((0, 0)), np.zeros((0, 2 * no)), np.zeros((2 * ni, 0)), k)
        closed = control.feedback(both, gain, sign=+1)
        keep = [INPUTS.index("v"), INPUTS.index("f_ext"), ni + INPUTS.index("v"),
                ni + INPUTS.index("f_ext")]
        sys = closed[:, keep]
        return control.ss(sys.A, sys.B, sys.C, sys.D,
                          inputs=["v_x", "f_ext_x", "v_y", "f_ext_y"],
                          outputs=[f"{o}_x" for o in OUTPUTS] + [f"{o}_y" for o in OUTPUTS])

    def cross_talk(self, freqs_hz) -> np.ndarray:
        """|x1_y / x1_x| when only the X stack is driven: what the coupling leaks."""
        sys = self.statespace("active")
        w = 2j * np.pi * np.atleast_1d(np.asarray(freqs_hz, dtype=float))
        out = []
        ix, iy = OUTPUTS.index("x1"), len(OUTPUTS) + OUTPUTS.index("x1")
        eye = np.eye(sys.nstates)
        for s in w:
            h = sys.C @ np.linalg.solve(s * eye - sys.A, sys.B[:, [0]]) + sys.D[:, [0]]
            out.append(abs(h[iy, 0]) / abs(h[ix, 0]))
        return np.array(out)
