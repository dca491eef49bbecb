"""The thesis's numbers live in ``data/thesis/*.toml``, never typed into the code.

A number the thesis publishes is a target to reach by modelling; where code needs it (a
comparison, a calibration point, a step set-point) it reads the data file. This test
scans every numeric literal of the package's source and fails on one that equals a
distinctive published number (three or more significant digits: 493.8, 4.93, 185.2;
round values such as 80 Hz or 0.3 are too common to tell apart and are not scanned).
"""

import ast
import tomllib
from pathlib import Path

import mechacell

ROOT = Path(mechacell.__file__).parent

#: literals that equal a published number by design, each with its reason
ALLOWED = {
    ("scenarios/spindle/bench/calibrate.py", 22.5):
        "a selection threshold, not a target: the amplifier's output resistance is fitted "
        "to the monitor rows driven at or below 22.5 V (the small-signal rows)",
}


def _significant_digits(v: float) -> int:
    mantissa = f"{v:.15g}".split("e")[0].replace("-", "").replace(".", "").strip("0")
    return len(mantissa)


def _published() -> set[float]:
    found = set()

    def walk(o):
        if isinstance(o, dict):
            for v in o.values():
                walk(v)
        elif isinstance(o, list):
            for v in o:
                walk(v)
        elif isinstance(o, int | float) and not isinstance(o, bool):
            if _significant_digits(float(o)) >= 3:
                found.add(float(o))

    for f in (ROOT / "data" / "thesis").glob("*.toml"):
        walk(tomllib.loads(f.read_text(encoding="utf-8")))
    return found


def test_no_published_number_is_typed_in_the_code():
    published = _published()
    assert len(published) > 100            # the scan sees the tables
    hits = set()
    for path in ROOT.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (isinstance(node, ast.Constant) and isinstance(node.value, int | float)
                    and not isinstance(node.value, bool)
                    and float(node.value) in published):
                hits.add((path.relative_to(ROOT).as_posix(), float(node.value)))
    new = sorted(hits - set(ALLOWED))
    assert not new, ("published numbers typed in the code (read them from data/thesis, or "
                     f"add a reason to ALLOWED): {new}")
    assert not set(ALLOWED) - hits, "an ALLOWED entry no longer occurs; remove it"


def test_claims_name_their_source_and_tolerance():
    from mechacell.io.thesis import thesis_claims

    claims = thesis_claims()
    assert {"awh_scheme_gap", "awh_workspace_theta_x", "creep_drift_16s_log_law"} <= set(claims)
    for c in claims.values():
        assert c.source and c.tolerance >= 0 and c.unit
