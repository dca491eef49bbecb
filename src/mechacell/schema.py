"""The base of every data-file schema (catalog, device, campaign and robot files)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict

__all__ = ["StrictModel"]


class StrictModel(BaseModel):
    """Unknown keys and NaN/inf are errors, so a typo or a bad number in a file is reported
    rather than ignored."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
