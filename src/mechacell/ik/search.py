"""Genetic-algorithm search of the network layers (thesis Section II §3.3, eq. 58) on Optuna.

Search space: 3–7 hidden layers of 10–80 neurons in steps of 5 and, for the sequential
scheme, the direction (from the base or from the TCP). The cost is eq. 58
(:func:`mechacell.ik.metrics.ga_cost`). Sequential: one study per joint (its network
takes the pose and the true earlier joints of the chosen direction); the direction whose
best networks cost least in total is kept. Global: one study.

The sampler is Optuna's NSGA-II, a genetic algorithm (selection, crossover, mutation).
Trials run in worker processes that share one storage: by default an append-only journal
file next to the model (safe under kill -9: a finished trial is on disk before the next
starts), or any Optuna storage URL (``postgresql://...``) so search processes on many
machines can share one study (``resume`` joins or continues it). Each worker runs trials
until the study holds ``trials`` finished ones (complete or pruned), exactly: a trial is
only started while the finished and running ones leave room, and a trial that finds the
budget taken by lower-numbered ones at its start stands down (FAIL, user attribute
``surplus``). A trial whose worker died (kill -9, a lost machine) is failed once its
heartbeat is ``grace_s`` old (:mod:`.search_storage`), and a live worker runs its budget
again; a live trial of another process is never touched. Workers die with their parent.

A new study starts from a ``baseline`` network (the library's default layers, in each
direction for the sequential scheme), enqueued as its first trials: most of the space
(3-7 layers of up to 80 neurons) is networks too large for Levenberg-Marquardt, which a
small search budget cannot explore, and the baseline keeps the pick at least as good, at
the search's budget, as not searching. It counts towards ``trials``.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import socket
import sys
import threading
import time
from dataclasses import asdict, dataclass

import numpy as np

from ..errors import EXIT_INTERRUPTED, InputError, SearchWorkerError, require_int
from ..threads import limit_threads, share_of_cores
from .metrics import ga_cost, joint_metrics
from .models import Scaler, joint_order
from .search_storage import GRACE_S, fail_stale, heartbeat, make_storage, tally
from .training import TrainConfig, train_network

__all__ = ["run_search", "make_storage", "suggest_layers", "SPACE", "SearchResult"]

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


def reporter(trial):
    import optuna

    def report(iteration, val_mse):
        if iteration % PRUNE_EVERY == 0:
            trial.report(val_mse, iteration)
            if trial.should_prune():
                raise optuna.TrialPruned(f"validation MSE {val_mse:.3g} at iteration "
                                         f"{iteration}, worse than the median")
    return report


class _Surplus(Exception):
    """The budget was taken by lower-numbered trials when this one started."""


def _objective_factory(x, q, train, val, joint, directions, epochs, seed, trials, storage,
                       grace_s):
    xs = Scaler.fit(x).forward(x)
    qs = Scaler.fit(q).forward(q)
    n = q.shape[1]
    who = f"{socket.gethostname()}:{os.getpid()}"

    def objective(trial):
        trial.set_user_attr("worker", who)
        if _budget_taken_below(trial, trials):
            trial.set_user_attr("surplus", True)
            raise _Surplus(f"trial {trial.number}: the budget of {trials} is taken")
        with heartbeat(trial, storage, grace_s):
            return _train_trial(trial, xs, qs, train, val, joint, directions, epochs, seed, n)

    return objective


def _budget_taken_below(trial, trials: int) -> bool:
    """Whether lower-numbered trials, finished or running, already fill the budget."""
    import optuna

    states = optuna.trial.TrialState
    live = (states.COMPLETE, states.PRUNED, states.RUNNING)
    below = sum(t.number < trial.number and t.state in live
                for t in trial.study.get_trials(deepcopy=False))
    return below >= trials


def _train_trial(trial, xs, qs, train, val, joint, directions, epochs, seed, n):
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
                           report=reporter(trial))
    m_tr = joint_metrics(net(inp[train]), target[train])
    m_va = joint_metrics(net(inp[val]), target[val])
    trial.set_user_attr("val_nrmse", m_va["nrmse"])
    return ga_cost(m_va, m_tr)


def _sampler(trials, seed):
    import optuna

    # small generations so that a search of a few dozen trials evolves (the default 50
    # would make it a random search)
    return optuna.samplers.NSGAIISampler(population_size=max(4, min(20, trials // 3)),
                                         seed=seed)


#: seconds a worker waits before looking again when running trials fill the budget
_POLL_S = 0.5


def _die_with_parent(parent_pid: int) -> None:
    """End this worker when the search process that started it ends, even by kill -9:
    Linux's parent-death signal where there is one, and a watcher thread everywhere."""
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)   # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:   # the parent died before the signal was set
        os._exit(1)

    def watch():
        while True:
            time.sleep(1.0)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


