"""Where a search's trials live, and how a trial whose worker died is told from a live one.

A study may be shared by many search processes, on one machine (a journal file) or many
(an RDB URL such as ``postgresql://...``). No process may fail another's running trial
just because it is running: a trial is declared dead only when its worker has stopped
signalling for ``grace_s`` seconds.

* RDB storages use Optuna's own heartbeat (``heartbeat_interval``, ``grace_period``): the
  worker's optimize loop records it, and :func:`optuna.storages.fail_stale_trials` fails
  trials whose heartbeat is older than the grace period.
* Journal files have no heartbeat in Optuna, so the worker records one itself, as the
  trial's user attribute :data:`HEARTBEAT_ATTR` (seconds since the epoch), every
  ``grace_s / 4`` seconds, and :func:`fail_stale` fails a RUNNING trial whose last beat (or
  start) is older than ``grace_s``. Only public storage calls are used.
"""

from __future__ import annotations

import contextlib
import threading
import time
import warnings
from pathlib import Path

from ..errors import InputError
from ..io.files import check_folder

__all__ = ["make_storage", "fail_stale", "heartbeat", "tally", "HEARTBEAT_ATTR", "GRACE_S",
           "is_journal"]

#: seconds without a heartbeat after which a running trial is taken as dead
GRACE_S = 30
#: the user attribute that carries a journal trial's last heartbeat
HEARTBEAT_ATTR = "heartbeat_unix_s"

_RDB_SCHEMES = ("sqlite", "postgresql", "mysql", "mariadb", "oracle", "mssql")


def heartbeat_interval(grace_s: int) -> int:
    """Seconds between two heartbeats: four beats per grace period, at least one second."""
    return max(1, int(grace_s) // 4)


def _redacted(url: str) -> str:
    try:
        from sqlalchemy.engine import make_url

        return make_url(url).render_as_string(hide_password=True)
    except Exception:  # noqa: BLE001 - a URL too broken to parse is shown as given
        return url


def make_storage(url: str, *, grace_s: int = GRACE_S):
    """An Optuna storage from ``journal:PATH``, ``sqlite:///PATH`` or another RDB URL
    (``postgresql://user:pw@host/db``); bad URLs, missing folders and unreachable servers
    give :class:`InputError` before any work.

    Parameters
    ----------
    url : the storage URL.
    grace_s : seconds without a heartbeat before a running trial is failed (RDB storages
        get Optuna's heartbeat with this grace period).

    Returns
    -------
    optuna.storages.BaseStorage
    """
    import optuna

    if url.startswith("journal:"):
        from optuna.storages import JournalStorage
        from optuna.storages.journal import JournalFileBackend

        path = Path(url[len("journal:"):])
        if not path.name:
            raise InputError(f"storage {url!r}: give a journal file, journal:PATH")
        check_folder(path.parent, f"the folder of the search journal {path}")
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            return JournalStorage(JournalFileBackend(str(path)))
        except Exception as e:  # noqa: BLE001 - a damaged journal, a lock it cannot take
            raise InputError(f"cannot use the search journal {path}: {e}") from None
    scheme = url.split(":", 1)[0].split("+", 1)[0].lower()
    if scheme not in _RDB_SCHEMES or "://" not in url:
        raise InputError(f"unknown search storage {url!r}: use journal:PATH, "
                         "sqlite:///PATH or an RDB URL (postgresql://user:pw@host/db)")
    if scheme == "sqlite":
        db = url.split(":///", 1)[1] if ":///" in url else ""
        if db and db != ":memory:":
            folder = Path(db).parent
            if not folder.is_dir():
                raise InputError(f"storage {url!r}: folder {folder} does not exist")
    engine = {"connect_args": {"connect_timeout": 10}} if scheme == "postgresql" else {}
    try:
        with warnings.catch_warnings():   # the heartbeat is "experimental" since Optuna 2.9
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            return optuna.storages.RDBStorage(url, engine_kwargs=engine,
                                              heartbeat_interval=heartbeat_interval(grace_s),
                                              grace_period=int(grace_s))
    except Exception as e:  # noqa: BLE001 - sqlalchemy's many errors: driver, host, auth
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise InputError(f"cannot open the search storage {_redacted(url)}: {first}") from None


def is_journal(storage) -> bool:
    from optuna.storages import JournalStorage

    return isinstance(storage, JournalStorage)


def fail_stale(study, storage, grace_s: int) -> None:
    """Fail the running trials whose worker has been silent for ``grace_s`` seconds.
    Live trials, here or on another machine, are left alone."""
    import optuna

    if not is_journal(storage):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            optuna.storages.fail_stale_trials(study)
        return
    now = time.time()
    study_id = storage.get_study_id_from_name(study.study_name)
    for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        last = t.user_attrs.get(HEARTBEAT_ATTR)
        if last is None and t.datetime_start is not None:
            last = t.datetime_start.timestamp()
        if last is None or now - float(last) <= grace_s:
            continue
        trial_id = storage.get_trial_id_from_study_id_trial_number(study_id, t.number)
        with contextlib.suppress(optuna.exceptions.UpdateFinishedTrialError):
            storage.set_trial_state_values(trial_id, optuna.trial.TrialState.FAIL)


@contextlib.contextmanager
def heartbeat(trial, storage, grace_s: int):
    """While the block runs, record the journal trial's heartbeat (RDB storages have
    Optuna's own, so nothing is done for them)."""
    if not is_journal(storage):
        yield
        return
    stop = threading.Event()

    def beat():
        while True:
            with contextlib.suppress(Exception):   # a busy journal: the next beat will do
                trial.set_user_attr(HEARTBEAT_ATTR, time.time())
            if stop.wait(heartbeat_interval(grace_s)):
                return

    thread = threading.Thread(target=beat, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


def tally(study) -> tuple[int, int]:
    """``(finished, running)``: trials that used their share of the budget (complete or
    pruned) and trials running now."""
    import optuna

    states = optuna.trial.TrialState
    done = running = 0
    for t in study.get_trials(deepcopy=False):
        if t.state in (states.COMPLETE, states.PRUNED):
            done += 1
        elif t.state == states.RUNNING:
            running += 1
    return done, running
