"""Training of one tanh MLP on scaled data: Levenberg-Marquardt or L-BFGS, full batch,
MSE loss, early stopping on the validation set, seeded.

Levenberg-Marquardt (MATLAB's ``trainlm``) is the default for networks up to
``TrainConfig.lm_max_params`` weights: with the Jacobian of every residual it reaches
1e-5 rad where first-order and quasi-Newton methods stall near 1e-3 rad on the same net
(measured on the IRB140 J3 network: L-BFGS 1.7e-3 rad after 1000 iterations, LM 8e-5 rad
after 400). Larger networks fall back to L-BFGS (torch) after an Adam warm start.

Cost of one LM iteration (the IRB140's default J1-J3 training, 7000 samples, 20-20-20
networks, about 1100 weights): the Gauss-Newton matrix ``J^T J`` (BLAS syrk), the damped
solves (1.6 per iteration) and building ``J`` take about 35 %, 36 % and 22 %. The solve
is a Cholesky factor (half a general solve) and ``J`` is written in place. ``J^T J`` is
formed in float64: in float32 it takes half the time, but on the IRB140 J2's validation
MSE after 1000 iterations came out 5.5× higher, so single precision does not keep LM's
1e-5 rad.

A network stops at :attr:`TrainConfig.goal` (validation RMSE in joint units): on the
default IRB140 training J1 and J2 stop at about 130 and 400 iterations instead of 1000,
3.6× sooner, at the same test error within what moves between runs (the J3 network's;
``docs/learned-ik.md``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

__all__ = ["TrainConfig", "MLPWeights", "train_network", "goal_mse", "network_deadline",
           "GOAL"]

#: the default :attr:`TrainConfig.goal` [rad]: below what the IRB140's default J3 network
#: reaches (2-4e-5 rad, the part of the chain that sets its test error), so the networks
#: before it stop where more precision no longer shows in the chain's error
GOAL = 1e-5


@dataclass
class TrainConfig:
    """How networks are trained (shared by both schemes)."""

    epochs: int = 1000            # iterations of the second-order method
    method: str = "auto"          # "lm", "lbfgs" or "auto" (LM up to lm_max_params)
    lm_max_params: int = 4000
    adam_steps: int = 300         # warm start before L-BFGS
    adam_lr: float = 3e-3
    patience: int = 50            # iterations without validation improvement
    seed: int = 0
    #: a network's validation RMSE [rad, or m for a sliding joint] at which LM stops
    goal: float = GOAL
    #: the wall time [s] a model's whole fit may take (None: no bound), shared among its
    #: networks as each starts (:func:`network_deadline`); a network past its share stops
    #: after the iteration it is in, keeping its best weights so far
    time_budget_s: float | None = None


def tanh_inplace(a: np.ndarray) -> np.ndarray:
    """``tanh`` of a float64 array, in place, as ``1 - 2 / (e^{2a} + 1)``: numpy's
    ``tanh`` costs about twice its ``exp`` (25 against 11 ns an element on this
    project's VM), and the networks' inference is mostly their tanh. Within 4e-16 of
    ``np.tanh``; an exponential that overflows gives the limit 1, one that underflows -1.
    """
    with np.errstate(over="ignore"):
        np.multiply(a, 2.0, out=a)
        np.exp(a, out=a)
    a += 1.0
    np.divide(-2.0, a, out=a)
    a += 1.0
    return a


@dataclass
class MLPWeights:
    """A tanh MLP as arrays: ``layers = [(W (out, in), b (out,)), ...]``, linear output."""

    layers: list

    @property
    def n_params(self) -> int:
        return int(sum(w.size + b.size for w, b in self.layers))

    def __call__(self, x):
        last = len(self.layers) - 1
        a = x
        for i, (w, b) in enumerate(self.layers):
            a = a @ w.T
            a += b
            if i < last:
                tanh_inplace(a)
        return a

    def flat(self):
        return np.concatenate([np.concatenate([w.ravel(), b]) for w, b in self.layers])

    def with_flat(self, v):
        out, o = [], 0
        for w, b in self.layers:
            w2 = v[o:o + w.size].reshape(w.shape)
            o += w.size
            b2 = v[o:o + b.size]
            o += b.size
            out.append((w2, b2))
        return MLPWeights(out)

    def torch_module(self, dtype="float32"):
        import torch

        mods = []
        for i, (w, b) in enumerate(self.layers):
            lin = torch.nn.Linear(w.shape[1], w.shape[0])
            with torch.no_grad():
                lin.weight.copy_(torch.as_tensor(w))
                lin.bias.copy_(torch.as_tensor(b))
            mods.append(lin)
            if i < len(self.layers) - 1:
                mods.append(torch.nn.Tanh())
        return torch.nn.Sequential(*mods).to(getattr(torch, dtype))


def init_weights(sizes, rng):
    layers = []
    for a, b in zip(sizes[:-1], sizes[1:], strict=False):
        lim = math.sqrt(6.0 / (a + b))
        layers.append((rng.uniform(-lim, lim, (b, a)), np.zeros(b)))
    return MLPWeights(layers)


def forward_acts(net: MLPWeights, x):
    acts = [x]
    last = len(net.layers) - 1
    for i, (w, b) in enumerate(net.layers):
        z = acts[-1] @ w.T + b
        acts.append(tanh_inplace(z) if i < last else z)
    return acts


def jacobian(net: MLPWeights, acts, n_out_index=0, out=None):
    """d output / d parameters for every sample (N, P), by back-propagating per sample,
    written in place into ``out`` (N, P) when given (in :meth:`MLPWeights.flat` order)."""
    n = acts[0].shape[0]
    if out is None:
        out = np.empty((n, net.n_params))
    delta = np.zeros((n, net.layers[-1][0].shape[0]))
    delta[:, n_out_index] = 1.0
    ends = np.cumsum([w.size + b.size for w, b in net.layers])
    for i in range(len(net.layers) - 1, -1, -1):
        w, b = net.layers[i]
        a = acts[i]
        start = ends[i] - w.size - b.size
        block = out[:, start:start + w.size]
        block.shape = (n, w.shape[0], w.shape[1])   # a view (raises rather than copy)
        np.multiply(delta[:, :, None], a[:, None, :], out=block)
        out[:, start + w.size:ends[i]] = delta
        if i > 0:
            delta = (delta @ w) * (1.0 - acts[i] ** 2)
    return out


def _damped_step(a, diag, mu, g):
    """The LM step ``(A + mu diag(A)) \\ g`` by Cholesky: the damped Gauss-Newton matrix
    is symmetric positive definite, and a Cholesky factor costs half a general solve
    (numpy's, measured faster here than scipy's ``cho_factor``); ``None`` where it is not
    positive definite numerically, so the caller raises mu."""
    from scipy.linalg import solve_triangular

    damped = a.copy()
    damped[np.diag_indices_from(damped)] += mu * diag
    try:
        low = np.linalg.cholesky(damped)
    except np.linalg.LinAlgError:
        return None
    y = solve_triangular(low, g, lower=True, check_finite=False)
    return solve_triangular(low.T, y, lower=False, check_finite=False)


def network_deadline(start: float, cfg: TrainConfig, left: int) -> float | None:
    """The ``time.monotonic()`` at which a network starting now stops, when ``left``
    networks (this one included) share what is left of the fit's budget from ``start``:
    a network that stops early leaves its time to the later ones."""
    if cfg.time_budget_s is None:
        return None
    now = time.monotonic()
    return now + max(0.0, start + cfg.time_budget_s - now) / max(1, left)


def _out_of_time(deadline: float | None) -> bool:
    return deadline is not None and time.monotonic() >= deadline


def _train_lm(net, x_tr, y_tr, x_va, y_va, cfg, report, goal=0.0, deadline=None):
    n_out = y_tr.shape[1]
    n = x_tr.shape[0]
    w = net.flat()
    acts = forward_acts(net, x_tr)
    r = (acts[-1] - y_tr).ravel(order="F")
    cost = float(r @ r)
    mu = 1e-2
    best = (math.inf, w.copy(), 0)
    history = []
    jac = np.empty((n * n_out, w.size))
    for it in range(cfg.epochs):
        cur = net.with_flat(w)
        for k in range(n_out):
            jacobian(cur, acts, k, out=jac[k * n:(k + 1) * n])
        a = jac.T @ jac
        g = jac.T @ r
        diag = np.diag(a).copy() + 1e-9
        improved = False
        while mu < 1e10:
            step = _damped_step(a, diag, mu, g)
            if step is None:
                mu *= 4
                continue
            w2 = w - step
            acts2 = forward_acts(net.with_flat(w2), x_tr)
            r2 = (acts2[-1] - y_tr).ravel(order="F")
            c2 = float(r2 @ r2)
            if c2 < cost:
                w, acts, r, cost = w2, acts2, r2, c2
                mu = max(mu / 3, 1e-12)
                improved = True
                break
            mu *= 4
        v = float(np.mean((net.with_flat(w)(x_va) - y_va) ** 2))
        history.append(v)
        report(it + 1, v)
        if v < best[0] * (1 - 1e-9):
            best = (v, w.copy(), it)
        if not improved or it - best[2] > cfg.patience or v <= goal or _out_of_time(deadline):
            break
    return net.with_flat(best[1]), history


def _train_lbfgs(net, x_tr, y_tr, x_va, y_va, cfg, report, deadline=None):
    import torch

    mod = net.torch_module("float64")
    xt, yt = torch.as_tensor(x_tr), torch.as_tensor(y_tr)
    xv, yv = torch.as_tensor(x_va), torch.as_tensor(y_va)
    mse = torch.nn.MSELoss()
    best = [math.inf, None, 0]
    history = []

    def check(it):
        with torch.no_grad():
            v = float(mse(mod(xv), yv))
        history.append(v)
        report(it + 10, v)
        if v < best[0] * (1 - 1e-9):
            best[:] = [v, [p.detach().clone() for p in mod.parameters()], it]
        return it - best[2] > cfg.patience or _out_of_time(deadline)

    opt = torch.optim.Adam(mod.parameters(), lr=cfg.adam_lr)
    for _ in range(cfg.adam_steps):
        if _out_of_time(deadline):
            break
        opt.zero_grad()
        loss = mse(mod(xt), yt)
        loss.backward()
        opt.step()
    # max_iter > 1: with one iteration per call the line search gets a single evaluation
    lbfgs = torch.optim.LBFGS(mod.parameters(), lr=1.0, max_iter=10, history_size=50,
                              line_search_fn="strong_wolfe", tolerance_grad=1e-15,
                              tolerance_change=1e-20)

    def closure():
        lbfgs.zero_grad()
        loss = mse(mod(xt), yt)
        loss.backward()
        return loss

    for it in range(max(1, cfg.epochs // 10)):
        loss = lbfgs.step(closure)
        if not math.isfinite(float(loss.detach())) or check(it * 10):
            break
    if best[1] is not None:
        with torch.no_grad():
            for p, b in zip(mod.parameters(), best[1], strict=True):
                p.copy_(b)
    lins = [m for m in mod if isinstance(m, torch.nn.Linear)]
    return MLPWeights([(m.weight.detach().numpy().copy(), m.bias.detach().numpy().copy())
                       for m in lins]), history


def _silent(iteration, val_mse):
    pass


def goal_mse(cfg: TrainConfig, half_ranges) -> float:
    """:attr:`TrainConfig.goal` as the scaled validation MSE of a network whose outputs
    span ``half_ranges`` (the scaler's half ranges of its joints)."""
    half = np.atleast_1d(np.asarray(half_ranges, dtype=float))
    return float(np.mean((cfg.goal / half) ** 2))


def train_network(hidden, x_tr, y_tr, x_va, y_va, cfg: TrainConfig, seed_offset: int = 0,
                  report=None, goal: float = 0.0, deadline: float | None = None):
    """Train one MLP on scaled arrays; returns ``(weights, validation history)`` with the
    best-validation weights. ``report(iteration, validation_mse)`` is called as it goes;
    LM stops once the validation MSE is at or below ``goal`` (scaled, :func:`goal_mse`),
    and either method at ``deadline`` (``time.monotonic()``; None: none)."""
    report = report or _silent
    rng = np.random.default_rng(cfg.seed + 1000 * seed_offset)
    sizes = [x_tr.shape[1], *hidden, y_tr.shape[1]]
    net = init_weights(sizes, rng)
    method = cfg.method
    if method == "auto":
        method = "lm" if net.n_params <= cfg.lm_max_params else "lbfgs"
    if method == "lm":
        return _train_lm(net, x_tr, y_tr, x_va, y_va, cfg, report, goal, deadline)
    if method == "lbfgs":
        return _train_lbfgs(net, x_tr, y_tr, x_va, y_va, cfg, report, deadline)
    raise ValueError(f"unknown training method {method!r}")
