"""The library speaks of its parameters, the command line of its flags: no message the
library raises or warns with names a command-line flag (``--name``); the CLI spells the
parameter an error carries (``MechacellError.parameter``) as its own flag."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from mechacell.cli._common import command_flags, with_flag
from mechacell.cli.main import app
from mechacell.errors import InputError

SRC = Path(__file__).resolve().parent.parent / "src" / "mechacell"
JOG = SRC.parents[1] / "examples" / "data" / "demo_arm_jog.csv"
FLAG = re.compile(r"(?<![\w-])--[a-z]")


def _strings(node):
    for sub in ast.walk(node):
        if isinstance(sub, ast.Constant) and isinstance(sub.value, str):
            yield sub.value


def _messages(tree):
    """The text of every raised exception and every warning, with its line."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Raise) and node.exc is not None:
            yield node.lineno, " ".join(_strings(node.exc))
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
              and node.func.attr == "warn"):
            yield node.lineno, " ".join(_strings(node))


def test_no_library_message_names_a_flag():
    found = []
    for path in sorted(SRC.rglob("*.py")):
        if "cli" in path.relative_to(SRC).parts:
            continue
        for line, text in _messages(ast.parse(path.read_text(encoding="utf-8"))):
            if FLAG.search(text):
                found.append(f"{path.relative_to(SRC)}:{line}: {text[:80]!r}")
    assert not found, "library messages naming flags:\n" + "\n".join(found)


def test_the_scan_sees_a_flag():
    """The scan above is not blind: a raise naming a flag is found."""
    tree = ast.parse('raise InputError(f"--rpm must be {x}")')
    assert [FLAG.search(t) is not None for _, t in _messages(tree)] == [True]


@pytest.mark.parametrize(("message", "parameter", "shown"), [
    ("rpm must be START:STOP:STEP", "rpm", "--rpm must be START:STOP:STEP"),
    ("x exists; allow replacing it", "overwrite", "x exists; allow replacing it (--force)"),
    ("check its unit (rpm)", "rpm", "check its unit (--rpm)"),
    ("depth_mm must be > 0", "nothing_like_it", "depth_mm must be > 0"),
    ("no parameter", None, "no parameter"),
])
def test_the_cli_spells_the_parameter_as_its_flag(message, parameter, shown):
    def cmd(rpm: str = typer.Option(None), force: bool = typer.Option(False, "--force"),
            path: str = typer.Argument(None)):
        """A command with two options and an argument (not a flag)."""

    assert with_flag(InputError(message, parameter=parameter), command_flags(cmd)) == shown


def test_a_running_command_names_its_flag():
    """Through the real command line (typer runs its own click: a context lookup from
    click would find nothing there and leave the library's name)."""
    res = CliRunner().invoke(app, ["robot", "identify-dh", str(JOG), "--min-samples", "-1"])
    assert res.exit_code == 2
    assert "--min-samples must be >= 3" in " ".join(res.output.split())
