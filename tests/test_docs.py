"""Every documented command and example runs as written (docs/*.md ``sh`` and ``python``
blocks, examples/*.py in their fast variant), so the docs cannot rot."""

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from mechacell.cli.main import app

ROOT = Path(__file__).resolve().parent.parent
DOCS = sorted((ROOT / "docs").glob("*.md"))
#: the blocks and examples that run whole designs, searches or trainings (7-20 s each on
#: the 2-core VM): in the full run (.ci/run), out of the quick default one
LONG = {"design-1", "design-3", "scaling-search-0", "learned-ik-0", "design_from_tap_test.py",
        "awh_radius.py", "new_robot_ik.py"}


def _param(value, name):
    return pytest.param(value, id=name, marks=[pytest.mark.slow] if name in LONG else [])


def _blocks(lang):
    out = []
    for page in DOCS:
        for i, block in enumerate(re.findall(rf"```{lang}\n(.*?)```", page.read_text(), re.S)):
            out.append(_param(block, f"{page.stem}-{i}"))
    return out


@pytest.fixture()
def workdir(tmp_path, monkeypatch):
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_every_page_is_linked_from_the_index():
    index = (ROOT / "docs" / "README.md").read_text()
    for page in DOCS:
        if page.name != "README.md":
            assert page.name in index, f"docs/README.md does not link {page.name}"


@pytest.mark.parametrize("block", _blocks("sh"))
def test_documented_commands_run(block, workdir):
    for line in block.strip().splitlines():
        args = shlex.split(line)
        if args[0] == "mechacell":
            res = CliRunner().invoke(app, args[1:])
            assert res.exit_code == 0, f"{line}\n{res.output[-2000:]}"
        else:
            subprocess.run(args, check=True, cwd=workdir, timeout=600)


@pytest.mark.parametrize("block", _blocks("python"))
def test_documented_python_runs(block, workdir):
    exec(compile(block, "<docs>", "exec"), {})


@pytest.mark.parametrize("script", [_param(p.name, p.name) for p in
                                    sorted((ROOT / "examples").glob("*.py"))])
def test_examples_run(script, workdir):
    env = dict(os.environ, MECHACELL_EXAMPLES_FAST="1")
    res = subprocess.run([sys.executable, str(ROOT / "examples" / script)], cwd=workdir,
                         env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    assert res.stdout.strip()
