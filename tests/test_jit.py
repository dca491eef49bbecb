"""numba's on-disk cache keyed to the code (mechacell.jit): an edit to a module a kernel
reads recompiles it, where numba's own cache would serve the old machine code.

The oracle is numba itself on a two-module toy package: with one fixed cache folder (what
numba does alone) the edit is not seen, with the folder named by
:func:`~mechacell.jit.kernel_fingerprint` it is.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

from mechacell.jit import kernel_fingerprint

RUN = textwrap.dedent("""
    import sys
    from pathlib import Path
    from numba import config
    root, keyed = Path(sys.argv[1]), sys.argv[2] == "keyed"
    sys.path.insert(0, str(root))
    from mechacell.jit import kernel_fingerprint
    config.CACHE_DIR = str(root.parent / "cache" / (kernel_fingerprint(root) if keyed else "one"))
    from toy.kernel import answer
    print(answer())
""")


def _toy(tmp_path, n: int):
    pkg = tmp_path / "src" / "toy"
    pkg.mkdir(parents=True, exist_ok=True)
    (pkg / "__init__.py").write_text("", encoding="utf-8")
    (pkg / "layout.py").write_text(f"N = {n}\n", encoding="utf-8")
    (pkg / "kernel.py").write_text(
        "from numba import njit\nfrom .layout import N\n\n\n@njit(cache=True)\n"
        "def answer():\n    return N\n", encoding="utf-8")
    return tmp_path / "src"


def _answer(root, how: str) -> int:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    out = subprocess.run([sys.executable, "-c", RUN, str(root), how], capture_output=True,
                         text=True, env=env, timeout=120, check=True)
    return int(out.stdout.split()[-1])


def test_an_edit_to_a_module_the_kernel_reads_recompiles_it(tmp_path):
    for how in ("one", "keyed"):
        root = _toy(tmp_path / how, 1)
        assert _answer(root, how) == 1
        _toy(tmp_path / how, 2)                  # the kernel's own file is unchanged
        got = _answer(root, how)
        # numba alone serves the stale constant; the keyed folder recompiles
        assert got == (1 if how == "one" else 2)


def test_the_fingerprint_covers_the_kernels_folders_only(tmp_path):
    root = _toy(tmp_path, 1)
    other = root / "report"
    other.mkdir()
    (other / "page.py").write_text("X = 1\n", encoding="utf-8")
    first = kernel_fingerprint(root)
    (other / "page.py").write_text("X = 2\n", encoding="utf-8")
    assert kernel_fingerprint(root) == first       # no kernel there
    _toy(tmp_path, 3)
    assert kernel_fingerprint(root) != first


def test_the_package_sets_numbas_folder(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["MECHACELL_KERNEL_CACHE_DIR"] = str(tmp_path)
    code = ("import numba, mechacell.sim.kernel; from mechacell.jit import kernel_cache_dir;"
            "print(numba.config.CACHE_DIR == str(kernel_cache_dir()));"
            "print(numba.config.CACHE_DIR)")
    # one answer a line: the folder may hold spaces
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=120, check=True).stdout.splitlines()
    assert out[0] == "True" and out[1].startswith(str(tmp_path))
