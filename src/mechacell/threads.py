"""How many threads the numeric libraries of one process may start, so that processes that
share a machine do not oversubscribe its cores.

OpenBLAS (numpy, scipy) and torch's OpenMP pool each start one thread per core in every
process, and their threads spin while they wait. Processes side by side on the same cores
then fight: measured on a 2-core machine, two processes side by side each took 41 s for
800 eigenvalue problems of 110×110 that one thread each did in 3.5 s, and 150 s for a
small network's 60 epochs (9-40-40-1, batches of 256) that one thread each trained in
1.7 s. Whoever starts several workers on one machine (the hyperparameter search, a test
run in parallel) gives each its share of the cores.
"""

from __future__ import annotations

import os
import sys

__all__ = ["available_cores", "share_of_cores", "limit_threads"]

# read by OpenBLAS, MKL and OpenMP (torch's pool) when they load, in this process and in
# every process it starts
_POOL_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def available_cores() -> int:
    """The cores this process may run on (its affinity where the system has one)."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except AttributeError:             # macOS, Windows: no affinity call
        return os.cpu_count() or 1


def share_of_cores(workers: int) -> int:
    """Threads for each of ``workers`` processes sharing this process's cores (at least
    1): its cores, or the cap it was started under (``OMP_NUM_THREADS``) where lower, as
    a process that is itself one of several has only its own share to hand on."""
    budget = available_cores()
    cap = os.environ.get("OMP_NUM_THREADS", "")
    if cap.isdigit() and int(cap) > 0:
        budget = min(budget, int(cap))
    return max(1, budget // max(1, int(workers)))


def limit_threads(threads: int) -> None:
    """Cap this process's BLAS and OpenMP pools at ``threads``, those loaded already and
    those loaded later, and the pools of the processes it starts from now on."""
    from threadpoolctl import threadpool_limits

    threads = max(1, int(threads))
    for name in _POOL_VARIABLES:
        os.environ[name] = str(threads)
    threadpool_limits(threads)
    # torch sizes its pool from OMP_NUM_THREADS when it loads; loaded already, it is told
    # (importing it here would cost seconds to a process that never trains)
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(threads)
