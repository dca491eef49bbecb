"""Compile the compiled kernels ahead of their first use, several processes at once.

numba compiles a kernel the first time it is called with given types and keeps the
machine code on disk (:mod:`mechacell.jit`: a folder per version of the code). A fresh
install, or any edit to a package that compiles, therefore makes the next commands pay
the compilation, about a minute in all (the sampled loop under each of its drives, the
lobes' step products, the hysteresis and robot kernels), and processes that start at
once (a parallel test run, a search's workers) each compile the same kernels side by
side. :func:`warm` runs one small case of each family in its own process, ``processes``
at a time, through the same public calls the commands make, so that the kernels are
compiled with the types the commands use; what is already on disk is only loaded.
``mechacell cache warm`` is the command.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass

from .children import die_with_parent
from .errors import require_int
from .jit import kernel_cache_dir
from .threads import limit_threads

__all__ = ["WarmTask", "TASKS", "warm"]

_log = logging.getLogger("mechacell.warmup")


# each task imports what it runs: it runs in a process of its own, which loads only that

def _spindle_loop() -> None:
    from .scenarios.spindle.campaign import SpindleCampaign

    SpindleCampaign().run("pd", 1)


def _holder_loop() -> None:
    from .scenarios.awh.campaign import AWHCampaign

    AWHCampaign().run_test(5)


def _cut_loop() -> None:
    from .machining.files import default_process
    from .scenarios.spindle.campaign import SpindleCampaign
    from .scenarios.spindle.chatter import spindle_milling_loop

    loop = spindle_milling_loop(SpindleCampaign(), "active", "pd")
    loop.simulate(default_process("spindle-demo"), 6000.0, 0.5e-3, periods=20)


def _lobes(method: str) -> Callable[[], None]:
    def run() -> None:
        from .machining.files import default_process
        from .machining.stability import lobes
        from .scenarios.spindle.campaign import SpindleCampaign
        from .scenarios.spindle.chatter import spindle_structures

        s = spindle_structures(("pd",), SpindleCampaign())["active (pd)"]
        lobes(s, default_process("spindle-demo"), [3000.0, 6000.0], method)
    return run


def _time_domain() -> None:
    from .machining.files import default_process
    from .machining.timedomain import simulate_milling
    from .scenarios.spindle.campaign import SpindleCampaign
    from .scenarios.spindle.chatter import spindle_structures

    s = spindle_structures(("pd",), SpindleCampaign())["absent"]
    simulate_milling(s, default_process("spindle-demo"), 6000.0, 0.5e-3, periods=20)


def _hysteresis() -> None:
    import numpy as np

    from .piezo.amplifier import Amplifier
    from .piezo.hysteresis import BoucWen
    from .piezo.prandtl_ishlinskii import PIModel, PrandtlIshlinskii

    t = np.arange(0.0, 0.05, 1e-4)
    v = 75.0 + 75.0 * np.sin(2 * np.pi * 20.0 * t)
    bw = BoucWen(1.0, -0.3, 0.02, -0.01, 1.0, tau=1e-4)  # any loop: only the types count
    bw.inverse(bw.run(v, 1e-4)[0], 1e-4)
    pi = PIModel("pi-rate", PrandtlIshlinskii(np.linspace(0.0, 50.0, 6), np.full(6, 1e-8)),
                 c2=1e-12, tau=1e-4, v_range=(0.0, 150.0))
    pi.inverse(pi.run(v, 1e-4), 1e-4)
    Amplifier(gain=10.0, offset=50.0, v_min=-20.0, v_max=120.0, peak_current=0.05,
              output_resistance=5.0).run(v / 10.0, 1e-4, 1e-5)


def _robots() -> None:
    import numpy as np

    from .robotics import load_robot
    from .robotics.dh_kernel import dh_last

    rb = load_robot("irb140")
    q = np.zeros((4, rb.n_joints))
    # the kernel itself: a process's first Robot.fk calls go through NumPy
    dh_last(*rb.dh_arrays, q)
    rb.jacobian(q)


@dataclass(frozen=True)
class WarmTask:
    """One family of kernels and the small case that compiles it."""

    name: str
    run: Callable[[], None]


#: longest first, so that the processes finish together
TASKS = (WarmTask("the sampled loop, recorded drive", _spindle_loop),
         WarmTask("stability lobes, sdm", _lobes("sdm")),
         WarmTask("stability lobes, zoa", _lobes("zoa")),
         WarmTask("the sampled loop, cutting drive", _cut_loop),
         WarmTask("the holder's loop", _holder_loop),
         WarmTask("linear time domain", _time_domain),
         WarmTask("hysteresis", _hysteresis),
         WarmTask("robot kinematics", _robots))


def _start(parent_pid: int) -> None:
    die_with_parent(parent_pid)
    # Ctrl-C reaches every process of the terminal: the parent stops the pool
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    limit_threads(1)        # compilation is one thread's work; the others compile beside


def _timed(index: int) -> tuple[int, float]:
    t0 = time.perf_counter()
    TASKS[index].run()
    return index, time.perf_counter() - t0


def warm(processes: int = 2) -> dict:
    """Compile every kernel family of :data:`TASKS` in ``processes`` processes, saying
    on the ``mechacell`` logger as each ends. Returns the cache folder, the processes
    and each task's seconds (compiling, or loading what was on disk)."""
    processes = require_int("processes", processes, low=1)
    folder = str(kernel_cache_dir())
    _log.info(f"compiling {len(TASKS)} kernel families in {processes} processes into "
              f"{folder}")
    seconds = {}
    # spawned, not forked: a fork of a process whose threads hold locks can hang
    ctx = mp.get_context("spawn")
    pool = ctx.Pool(min(processes, len(TASKS)), initializer=_start,
                    initargs=(os.getpid(),))
    try:
        for index, took in pool.imap_unordered(_timed, range(len(TASKS))):
            name = TASKS[index].name
            seconds[name] = round(took, 2)
            _log.info(f"{name}: {took:.1f} s")
        pool.close()
    finally:
        pool.terminate()    # at once on Ctrl-C or a failed task; a no-op once closed
        pool.join()
    return {"dir": folder, "processes": processes,
            "seconds": {t.name: seconds[t.name] for t in TASKS}}
