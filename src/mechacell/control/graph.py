"""Assemble controller blocks into one graph that a compiled loop evaluates."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError, require_positive
from ..jit import njit
from . import kernels as K
from .blocks import Controller, Linear

__all__ = ["Signal", "ControllerGraph", "CompiledGraph", "PlaceholderCopy", "parallel_graphs",
           "run_block"]


class PlaceholderCopy(Linear):
    """The copy that fills a :meth:`ControllerGraph.previous` placeholder after every
    block (so the placeholder reads its signal one sample late)."""

    def __init__(self):
        super().__init__(np.eye(1))


@dataclass(frozen=True)
class Signal:
    """A slot of the graph's signal bus."""

    slot: int


class ControllerGraph:
    """Blocks wired through a signal bus: measurements, references, block outputs.

    Examples
    --------
    >>> from mechacell.control import PI
    >>> g = ControllerGraph(n_measurements=1, n_references=1, dt=1e-4)
    >>> u = g.add(PI(kp=2.0, ti=1e-2), g.reference(0), g.measurement(0))
    >>> g.set_outputs([u])
    >>> compiled = g.compile()
    """

    def __init__(self, n_measurements: int, n_references: int = 0, dt: float = 1e-4):
        if n_measurements < 0 or n_references < 0:
            raise InputError("signal counts must be >= 0")
        self.n_meas = n_measurements
        self.n_ref = n_references
        self.dt = require_positive("controller period", dt)
        self._n_bus = n_measurements + n_references
        self._blocks: list[tuple[Controller, list[int], int]] = []
        self._names: list[str] = []
        self._outputs: list[int] | None = None
        self._open: set[int] = set()
        self._closures: list[tuple[int, int]] = []

    def measurement(self, i: int) -> Signal:
        if not 0 <= i < self.n_meas:
            raise InputError(f"measurement {i} does not exist (graph has {self.n_meas})")
        return Signal(i)

    def reference(self, i: int) -> Signal:
        if not 0 <= i < self.n_ref:
            raise InputError(f"reference {i} does not exist (graph has {self.n_ref})")
        return Signal(self.n_meas + i)

    def add(self, block: Controller, *inputs: Signal, name: str | None = None):
        """Wire ``block`` to ``inputs``; returns its output signal (a list if several).

        ``name`` labels the block in limit events and in exported C code (default: its
        class and position, ``PID0``); names must be unique within the graph.
        """
        name = f"{type(block).__name__}{len(self._blocks)}" if name is None else str(name)
        if not name or name in self._names:
            raise InputError(f"block name {name!r} is empty or already used in this graph")
        if len(inputs) != block.n_inputs:
            raise InputError(f"{type(block).__name__} takes {block.n_inputs} inputs, got "
                             f"{len(inputs)}")
        for s in inputs:
            if not isinstance(s, Signal) or not 0 <= s.slot < self._n_bus:
                raise InputError(f"input {s!r} is not a signal of this graph")
        out0 = self._n_bus
        self._n_bus += block.n_outputs
        self._blocks.append((block, [s.slot for s in inputs], out0))
        self._names.append(name)
        outs = [Signal(out0 + i) for i in range(block.n_outputs)]
        return outs[0] if block.n_outputs == 1 else outs

    def previous(self) -> Signal:
        """A signal that holds, at each sample, the previous sample's value of the signal
        bound to it later by :meth:`close` (zero at the first sample).

        This is how a block reads what a later block computes, e.g. an observer fed the
        command the controller sent one sample earlier.
        """
        s = Signal(self._n_bus)
        self._n_bus += 1
        self._open.add(s.slot)
        return s

    def close(self, placeholder: Signal, signal: Signal) -> None:
        """Bind ``placeholder`` (from :meth:`previous`) to ``signal``."""
        if placeholder.slot not in self._open:
            raise InputError(f"{placeholder!r} is not an open placeholder of this graph")
        if not isinstance(signal, Signal) or not 0 <= signal.slot < self._n_bus:
            raise InputError(f"{signal!r} is not a signal of this graph")
        self._open.discard(placeholder.slot)
        self._closures.append((placeholder.slot, signal.slot))

    def set_outputs(self, signals) -> None:
        """The signals sent to the DACs, in channel order."""
        self._outputs = [s.slot for s in signals]

    def compile(self) -> CompiledGraph:
        if self._outputs is None:
            raise InputError("the controller graph has no outputs (call set_outputs)")
        if self._open:
            raise InputError(f"placeholder slots {sorted(self._open)} were never closed")
        # the copies run after every block, so each placeholder reads one sample late
        copies = [(PlaceholderCopy(), [src], dst) for dst, src in self._closures]
        copy_names = []
        for i in range(len(copies)):
            nm = f"previous{i}"
            while nm in self._names:
                nm += "_"
            copy_names.append(nm)
        kinds, p_parts, s_parts, in_idx, n_in, in_off, out_off = [], [], [], [], [], [], []
        for block, slots, out0 in self._blocks + copies:
            kind, p, s = block.layout(self.dt)
            kinds.append(kind)
            p_parts.append(p)
            s_parts.append(s)
            in_off.append(len(in_idx))
            n_in.append(len(slots))
            in_idx.extend(slots)
            out_off.append(out0)
        p_off = np.cumsum([0] + [p.size for p in p_parts]).astype(np.int64)
        s_off = np.cumsum([0] + [s.size for s in s_parts]).astype(np.int64)
        cat = (lambda parts: np.concatenate(parts) if parts else np.zeros(0))  # noqa: E731
        return CompiledGraph(
            dt=self.dt, n_meas=self.n_meas, n_ref=self.n_ref, n_bus=self._n_bus,
            kinds=np.array(kinds, dtype=np.int64), p_off=p_off, s_off=s_off,
            in_off=np.array(in_off, dtype=np.int64), n_in=np.array(n_in, dtype=np.int64),
            out_off=np.array(out_off, dtype=np.int64),
            in_idx=np.array(in_idx, dtype=np.int64), params=cat(p_parts).astype(np.float64),
            state0=cat(s_parts).astype(np.float64),
            outputs=np.array(self._outputs, dtype=np.int64),
            names=self._names + copy_names,
            blocks=tuple(b for b, _, _ in self._blocks + copies))


