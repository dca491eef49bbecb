"""C99 text of a compiled controller graph: one header and one source file.

The code has no allocation, no mutable globals (the whole state, signal bus included, is
one struct the caller owns) and needs nothing beyond ``<math.h>`` (for ``INFINITY``).
The API, with ``mc`` replaced by the prefix::

    #define MC_N_MEAS, MC_N_REF, MC_N_OUT, MC_DT
    typedef struct {...} mc_state;
    void mc_init(mc_state *s);
    void mc_step(mc_state *s, const double *meas, const double *ref, double *out);
    void mc_switch(mc_state *s, int set);      /* graphs with parameter sets */

``mc_switch`` replaces the Python graph's switch times: on a target a parameter set
changes on an event, not at a time fixed when the code was written. It takes effect at
the next ``mc_step``, as a Python switch time does at the sample that reaches it.
"""

from __future__ import annotations

import re
import textwrap
from dataclasses import dataclass, field

from .. import __version__
from ..control import kernels as K
from ..control.graph import CompiledGraph, ControllerGraph
from ..errors import InputError
from .cblocks import KIND_NAMES, PID_TYPES, block_code, c_number, helpers, is_switchable, substitute

__all__ = ["Port", "CSource", "emit_c", "REAL_TYPES", "check_prefix"]

REAL_TYPES = ("double", "float")
# matched whole (fullmatch): "$" would let a trailing newline through into the C
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
#: C99's keywords, which a block's name must not become
_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto "
    "if inline int long register restrict return short signed sizeof static struct switch "
    "typedef union unsigned void volatile while _Bool _Complex _Imaginary".split())


@dataclass(frozen=True)
class Port:
    """A named input or output of the controller, with its unit (for the header)."""

    name: str
    unit: str = ""

    def text(self) -> str:
        return f"{self.name} [{self.unit}]" if self.unit else self.name


@dataclass(frozen=True)
class CSource:
    """The exported C of one graph and what a caller needs to know about it."""

    name: str
    prefix: str
    real: str
    header: str
    source: str
    n_meas: int
    n_ref: int
    n_out: int
    dt: float
    blocks: list[str]
    #: the Python graph's switch times [s] (empty: no parameter sets, or none scheduled)
    switch_times: tuple[float, ...] = ()
    switchable: bool = False
    ports: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    #: the compiled kind of each block (:mod:`..kernels`), in the order of ``blocks``
    kinds: tuple[int, ...] = ()


def check_prefix(prefix: str) -> str:
    """``prefix`` if it can start C identifiers (letters, digits, ``_``)."""
    if not isinstance(prefix, str) or not _IDENT.fullmatch(prefix) or len(prefix) > 40 or \
            prefix in _KEYWORDS:
        raise InputError(f"prefix {prefix!r} is not a C identifier (letters, digits and _, "
                         "not starting with a digit, at most 40 characters)")
    return prefix


def c_idents(names) -> list[str]:
    out, seen = [], set()
    for i, nm in enumerate(names):
        ident = re.sub(r"[^0-9A-Za-z_]", "_", str(nm)).lower() or f"block{i}"
        if ident[0].isdigit():
            ident = "b" + ident
        while ident in seen or ident in ("bus", "set") or ident in _KEYWORDS:
            ident = f"{ident}_{i}"
        seen.add(ident)
        out.append(ident)
    return out


def _ports(given, n: int, kind: str) -> list[Port]:
    if given is None:
        return [Port(f"{kind}{i}") for i in range(n)]
    ports = [p if isinstance(p, Port) else Port(*p) if isinstance(p, tuple) else Port(str(p))
             for p in given]
    if len(ports) != n:
        raise InputError(f"{len(ports)} {kind} names for a graph with {n} {kind}")
    return ports


def _switch_times(graph: CompiledGraph, idents) -> tuple[tuple[float, ...], bool]:
    """The switch times shared by every switchable PID (mc_switch switches them all)."""
    sched = [(ident, b.switch_times) for ident, b in zip(idents, graph.blocks, strict=True)
             if is_switchable(b)]
    if not sched:
        return (), False
    first_ident, first = sched[0]
    for ident, times in sched[1:]:
        if times != first:
            raise InputError(f"blocks {first_ident!r} and {ident!r} switch parameter sets at "
                             f"different times ({list(first)} and {list(times)} s); "
                             "the exported switch function switches every set at once")
    return tuple(first), True


