"""The structure at the tool point, below every user of it (the modal fits, the
stability methods, the devices): modes and modal structures, state-space and sampled
loops, measured FRFs and their files, one declared interface (:class:`Structure`)."""

from .base import Structure
from .files import load_structure, structure_toml
from .measured import MeasuredFRF
from .modal import AXES, ModalStructure, Mode, modes_along
from .sampled import SampledStructure
from .statespace import StateSpaceStructure

__all__ = ["Structure", "Mode", "ModalStructure", "StateSpaceStructure", "MeasuredFRF",
           "SampledStructure", "AXES", "modes_along", "load_structure", "structure_toml"]