@dataclass(frozen=True)
class CompiledGraph:
    """The flat arrays of a controller graph (see :mod:`mechacell.control.kernels`)."""

    dt: float
    n_meas: int
    n_ref: int
    n_bus: int
    kinds: np.ndarray
    p_off: np.ndarray
    s_off: np.ndarray
    in_off: np.ndarray
    n_in: np.ndarray
    out_off: np.ndarray
    in_idx: np.ndarray
    params: np.ndarray
    state0: np.ndarray
    outputs: np.ndarray
    names: list
    #: the block objects in evaluation order (the placeholders' copies last), for
    #: exporters that need a block's settings, not only its flat parameters
    blocks: tuple = ()

    def initial_state(self) -> np.ndarray:
        """A fresh copy of the state at rest (what one run starts from)."""
        return self.state0.copy()

    @property
    def arrays(self):
        """The arguments of :func:`~mechacell.control.kernels.graph_step` after the bus."""
        return (self.kinds, self.p_off, self.s_off, self.in_off, self.n_in, self.out_off,
                self.in_idx, self.params)

    def run(self, measurements, references=None, t0: float = 0.0):
        """Evaluate the graph on recorded inputs (open loop); returns (outputs, flags)."""
        m = np.ascontiguousarray(np.atleast_2d(np.asarray(measurements, dtype=np.float64)))
        n = m.shape[0]
        r = np.zeros((n, self.n_ref)) if references is None else np.ascontiguousarray(
            np.asarray(references, dtype=np.float64).reshape(n, self.n_ref))
        y = np.empty((n, self.outputs.size))
        flags = np.empty((n, self.kinds.size), dtype=np.int64)
        _graph_run(m, r, t0, self.dt, self.n_bus, *self.arrays, self.state0.copy(),
                   self.outputs, y, flags)
        return y, flags


@njit(cache=True, nogil=True)
def _graph_run(meas, refs, t0, h, n_bus, kinds, p_off, s_off, in_off, n_in, out_off, in_idx,
               params, state, outputs, y, flags):
    bus = np.zeros(n_bus)
    nm = meas.shape[1]
    nr = refs.shape[1]
    fl = np.zeros(kinds.shape[0], dtype=np.int64)
    for k in range(meas.shape[0]):
        for i in range(nm):
            bus[i] = meas[k, i]
        for i in range(nr):
            bus[nm + i] = refs[k, i]
        K.graph_step(t0 + k * h, h, bus, kinds, p_off, s_off, in_off, n_in, out_off, in_idx,
                     params, state, fl)
        for i in range(outputs.shape[0]):
            y[k, i] = bus[outputs[i]]
        for b in range(kinds.shape[0]):
            flags[k, b] = fl[b]


