"""The package's face: its entry points, its error classes and their documentation."""

import re
import subprocess
import sys
from pathlib import Path

import mechacell
from mechacell.errors import ERROR_CLASSES, EXIT_INTERRUPTED, MechacellError

DOCS = Path(__file__).parent.parent / "docs"


def test_every_entry_point_resolves_without_loading_torch():
    code = ("import sys, mechacell\n"
            "[getattr(mechacell, n) for n in mechacell.__all__]\n"
            "print('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "False"
    assert mechacell.SpindleCampaign.__name__ == "SpindleCampaign"
    assert mechacell.AWHCampaign.__name__ == "AWHCampaign"


def test_error_classes_have_distinct_exit_codes_and_are_documented():
    codes = [c.exit_code for c in ERROR_CLASSES]
    assert len(set(codes)) == len(codes) and all(issubclass(c, MechacellError)
                                                 for c in ERROR_CLASSES)
    doc = (DOCS / "errors.md").read_text()
    rows = dict(re.findall(r"^\| `(\w+)` \| (\d+) \|", doc, flags=re.M))
    assert rows == {c.__name__: str(c.exit_code) for c in ERROR_CLASSES}
    assert f"| {EXIT_INTERRUPTED} |" in doc


def test_help_lists_the_exit_codes():
    from typer.testing import CliRunner

    from mechacell.cli.main import app

    text = " ".join(CliRunner().invoke(app, ["--help"]).output.split())
    for c in ERROR_CLASSES:
        assert f"{c.exit_code} {c.summary}" in text
    assert f"{EXIT_INTERRUPTED} interrupted" in text
