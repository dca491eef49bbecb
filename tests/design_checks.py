"""The conformance checks every :class:`~mechacell.scenarios.pipeline.DeviceDesign` must
pass, as scikit-learn's ``estimator_checks`` for its estimators: each check takes a
designed device and raises ``AssertionError`` naming what broke.

What a check compares against is known another way than through the record's own
methods: the usages recomputed from the budget's lines and limits as ``design.json``
prints them (the budget's definition, :mod:`mechacell.scenarios.spindle.budget`), the
gain from the configurations' lowest depths, the device file read back by ``tomllib`` and
the device's own loader, the catalogue's names of the ids. These are consistency checks
of the record's contract, not of the physics (the budget's and the lobes' own tests hold
those against closed forms and independent solvers)."""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np

from mechacell.notes import Note, declared
from mechacell.piezo.catalog import load_actuator, load_amplifier
from mechacell.scenarios.pipeline import DESIGN_KEYS, LIMITS, DeviceDesign

#: each limit's key in design.json's budget limits (in the lines' units)
_LIMIT_KEYS = {"stroke": "stroke_um", "voltage": "voltage_v", "current": "current_ma",
               "current_rms": "current_rms_ma", "current_step": "current_step_v",
               "force": "force_n", "tension": "tension_n"}


def _fail(check: str, why: str):
    raise AssertionError(f"{check}: {why}")


def check_declares_interface(d):
    if not isinstance(d, DeviceDesign):
        _fail("interface", f"{type(d).__name__} is not a DeviceDesign")
    for name in ("title", "measured", "command", "contained", "structure_role"):
        v = getattr(type(d), name, None)
        if not (isinstance(v, str) and v):
            _fail("interface", f"{name} is not a non-empty string")


def check_json_layout(d):
    out = d.as_dict()
    if tuple(out) != DESIGN_KEYS:
        _fail("design.json", f"keys {tuple(out)}, not {DESIGN_KEYS}")
    again = json.loads(json.dumps(out, default=float))
    if tuple(again) != DESIGN_KEYS:
        _fail("design.json", "does not survive JSON")
    dev = out["device"]
    if not all(isinstance(dev.get(k), str) and dev[k] for k in ("name", "actuator",
                                                                "amplifier")):
        _fail("design.json", "device lacks its name, actuator or amplifier")
    cut = out["cut"]
    if (cut["rpm"], cut["depth_mm"]) != (d.rpm, d.depth_m * 1e3):
        _fail("design.json", f"the cut says {cut['rpm']} rpm, {cut['depth_mm']} mm")


def check_notes_are_records(d):
    for n in d.notes:
        if not isinstance(n, Note):
            _fail("notes", f"{n!r} is not a Note")
        if declared(n.code) is not n.kind:
            _fail("notes", f"{n.code!r} is not a declared kind")
    out = d.as_dict()
    if "note_records" not in out:
        _fail("design.json", "no note_records")
    if out["notes"] != [n.text for n in d.notes]:
        _fail("notes", "design.json's sentences are not the notes' texts")
    if [r["code"] for r in out["note_records"]] != [n.code for n in d.notes]:
        _fail("notes", "note_records do not follow the notes")
    json.dumps(out["note_records"], default=float, allow_nan=False)


def _usage(b: dict) -> dict[str, float]:
    """The usages recomputed from the printed lines and limits (the budget's
    definition: amplitudes add; the stroke is peak to peak)."""
    lines = b["lines"]
    force = sum(x["stack_force_n"] for x in lines)
    need = {"stroke": 2 * sum(x["elongation_um"] for x in lines),
            "voltage": sum(x["voltage_v"] for x in lines),
            "current": sum(x["current_ma"] for x in lines),
            "current_rms": math.sqrt(sum(x["current_ma"] ** 2 for x in lines) / 2),
            "current_step": sum(x["step_v"] for x in lines) + b["noise_step_v"],
            "force": force, "tension": force}
    out = {}
    for k in LIMITS:
        lim = b["limits"][_LIMIT_KEYS[k]]
        if lim:
            out[k] = 100 * need[k] / lim
    return out


