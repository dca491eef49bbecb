"""The stages both devices' designs run alike: the grid of the containment curve and the
notes on the budget and the loop that both chains make (the cut's own stages, its
harmonics and lobes, are :class:`~.request.CutRequest`'s)."""

from __future__ import annotations

import numpy as np

from ...notes import Note, note_kind

__all__ = ["containment_grid", "over_limit_notes", "amplified_notes", "KEPT",
           "NONE_FITS_KEPT", "OVER_LIMIT", "AMPLIFIES"]

KEPT = note_kind("design.kept", "the {parts} are the device file's (kept)")
NONE_FITS_KEPT = note_kind("design.none_fits_kept",
                           "no catalogue candidate fits: the device file's is kept")
OVER_LIMIT = note_kind(
    "design.over_limit",
    "the {device} must deliver {usage_pct:.0f} % of its {limit} at {rpm:g} rpm and "
    "{depth_mm:g} mm: it will hit that limit")
AMPLIFIES = note_kind(
    "design.amplifies",
    render=lambda v: f"the loop amplifies the {v['motion']} at "
                     + ", ".join(f"{f:g} Hz" for f in v["freqs_hz"]))


def containment_grid(structure, harmonics_hz, top_hz: float) -> np.ndarray:
    """The containment curve's 200 frequencies [Hz]: from a fifth of the structure's
    lowest mode (at least 5 Hz) to three times the highest harmonic, at most ``top_hz``."""
    return np.geomspace(max(5.0, 0.2 * min(m.freq_hz for m in structure.modes)),
                        min(top_hz, 3 * float(np.max(harmonics_hz))), 200)


def over_limit_notes(budget, device: str, cut) -> list[Note]:
    """A note per limit the ``cut`` (:class:`~.request.CutRequest`) takes more than all
    of."""
    return [OVER_LIMIT(device=device, usage_pct=100 * u, limit=k, rpm=cut.rpm,
                       depth_mm=cut.depth_m * 1e3) for k, u in budget.usage.items() if u > 1]


def amplified_notes(harmonics_hz, containment, motion: str) -> list[Note]:
    """A note where the loop amplifies the ``motion`` it should contain at a harmonic
    (its ``containment`` below 0 there)."""
    low = [float(f) for f, c in zip(harmonics_hz, containment, strict=True) if c < 0]
    return [AMPLIFIES(motion=motion, freqs_hz=low)] if low else []
