"""``mechacell reproduce``: the result format, failure isolation and the HTML report."""

import json
import os
import re
import shutil
import subprocess
import tempfile

import pytest
from typer.testing import CliRunner

from mechacell.cli.main import app
from mechacell.comparison import Comparison
from mechacell.report import experiments
from mechacell.report.figures import plt
from mechacell.report.reproduce import reproduce
from mechacell.report.results import ExperimentResult


def _good(profile, out):
    res = ExperimentResult("good", "A good experiment")
    g = {"subject": "g"}
    res.numbers += [Comparison(g, "close", 1.0, 1.04, "µm", 0.1),
                    Comparison(g, "far", 1.0, 2.0, "µm", 0.1, source="Table 0",
                               cause="the run hit a limit"),
                    Comparison(g, "an error to beat", 0.5, 0.01, "mm", 0.0, mode="at_most"),
                    Comparison(g, "no thesis value", None, 3.0)]
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    path = out / "good.png"
    fig.savefig(path)
    plt.close(fig)
    res.figures.append((str(path), "a line"))
    res.mismatches.append("far: because the model is different")
    return res


def _bad(profile, out):
    raise RuntimeError("this experiment breaks")


@pytest.fixture()
def fake(monkeypatch):
    monkeypatch.setattr(experiments, "EXPERIMENTS", {"good": _good, "bad": _bad})
    import mechacell.report.reproduce as rp

    monkeypatch.setattr(rp, "EXPERIMENTS", {"good": _good, "bad": _bad})


def test_a_failing_experiment_is_reported_and_the_others_run(fake, tmp_path):
    seen = []
    res = reproduce(tmp_path, progress=lambda n, s, r: seen.append((n, s)))
    assert [r.status for r in res] == ["ok", "failed"]
    assert "this experiment breaks" in res[1].error
    assert seen == [("good", "start"), ("good", "done"), ("bad", "start"), ("bad", "done")]
    doc = json.loads((tmp_path / "results.json").read_text())
    nums = doc["experiments"][0]["numbers"]
    assert {"case", "quantity", "thesis", "mechacell", "difference", "tolerance", "pass",
            "source", "cause"} <= set(nums[0])
    assert [n["pass"] for n in nums] == [True, False, True, None]
    assert nums[1]["difference"] == pytest.approx(1.0)
    assert [Comparison.from_dict(n) for n in nums] == res[0].numbers     # round trip
    assert doc["summary"]["failed"] == ["bad"] and doc["summary"]["judged"] == 3
    page = (tmp_path / "report.html").read_text()
    assert page.count('class="experiment"') == 2
    assert 'src="data:image/png;base64,' in page and "because the model is different" in page
    assert "the run hit a limit" in page and 'title="Table 0"' in page


def test_cli_only_and_exit_code(fake, tmp_path):
    r = CliRunner().invoke(app, ["reproduce", "--only", "good", "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    r = CliRunner().invoke(app, ["reproduce", "--only", "bad", "--out", str(tmp_path)])
    assert r.exit_code == 1 and "failed" in r.output
    r = CliRunner().invoke(app, ["reproduce", "--only", "nope", "--out", str(tmp_path)])
    assert r.exit_code == 2 and "unknown experiment" in r.output


def test_real_fast_experiments(tmp_path):
    """The piezo and robot experiments end to end (seconds)."""
    res = reproduce(tmp_path, only=["piezo", "robots"])
    assert all(r.status == "ok" for r in res)
    ok, n = res[0].counts()
    assert n >= 3 and ok == n
    assert len(res[1].figures) == 2


def _chromium():
    path = os.environ.get("MECHACELL_TEST_CHROMIUM") or shutil.which("chromium") \
        or shutil.which("chromium-browser")
    if not path:
        pytest.skip("no Chromium here (.ci/run installs Debian's chromium package)")
    return path


def test_report_renders_in_headless_chromium(fake, tmp_path):
    browser = _chromium()
    reproduce(tmp_path / "r")
    page = (tmp_path / "r" / "report.html").read_text()
    # measure the layout at a laptop's width from inside the page
    probe = page.replace("</body>", "<script>document.title = 'W' + "
                         "document.documentElement.scrollWidth + 'x' + window.innerWidth + "
                         "'I' + [...document.images].filter(i => i.naturalWidth > 0).length"
                         "</script></body>")
    test_page = tmp_path / "probe.html"
    test_page.write_text(probe)
    # Chromium's profile and its singleton socket in a short folder of their own: a
    # socket's path may hold at most 107 bytes, and a long or spaced temporary folder
    # (TMPDIR) would break the browser, not the page
    with tempfile.TemporaryDirectory(prefix="mc-", dir="/tmp") as short:
        out = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu",
                              f"--user-data-dir={short}", "--window-size=1366,768",
                              "--virtual-time-budget=5000", "--dump-dom", test_page.as_uri()],
                             capture_output=True, text=True, timeout=120,
                             env={**os.environ, "TMPDIR": short})
    dom = out.stdout
    assert dom, out.stderr[-2000:]
    assert dom.count('class="experiment"') == 2
    m = re.search(r"<title>W(\d+)x(\d+)I(\d+)</title>", dom)
    assert m, dom[:500]
    scroll, width, images = map(int, m.groups())
    assert scroll <= width           # no horizontal scrolling at 1366 px
    assert images == 1               # the figure decoded


def test_a_stated_cause_goes_when_its_numbers_do():
    """The coupling mismatch is stated from the rows: it names the rows the twin contains
    far better than measured, and is absent when no row does."""
    from mechacell.report.experiments import coupling_mismatch
    from mechacell.scenarios.spindle.bench.tables import reading_pair

    def row(test, thesis_cl, twin_cl):
        case = {"bench": "low (coupling)", "axis": "x", "test": test, "controller": "p",
                "freq_hz": 15.75, "volts": 75.0}
        return reading_pair(case, 17.7, 11.8, thesis_cl, twin_cl, "Table 7")

    text = coupling_mismatch(row(1, 11.7, 0.45) + row(2, 1.2, 1.1))
    assert "X test 1 at 75 V: measured 11.7 µm, twin 0.45 µm" in text
    assert "test 2" not in text                       # within tolerance: not a cause
    assert coupling_mismatch(row(1, 11.7, 11.0) + row(2, 1.2, 1.1)) is None


def test_spindle_mismatch_is_stated_from_its_rows():
    from mechacell.comparison import Comparison
    from mechacell.report.experiments import spindle_mismatch

    def row(test, f, thesis, ours):
        case = {"controller": "pd", "test": test, "hysteresis": True, "freq_hz": f}
        return Comparison(case, "containment", thesis, ours, "%", 10.0)

    rows = [row(6, 150.0, 52.0, 47.0), row(5, 160.0, 64.0, 43.3), row(1, 80.0, 88.0, 85.0)]
    text = spindle_mismatch("pd", rows)
    assert text.startswith("1 of 3 rows off (test 5 160 Hz containment: 43.3 %")
    assert "more at 160 Hz (test 5, 64 %) than at 150 Hz (test 6, 52 %)" in text
    assert "43.3 % against 47.0 %" in text
    rows[1] = row(5, 160.0, 64.0, 60.0)                  # within tolerance now
    assert spindle_mismatch("pd", rows) is None
