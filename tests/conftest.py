import os

# A parallel run's workers share the cores: each gets its share for BLAS and torch before
# anything loads them (two workers with a pool of one thread per core each run many
# times slower than one thread each; see mechacell.threads). Subprocesses inherit it.
if os.environ.get("PYTEST_XDIST_WORKER"):
    from mechacell.threads import limit_threads, share_of_cores

    limit_threads(share_of_cores(int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))))

import numpy as np
import pytest

from mechacell.piezo.hysteresis import BoucWen

# Displacement-form PEA model (v in V, x in m) used to make synthetic records: the
# PST 150 catalog shape times its d33 (0.222 µm/V).
TRUE_PARAMS = {"k1": 1.0, "alpha": -0.2, "beta": 0.016, "gamma": -0.0107, "n": 1.0,
               "delta": -2.67e-4, "tau": 1e-4}


def true_model(variant: str) -> BoucWen:
    p = dict(TRUE_PARAMS)
    if variant in ("generalized",):
        p["delta"] = 0.0
    if variant != "rate-dependent":
        p["tau"] = 0.0
    if variant == "generalized":
        p["n"] = 1.2
        p["beta"], p["gamma"] = 0.016 * 7.5 ** (1 - 1.2), -0.0107 * 7.5 ** (1 - 1.2)
    return BoucWen(**p).rescaled_output(2.222e-7)


def rich_input(dt=1e-4, duration=0.6):
    """Growing 20 Hz loops then 150 Hz loops: amplitudes and rates to identify every term."""
    t = np.arange(0.0, duration, dt)
    half = duration / 2
    env = 0.3 + 0.7 * np.minimum(t / half, 1.0)
    v = np.where(t < half, 75 + 75 * env * np.sin(2 * np.pi * 20 * t),
                 75 + 60 * np.sin(2 * np.pi * 150 * t))
    return t, v


@pytest.fixture(scope="session", autouse=True)
def _private_cache(tmp_path_factory):
    """Every test run has its own design cache (inherited by the commands it starts), so
    a test never reads a design that an older checkout stored in the user's cache. The
    workers of one parallel run (pytest-xdist) share it: a design made in one is read by
    the others (entries are written atomically)."""
    import os

    old = os.environ.get("MECHACELL_CACHE_DIR")
    base = tmp_path_factory.getbasetemp()
    run = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    folder = run / "mechacell-cache"
    folder.mkdir(exist_ok=True)
    os.environ["MECHACELL_CACHE_DIR"] = str(folder)
    yield
    if old is None:
        os.environ.pop("MECHACELL_CACHE_DIR", None)
    else:
        os.environ["MECHACELL_CACHE_DIR"] = old


@pytest.fixture
def synthetic_record():
    def make(variant, noise=1e-3, seed=0):
        t, v = rich_input()
        x, _ = true_model(variant).run(v, t[1] - t[0])
        rng = np.random.default_rng(seed)
        x = x + noise * np.ptp(x) * rng.standard_normal(x.size)
        return t, v, x

    return make


@pytest.fixture
def doc_is_current(tmp_path):
    """``check(args, doc_name)``: run a ``mechacell`` command that writes ``--markdown``
    and compare its output with the file in docs/."""
    return lambda args, doc_name: _doc_is_current(tmp_path, args, doc_name)


def _doc_is_current(tmp_path, args, doc_name):
    from pathlib import Path

    from typer.testing import CliRunner

    from mechacell.cli.main import app

    out = tmp_path / doc_name
    res = CliRunner().invoke(app, [*args, "--markdown", str(out)])
    assert res.exit_code == 0, res.output
    doc = Path(__file__).parent.parent / "docs" / doc_name
    assert out.read_text() == doc.read_text(), f"regenerate docs/{doc_name}"


def pytest_sessionstart(session):
    """A quick parallel run (the default, slow tests left out) on code whose kernels
    were never compiled compiles them first, one family per process (mechacell.warmup),
    before the workers start: left to the workers, every worker, and every command a
    test starts, compiles the same kernels side by side (a fresh clone's run took a
    minute longer than a warm one). On code compiled before, nothing is done."""
    from mechacell.jit import kernel_cache_dir

    workers = getattr(session.config.option, "numprocesses", None) or 0
    # a run with the slow tests (-m "") starts with the IK trainings, which compile
    # nothing: the other worker compiles meanwhile, and a warm-up first only delays them
    # (measured: .ci/run 45 s longer)
    quick = "not slow" in (session.config.option.markexpr or "")
    # numba makes the folders as the kernels are declared: compiled ones have an index
    if os.environ.get("PYTEST_XDIST_WORKER") or not isinstance(workers, int) or workers < 2 \
            or not quick or any(kernel_cache_dir().rglob("*.nbi")):
        return
    from mechacell.warmup import warm

    out = warm(workers)
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    if reporter is not None:
        reporter.write_line(f"compiled the kernels ahead ({sum(out['seconds'].values()):.0f} "
                            f"s of work in {workers} processes) into {out['dir']}")


@pytest.hookimpl(trylast=True)           # after -m has deselected: the blocks are of what runs
def pytest_collection_modifyitems(config, items):
    """In a parallel run, order the tests so that each worker starts with its share of the
    long ones (longest first, shared out by the longest-processing-time rule), as
    pytest-xdist hands each worker a contiguous block of the collection and lets the
    others steal from its end: left in file order, the long IK trainings all came last and
    ran one after another while the other worker idled. The times are those measured on
    the 2-core VM (tests/durations.json, seconds; a test not listed counts as short); they
    order the run, they assert nothing. Every worker computes the same order."""
    import json
    from pathlib import Path

    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    if workers < 2 or len(items) < 2 * workers:
        return
    known = json.loads((Path(__file__).parent / "durations.json").read_text())
    cost = [known.get(it.nodeid, 0.0) for it in items]
    bins: list[list[int]] = [[] for _ in range(workers)]
    load = [0.0] * workers
    long_first = sorted((i for i in range(len(items)) if cost[i] > 0), key=lambda i: -cost[i])
    for i in long_first:
        k = min(range(workers), key=lambda b: (load[b], len(bins[b])))
        bins[k].append(i)
        load[k] += cost[i]
    # the short ones fill the blocks to xdist's counts (each worker in turn gets the
    # remaining tests divided by the workers still to serve), so block k is exactly bin k
    sizes, remaining = [], len(items)
    for k in range(workers):
        sizes.append(remaining // (workers - k))
        remaining -= sizes[-1]
    short = iter(i for i in range(len(items)) if cost[i] == 0)
    for b, size in zip(bins, sizes, strict=True):
        while len(b) < size:
            i = next(short, None)
            if i is None:
                break
            b.append(i)
    rest = list(short)
    order = [i for b in bins for i in b] + rest
    items[:] = [items[i] for i in order]