def emit_c(graph: ControllerGraph | CompiledGraph, *, name: str = "controller",
           prefix: str = "mc", real: str = "double", measurements=None, references=None,
           outputs=None, notes=()) -> CSource:
    """The C99 header and source of ``graph``.

    Parameters
    ----------
    graph : the controller graph (compiled or not).
    name : the file stem (``name.h``, ``name.c``) and the title in the comments.
    prefix : the prefix of every exported identifier (``mc``: ``mc_step``, ``MC_DT``), so
        two controllers link into one program.
    real : ``"double"`` (default, equal to the Python graph to rounding) or ``"float"``.
    measurements, references, outputs : names and units of the inputs and outputs
        (:class:`Port` or ``(name, unit)``), for the header's table.
    notes : sentences for the header (what the target must add around this code).

    Returns
    -------
    CSource
    """
    graph = graph.compile() if isinstance(graph, ControllerGraph) else graph
    prefix = check_prefix(prefix)
    if real not in REAL_TYPES:
        raise InputError(f"real type must be one of {', '.join(REAL_TYPES)}, got {real!r}")
    if not graph.blocks or len(graph.blocks) != graph.kinds.size:
        raise InputError("this compiled graph does not carry its blocks; compile it with "
                         "this version of mechacell")
    upper = prefix.upper()
    n_meas, n_ref, n_out = graph.n_meas, graph.n_ref, int(graph.outputs.size)
    ports = {"measurements": _ports(measurements, n_meas, "measurements"),
             "references": _ports(references, n_ref, "references"),
             "outputs": _ports(outputs, n_out, "outputs")}
    idents = c_idents(graph.names)
    switch_times, switchable = _switch_times(graph, idents)

    def slot(i: int) -> str:
        return f"s->bus[{i}]"

    codes = []
    for b, ident in enumerate(idents):
        kind = int(graph.kinds[b])
        p = graph.params[graph.p_off[b]:graph.p_off[b + 1]]
        ins = [slot(int(graph.in_idx[graph.in_off[b] + j])) for j in range(graph.n_in[b])]
        block = graph.blocks[b]
        outs = [slot(int(graph.out_off[b]) + j) for j in range(block.n_outputs)]
        codes.append(block_code(block, ident, kind, p, ins, outs, prefix, real,
                                is_switchable(block)))
    kinds = {int(k) for k in graph.kinds}
    notes = tuple(str(n) for n in notes)
    title = _title(name, graph, ports, switch_times, switchable, notes)
    header = _header(name, prefix, upper, real, graph, codes, kinds, switchable, title)
    source = _source(name, prefix, upper, real, graph, codes, idents, kinds, switchable,
                     title)
    return CSource(name, prefix, real, header, source, n_meas, n_ref, n_out, graph.dt,
                   idents, switch_times, switchable, ports, notes,
                   tuple(int(k) for k in graph.kinds))


def _title(name, graph, ports, switch_times, switchable, notes) -> str:
    lines = [f"{name}: controller exported by mechacell {__version__} from a controller "
             "graph.", "Generated code: change the Python graph and export again rather than "
             "edit it.", "",
             f"Sample period {graph.dt:.9g} s ({1.0 / graph.dt:.9g} Hz): call step once per "
             "period, after the ADCs are read and before the DACs are written."]
    for kind, arr in (("measurements", "meas"), ("references", "ref"), ("outputs", "out")):
        for i, p in enumerate(ports[kind]):
            lines.append(f"  {arr}[{i}]  {p.text()}")
    if switchable:
        when = ", ".join(f"{t:g}" for t in switch_times) if switch_times else "none"
        lines += ["", "Two parameter sets (0 at init); switch(s, set) changes them bumplessly "
                  f"at the next step (the Python graph switched at t = {when} s)."]
    for note in notes:
        lines += [""] + textwrap.wrap("Note: " + note, 84)
    wrapped = []
    for ln in lines:
        wrapped += textwrap.wrap(ln, 88, subsequent_indent="    ") if ln else [""]
    return "\n".join(" * " + ln if ln else " *" for ln in wrapped)


