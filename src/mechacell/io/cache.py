"""A small on-disk cache for results that are slow to compute and cheap to store (the
controller designs): JSON files keyed by a hash of everything the result depends on.

The folder is ``$MECHACELL_CACHE_DIR`` or ``~/.cache/mechacell``; a cache that cannot be
read or written is simply skipped.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

__all__ = ["cache_dir", "cached_json"]


def cache_dir() -> Path:
    return Path(os.environ.get("MECHACELL_CACHE_DIR") or Path.home() / ".cache" / "mechacell")


def cached_json(name: str, key_parts, compute):
    """``compute()`` (a JSON-serialisable value), or its stored copy for the same key."""
    h = hashlib.sha256()
    for part in key_parts:
        h.update(part if isinstance(part, bytes) else str(part).encode())
        h.update(b"\0")
    path = cache_dir() / f"{name}-{h.hexdigest()[:24]}.json"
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
