"""Learned IK models: the thesis's sequential scheme (one network per joint, chained base
to TCP or TCP to base) and the global scheme (one network for all joints).

On scikit-learn's rules (:class:`~mechacell.ik.base.IKModel`): the constructor stores its
hyperparameters as given, :meth:`fit` learns (attributes ending in ``_``), :meth:`predict`
answers. Networks are tanh multilayer
perceptrons with inputs and outputs scaled to [-1, 1] (MATLAB's ``mapminmax``, which
the thesis used), trained as :mod:`mechacell.ik.training` describes.

Sequential training: each joint's network takes the pose features plus the joints
computed before it. ``teacher="true"`` trains it on the true earlier joints (teacher
forcing), ``"predicted"`` on the earlier networks' outputs, which is what it sees when
the chain runs. Measured on the IRB140 (10,000 samples, 20-20-20 networks, 300 LM
iterations): test RMSE 1.67e-5 rad (true) vs 1.56e-5 rad (predicted), trajectory MAE
0.0039-0.0057 mm vs 0.0028-0.0044 mm: "predicted" is the default of the commands.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .base import IKModel
from .training import TrainConfig, goal_mse, network_deadline, train_network

__all__ = ["Scaler", "TrainConfig", "SequentialIK", "GlobalIK", "parse_layers", "joint_order",
           "outside_span"]


#: the widest hidden layer and the deepest network accepted: far beyond what an IK net
#: needs (the thesis's are 40-100 wide, 1-5 deep), small enough that a typo cannot ask
#: for gigabytes (a 10^8-wide layer did: 19 GB before the first epoch)
MAX_WIDTH, MAX_DEPTH = 4096, 16


def parse_layers(text: str, n_nets: int) -> list[list[int]]:
    """``"65,65,45;65,60"`` -> one list of hidden sizes per network."""
    try:
        nets = [[int(v) for v in part.split(",") if v.strip()] for part in text.split(";")]
    except ValueError:
        raise InputError(f"layers must look like '65,65,45;60,55', got {text!r}",
                         parameter="layers") from None
    if len(nets) == 1 and n_nets > 1:
        nets = nets * n_nets
    if len(nets) != n_nets or any(not n or min(n) < 1 for n in nets):
        raise InputError(f"layers needs {n_nets} non-empty list(s) of positive sizes, got "
                         f"{text!r}", parameter="layers")
    if any(len(n) > MAX_DEPTH or max(n) > MAX_WIDTH for n in nets):
        raise InputError(f"layers allows at most {MAX_DEPTH} hidden layers of at most "
                         f"{MAX_WIDTH} neurons each, got {text!r}", parameter="layers")
    return nets


def joint_order(n: int, order: str) -> list[int]:
    if order not in ("base", "tcp"):
        raise InputError(f"order must be 'base' or 'tcp', got {order!r}")
    return list(range(n)) if order == "base" else list(range(n - 1, -1, -1))


@dataclass
class Scaler:
    """Affine map of each column to [-1, 1] from its training range."""

    lo: np.ndarray
    hi: np.ndarray

    @classmethod
    def fit(cls, x):
        x = np.asarray(x, dtype=float)
        lo, hi = x.min(axis=0), x.max(axis=0)
        hi = np.where(hi - lo < 1e-12, lo + 1.0, hi)
        return cls(lo, hi)

    def forward(self, x):
        return 2.0 * (x - self.lo) / (self.hi - self.lo) - 1.0

    def inverse(self, y):
        return (y + 1.0) * 0.5 * (self.hi - self.lo) + self.lo


def outside_span(scaler: Scaler, x, margin: float) -> np.ndarray:
    """(N,) bool: rows of ``x`` beyond the scaler's training span by more than ``margin``
    of it in some column (a model's answer there is an extrapolation)."""
    span = scaler.hi - scaler.lo
    return np.any((x < scaler.lo - margin * span) | (x > scaler.hi + margin * span), axis=1)


class _PoseModel(IKModel):
    """A model that reads the pose features directly, its networks trained by ``config``
    (None: :class:`TrainConfig`'s defaults)."""

    config: TrainConfig | None

    @property
    def train_config(self) -> TrainConfig:
        return self.config if self.config is not None else TrainConfig()

    def outside_workspace(self, x, margin: float) -> np.ndarray:
        """(N,) bool: poses whose features lie outside the learned workspace."""
        self.check_fitted()
        return outside_span(self.x_scaler_, np.atleast_2d(x), margin)


def _for_network(progress, k):
    return None if progress is None else (lambda it, v: progress(k, it, v))


def _predict_net(net, x):
    return net(np.asarray(x, dtype=float))


class SequentialIK(_PoseModel):
    """One network per learned joint, chained (thesis Figure 102).

    Parameters
    ----------
    layers : hidden sizes per network, in joint order J1, J2, ... (not chain order).
    order : ``"base"`` (J1 first) or ``"tcp"`` (last learned joint first).
    teacher : ``"true"`` or ``"predicted"`` earlier joints as training inputs.
    config : :class:`TrainConfig`.
    """

    scheme = "sequential"

    def __init__(self, layers, order: str = "base", teacher: str = "predicted",
                 config: TrainConfig | None = None):
        if teacher not in ("true", "predicted"):
            raise InputError(f"teacher must be 'true' or 'predicted', got {teacher!r}")
        joint_order(1, order)
        self.layers = layers
        self.order = order
        self.teacher = teacher
        self.config = config

    def fit(self, dataset, progress=None, checkpoint=None):
        """Train the chain; ``progress(network, iteration, validation_mse)`` follows it
        (``network`` counts from 0 in chain order); ``checkpoint`` keeps each network as
        it finishes, and those it already holds are not trained again."""
        x_tr, q_tr = dataset.part("train")
        x_va, q_va = dataset.part("val")
        n = q_tr.shape[1]
        layers = [list(map(int, h)) for h in self.layers]
        if len(layers) != n:
            raise InputError(f"{n} learned joints need {n} layer lists, got {len(layers)}")
        cfg = self.train_config
        self.n_joints_ = n
        self.x_scaler_ = Scaler.fit(dataset.x)
        self.q_scaler_ = Scaler.fit(dataset.q)
        xs_tr, xs_va = self.x_scaler_.forward(x_tr), self.x_scaler_.forward(x_va)
        qs_tr, qs_va = self.q_scaler_.forward(q_tr), self.q_scaler_.forward(q_va)
        self.chain_ = joint_order(n, self.order)
        self.nets_ = {}
        self.history_ = {}
        prev_tr, prev_va = [], []
        kept = {} if checkpoint is None else checkpoint.load()
        start = time.monotonic()
        for step, j in enumerate(self.chain_):
            inp_tr = np.column_stack([xs_tr] + prev_tr)
            inp_va = np.column_stack([xs_va] + prev_va)
            half = 0.5 * (self.q_scaler_.hi[j] - self.q_scaler_.lo[j])
            if j in kept:
                net, hist = kept[j]
            else:
                left = n - step - sum(k in kept for k in self.chain_[step:])
                net, hist = train_network(layers[j], inp_tr, qs_tr[:, [j]], inp_va,
                                          qs_va[:, [j]], cfg, seed_offset=step,
                                          report=_for_network(progress, step),
                                          goal=goal_mse(cfg, half),
                                          deadline=network_deadline(start, cfg, left))
                if checkpoint is not None:
                    checkpoint.save(j, net, hist)
            self.nets_[j] = net
            self.history_[j] = hist
            if self.teacher == "true":
                prev_tr.append(qs_tr[:, [j]])
                prev_va.append(qs_va[:, [j]])
            else:
                prev_tr.append(_predict_net(net, inp_tr))
                prev_va.append(_predict_net(net, inp_va))
        return self

    def predict(self, x) -> np.ndarray:
        """Learned joints [rad] for pose features ``x`` (N, 9), chained as trained."""
        self.check_fitted()
        xs = self.x_scaler_.forward(np.atleast_2d(np.asarray(x, dtype=float)))
        out = np.empty((xs.shape[0], self.n_joints_))
        prev = []
        for j in self.chain_:
            y = _predict_net(self.nets_[j], np.column_stack([xs] + prev))
            out[:, j] = y[:, 0]
            prev.append(y)
        return self.q_scaler_.inverse(out)


class GlobalIK(_PoseModel):
    """One network from the pose to all learned joints (the thesis's comparison)."""

    scheme = "global"

    def __init__(self, layers, config: TrainConfig | None = None):
        self.layers = layers
        self.config = config

    def _hidden(self) -> list[int]:
        """The hidden sizes (``layers`` as one list, or the one list of a list)."""
        one = self.layers[0] if self.layers and isinstance(self.layers[0], list | tuple) \
            else self.layers
        return list(map(int, one))

    def fit(self, dataset, progress=None, checkpoint=None):
        """Train the network; ``progress(0, iteration, validation_mse)`` follows it. One
        network has no finished part to keep: ``checkpoint`` is not used."""
        x_tr, q_tr = dataset.part("train")
        x_va, q_va = dataset.part("val")
        cfg = self.train_config
        start = time.monotonic()
        self.n_joints_ = q_tr.shape[1]
        self.x_scaler_ = Scaler.fit(dataset.x)
        self.q_scaler_ = Scaler.fit(dataset.q)
        self.net_, self.history_ = train_network(
            self._hidden(), self.x_scaler_.forward(x_tr), self.q_scaler_.forward(q_tr),
            self.x_scaler_.forward(x_va), self.q_scaler_.forward(q_va), cfg,
            report=_for_network(progress, 0),
            goal=goal_mse(cfg, 0.5 * (self.q_scaler_.hi - self.q_scaler_.lo)),
            deadline=network_deadline(start, cfg, 1))
        return self

    def predict(self, x) -> np.ndarray:
        """Learned joints [rad] for pose features ``x`` (N, 9)."""
        self.check_fitted()
        xs = self.x_scaler_.forward(np.atleast_2d(np.asarray(x, dtype=float)))
        return self.q_scaler_.inverse(_predict_net(self.net_, xs))
