"""The exported C controller in the simulator, through :mod:`ctypes`.

:class:`CController` compiles the exported source with a small shim into a shared
library and offers what :func:`mechacell.sim.simulate` reads of a compiled graph (the
period, the signal counts, a fresh state, the step's arrays), so a whole campaign can
run with the C code in the loop. The compiled loop calls the C step directly
(:func:`mechacell.control.kernels.controller_step`), with no Python per sample.

The Python graph's switch times become calls of ``switch`` at the same samples; the
PIDs' saturation flags are read back after every step, so a run reports the same limit
events as with the Python graph.
"""

from __future__ import annotations

import ctypes
import tempfile
from pathlib import Path

import numpy as np

from ..control import kernels as K
from ..control.graph import CompiledGraph, ControllerGraph
from ..control.kernels import controller_step
from ..errors import InputError
from ..jit import njit
from .cblocks import substitute
from .emit import CSource, emit_c
from .toolchain import compile_c
from .vectors import switch_samples

__all__ = ["CController"]

_SHIM = """\
#include <stddef.h>
#include "NAME.h"

/* the simulator's view: the state as bytes, the bus as doubles (inputs, then outputs) */
size_t P_bridge_state_size(void) { return sizeof(P_state); }
void P_bridge_init(void *s) { P_init((P_state *)s); }
void P_bridge_step(void *s, double *bus)
{
    P_real meas[U_N_MEAS + 1], ref[U_N_REF + 1], out[U_N_OUT + 1];
    int i;
    for (i = 0; i < U_N_MEAS; i++)
        meas[i] = (P_real)bus[i];
    for (i = 0; i < U_N_REF; i++)
        ref[i] = (P_real)bus[U_N_MEAS + i];
    P_step((P_state *)s, meas, ref, out);
    for (i = 0; i < U_N_OUT; i++)
        bus[U_N_MEAS + U_N_REF + i] = (double)out[i];
}
void P_bridge_switch(void *s, long set)
{
    SWITCH
}
/* each block's limit flag after the last step (the PIDs' saturation), in block order */
void P_bridge_flags(void *s, long *flags)
{
    FLAGS
}
"""


@njit(cache=True)
def _run_open_loop(blocks, state, meas, refs, flags, out):
    """Step exported C code on recorded inputs through the simulator's own controller
    step (switches and all), the bus laid out as :func:`controller_step` reads it."""
    nm, nr = meas.shape[1], refs.shape[1]
    bus = np.zeros(nm + nr + out.shape[1])
    for k in range(meas.shape[0]):
        bus[:nm] = meas[k]
        bus[nm:nm + nr] = refs[k]
        controller_step(blocks, state, k, 0.0, 0.0, bus, flags)
        out[k] = bus[nm + nr:]


class CController:
    """Exported C code of a controller graph, built and loaded for the simulator.

    Parameters
    ----------
    graph : the controller graph; its C is emitted and compiled.
    real : ``"double"`` or ``"float"`` (the exported code's real type).
    prefix : the exported identifiers' prefix.

    Examples
    --------
    >>> ctrl = CController(graph)                     # doctest: +SKIP
    >>> res = simulate(plant, ctrl, 0.5, fs=1 / ctrl.dt)  # doctest: +SKIP
    """

    def __init__(self, graph: ControllerGraph | CompiledGraph, *, real: str = "double",
                 prefix: str = "mc"):
        cg = graph.compile() if isinstance(graph, ControllerGraph) else graph
        src = emit_c(cg, name="controller", prefix=prefix, real=real)
        self.source: CSource = src
        self.dt = src.dt
        self.n_meas, self.n_ref = src.n_meas, src.n_ref
        self.n_bus = src.n_meas + src.n_ref + src.n_out
        self.outputs = np.arange(src.n_meas + src.n_ref, self.n_bus, dtype=np.int64)
        self.kinds = np.array(src.kinds, dtype=np.int64)
        self.names: list[str] = list(cg.names)
        self._switch_k = switch_samples(src.switch_times, src.dt)
        self._switch_set = (np.arange(1, self._switch_k.size + 1) % 2).astype(np.int64)
        self._dir = tempfile.TemporaryDirectory(prefix="mechacell-cctrl-")
        folder = Path(self._dir.name)
        (folder / "controller.h").write_text(src.header, encoding="utf-8")
        (folder / "controller.c").write_text(src.source, encoding="utf-8")
        upper = prefix.upper()
        switch = f"{prefix}_switch(({prefix}_state *)s, (int)set);" if src.switchable else \
            "(void)s;\n    (void)set;"
        flags = "\n    ".join(
            f"flags[{b}] = ((P_state *)s)->{ident}.saturated;" if kind == K.PID else
            f"flags[{b}] = 0;" for b, (ident, kind) in enumerate(zip(src.blocks, src.kinds,
                                                                    strict=True))) or \
            "(void)s;\n    (void)flags;"
        shim = (_SHIM.replace("SWITCH", switch).replace("FLAGS", flags)
                .replace("U_N_", f"{upper}_N_")
                .replace("NAME", "controller"))
        shim = substitute(shim, prefix, real)
        (folder / "bridge.c").write_text(shim, encoding="utf-8")
        lib = compile_c([folder / "controller.c", folder / "bridge.c"],
                        folder / "libcontroller.so", shared=True)
        self._lib = ctypes.CDLL(str(lib))
        size = getattr(self._lib, f"{prefix}_bridge_state_size")
        size.restype = ctypes.c_size_t
        size.argtypes = []
        self._words = -(-int(size()) // 8)
        self._init = getattr(self._lib, f"{prefix}_bridge_init")
        self._init.argtypes, self._init.restype = [ctypes.c_void_p], None
        self._step = getattr(self._lib, f"{prefix}_bridge_step")
        self._step.argtypes, self._step.restype = [ctypes.c_void_p, ctypes.c_void_p], None
        self._switch = getattr(self._lib, f"{prefix}_bridge_switch")
        self._switch.argtypes, self._switch.restype = [ctypes.c_void_p, ctypes.c_long], None
        self._flags = getattr(self._lib, f"{prefix}_bridge_flags")
        self._flags.argtypes, self._flags.restype = [ctypes.c_void_p, ctypes.c_void_p], None

    @property
    def arrays(self):
        """What the compiled loop steps (see :func:`~..kernels.controller_step`)."""
        return (self._step, self._switch, self._flags, self._switch_k, self._switch_set)

    def initial_state(self) -> np.ndarray:
        """A fresh C state after ``init`` (8-byte words), plus the switch counter."""
        state = np.zeros(self._words + 1)
        self._init(state.ctypes.data_as(ctypes.c_void_p))
        return state

    def run(self, measurements, references=None) -> np.ndarray:
        """Step the C controller on recorded inputs from rest (open loop); the outputs."""
        m = np.atleast_2d(np.asarray(measurements, dtype=np.float64))
        n = m.shape[0]
        if m.shape[1] != self.n_meas:
            raise InputError(f"{m.shape[1]} measurement columns for a controller of "
                             f"{self.n_meas}")
        r = np.zeros((n, self.n_ref)) if references is None else np.asarray(
            references, dtype=np.float64).reshape(n, self.n_ref)
        out = np.empty((n, self.n_bus - self.n_meas - self.n_ref))
        flags = np.zeros(max(1, self.kinds.size), dtype=np.int64)   # one per block
        _run_open_loop(self.arrays, self.initial_state(), np.ascontiguousarray(m),
                       np.ascontiguousarray(r), flags, out)
        return out
