"""The system C compiler: find it, build the check harness or a shared library, and run
the harness on the test vectors.

The compiler is found at run time: ``$CC`` if set, else ``cc``, ``gcc`` or ``clang`` on
the ``PATH``. Code is built with ``-std=c99 -O2`` and no fast-math, so the arithmetic is
IEEE's, as the Python kernels'; warnings are on, and the project's tests add ``-Werror``.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from ..errors import ToolchainError

__all__ = ["find_compiler", "compile_c", "CheckResult", "run_harness", "C_FLAGS"]

C_FLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic")
_TIMEOUT_S = 300


def find_compiler() -> list[str]:
    """The compiler's command line (``$CC`` may hold several words)."""
    env = os.environ.get("CC", "").strip()
    if env:
        words = shlex.split(env)
        if shutil.which(words[0]) is None:
            raise ToolchainError(f"CC={env!r}, but {words[0]!r} is not on the PATH")
        return words
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return [path]
    raise ToolchainError("no C compiler found (tried $CC, cc, gcc, clang); install one "
                         "(e.g. apt install gcc) or set CC")


def compile_c(sources, output: Path, *, shared: bool = False, extra=()) -> Path:
    """Compile ``sources`` into ``output`` (an executable, or a shared library).

    Parameters
    ----------
    sources : the ``.c`` files.
    output : the file to build.
    shared : build a shared library (``-shared -fPIC``) for :mod:`ctypes`.
    extra : more flags (``-Werror`` in the tests).

    Returns
    -------
    Path : ``output``.
    """
    cmd = [*find_compiler(), *C_FLAGS, *extra]
    if shared:
        cmd += ["-shared", "-fPIC"]
    cmd += ["-o", str(output), *[str(s) for s in sources], "-lm"]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        raise ToolchainError(f"the C compiler took more than {_TIMEOUT_S} s") from None
    except OSError as e:
        raise ToolchainError(f"cannot run the C compiler {cmd[0]}: {e}") from None
    if done.returncode != 0:
        lines = (done.stderr or done.stdout).strip().splitlines()
        said = " | ".join(lines[:6]) or "no message"
        raise ToolchainError(f"the exported C did not compile ({cmd[0]} exited "
                             f"{done.returncode}): {said}")
    return Path(output)


@dataclass(frozen=True)
class CheckResult:
    """The harness's replay: largest |C - Python| over the vectors, the largest output
    magnitude, and ``relative``: the largest of each output's difference over its range
    (max - min over the vectors), the measure the acceptance bound is on."""

    samples: int
    max_abs_diff: float
    max_abs_out: float
    relative: float
    worst_sample: int
    worst_output: int
    ns_per_step: float | None = None

    def as_dict(self) -> dict:
        out = {"samples": self.samples, "max_abs_diff": self.max_abs_diff,
               "max_abs_out": self.max_abs_out, "relative_to_range": self.relative,
               "worst_sample": self.worst_sample, "worst_output": self.worst_output}
        if self.ns_per_step is not None:
            out["ns_per_step"] = self.ns_per_step
        return out


def run_harness(exe: Path, vectors: Path, repeats: int = 0) -> CheckResult:
    """Run a built harness on ``vectors``; ``repeats > 0`` also times the step."""
    cmd = [str(exe), str(vectors)] + (["--time", str(int(repeats))] if repeats else [])
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        raise ToolchainError(f"the check harness took more than {_TIMEOUT_S} s") from None
    if done.returncode != 0:
        raise ToolchainError(f"the check harness failed (exit {done.returncode}): "
                             f"{done.stderr.strip()[:300]}")
    words = done.stdout.split()
    vals = dict(zip(words[::2], words[1::2], strict=False))
    try:
        return CheckResult(int(vals["samples"]), float(vals["max_abs_diff"]),
                           float(vals["max_abs_out"]), float(vals["relative_to_range"]),
                           int(vals["worst_sample"]),
                           int(vals["worst_output"]),
                           float(vals["ns_per_step"]) if "ns_per_step" in vals else None)
    except (KeyError, ValueError):
        raise ToolchainError(f"the check harness printed {done.stdout.strip()[:200]!r}, not "
                             "its result line") from None
