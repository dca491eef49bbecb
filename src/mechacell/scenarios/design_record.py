"""``design.json``'s layout, shared by the devices' designs on a measured machine
(:mod:`.spindle.machine`, :mod:`.awh.machine`): the keys every design has, in one place."""

from __future__ import annotations

__all__ = ["design_dict"]


def design_dict(design, device: dict, controller_design: dict, cut: dict | None = None
                ) -> dict:
    """``design.json`` of ``design``: ``structure``, ``fits``, ``device``, ``controller``,
    ``design``, ``containment``, ``cut``, ``budget``, ``sizing``, ``lobes``, ``notes``.

    Parameters
    ----------
    design
        A design with ``structure``, ``fits``, ``controller``, ``freqs_hz`` and
        ``containment`` (fractions), ``process``, ``rpm``, ``depth_m``, ``budget``,
        ``sizing``, ``gain`` and ``notes``.
    device, controller_design
        The device's and its loop's own numbers.
    cut
        Keys added to ``cut`` (the process, speed, depth and teeth).

    Returns
    -------
    dict
    """
    return {
        "structure": {"name": design.structure.name,
                      "modes": [{"direction": m.unit.tolist(), "freq_hz": m.freq_hz,
                                 "damping": m.damping, "mass_kg": m.mass_kg}
                                | ({"shape": dict(m.shape)} if m.shape else {})
                                for m in design.structure.modes]},
        "fits": [f.as_dict() for f in design.fits],
        "device": device,
        "controller": design.controller,
        "design": controller_design,
        "containment": [{"freq_hz": float(f), "containment_pct": float(100 * c)}
                        for f, c in zip(design.freqs_hz, design.containment, strict=True)],
        "cut": {"process": design.process.name, "rpm": design.rpm,
                "depth_mm": design.depth_m * 1e3, "teeth": design.process.tool.teeth}
        | (cut or {}),
        "budget": design.budget.as_dict(),
        "sizing": None if design.sizing is None else design.sizing.as_dict(),
        "lobes": design.gain.as_dict(),
        "notes": list(design.notes),
    }
