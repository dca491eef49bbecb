"""Both devices' designs through one conformance suite (tests/design_checks.py): the
spindle platform sized and kept, the workpiece holder sized, each from its tap test in
``examples/data``. Deliberately broken designs must fail the suite."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from design_checks import CHECKS, check_design

from mechacell.errors import InputError
from mechacell.machining.files import default_process
from mechacell.modal import IdentifySettings, identify, impact_frf, read_tap_test
from mechacell.notes import note_kind
from mechacell.scenarios.awh import machine as holder
from mechacell.scenarios.pipeline import Budget, DeviceDesign
from mechacell.scenarios.spindle import machine as spindle

DATA = Path(__file__).resolve().parent.parent / "examples" / "data"
#: three speeds are enough for the record's contract (the lobes' own tests check them)
SPEEDS = [4000.0, 6000.0, 8000.0]


def _fit(name, band):
    return identify(impact_frf(read_tap_test(DATA / name)), IdentifySettings(band_hz=band))


def _spindle(keep):
    return spindle.design_on_machine([_fit("tap_spindle.csv", (10, 800))],
                                     default_process("spindle-demo"), 6000.0, 1e-4,
                                     lobe_rpm=SPEEDS, keep_device=keep)


def _holder():
    return holder.design_on_machine([_fit("tap_table.csv", (20, 1500))],
                                    default_process("spindle-demo"), 6000.0, 0.5e-3,
                                    lobe_rpm=SPEEDS)


BUILDERS = {"spindle, sized": lambda: _spindle(False),
            "spindle, kept": lambda: _spindle(True),
            "holder, sized": _holder}


@pytest.fixture(scope="module")
def designs():
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = BUILDERS[name]()
        return cache[name]
    return get


@pytest.mark.parametrize("check", CHECKS, ids=lambda c: c.__name__)
@pytest.mark.parametrize("name", list(BUILDERS))
def test_every_design_passes_every_check(designs, name, check):
    check(designs(name))


def test_the_two_devices_share_the_record_and_its_stages():
    assert issubclass(spindle.SpindleDesign, DeviceDesign)
    assert issubclass(holder.HolderDesign, DeviceDesign)
    assert spindle.design_on_machine.__name__ == holder.design_on_machine.__name__


def _copy(design, cls):
    """``design``'s fields in a (broken) subclass of its own class."""
    return cls(**{f.name: getattr(design, f.name) for f in dataclasses.fields(design)})


UNREAD = note_kind("test.unread", "{x} unread")


class _DropsRecords(spindle.SpindleDesign):
    def as_dict(self):
        out = super().as_dict()
        del out["note_records"]
        return out


class _NamesNoStack(spindle.SpindleDesign):
    def device_toml(self, comments=()):
        return 'name = "a device"\n'


class _HalfStroke(Budget):
    @property
    def usage(self):
        u = dict(super().usage)
        u["stroke"] /= 2
        return u


def _over_margin(design):
    """The same pick said to keep a margin it does not keep."""
    return dataclasses.replace(design, sizing=dataclasses.replace(design.sizing,
                                                                  max_usage=0.01))


BROKEN = {
    "json layout": lambda d: _copy(d, _DropsRecords),
    "notes": lambda d: dataclasses.replace(d, notes=[n.text for n in d.notes]),
    "budget": lambda d: dataclasses.replace(d, budget=_HalfStroke(
        **{f.name: getattr(d.budget, f.name) for f in dataclasses.fields(d.budget)})),
    "sizing": _over_margin,
    "device file": lambda d: _copy(d, _NamesNoStack),
    "containment": lambda d: dataclasses.replace(d, containment=np.r_[d.containment[:-1],
                                                                      1.5]),
}


@pytest.mark.parametrize("what", list(BROKEN))
def test_a_broken_design_fails_the_suite(designs, what):
    good = designs("spindle, sized")
    check_design(good)
    with pytest.raises(AssertionError, match=what.split()[0]):
        check_design(BROKEN[what](good))


def test_a_note_code_is_declared_once():
    with pytest.raises(ValueError, match="declared twice"):
        note_kind("test.unread", "again")
    assert UNREAD(x=1).text == "1 unread" and UNREAD(x=1).as_dict() == {
        "code": "test.unread", "values": {"x": 1}}


@pytest.mark.parametrize("device", [spindle, holder], ids=["spindle", "holder"])
@pytest.mark.parametrize("kw, parameter", [
    ({"rpm": float("nan")}, "rpm"), ({"rpm": -6000.0}, "rpm"), ({"depth_m": 0.0}, "depth_m"),
    ({"depth_m": float("inf")}, "depth_m"), ({"harmonics": 0}, "harmonics"),
    ({"method": "fdm"}, "method"), ({"lobe_rpm": [6000.0, float("nan")]}, "lobe_rpm"),
    ({"lobe_rpm": []}, "lobe_rpm")])
def test_both_designs_check_the_request_before_any_stage(device, kw, parameter):
    """One request record for both devices: a bad value is refused by its parameter's
    name before the fit is even looked at (the fits here are none)."""
    args = {"rpm": 6000.0, "depth_m": 1e-4} | kw
    with pytest.raises(InputError) as e:
        device.design_on_machine([], default_process("spindle-demo"), args.pop("rpm"),
                                 args.pop("depth_m"), **args)
    assert e.value.parameter == parameter
