"""Mode shapes from a tap test at several points: one hammer point, several responses.

A structure's FRF from a force at point r to the response at point i is, per mode,
``A_ir/(iω − λ) + conj`` with ``A_ir = −i ψ_i ψ_r / (2 ω_d)`` (ψ the mass-normalised
shape, proportional damping). The driving point (i = r) gives the poles and the modal
mass at r, ``m = 1/ψ_r²`` (:func:`~.identify.identify`); each other response, fitted with
those poles (the LSFD step, its own residual terms), gives ``A_ir``, and the shape at i
per unit motion at r is ``φ_i = ψ_i/ψ_r = A_ir / A_rr``. By reciprocity the same holds
for a roving hammer and one fixed sensor: the driving point is where hammer and sensor
meet.

A real structure with proportional damping has real shapes: the ratio's phase is 0 or
180°. Its imaginary part (the shape's *complexity*) is reported per mode; the shape
taken is the ratio's projection on the real axis. A mode with a node at the hammer's
point is not excited by a force there (nor, by reciprocity, seen by a sensor there): no
response of the test shows it, and no fit can tell; choose the hammer's point off the
node lines. A mode *near* a node is lost in the driving point's noise but shows in the
other responses: a response the poles cannot fit (its error three times the driving
point's and above 5 %) is marked, so that the test is repeated with the hammer at
another point.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..notes import Note, note_kind, notes_json
from .frf import FRF
from .identify import IdentifySettings, ModalFit, identify, linear_fit

__all__ = ["ShapeFit", "identify_shapes", "POOR_POINT", "COMPLEX_SHAPE"]

POOR_POINT = note_kind(
    "shapes.poor_point",
    "the fit at {point} leaves {error_pct:.0f} % of its FRF (the driving point's: "
    "{reference_pct:.0f} %): a mode the hammer's point hardly sees, or a poor channel: "
    "hit another point")
COMPLEX_SHAPE = note_kind(
    "shapes.complex",
    render=lambda v: f"the shape of the mode at {v['freq_hz']:.4g} Hz is complex at "
                     f"{', '.join(v['points'])} (phase off 0/180° by more than "
                     f"{v['limit_deg']:.0f}°): its real part is used")

#: a response whose fit error passes both this and this many times the driving point's
#: is marked (a mode the hammer's point hardly sees, or a poor channel)
_POOR_ERROR = 0.05
_POOR_RATIO = 3.0
#: a shape ratio whose phase leaves the real axis by more than this is marked complex
_COMPLEX = 0.2


@dataclass
class ShapeFit:
    """Modes with their shapes at named points, from one driving point and cross FRFs.

    Attributes
    ----------
    fit
        The driving point's modal fit (poles, residues, modal masses at ``reference``).
    reference
        The point's name where hammer and sensor met.
    points
        Every point's name, the reference included, in the order given.
    shapes
        ``(n_modes, n_points)``: each mode's motion at each point per unit motion at the
        reference (1 there), the real projection of the residue ratio.
    complexity
        ``(n_modes, n_points)``: ``|Im φ| / |φ|`` of each ratio (0 for a real shape).
    fit_errors
        Per point, the relative RMS error of its FRF's fit with the common poles.
    notes
        The driving point's notes, then complex shapes and poorly fitted points.
    """

    fit: ModalFit
    reference: str
    points: tuple[str, ...]
    shapes: np.ndarray
    complexity: np.ndarray
    fit_errors: dict[str, float]
    notes: list[Note] = field(default_factory=list)

    @property
    def frf(self) -> FRF:
        """The driving point's FRF (its band)."""
        return self.fit.frf

    @property
    def modes(self):
        return self.fit.modes

    # the driving point's fit is the modal fit a single-point consumer reads
    @property
    def fit_error(self) -> float:
        return self.fit.fit_error

    @property
    def stabilisation(self):
        return self.fit.stabilisation

    @property
    def lower_residual(self) -> complex:
        return self.fit.lower_residual

    @property
    def upper_residual(self) -> complex:
        return self.fit.upper_residual

    def shape_rows(self) -> list[list[str]]:
        """The shapes as a table's rows: frequency, then per point the shape and its
        complexity."""
        return [[f"{m.freq_hz:.5g}"] + [f"{v:+.3f}" + (f" ({c:.2f})" if c >= 0.05 else "")
                                         for v, c in zip(row, cplx, strict=True)]
                for m, row, cplx in zip(self.modes, self.shapes, self.complexity,
                                        strict=True)]

    def modes_along(self, direction=None) -> list:
        """The modes as :class:`~mechacell.structures.Mode` records, their
        coordinate the motion at the reference, with their shapes at every point."""
        from dataclasses import replace

        out = self.fit.modes_along(direction)
        return [replace(m, shape=tuple((p, float(v)) for p, v in
                                       zip(self.points, self.shapes[k], strict=True)))
                for k, m in enumerate(out)]

    def as_dict(self) -> dict:
        return self.fit.as_dict() | {
            "reference": self.reference, "points": list(self.points),
            "shapes": [dict(zip(self.points, map(float, row), strict=True))
                       for row in self.shapes],
            "shape_complexity": [dict(zip(self.points, map(float, row), strict=True))
                                 for row in self.complexity],
            "point_fit_error_pct": {p: 100 * e for p, e in self.fit_errors.items()},
            **notes_json(self.notes)}


