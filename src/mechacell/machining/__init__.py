"""Milling stability: the process, the structure at the tool point, stability lobes by
the zeroth-order and the full-discretization methods, and time-domain milling."""

from ..structures import MeasuredFRF, ModalStructure, Mode, StateSpaceStructure
from .process import Cutting, Process, Tool
from .stability import Lobes, lobes, rpm_grid, sdm_lobes, spectral_radius_at, zoa_lobes

__all__ = ["Tool", "Cutting", "Process", "Mode", "ModalStructure", "StateSpaceStructure",
           "MeasuredFRF", "Lobes", "lobes", "sdm_lobes", "zoa_lobes", "rpm_grid",
           "spectral_radius_at"]
