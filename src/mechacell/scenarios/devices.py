"""The two devices behind one interface, for the commands that put a device in a cut: what
each builds its campaign from, its configurations' structures for the lobes, its whole
sampled loop for the time domain, and the options it reads. The CLI asks a device by
name (:func:`device`) instead of telling them apart itself."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

from ..devices.awh import AWH
from ..devices.spindle import SpindleAxis
from ..errors import InputError
from ..structures import load_structure
from .awh.campaign import AWHCampaign
from .awh.chatter import AWH_CONFIGURATIONS, awh_milling_loop, awh_structures
from .spindle.campaign import SpindleCampaign
from .spindle.chatter import spindle_milling_loop, spindle_structures

__all__ = ["CutDevice", "SpindlePlatform", "WorkpieceHolder", "DEVICES", "device"]


class CutDevice(ABC):
    """A device as the chatter commands use it."""

    #: its name on the command line
    name: ClassVar[str]
    #: what it is, in words
    label: ClassVar[str]
    #: its configurations in the cut
    configurations: ClassVar[tuple[str, ...]]
    #: the lobes' method by default
    default_method: ClassVar[str]
    #: the loop options it reads (the others are refused for it)
    options: ClassVar[frozenset[str]]

    def controller_label(self, controller: str) -> str:
        """The loop's controller as the output names it."""
        return controller

    @abstractmethod
    def lobes_title(self, configurations, controller: str) -> str:
        """The lobes figure's title."""

    @abstractmethod
    def campaign(self, structure=None, direction: str = "x", device_file=None):
        """Its campaign: on the thesis's structure, or on ``structure`` (a modal file's
        path) along ``direction``; the thesis's device or ``device_file``'s."""

    @abstractmethod
    def structures(self, campaign, controller: str = "pd", *, tuned_hz=None,
                   delay: bool = False) -> dict:
        """``{configuration: Structure}`` for the lobes (absent, passive, active)."""

    @abstractmethod
    def milling_loop(self, campaign, configuration: str, controller: str = "pd", *,
                     current_limit: bool = False, tuned_hz=None, delay: bool = False):
        """Its whole sampled loop in the cut
        (:class:`~mechacell.machining.device_milling.DeviceLoop`)."""


class SpindlePlatform(CutDevice):
    name = "spindle"
    label = "spindle platform"
    configurations = ("absent", "passive", "active")
    default_method = "sdm"
    options = frozenset({"controller", "tuned_hz", "computation_delay", "configuration",
                         "current_limit"})

    def lobes_title(self, configurations, controller):
        return f"Spindle platform: lobes absent / passive / active ({controller})"

    def campaign(self, structure=None, direction="x", device_file=None):
        if structure is not None:
            return SpindleCampaign.on_structure(load_structure(structure), direction,
                                                device=device_file)
        if device_file is not None:
            return SpindleCampaign(SpindleAxis.from_file(device_file))
        return SpindleCampaign()

    def structures(self, campaign, controller="pd", *, tuned_hz=None, delay=False):
        return spindle_structures((controller,), campaign, tuned_hz, delay)

    def milling_loop(self, campaign, configuration, controller="pd", *,
                     current_limit=False, tuned_hz=None, delay=False):
        return spindle_milling_loop(campaign, configuration, controller,
                                    current_limit=current_limit, tuned_hz=tuned_hz,
                                    delay=delay)


class WorkpieceHolder(CutDevice):
    name = "awh"
    label = "workpiece holder"
    configurations = AWH_CONFIGURATIONS
    # the holder is stable to any cap the full discretization would search to
    default_method = "zoa"
    # its amplifiers' current limit is always in its loop (AWH.plant)
    options = frozenset({"configuration", "current_limit"})

    def controller_label(self, controller):
        return "rejection PID"          # the holder has one loop, the campaign's

    def lobes_title(self, configurations, controller):
        return "Workpiece holder: lobes " + " / ".join(configurations)

    def campaign(self, structure=None, direction="x", device_file=None):
        if structure is not None:
            return AWHCampaign.on_base(load_structure(structure), direction,
                                       device=device_file)
        if device_file is not None:
            return AWHCampaign.for_device(AWH.from_file(device_file))
        return AWHCampaign()

    def structures(self, campaign, controller="pd", *, tuned_hz=None, delay=False):
        return awh_structures(campaign)

    def milling_loop(self, campaign, configuration, controller="pd", *,
                     current_limit=False, tuned_hz=None, delay=False):
        return awh_milling_loop(campaign, configuration)


DEVICES: dict[str, CutDevice] = {d.name: d for d in (SpindlePlatform(), WorkpieceHolder())}


def device(name: str) -> CutDevice:
    """The device called ``name`` (``spindle`` or ``awh``)."""
    try:
        return DEVICES[name]
    except KeyError:
        raise InputError(f"device must be one of {', '.join(DEVICES)}, got {name!r}",
                         parameter="device") from None
