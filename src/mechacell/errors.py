"""Errors that carry a message meant for the user, one class per kind of failure.

Library code raises the class that says what happened; the CLI prints the message on one
line and exits with the class's code (``exit_code``), never with a traceback:

=====================  ====  =========================================================
class                  exit  what happened
=====================  ====  =========================================================
InputError             2     bad input the caller can fix: a malformed file, a NaN, an
                             out-of-range value, an output that already exists
DesignError            3     valid input, but no design meets its targets (a margin, a
                             sensitivity bound) within the allowed search
ConvergenceError       4     a numerical inverse or iteration did not converge (the
                             Bouc-Wen inverse)
SimulationDiverged     5     a simulated loop went unstable (a state stopped being
                             finite)
SearchWorkerError      6     a worker of the hyperparameter search crashed or its
                             storage failed
ToolchainError         7     no C compiler was found, or exported code did not compile
(Ctrl-C)               130   interrupted by the user; finished files are kept, partial
                             ones removed
=====================  ====  =========================================================

``docs/errors.md`` and ``mechacell --help`` list the same table.
"""

from __future__ import annotations

import math

__all__ = ["MechacellError", "InputError", "NotFittedError", "DesignError", "ConvergenceError",
           "SimulationDiverged", "SearchWorkerError", "ToolchainError", "ERROR_CLASSES",
           "EXIT_CODES",
           "EXIT_INTERRUPTED", "require_finite", "require_positive", "require_int"]


class MechacellError(Exception):
    """Base class of the errors mechacell raises on purpose.

    ``parameter`` names the library parameter at fault, where one is (the message then
    begins with that name): the command line turns it into its own flag, so the library
    never speaks of flags."""

    exit_code = 1
    summary = "an error"

    def __init__(self, message: str = "", *, parameter: str | None = None):
        super().__init__(message)
        self.parameter = parameter


class InputError(MechacellError, ValueError):
    """Bad input: the message names the field and the offending value."""

    exit_code = 2
    summary = "bad input (a file, a value, an output that exists)"


class NotFittedError(InputError, AttributeError):
    """A learned model asked to answer before it was fitted (scikit-learn's name; an
    :class:`InputError`, so it exits with code 2)."""


class DesignError(MechacellError):
    """No design meets its targets: the message names the target and how close it got."""

    exit_code = 3
    summary = "no design meets its targets"


class ConvergenceError(MechacellError, ArithmeticError):
    """A numerical inverse or iteration did not converge."""

    exit_code = 4
    summary = "a numerical inverse did not converge"


class SimulationDiverged(MechacellError):
    """A simulated loop went unstable: a state stopped being finite."""

    exit_code = 5
    summary = "a simulation diverged"


class SearchWorkerError(MechacellError):
    """A search worker crashed, or the search's storage could not be used."""

    exit_code = 6
    summary = "a search worker or its storage failed"


class ToolchainError(MechacellError):
    """No C compiler was found, or exported C code did not compile or run."""

    exit_code = 7
    summary = "no C compiler, or exported code did not compile"


#: exit code of an interrupted command (the shell's convention for SIGINT)
EXIT_INTERRUPTED = 130

#: the error classes in the order of the table above
ERROR_CLASSES = (InputError, DesignError, ConvergenceError, SimulationDiverged,
                 SearchWorkerError, ToolchainError)
#: every class's name and its exit code
EXIT_CODES = {cls.__name__: cls.exit_code for cls in ERROR_CLASSES}


def require_finite(name: str, value: float) -> float:
    """Return ``value`` as float, or raise :class:`InputError` naming ``name``."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}", parameter=name) from None
    if not math.isfinite(x):
        raise InputError(f"{name} must be finite, got {value!r}", parameter=name)
    return x


def require_positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a finite float > 0 (or >= 0), else raise :class:`InputError`."""
    x = require_finite(name, value)
    if x < 0 or (x == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise InputError(f"{name} must be {bound}, got {value!r}", parameter=name)
    return x


def require_int(name: str, value: int, *, low: int | None = None,
                high: int | None = None) -> int:
    """Return ``value`` as int within ``[low, high]`` (either open), else raise
    :class:`InputError` naming ``name`` and the range."""
    if isinstance(value, bool) or int(value) != value:
        raise InputError(f"{name} must be a whole number, got {value!r}", parameter=name)
    v = int(value)
    if (low is not None and v < low) or (high is not None and v > high):
        lo = "" if low is None else f">= {low}"
        hi = "" if high is None else f"<= {high}"
        raise InputError(f"{name} must be {' and '.join(s for s in (lo, hi) if s)}, "
                         f"got {value!r}", parameter=name)
    return v
