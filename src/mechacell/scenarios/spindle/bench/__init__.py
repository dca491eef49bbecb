"""The bench twins (thesis Chapter 5) beside Tables 6, 8, 10 and 11, split by job:
``graphs`` (the thesis's P and PD), ``runners`` (one test, amplitude steps, coupling),
``thesis`` (the measured tables), ``tables`` (comparison rows, Markdown) and ``calibrate``
(``python -m mechacell.scenarios.spindle.bench`` redoes the calibrations that
``data/devices/spindle_benches.toml`` records and prints the fitted values).
"""

from .graphs import PD_FILTER_N, bench_graph
from .runners import BenchResult, run_bench, run_coupling_test, run_step_test, run_thesis_test
from .tables import (
    all_rows,
    amplifier_monitor_ratio,
    bench_markdown,
    bench_rows,
    coupling_rows,
    readings,
    step_rows,
)
from .thesis import bench_tests, coupling_tests, step_tests

__all__ = ["BenchResult", "readings", "bench_graph", "run_bench", "run_thesis_test",
           "step_tests", "run_step_test", "step_rows", "all_rows",
           "run_coupling_test", "bench_rows", "coupling_rows", "bench_tests",
           "coupling_tests", "bench_markdown", "amplifier_monitor_ratio", "PD_FILTER_N"]
