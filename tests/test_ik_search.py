import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mechacell.ik import make_dataset
from mechacell.ik.search import make_storage, run_search
from mechacell.robotics import load_robot


def _complete(storage_url, name):
    import optuna

    try:
        study = optuna.load_study(study_name=name, storage=make_storage(storage_url))
    except KeyError:
        return 0
    # a pruned trial has finished too (it used its share of the budget)
    done = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
    return sum(t.state in done for t in study.get_trials())


@pytest.mark.slow
def test_search_runs_resumes_and_refuses_to_clobber(tmp_path):
    rb = load_robot("irb140")
    ds = make_dataset(rb, 300, 0)          # small: the bookkeeping is tested, not the nets
    url = f"journal:{tmp_path / 'g.log'}"
    first = run_search(rb, ds, scheme="global", trials=3, workers=2, storage=url, epochs=2)
    assert first.scheme == "global" and first.total_trials + first.total_pruned == 3
    assert list(first.trials) == list(first.pruned)          # one study, by name
    layers = [int(v) for v in first.layers.split(",")]
    assert 3 <= len(layers) <= 7 and all(10 <= n <= 80 and n % 5 == 0 for n in layers)
    from mechacell.errors import InputError

    with pytest.raises(InputError) as refused:
        run_search(rb, ds, scheme="global", trials=3, storage=url, epochs=5)
    assert refused.value.parameter == "resume"
    more = run_search(rb, ds, scheme="global", trials=5, workers=1, storage=url, epochs=2,
                      resume=True)
    assert more.total_trials == 5


def test_a_new_search_starts_from_the_baseline_in_both_directions(tmp_path):
    import optuna

    rb = load_robot("irb140")
    ds = make_dataset(rb, 400, 0)
    url = f"journal:{tmp_path / 's.log'}"
    rep = run_search(rb, ds, scheme="sequential-base", trials=2, workers=1, storage=url,
                     epochs=3, baseline=[10, 10, 10])
    for j in (1, 2, 3):
        trials = optuna.load_study(study_name=f"{rb.source_hash[:10]}-0-seq-J{j}",
                                   storage=make_storage(url)).get_trials()
        first = [t.params for t in trials[:2]]
        assert [p["direction"] for p in first] == ["base", "tcp"]
        assert all(p["n_layers"] == 3 and p["n1"] == p["n2"] == p["n3"] == 10 for p in first)
    assert rep.total_trials == 6 and len(rep.trials) == 3
    from mechacell.errors import InputError

    with pytest.raises(InputError, match="outside the search space"):
        run_search(rb, ds, scheme="global", trials=1, storage=url, epochs=3,
                   baseline=[12, 10, 10])


def test_a_trial_trailing_the_median_is_pruned_at_a_report():
    import optuna

    from mechacell.ik.search import PRUNE_EVERY, reporter

    class Trial:
        reports = []

        def report(self, value, step):
            self.reports.append(step)

        def should_prune(self):
            return len(self.reports) >= 2

    rep = reporter(Trial())
    for it in range(1, 2 * PRUNE_EVERY):
        rep(it, 1.0)                       # one report at PRUNE_EVERY, not pruned yet
    assert Trial.reports == [PRUNE_EVERY]
    with pytest.raises(optuna.TrialPruned, match="worse than the median"):
        rep(2 * PRUNE_EVERY, 1.0)


#: the trivial study the kill -9 tests run (its trials sleep, then cost an integer)
TRIVIAL = [sys.executable, str(Path(__file__).with_name("trivial_study.py"))]


def test_kill_9_then_resume_loses_no_finished_trial(tmp_path):
    """kill -9 of a study (the process and its worker) after two finished trials, then
    resume: no finished trial is lost, and the study ends with exactly its budget."""
    url = f"journal:{tmp_path / 't.log'}"
    cmd = TRIVIAL + [url, "t", "6", "1", "0.3", "4"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.time() + 120          # bounds a hang only
    while time.time() < deadline and _complete(url, "t") < 2:
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGKILL)   # the process and its worker, mid-study
    proc.wait()
    done_before = _complete(url, "t")
    assert 2 <= done_before < 6
    res = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert _complete(url, "t") == 6


