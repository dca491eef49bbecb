"""Measured FRFs from files: CSV ``freq_hz,re,im`` (receptance, m/N) and Universal File
Format type 58 (through ``pyuff``), the latter as receptance, mobility or accelerance.

UFF values are taken as SI (m, m/s, m/s² per N): the file's unit exponents are not
applied, so a file in mm or g must be converted first (the message names the type read).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.measurements import read_csv_columns

__all__ = ["read_frf", "uff_quantity"]

#: UFF 58 ordinate types (displacement, velocity, acceleration): the power of iω that
#: turns the FRF into receptance
_UFF_ORDINATE = {8: 0, 11: 1, 12: 2}
_UFF_QUANTITY = {8: "displacement", 11: "velocity", 12: "acceleration"}


def read_frf(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """``(freq_hz, receptance m/N)`` of one direct FRF file.

    Parameters
    ----------
    path
        ``.csv`` with columns ``freq_hz, re, im``, or ``.uff`` / ``.unv`` holding one
        type-58 FRF record.

    Returns
    -------
    freq_hz, g
        Strictly increasing frequencies above 0 and the complex receptance.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"no FRF file {path}")
    if path.suffix.lower() in (".uff", ".unv"):
        f, g = _read_uff(path)
    else:
        cols = read_csv_columns(path, {"f": "freq_hz", "re": "re", "im": "im"})
        f, g = cols["f"], cols["re"] + 1j * cols["im"]
    if f.size < 3 or not (np.all(np.isfinite(f)) and np.all(np.isfinite(g))):
        raise InputError(f"{path}: an FRF needs at least 3 rows of finite numbers")
    bad = np.flatnonzero(np.diff(f) <= 0)
    if bad.size:
        k = int(bad[0])
        raise InputError(f"{path}: the frequencies must increase strictly (row {k + 2}: "
                         f"{f[k]:g} Hz, then {f[k + 1]:g} Hz)")
    if f[0] < 0:
        raise InputError(f"{path}: negative frequency {f[0]:g} Hz")
    keep = f > 0        # receptance from mobility/accelerance is undefined at 0 Hz
    return f[keep], g[keep]


def uff_quantity(path: str | Path) -> str:
    """What the UFF type-58 record's ordinate is: displacement, velocity or
    acceleration."""
    return _UFF_QUANTITY[int(_uff_record(Path(path)).get("ordinate_spec_data_type", 8))]


def _uff_record(path: Path) -> dict:
    import pyuff

    try:
        sets = pyuff.UFF(str(path)).read_sets()
    except Exception as e:      # pyuff raises bare exceptions on damaged files
        raise InputError(f"{path}: not a readable UFF file ({e})") from None
    sets = sets if isinstance(sets, list) else [sets]
    frfs = [s for s in sets if s.get("type") == 58]
    if len(frfs) != 1:
        raise InputError(f"{path}: expected one type-58 record, found {len(frfs)}")
    rec = frfs[0]
    kind = int(rec.get("ordinate_spec_data_type", 8))
    if kind not in _UFF_ORDINATE:
        raise InputError(f"{path}: the FRF's ordinate type {kind} is not displacement (8), "
                         "velocity (11) or acceleration (12)")
    return rec


def _read_uff(path: Path) -> tuple[np.ndarray, np.ndarray]:
    rec = _uff_record(path)
    kind = int(rec.get("ordinate_spec_data_type", 8))
    f = np.asarray(rec["x"], dtype=float)
    g = np.asarray(rec["data"], dtype=complex)
    power = _UFF_ORDINATE[kind]
    with np.errstate(divide="ignore", invalid="ignore"):
        g = g / (2j * np.pi * f) ** power
    return f, g
