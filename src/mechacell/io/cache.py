"""A small on-disk cache for results that are slow to compute and cheap to store (the
controller designs): JSON files keyed by a hash of everything the result depends on.

The key of every entry covers the caller's inputs *and* a fingerprint of the whole
package (every source and data file of :mod:`mechacell`), so a change to any model,
design rule or data file gives a new key: a stale design is never served, at the price
of recomputing after any edit. The folder is ``$MECHACELL_CACHE_DIR``, else the user's
cache folder (``$XDG_CACHE_HOME/mechacell``, by default ``~/.cache/mechacell``);
``mechacell cache clear`` empties it. A cache that cannot be read or written is skipped.
"""

from __future__ import annotations

import hashlib
import json
import os
from functools import lru_cache
from pathlib import Path

__all__ = ["cache_dir", "cached_json", "clear_cache", "cache_entries", "source_fingerprint",
           "package_root"]

#: file kinds of the package that results may depend on
_SOURCE_SUFFIXES = (".py", ".toml", ".json", ".csv", ".txt")


def cache_dir() -> Path:
    """The cache folder (see the module docstring)."""
    env = os.environ.get("MECHACELL_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "mechacell"


def package_root() -> Path:
    """The folder of the installed :mod:`mechacell` package."""
    return Path(__file__).resolve().parent.parent


@lru_cache(maxsize=8)
def source_fingerprint(root: Path | None = None) -> str:
    """SHA-256 over every source and data file of the package (relative path and bytes,
    in sorted order); computed once per process and root."""
    root = Path(root) if root is not None else package_root()
    h = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.is_file()
                       and p.suffix in _SOURCE_SUFFIXES and "__pycache__" not in p.parts):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def _entry_name(name: str, digest: str) -> str:
    return f"{name}-{digest[:24]}.json"


def cached_json(name: str, key_parts, compute):
    """``compute()`` (a JSON-serialisable value), or its stored copy for the same key.

    Parameters
    ----------
    name : the kind of result (the file name's prefix).
    key_parts : every input the result depends on (str, bytes or anything with a stable
        ``str``); the package's fingerprint is added to them.
    compute : the function that makes the result on a miss.

    Returns
    -------
    The result, computed or read back.
    """
    h = hashlib.sha256(source_fingerprint(package_root()).encode())
    for part in key_parts:
        h.update(b"\0")
        h.update(part if isinstance(part, bytes) else str(part).encode())
    path = cache_dir() / _entry_name(name, h.hexdigest())
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        pass
    value = compute()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(json.dumps(value))
        tmp.replace(path)   # atomic: a reader never sees half a file
    except OSError:
        pass
    return value


def cache_entries() -> list[Path]:
    """The cache's entries (only the files this module writes)."""
    folder = cache_dir()
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.glob("*-*.json") if p.is_file())


def clear_cache() -> tuple[int, int]:
    """Remove every entry; returns ``(files, bytes)`` removed."""
    files = size = 0
    for p in cache_entries():
        try:
            n = p.stat().st_size
            p.unlink()
        except OSError:
            continue
        files, size = files + 1, size + n
    return files, size
