"""``mechacell reproduce``: every experiment of the thesis, side by side with mechacell."""

from __future__ import annotations

from pathlib import Path

import typer

from ._common import console, friendly_errors, print_json


@friendly_errors
def reproduce_cmd(profile: str = typer.Option("quick", help="quick (minutes) or full (the "
                                                            "thesis's budgets)"),
                  out: Path = typer.Option(Path("reproduce-out"), help="output folder"),
                  only: list[str] = typer.Option(None, help="run only this experiment "
                                                            "(repeatable)"),
                  json_out: bool = typer.Option(False, "--json",
                                                help="print the summary as JSON")):
    """Run the thesis's experiments; write results.json, report.html and the figures."""
    import logging

    from ..report.reproduce import reproduce

    log = logging.getLogger("mechacell.reproduce")

    def progress(name, state, res):      # on stderr, as every command's progress
        if state == "start":
            log.info(f"{name} ...")
        elif res.status == "failed":
            log.info(f"{name} failed after {res.seconds:.0f} s: {res.error}")
        else:
            ok, n = res.counts()
            log.info(f"{name} done in {res.seconds:.0f} s: {ok}/{n} numbers within "
                     "tolerance")

    results = reproduce(out, profile=profile, only=only or None, progress=progress)
    summary = {"out": str(out), "report": str(out / "report.html"),
               "results": str(out / "results.json"),
               "failed": [r.name for r in results if r.status == "failed"],
               "experiments": {r.name: {"status": r.status, "passed": r.counts()[0],
                                        "judged": r.counts()[1]} for r in results}}
    if json_out:
        print_json(summary)
    else:
        console.print(f"wrote {summary['report']} and {summary['results']}")
    if summary["failed"]:
        raise typer.Exit(1)
