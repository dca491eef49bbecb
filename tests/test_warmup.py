"""Compiling the kernels ahead (mechacell.warmup, ``mechacell cache warm``)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from mechacell.cli.main import app
from mechacell.warmup import TASKS

#: a kernel of each family, as numba names its cache index (module.function)
KERNELS = ("kernel.run_loop", "fdm_kernel._multipliers", "timedomain._mill",
           "boucwen_kernel.bw_run", "dh_kernel.dh_last", "kernels.graph_step")


@pytest.mark.slow
def test_warm_fills_an_empty_kernel_cache(tmp_path):
    """On an empty cache folder every family is compiled, in two processes, and numba's
    index of a kernel of each is on disk afterwards (numba's own files: what the next
    process loads instead of compiling)."""
    env = dict(os.environ, MECHACELL_KERNEL_CACHE_DIR=str(tmp_path))
    res = subprocess.run([sys.executable, "-m", "mechacell.cli.main", "cache", "warm",
                          "--json"], capture_output=True, text=True, env=env, timeout=600)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert list(out["seconds"]) == [t.name for t in TASKS] and out["processes"] == 2
    indexes = [p.name for p in tmp_path.rglob("*.nbi")]
    for kernel in KERNELS:
        assert any(name.startswith(kernel + "-") for name in indexes), kernel
    # every family's progress line, on stderr, stdout one JSON object
    assert all(t.name in res.stderr for t in TASKS)


def test_warm_refuses_no_processes():
    res = CliRunner().invoke(app, ["cache", "warm", "--processes", "0"])
    assert res.exit_code == 2 and "--processes" in res.output
