"""ONNX export of a learned IK model (scalers and the chained networks in one graph)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.files import atomic_path, new_file

__all__ = ["to_torch", "export_onnx", "ONNX_TOLERANCE_RAD"]

#: the largest joint difference [rad] an export may show against the model: float32
#: inference of a tanh network in [-1, 1] agrees to about 1e-6
ONNX_TOLERANCE_RAD = 1e-4


def to_torch(model, dtype="float32"):
    """A ``torch.nn.Module`` mapping pose features (N, 9) to learned joints (N, n)."""
    import torch

    class Chained(torch.nn.Module):
        def __init__(self):
            super().__init__()
            t = getattr(torch, dtype)
            self.register_buffer("x_lo", torch.as_tensor(model.x_scaler_.lo, dtype=t))
            self.register_buffer("x_hi", torch.as_tensor(model.x_scaler_.hi, dtype=t))
            self.register_buffer("q_lo", torch.as_tensor(model.q_scaler_.lo, dtype=t))
            self.register_buffer("q_hi", torch.as_tensor(model.q_scaler_.hi, dtype=t))
            if model.scheme == "sequential":
                self.chain = list(model.chain_)
                self.nets = torch.nn.ModuleList([model.nets_[j].torch_module(dtype)
                                                 for j in self.chain])
            else:
                self.chain = None
                self.nets = torch.nn.ModuleList([model.net_.torch_module(dtype)])

        def forward(self, x):
            xs = 2.0 * (x - self.x_lo) / (self.x_hi - self.x_lo) - 1.0
            if self.chain is None:
                qs = self.nets[0](xs)
            else:
                outs = {}
                prev = [xs]
                for j, net in zip(self.chain, self.nets, strict=True):
                    y = net(torch.cat(prev, dim=1))
                    outs[j] = y
                    prev.append(y)
                qs = torch.cat([outs[j] for j in sorted(outs)], dim=1)
            return (qs + 1.0) * 0.5 * (self.q_hi - self.q_lo) + self.q_lo

    return Chained().eval()


def export_onnx(model, path: str | Path, *, check: bool = True, overwrite: bool = False) -> dict:
    """Write ``path`` (input ``pose_features`` (N, 9) float32, output ``joints``) and, where
    onnxruntime is installed, check it against the numpy model."""
    if model.scheme == "wrist":
        raise InputError("a wrist-scheme model's J4-J6 are a closed form, not a network: "
                         "ONNX export covers the sequential and global schemes")
    import torch

    path = new_file(path, overwrite=overwrite)
    mod = to_torch(model)
    example = torch.as_tensor(0.5 * (model.x_scaler_.lo + model.x_scaler_.hi)[None],
                              dtype=torch.float32)
    with atomic_path(path, overwrite=overwrite) as tmp:
        torch.onnx.export(mod, (example,), str(tmp), input_names=["pose_features"],
                          output_names=["joints"], dynamic_axes={"pose_features": {0: "n"},
                                                                 "joints": {0: "n"}},
                          dynamo=False)
        report = {"onnx": str(path), "checked": False}
        if check:
            report |= _check_onnx(model, tmp)
    return report


def _check_onnx(model, path) -> dict:
    """The ONNX file's joints against the numpy model's on random poses of its range; a
    file that does not agree (or gives NaN) is refused, so none is left behind."""
    try:
        import onnxruntime as ort
    except ImportError:
        return {"note": "onnxruntime not installed: not checked"}
    rng = np.random.default_rng(0)
    x = rng.uniform(model.x_scaler_.lo, model.x_scaler_.hi, (256, 9))
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    y = sess.run(None, {"pose_features": x.astype(np.float32)})[0]
    diff = float(np.max(np.abs(y - model.predict(x))))
    if not diff <= ONNX_TOLERANCE_RAD:
        raise InputError(f"the exported network disagrees with the model by {diff:.3g} rad "
                         f"(more than {ONNX_TOLERANCE_RAD:g}): not written")
    return {"checked": True, "max_abs_diff_rad": diff}
