"""The base of every data-file schema (catalog, device, campaign and robot files)."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

from pydantic import BaseModel, ConfigDict, ValidationError

from .errors import InputError
from .io.files import read_text

__all__ = ["StrictModel", "load_toml_file", "validate_data"]


class StrictModel(BaseModel):
    """Unknown keys and NaN/inf are errors, so a typo or a bad number in a file is reported
    rather than ignored."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


def validate_data(schema: type[BaseModel], raw: dict):
    """``raw`` (a parsed TOML file) as ``schema``, strictly: a number must be written as
    one (a quoted ``"40"`` where a number belongs is refused, not converted), while arrays
    still fill tuples, as in JSON. Raises pydantic's ``ValidationError``."""
    try:
        text = json.dumps(raw, allow_nan=False)
    except ValueError:
        text = None            # NaN or inf: the lax check says where (allow_inf_nan=False)
    except TypeError:          # a TOML date or time: no JSON form; the lax check says where
        text = None
    if text is None:
        return schema.model_validate(raw)
    return schema.model_validate_json(text, strict=True)


def load_toml_file(path: Path, what: str, schema: type[BaseModel]):
    """The TOML file ``path`` validated by ``schema``; one message naming the file and
    each bad key where it is not (``what``: "structure file", ...)."""
    try:
        raw = tomllib.loads(read_text(path, what))
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{path}: not valid TOML ({e})") from None
    try:
        return validate_data(schema, raw)
    except ValidationError as e:
        msgs = "; ".join(f"{'.'.join(map(str, err['loc'])) or 'file'}: {err['msg']}"
                         for err in e.errors())
        raise InputError(f"{path}: {msgs}") from None
