"""numba's ``njit``, with its on-disk cache keyed to the compiled code.

numba's own cache checks only the file of the function it caches, yet a kernel compiles
the kernels it calls from other files into itself (the loop the milling force's drive of
``machining/cut_drive.py``, the graph the PID of ``control/kernels.py``): after an edit
there, the old machine code would be served, and numba freezes the constants a kernel
reads from another module (``sim/layout.py``'s offsets) into the code. Here the cache
folder is named by a hash of every module in a package that compiles with numba
(``sim``, ``control``, ``piezo``, ...: the kernels and every module they can read), so
an edit to one of them starts a fresh folder and recompiles; an unchanged tree finds its
folder again. The folder is ``$MECHACELL_KERNEL_CACHE_DIR/<hash>``, else
``$XDG_CACHE_HOME/mechacell-kernels/<hash>`` (by default under ``~/.cache``): apart from
the design cache, which a test run keeps to itself, as machine code keyed by its source
is safe to share. ``$NUMBA_CACHE_DIR``, where set, is left to rule (numba's own
behaviour, for whoever manages the cache by hand).

Every module that compiles takes ``njit`` from here, never from numba directly, so that
the folder is set before the first function is decorated (numba picks the folder then);
``overload`` (numba's, for the compiled loop's hooks, :mod:`mechacell.sim.drive`) comes
from here too, so that a drive's module sets the folder before anything compiles.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba
from numba import config, njit
from numba.extending import overload

__all__ = ["njit", "overload", "kernel_fingerprint", "kernel_cache_dir"]


def kernel_fingerprint(root: Path | None = None) -> str:
    """SHA-256 over numba's version and every module (relative path and bytes, sorted) of
    the folders under ``root`` (the package) that hold a module compiling with numba."""
    root = Path(root) if root is not None else Path(__file__).resolve().parent
    texts = {p: p.read_bytes() for p in sorted(root.rglob("*.py"))}
    folders = {p.parent for p, text in texts.items()
               if b"numba" in text or b"jit import njit" in text}
    h = hashlib.sha256(numba.__version__.encode())
    for path, text in texts.items():
        if path.parent in folders:
            h.update(path.relative_to(root).as_posix().encode() + b"\0" + text + b"\0")
    return h.hexdigest()


def kernel_cache_dir() -> Path:
    """The folder of this code's compiled kernels (see the module's docstring)."""
    base = os.environ.get("MECHACELL_KERNEL_CACHE_DIR")
    if not base:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") \
            / "mechacell-kernels"
    return Path(base) / kernel_fingerprint()[:16]


if not os.environ.get("NUMBA_CACHE_DIR"):
    config.CACHE_DIR = str(kernel_cache_dir())