def parallel_graphs(graphs, prefixes) -> CompiledGraph:
    """Independent graphs side by side as one graph: the measurements of each in turn,
    then the references of each, then each one's blocks (their names prefixed), and the
    outputs of each in turn. How two axes that share one design run in one loop.

    Parameters
    ----------
    graphs : the graphs (built or compiled), all at one controller period.
    prefixes : one name prefix per graph (block names must stay unique).

    Returns
    -------
    CompiledGraph
    """
    graphs = [g.compile() if isinstance(g, ControllerGraph) else g for g in graphs]
    prefixes = list(prefixes)
    if not graphs or len(prefixes) != len(graphs):
        raise InputError("parallel_graphs needs at least one graph and a prefix per graph")
    dt = graphs[0].dt
    if any(not np.isclose(g.dt, dt, rtol=1e-12, atol=0.0) for g in graphs):
        raise InputError("graphs in parallel must share one controller period")
    n_meas = sum(g.n_meas for g in graphs)
    n_ref = sum(g.n_ref for g in graphs)
    meas0 = np.cumsum([0] + [g.n_meas for g in graphs])
    ref0 = n_meas + np.cumsum([0] + [g.n_ref for g in graphs])
    own0 = n_meas + n_ref + np.cumsum([0] + [g.n_bus - g.n_meas - g.n_ref for g in graphs])

    def slot_map(i, g):
        s = np.arange(g.n_bus)
        return np.where(s < g.n_meas, meas0[i] + s,
                        np.where(s < g.n_meas + g.n_ref, ref0[i] + s - g.n_meas,
                                 own0[i] + s - g.n_meas - g.n_ref)).astype(np.int64)

    maps = [slot_map(i, g) for i, g in enumerate(graphs)]
    cat = np.concatenate
    p_off = np.cumsum([0] + [p for g in graphs for p in np.diff(g.p_off)]).astype(np.int64)
    s_off = np.cumsum([0] + [s for g in graphs for s in np.diff(g.s_off)]).astype(np.int64)
    in0 = np.cumsum([0] + [g.in_idx.size for g in graphs])
    return CompiledGraph(
        dt=dt, n_meas=n_meas, n_ref=n_ref, n_bus=int(own0[-1]),
        kinds=cat([g.kinds for g in graphs]), p_off=p_off, s_off=s_off,
        in_off=cat([g.in_off + in0[i] for i, g in enumerate(graphs)]).astype(np.int64),
        n_in=cat([g.n_in for g in graphs]).astype(np.int64),
        out_off=cat([maps[i][g.out_off] for i, g in enumerate(graphs)]).astype(np.int64),
        in_idx=cat([maps[i][g.in_idx] for i, g in enumerate(graphs)]).astype(np.int64),
        params=cat([g.params for g in graphs]), state0=cat([g.state0 for g in graphs]),
        outputs=cat([maps[i][g.outputs] for i, g in enumerate(graphs)]).astype(np.int64),
        names=[f"{pre}{n}" for pre, g in zip(prefixes, graphs, strict=True) for n in g.names],
        blocks=tuple(b for g in graphs for b in g.blocks))


def run_block(block: Controller, inputs, h: float, t0: float = 0.0):
    """Step ``block`` alone over ``inputs`` (samples x n_inputs) at period ``h`` [s]: its
    outputs and limit flags, through a one-block graph (so a block is stepped by the very
    loop that steps it in a controller; here, not on the block, so that the blocks need not
    know the graph)."""
    u = np.atleast_2d(np.asarray(inputs, dtype=np.float64))
    if u.shape[0] == 1 and block.n_inputs != 1:
        u = u.reshape(-1, block.n_inputs)
    elif block.n_inputs == 1:
        u = u.reshape(-1, 1)
    g = ControllerGraph(n_measurements=block.n_inputs, dt=h)
    outs = g.add(block, *[g.measurement(i) for i in range(block.n_inputs)])
    g.set_outputs(outs if isinstance(outs, list) else [outs])
    y, flags = g.compile().run(u, t0=t0)
    return (y[:, 0] if block.n_outputs == 1 else y), flags[:, 0]
