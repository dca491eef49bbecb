"""Writing result files without losing what is already saved."""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError

__all__ = ["new_file"]


def new_file(path: str | Path, suffix: str | None = None, *, overwrite: bool = False) -> Path:
    """``path`` (with ``suffix`` forced), its folder created; refuses an existing file."""
    path = Path(path)
    if suffix is not None and path.suffix != suffix:
        path = path.with_suffix(suffix)
    if path.exists() and not overwrite:
        raise InputError(f"{path} exists; remove it or choose another name")
    path.parent.mkdir(parents=True, exist_ok=True)
    return path
