"""Genetic-algorithm search of the network layers (thesis Section II §3.3, eq. 58) on Optuna.

Search space: 3–7 hidden layers of 10–80 neurons in steps of 5 and, for the sequential
scheme, the direction (from the base or from the TCP). The cost is eq. 58
(:func:`mechacell.ik.metrics.ga_cost`). Sequential: one study per joint (its network
takes the pose and the true earlier joints of the chosen direction); the direction whose
best networks cost least in total is kept. Global: one study.

The sampler is Optuna's NSGA-II, a genetic algorithm (selection, crossover, mutation).
Trials run in worker processes that share one storage: by default an append-only journal
file next to the model (safe under kill -9: a finished trial is on disk before the next
starts), or any Optuna storage URL (``postgresql://...``) so workers on many machines can
join one study. ``resume`` continues a study, counting only finished trials; trials that
were running when a worker died are marked failed.

A new study starts from a ``baseline`` network (the library's default layers, in each
direction for the sequential scheme), enqueued as its first trials: most of the space
(3-7 layers of up to 80 neurons) is networks too large for Levenberg-Marquardt, which a
small search budget cannot explore, and the baseline keeps the pick at least as good, at
the search's budget, as not searching. It counts towards ``trials``.
"""

from __future__ import annotations

import multiprocessing as mp
import time

import numpy as np

from ..errors import InputError
from .metrics import ga_cost, joint_metrics
from .models import Scaler, joint_order
from .training import TrainConfig, train_network

__all__ = ["run_search", "make_storage", "suggest_layers", "SPACE"]

SPACE = {"layers": (3, 7), "neurons": (10, 80, 5)}


def make_storage(url: str):
    """An Optuna storage from ``journal:PATH``, ``sqlite:///PATH`` or an RDB URL."""
    import optuna

    if url.startswith("journal:"):
        from optuna.storages import JournalStorage
        from optuna.storages.journal import JournalFileBackend

        return JournalStorage(JournalFileBackend(url[len("journal:"):]))
    return optuna.storages.RDBStorage(url)


def suggest_layers(trial) -> list[int]:
    lo, hi = SPACE["layers"]
    nlo, nhi, step = SPACE["neurons"]
    n = trial.suggest_int("n_layers", lo, hi)
    return [trial.suggest_int(f"n{i + 1}", nlo, nhi, step=step) for i in range(n)]


#: a trial reports its validation MSE every this many iterations; the median pruner stops
#: it when it is worse than the median of earlier trials at the same iteration
PRUNE_EVERY = 10


def _pruner(enabled: bool):
    import optuna

    if not enabled:
        return optuna.pruners.NopPruner()
    # the first trials (the baseline among them) run in full to set the median
    return optuna.pruners.MedianPruner(n_startup_trials=4, n_warmup_steps=2 * PRUNE_EVERY,
                                       interval_steps=PRUNE_EVERY)


def _reporter(trial):
    import optuna

    def report(iteration, val_mse):
        if iteration % PRUNE_EVERY == 0:
            trial.report(val_mse, iteration)
            if trial.should_prune():
                raise optuna.TrialPruned(f"validation MSE {val_mse:.3g} at iteration "
                                         f"{iteration}, worse than the median")
    return report


def _objective_factory(x, q, train, val, joint, directions, epochs, seed):
    xs = Scaler.fit(x).forward(x)
    qs = Scaler.fit(q).forward(q)
    n = q.shape[1]

    def objective(trial):
        hidden = suggest_layers(trial)
        if joint is None:
            cols, target = [xs], qs
        else:
            d = trial.suggest_categorical("direction", directions)
            chain = joint_order(n, d)
            before = chain[: chain.index(joint)]
            cols, target = [xs] + [qs[:, [k]] for k in before], qs[:, [joint]]
        inp = np.column_stack(cols)
        net, _ = train_network(hidden, inp[train], target[train], inp[val], target[val],
                               TrainConfig(epochs=epochs, seed=seed, patience=20),
                               report=_reporter(trial))
        m_tr = joint_metrics(net(inp[train]), target[train])
        m_va = joint_metrics(net(inp[val]), target[val])
        trial.set_user_attr("val_nrmse", m_va["nrmse"])
        return ga_cost(m_va, m_tr)

    return objective


