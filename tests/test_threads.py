"""The thread budget of processes that share the cores (mechacell.threads), read back from
the libraries themselves (threadpoolctl's report of the loaded BLAS, torch's own count)."""

import json
import os
import subprocess
import sys

from mechacell.threads import available_cores, share_of_cores


def test_each_worker_gets_its_share_and_never_more_than_its_cap(monkeypatch):
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    cores = available_cores()
    assert share_of_cores(1) == cores
    assert share_of_cores(cores) == 1
    assert share_of_cores(10 * cores + 1) == 1       # never none
    monkeypatch.setenv("OMP_NUM_THREADS", "1")       # started as one of several
    assert share_of_cores(1) == 1
    monkeypatch.setenv("OMP_NUM_THREADS", "junk")    # not a cap: ignored
    assert share_of_cores(1) == cores


def test_the_limit_reaches_blas_and_torch_loaded_before_and_the_children():
    code = (
        "import json, os, subprocess, sys\n"
        "import numpy, torch\n"
        "from threadpoolctl import threadpool_info\n"
        "from mechacell.threads import limit_threads\n"
        "limit_threads(1)\n"
        "child = subprocess.run([sys.executable, '-c', 'import torch; "
        "print(torch.get_num_threads())'], capture_output=True, text=True).stdout\n"
        "print(json.dumps({'blas': [p['num_threads'] for p in threadpool_info()\n"
        "                           if p['user_api'] == 'blas'],\n"
        "                  'torch': torch.get_num_threads(), 'child': int(child)}))\n")
    env = {k: v for k, v in os.environ.items()
           if k not in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, check=True, timeout=120).stdout
    got = json.loads(out.strip().splitlines()[-1])
    assert got["blas"] and set(got["blas"]) == {1}
    assert got["torch"] == 1 and got["child"] == 1
