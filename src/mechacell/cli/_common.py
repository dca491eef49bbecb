"""What every command shares: error handling and JSON output."""

from __future__ import annotations

import functools
import json
import sys

import numpy as np
import typer
from rich.console import Console
from rich.text import Text

from ..errors import MechacellError

# markup off: unit labels such as "[mm]" or "[Hz]" would otherwise be read as style tags
# and vanish from tables and messages; styled words go through ``styled``
console = Console(markup=False)
err_console = Console(stderr=True, markup=False)


def styled(word: str, style: str, rest: str = "") -> Text:
    """``word`` in ``style`` followed by plain ``rest`` (no markup parsing of either)."""
    return Text.assemble((word, style), rest)

EXIT_BAD_INPUT = 2


def _default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def print_json(obj) -> None:
    sys.stdout.write(json.dumps(obj, default=_default, indent=2) + "\n")


def friendly_errors(fn):
    """Turn library errors into one line on stderr and exit code 2, no traceback."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except MechacellError as e:
            err_console.print(styled("error:", "bold red", f" {e}"), highlight=False)
            raise typer.Exit(EXIT_BAD_INPUT) from None
        except (FileNotFoundError, IsADirectoryError, PermissionError) as e:
            err_console.print(styled("error:", "bold red", f" {e.strerror}: {e.filename}"),
                              highlight=False)
            raise typer.Exit(EXIT_BAD_INPUT) from None

    return wrapper


def save_plot(out: dict, key: str, path, make_figure) -> None:
    """Draw ``make_figure()`` into ``path`` (when given) and record it under ``out[key]``."""
    if path is None:
        return
    from ..report.figures import figure_path, save

    path = figure_path(path)       # before drawing: a bad name costs no computation
    save(make_figure(), path)
    out[key] = str(path)
