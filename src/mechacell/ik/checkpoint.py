"""A training's checkpoint: the networks of a sequential chain finished so far, kept in
one ``.npz`` file (no pickles) after each, so a killed ``ik train`` resumes from the next
network instead of from nothing.

The file carries a key of everything the networks depend on (the robot file's hash, the
scheme, layers, chain order, teacher, training settings, the data set's provenance):
resuming with anything else is refused, since the kept networks would then belong to
another training. Training is deterministic given those, so a resumed model is the
model an uninterrupted run gives (tests/test_ik_checkpoint.py holds it bitwise).
Each save replaces the file atomically: a kill during one leaves the previous one.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.files import atomic_path
from .training import MLPWeights

__all__ = ["TrainingCheckpoint", "checkpoint_key"]

_FORMAT = "mechacell-ik-checkpoint/1"


def checkpoint_key(**parts) -> str:
    """The SHA-256 of ``parts`` (JSON-able values) as sorted JSON."""
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()


class TrainingCheckpoint:
    """The networks finished so far of one training, at ``path``, for ``key``."""

    def __init__(self, path: str | Path, key: str):
        self.path = Path(path)
        self.key = key
        self._nets: dict[int, tuple[MLPWeights, list]] = {}

    def load(self) -> dict[int, tuple[MLPWeights, list]]:
        """The kept networks by joint index (weights and validation history); none if
        there is no file. A file of another training or a damaged one is refused."""
        if not self.path.exists():
            return {}
        try:
            with np.load(self.path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                arrays = {k: z[k] for k in z.files if k != "meta"}
        except (OSError, ValueError, KeyError, json.JSONDecodeError):
            # numpy's own words for a file that is no archive speak of pickles
            raise InputError(f"{self.path}: not a training checkpoint (no .npz archive of "
                             "one); remove it to train from the start") from None
        if meta.get("format") != _FORMAT:
            raise InputError(f"{self.path}: not a training checkpoint; remove it to train "
                             "from the start")
        if meta.get("key") != self.key:
            raise InputError(f"{self.path} is of another training (the robot, data set or "
                             "settings differ): resume with the same ones, or remove it")
        self._nets = {
            int(j): (MLPWeights([(arrays[f"net{j}_w{i}"], arrays[f"net{j}_b{i}"])
                                 for i in range(entry["layers"])]), list(entry["history"]))
            for j, entry in meta["nets"].items()}
        return dict(self._nets)

    def save(self, joint: int, net: MLPWeights, history) -> None:
        """Keep network ``joint`` with the earlier ones, replacing the file atomically."""
        self._nets[joint] = (net, [float(v) for v in history])
        arrays, nets = {}, {}
        for j, (w, hist) in self._nets.items():
            for i, (weights, bias) in enumerate(w.layers):
                arrays[f"net{j}_w{i}"], arrays[f"net{j}_b{i}"] = weights, bias
            nets[str(j)] = {"layers": len(w.layers), "history": hist}
        meta = json.dumps({"format": _FORMAT, "key": self.key, "nets": nets})
        with atomic_path(self.path, overwrite=True) as tmp:
            with open(tmp, "wb") as f:
                np.savez(f, meta=np.array(meta), **arrays)

    def remove(self) -> None:
        """The training is done: its checkpoint goes."""
        self.path.unlink(missing_ok=True)
