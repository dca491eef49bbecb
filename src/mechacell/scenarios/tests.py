"""What every campaign file shares: picking a test by its number."""

from __future__ import annotations

from ..errors import InputError

__all__ = ["pick_test"]


def pick_test(tests, test_id: int, what: str = "the campaign has tests"):
    """The entry of ``tests`` whose ``id`` is ``test_id``, or a clear error listing them."""
    for t in tests:
        if t.id == test_id:
            return t
    raise InputError(f"no test {test_id}; {what} {', '.join(str(t.id) for t in tests)}")
