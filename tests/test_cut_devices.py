"""Both devices behind the chatter commands' one interface (mechacell.scenarios.devices),
through one conformance suite; a deliberately broken device must fail it. A contract
check (what each method returns and refuses), not of the physics: the device-milling
and machining-device tests hold the loops against the full discretization."""

from __future__ import annotations

import numpy as np
import pytest

from mechacell.errors import InputError
from mechacell.machining.device_milling import DeviceLoop
from mechacell.machining.gain import Role
from mechacell.scenarios.devices import DEVICES, CutDevice, SpindlePlatform, device
from mechacell.scenarios.pipeline.request import METHODS
from mechacell.structures import Structure

#: every loop option a chatter command has
OPTIONS = {"controller", "tuned_hz", "computation_delay", "configuration", "current_limit"}


def check_device(dev: CutDevice, campaign) -> None:
    assert isinstance(dev, CutDevice) and DEVICES[dev.name] is dev, "registered by name"
    assert dev.default_method in METHODS and dev.options <= OPTIONS
    structures = dev.structures(campaign)
    roles = {Role.of(k) for k in structures}
    assert {Role.PASSIVE, Role.ACTIVE} <= roles, f"configurations {sorted(structures)}"
    assert all(isinstance(s, Structure) for s in structures.values())
    assert dev.lobes_title(list(structures), dev.controller_label("pd"))
    for conf in dev.configurations:
        loop = dev.milling_loop(campaign, conf)
        assert isinstance(loop, DeviceLoop), conf
        nd, ny = loop.plant.n_disturbances, loop.plant.system.noutputs
        assert loop.force_map.shape == (nd, 2) and loop.tool_map.shape == (2, ny)
        assert np.any(loop.tool_map) and np.any(loop.force_map), conf
    with pytest.raises(InputError):
        dev.milling_loop(campaign, "floating")


@pytest.fixture(scope="module")
def campaigns():
    return {name: dev.campaign() for name, dev in DEVICES.items()}


@pytest.mark.parametrize("name", list(DEVICES))
def test_every_device_passes_the_suite(name, campaigns):
    check_device(DEVICES[name], campaigns[name])


class _NoPassive(SpindlePlatform):
    def structures(self, campaign, controller="pd", *, tuned_hz=None, delay=False):
        out = super().structures(campaign, controller, tuned_hz=tuned_hz, delay=delay)
        return {k: v for k, v in out.items() if k != "passive"}


def test_a_broken_device_fails_the_suite(campaigns, monkeypatch):
    broken = _NoPassive()
    monkeypatch.setitem(DEVICES, "spindle", broken)
    with pytest.raises(AssertionError, match="configurations"):
        check_device(broken, campaigns["spindle"])


def test_an_unknown_device_is_refused_by_its_parameter():
    with pytest.raises(InputError) as e:
        device("lathe")
    assert e.value.parameter == "device"
