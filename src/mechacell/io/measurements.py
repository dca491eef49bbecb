"""Read measured voltage/displacement records: CSV and MATLAB .mat (v5 and v7.3).

Formats:

* CSV with a header naming the columns ``t,v,x`` (s, V, µm); other columns are ignored.
* .mat with vectors ``t``, ``v``, ``x`` (same units), or a dSPACE ControlDesk recording:
  a struct whose ``X`` holds the time axis and whose ``Y`` array holds the signals, each
  with ``Name`` and ``Data``. Name the signals with ``signals={"v": "...", "x": "..."}``
  (a signal matches when the given text equals or is contained in its name or path).

Everything comes back in SI (displacement in metres) with the checks a fit needs:
the columns exist, no NaN, equal lengths, strictly increasing time.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from .files import read_text

__all__ = ["LoopData", "read_loop", "loop_from_arrays", "read_csv_columns"]

_UNITS = {"m": 1.0, "mm": 1e-3, "um": 1e-6, "nm": 1e-9}

#: bounds that no piezo record reaches (the longest stacks stroke a few hundred µm, the
#: highest-voltage amplifiers give a few kV): a record beyond them has a unit slip
MAX_DISPLACEMENT_M = 0.01
MAX_VOLTAGE_V = 1e5


@dataclass(frozen=True)
class LoopData:
    """A measured record: time [s], voltage [V], displacement [m]."""

    t: np.ndarray
    v: np.ndarray
    x: np.ndarray
    source: str = ""

    @property
    def dt(self) -> float:
        return float(np.median(np.diff(self.t)))

    def is_uniform(self, rel_tol: float = 1e-3) -> bool:
        d = np.diff(self.t)
        return bool(np.max(np.abs(d - self.dt)) <= rel_tol * self.dt)

    def resampled(self) -> LoopData:
        """The record on a uniform grid with the median step (linear interpolation)."""
        if self.is_uniform():
            return self
        t = self.t[0] + self.dt * np.arange(int(np.floor((self.t[-1] - self.t[0]) / self.dt)) + 1)
        return LoopData(t, np.interp(t, self.t, self.v), np.interp(t, self.t, self.x),
                        self.source)


def loop_from_arrays(t, v, x, *, source: str = "", x_scale: float = 1.0) -> LoopData:
    """Validate three vectors and build a :class:`LoopData` (``x * x_scale`` in m)."""
    arrays = {}
    for name, arr in (("t", t), ("v", v), ("x", x)):
        try:
            a = np.asarray(arr, dtype=np.float64).ravel()
        except (TypeError, ValueError):
            raise InputError(f"{source}: column {name!r} is not numeric") from None
        bad = ~np.isfinite(a)
        if bad.any():
            i = int(np.argmax(bad))
            raise InputError(f"{source}: column {name!r} has a non-finite value at row {i + 1}")
        arrays[name] = a
    sizes = {k: a.size for k, a in arrays.items()}
    if len(set(sizes.values())) != 1:
        raise InputError(f"{source}: columns have mismatched lengths {sizes}")
    if sizes["t"] < 10:
        raise InputError(f"{source}: need at least 10 samples, got {sizes['t']}")
    d = np.diff(arrays["t"])
    if np.any(d <= 0):
        i = int(np.argmax(d <= 0))
        raise InputError(f"{source}: time 't' must increase strictly; it does not at row "
                         f"{i + 2} ({arrays['t'][i]} then {arrays['t'][i + 1]})")
    x = arrays["x"] * x_scale
    if np.max(np.abs(x)) > MAX_DISPLACEMENT_M:
        raise InputError(f"{source}: displacement reaches {np.max(np.abs(x)):.3g} m, beyond "
                         f"any piezo stack's stroke ({MAX_DISPLACEMENT_M:g} m); check the "
                         "unit of x (x_unit)", parameter="x_unit")
    if np.max(np.abs(arrays["v"])) > MAX_VOLTAGE_V:
        raise InputError(f"{source}: voltage reaches {np.max(np.abs(arrays['v'])):.3g} V, "
                         f"beyond any piezo amplifier ({MAX_VOLTAGE_V:g} V); check column v")
    return LoopData(arrays["t"], arrays["v"], x, source)


def read_loop(path: str | Path, *, signals: dict[str, str] | None = None,
              x_unit: str = "um") -> LoopData:
    """Read a record from CSV or .mat; see the module docstring for the formats.

    Parameters
    ----------
    path : path of a ``.csv`` or ``.mat`` file.
    signals : optional names for ``t``, ``v``, ``x`` in the file (CSV column names,
        .mat variable names, or dSPACE signal names).
    x_unit : unit of the displacement in the file: ``um`` (default), ``mm``, ``m``, ``nm``.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"data file not found: {path}")
    if x_unit not in _UNITS:
        raise InputError(f"x_unit must be one of {sorted(_UNITS)}, got {x_unit!r}")
    names = {"t": "t", "v": "v", "x": "x"} | (signals or {})
    suffix = path.suffix.lower()
    if suffix == ".csv":
        cols = read_csv_columns(path, names)
    elif suffix == ".mat":
        cols = _read_mat(path, names)
    else:
        raise InputError(f"{path}: unknown data format {suffix!r} (expected .csv or .mat)")
    return loop_from_arrays(cols["t"], cols["v"], cols["x"], source=str(path),
                            x_scale=_UNITS[x_unit])


