"""``mechacell modal``: tap tests to FRFs, FRFs to a modal model (a structure file)."""

from __future__ import annotations

import math
from pathlib import Path

import typer
from rich.table import Table

from ..errors import InputError
from ..io.files import require_suffix
from ..notes import notes_json
from ._common import FORCE, check_outputs, console, friendly_errors, print_json, save_plot

app = typer.Typer(help="Tap tests: FRFs (H1/H2, coherence) and modal identification.",
                  no_args_is_help=True)

_JSON = typer.Option(False, "--json", help="print one JSON object")
_CHANNEL = typer.Option(None, "--channel", help="response channel (default: the only one)")
_ESTIMATOR = typer.Option("H1", "--estimator", help="H1 (noise on the response) or H2 "
                          "(noise on the force)")
_RECORD = typer.Option(None, "--record-s", help="frame length per hit [s] (default: up to "
                       "the next hit)")
_COHERENCE = typer.Option(0.8, "--min-coherence", help="mark the band where the coherence "
                          "is below this")


def parse_floats(text: str | None, what: str, n: int | None = None) -> tuple[float, ...] | None:
    if text is None:
        return None
    try:
        vals = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise InputError(f"{what} must be comma-separated numbers, got {text!r}") from None
    if not vals or (n is not None and len(vals) != n):
        raise InputError(f"{what} needs {n or 'some'} numbers, got {text!r}")
    return vals


def is_tap_test(path: Path) -> bool:
    """A .mat file, or a CSV whose header has a force column: a raw tap test; else an
    FRF file."""
    if path.suffix.lower() == ".mat":
        return True
    if path.suffix.lower() != ".csv" or not path.is_file():
        return False
    with path.open(encoding="utf-8", errors="replace") as fh:
        for line in fh:
            if line.strip() and not line.startswith("#"):
                return "force_" in line.lower()
    return False


def frf_of(path: Path, channel: str | None, estimator: str = "H1",
           record_s: float | None = None, direction: str | None = None,
           quantity: str | None = None):
    """An FRF from a tap-test or an FRF file (``quantity``: what the FRF file holds)."""
    from ..modal import ImpactSettings, impact_frf, load_frf, read_tap_test

    if is_tap_test(path):
        if quantity is not None:
            raise InputError(f"{path} is a tap test, whose channel names say what they "
                             "measured: --quantity is for FRF files")
        frf = impact_frf(read_tap_test(path), channel,
                         ImpactSettings(estimator=estimator, record_s=record_s))
        if direction is not None:
            from dataclasses import replace

            frf = replace(frf, direction=direction)
        return frf
    if channel is not None:
        raise InputError(f"{path} is an FRF file: --channel is for tap tests")
    return load_frf(path, direction=direction, quantity=quantity)


def shape_fit_of(files: list[Path], points: str, reference: str | None, settings, *,
                 keys=None, estimator: str = "H1", record_s: float | None = None,
                 option: str = "--points"):
    """A tap test at several points: its modes with their shapes.

    ``points`` names the responses at the points (a tap test's channels, or the FRF
    files' names without their extension), ``keys`` the points themselves (default the
    same names), ``reference`` the point where hammer and sensor met (default the
    first key)."""
    from ..modal import identify_shapes

    names = [n.strip() for n in points.split(",")]
    want = "two or more" if keys is None else str(len(keys))
    keys = list(names if keys is None else keys)
    if len(names) != len(keys) or len(names) < 2 or not all(names) \
            or len(set(names)) != len(names):
        raise InputError(f"{option} must name {want} different responses, got {points!r}")
    reference = keys[0] if reference is None else reference
    if reference not in keys:
        raise InputError(f"--reference must be one of {', '.join(keys)}, got {reference!r}")
    if all(is_tap_test(f) for f in files):
        if len(files) != 1:
            raise InputError(f"with {option}, give one tap test with a channel per point")
        frfs = [frf_of(files[0], n, estimator, record_s) for n in names]
    else:
        stems = {f.stem: f for f in files}
        if sorted(stems) != sorted(names) or len(files) != len(names):
            raise InputError(f"with {option} and FRF files, give {len(names)} files named "
                             f"{', '.join(names)} (got {', '.join(stems)})")
        frfs = [frf_of(stems[n], None) for n in names]
    return identify_shapes(dict(zip(keys, frfs, strict=True)), reference, settings)


