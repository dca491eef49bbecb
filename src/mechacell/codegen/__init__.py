"""C99 export of compiled controller graphs, with test vectors, a check harness, the
system compiler and a ctypes bridge that puts the exported code in the simulator.

See ``docs/deploy.md`` for the C API and how to call it on a real-time target.
"""

from .bridge import CController
from .emit import CSource, Port, emit_c
from .export import (
    DOUBLE_TOLERANCE,
    Export,
    check_export_folder,
    check_folder_sources,
    export_c,
)
from .toolchain import CheckResult, find_compiler
from .vectors import TestVectors, closed_loop_vectors, vectors_from_inputs

__all__ = ["CSource", "Port", "emit_c", "Export", "export_c", "check_folder_sources",
           "check_export_folder",
           "DOUBLE_TOLERANCE", "CheckResult", "find_compiler", "TestVectors",
           "closed_loop_vectors", "vectors_from_inputs", "CController"]