def _on_band(frf: FRF, band: FRF, point: str) -> FRF:
    """``frf`` on the driving point's band grid (a cubic spline where its grid differs,
    as :func:`~.identify._uniform` resamples)."""
    from scipy.interpolate import CubicSpline

    f = band.freq_hz
    if frf.freq_hz[0] > f[0] * (1 + 1e-9) or frf.freq_hz[-1] < f[-1] * (1 - 1e-9):
        raise InputError(f"the FRF at {point} covers {frf.freq_hz[0]:.4g}-"
                         f"{frf.freq_hz[-1]:.4g} Hz, not the fitted band {f[0]:.4g}-"
                         f"{f[-1]:.4g} Hz")
    same = frf.freq_hz.size == f.size and np.allclose(frf.freq_hz, f, rtol=1e-9)
    h = frf.h if same else CubicSpline(frf.freq_hz, frf.h)(f)
    return frf.replaced(f, h, None)


def identify_shapes(frfs: dict[str, FRF], reference: str,
                    settings: IdentifySettings = IdentifySettings()) -> ShapeFit:
    """Modes and their shapes at every point of a tap test at several points.

    Parameters
    ----------
    frfs
        Receptance FRFs by point name, all from a force at one point (or, by
        reciprocity, from forces at each point to one sensor).
    reference
        The point where the force and the response meet (the driving point).
    settings
        The driving point's identification (band, orders, ``--modes``).

    Returns
    -------
    ShapeFit
    """
    if reference not in frfs:
        raise InputError(f"the driving point {reference!r} is not among the measured "
                         f"points ({', '.join(frfs)})")
    if len(frfs) < 2:
        raise InputError("mode shapes need the driving point and at least one other point")
    fit = identify(frfs[reference], settings)
    band = fit.frf
    shift = 1.0 / band.window_decay_s if band.window_decay_s else 0.0
    notes = list(fit.notes)
    points = tuple(frfs)
    # the poles as the windowed FRFs have them
    poles = [complex(m.pole.real - shift, m.pole.imag) for m in fit.modes]
    errors, residues = {}, {}
    for p in points:
        frf = _on_band(frfs[p], band, p)
        if abs((frf.window_decay_s or 0.0) - (band.window_decay_s or 0.0)) > \
                1e-6 * max(band.window_decay_s or 0.0, 1e-12):
            raise InputError(f"the FRF at {p} was windowed otherwise than the driving "
                             f"point's ({frf.window_decay_s} s, {band.window_decay_s} s): "
                             "measure every point with the same window")
        a, _, _, res = linear_fit(frf, poles)
        meas = frf.as_measured
        errors[p] = float(np.linalg.norm(res) / np.linalg.norm(np.concatenate(
            [meas.real, meas.imag])))
        residues[p] = a
    # the reference's own residues from the same fit: its shape is 1 exactly
    ratio = np.column_stack([residues[p] for p in points]) / residues[reference][:, None]
    shapes = np.abs(ratio) * np.sign(np.cos(np.angle(ratio)))
    complexity = np.abs(np.sin(np.angle(ratio)))
    ref_err = errors[reference]
    for p in points:
        if errors[p] > max(_POOR_ERROR, _POOR_RATIO * ref_err):
            notes.append(POOR_POINT(point=p, error_pct=100 * errors[p],
                                    reference_pct=100 * ref_err))
    for k, m in enumerate(fit.modes):
        bad = [p for j, p in enumerate(points) if complexity[k, j] > _COMPLEX]
        if bad:
            notes.append(COMPLEX_SHAPE(freq_hz=float(m.freq_hz), points=bad,
                                       limit_deg=float(np.degrees(np.arcsin(_COMPLEX)))))
    return ShapeFit(fit, reference, points, shapes, complexity, errors, notes)