def _frf_summary(frf, min_coherence: float) -> dict:
    band = (frf.freq_hz[0], frf.usable_to_hz or frf.freq_hz[-1])
    return {"channel": frf.name, "direction": frf.direction, "measured_as": frf.measured_as,
            "n_averaged": frf.n_averages, "df_hz": frf.df,
            "usable_to_hz": frf.usable_to_hz, "window_tau_s": frf.window_decay_s,
            "low_coherence_hz": frf.low_coherence(min_coherence, band),
            **notes_json(frf.notes)}


@app.command("frf")
@friendly_errors
def frf_cmd(tap_test: Path = typer.Argument(..., help="tap test: CSV t,force_n,NAME_UNIT.. "
                                            "or .mat"),
            channel: str = _CHANNEL, estimator: str = _ESTIMATOR,
            record_s: float = _RECORD, min_coherence: float = _COHERENCE,
            out: Path = typer.Option(None, "--out", help="write the FRF here (CSV "
                                     "freq_hz,re,im,coherence; receptance m/N)"),
            plot: Path = typer.Option(None, "--plot", help="write the FRF figure here"),
            force: bool = FORCE, json_out: bool = _JSON):
    """The FRF (receptance) of a tap test: hits averaged, double hits and clipped hits
    rejected, coherence and the hammer's usable band reported."""
    from ..modal import ImpactSettings, impact_frf, read_tap_test

    if out is not None:
        require_suffix(out, ".csv", "CSV")
    check_outputs(force, plots=[plot], files=[out])
    if not (math.isfinite(min_coherence) and 0.0 <= min_coherence <= 1.0):
        raise InputError(f"--min-coherence must be in [0, 1] (a coherence), got "
                         f"{min_coherence!r}")
    frf = impact_frf(read_tap_test(tap_test), channel,
                     ImpactSettings(estimator=estimator, record_s=record_s))
    res = _frf_summary(frf, min_coherence)
    if out is not None:
        res["out"] = str(frf.save(out, overwrite=force))
    from ..report.modal_figures import plot_frf

    save_plot(res, "plot", plot, lambda: plot_frf(frf), force)
    if json_out:
        print_json(res)
        return
    console.print(f"{frf.name}: {frf.n_averages} hit(s) averaged, df {frf.df:.4g} Hz, "
                  f"{frf.measured_as} channel, {estimator}")
    for lo, hi in res["low_coherence_hz"]:
        console.print(f"warning: coherence below {min_coherence} at {lo:.5g}–{hi:.5g} Hz")
    for n in frf.notes:
        console.print(f"note: {n}")
    for key in ("out", "plot"):
        if key in res:
            console.print(f"{key}: {res[key]}")


