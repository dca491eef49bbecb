"""What every command shares: error handling and JSON output."""

from __future__ import annotations

import functools
import json
import sys

import numpy as np
import typer
from rich.console import Console
from rich.text import Text

from ..errors import ERROR_CLASSES, EXIT_INTERRUPTED, InputError, MechacellError
from ..interrupts import interrupts_delivered

# markup off: unit labels such as "[mm]" or "[Hz]" would otherwise be read as style tags
# and vanish from tables and messages; styled words go through ``styled``
console = Console(markup=False)
err_console = Console(stderr=True, markup=False)


def styled(word: str, style: str, rest: str = "") -> Text:
    """``word`` in ``style`` followed by plain ``rest`` (no markup parsing of either)."""
    return Text.assemble((word, style), rest)

EXIT_BAD_INPUT = 2

#: the exit codes, for ``--help``'s epilogue (the table of :mod:`mechacell.errors`)
EXIT_EPILOG = ("Exit codes: 0 done; 1 an experiment of reproduce failed; "
               + "; ".join(f"{c.exit_code} {c.summary}" for c in ERROR_CLASSES)
               + f"; {EXIT_INTERRUPTED} interrupted (Ctrl-C). See docs/errors.md.")


def _default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _finite(o):
    """``o`` with every NaN and infinity as None: JSON has no such numbers (Python's
    ``Infinity`` is not JSON, and a script's parser refuses it)."""
    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_finite(v) for v in o]
    if isinstance(o, np.ndarray):
        return _finite(o.tolist())
    if isinstance(o, (float, np.floating)):
        return float(o) if np.isfinite(o) else None
    return o


def print_json(obj) -> None:
    sys.stdout.write(json.dumps(_finite(obj), default=_default, indent=2, allow_nan=False)
                     + "\n")


def _fail(message: str, code: int, as_json: bool = False, kind: str = ""):
    """One line on stderr; with ``--json`` also ``{"error": {...}}`` on stdout, so a
    script reading the JSON learns what went wrong."""
    # one line, whatever the terminal's width: a path or a name broken across lines is
    # neither readable nor searchable (the terminal wraps it for the eye)
    err_console.print(styled("error:", "bold red", f" {message}"), highlight=False,
                      soft_wrap=True)
    if as_json:
        print_json({"error": {"message": message, "exit_code": code, "kind": kind}})
    raise typer.Exit(code) from None


#: library parameters the commands call otherwise
_FLAG_NAMES = {"overwrite": "force", "modes_hz": "modes"}


def command_flags(fn) -> dict[str, str]:
    """A command function's options as ``{parameter: its longest --flag}``, read from its
    signature (typer's ``Option`` defaults), not from the running context: typer runs its
    own copy of click, whose context click's ``get_current_context`` never sees."""
    import inspect

    from typer.models import OptionInfo

    flags = {}
    for name, p in inspect.signature(fn).parameters.items():
        if isinstance(p.default, OptionInfo):
            decls = [d for d in (p.default.param_decls or ()) if d.startswith("--")]
            flags[name] = max(decls, key=len) if decls else "--" + name.replace("_", "-")
    return flags


def with_flag(error: MechacellError, flags: dict[str, str]) -> str:
    """The message with the library parameter it names (``error.parameter``) spelt as
    the command's flag for it (``flags``, :func:`command_flags`): ``rpm must be ...``
    becomes ``--rpm must be ...``, ``... (x_unit)`` ``... (--x-unit)``, another message
    gains the flag at its end; a parameter the command has no flag for is left as the
    library names it."""
    message, name = str(error), error.parameter
    if not name:
        return message
    flag = flags.get(name) or flags.get(_FLAG_NAMES.get(name, ""))
    if not flag:
        return message
    if f"({name})" in message:
        return message.replace(f"({name})", f"({flag})", 1)
    if message.startswith(name):
        return flag + message[len(name):]
    return f"{message} ({flag})"


def friendly_errors(fn):
    """Turn library errors into one line on stderr and the error class's exit code (see
    :mod:`mechacell.errors`), file-system errors into exit 2, Ctrl-C into exit 130; never
    a traceback. A command run with ``--json`` also prints the error as JSON on stdout."""

    flags = command_flags(fn)

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        as_json = bool(kwargs.get("json_out"))
        try:
            with interrupts_delivered():
                return fn(*args, **kwargs)
        except MechacellError as e:
            _fail(with_flag(e, flags), e.exit_code, as_json, type(e).__name__)
        except OSError as e:
            what = f"{e.strerror or e}" if e.filename is None else f"{e.strerror}: {e.filename}"
            _fail(what, EXIT_BAD_INPUT, as_json, "OSError")
        except UnicodeError as e:
            # a command-line value with bytes that are not UTF-8 reaches Python as
            # surrogates, which no file can hold
            _fail(f"a value is not UTF-8 text ({e.reason} at character {e.start}); give "
                  "names and paths as UTF-8", EXIT_BAD_INPUT, as_json, "UnicodeError")
        except MemoryError:
            _fail("out of memory: ask for less (fewer samples, speeds or steps)", EXIT_BAD_INPUT,
                  as_json, "MemoryError")
        except KeyboardInterrupt:
            _fail("interrupted; finished files are kept, partial ones removed",
                  EXIT_INTERRUPTED, as_json, "KeyboardInterrupt")

    return wrapper


#: ``--force`` of every command that writes files
FORCE = typer.Option(False, "--force", help="replace output files that already exist")
#: a URDF robot's tool link, wherever a URDF is accepted as the robot
TIP = typer.Option(None, "--tip", help="a URDF robot's tool link (default: its only leaf)")


def parse_floats(text: str, what: str) -> np.ndarray:
    """``"1,2.5,-3"`` as finite floats, or one message naming ``what`` (a flag)."""
    try:
        vals = np.array([float(v) for v in text.split(",")])
    except ValueError:
        raise InputError(f"{what} must be comma-separated numbers, got {text!r}") from None
    if not np.all(np.isfinite(vals)):
        raise InputError(f"{what} must be finite, got {text!r}")
    return vals


def parse_joints(text: str, robot, what: str) -> np.ndarray:
    """``"q1,..,qn"`` of ``robot`` in the command line's units (rad; mm for a prismatic
    joint, DESIGN.md) as its joint vector in SI units, or one message naming ``what``."""
    q = parse_floats(text, what)
    if q.size != robot.n_joints:
        raise InputError(f"{robot.name} has {robot.n_joints} joints, {what} gave {q.size}")
    return q / np.where(robot.prismatic, 1e3, 1.0)


def check_outputs(force: bool, *, plots=(), files=()) -> None:
    """Check every output path before the work (format, folder, not existing unless
    ``force``), so a bad or taken name costs no computation. ``None`` entries are skipped."""
    from ..io.files import check_new

    for p in plots:
        if p is not None:
            from ..report.figures import figure_path  # matplotlib: only when plotting

            figure_path(p, overwrite=force)
    for p in files:
        if p is not None:
            check_new(p, overwrite=force)


def save_plot(out: dict, key: str, path, make_figure, force: bool = False) -> None:
    """Draw ``make_figure()`` into ``path`` (when given) and record it under ``out[key]``."""
    if path is None:
        return
    from ..report.figures import save

    out[key] = str(save(make_figure(), path, overwrite=force))


def write_markdown(path, text: str, force: bool = False) -> None:
    """Write a ``--markdown`` file (atomically; an existing one only with ``force``)."""
    if path is not None:
        from ..io.files import write_text_new

        write_text_new(path, text, overwrite=force)
