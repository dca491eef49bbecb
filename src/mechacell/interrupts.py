"""Ctrl-C (and a stop request) that ends a process whatever it is doing.

Python raises ``KeyboardInterrupt`` at the main thread's next bytecode. Where that
bytecode is a C library's callback into Python (llvmlite calls one as numba writes a
compiled kernel to its cache), the exception cannot leave the callback: Python prints
"Exception ignored" with a traceback and the process runs on as if no key was pressed
(measured: a cold-cache ``chatter lobes`` ran two more minutes after Ctrl-C, a search
worker ran its trial on until killed). Within :func:`interrupts_delivered` such a
dropped interrupt is delivered again instead, silently, so that it lands in the
process's own code.
"""

from __future__ import annotations

import _thread
import contextlib
import signal
import sys
import threading

__all__ = ["interrupts_delivered"]


@contextlib.contextmanager
def interrupts_delivered(signum: int = signal.SIGINT):
    """Within the block, a ``KeyboardInterrupt`` that a callback dropped comes again as
    the signal ``signum`` (whose handler raises it: SIGINT's default one, or the
    caller's) at the next bytecode outside the callback; any other unraisable error
    goes on to the previous hook."""
    previous = sys.unraisablehook

    def hook(unraisable):
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            # from another thread, a moment later: raised here, in the hook, it would be
            # dropped again
            threading.Timer(0.05, _signal_main, (signum,)).start()
        else:
            previous(unraisable)

    sys.unraisablehook = hook
    try:
        yield
    finally:
        sys.unraisablehook = previous


def _signal_main(signum: int) -> None:
    """``signum`` to the main thread as a signal (a wait or a sleep there ends, as at
    the first one), or where there are no thread signals (Windows) as a simulated one."""
    if sys.platform == "win32":
        _thread.interrupt_main(signum)
    else:
        signal.pthread_kill(threading.main_thread().ident, signum)