def _sampler(trials, seed):
    import optuna

    # small generations so that a search of a few dozen trials evolves (the default 50
    # would make it a random search)
    return optuna.samplers.NSGAIISampler(population_size=max(4, min(20, trials // 3)),
                                         seed=seed)


def _worker(storage_url, study_name, n_trials, payload, seed, trials, prune):
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.load_study(study_name=study_name, storage=make_storage(storage_url),
                              sampler=_sampler(trials, seed), pruner=_pruner(prune))
    study.optimize(_objective_factory(*payload), n_trials=n_trials)


def _complete(study, *, or_pruned: bool = False):
    """Completed trials; with ``or_pruned``, every trial that used its share of the budget."""
    import optuna

    done = {optuna.trial.TrialState.COMPLETE}
    if or_pruned:
        done.add(optuna.trial.TrialState.PRUNED)
    return [t for t in study.get_trials(deepcopy=False) if t.state in done]


def _prepare(storage_url, name, resume, seed, trials, baselines=()):
    import optuna

    storage = make_storage(storage_url)
    names = [s.study_name for s in optuna.get_all_study_summaries(storage)]
    if name in names and not resume:
        raise InputError(f"study {name!r} already exists in {storage_url}; pass --resume to "
                         "continue it")
    study = optuna.create_study(study_name=name, storage=storage, direction="minimize",
                                sampler=_sampler(trials, seed), load_if_exists=True)
    existing = study.get_trials(deepcopy=False)
    for t in existing:  # left RUNNING by a killed worker
        if t.state == optuna.trial.TrialState.RUNNING:
            storage.set_trial_state_values(t._trial_id, optuna.trial.TrialState.FAIL)
    if not existing:
        for params in baselines[:trials]:
            study.enqueue_trial(params)
    return study


def _baseline_params(layers, directions) -> list[dict]:
    if not layers:
        return []
    base = {"n_layers": len(layers)} | {f"n{i + 1}": int(n) for i, n in enumerate(layers)}
    return [base | {"direction": d} for d in directions] if directions else [base]


def run_search(robot, dataset, *, scheme="sequential-base", trials=30, workers=1,
               storage="journal:search.log", resume=False, epochs=150, seed=0,
               progress=True, study_prefix=None, baseline=None, prune=True) -> dict:
    """Run the search; returns the chosen ``layers`` string, ``scheme`` and the studies.
    ``baseline``: hidden sizes tried first in every new study (``None``: none);
    ``prune``: stop trials whose validation error trails the median (they count towards
    ``trials`` but are never picked)."""
    import optuna

    if trials < 1 or workers < 1:
        raise InputError("trials and workers must be >= 1")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    prefix = study_prefix or f"{robot.source_hash[:10]}-{dataset.meta['seed']}"
    n = dataset.q.shape[1]
    sequential = scheme.startswith("sequential")
    jobs = [(f"{prefix}-seq-J{j + 1}", j) for j in range(n)] if sequential else [
        (f"{prefix}-global", None)]
    t0 = time.perf_counter()
    ctx = mp.get_context("spawn")
    if baseline is not None:
        lo, hi = SPACE["layers"]
        nlo, nhi, step = SPACE["neurons"]
        if not (lo <= len(baseline) <= hi and all(nlo <= n <= nhi and n % step == 0
                                                   for n in baseline)):
            raise InputError(f"baseline layers {baseline} are outside the search space "
                             f"({lo}-{hi} layers of {nlo}-{nhi} neurons in steps of {step})")
    seeds = _baseline_params(baseline, ["base", "tcp"] if sequential else [])
    for k, (name, joint) in enumerate(jobs):
        study = _prepare(storage, name, resume, seed, trials, seeds)
        remaining = trials - len(_complete(study, or_pruned=True))
        if remaining <= 0:
            continue
        payload = (dataset.x, dataset.q, dataset.train, dataset.val, joint,
                   ["base", "tcp"], epochs, seed)
        shares = [remaining // workers + (i < remaining % workers) for i in range(workers)]
        procs = [ctx.Process(target=_worker,
                             args=(storage, name, share, payload, seed + 100 * k + i, trials,
                                   prune))
                 for i, share in enumerate(shares) if share > 0]
        for p in procs:
            p.start()
        _watch(study, trials, procs, name, progress)
        for p in procs:
            p.join()
            if p.exitcode not in (0, None):
                raise InputError(f"a search worker of {name} failed (exit {p.exitcode}); "
                                 "rerun with --resume")
    studies, pruned = {}, {}
    for name, joint in jobs:
        study = optuna.load_study(study_name=name, storage=make_storage(storage))
        done = _complete(study)
        pruned[name] = len(_complete(study, or_pruned=True)) - len(done)
        if not done:
            raise InputError(f"study {name} has no finished trial")
        studies[name] = (joint, done)
    if not sequential:
        best = min(studies[jobs[0][0]][1], key=lambda t: t.value)
        layers = [best.params[f"n{i + 1}"] for i in range(best.params["n_layers"])]
        return {"scheme": "global", "layers": ",".join(map(str, layers)),
                "best_cost": best.value, "trials": len(studies[jobs[0][0]][1]),
                "pruned": pruned[jobs[0][0]],
                "wall_s": time.perf_counter() - t0}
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
    return {"scheme": f"sequential-{d}", "layers": layers, "best_cost": totals[d][0],
            "costs_by_direction": {k: v[0] for k, v in totals.items()},
            "trials": {name: len(done) for name, (_, done) in studies.items()},
            "pruned": pruned,
            "wall_s": time.perf_counter() - t0}


def _watch(study, trials, procs, name, progress):
    if not progress:
        return
    from rich.progress import Progress

    with Progress(transient=True) as bar:
        task = bar.add_task(f"GA {name}", total=trials)
        while any(p.is_alive() for p in procs):
            bar.update(task, completed=len(_complete(study, or_pruned=True)))
            time.sleep(0.5)
        bar.update(task, completed=len(_complete(study, or_pruned=True)))
