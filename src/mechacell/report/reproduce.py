"""``mechacell reproduce``: run every experiment of the thesis, keep going past failures,
write ``results.json``, ``report.html`` and the figures."""

from __future__ import annotations

import json
import time
import traceback
from pathlib import Path

from ..errors import InputError
from .experiments import EXPERIMENTS
from .html import render_report
from .results import ExperimentResult

__all__ = ["PROFILES", "reproduce"]

PROFILES = ("quick", "full")


def reproduce(out_dir: str | Path, *, profile: str = "quick", only=None,
              progress=None) -> list[ExperimentResult]:
    """Run the experiments (all, or the names in ``only``) into ``out_dir``.

    ``progress(name, state, result)`` is called before (``state="start"``) and after
    (``"done"``) each experiment. An experiment that raises is recorded as failed with
    its error and the others still run.
    """
    if profile not in PROFILES:
        raise InputError(f"profile must be one of {', '.join(PROFILES)}, got {profile!r}")
    names = list(EXPERIMENTS) if not only else list(only)
    unknown = [n for n in names if n not in EXPERIMENTS]
    if unknown:
        raise InputError(f"unknown experiment {', '.join(unknown)}; choose from "
                         f"{', '.join(EXPERIMENTS)}")
    out = Path(out_dir)
    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    results = []
    for name in names:
        if progress:
            progress(name, "start", None)
        t0 = time.perf_counter()
        try:
            res = EXPERIMENTS[name](profile, fig_dir)
        except Exception as e:  # noqa: BLE001 - one failing experiment must not stop the rest
            res = ExperimentResult(name, name, status="failed",
                                   error=f"{type(e).__name__}: {e}")
            res.notes.append(traceback.format_exc(limit=3))
        res.seconds = time.perf_counter() - t0
        results.append(res)
        if progress:
            progress(name, "done", res)
    _write(results, profile, out)
    return results


def _write(results, profile, out: Path) -> None:
    from .. import __version__

    summary = {"experiments": len(results),
               "failed": [r.name for r in results if r.status == "failed"],
               "passed": sum(r.counts()[0] for r in results),
               "judged": sum(r.counts()[1] for r in results)}
    doc = {"mechacell": __version__, "profile": profile,
           "experiments": [r.as_dict() for r in results], "summary": summary}
    (out / "results.json").write_text(json.dumps(doc, indent=1, default=float))
    render_report(results, profile, out / "report.html", __version__)
