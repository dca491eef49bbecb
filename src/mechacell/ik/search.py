"""Genetic-algorithm search of the network layers (thesis Section II §3.3, eq. 58) on Optuna.

Search space: 3–7 hidden layers of 10–80 neurons in steps of 5 and, for the sequential
scheme, the direction (from the base or from the TCP). The cost is eq. 58
(:func:`mechacell.ik.metrics.ga_cost`). Sequential: one study per joint (its network
takes the pose and the true earlier joints of the chosen direction); the direction whose
best networks cost least in total is kept. Global: one study.

The sampler is Optuna's NSGA-II, a genetic algorithm (selection, crossover, mutation).
The studies run in worker processes that share one storage, by default an append-only
journal file next to the model, and survive kill -9 of any of them (:mod:`.studies`:
exactly ``trials`` finished trials per study, a dead worker's trial failed after the
grace period and its budget run again); a trial here trains one network
(:class:`JointSearch`).

A new study starts from a ``baseline`` network (the library's default layers, in each
direction for the sequential scheme), enqueued as its first trials: most of the space
(3-7 layers of up to 80 neurons) is networks too large for Levenberg-Marquardt, which a
small search budget cannot explore, and the baseline keeps the pick at least as good, at
the search's budget, as not searching. It counts towards ``trials``.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np

from ..errors import InputError, require_int
from .metrics import ga_cost, joint_metrics
from .models import Scaler, joint_order
from .search_storage import GRACE_S, make_storage, tally
from .studies import PRUNE_EVERY, completed, prepare_study, run_study
from .training import TrainConfig, train_network

__all__ = ["run_search", "make_storage", "suggest_layers", "SPACE", "SearchResult",
           "JointSearch"]

SPACE = {"layers": (3, 7), "neurons": (10, 80, 5)}


@dataclass(frozen=True)
class SearchResult:
    """What a search chose and what it cost.

    ``trials`` counts the completed trials and ``pruned`` the pruned ones, per study (one
    study for the global scheme, one per joint for the sequential one), keyed by the
    study's name;
    ``costs_by_direction``: the sequential scheme's summed best eq. 58 cost per direction
    (``None`` for the global scheme).
    """

    scheme: str
    layers: str
    best_cost: float
    trials: dict[str, int]
    pruned: dict[str, int]
    wall_s: float
    costs_by_direction: dict[str, float] | None = None

    @property
    def total_trials(self) -> int:
        """Completed trials over all studies."""
        return sum(self.trials.values())

    @property
    def total_pruned(self) -> int:
        return sum(self.pruned.values())

    def as_dict(self) -> dict:
        return asdict(self)


def suggest_layers(trial) -> list[int]:
    lo, hi = SPACE["layers"]
    nlo, nhi, step = SPACE["neurons"]
    n = trial.suggest_int("n_layers", lo, hi)
    return [trial.suggest_int(f"n{i + 1}", nlo, nhi, step=step) for i in range(n)]


def reporter(trial):
    import optuna

    def report(iteration, val_mse):
        if iteration % PRUNE_EVERY == 0:
            trial.report(val_mse, iteration)
            if trial.should_prune():
                raise optuna.TrialPruned(f"validation MSE {val_mse:.3g} at iteration "
                                         f"{iteration}, worse than the median")
    return report


@dataclass(frozen=True)
class JointSearch:
    """A study's trials (a :class:`~mechacell.ik.studies.TrialWork`): each trains one
    network of suggested layers on the data set's poses ``x`` and joints ``q`` (its
    ``train`` and ``val`` rows), for ``joint`` (one joint of the sequential scheme, its
    direction searched among ``directions``) or all joints (``None``, the global
    scheme), and costs eq. 58."""

    x: np.ndarray
    q: np.ndarray
    train: np.ndarray
    val: np.ndarray
    joint: int | None
    directions: tuple
    epochs: int
    seed: int

    def prepare(self):
        xs = Scaler.fit(self.x).forward(self.x)
        qs = Scaler.fit(self.q).forward(self.q)
        return lambda trial: self._train(trial, xs, qs)

    def _train(self, trial, xs, qs) -> float:
        hidden = suggest_layers(trial)
        if self.joint is None:
            cols, target = [xs], qs
        else:
            d = trial.suggest_categorical("direction", list(self.directions))
            chain = joint_order(qs.shape[1], d)
            before = chain[: chain.index(self.joint)]
            cols, target = [xs] + [qs[:, [k]] for k in before], qs[:, [self.joint]]
        inp = np.column_stack(cols)
        tr, va = self.train, self.val
        net, _ = train_network(hidden, inp[tr], target[tr], inp[va], target[va],
                               TrainConfig(epochs=self.epochs, seed=self.seed, patience=20),
                               report=reporter(trial))
        m_tr = joint_metrics(net(inp[tr]), target[tr])
        m_va = joint_metrics(net(inp[va]), target[va])
        trial.set_user_attr("val_nrmse", m_va["nrmse"])
        return ga_cost(m_va, m_tr)


def _baseline_params(layers, directions) -> list[dict]:
    if not layers:
        return []
    base = {"n_layers": len(layers)} | {f"n{i + 1}": int(n) for i, n in enumerate(layers)}
    return [base | {"direction": d} for d in directions] if directions else [base]


def run_search(robot, dataset, *, scheme="sequential-base", trials=30, workers=1,
               storage="journal:search.log", resume=False, epochs=150, seed=0,
               on_progress=None, study_prefix=None, baseline=None, prune=True,
               grace_s=GRACE_S) -> SearchResult:
    """Run the search and return what it chose.

    Parameters
    ----------
    robot, dataset : the robot and its :class:`~mechacell.ik.dataset.IKDataset`.
    scheme : ``sequential-base``, ``sequential-tcp`` (either: the direction is searched)
        or ``global``.
    trials : finished trials per study (complete or pruned; the baseline counts).
    workers : worker processes of this search.
    storage : ``journal:PATH``, ``sqlite:///PATH`` or an RDB URL; studies in it are shared
        with every process that names them.
    resume : continue (or join) existing studies; without it an existing study is refused.
    epochs : training iterations of each trial.
    seed : seed of the sampler and the trials' initial weights.
    on_progress : ``on_progress(study_name, finished, trials)``, called about twice a
        second while a study runs (the CLI draws its progress bar from it).
    study_prefix : the studies' name prefix (default: the robot file's hash and the seed).
    baseline : hidden sizes tried first in every new study (``None``: none).
    prune : stop trials whose validation error trails the median (they count towards
        ``trials`` but are never picked).
    grace_s : seconds without a heartbeat before another process's running trial is
        declared dead and its budget run again.

    Returns
    -------
    SearchResult
    """
    import optuna

    trials = require_int("trials", trials, low=1)
    workers = require_int("workers", workers, low=1)
    epochs = require_int("search epochs", epochs, low=1)
    grace_s = require_int("grace period", grace_s, low=2)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    store = make_storage(storage, grace_s=grace_s)   # a bad URL fails before any work
    prefix = study_prefix or f"{robot.source_hash[:10]}-{dataset.meta['seed']}"
    n = dataset.q.shape[1]
    sequential = scheme.startswith("sequential")
    jobs = [(f"{prefix}-seq-J{j + 1}", j) for j in range(n)] if sequential else [
        (f"{prefix}-global", None)]
    t0 = time.perf_counter()
    if baseline is not None:
        lo, hi = SPACE["layers"]
        nlo, nhi, step = SPACE["neurons"]
        if not (lo <= len(baseline) <= hi and all(nlo <= n <= nhi and n % step == 0
                                                   for n in baseline)):
            raise InputError(f"baseline layers {baseline} are outside the search space "
                             f"({lo}-{hi} layers of {nlo}-{nhi} neurons in steps of {step})")
    seeds = _baseline_params(baseline, ["base", "tcp"] if sequential else [])
    if resume:
        held = {st.study_name for st in optuna.get_all_study_summaries(store)}
        if not held & {name for name, _ in jobs}:
            raise InputError(f"nothing to resume: the storage holds no study of this search "
                             f"({jobs[0][0]}{', ...' if len(jobs) > 1 else ''}); start it "
                             "without resume", parameter="resume")
    for k, (name, joint) in enumerate(jobs):
        study = prepare_study(store, name, resume, seed, trials, seeds)
        if tally(study)[0] >= trials:
            continue
        work = JointSearch(dataset.x, dataset.q, dataset.train, dataset.val, joint,
                           ("base", "tcp"), epochs, seed)
        run_study(study, storage, work, trials=trials, workers=workers, seed=seed + 100 * k,
                  prune=prune, grace_s=grace_s, on_progress=on_progress)
    studies, pruned = {}, {}
    for name, joint in jobs:
        study = optuna.load_study(study_name=name, storage=store)
        done = completed(study)
        pruned[name] = tally(study)[0] - len(done)
        if not done:
            raise InputError(f"study {name} has no finished trial")
        studies[name] = (joint, done)
    if not sequential:
        best = min(studies[jobs[0][0]][1], key=lambda t: t.value)
        layers = [best.params[f"n{i + 1}"] for i in range(best.params["n_layers"])]
        name = jobs[0][0]
        return SearchResult("global", ",".join(map(str, layers)), best.value,
                            {name: len(studies[name][1])}, {name: pruned[name]},
                            time.perf_counter() - t0)
    totals = {}
    for d in ("base", "tcp"):
        picks = []
        for _name, (_joint, done) in studies.items():
            cand = [t for t in done if t.params.get("direction") == d]
            picks.append(min(cand, key=lambda t: t.value) if cand else None)
        if all(p is not None for p in picks):
            totals[d] = (sum(p.value for p in picks), picks)
    if not totals:
        raise InputError("no direction has a finished trial for every joint; run more trials")
    d = min(totals, key=lambda k: totals[k][0])
    layers = ";".join(",".join(str(p.params[f"n{i + 1}"]) for i in range(p.params["n_layers"]))
                      for p in totals[d][1])
    return SearchResult(f"sequential-{d}", layers, totals[d][0],
                        {name: len(done) for name, (_, done) in studies.items()}, pruned,
                        time.perf_counter() - t0, {k: v[0] for k, v in totals.items()})