def _header(name, prefix, upper, real, graph, codes, kinds, switchable, title) -> str:
    guard = re.sub(r"[^0-9A-Za-z_]", "_", name).upper() + "_H"
    members = [f"    {real} bus[{max(graph.n_bus, 1)}];   /* signal bus: inputs, then every "
               "block's outputs */"]
    if switchable:
        members.append("    int set;            /* active parameter set (switch) */")
    members += [f"    {code.member}" for code in codes if code.member]
    pid_types = substitute(PID_TYPES, prefix, real) if K.PID in kinds else ""
    proto = [f"void {prefix}_init({prefix}_state *s);",
             f"void {prefix}_step({prefix}_state *s, const {real} *meas, const {real} *ref, "
             f"{real} *out);"]
    if switchable:
        proto.append(f"void {prefix}_switch({prefix}_state *s, int set);")
    return (f"/*\n{title}\n */\n#ifndef {guard}\n#define {guard}\n\n"
            f"#define {upper}_N_MEAS {graph.n_meas}\n#define {upper}_N_REF {graph.n_ref}\n"
            f"#define {upper}_N_OUT {int(graph.outputs.size)}\n"
            f"#define {upper}_DT {c_number(graph.dt, 'the sample period')}   /* s */\n"
            + (f"#define {upper}_N_SETS 2\n" if switchable else "")
            + f"\ntypedef {real} {prefix}_real;\n\n{pid_types}"
            + ("\n" if pid_types else "")
            + "/* the controller's whole state; the caller owns it (no globals) */\n"
            "typedef struct {\n" + "\n".join(members) + f"\n}} {prefix}_state;\n\n"
            + "\n".join(proto) + f"\n\n#endif /* {guard} */\n")


def _source(name, prefix, upper, real, graph, codes, idents, kinds, switchable,
            title) -> str:
    parts = [f"/*\n{title}\n */\n#include <math.h>\n\n#include \"{name}.h\"\n",
             helpers(kinds, prefix, real)]
    for b, (code, ident) in enumerate(zip(codes, idents, strict=True)):
        label = KIND_NAMES[int(graph.kinds[b])]
        head = f"/* block {b}, {ident} ({label}): {code.comment} */\n"
        parts.append(head + code.tables)
    init = [f"void {prefix}_init({prefix}_state *s)\n{{"]
    init.append("    int i;")
    init.append(f"    for (i = 0; i < {max(graph.n_bus, 1)}; i++)\n        s->bus[i] = 0.0;")
    if switchable:
        init.append("    s->set = 0;")
    init += [f"    {c.init}" for c in codes if c.init]
    init.append("}\n")
    parts.append("\n".join(init))
    needs_loop_i = any("for (i" in c.step for c in codes)
    step = [f"void {prefix}_step({prefix}_state *s, const {real} *meas, const {real} *ref, "
            f"{real} *out)\n{{"]
    if needs_loop_i or graph.n_meas or graph.n_ref:
        step.append("    int i;")
    if graph.n_meas:
        step.append(f"    for (i = 0; i < {upper}_N_MEAS; i++)\n        s->bus[i] = meas[i];")
    if graph.n_ref:
        step.append(f"    for (i = 0; i < {upper}_N_REF; i++)\n"
                    f"        s->bus[{upper}_N_MEAS + i] = ref[i];")
    else:
        step.append("    (void)ref;")
    for code, ident in zip(codes, idents, strict=True):
        step.append(f"    /* {ident} */\n    {code.step}")
    for i, o in enumerate(graph.outputs):
        step.append(f"    out[{i}] = s->bus[{int(o)}];")
    step.append("}\n")
    parts.append("\n".join(step))
    if switchable:
        parts.append(f"void {prefix}_switch({prefix}_state *s, int set)\n{{\n"
                     "    if (set == 0 || set == 1)\n        s->set = set;\n}\n")
    return "\n".join(parts)

