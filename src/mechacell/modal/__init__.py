"""From a tap test to a modal model: impact records, FRFs (H1/H2, coherence, double-hit
and clipping rejection), modal identification (LSCF poles from sdypy-EMA, our automatic
pole picking and least-squares refinement) and the structure file the chatter and design
commands read."""

from ..errors import InputError
from ..structures import ModalStructure
from .frf import FRF, load_frf, to_receptance
from .identify import FittedMode, IdentifySettings, ModalFit, Stabilisation, identify
from .impact import Hit, ImpactSettings, find_hits, impact_frf
from .shapes import ShapeFit, identify_shapes
from .synthetic import hammer_pulse, random_modal_structure, synthetic_tap_test
from .taptest import Channel, TapTest, read_tap_test

__all__ = ["FRF", "load_frf", "to_receptance", "FittedMode", "IdentifySettings", "ModalFit",
           "Stabilisation", "identify", "ShapeFit", "identify_shapes", "Hit",
           "ImpactSettings", "find_hits", "impact_frf",
           "hammer_pulse", "random_modal_structure", "synthetic_tap_test", "Channel",
           "TapTest", "read_tap_test", "structure_from_fits"]


def structure_from_fits(fits, name: str = ""):
    """One :class:`~mechacell.structures.ModalStructure` from the fits of the
    tool point's direct FRFs (x and/or y), each along its FRF's direction; a
    :class:`ShapeFit` (a tap test at several points) gives its modes with their shapes."""
    modes = []
    dirs = [f.frf.direction for f in fits]
    if len(fits) > 1 and (None in dirs or len(set(dirs)) != len(dirs)):
        raise InputError(f"several FRFs need one direction each (x, y), got {dirs}")
    for fit in fits:
        modes += fit.modes_along()
    return ModalStructure(tuple(modes), name)
