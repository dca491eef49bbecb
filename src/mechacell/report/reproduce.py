"""``mechacell reproduce``: run every experiment of the thesis, keep going past failures,
write ``results.json``, ``report.html`` and the figures.

An output folder is a record of experiments: a run of some of them (``only``) replaces
those experiments' results and figures and keeps the others' (each experiment says its
profile). While a run is under way the folder holds ``INCOMPLETE`` (which experiments,
since when); it goes when ``results.json`` and ``report.html`` are written, so a folder
with the marker is one whose figures may come from two runs. A folder that holds other
files than a reproduce run's is refused.
"""

from __future__ import annotations

import json
import os
import time
import traceback
from pathlib import Path

from ..errors import InputError
from ..io.files import atomic_path, check_folder, write_text_new
from .experiments import EXPERIMENTS
from .html import render_report
from .results import ExperimentResult

__all__ = ["PROFILES", "reproduce"]

PROFILES = ("quick", "full")

#: the file that marks a folder whose run has not finished
MARKER = "INCOMPLETE"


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
    out = check_folder(out_dir, "reproduce folder")
    earlier = _earlier_results(out)
    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    marker = out / MARKER
    marker.write_text(f"mechacell reproduce ({profile}) of {', '.join(names)} started "
                      f"{time.strftime('%Y-%m-%d %H:%M:%S')}, pid {os.getpid()}; not finished "
                      "(interrupted or still running): the figures may come from two runs\n")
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
        res.profile = profile
        results.append(res)
        if progress:
            progress(name, "done", res)
    ran = {r.name for r in results}
    kept = [r for r in earlier if r.name not in ran]
    order = list(EXPERIMENTS)
    merged = sorted(kept + results, key=lambda r: order.index(r.name))
    _write(merged, out)
    marker.unlink()
    return results


def _earlier_results(out: Path) -> list[ExperimentResult]:
    """The experiments an earlier run left in ``out`` (none for a new or empty folder)."""
    if not out.is_dir():
        return []
    path = out / "results.json"
    if not path.exists():
        others = [p.name for p in out.iterdir()
                  if p.name not in (MARKER, "figures", "report.html")]
        if others:
            raise InputError(f"{out} holds other files ({', '.join(sorted(others)[:3])}"
                             f"{', ...' if len(others) > 3 else ''}) and no reproduce "
                             "results; choose an empty or new folder")
        return []
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        return [ExperimentResult.from_dict(d) for d in doc["experiments"]
                if d.get("name") in EXPERIMENTS]
    except (ValueError, KeyError, TypeError) as e:
        raise InputError(f"{path} is not a mechacell results file ({e}); choose another "
                         "folder") from None


def _write(results, out: Path) -> None:
    from .. import __version__

    summary = {"experiments": len(results),
               "failed": [r.name for r in results if r.status == "failed"],
               "passed": sum(r.counts()[0] for r in results),
               "judged": sum(r.counts()[1] for r in results)}
    profiles = sorted({r.profile for r in results})
    profile = profiles[0] if len(profiles) == 1 else "mixed: " + ", ".join(
        f"{r.name} {r.profile}" for r in results)
    doc = {"mechacell": __version__, "profile": profile,
           "experiments": [r.as_dict() for r in results], "summary": summary}
    write_text_new(out / "results.json", json.dumps(doc, indent=1, default=float),
                   overwrite=True)
    with atomic_path(out / "report.html", overwrite=True) as tmp:
        render_report(results, profile, tmp, __version__)