@app.command("identify")
@friendly_errors
def identify_cmd(files: list[Path] = typer.Argument(..., help="tap tests or FRF files "
                                                     "(one per direction, x and y)"),
                 channel: str = _CHANNEL, estimator: str = _ESTIMATOR,
                 record_s: float = _RECORD,
                 direction: str = typer.Option(None, "--direction", help="x or y (one "
                                               "file; default: from the channel's name)"),
                 band: str = typer.Option(None, "--band", help="LO,HI fitted [Hz] "
                                          "(default: the hammer's usable band)"),
                 modes: str = typer.Option(None, "--modes", help="keep these modes "
                                           "[Hz], e.g. 73,410 (default: automatic)"),
                 max_order: int = typer.Option(80, "--max-order", help="highest LSCF "
                                               "model order"),
                 cross: bool = typer.Option(False, "--cross", help="a cross FRF (response "
                                            "away from the hit): residues of both signs"),
                 points: str = typer.Option(None, "--points", help="a test at several "
                                            "points: the responses (channels, or FRF files' "
                                            "names) whose mode shapes to fit, e.g. A,B,C"),
                 reference: str = typer.Option(None, "--reference", help="with --points, "
                                               "where hammer and sensor met (default the "
                                               "first)"),
                 quantity: str = typer.Option(None, "--quantity", help="what an FRF "
                                              "file holds: receptance (m/N, default), "
                                              "mobility (m/s/N) or accelerance (m/s²/N)"),
                 flip_sign: bool = typer.Option(False, "--flip-sign", help="turn the "
                                                "FRF's sign over (an accelerometer "
                                                "mounted facing the other way)"),
                 name: str = typer.Option(None, "--name", help="structure name"),
                 out: Path = typer.Option(None, "--out", help="write the structure file "
                                          "(TOML [[mode]]) here"),
                 plot: Path = typer.Option(None, "--plot", help="write the stabilisation "
                                           "diagram and the fit here"),
                 force: bool = FORCE, json_out: bool = _JSON):
    """Modal identification: poles and modal masses of the tool point's direct FRFs, the
    fit's error against them, and the structure file the chatter commands read; with
    --points, the mode shapes at several points of one test (the structure file carries
    them)."""
    from ..modal import IdentifySettings, ShapeFit, identify, structure_from_fits
    from ..structures import structure_toml

    if out is not None:
        require_suffix(out, ".toml", "a structure file")
    check_outputs(force, plots=[plot], files=[out])
    if direction not in (None, "x", "y"):
        raise InputError(f"--direction must be x or y, got {direction!r}")
    same = [f for i, f in enumerate(files) if any(f.resolve() == g.resolve()
                                                  for g in files[:i])]
    if same:
        raise InputError(f"{same[0]} is given twice: give each file once (one per "
                         "direction, or --points for several channels of one test)")
    if direction is not None and len(files) > 1:
        raise InputError("--direction is for one file; name the channels x and y instead")
    if cross and out is not None:
        raise InputError("a cross FRF has no modal masses: --out needs the driving-point "
                         "FRF at the tool (drop --cross)")
    band_hz = parse_floats(band, "--band", 2)
    settings = IdentifySettings(band_hz=band_hz, max_order=max_order,
                                modes_hz=parse_floats(modes, "--modes"), driving_point=not cross,
                                flip_sign=flip_sign)
    if points is None:
        if reference is not None:
            raise InputError("--reference is the driving point of --points: give both")
        fits = [identify(frf_of(f, channel, estimator, record_s, direction, quantity),
                         settings) for f in files]
    else:
        if quantity is not None:
            raise InputError("--quantity is for FRF files given one per direction")
        if channel is not None or cross:
            raise InputError("--points names the responses and fits the driving point's: "
                             "leave --channel and --cross out")
        fits = [shape_fit_of(files, points, reference, settings, estimator=estimator,
                             record_s=record_s)]
    res = {"fits": [f.as_dict() for f in fits]}
    if out is not None:
        from ..io.files import write_text_new

        structure = structure_from_fits(fits, name or out.stem)
        comments = ["modal model identified by mechacell modal identify from",
                    *[f"  {f} ({fit.frf.direction or 'x'}, fit error "
                      f"{100 * fit.fit_error:.2f} %)" for f, fit in zip(files, fits, strict=False)]]
        res["out"] = str(write_text_new(out, structure_toml(structure, comments),
                                        overwrite=force))
    from ..report.modal_figures import plot_modal_fit

    if plot is not None:
        if len(fits) != 1:
            raise InputError("--plot draws one fit: give one file")
        save_plot(res, "plot", plot, lambda: plot_modal_fit(fits[0]), force)
    if json_out:
        print_json(res)
        return
    for fit in fits:
        tab = Table(title=f"{fit.frf.name} ({fit.frf.direction or 'x'}): "
                    f"{fit.frf.freq_hz[0]:.5g}–{fit.frf.freq_hz[-1]:.5g} Hz, fit error "
                    f"{100 * fit.fit_error:.2f} %")
        for col in ("freq [Hz]", "damping [%]", "modal mass [kg]", "stiffness [N/µm]",
                    "stable in"):
            tab.add_column(col, justify="right")
        for m in fit.modes:
            tab.add_row(f"{m.freq_hz:.5g}", f"{100 * m.damping:.3g}", f"{m.mass_kg:.4g}",
                        f"{m.mass_kg * (2 * 3.141592653589793 * m.freq_hz) ** 2 / 1e6:.4g}",
                        f"{100 * m.presence:.0f} %")
        console.print(tab)
        if isinstance(fit, ShapeFit):
            shapes = Table(title=f"shapes per unit motion at {fit.reference}; fit error "
                           + ", ".join(f"{p} {100 * e:.1f} %"
                                       for p, e in fit.fit_errors.items()))
            for col in ("freq [Hz]", *fit.points):
                shapes.add_column(col, justify="right")
            for row in fit.shape_rows():
                shapes.add_row(*row)
            console.print(shapes)
        for n in fit.notes:
            console.print(f"note: {n}")
    for key in ("out", "plot"):
        if key in res:
            console.print(f"{key}: {res[key]}")