def test_a_killed_search_leaves_no_model(tmp_path):
    """kill -9 of ``ik train --search`` after its first finished trial: no model file, no
    partial one; the journal keeps the trial."""
    out = tmp_path / "m.npz"
    cmd = [sys.executable, "-m", "mechacell.cli.main", "ik", "train", "irb140", "--n", "300",
           "--scheme", "global", "--search", "ga", "--trials", "6", "--workers", "1",
           "--search-epochs", "4", "--epochs", "2", "--grace-period", "2", "--out", str(out),
           "--json"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    name = f"{load_robot('irb140').source_hash[:10]}-0-global"
    url = f"journal:{tmp_path / 'm.search.log'}"
    deadline = time.time() + 240
    while time.time() < deadline and (not (tmp_path / "m.search.log").exists()
                                      or _complete(url, name) < 1):
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert _complete(url, name) >= 1
    # the journal, and where the kill lands while a process holds it, the journal's lock
    # (Optuna takes a lock older than its grace period, 30 s, as stale)
    assert sorted(p.name for p in tmp_path.iterdir()) in (["m.search.log"],
                                                         ["m.search.log", "m.search.log.lock"])


@pytest.mark.skipif(not os.environ.get("MECHACELL_TEST_PG_URL"),
                    reason="set MECHACELL_TEST_PG_URL to a PostgreSQL URL (.ci/run does)")
def test_two_workers_share_a_postgresql_study():
    url = os.environ["MECHACELL_TEST_PG_URL"]
    rb = load_robot("irb140")
    ds = make_dataset(rb, 500, 0)
    prefix = f"ci-{os.getpid()}-{int(time.time())}"
    rep = run_search(rb, ds, scheme="global", trials=4, workers=2, storage=url, epochs=5,
                     study_prefix=prefix)
    assert rep.total_trials == 4
    assert _complete(url, f"{prefix}-global") == 4


def _storages():
    urls = [pytest.param("journal", id="journal")]
    urls.append(pytest.param("postgresql", id="postgresql", marks=pytest.mark.skipif(
        not os.environ.get("MECHACELL_TEST_PG_URL"),
        reason="set MECHACELL_TEST_PG_URL to a PostgreSQL URL (.ci/run does)")))
    return urls


def _trials(url, name):
    import optuna

    try:
        return optuna.load_study(study_name=name, storage=make_storage(url)).get_trials()
    except KeyError:
        return []


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie has ended; only its parent's wait would clear it
    with open(f"/proc/{pid}/stat") as fh:
        return fh.read().split(")")[-1].split()[0] != "Z"


@pytest.mark.slow
@pytest.mark.parametrize("kind", _storages())
def test_kill_9_of_one_search_process_spares_the_others_trials(tmp_path, kind):
    """Two processes on one (trivial) study; the first is killed with kill -9 mid-trial
    (its main process alone: its worker must die with it). The second's trials all finish,
    the killed trial becomes FAIL only after the grace period, its budget is run again,
    and the study ends with exactly the requested number of finished trials."""
    import optuna

    url = (os.environ["MECHACELL_TEST_PG_URL"] if kind == "postgresql"
           else f"journal:{tmp_path / 'shared.log'}")
    name = f"kill9-{os.getpid()}-{int(time.time() * 1000)}"
    grace = 4

    # trials long enough that the second process starts before the first has run them all
    cmd = TRIVIAL + [url, name, "4", "1", "3", str(grace)]
    first = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while time.time() < deadline and not any(
            t.state == optuna.trial.TrialState.RUNNING for t in _trials(url, name)):
        time.sleep(0.2)
    second = subprocess.Popen(cmd + ["--resume"], stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE)
    victim = None
    while time.time() < deadline and victim is None:
        running = [t for t in _trials(url, name) if t.state == optuna.trial.TrialState.RUNNING]
        owners = {t.user_attrs.get("worker", "").rsplit(":", 1)[-1] for t in running}
        mine = [t for t in running if t.user_attrs.get("worker", "").endswith(
            f":{_worker_pid(first.pid)}")]
        if mine and len(owners) == 2:      # both processes are mid-trial
            victim = mine[0]
        time.sleep(0.1)
    assert victim is not None, "the two processes never ran trials side by side"
    worker = _worker_pid(first.pid)
    killed_at = time.time()
    os.kill(first.pid, signal.SIGKILL)     # the main process only
    first.wait()
    while time.time() < killed_at + 10 and _alive(worker):
        time.sleep(0.1)
    assert not _alive(worker), "the killed search left its worker running"
    out, err = second.communicate(timeout=300)
    assert second.returncode == 0, err.decode()
    trials = {t.number: t for t in _trials(url, name)}
    assert trials[victim.number].state == optuna.trial.TrialState.FAIL
    failed_after = trials[victim.number].datetime_complete.timestamp() - killed_at
    assert failed_after >= grace - 1.5      # not before the grace period (clock rounding)
    finished = [t for t in trials.values() if t.state in (optuna.trial.TrialState.COMPLETE,
                                                          optuna.trial.TrialState.PRUNED)]
    assert len(finished) == 4
    others = [t for t in trials.values() if t.number != victim.number
              and not t.user_attrs.get("worker", "").endswith(f":{worker}")]
    assert all(t.state == optuna.trial.TrialState.COMPLETE or t.user_attrs.get("surplus")
               for t in others)
    assert any(t.number > victim.number for t in finished)   # its budget was run again


def _worker_pid(parent: int) -> int | None:
    """The search worker of process ``parent`` (its child that is not a resource tracker)."""
    try:
        with open(f"/proc/{parent}/task/{parent}/children") as fh:
            kids = [int(p) for p in fh.read().split()]
    except OSError:
        return None
    for pid in kids:
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as fh:
                if b"resource_tracker" not in fh.read():
                    return pid
        except OSError:
            continue
    return None


def test_bad_storage_urls_are_refused_before_any_work(tmp_path):
    from mechacell.errors import InputError

    for url, message in [("foo://bar", "unknown search storage"),
                         (f"sqlite:///{tmp_path}/missing/x.db", "does not exist"),
                         ("postgresql+psycopg2://u:secret@127.0.0.1:1/db", "cannot open"),
                         (f"journal:{tmp_path / 'f' / 'x.log'}", None)]:
        if message is None:
            (tmp_path / "f").write_text("a file where a folder should be")
            message = "is a file"
        with pytest.raises(InputError, match=message) as e:
            make_storage(url)
        assert "secret" not in str(e.value)


def test_resume_with_nothing_to_resume_is_refused(tmp_path):
    """Issue 39: --resume on a storage without the search's study used to start a new one
    silently."""
    from mechacell.errors import InputError

    rb = load_robot("irb140")
    ds = make_dataset(rb, 300, 0)
    with pytest.raises(InputError, match="nothing to resume") as refused:
        run_search(rb, ds, scheme="global", trials=2, storage=f"journal:{tmp_path / 'e.log'}",
                   epochs=2, resume=True)
    assert refused.value.parameter == "resume"