def _numeric_row(fields: list[str]) -> bool:
    try:
        [float(f) for f in fields]
    except ValueError:
        return False
    return bool(fields)


def _mostly_numeric(fields: list[str]) -> bool:
    def num(f):
        try:
            float(f)
        except ValueError:
            return False
        return True
    return bool(fields) and 2 * sum(num(f) for f in fields) >= len(fields)


def csv_table(path: Path, what: str = "data file") -> tuple[list[str], list[list[str]]]:
    """The header (lower case) and the data rows of a measurement's text file.

    Made for exports as instruments write them: UTF-8, or Latin-1 where it is not UTF-8
    (an analyser's ``m/s²``); comma, tab or semicolon separated; ``#`` lines and blank
    lines skipped; and any preamble (title, date, units lines) above the header skipped
    by rule: the header is the row just above the first row of (mostly) numbers. A column named
    twice is refused (which one is meant cannot be told)."""
    text = read_text(path, what, fallback="latin-1")
    lines = [r for r in text.splitlines() if r.strip() and not r.lstrip().startswith("#")]
    if not lines:
        raise InputError(f"{path}: the file is empty")
    def numeric_rows(d):      # the separator is the one that splits rows into numbers
        return sum(len(r) > 1 and _numeric_row([c.strip() for c in r])
                   for r in csv.reader(lines[:200], delimiter=d))

    delim = max((",", "\t", ";"), key=numeric_rows)
    rows = [[c.strip() for c in r] for r in csv.reader(lines, delimiter=delim)]
    # the data start at the first row whose cells are mostly numbers (a data row with a
    # bad cell is still data, for the caller's "not a number" message)
    first = next((i for i, r in enumerate(rows) if _mostly_numeric(r)), None)
    if first is None or first == 0:
        start = 0          # no numbers (the caller says what is missing) or no header
    else:
        start = first - 1
    header = [h.lower() for h in rows[start]]
    seen = {}
    for j, h in enumerate(header):
        if h in seen:
            raise InputError(f"{path}: column {h!r} appears twice (columns {seen[h] + 1} "
                             f"and {j + 1}); name each column once")
        seen[h] = j
    return header, rows[start + 1:]


def read_csv_columns(path: Path, names: dict[str, str]) -> dict[str, np.ndarray]:
    """The named columns of a CSV file with a header row (:func:`csv_table`), as
    ``{key: values}`` for ``names = {key: column}``; a clear error for a missing column or
    a cell that is not a number."""
    header, rows = csv_table(path)
    out = {}
    for key, col in names.items():
        col_l = col.lower()
        if col_l not in header:
            raise InputError(f"{path}: missing column {col!r} (header has: {', '.join(header)})")
        j = header.index(col_l)
        vals = []
        for i, row in enumerate(rows):
            if j >= len(row):
                raise InputError(f"{path}: row {i + 2} has no value for column {col!r}")
            try:
                vals.append(float(row[j]))
            except ValueError:
                raise InputError(f"{path}: column {col!r} row {i + 2} is not a number: "
                                 f"{row[j]!r}") from None
        out[key] = np.array(vals)
    return out


