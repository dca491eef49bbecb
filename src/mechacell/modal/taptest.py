"""Raw impact-test (tap test) records: hammer force and response channels, with units.

A record is one time axis, the hammer force and one or more response channels, each a
displacement, a velocity or an acceleration. The units are part of the column (or
variable) name, so a file without them is refused rather than guessed::

    t,force_n,x_m_s2,y_m_s2          # s, N, m/s², m/s²
    0.0,0.01,0.002,-0.001
    ...

Force columns: ``force_n`` or ``force_kn``. Response columns: ``NAME_UNIT`` with the unit
one of ``m``, ``mm``, ``um`` (displacement), ``m_s``, ``mm_s`` (velocity), ``m_s2``, ``g``
(acceleration). A response named ``x`` or ``y`` (or ending in ``_x`` / ``_y``) is taken as
measured along that direction of the tool point. A MATLAB ``.mat`` file holds the same
names as vectors; a dSPACE recording's signals are matched by the same names.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.measurements import as_list, csv_table, find_dspace, load_mat, numeric_array
from ..notes import Note, note_kind

__all__ = ["Channel", "TapTest", "read_tap_test", "QUANTITIES", "G_M_S2", "UNITLESS"]

UNITLESS = note_kind("taptest.unitless_columns",
                     render=lambda v: "columns without a unit ignored: "
                                      + ", ".join(v["columns"]))

#: standard gravity [m/s²], for accelerometers read in g
G_M_S2 = 9.80665

#: unit suffix -> (quantity, scale to SI); longest suffixes are matched first
_RESPONSE_UNITS = {
    "m_s2": ("acceleration", 1.0), "g": ("acceleration", G_M_S2),
    "mm_s": ("velocity", 1e-3), "m_s": ("velocity", 1.0),
    "um": ("displacement", 1e-6), "mm": ("displacement", 1e-3), "m": ("displacement", 1.0),
}
_FORCE_UNITS = {"force_n": 1.0, "force_kn": 1e3}

#: quantity -> power of iω that turns its FRF into receptance (x = (iω)^-p · quantity)
QUANTITIES = {"displacement": 0, "velocity": 1, "acceleration": 2}


@dataclass(frozen=True)
class Channel:
    """One response channel in SI (m, m/s or m/s²)."""

    name: str
    quantity: str
    values: np.ndarray
    unit: str = ""

    @property
    def direction(self) -> str | None:
        """``"x"`` or ``"y"`` when the name says so, else None."""
        n = self.name.lower()
        for d in ("x", "y"):
            if n == d or n.endswith("_" + d):
                return d
        return None


@dataclass(frozen=True)
class TapTest:
    """A tap-test record: time [s], hammer force [N] and response channels (SI)."""

    t: np.ndarray
    force: np.ndarray
    channels: tuple[Channel, ...]
    source: str = ""
    notes: list[Note] = field(default_factory=list)

    def __post_init__(self):
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1 or t.size < 16:
            raise InputError(f"{self.source or 'tap test'}: a tap test needs at least 16 "
                             f"samples, got {t.size}")
        arrays = [("t", t), ("force", np.asarray(self.force, dtype=float))]
        arrays += [(c.name, np.asarray(c.values, dtype=float)) for c in self.channels]
        for name, a in arrays:
            if a.shape != t.shape:
                raise InputError(f"{self.source}: column {name!r} has {a.size} values, "
                                 f"the time axis {t.size}")
            bad = np.flatnonzero(~np.isfinite(a))
            if bad.size:
                raise InputError(f"{self.source}: column {name!r} holds {a[bad[0]]} at "
                                 f"row {int(bad[0]) + 2} (t = {t[bad[0]]:g} s)")
        if not self.channels:
            raise InputError(f"{self.source}: no response channel (name one NAME_UNIT, "
                             "e.g. x_m_s2)")
        d = np.diff(t)
        if np.any(d <= 0):
            k = int(np.flatnonzero(d <= 0)[0])
            raise InputError(f"{self.source}: time must increase strictly (row {k + 2}: "
                             f"{t[k]:g} s, then {t[k + 1]:g} s)")
        if np.max(np.abs(d - np.median(d))) > 1e-3 * np.median(d):
            raise InputError(f"{self.source}: the samples are not evenly spaced (steps "
                             f"from {d.min():g} to {d.max():g} s); an FRF needs one "
                             "sample rate")

    @property
    def fs(self) -> float:
        """Sample rate [Hz]."""
        return 1.0 / float(np.median(np.diff(self.t)))

    def channel(self, name: str | None = None) -> Channel:
        """The channel named ``name`` (or the only one)."""
        if name is None:
            if len(self.channels) != 1:
                raise InputError(f"{self.source}: {len(self.channels)} response channels "
                                 f"({', '.join(c.name for c in self.channels)}); name one")
            return self.channels[0]
        for c in self.channels:
            if c.name == name:
                return c
        # a file's column names are read in lower case
        for c in self.channels:
            if c.name == name.strip().lower():
                return c
        raise InputError(f"{self.source}: no response channel {name!r} (have: "
                         f"{', '.join(c.name for c in self.channels)})")


def _split_unit(column: str) -> tuple[str, str] | None:
    col = column.strip().lower()
    for unit in sorted(_RESPONSE_UNITS, key=len, reverse=True):
        if col.endswith("_" + unit) and len(col) > len(unit) + 1:
            return col[: -len(unit) - 1], unit
    return None


#: the largest magnitude a tap test's column may hold (a hammer of 1e9 N or an
#: accelerometer reading 1e9 g is a broken file, and squared it overflows the spectra)
MAX_ABS = 1e12


def _from_columns(cols: dict[str, np.ndarray], source: str) -> TapTest:
    names = list(cols)
    if "t" not in cols:
        raise InputError(f"{source}: no time column 't' [s] (columns: {', '.join(names)})")
    forces = [n for n in names if n in _FORCE_UNITS]
    if len(forces) != 1:
        hint = ("no force column: name it force_n [N] or force_kn [kN]" if not forces
                else f"{len(forces)} force columns ({', '.join(forces)})")
        raise InputError(f"{source}: {hint}")
    channels, unitless = [], []
    for n in names:
        if n in ("t", forces[0]):
            continue
        split = _split_unit(n)
        if split is None:
            unitless.append(n)
            continue
        base, unit = split
        quantity, scale = _RESPONSE_UNITS[unit]
        channels.append(Channel(base, quantity, cols[n] * scale, unit))
    if unitless and not channels:
        raise InputError(f"{source}: the response columns {', '.join(unitless)} have no "
                         "unit: name them NAME_UNIT with UNIT one of "
                         f"{', '.join(_RESPONSE_UNITS)} (e.g. x_m_s2)")
    notes = [UNITLESS(columns=list(unitless))] if unitless else []
    for n in [forces[0], *(n for n in names if n not in ("t", forces[0]))]:
        big = float(np.max(np.abs(cols[n]), initial=0.0))
        if big > MAX_ABS:     # beyond any sensor's range: the products would overflow
            raise InputError(f"{source}: column {n!r} holds {big:.3g}, beyond {MAX_ABS:g} "
                             "in its unit: not a measurement")
    return TapTest(cols["t"], cols[forces[0]] * _FORCE_UNITS[forces[0]], tuple(channels),
                   source, notes)


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    header, rows = csv_table(path, "tap test")
    if not rows:
        raise InputError(f"{path}: the tap test has no data rows")
    data = np.empty((len(rows), len(header)))
    for i, r in enumerate(rows):
        if len(r) != len(header):
            raise InputError(f"{path}: row {i + 2} has {len(r)} values, the header "
                             f"{len(header)}")
        for j, v in enumerate(r):
            try:
                data[i, j] = float(v)
            except ValueError:
                raise InputError(f"{path}: column {header[j]!r} row {i + 2} is not a "
                                 f"number: {v!r}") from None
    return {h: data[:, j] for j, h in enumerate(header)}


def _read_mat(path: Path) -> dict[str, np.ndarray]:
    content = load_mat(path)
    rec = find_dspace(content)
    if rec is not None:
        return _dspace_columns(path, rec)
    return {k.lower(): numeric_array(path, k, v).ravel() for k, v in content.items()
            if not k.startswith("__")}


def _dspace_columns(path: Path, rec: dict) -> dict[str, np.ndarray]:
    out = {}
    xs = [x for x in as_list(rec["X"]) if isinstance(x, dict) and "Data" in x]
    if xs:
        out["t"] = numeric_array(path, "X", xs[0]["Data"]).ravel()
    for item in as_list(rec["Y"]):
        if isinstance(item, dict) and "Data" in item:
            name = str(item.get("Name", "")).strip().lower().rsplit("/", 1)[-1]
            out[name] = numeric_array(path, name, item["Data"]).ravel()
    return out


def read_tap_test(path: str | Path) -> TapTest:
    """A tap-test file (``.csv`` or ``.mat``) as a :class:`TapTest` in SI units.

    Parameters
    ----------
    path
        CSV with a header ``t, force_n, NAME_UNIT...``, or a MATLAB file (v5 or v7.3) with
        vectors of those names, or a dSPACE recording whose signals carry those names.

    Returns
    -------
    TapTest
        Time [s], force [N] and the response channels in m, m/s or m/s².
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"no tap-test file {path}")
    cols = _read_mat(path) if path.suffix.lower() == ".mat" else _read_csv(path)
    return _from_columns(cols, str(path))