def check_budget(d):
    b = d.as_dict()["budget"]
    ref = _usage(b)
    if set(ref) != set(b["usage_pct"]):
        _fail("budget", f"limits {sorted(b['usage_pct'])}, the printed limits give "
                        f"{sorted(ref)}")
    for k, u in ref.items():
        if not math.isclose(b["usage_pct"][k], u, rel_tol=1e-9, abs_tol=1e-9):
            _fail("budget", f"{k} usage {b['usage_pct'][k]:.6g} %, the lines give {u:.6g} %")
    if b["exceeded"] != [k for k, u in ref.items() if u > 100]:
        _fail("budget", f"exceeded {b['exceeded']} against the usages")
    if len(b["lines"]) != len(b["containment_pct"]) or not b["lines"]:
        _fail("budget", "a containment per line, at least one line")


def check_containment_curve(d):
    f, c = np.asarray(d.freqs_hz), np.asarray(d.containment)
    if f.shape != c.shape or f.size < 10 or np.any(np.diff(f) <= 0):
        _fail("containment", "not one value per frequency of an ascending grid")
    if not np.all(np.isfinite(c)) or np.any(c > 1.0):
        _fail("containment", "not a finite fraction at most 1")
    harm = [x.freq_hz for x in d.budget.lines]
    if not f[0] <= min(harm):
        _fail("containment", "the grid starts above the first harmonic")


def check_sizing(d):
    out = d.as_dict()
    sz = out["sizing"]
    act, amp = d.device_ids
    if (out["device"]["actuator"], out["device"]["amplifier"]) != (
            load_actuator(act).name, load_amplifier(amp).name):
        _fail("sizing", f"device_ids {d.device_ids} are not the device's stack and "
                        "amplifier")
    if sz is None:
        return
    for c in sz["candidates"]:
        if c["within_limits"] != all(u <= 100 for u in c["usage_pct"].values()):
            _fail("sizing", f"{c['actuator']} + {c['amplifier']}: within_limits "
                            "against its usages")
    pick = sz["chosen"]
    if pick is None:
        return
    if (pick["actuator"], pick["amplifier"]) != (act, amp):
        _fail("sizing", f"chose {pick['actuator']} + {pick['amplifier']}, the device has "
                        f"{act} + {amp}")
    row = next(c for c in sz["candidates"] if all(c[k] == v for k, v in pick.items()))
    if max(row["usage_pct"].values()) > sz["max_usage_pct"] + 1e-9:
        _fail("sizing", f"the pick uses {max(row['usage_pct'].values()):.0f} %, above the "
                        f"margin's {sz['max_usage_pct']:.0f} %")


def check_device_file(d):
    text = d.device_toml(["a comment"])
    doc = tomllib.loads(text)
    ids = set(d.device_ids)
    found = {v for v in _strings(doc)}
    if not ids <= found:
        _fail("device file", f"does not name {sorted(ids - found)}")


def _strings(doc):
    for v in doc.values():
        if isinstance(v, dict):
            yield from _strings(v)
        elif isinstance(v, str):
            yield v


def check_lobes(d):
    lob = d.as_dict()["lobes"]
    conf = lob["configurations"]
    if "passive" not in conf or not d.gain.active:
        _fail("lobes", f"configurations {sorted(conf)}: a passive and an active one")
    passive = conf["passive"]["min_critical_depth_mm"]
    for k in d.gain.active:
        active = conf[k]["min_critical_depth_mm"]
        g = lob["gain"][k]
        if passive is None or active is None:
            continue
        if not math.isclose(g, active / passive, rel_tol=1e-12):
            _fail("lobes", f"gain {g} against the depths' ratio {active / passive}")


def check_page_rows(d):
    rows = d.device_rows(d.device_dict())
    if not rows or not all(isinstance(k, str) and isinstance(v, str) and v
                           for k, v in rows):
        _fail("page", "the device's table is not (quantity, value) strings")


CHECKS = (check_declares_interface, check_notes_are_records, check_json_layout,
          check_budget, check_containment_curve, check_sizing, check_device_file,
          check_lobes, check_page_rows)


def check_design(d):
    """Every check on ``d``."""
    for check in CHECKS:
        check(d)
