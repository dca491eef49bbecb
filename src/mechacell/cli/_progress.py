"""How long work shows progress, the one convention of every command.

The library reports its stages through the standard ``logging`` module (logger
``mechacell``, level INFO: "tuning the P/PD controller", "lobes at 31 speeds", ...), so a
program that imports it decides where they go. The command line sends them to stderr, as
they happen: on a terminal through rich (dim time, then the line); piped or logged as plain
lines, each prefixed with an ISO timestamp and flushed at once. stdout keeps only the
result, so ``--json`` output stays one JSON object whatever the progress says.
"""

from __future__ import annotations

import logging
import sys
import time

__all__ = ["setup_progress", "ProgressHandler"]


class ProgressHandler(logging.Handler):
    """Writes each record to the stderr of the moment (a test runner swaps it per call):
    through rich on a terminal, as a timestamped plain line elsewhere."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            message = record.getMessage()
            stream = sys.stderr
            if stream.isatty():
                from ._common import err_console

                err_console.print(f"{time.strftime('%H:%M:%S')} {message}", style="dim",
                                  highlight=False)
            else:
                stamp = time.strftime("%Y-%m-%dT%H:%M:%S", time.localtime(record.created))
                stream.write(f"{stamp} {message}\n")
                stream.flush()
        except Exception:  # noqa: BLE001 - progress must never break the work
            self.handleError(record)


def setup_progress() -> None:
    """Route the library's progress to stderr (once per process)."""
    log = logging.getLogger("mechacell")
    if not any(isinstance(h, ProgressHandler) for h in log.handlers):
        log.addHandler(ProgressHandler())
    log.setLevel(logging.INFO)
    log.propagate = False
