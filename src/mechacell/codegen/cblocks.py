"""The C text of each block kind: one shared step function per kind, and per block its
constant tables, its state member and the line of ``step`` that evaluates it.

Each C step repeats :mod:`mechacell.control.kernels` operation for operation (the same
sums in the same order), so the exported code agrees with the compiled Python graph to
rounding. ``R`` stands for the real type (``double`` or ``float``) and ``P`` for the
prefix in the text below; :func:`helpers` substitutes both.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from ..control import kernels as K
from ..control import layout as L
from ..control.blocks import PID, LTIBlock
from ..control.graph import PlaceholderCopy
from ..errors import InputError

__all__ = ["BlockCode", "block_code", "helpers", "c_number", "substitute", "is_switchable",
           "KIND_NAMES", "PID_TYPES"]

KIND_NAMES = {K.LTI: "LTI", K.PID: "PID", K.FIR: "FIR", K.LIN: "Linear"}

#: shared C steps per kind; ``P_`` and ``R`` are replaced by the prefix and real type
_HELPERS = {
    "clip": """\
/* min(max(v, lo), hi), as the Python kernels clip */
static R P_clip(R v, R lo, R hi)
{
    R m = v > lo ? v : lo;
    return m < hi ? m : hi;
}
""",
    K.LIN: """\
/* Linear: y = clip(W u + bias, lo, hi), W row-major (ny x nu) */
static void P_linear_step(int ny, int nu, const R *w, const R *bias, const R *lo,
                          const R *hi, const R *u, R *y)
{
    int i, j;
    for (i = 0; i < ny; i++) {
        R acc = bias[i];
        for (j = 0; j < nu; j++)
            acc += w[i * nu + j] * u[j];
        y[i] = P_clip(acc, lo[i], hi[i]);
    }
}
""",
    K.LTI: """\
/* out = M x + N u (M rows x nx, N rows x nu, row-major; either may be absent) */
static void P_affine(int rows, int nx, int nu, const R *m, const R *n, const R *x,
                     const R *u, R *out)
{
    int i, j;
    for (i = 0; i < rows; i++) {
        R acc = 0.0;
        for (j = 0; j < nx; j++)
            acc += m[i * nx + j] * x[j];
        for (j = 0; j < nu; j++)
            acc += n[i * nu + j] * u[j];
        out[i] = acc;
    }
}
""",
    K.FIR: """\
/* FIR: y = sum_i w[i] u(k - i) over the last n inputs, buf a ring of n samples */
static R P_fir_step(int n, const R *w, R *buf, int *pos, R u)
{
    int i, j;
    R acc = 0.0;
    buf[*pos] = u;
    for (i = 0; i < n; i++) {
        j = *pos - i;
        if (j < 0)
            j += n;
        acc += w[i] * buf[j];
    }
    *pos = *pos + 1 >= n ? 0 : *pos + 1;
    return acc;
}
""",
    K.PID: """\
/* ISA PID (thesis eq. 52) with set-point weights b and c, derivative filter N and
 * back-calculation, as mechacell.control.kernels.pid_step: forward difference for the
 * integral, backward difference for the filtered derivative, exact first-order relaxation
 * of the integral toward the limit. want != st->set switches bumplessly: the integral is
 * set so the output carries on from the previous sample's. */
static R P_pid_step(const P_pid_set *sets, P_pid_state *st, int want, R sp, R y)
{
    const P_pid_set *p;
    int switched = 0;
    R ed, prop, v, u;
    if (want != st->set) {
        st->set = want;
        switched = 1;
    }
    p = &sets[st->set];
    ed = p->c * sp - y;
    if (!st->init) {
        st->e_prev = ed;
        st->init = 1;
    }
    if (p->ad > 0.0)
        st->d = p->ad * st->d - p->bd * (st->e_prev - ed);
    else
        st->d = 0.0;
    st->e_prev = ed;
    prop = p->kp * (p->b * sp - y);
    if (switched)
        st->i = st->u_prev - prop - st->d;
    v = prop + st->i + st->d;
    u = P_clip(v, p->u_min, p->u_max);
    if (p->has_i > 0.0) {
        st->i += p->ki * (sp - y);
        st->i += p->relax * (u - v);
    }
    st->u_prev = u;
    st->saturated = u != v;
    return u;
}
""",
}

#: the PID's types, in the header (the state struct holds them)
PID_TYPES = """\
/* one parameter set of an ISA PID, the sample period folded in: kp, integral gain
 * kp h / Ti, derivative pole Td / (Td + N h) and gain kp N Td / (Td + N h), set-point
 * weights b and c, back-calculation 1 - exp(-h / Tt), output limits, 1 with integral */
