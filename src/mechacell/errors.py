"""Errors that carry a message meant for the user.

Library code raises :class:`InputError` for anything the caller can fix (a malformed
file, a NaN, an out-of-range value); the CLI turns it into one line and exit code 2.
"""

from __future__ import annotations

import math

__all__ = ["MechacellError", "InputError", "require_finite", "require_positive"]


class MechacellError(Exception):
    """Base class of the errors mechacell raises on purpose."""


class InputError(MechacellError, ValueError):
    """Bad input: the message names the field and the offending value."""


def require_finite(name: str, value: float) -> float:
    """Return ``value`` as float, or raise :class:`InputError` naming ``name``."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise InputError(f"{name} must be finite, got {value!r}")
    return x


def require_positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a finite float > 0 (or >= 0), else raise :class:`InputError`."""
    x = require_finite(name, value)
    if x < 0 or (x == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise InputError(f"{name} must be {bound}, got {value!r}")
    return x
