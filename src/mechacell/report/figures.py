"""What every figure module shares: a headless backend and saving."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

__all__ = ["save", "figure_path", "plt"]


def figure_path(path: str | Path, *, overwrite: bool = False) -> Path:
    """``path`` if matplotlib can write its format (by the suffix) and it can be written
    (:func:`mechacell.io.files.check_new`: an existing file only with ``overwrite``),
    else a clear error; callers check before the work, so a typo costs no computation."""
    from matplotlib.backend_bases import FigureCanvasBase

    from ..errors import InputError
    from ..io.files import check_new

    path = Path(path)
    if path.is_dir():
        raise InputError(f"figure {path} is a folder; give a file name (such as "
                         f"{path / 'figure.png'})")
    kinds = FigureCanvasBase.get_supported_filetypes()
    if path.suffix.lower().lstrip(".") not in kinds:
        raise InputError(f"cannot write a figure to {str(path)!r}: use one of "
                         f"{', '.join('.' + k for k in sorted(kinds))}")
    return check_new(path, overwrite=overwrite, what="figure")


def save(fig, path: str | Path, *, overwrite: bool = False) -> Path:
    """Write ``fig`` (format by the suffix, folders created, atomically: whole or not at
    all) and release it; an existing file is replaced only with ``overwrite``."""
    from ..io.files import atomic_path

    try:
        path = figure_path(path, overwrite=overwrite)
        with atomic_path(path, overwrite=overwrite) as tmp:
            fig.savefig(tmp, dpi=120, bbox_inches="tight")
    finally:
        plt.close(fig)
    return path