typedef struct {
    R kp, ki, ad, bd, b, c, relax, u_min, u_max, has_i;
} P_pid_set;

/* state of an ISA PID: integral, derivative, previous (c sp - y), previous output;
 * saturated: the last step's output was limited (1) or not (0) */
typedef struct {
    R i, d, e_prev, u_prev;
    int set, init, saturated;
} P_pid_state;
"""


def substitute(text: str, prefix: str, real: str) -> str:
    """``P_`` -> ``prefix_`` and the real type ``R`` (as a word) -> ``real``."""
    text = re.sub(r"\bP_", prefix + "_", text)
    return re.sub(r"\bR\b", real, text)


def helpers(kinds, prefix: str, real: str) -> str:
    """The shared steps the graph's block kinds need, in dependency order."""
    parts = [_HELPERS["clip"]] if kinds & {K.LIN, K.PID} else []
    parts += [_HELPERS[k] for k in (K.LIN, K.LTI, K.FIR, K.PID) if k in kinds]
    return "\n".join(substitute(p, prefix, real) for p in parts)


def c_number(x: float, what: str) -> str:
    """A C literal that reads back as ``x`` exactly (``INFINITY`` for infinities)."""
    x = float(x)
    if math.isnan(x):
        raise InputError(f"{what} is NaN; the exporter needs finite parameters")
    if math.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    text = repr(x)
    return text if ("." in text or "e" in text) else text + ".0"


def _table(name: str, values, what: str, real: str, per_line: int = 4) -> str:
    vals = [c_number(v, what) for v in np.ravel(values)]
    rows = [", ".join(vals[i:i + per_line]) for i in range(0, len(vals), per_line)]
    body = ",\n    ".join(rows)
    return f"static const {real} {name}[{len(vals)}] = {{\n    {body}\n}};\n"


def _g(x: float) -> str:
    return f"{x:.6g}"


@dataclass(frozen=True)
class BlockCode:
    """One block's C: its tables, its member of the state struct (``""`` for none), the
    statements of ``step`` and of ``init``, and a comment."""

    tables: str
    member: str
    step: str
    init: str
    comment: str


def _pid_comment(p) -> str:
    tt = p.tracking_time
    return (f"kp = {_g(p.kp)}, ti = {_g(p.ti)} s, td = {_g(p.td)} s, N = {_g(p.n)}, "
            f"b = {_g(p.b)}, c = {_g(p.c)}, tt = {_g(tt)} s, limits [{_g(p.u_min)}, "
            f"{_g(p.u_max)}]")


