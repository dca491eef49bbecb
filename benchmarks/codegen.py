"""Cost of the exported C controllers: one step against the 100 µs period at 10 kHz.

For every controller of both devices: the C step's time per sample (the check harness
built with ``cc -O2``, replaying the controller's test vectors many times), its headroom
(the period over the step), and the Python graph's step on the same vectors (the
compiled graph the simulator runs, ``CompiledGraph.run``; per sample, after a warm-up
call that compiles it). This machine's CPU, not the target's: a real-time target's CPU
is usually slower, so read the headroom as an upper bound. Run:
``python benchmarks/codegen.py [--repeats 200]``.
"""

from __future__ import annotations

import argparse
import platform
import tempfile
import time

from mechacell.codegen import check_folder_sources, export_c


def _exports():
    from mechacell.scenarios.awh.campaign import AWHCampaign
    from mechacell.scenarios.awh.deploy import export_graph as awh_export
    from mechacell.scenarios.spindle.campaign import SpindleCampaign
    from mechacell.scenarios.spindle.deploy import export_graph as spindle_export

    yield "awh (3 PIDs, switching)", awh_export(AWHCampaign())
    camp = SpindleCampaign()
    for c in ("pd", "p", "cascade", "ara"):
        yield f"spindle {c}", spindle_export(camp, c)


def _python_ns(graph, vectors, repeats: int) -> float:
    cg = graph.compile()
    cg.run(vectors.meas[:10], vectors.ref[:10])          # compile outside the timing
    best = float("inf")
    for _ in range(max(3, repeats // 20)):
        t0 = time.perf_counter()
        cg.run(vectors.meas, vectors.ref)
        best = min(best, time.perf_counter() - t0)
    return 1e9 * best / vectors.n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=200, help="replays of the vectors")
    args = ap.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {platform.system()}")
    print(f"{'controller':28s} {'real':6s} {'C ns/step':>10s} {'headroom':>9s} "
          f"{'Python ns/step':>15s} {'Python/C':>9s}")
    for label, (graph, vectors, ports) in _exports():
        py = _python_ns(graph, vectors, args.repeats)
        for real in ("double", "float"):
            with tempfile.TemporaryDirectory() as tmp:
                export_c(graph, tmp, vectors, name="bench", prefix="bench", real=real,
                         ports=ports)
                res = check_folder_sources(tmp, "bench", repeats=args.repeats)
            c_ns = res.ns_per_step
            print(f"{label:28s} {real:6s} {c_ns:10.1f} {1e5 / c_ns:8.0f}x {py:15.1f} "
                  f"{py / c_ns:8.1f}x")


if __name__ == "__main__":
    main()
