"""Long commands show progress when piped (issue 39): a timestamped line on stderr within
the first seconds of work, stdout kept for the result. Each command is stopped (Ctrl-C)
once its first line is seen: the line is what is tested, not the work, and the stop: it
must end the command at once, with Ctrl-C's exit code, however busy it is."""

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

from mechacell.errors import EXIT_INTERRUPTED

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "examples" / "data"
STAMP = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d \S")
#: the first line's allowance: 10 s of work after the interpreter and the imports start
#: (a few seconds on a busy 2-core machine)
FIRST_LINE_S = 20.0
#: Ctrl-C's allowance: measured 0.3-3 s on a busy 2-core machine, a cold kernel cache
#: included; before the fix of issue 41 a cold ``chatter lobes`` ran on for minutes
STOP_S = 30.0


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
        ended = proc.poll() is not None
        proc.send_signal(signal.SIGINT)
        t_stop = time.monotonic()
        try:
            out, _ = proc.communicate(timeout=STOP_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
        stop_s = time.monotonic() - t_stop
    assert first is not None, f"no progress line on stderr within {FIRST_LINE_S} s"
    assert not STAMP.match(out or ""), "progress went to stdout"
    assert stop_s < STOP_S, f"still running {STOP_S} s after Ctrl-C"
    assert ended or proc.returncode == EXIT_INTERRUPTED


#: a C library's callback into Python that a Ctrl-C lands in (llvmlite's, as numba
#: compiles): the interrupt is dropped there, and without mechacell.interrupts the
#: script sleeps on and says "ran on"
DROPPED = """
import _thread, ctypes, time
from mechacell.interrupts import interrupts_delivered

def callback():
    _thread.interrupt_main()      # Ctrl-C, raised at the callback's next bytecode
    time.sleep(0.01)

with interrupts_delivered():
    try:
        ctypes.CFUNCTYPE(None)(callback)()
        time.sleep(5)
        print("ran on")
    except KeyboardInterrupt:
        print("stopped")
"""


@pytest.mark.parametrize("delivered", [True, False])
def test_a_ctrl_c_a_callback_drops_comes_again(delivered):
    script = DROPPED if delivered else DROPPED.replace("interrupts_delivered()",
                                                       "open(__file__)")
    t0 = time.monotonic()
    run = subprocess.run([sys.executable, "-c", script.replace("__file__", repr(__file__))],
                         capture_output=True, text=True, timeout=60)
    assert "KeyboardInterrupt" in run.stderr or delivered    # the oracle: Python drops it
    assert run.stdout.strip() == ("stopped" if delivered else "ran on")
    if delivered:
        assert time.monotonic() - t0 < 4 and "Traceback" not in run.stderr
