"""What both devices' designs on a measured machine share (the spindle platform's,
:mod:`..spindle.machine`, and the workpiece holder's, :mod:`..awh.machine`).

The chain is the same for both: a measured structure in, the device sized from the
catalogue against the cut's harmonics (:mod:`.sizing`), its loop tuned by the campaign's
rules, the budget made again on that loop (:mod:`.budget`), the lobes of the structure
with the device absent, passive and active, and one record out
(:class:`~.record.DeviceDesign`). The records between the stages, the limits' names, the
sizing's margin and the notes both chains make are here; each device's package holds only
what is its own (its physics of the budget, how it picks among the candidates, its loop).
"""

from .budget import LIMITS, Budget, BudgetLine
from .record import DESIGN_KEYS, DeviceDesign
from .sizing import MAX_USAGE, Candidate, Sizing

__all__ = ["LIMITS", "Budget", "BudgetLine", "MAX_USAGE", "Candidate", "Sizing",
           "DeviceDesign", "DESIGN_KEYS"]