_TERMINATING = threading.Event()


def _on_terminate(signum, frame):
    # once: a second stop must not interrupt the first one's clean-up
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    _TERMINATING.set()
    raise KeyboardInterrupt   # Optuna fails the running trial, then the worker exits


def _worker(storage_url, study_name, payload, seed, trials, prune, grace_s, parent_pid,
            threads):
    import optuna

    _die_with_parent(parent_pid)
    limit_threads(threads)   # the workers train side by side: each its share of the cores
    # Ctrl-C reaches every process of the terminal; the parent handles it and stops us
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _on_terminate)
    optuna.logging.set_verbosity(optuna.logging.ERROR)
    try:
        storage = make_storage(storage_url, grace_s=grace_s)
        study = optuna.load_study(study_name=study_name, storage=storage,
                                  sampler=_sampler(trials, seed), pruner=_pruner(prune))
        objective = _objective_factory(*payload, trials, storage, grace_s)
        while True:
            fail_stale(study, storage, grace_s)
            done, running = tally(study)
            if done >= trials:
                return
            if done + running >= trials:   # the rest is running, here or elsewhere
                time.sleep(_POLL_S)
                continue
            study.optimize(objective, n_trials=1, catch=(_Surplus,))
    except KeyboardInterrupt:
        sys.exit(EXIT_INTERRUPTED)
    except BaseException:
        # the stop can land inside the storage's file lock, whose clean-up then fails
        # (a lock file removed twice) in its place: still the stop, not a crash
        if _TERMINATING.is_set():
            sys.exit(EXIT_INTERRUPTED)
        raise


def _complete(study):
    """The completed trials (the ones a pick may take; pruned ones count in :func:`tally`)."""
    import optuna

    return study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))


def _prepare(storage, name, resume, seed, trials, baselines=()):
    import optuna

    names = [s.study_name for s in optuna.get_all_study_summaries(storage)]
    if name in names and not resume:
        raise InputError(f"study {name!r} already exists in the storage: continue it, "
                         "or join a search running elsewhere (resume)", parameter="resume")
    study = optuna.create_study(study_name=name, storage=storage, direction="minimize",
                                sampler=_sampler(trials, seed), load_if_exists=True)
    if not study.get_trials(deepcopy=False):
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
    ctx = mp.get_context("spawn")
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
        study = _prepare(store, name, resume, seed, trials, seeds)
        if tally(study)[0] >= trials:
            continue
        payload = (dataset.x, dataset.q, dataset.train, dataset.val, joint,
                   ["base", "tcp"], epochs, seed)
        procs = [ctx.Process(target=_worker,
                             args=(storage, name, payload, seed + 100 * k + i, trials, prune,
                                   grace_s, os.getpid(), share_of_cores(workers)))
                 for i in range(workers)]
        _run_workers(procs, study, trials, name, on_progress)
    studies, pruned = {}, {}
    for name, joint in jobs:
        study = optuna.load_study(study_name=name, storage=store)
        done = _complete(study)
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


def _run_workers(procs, study, trials, name, on_progress) -> None:
    """Start the workers, report progress until they end, and say how a worker failed.
    Ctrl-C stops them (their running trials fail, finished ones stay) and is re-raised."""
    # started with Ctrl-C ignored, which a new interpreter keeps: a Ctrl-C while a worker
    # is still importing would otherwise print its traceback; the parent stops them
    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        for p in procs:
            p.start()
    finally:
        if main:
            signal.signal(signal.SIGINT, old)
    try:
        while any(p.is_alive() for p in procs):
            if on_progress:
                on_progress(name, tally(study)[0], trials)
            time.sleep(_POLL_S)
    except KeyboardInterrupt:
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            p.join(10)
            if p.is_alive():
                p.kill()
        raise
    for p in procs:
        p.join()
    if on_progress:
        on_progress(name, tally(study)[0], trials)
    bad = [p.exitcode for p in procs if p.exitcode not in (0, None)]
    if bad:
        raise SearchWorkerError(f"a search worker of {name} failed (exit {bad[0]}); its "
                                "finished trials are kept: continue the search (resume)",
                                parameter="resume")
