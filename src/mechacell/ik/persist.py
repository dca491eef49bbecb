"""Model files: weights, scalers, hyperparameters, the robot it was trained for, metrics.

One ``.npz`` file (no pickles) holds everything ``ik eval`` and ``ik solve`` need: the
weights as arrays, and as JSON the scheme, layers, chain order, scalers, training
settings, the robot file's text and SHA-256 (a model is refused for another robot),
the data set's provenance, metrics and the library version. A file that is not such a
model, or is damaged, gives one clear error.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import InputError
from ..io.files import new_file
from .models import GlobalIK, Scaler, SequentialIK
from .training import MLPWeights, TrainConfig

__all__ = ["save_model", "load_model", "FORMAT"]

FORMAT = "mechacell-ik-model/1"


def _pack(prefix, net: MLPWeights, arrays):
    for i, (w, b) in enumerate(net.layers):
        arrays[f"{prefix}_w{i}"] = w
        arrays[f"{prefix}_b{i}"] = b
    return len(net.layers)


def _unpack(prefix, n, z):
    return MLPWeights([(z[f"{prefix}_w{i}"], z[f"{prefix}_b{i}"]) for i in range(n)])


def save_model(model, path: str | Path, *, robot_toml: str, robot_sha256: str,
               dataset_meta: dict, metrics: dict | None = None, overwrite: bool = False) -> Path:
    """Write the model file; refuses to replace an existing file unless ``overwrite``."""
    path = new_file(path, ".npz", overwrite=overwrite)
    arrays = {"x_lo": model.x_scaler_.lo, "x_hi": model.x_scaler_.hi,
              "q_lo": model.q_scaler_.lo, "q_hi": model.q_scaler_.hi}
    nets = {}
    if model.scheme == "sequential":
        for j, net in model.nets_.items():
            nets[str(j)] = _pack(f"net{j}", net, arrays)
    else:
        nets["global"] = _pack("netg", model.net_, arrays)
    meta = {"format": FORMAT, "mechacell_version": __version__, "scheme": model.scheme,
            "layers": model.layers, "order": getattr(model, "order", None),
            "teacher": getattr(model, "teacher", None), "chain": getattr(model, "chain_", None),
            "config": vars(model.config), "n_joints": model.n_joints_, "nets": nets,
            "robot_toml": robot_toml, "robot_sha256": robot_sha256, "dataset": dataset_meta,
            "metrics": metrics or {}}
    arrays["meta"] = np.array(json.dumps(meta))
    tmp = path.with_name(path.stem + ".part.npz")
    np.savez(tmp, **arrays)
    tmp.replace(path)  # never leave a half-written model under the real name
    return path


def load_model(path: str | Path, *, robot_sha256: str | None = None):
    """Return ``(model, meta)``; with ``robot_sha256``, refuse a model of another robot."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"model file not found: {path}")
    try:
        z = np.load(path, allow_pickle=False)
        meta = json.loads(str(z["meta"]))
        if meta.get("format") != FORMAT:
            raise InputError(f"{path} is not a mechacell IK model file")
        cfg = TrainConfig(**meta["config"])
        if meta["scheme"] == "sequential":
            model = SequentialIK(meta["layers"], meta["order"], meta["teacher"], cfg)
            model.chain_ = list(meta["chain"])
            model.nets_ = {int(j): _unpack(f"net{j}", n, z) for j, n in meta["nets"].items()}
        else:
            model = GlobalIK(meta["layers"], cfg)
            model.net_ = _unpack("netg", meta["nets"]["global"], z)
        model.n_joints_ = meta["n_joints"]
        model.x_scaler_ = Scaler(z["x_lo"], z["x_hi"])
        model.q_scaler_ = Scaler(z["q_lo"], z["q_hi"])
    except InputError:
        raise
    except Exception as e:  # a damaged zip, missing arrays, bad JSON
        raise InputError(f"{path} is not a readable mechacell IK model ({type(e).__name__}: "
                         f"{e})") from None
    if robot_sha256 is not None and meta["robot_sha256"] != robot_sha256:
        raise InputError(f"{path} was trained for another robot file "
                         f"({meta['robot_sha256'][:12]}...), not this one")
    return model, meta
