"""The thesis's published numbers, kept in ``data/thesis/<name>.toml``.

Read only to compare and, where a data file says so, to calibrate; never as a result.
"""

from __future__ import annotations

import tomllib
from importlib import resources

__all__ = ["thesis_data"]


def thesis_data(name: str) -> dict:
    """The tables of ``data/thesis/<name>.toml`` (``awh``, ``spindle``, ``ik``, ...)."""
    text = (resources.files("mechacell") / "data" / "thesis" / f"{name}.toml").read_text()
    return tomllib.loads(text)
