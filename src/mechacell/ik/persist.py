"""Model files: weights, scalers, hyperparameters, the robot it was trained for, metrics.

One ``.npz`` file (no pickles) holds everything ``ik eval`` and ``ik solve`` need: the
weights as arrays, and as JSON the scheme, layers, chain order, scalers, training
settings, the robot file's text and SHA-256 (a model is refused for another robot),
the data set's provenance, metrics and the library version. A file that is not such a
model, or is damaged, gives one clear error.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import InputError
from ..io.files import new_file
from ..robotics.robot import Robot
from ..robotics.robot_file import robot_from_toml
from .models import GlobalIK, Scaler, SequentialIK
from .training import MLPWeights, TrainConfig
from .wrist_ik import WristIK

__all__ = ["save_model", "load_model", "model_robot", "FORMAT"]

FORMAT = "mechacell-ik-model/1"
#: the wrist scheme's arm inputs of a model file written before they were kept in it
#: (no shoulder offset, the elevation about 0, the distance for the elbow): the inputs
#: it was trained on
LEGACY_ARM_INPUTS = {"shoulder_offset": 0.0, "elevation_centre": 0.0, "elbow": None}


def _pack(prefix, net: MLPWeights, arrays):
    for i, (w, b) in enumerate(net.layers):
        arrays[f"{prefix}_w{i}"] = w
        arrays[f"{prefix}_b{i}"] = b
    return len(net.layers)


def _unpack(prefix, n, z):
    return MLPWeights([(z[f"{prefix}_w{i}"], z[f"{prefix}_b{i}"]) for i in range(n)])


#: pose features every network reads (position and the 6D orientation)
_N_FEATURES = 9


def _check_net(path, name: str, net: MLPWeights, n_in: int, n_out: int) -> None:
    """Refuse a network whose arrays do not chain ``n_in -> ... -> n_out`` or are not
    finite: a damaged or hand-edited file must fail here, not deep inside a solve."""
    width = n_in
    for i, (w, b) in enumerate(net.layers):
        last = i == len(net.layers) - 1
        if w.ndim != 2 or w.shape[1] != width or b.shape != (w.shape[0],) or (
                last and w.shape[0] != n_out):
            want = f"({n_out if last else 'k'}, {width})"
            raise InputError(f"{path}: network {name} layer {i + 1} has weights "
                             f"{tuple(w.shape)} and bias {tuple(b.shape)}, expected {want}: "
                             "the model file is damaged")
        if not (np.all(np.isfinite(w)) and np.all(np.isfinite(b))):
            raise InputError(f"{path}: network {name} layer {i + 1} has non-finite weights "
                             "(a diverged training or a damaged file)")
        width = w.shape[0]


def _check_model(path, model, n_features: int = _N_FEATURES) -> None:
    n = model.n_joints_
    for what, sc, size in (("input", model.x_scaler_, n_features),
                           ("joint", model.q_scaler_, n)):
        if sc.lo.shape != (size,) or sc.hi.shape != (size,) or not (
                np.all(np.isfinite(sc.lo)) and np.all(np.isfinite(sc.hi))):
            raise InputError(f"{path}: the {what} scaler is damaged (needs {size} finite "
                             "bounds)")
    if model.scheme == "sequential":
        if sorted(model.chain_) != list(range(n)) or sorted(model.nets_) != list(range(n)):
            raise InputError(f"{path}: the joint chain {model.chain_} does not cover the "
                             f"{n} joints")
        for step, j in enumerate(model.chain_):
            _check_net(path, f"J{j + 1}", model.nets_[j], n_features + step, 1)
    else:
        _check_net(path, "global", model.net_, n_features, n)


def _pack_model(model, arrays, prefix: str = "") -> dict:
    """Store a sequential or global model's arrays under ``prefix``; its metadata."""
    arrays.update({f"{prefix}x_lo": model.x_scaler_.lo, f"{prefix}x_hi": model.x_scaler_.hi,
                   f"{prefix}q_lo": model.q_scaler_.lo, f"{prefix}q_hi": model.q_scaler_.hi})
    nets = {}
    chain = {"order": None, "teacher": None, "chain": None}
    if model.scheme == "sequential":
        for j, net in model.nets_.items():
            nets[str(j)] = _pack(f"{prefix}net{j}", net, arrays)
        chain = {"order": model.order, "teacher": model.teacher, "chain": model.chain_}
    else:
        nets["global"] = _pack(f"{prefix}netg", model.net_, arrays)
    return {"scheme": model.scheme, "layers": model.layers, **chain,
            "config": vars(model.train_config), "n_joints": model.n_joints_, "nets": nets}


