"""What ``awh export-c`` and ``spindle export-c`` share: options, the run, the report."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.table import Table

from ._common import console, print_json

OUT = typer.Option(..., "--out", help="output folder (new or empty, unless --force)")
FLOAT = typer.Option(False, "--float", help="single precision (float) instead of double")
PREFIX = typer.Option(None, "--prefix", help="prefix of the C identifiers (default: from "
                      "the controller), so two controllers link into one program")
SAMPLES = typer.Option(4000, "--samples", help="test-vector length [controller samples]")
C_CODE = typer.Option(False, "--c-code", help="run the controller's exported C (compiled "
                      "with the system compiler) in place of the Python graph")
CHECK = typer.Option(False, "--check", help="compile with the system C compiler (cc), "
                     "replay the vectors and report the largest difference")


def prepare(out: Path, name: str, prefix: str, force: bool, check: bool) -> None:
    """Refuse a taken folder, a bad prefix and a --check without compiler, before any
    work."""
    from ..codegen import check_export_folder, find_compiler
    from ..codegen.emit import check_prefix

    check_prefix(prefix)
    check_export_folder(out, name, force)
    if check:
        find_compiler()


def run(graph, vectors, ports, out: Path, name: str, prefix: str, real: str, force: bool,
        check: bool, json_out: bool) -> None:
    """Export, report; exit 1 when a double export's check misses its bound."""
    from ..codegen import export_c

    res = export_c(graph, out, vectors, name=name, prefix=prefix, real=real, force=force,
                   check=check, ports=ports)
    doc = res.as_dict()
    if json_out:
        print_json(doc)
    else:
        tab = Table(title=f"{name}: C99 ({real}) in {out}", show_header=False)
        tab.add_column("")
        tab.add_column("", overflow="fold")
        tab.add_row("files", ", ".join(Path(f).name for f in doc["files"]))
        tab.add_row("API", f"{prefix}_init, {prefix}_step"
                    + (f", {prefix}_switch" if doc["parameter_sets"] == 2 else ""))
        for note in doc["notes"]:
            tab.add_row("note", note)
        for kind in ("measurements", "references", "outputs"):
            if doc["ports"][kind]:
                tab.add_row(kind, "; ".join(doc["ports"][kind]))
        tab.add_row("period", f"{doc['dt_s'] * 1e6:g} µs")
        tab.add_row("blocks", ", ".join(doc["blocks"]))
        tab.add_row("vectors", f"{doc['vector_samples']} samples"
                    + (f", switch at {', '.join(f'{t:g}' for t in doc['switch_times_s'])} s"
                       if doc["switch_times_s"] else ""))
        if res.check is not None:
            c = res.check
            verdict = "float: measured, no bound" if res.passed is None else \
                f"{'within' if res.passed else 'OUTSIDE'} {doc['tolerance']:g}"
            tab.add_row("check", f"max |C - Python| = {c.max_abs_diff:.3g} "
                        f"({c.relative:.3g} of the output range; {verdict})")
        console.print(tab)
    if res.passed is False:
        raise typer.Exit(1)
