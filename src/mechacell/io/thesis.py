"""The thesis's published numbers, kept in ``data/thesis/<name>.toml``.

Read only to compare and, where a data file says so, to calibrate; never as a result.
"""

from __future__ import annotations

import tomllib
from functools import cache
from importlib import resources
from typing import Literal

from pydantic import ValidationError

from ..errors import InputError
from ..schema import StrictModel

__all__ = ["thesis_data", "thesis_claims", "Claim", "SpindleRow", "SpindleComponent",
           "spindle_rows"]


class Claim(StrictModel):
    """One published number: value, unit, tolerance, how it is judged, where it is."""

    value: float
    unit: str
    tolerance: float
    mode: Literal["within", "at_most"] = "within"
    source: str


def thesis_data(name: str) -> dict:
    """The tables of ``data/thesis/<name>.toml`` (``awh``, ``spindle``, ``ik``, ...)."""
    text = (resources.files("mechacell") / "data" / "thesis" / f"{name}.toml").read_text()
    return tomllib.loads(text)


@cache
def thesis_claims() -> dict[str, Claim]:
    """The single published numbers of ``data/thesis/claims.toml``, by name."""
    return {name: Claim.model_validate(entry) for name, entry in thesis_data("claims").items()}


class SpindleComponent(StrictModel):
    """One frequency of a spindle test: the amplitudes the thesis prints [±µm]."""

    freq_hz: float
    primary_um: float | None = None
    passive_um: float | None = None
    active_um: float | None = None


class SpindleRow(StrictModel):
    """One simulated spindle test as §4.2 publishes it."""

    controller: Literal["ara", "cascade", "pd"]
    test: int
    hysteresis: bool = True
    components: list[SpindleComponent]


@cache
def spindle_rows() -> tuple[SpindleRow, ...]:
    """The ``[[row]]`` tables of ``data/thesis/spindle.toml``, validated."""
    try:
        return tuple(SpindleRow.model_validate(r) for r in thesis_data("spindle")["row"])
    except ValidationError as e:
        raise InputError(f"data/thesis/spindle.toml, [[row]]: {e}") from None
