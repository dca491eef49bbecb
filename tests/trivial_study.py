"""A study on a trivial objective, run as a script by the kill -9 tests.

Each trial suggests one integer, sleeps (the work a kill -9 lands in), and costs the
integer: the studies' bookkeeping (mechacell.ik.studies: the budget, the heartbeats, the
grace period, workers dying with their parent) under kill -9, without training networks.

    python tests/trivial_study.py STORAGE_URL NAME TRIALS WORKERS SLEEP_S GRACE_S [--resume]
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass


@dataclass(frozen=True)
class SleepWork:
    """The trivial trial work: sleep ``seconds``, cost the suggested integer."""

    seconds: float

    def prepare(self):
        return self._trial

    def _trial(self, trial) -> float:
        x = trial.suggest_int("x", 0, 100)
        time.sleep(self.seconds)
        return float(x)


def main(argv: list[str]) -> None:
    from mechacell.ik.search_storage import make_storage
    from mechacell.ik.studies import prepare_study, run_study

    url, name, trials, workers, seconds, grace = argv[:6]
    resume = "--resume" in argv[6:]
    store = make_storage(url, grace_s=int(grace))
    study = prepare_study(store, name, resume, 0, int(trials))
    run_study(study, url, SleepWork(float(seconds)), trials=int(trials), workers=int(workers),
              seed=0, prune=False, grace_s=int(grace))


if __name__ == "__main__":
    main(sys.argv[1:])