def block_code(block, ident: str, kind: int, params: np.ndarray, inputs: list[str],
               outputs: list[str], prefix: str, real: str, switchable: bool) -> BlockCode:
    """The C of one block.

    Parameters
    ----------
    block : the block object (for its settings in the comment).
    ident : its C name (a member of the state struct, a prefix of its tables).
    kind, params : its compiled kind and flat parameters (:mod:`..kernels`).
    inputs, outputs : C expressions of its input and output bus slots.
    prefix, real : the export's prefix and real type.
    switchable : whether its parameter set follows ``prefix_switch``.
    """
    t = f"{prefix}_{ident}"
    what = f"block {ident!r}"
    u_list = ", ".join(inputs)
    if kind == K.PID:
        sets = L.pid_sets(params)
        n_sets = 2 if switchable else 1
        rows = ",\n    ".join("{" + ", ".join(c_number(v, what) for v in row) + "}"
                              for row in sets[:n_sets])
        tables = f"static const {prefix}_pid_set {t}_sets[{n_sets}] = {{\n    {rows}\n}};\n"
        want = "s->set" if switchable else "0"
        comment = f"set 0: {_pid_comment(block.params_a)}"
        if switchable:
            comment += f"\n * set 1: {_pid_comment(block.params_b)}"
        return BlockCode(
            tables, f"{prefix}_pid_state {ident};",
            f"{outputs[0]} = {prefix}_pid_step({t}_sets, &s->{ident}, {want}, {inputs[0]}, "
            f"{inputs[1]});",
            f"s->{ident}.i = s->{ident}.d = s->{ident}.e_prev = s->{ident}.u_prev = 0.0;\n"
            f"    s->{ident}.set = 0;\n    s->{ident}.init = 0;\n    s->{ident}.saturated = 0;",
            comment)
    if kind == K.FIR:
        n = int(params[0])
        w = params[1:1 + n]
        return BlockCode(
            _table(f"{t}_w", w, what, real),
            f"struct {{ {real} buf[{n}]; int pos; }} {ident};",
            f"{outputs[0]} = {prefix}_fir_step({n}, {t}_w, s->{ident}.buf, &s->{ident}.pos, "
            f"{inputs[0]});",
            f"for (i = 0; i < {n}; i++)\n        s->{ident}.buf[i] = 0.0;\n"
            f"    s->{ident}.pos = 0;",
            f"{n} taps, sum of weights {_g(float(np.sum(w)))}")
    if kind == K.LIN:
        ny, nu, w, bias, lo, hi = L.lin_unpack(params)
        if isinstance(block, PlaceholderCopy):
            comment = "one-sample placeholder: holds its signal for the next sample"
        else:
            comment = f"{ny} x {nu} map, limits [{', '.join(_g(v) for v in lo)}] .. " \
                      f"[{', '.join(_g(v) for v in hi)}]"
        tables = (_table(f"{t}_w", w, what, real) if w.size else "") + _table(
            f"{t}_bias", bias, what, real) + _table(f"{t}_lo", lo, what, real) + _table(
            f"{t}_hi", hi, what, real)
        w_name = f"{t}_w" if w.size else "0"
        u_decl = f"const {real} u[{nu}] = {{{u_list}}};\n        " if nu else ""
        return BlockCode(
            tables, "",
            f"{{\n        {u_decl}{real} y[{ny}];\n        {prefix}_linear_step({ny}, {nu}, "
            f"{w_name}, {t}_bias, {t}_lo, {t}_hi, {'u' if nu else '0'}, y);\n"
            + "".join(f"        {o} = y[{i}];\n" for i, o in enumerate(outputs)) + "    }",
            "", comment)
    if kind == K.LTI:
        nx, nu, ny, a, b, c, d = L.lti_unpack(params)
        names = {}
        tables = ""
        for key, arr in (("A", a), ("B", b), ("C", c), ("D", d)):
            names[key] = f"{t}_{key}" if arr.size else "0"
            tables += _table(f"{t}_{key}", arr, what, real) if arr.size else ""
        u_decl = f"const {real} u[{nu}] = {{{u_list}}};\n        " if nu else ""
        u = "u" if nu else "0"
        lines = [f"{{\n        {u_decl}{real} y[{ny}];"]
        if nx:
            lines.append(f"        {real} xn[{nx}];")
        x = f"s->{ident}.x" if nx else "0"
        lines.append(f"        {prefix}_affine({ny}, {nx}, {nu}, {names['C']}, {names['D']}, "
                     f"{x}, {u}, y);")
        if nx:
            lines.append(f"        {prefix}_affine({nx}, {nx}, {nu}, {names['A']}, "
                         f"{names['B']}, {x}, {u}, xn);")
            lines.append(f"        for (i = 0; i < {nx}; i++)\n            {x}[i] = xn[i];")
        lines += [f"        {o} = y[{i}];" for i, o in enumerate(outputs)]
        lines.append("    }")
        continuous = isinstance(block, LTIBlock) and block.system.dt in (None, 0)
        origin = "continuous, discretised by " + block.method if continuous else "discrete"
        return BlockCode(
            tables, f"struct {{ {real} x[{nx}]; }} {ident};" if nx else "",
            "\n".join(lines),
            f"for (i = 0; i < {nx}; i++)\n        s->{ident}.x[i] = 0.0;" if nx else "",
            f"state space, {nx} states, {nu} inputs, {ny} outputs ({origin}); "
            "y = C x + D u, x+ = A x + B u")
    raise InputError(f"block {ident!r} ({type(block).__name__}, kind {kind}) cannot be "
                     f"exported to C: the exporter emits {', '.join(KIND_NAMES.values())} "
                     "blocks")


def is_switchable(block) -> bool:
    """Whether ``block`` has a second parameter set (a PID given an alternate)."""
    return isinstance(block, PID) and block.switchable
