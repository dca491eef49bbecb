"""Test vectors: inputs and the Python graph's outputs, sample by sample.

The inputs come from a realistic closed-loop run (the measurements the simulated
sensors gave the controller, and its references); the outputs are the compiled Python
graph's on those inputs, replayed open loop from rest, so they are the graph's answer to
exactly what the C code will be given.

File layout (``NAME_vectors.csv``, a contract): a header, then one row per sample with
columns ``k, meas0.., ref0.., out0..`` and, for graphs with parameter sets, ``set`` (the
set active at that sample), every number written so it reads back exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..control.graph import CompiledGraph, ControllerGraph
from ..errors import InputError, require_int
from ..io.files import read_text
from ..sim.engine import DEFAULT_SUBSTEPS, simulate

__all__ = ["TestVectors", "vectors_from_inputs", "closed_loop_vectors", "active_sets",
           "switch_samples"]


@dataclass(frozen=True)
class TestVectors:
    """Per sample: measurements, references, the Python graph's outputs, active set."""

    meas: np.ndarray       # (n, n_meas)
    ref: np.ndarray        # (n, n_ref)
    out: np.ndarray        # (n, n_out)
    sets: np.ndarray | None = None   # (n,) int, for graphs with parameter sets

    __test__ = False       # not a pytest class

    @property
    def n(self) -> int:
        return self.meas.shape[0]

    def columns(self) -> list[str]:
        cols = ["k"] + [f"meas{i}" for i in range(self.meas.shape[1])] + [
            f"ref{i}" for i in range(self.ref.shape[1])] + [
            f"out{i}" for i in range(self.out.shape[1])]
        return cols + (["set"] if self.sets is not None else [])

    def csv_text(self) -> str:
        """The vectors as the CSV file's text."""
        lines = [",".join(self.columns())]
        for k in range(self.n):
            vals = [repr(float(v)) for v in (*self.meas[k], *self.ref[k], *self.out[k])]
            row = [str(k), *vals] + ([str(int(self.sets[k]))] if self.sets is not None
                                     else [])
            lines.append(",".join(row))
        return "\n".join(lines) + "\n"

    @classmethod
    def read_csv(cls, path, n_meas: int, n_ref: int, n_out: int) -> TestVectors:
        """Read a vectors file back (checking its columns)."""

        text = read_text(path, "vectors file").splitlines()
        head = [c.strip() for c in text[0].split(",")] if text else []
        want = cls(np.zeros((0, n_meas)), np.zeros((0, n_ref)), np.zeros((0, n_out)))
        cols = want.columns()
        has_set = head == cols + ["set"]
        if head != cols and not has_set:
            raise InputError(f"{path}: columns {head[:6]}... are not {cols[:6]}...")
        try:
            data = np.array([[float(v) for v in ln.split(",")] for ln in text[1:] if ln],
                            dtype=float).reshape(-1, len(head))
        except ValueError as e:
            raise InputError(f"{path}: {e}") from None
        a, b, c = 1 + n_meas, 1 + n_meas + n_ref, 1 + n_meas + n_ref + n_out
        return cls(data[:, 1:a], data[:, a:b], data[:, b:c],
                   data[:, c].astype(np.int64) if has_set else None)


def switch_samples(switch_times, dt: float) -> np.ndarray:
    """The sample ``k`` at which each switch time ``t`` [s] takes effect: the first with
    ``k dt >= t - 1e-12 dt``, the test :func:`~mechacell.control.kernels.pid_step` makes."""
    out = []
    for ts in switch_times:
        k = max(0, math.ceil(ts / dt) - 1)
        while k * dt < ts - 1e-12 * dt:
            k += 1
        out.append(k)
    return np.array(out, dtype=np.int64)


def active_sets(switch_times, n: int, dt: float) -> np.ndarray:
    """The parameter set active at each of ``n`` samples: each switch toggles it from its
    :func:`switch_samples` sample on."""
    k = np.arange(n)[:, None]
    return np.sum(k >= switch_samples(switch_times, dt)[None, :], axis=1) % 2


def vectors_from_inputs(graph: ControllerGraph | CompiledGraph, meas, ref=None,
                        switch_times=None) -> TestVectors:
    """The vectors of ``graph`` driven by recorded ``meas`` (and ``ref``) from rest.

    Parameters
    ----------
    graph : the controller.
    meas, ref : inputs per sample, ``(n, n_meas)`` and ``(n, n_ref)``.
    switch_times : the graph's switch times (``None``: no ``set`` column).

    Returns
    -------
    TestVectors
    """
    cg = graph.compile() if isinstance(graph, ControllerGraph) else graph
    meas = np.ascontiguousarray(np.asarray(meas, dtype=float).reshape(-1, cg.n_meas))
    n = meas.shape[0]
    ref = np.zeros((n, cg.n_ref)) if ref is None else np.ascontiguousarray(
        np.asarray(ref, dtype=float).reshape(n, cg.n_ref))
    if not (np.all(np.isfinite(meas)) and np.all(np.isfinite(ref))):
        raise InputError("test-vector inputs contain non-finite values")
    out, _ = cg.run(meas, ref)
    sets = None if switch_times is None else active_sets(switch_times, n, cg.dt)
    return TestVectors(meas, ref, out, sets)


def closed_loop_vectors(plant, graph: ControllerGraph | CompiledGraph, n_samples: int, *,
                        switch_times=None, **simulate_kw) -> TestVectors:
    """Vectors from a closed-loop run of ``graph`` on ``plant`` over ``n_samples``.

    ``simulate_kw`` are :func:`mechacell.sim.simulate`'s (disturbances, references, fs, ...);
    ``disturbances``/``references`` may be longer arrays: they are cut to the run.
    """
    cg = graph.compile() if isinstance(graph, ControllerGraph) else graph
    n = require_int("samples", n_samples, low=1)
    kw = dict(simulate_kw)
    m = kw.get("substeps", DEFAULT_SUBSTEPS)
    for key, rows in (("disturbances", n * m), ("references", n)):
        arr = kw.get(key)
        if isinstance(arr, np.ndarray) and arr.shape[0] > rows:
            kw[key] = arr[:rows]
    kw["fs"] = 1.0 / cg.dt
    res = simulate(plant, cg, n * cg.dt, **kw)
    return vectors_from_inputs(cg, res.measurements, res.references, switch_times)
