"""Optuna studies run by worker processes that survive kill -9 of any of them.

Trials run in worker processes that share one storage: by default an append-only journal
file (safe under kill -9: a finished trial is on disk before the next starts), or any
Optuna storage URL (``postgresql://...``) so processes on many machines can share one
study (``resume`` joins or continues it). Each worker runs trials until the study holds
``trials`` finished ones (complete or pruned), exactly: a trial is only started while the
finished and running ones leave room, and a trial that finds the budget taken by
lower-numbered ones at its start stands down (FAIL, user attribute ``surplus``). A trial
whose worker died (kill -9, a lost machine) is failed once its heartbeat is ``grace_s``
old (:mod:`.search_storage`), and a live worker runs its budget again; a live trial of
another process is never touched. Workers die with their parent.

What a trial does is a :class:`TrialWork`'s (the layer search's is
:class:`mechacell.ik.search.JointSearch`): this module knows nothing of networks.
Optuna is imported where it is used: about a second of start-up that a command without
a search must not pay.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable
from typing import Protocol

from ..children import die_with_parent
from ..errors import EXIT_INTERRUPTED, InputError, SearchWorkerError
from ..interrupts import interrupts_delivered
from ..threads import limit_threads, share_of_cores
from .search_storage import fail_stale, heartbeat, make_storage, tally

__all__ = ["TrialWork", "run_study", "prepare_study", "completed", "sampler", "pruner",
           "PRUNE_EVERY"]

#: a trial reports its validation MSE every this many iterations; the median pruner stops
#: it when it is worse than the median of earlier trials at the same iteration
PRUNE_EVERY = 10


class TrialWork(Protocol):
    """What a study's trials do. Sent to each spawned worker (so it must pickle), where
    :meth:`prepare` runs once and returns the objective ``f(trial) -> cost`` every
    trial of that worker calls."""

    def prepare(self) -> Callable[[object], float]: ...


def pruner(enabled: bool):
    """The median pruner at every :data:`PRUNE_EVERY` reports, or none."""
    import optuna

    if not enabled:
        return optuna.pruners.NopPruner()
    # the first trials (the baseline among them) run in full to set the median
    return optuna.pruners.MedianPruner(n_startup_trials=4, n_warmup_steps=2 * PRUNE_EVERY,
                                       interval_steps=PRUNE_EVERY)


class _Surplus(Exception):
    """The budget was taken by lower-numbered trials when this one started."""


def _guarded(objective, trials: int, storage, grace_s: int):
    """``objective`` as a study runs it: the trial names its worker, stands down when
    lower-numbered trials fill the budget, and beats its heartbeat while it runs."""
    who = f"{socket.gethostname()}:{os.getpid()}"

    def run(trial):
        trial.set_user_attr("worker", who)
        if _budget_taken_below(trial, trials):
            trial.set_user_attr("surplus", True)
            raise _Surplus(f"trial {trial.number}: the budget of {trials} is taken")
        with heartbeat(trial, storage, grace_s):
            return objective(trial)

    return run


def _budget_taken_below(trial, trials: int) -> bool:
    """Whether lower-numbered trials, finished or running, already fill the budget."""
    import optuna

    states = optuna.trial.TrialState
    live = (states.COMPLETE, states.PRUNED, states.RUNNING)
    below = sum(t.number < trial.number and t.state in live
                for t in trial.study.get_trials(deepcopy=False))
    return below >= trials


def sampler(trials: int, seed: int):
    """NSGA-II, a genetic algorithm (selection, crossover, mutation)."""
    import optuna

    # small generations so that a search of a few dozen trials evolves (the default 50
    # would make it a random search)
    return optuna.samplers.NSGAIISampler(population_size=max(4, min(20, trials // 3)),
                                         seed=seed)


#: seconds a worker waits before looking again when running trials fill the budget
_POLL_S = 0.5


_TERMINATING = threading.Event()


#: set once the worker's own clean-up runs: a second stop must not interrupt it
_CLEANING = threading.Event()


def _on_terminate(signum, frame):
    _TERMINATING.set()
    if not _CLEANING.is_set():
        # Optuna fails the running trial, then the worker exits; a stop that a callback
        # dropped (mechacell.interrupts) comes here again
        raise KeyboardInterrupt


def _worker(storage_url, study_name, work, seed, trials, prune, grace_s, parent_pid,
            threads):
    import optuna

    die_with_parent(parent_pid)
    limit_threads(threads)   # the workers train side by side: each its share of the cores
    # Ctrl-C reaches every process of the terminal; the parent handles it and stops us
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _on_terminate)
    optuna.logging.set_verbosity(optuna.logging.ERROR)
    try:
        with interrupts_delivered(signal.SIGTERM):
            _run_trials(storage_url, study_name, work, seed, trials, prune, grace_s)
    except KeyboardInterrupt:
        _CLEANING.set()
        sys.exit(EXIT_INTERRUPTED)
    except BaseException:
        _CLEANING.set()
        # the stop can land inside the storage's file lock, whose clean-up then fails
        # (a lock file removed twice) in its place: still the stop, not a crash
        if _TERMINATING.is_set():
            sys.exit(EXIT_INTERRUPTED)
        raise


def _run_trials(storage_url, study_name, work, seed, trials, prune, grace_s):
    """A worker's trials, one at a time, until the study holds ``trials`` finished."""
    import optuna

    storage = make_storage(storage_url, grace_s=grace_s)
    study = optuna.load_study(study_name=study_name, storage=storage,
                              sampler=sampler(trials, seed), pruner=pruner(prune))
    objective = _guarded(work.prepare(), trials, storage, grace_s)
    while True:
        fail_stale(study, storage, grace_s)
        done, running = tally(study)
        if done >= trials:
            return
        if done + running >= trials:   # the rest is running, here or elsewhere
            time.sleep(_POLL_S)
            continue
        study.optimize(objective, n_trials=1, catch=(_Surplus,))


def completed(study):
    """The completed trials (the ones a pick may take; pruned ones count in :func:`tally`)."""
    import optuna

    return study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))


def prepare_study(storage, name: str, resume: bool, seed: int, trials: int, baselines=()):
    """The study ``name`` in ``storage``, created (its first trials the ``baselines``'
    parameters) or, with ``resume``, loaded; an existing one without ``resume`` is
    refused (:class:`InputError` on ``resume``)."""
    import optuna

    names = [s.study_name for s in optuna.get_all_study_summaries(storage)]
    if name in names and not resume:
        raise InputError(f"study {name!r} already exists in the storage: continue it, "
                         "or join a search running elsewhere (resume)", parameter="resume")
    study = optuna.create_study(study_name=name, storage=storage, direction="minimize",
                                sampler=sampler(trials, seed), load_if_exists=True)
    if not study.get_trials(deepcopy=False):
        for params in baselines[:trials]:
            study.enqueue_trial(params)
    return study


def run_study(study, storage_url: str, work: TrialWork, *, trials: int, workers: int,
              seed: int, prune: bool, grace_s: int, on_progress=None) -> None:
    """Run ``study`` (from :func:`prepare_study`) to ``trials`` finished trials in
    ``workers`` processes of ``work``, each with its share of the cores and its own seed;
    ``on_progress(name, finished, trials)`` about twice a second. A worker that fails is
    :class:`SearchWorkerError` (the finished trials kept); Ctrl-C stops the workers and
    is re-raised."""
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_worker,
                         args=(storage_url, study.study_name, work, seed + i, trials, prune,
                               grace_s, os.getpid(), share_of_cores(workers)))
             for i in range(workers)]
    _run_workers(procs, study, trials, study.study_name, on_progress)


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