def _read_mat(path: Path, names: dict[str, str]) -> dict[str, np.ndarray]:
    content = load_mat(path)
    if all(n in content for n in names.values()):
        return {k: numeric_array(path, n, content[n]) for k, n in names.items()}
    rec = find_dspace(content)
    if rec is None:
        missing = [n for n in names.values() if n not in content]
        have = ", ".join(sorted(k for k in content if not k.startswith("__"))) or "nothing"
        raise InputError(f"{path}: no variable named {', '.join(map(repr, missing))} and no "
                         f"dSPACE recording (variables: {have})")
    return _dspace_signals(path, rec, names)


def numeric_array(path: Path, name: str, value) -> np.ndarray:
    """A variable of the file as floats, or a clear error (a string, a struct, a cell)."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{path}: variable {name!r} is not numeric (it holds "
                         f"{type(value).__name__} {str(value)[:40]!r})") from None
    if sum(d > 1 for d in a.shape) > 1:     # a row or column vector is a signal; else not
        raise InputError(f"{path}: variable {name!r} is a {'×'.join(map(str, a.shape))} "
                         "array; a signal is one row or column")
    return a.ravel()


def load_mat(path: Path) -> dict:
    from scipy.io import loadmat

    try:
        return loadmat(path, simplify_cells=True)
    except NotImplementedError:  # v7.3 files are HDF5
        return _load_mat73(path)
    except Exception as e:  # scipy raises several types for a broken file
        raise InputError(f"{path}: not a readable MATLAB file ({e})") from None


def _load_mat73(path: Path) -> dict:
    import h5py

    try:
        with h5py.File(path, "r") as f:
            return {k: _h5_value(f, f[k]) for k in f if not k.startswith("#")}
    except OSError as e:
        raise InputError(f"{path}: not a readable MATLAB v7.3 file ({e})") from None


def _h5_value(f, obj):
    import h5py

    if isinstance(obj, h5py.Group):
        fields = {k: _h5_value(f, obj[k]) for k in obj if not k.startswith("#")}
        lens = {len(v) for v in fields.values() if isinstance(v, list)}
        if fields and len(lens) == 1 and all(isinstance(v, list) for v in fields.values()):
            n = lens.pop()  # a struct array: every field holds one reference per element
            return [{k: v[i] for k, v in fields.items()} for i in range(n)]
        return fields
    data = obj[()]
    if obj.dtype == h5py.ref_dtype:
        return [_h5_value(f, f[r]) for r in np.asarray(data).ravel(order="F")]
    cls = obj.attrs.get("MATLAB_class", b"")
    cls = cls.decode() if isinstance(cls, bytes) else str(cls)
    if cls == "char":
        return "".join(chr(c) for c in np.asarray(data).ravel(order="F"))
    arr = np.asarray(data).T  # MATLAB stores column-major
    return arr.ravel() if arr.ndim == 2 and 1 in arr.shape else arr


def as_list(v):
    return v if isinstance(v, list) else [v]


def find_dspace(content: dict):
    for key, val in content.items():
        if key.startswith("__"):
            continue
        for item in as_list(val):
            if isinstance(item, dict) and "X" in item and "Y" in item:
                return item
    return None


def _dspace_signals(path: Path, rec: dict, names: dict[str, str]) -> dict[str, np.ndarray]:
    signals = []
    for group in ("X", "Y"):
        for item in as_list(rec[group]):
            if isinstance(item, dict) and "Data" in item:
                label = f"{item.get('Name', '')} {item.get('Path', '')}".strip()
                signals.append((group, label, numeric_array(path, label, item["Data"]).ravel()))
    out = {}
    for key, wanted in names.items():
        if key == "t" and wanted == "t":  # default: the recording's time axis
            xs = [s for s in signals if s[0] == "X"]
            if xs:
                out[key] = xs[0][2]
                continue
        hits = [s for s in signals if wanted.lower() in s[1].lower()]
        if len(hits) != 1:
            have = "; ".join(s[1] or "(unnamed)" for s in signals)
            why = "no signal" if not hits else f"{len(hits)} signals"
            raise InputError(f"{path}: {why} named {wanted!r} for {key!r} in the dSPACE "
                             f"recording (signals: {have}); name it with --{key}-signal")
        out[key] = hits[0][2]
    return out
