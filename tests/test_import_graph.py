"""The import graph of ``src/mechacell``, built from the code with ``ast``: every arrow points
down the layers of DESIGN.md and no module takes part in a circle.

Imports inside functions count as arrows too: a deferred import hides a circle from Python,
not from a reader. A structural check of the code, not of behaviour.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
ROOT = "mechacell"

#: Bottom to top. A module belongs to the longest prefix listed; it may import its own unit
#: and units of lower rank only (same rank = independent of each other). ``io``'s file
#: readers sit below ``schema`` (which reads files through them), its loaders above it.
LAYERS: list[tuple[str, ...]] = [
    ("mechacell", "mechacell.errors", "mechacell.comparison", "mechacell.notes",
     "mechacell.jit", "mechacell.threads", "mechacell.children", "mechacell.interrupts"),
    ("mechacell.eigen",),
    ("mechacell.io.files", "mechacell.io.cache"),
    ("mechacell.schema",),
    ("mechacell.io",),
    ("mechacell.piezo", "mechacell.robotics", "mechacell.structures", "mechacell.control"),
    ("mechacell.sim", "mechacell.modal", "mechacell.ik"),
    ("mechacell.devices", "mechacell.machining"),
    ("mechacell.codegen",),
    ("mechacell.cell",),
    ("mechacell.scenarios.tests", "mechacell.scenarios.pipeline"),
    ("mechacell.scenarios.spindle", "mechacell.scenarios.awh"),
    ("mechacell.scenarios",),
    ("mechacell.report", "mechacell.warmup"),
    ("mechacell.cli",),
]
RANK = {unit: r for r, units in enumerate(LAYERS) for unit in units}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in (SRC / ROOT).rglob("*.py")}


def _imports(name: str, path: Path, modules) -> set[str]:
    """The mechacell modules ``name`` imports (``from pkg import sub`` is an arrow to the
    submodule ``pkg.sub`` where there is one, else to ``pkg``)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == ROOT}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != ROOT:
                continue
            subs = {f"{target}.{a.name}" for a in node.names} & modules.keys()
            out |= subs or {target}
    return out - {name}


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def _unit(module: str) -> str:
    parts = module.split(".")
    for k in range(len(parts), 0, -1):
        if ".".join(parts[:k]) in RANK:
            return ".".join(parts[:k])
    raise AssertionError(f"{module} is in no layer of the test's LAYERS")


def _upward(graph) -> list[str]:
    bad = []
    for a, targets in graph.items():
        for b in targets:
            ua, ub = _unit(a), _unit(b)
            if ua != ub and RANK[ub] >= RANK[ua] and not a.startswith(b + "."):
                bad.append(f"{a} -> {b}")
    return sorted(bad)


def _cycles(graph) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative).

    A package's ``__init__`` importing its own submodules is its public face, so the arrow
    from a module up to a package that contains it is left out (Python runs that
    ``__init__`` first in any case)."""
    g = {a: {b for b in bs if b in graph and not a.startswith(b + ".")}
         for a, bs in graph.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out = []
    for root in g:
        if root in index:
            continue
        work = [(root, iter(sorted(g[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        x = stack.pop()
                        on.discard(x)
                        comp.append(x)
                        if x == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
            elif w not in index:
                index[w] = low[w] = len(index)
                stack.append(w)
                on.add(w)
                work.append((w, iter(sorted(g[w]))))
            elif w in on:
                low[v] = min(low[v], index[w])
    return out


def test_every_module_is_in_a_layer():
    for module in _modules():
        _unit(module)


def test_no_import_runs_up_the_layers():
    assert _upward(_graph()) == []


def test_no_circle_of_imports():
    assert _cycles(_graph()) == []


@pytest.mark.parametrize("graph, what", [
    ({"mechacell.piezo.a": {"mechacell.sim.b"}, "mechacell.sim.b": set()}, "up"),
    ({"mechacell.piezo.a": {"mechacell.robotics.b"}, "mechacell.robotics.b": set()}, "up"),
    ({"mechacell.sim.a": {"mechacell.sim.b"}, "mechacell.sim.b": {"mechacell.sim.c"},
      "mechacell.sim.c": {"mechacell.sim.a"}}, "circle"),
])
def test_the_checks_see_a_broken_graph(graph, what):
    """The checks are not blind: an arrow up a layer, one across it and a circle are found."""
    if what == "up":
        assert _upward(graph)
    else:
        assert _cycles(graph) == [["mechacell.sim.a", "mechacell.sim.b", "mechacell.sim.c"]]


def test_the_reader_sees_deferred_and_relative_imports(tmp_path):
    """A relative import inside a function is an arrow to the submodule it names."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    mod = pkg / "m.py"
    mod.write_text("def f():\n    from ..sim import engine\n    from .. import errors\n",
                   encoding="utf-8")
    modules = {"mechacell.sim.engine": None, "mechacell.errors": None}
    assert _imports("mechacell.piezo.m", mod, modules) == {"mechacell.sim.engine",
                                                           "mechacell.errors"}


TESTS = Path(__file__).resolve().parent


def _private_imports(source: str, where: str) -> list[str]:
    """``from X import _name`` of another mechacell module's or test helper's private name
    (a package's own private module, ``from . import _common``, is the package's; dunders
    such as ``__version__`` are public; a third-party library's names are its own
    business)."""
    bad = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.ImportFrom):
            continue
        ours = node.level > 0 or (node.module or "").split(".")[0] == ROOT or (
            node.module or "").startswith("test_")
        for a in node.names:
            own_module = node.level == 1 and node.module is None
            private = a.name.startswith("_") and not a.name.startswith("__")
            if ours and private and not own_module:
                    bad.append(f"{where}:{node.lineno} imports {a.name}")
    return bad


def test_no_module_imports_another_modules_private_name():
    """What a module keeps private (a leading underscore) is free to change; a module or
    test that imports it ties itself to that module's inside. ``tests/`` included."""
    bad = []
    for path in [*(SRC / ROOT).rglob("*.py"), *TESTS.glob("*.py")]:
        bad += _private_imports(path.read_text(encoding="utf-8"), path.name)
    assert bad == []


def test_the_private_import_check_is_not_blind():
    src = ("from .stability import _step\nfrom . import _common\n"
           "from numba.np.linalg import _LAPACK\nfrom mechacell import __version__\n"
           "def f():\n    from mechacell.ik.training import _init\n")
    assert _private_imports(src, "m.py") == ["m.py:1 imports _step", "m.py:6 imports _init"]
