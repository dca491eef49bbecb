"""Reading users' text files with a clear error, and writing result files without losing
what is already saved.

Every command that writes a file checks its paths before the work (:func:`check_new`,
:func:`check_folder`), so a bad name costs no computation, and writes through
:func:`atomic_path`: the file appears whole or not at all (Ctrl-C or kill -9 leaves no
half-written file), and an existing file is never replaced unless the caller asked to.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from ..errors import InputError

__all__ = ["new_file", "check_new", "check_folder", "atomic_path", "write_text_new",
           "read_text", "check_output_folder", "toml_text",
           "require_suffix"]


def check_folder(path: str | Path, what: str = "output folder") -> Path:
    """``path`` if it is a folder, or can be made one, that this process may write in.

    Writability is tried with a real scratch file in the nearest existing folder:
    permission bits do not tell every place that refuses files (a read-only mount,
    ``/proc``, a full disk), and ``os.access`` says yes to root everywhere.

    Parameters
    ----------
    path : the folder (it need not exist yet).
    what : what the folder is, for the message.

    Returns
    -------
    Path : ``path``.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{what} {path} is a file, not a folder")
    probe = path
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise InputError(f"cannot make {what} {path}: {probe} is a file")
    try:
        fd, scratch = tempfile.mkstemp(prefix=".mechacell-probe-", dir=probe)
    except OSError as e:
        raise InputError(f"cannot write in {probe} ({e.strerror or e})") from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(scratch)
    return path


def check_output_folder(folder: str | Path, names=(), force: bool = False) -> Path:
    """``folder`` if a command's files ``names`` may be written there: new, empty, or
    (with ``force``) holding files, none of ``names`` a folder. Creates nothing: a taken
    folder costs the user no computation and loses them no file."""
    folder = check_folder(Path(folder))
    if folder.is_dir() and not force:
        others = sorted(p.name for p in folder.iterdir())
        if others:
            shown = ", ".join(others[:3]) + (", ..." if len(others) > 3 else "")
            raise InputError(f"{folder} exists and holds files ({shown}); choose an empty or "
                             "new folder, or allow replacing the command's files (force)",
                             parameter="force")
    for n in names:
        if (folder / n).is_dir():
            raise InputError(f"{folder / n} is a folder; nothing was written")
    return folder


def check_new(path: str | Path, suffix: str | None = None, *, overwrite: bool = False,
              what: str = "output file") -> Path:
    """``path`` (with ``suffix`` forced) if it can be written: not a folder, its folder
    writable, and not an existing file unless ``overwrite``. Creates nothing.

    Parameters
    ----------
    path : the file to write.
    suffix : the suffix it must have (replaces another one), or ``None``.
    overwrite : accept an existing file (the CLI's ``--force``).
    what : what the file is, for the message.

    Returns
    -------
    Path : the checked path.
    """
    path = Path(path)
    if suffix is not None and path.suffix != suffix:
        path = path.with_suffix(suffix)
    if path.is_dir():
        raise InputError(f"{what} {path} is a folder; give a file name")
    if path.is_symlink() and not path.exists() and not overwrite:
        # a link to nowhere: writing would create its target elsewhere, or fail oddly
        raise InputError(f"{path} is a symbolic link to a missing file; remove it, choose "
                         "another name or allow replacing the link (overwrite)",
                         parameter="overwrite")
    if path.exists() and not overwrite:
        raise InputError(f"{path} exists; remove it, choose another name or allow replacing "
                         "it (overwrite)", parameter="overwrite")
    check_folder(path.parent, f"the folder of {path}")
    return path


def require_suffix(path: str | Path, suffix: str, what: str) -> Path:
    """``path`` if it ends in ``suffix`` (any case): a file is written in the format its
    name says, so TOML never lands in ``r.urdf``, nor XML in ``r.toml``."""
    path = Path(path)
    if path.suffix.lower() != suffix.lower():
        raise InputError(f"{path}: the name must end in {suffix}, as the file is written "
                         f"as {what}", parameter="path")
    return path


def new_file(path: str | Path, suffix: str | None = None, *, overwrite: bool = False) -> Path:
    """:func:`check_new`, then the file's folder created."""
    path = check_new(path, suffix, overwrite=overwrite)
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


@contextlib.contextmanager
def atomic_path(path: str | Path, *, overwrite: bool = False):
    """A temporary path beside ``path`` to write into; on leaving the block it becomes
    ``path`` in one step (refused if ``path`` appeared meanwhile and not ``overwrite``),
    and on an error or Ctrl-C it is removed.

    Parameters
    ----------
    path : the final file.
    overwrite : replace an existing file.

    Yields
    ------
    Path : the temporary file (same folder and suffix, so writers that go by the suffix
    write the right format).
    """
    path = new_file(path, overwrite=overwrite)
    tmp = path.with_name(f".{path.stem}.part{os.getpid()}{path.suffix}")
    try:
        yield tmp
        if overwrite:
            os.replace(tmp, path)
        else:
            try:
                os.link(tmp, path)     # fails where path exists: never a silent overwrite
            except FileExistsError:
                raise InputError(f"{path} appeared while it was being written; "
                                 "nothing was replaced") from None
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def write_text_new(path: str | Path, text: str, *, overwrite: bool = False) -> Path:
    """Write ``text`` to ``path`` atomically (:func:`atomic_path`); returns the path."""
    with atomic_path(path, overwrite=overwrite) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def read_text(path: str | Path, what: str = "file", fallback: str | None = None) -> str:
    """The text of a UTF-8 file (a BOM is dropped), or :class:`InputError` naming the
    line and byte that are not UTF-8 (a Latin-1 comment, a binary file given by mistake).

    Parameters
    ----------
    path : the file.
    what : what the file is, for the message ("jog file", "robot file").
    fallback : the encoding to read a file that is not UTF-8 in (``"latin-1"`` for an
        instrument's export); a file holding NUL bytes is refused as binary all the same.

    Returns
    -------
    str : the file's text.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{what} not found: {path}")
    data = path.read_bytes()
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        if fallback is not None and b"\x00" not in data:
            return data.decode(fallback)
        line = data[: e.start].count(b"\n") + 1
        raise InputError(f"{path}: not UTF-8 text (byte 0x{data[e.start]:02x} on line "
                         f"{line}); save the {what} as UTF-8") from None


def toml_text(data: dict, comments=()) -> str:
    """``data`` as the text of a TOML file, written by tomli-w (every string and key
    escaped, so a name with a quote, a newline or a control character reads back as it
    was), with ``comments`` on top, one ``#`` line per line of each (a comment's control
    characters are shown as escapes: TOML allows none in a comment)."""
    import tomli_w

    lines = [f"# {_comment_safe(ln)}".rstrip() for c in comments for ln in
             str(c).replace("\r\n", "\n").replace("\r", "\n").split("\n")]
    body = tomli_w.dumps(data)
    return "\n".join(lines) + ("\n" if lines else "") + body


def _comment_safe(line: str) -> str:
    return "".join(ch if ch == "\t" or not (ord(ch) < 0x20 or ord(ch) == 0x7F)
                   else f"\\u{ord(ch):04X}" for ch in line)