def _unpack_model(meta: dict, z, prefix: str = ""):
    cfg = TrainConfig(**meta["config"])
    if meta["scheme"] == "sequential":
        model = SequentialIK(meta["layers"], meta["order"], meta["teacher"], cfg)
        model.chain_ = list(meta["chain"])
        model.nets_ = {int(j): _unpack(f"{prefix}net{j}", n, z) for j, n in meta["nets"].items()}
    elif meta["scheme"] == "global":
        model = GlobalIK(meta["layers"], cfg)
        model.net_ = _unpack(f"{prefix}netg", meta["nets"]["global"], z)
    else:
        raise InputError(f"unknown scheme {meta['scheme']!r}")
    model.n_joints_ = meta["n_joints"]
    model.x_scaler_ = Scaler(z[f"{prefix}x_lo"], z[f"{prefix}x_hi"])
    model.q_scaler_ = Scaler(z[f"{prefix}q_lo"], z[f"{prefix}q_hi"])
    return model


def model_robot(meta: dict, source: str = "model") -> Robot:
    """The robot a model file was trained for: its embedded file, checked against its
    hash, with the learned joints and ranges of the model's data set."""

    rb = robot_from_toml(meta["robot_toml"], f"{source} (embedded)")
    if rb.source_hash != meta["robot_sha256"]:
        raise InputError(f"{source}: the embedded robot file does not match its hash")
    d = meta.get("dataset", {})
    learn = tuple(j - 1 for j in d.get("learn_joints", [i + 1 for i in rb.learn]))
    if learn != rb.learn and max(learn, default=-1) < rb.n_joints:
        rb = replace(rb, learn=learn, learn_ranges=np.asarray(d["ranges"], dtype=float),
                     hold=np.asarray(d["hold"], dtype=float))
    return rb


def save_model(model, path: str | Path, *, robot_toml: str, robot_sha256: str,
               dataset_meta: dict, metrics: dict | None = None, overwrite: bool = False) -> Path:
    """Write the model file; refuses to replace an existing file unless ``overwrite``."""
    path = new_file(path, ".npz", overwrite=overwrite)
    arrays: dict = {}
    if model.scheme == "wrist":
        part = {"scheme": "wrist", "branch": model.whole_branch, "n_joints": model.n_joints_,
                "arm_ranges": model.learning_robot.learn_ranges[:3].tolist(),
                "arm": _pack_model(model.arm, arrays, "arm_"),
                "arm_inputs": model.input_constants,
                "layers": model.layers, "config": vars(model.config)}
    else:
        part = _pack_model(model, arrays)
    meta = {"format": FORMAT, "mechacell_version": __version__, **part,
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
        if meta["scheme"] == "wrist":
            rb = model_robot(meta, str(path))    # learning the data set's wider ranges
            rb = replace(rb, learn_ranges=np.vstack([meta["arm_ranges"],
                                                     rb.learn_ranges[3:]]))
            arm = _unpack_model(meta["arm"], z, "arm_")
            _check_model(path, arm, n_features=WristIK.n_arm_features(rb))
            model = WristIK(rb, arm, meta["branch"],
                            arm_inputs=meta.get("arm_inputs", LEGACY_ARM_INPUTS))
            model.n_joints_ = meta["n_joints"]
        else:
            model = _unpack_model(meta, z)
            _check_model(path, model)
    except InputError:
        raise
    except Exception as e:  # a damaged zip, missing arrays, bad JSON
        raise InputError(f"{path} is not a readable mechacell IK model ({type(e).__name__}: "
                         f"{e})") from None
    if robot_sha256 is not None and meta["robot_sha256"] != robot_sha256:
        raise InputError(f"{path} was trained for another robot file "
                         f"({meta['robot_sha256'][:12]}...), not this one")
    return model, meta
