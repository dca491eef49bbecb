"""Long commands show progress when piped (issue 39): a timestamped line on stderr within
the first seconds of work, stdout kept for the result. Each command is stopped (Ctrl-C)
once its first line is seen: the line is what is tested, not the work."""

from __future__ import annotations

import os
import re
import selectors
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "examples" / "data"
STAMP = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d \S")
#: the first line's allowance: 10 s of work after the interpreter and the imports start
#: (a few seconds on a busy 2-core machine)
FIRST_LINE_S = 20.0


@pytest.mark.parametrize("args", [
    ["design", "spindle", "--tap-test", DATA / "tap_spindle.csv", "--rpm", "6000",
     "--depth-mm", "1", "--out", "{tmp}/design"],
    ["reproduce", "--only", "chatter", "--out", "{tmp}/rep", "--json"],
    ["ik", "train", "irb140", "--n", "400", "--search", "ga", "--trials", "3",
     "--storage", "journal:{tmp}/s.log", "--out", "{tmp}/m.npz"],
    ["spindle", "run", "--test", "1", "--controller", "pd"],
    ["piezo", "fit-hysteresis", DATA / "loop.csv", "--model", "auto", "--json"],
    ["chatter", "lobes", "--structure", ROOT / "examples" / "machining" / "benchmark_2dof.toml",
     "--teeth", "3", "--kt",
     "6e8", "--kn", "2e8", "--immersion", "0.25", "--rpm", "3000:25000:10", "--json"],
], ids=["design", "reproduce", "ik-search", "spindle-first-design", "fit-hysteresis",
        "lobes"])
def test_a_long_command_piped_says_what_it_does_at_once(tmp_path, args):
    cmd = [sys.executable, "-m", "mechacell.cli.main",
           *[str(a).format(tmp=tmp_path) for a in args]]
    env = dict(os.environ, MECHACELL_CACHE_DIR=str(tmp_path / "cache"))   # nothing cached
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                            text=True)
    first = None
    try:
        sel = selectors.DefaultSelector()
        sel.register(proc.stderr, selectors.EVENT_READ)
        while first is None and time.monotonic() - t0 < FIRST_LINE_S:
            if sel.select(timeout=0.5):
                line = proc.stderr.readline()
                if not line:
                    break                      # the command ended without a line
                if STAMP.match(line):
                    first = line
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            out, _ = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
    assert first is not None, f"no progress line on stderr within {FIRST_LINE_S} s"
    assert not STAMP.match(out or ""), "progress went to stdout"
