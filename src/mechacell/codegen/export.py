"""Write an exported controller to a folder, and check it against its test vectors.

A folder gets four files: ``NAME.h`` and ``NAME.c`` (the controller), ``NAME_vectors.csv``
(inputs and the Python graph's outputs) and ``NAME_check.c`` (the harness that replays
them). A folder that exists and holds other files is refused unless ``force``; each file
is written whole or not at all (:mod:`mechacell.io.files`).
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError, ToolchainError
from ..io.files import check_output_folder, write_text_new
from .emit import CSource, emit_c
from .harness import harness_c
from .toolchain import CheckResult, compile_c, run_harness
from .vectors import TestVectors

__all__ = ["Export", "export_c", "check_folder_sources", "check_export_folder",
           "export_files", "DOUBLE_TOLERANCE"]

#: the acceptance bound of a double export: |C - Python| <= this share of the largest
#: output over the vectors (the two differ only by the compiler's rounding)
DOUBLE_TOLERANCE = 1e-12


@dataclass(frozen=True)
class Export:
    """What :func:`export_c` wrote, and the check's result when one ran."""

    folder: Path
    files: list[Path]
    source: CSource
    samples: int
    check: CheckResult | None = None

    @property
    def passed(self) -> bool | None:
        """Whether a double export met :data:`DOUBLE_TOLERANCE` (``None``: no check, or a
        float export, whose difference is measured, not judged)."""
        if self.check is None or self.source.real != "double":
            return None
        return self.check.relative <= DOUBLE_TOLERANCE

    def as_dict(self) -> dict:
        s = self.source
        return {"folder": str(self.folder), "files": [str(p) for p in self.files],
                "name": s.name, "prefix": s.prefix, "real": s.real, "dt_s": s.dt,
                "n_meas": s.n_meas, "n_ref": s.n_ref, "n_out": s.n_out, "blocks": s.blocks,
                "parameter_sets": 2 if s.switchable else 1,
                "switch_times_s": list(s.switch_times), "vector_samples": self.samples,
                "ports": {k: [p.text() for p in v] for k, v in s.ports.items()},
                "notes": list(s.notes),
                "check": None if self.check is None else self.check.as_dict(),
                "tolerance": DOUBLE_TOLERANCE if s.real == "double" else None,
                "passed": self.passed}


def export_files(name: str) -> list[str]:
    """The file names an export of ``name`` writes."""
    return [f"{name}.h", f"{name}.c", f"{name}_vectors.csv", f"{name}_check.c"]


def check_export_folder(folder, name: str, force: bool = False) -> Path:
    """``folder`` if an export of ``name`` may be written there: new, empty, or (with
    ``force``) holding files, none of the export's names a folder. Creates nothing."""
    return check_output_folder(folder, export_files(name), force)


def export_c(graph, folder, vectors: TestVectors, *, name: str = "controller",
             prefix: str = "mc", real: str = "double", force: bool = False,
             check: bool = False, ports=None) -> Export:
    """Export ``graph`` to C in ``folder`` with its test vectors and harness.

    Parameters
    ----------
    graph : a controller graph (compiled or not).
    folder : the output folder (new or empty, unless ``force``).
    vectors : the test vectors (:mod:`.vectors`) of this graph.
    name, prefix, real : see :func:`~.emit.emit_c`.
    force : replace the export's files in a folder that holds files.
    check : compile the harness with the system compiler and replay the vectors.
    ports : ``{"measurements": [...], "references": [...], "outputs": [...]}`` names and
        units for the header, and ``"notes"``: sentences for it.

    Returns
    -------
    Export
    """

    ports = ports or {}
    src = emit_c(graph, name=name, prefix=prefix, real=real,
                 measurements=ports.get("measurements"), references=ports.get("references"),
                 outputs=ports.get("outputs"), notes=ports.get("notes", ()))
    if vectors.meas.shape[1] != src.n_meas or vectors.out.shape[1] != src.n_out or \
            vectors.ref.shape[1] != src.n_ref:
        raise InputError("the test vectors' columns do not match the graph's inputs and "
                         "outputs")
    if src.switchable and vectors.sets is None:
        raise InputError("the graph has parameter sets: its vectors need the set column")
    texts = dict(zip(export_files(name), (src.header, src.source, vectors.csv_text(),
                                          harness_c(src)), strict=True))
    folder = check_output_folder(folder, texts, force)
    folder.mkdir(parents=True, exist_ok=True)
    files = [write_text_new(folder / fn, text, overwrite=force) for fn, text in texts.items()]
    try:
        result = check_folder_sources(folder, name) if check else None
    except ToolchainError as e:
        # the export is whole and correct: only its check could not run or build
        raise ToolchainError(f"{e}; the exported files are kept in {folder}, and a rerun "
                             "replaces them only when allowed to (force)",
                             parameter="force") from None
    return Export(folder, files, src, vectors.n, result)


def check_folder_sources(folder, name: str, *, repeats: int = 0, extra=()) -> CheckResult:
    """Build ``folder/NAME_check.c`` with ``NAME.c`` (in a scratch folder) and replay
    ``NAME_vectors.csv``; ``repeats`` > 0 also times the step."""
    folder = Path(folder)
    for fn in (f"{name}.c", f"{name}.h", f"{name}_check.c", f"{name}_vectors.csv"):
        if not (folder / fn).is_file():
            raise InputError(f"{folder / fn} is missing; export the controller first")
    with tempfile.TemporaryDirectory(prefix="mechacell-c-") as tmp:
        exe = compile_c([folder / f"{name}_check.c", folder / f"{name}.c"],
                        Path(tmp) / f"{name}_check", extra=extra)
        return run_harness(exe, folder / f"{name}_vectors.csv", repeats)
