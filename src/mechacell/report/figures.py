"""What every figure module shares: a headless backend and saving."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

__all__ = ["save", "figure_path", "plt"]


def figure_path(path: str | Path) -> Path:
    """``path`` if matplotlib can write its format (by the suffix), else a clear error;
    callers check before drawing, so a typo costs no computation."""
    from matplotlib.backend_bases import FigureCanvasBase

    from ..errors import InputError

    path = Path(path)
    kinds = FigureCanvasBase.get_supported_filetypes()
    if path.suffix.lower().lstrip(".") not in kinds:
        raise InputError(f"cannot write a figure to {str(path)!r}: use one of "
                         f"{', '.join('.' + k for k in sorted(kinds))}")
    return path


def save(fig, path: str | Path) -> Path:
    """Write ``fig`` (format by the suffix, folders created) and release it."""
    path = figure_path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path
