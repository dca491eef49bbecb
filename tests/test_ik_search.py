import os
import signal
import subprocess
import sys
import time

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


def test_search_runs_resumes_and_refuses_to_clobber(tmp_path):
    rb = load_robot("irb140")
    ds = make_dataset(rb, 500, 0)
    url = f"journal:{tmp_path / 'g.log'}"
    first = run_search(rb, ds, scheme="global", trials=3, workers=2, storage=url, epochs=5,
                       progress=False)
    assert first["scheme"] == "global" and first["trials"] + first["pruned"] == 3
    layers = [int(v) for v in first["layers"].split(",")]
    assert 3 <= len(layers) <= 7 and all(10 <= n <= 80 and n % 5 == 0 for n in layers)
    from mechacell.errors import InputError

    with pytest.raises(InputError, match="--resume"):
        run_search(rb, ds, scheme="global", trials=3, storage=url, epochs=5, progress=False)
    more = run_search(rb, ds, scheme="global", trials=5, workers=1, storage=url, epochs=5,
                      progress=False, resume=True)
    assert more["trials"] == 5


def test_a_new_search_starts_from_the_baseline_in_both_directions(tmp_path):
    import optuna

    rb = load_robot("irb140")
    ds = make_dataset(rb, 400, 0)
    url = f"journal:{tmp_path / 's.log'}"
    rep = run_search(rb, ds, scheme="sequential-base", trials=2, workers=1, storage=url,
                     epochs=3, progress=False, baseline=[10, 10, 10])
    for j in (1, 2, 3):
        trials = optuna.load_study(study_name=f"{rb.source_hash[:10]}-0-seq-J{j}",
                                   storage=make_storage(url)).get_trials()
        first = [t.params for t in trials[:2]]
        assert [p["direction"] for p in first] == ["base", "tcp"]
        assert all(p["n_layers"] == 3 and p["n1"] == p["n2"] == p["n3"] == 10 for p in first)
    assert sum(rep["trials"].values()) == 6
    from mechacell.errors import InputError

    with pytest.raises(InputError, match="outside the search space"):
        run_search(rb, ds, scheme="global", trials=1, storage=url, epochs=3, progress=False,
                   baseline=[12, 10, 10])


def test_a_trial_trailing_the_median_is_pruned_at_a_report():
    import optuna

    from mechacell.ik.search import PRUNE_EVERY, _reporter

    class Trial:
        reports = []

        def report(self, value, step):
            self.reports.append(step)

        def should_prune(self):
            return len(self.reports) >= 2

    rep = _reporter(Trial())
    for it in range(1, 2 * PRUNE_EVERY):
        rep(it, 1.0)                       # one report at PRUNE_EVERY, not pruned yet
    assert Trial.reports == [PRUNE_EVERY]
    with pytest.raises(optuna.TrialPruned, match="worse than the median"):
        rep(2 * PRUNE_EVERY, 1.0)


def test_kill_9_then_resume_loses_no_finished_trial(tmp_path):
    out = tmp_path / "m.npz"
    log = tmp_path / "m.search.log"
    cmd = [sys.executable, "-m", "mechacell.cli.main", "ik", "train", "irb140", "--n", "500",
           "--scheme", "global", "--search", "ga", "--trials", "6", "--workers", "1",
           "--search-epochs", "30", "--epochs", "5", "--out", str(out), "--json"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    rb = load_robot("irb140")
    name = f"{rb.source_hash[:10]}-0-global"
    url = f"journal:{log}"
    deadline = time.time() + 120
    while time.time() < deadline and (not log.exists() or _complete(url, name) < 2):
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)  # the command and its worker, mid-search
    proc.wait()
    done_before = _complete(url, name)
    assert 2 <= done_before < 6 and not out.exists()
    res = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert _complete(url, name) >= 6 and out.exists()


@pytest.mark.skipif(not os.environ.get("MECHACELL_TEST_PG_URL"),
                    reason="set MECHACELL_TEST_PG_URL to a PostgreSQL URL (.ci/run does)")
def test_two_workers_share_a_postgresql_study():
    url = os.environ["MECHACELL_TEST_PG_URL"]
    rb = load_robot("irb140")
    ds = make_dataset(rb, 500, 0)
    prefix = f"ci-{os.getpid()}-{int(time.time())}"
    rep = run_search(rb, ds, scheme="global", trials=4, workers=2, storage=url, epochs=5,
                     progress=False, study_prefix=prefix)
    assert rep["trials"] == 4
    assert _complete(url, f"{prefix}-global") == 4
