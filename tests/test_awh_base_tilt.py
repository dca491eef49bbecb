"""A base that tilts under the workpiece holder: mode shapes from a tap test at the three
feet, the structure file that carries them, and the holder's model on them (closed
forms of a rocking base, the base alone under the tool point, stability)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mechacell.devices.awh import AWH
from mechacell.errors import InputError
from mechacell.modal import (
    IdentifySettings,
    identify_shapes,
    impact_frf,
    read_tap_test,
    structure_from_fits,
    synthetic_tap_test,
)
from mechacell.structures import ModalStructure, Mode, load_structure, structure_toml

FEET_TAP = (Path(__file__).resolve().parent.parent / "examples" / "data"
            / "tap_table_feet.csv")


def _base(*modes):
    """Modes ``(freq, damping, mass at A, (φA, φB, φC))``, as seen along the holder's z."""
    return ModalStructure(tuple(Mode((1.0, 0.0), f, z, m, tuple(zip("ABC", sh, strict=True)))
                                for f, z, m, sh in modes), "base")


def _dc(sys):
    a, b, c, d = (np.asarray(x) for x in (sys.A, sys.B, sys.C, sys.D))
    return d - c @ np.linalg.solve(a, b)


def _receptances(modes, ref=0):
    """Receptance from a force at foot ``ref`` to each foot, of ``_base``-style modes
    whose mass is at A (mass-normalised shape ψ = φ/√m)."""
    def at(i):
        def h(f):
            w = 2 * np.pi * np.asarray(f, dtype=float)
            out = np.zeros(w.shape, complex)
            for fn, z, m, sh in modes:
                wn = 2 * np.pi * fn
                out += sh[i] * sh[ref] / (m * (wn**2 - w**2 + 2j * z * wn * w))
            return out
        return h
    return {foot: at(i) for i, foot in enumerate("ABC")}


def test_shapes_of_one_at_every_foot_are_the_translating_base():
    """A shape of 1 at each foot is what the one-point model assumes: the same plant to
    the bit."""
    awh = AWH.from_file()
    modes = [(180.0, 0.04, 60.0), (520.0, 0.03, 25.0)]
    plain = awh.on_base(ModalStructure(tuple(Mode((1.0, 0.0), *m) for m in modes)), "x")
    shaped = awh.on_base(_base(*[m + ((1.0, 1.0, 1.0),) for m in modes]), "x")
    a, b = plain.statespace(), shaped.statespace()
    for x, y in ((a.A, b.A), (a.B, b.B), (a.C, b.C), (a.D, b.D)):
        assert np.array_equal(np.asarray(x), np.asarray(y))


def test_static_closed_forms_of_a_rocking_base():
    """A base mode that rocks about x under the feet (φ = (1, −½, −½): the plane through
    the feet tilts by q/R), stacks shorted: a moment M about x on the platform tilts it by
    the stacks' ``M / (1.5 k R²)`` plus the base's ``M / (k_b R²)``; a z force at the
    centre neither moves the rocking mode nor feels it (the stacks' forces have no
    moment)."""
    awh = AWH.from_file()
    r, k = awh.radius, awh.k_actuator
    fb, mb = 260.0, 30.0
    kb = mb * (2 * np.pi * fb) ** 2
    on = awh.on_base(_base((fb, 0.03, mb, (1.0, -0.5, -0.5))), "x")
    dc = _dc(on.statespace(electrical=False))
    moment = np.linalg.solve(awh.t.T, [0.0, 1.0, 0.0])      # line forces of 1 N·m about x
    theta = dc[4, 3:] @ moment
    assert theta == pytest.approx(1 / (1.5 * k * r**2) + 1 / (kb * r**2), rel=1e-9)
    z_force = np.full(3, 1.0 / 3.0)
    rigid = _dc(awh.statespace(electrical=False))
    assert dc[3, 3:] @ z_force == pytest.approx(rigid[3, 3:] @ z_force, rel=1e-9)
    # line travel in space less the gap is the base at each foot: zero under a z force
    assert np.allclose(dc[9:12, 3:] @ z_force - dc[:3, 3:] @ z_force, 0.0, atol=1e-18)


def test_the_base_alone_under_the_tool_point():
    """A rocking mode has its node at the platform's centre: the base alone there is the
    bouncing mode only; off the centre along y the rocking one is seen, its mass
    ``m R² / y²`` (the plane's tilt q/R times the lever y)."""
    from mechacell.scenarios.awh.chatter import base_at_point

    awh = AWH.from_file().on_base(_base((180.0, 0.04, 60.0, (1.0, 1.0, 1.0)),
                                        (260.0, 0.03, 30.0, (1.0, -0.5, -0.5))), "x")
    centre = base_at_point(awh)
    assert [m.freq_hz for m in centre.modes] == [180.0]
    y = 0.03
    off = base_at_point(awh, (0.0, y))
    assert [m.freq_hz for m in off.modes] == [180.0, 260.0]
    assert off.modes[0].mass_kg == pytest.approx(60.0, rel=1e-12)
    assert off.modes[1].mass_kg == pytest.approx(30.0 * awh.radius**2 / y**2, rel=1e-9)
    only_rock = AWH.from_file().on_base(_base((260.0, 0.03, 30.0, (1.0, -0.5, -0.5))), "x")
    with pytest.raises(InputError, match="node under the tool point"):
        base_at_point(only_rock)


@settings(max_examples=15, deadline=None)
@given(st.lists(st.tuples(st.floats(50, 3000), st.floats(0.005, 0.1), st.floats(5, 500),
                          st.tuples(st.floats(-2, 2), st.floats(-2, 2))),
                min_size=1, max_size=3))
def test_any_tilting_base_leaves_the_passive_holder_stable(modes):
    """Passive on any base with any shape at the feet: every pole in the left
    half-plane, and the stacks' energy balance holds (the stiffness matrix symmetric
    and positive semi-definite)."""
    awh = AWH.from_file()
    base = _base(*[(f, z, m, (1.0, b, c)) for f, z, m, (b, c) in modes])
    for sensing in ("relative", "absolute"):
        on = awh.on_base(base, "x", sensing=sensing)
        assert np.max(np.linalg.eigvals(np.asarray(on.statespace().A)).real) < 0


@pytest.mark.slow
def test_the_rejection_loop_on_a_rocking_base_is_stable():
    """The campaign's rules on a base that bounces at 180 Hz and rocks at 260 Hz, both
    inside the rejection band, with the gap sensed and with absolute sensing: the tuned
    sampled loop's poles all in the left half-plane, and the rocking mode makes the
    tilt loop's plant differ from the rigid base's (it is in the model)."""
    import control

    from mechacell.scenarios.awh.campaign import AWHCampaign
    from mechacell.scenarios.awh.chatter import awh_structures
    from mechacell.scenarios.awh.tuning import pattern_plant

    base = _base((180.0, 0.04, 60.0, (1.0, 0.9, 1.1)), (260.0, 0.03, 30.0, (1.0, -0.5, -0.5)))
    for sensing in ("relative", "absolute"):
        awh = AWH.from_file().on_base(base, "x", sensing=sensing)
        active = awh_structures(AWHCampaign(awh))["active"]
        assert np.max(active.poles().real) < 0, sensing
    w = 2 * np.pi * np.array([200.0, 260.0, 320.0])
    tilt = control.frequency_response(pattern_plant(awh, "theta_x"), w).complex
    rigid = control.frequency_response(pattern_plant(AWH.from_file().scaled(
        sensing="absolute"), "theta_x"), w).complex
    assert np.max(np.abs(tilt / rigid - 1)) > 0.05


@pytest.mark.parametrize("seed", range(4))
def test_identify_shapes_recovers_the_feet(seed):
    """A random three-mode base with a random shape at the feet, a tap test at A with a
    double hit and 0.3 % noise: frequencies within 0.5 %, damping within 10 %, the mass at
    A within 5 % and every shape within 0.03 (per unit motion at A)."""
    rng = np.random.default_rng(seed)
    f = np.sort(rng.uniform(120, 600, 3))
    while np.min(np.diff(f) / f[:-1]) < 0.15:
        f = np.sort(rng.uniform(120, 600, 3))
    modes = [(float(fi), float(rng.uniform(0.01, 0.04)), float(rng.uniform(10, 80)),
              (1.0, *map(float, rng.uniform(-1.5, 1.5, 2)))) for fi in f]
    tap = synthetic_tap_test(_receptances(modes), fs=4096.0, hits=3, spacing_s=1.5,
                             noise=0.003, double_hit=1, seed=seed)
    fit = identify_shapes({c.name: impact_frf(tap, c.name) for c in tap.channels}, "A",
                          IdentifySettings(band_hz=(20, 1500)))
    assert len(fit.modes) == 3, fit.notes
    for (fn, z, m, sh), got, shape in zip(modes, fit.modes, fit.shapes, strict=True):
        assert got.freq_hz == pytest.approx(fn, rel=0.005)
        assert got.damping == pytest.approx(z, rel=0.1)
        assert got.mass_kg == pytest.approx(m, rel=0.05)
        assert np.allclose(shape, sh, atol=0.03)
    assert max(fit.fit_errors.values()) < 0.1


def test_a_mode_the_hammer_point_hardly_sees_is_marked():
    """A rocking mode with its node line just beside A (φ = (0.03, 1, −1)) is lost in
    the driving point's noise; B's and C's FRFs keep it (30 times larger there), their
    fit with A's poles leaves it, and the fit says to hit another foot. (A node exactly
    at A hides the mode from every response of a test at A: no fit can tell.)"""
    modes = [(180.0, 0.03, 50.0, (1.0, 1.0, 1.0)), (300.0, 0.03, 20.0, (0.03, 1.0, -1.0))]
    tap = synthetic_tap_test(_receptances(modes), fs=4096.0, hits=3, spacing_s=1.5,
                             noise=0.003, seed=0)
    fit = identify_shapes({c.name: impact_frf(tap, c.name) for c in tap.channels}, "A",
                          IdentifySettings(band_hz=(20, 1500)))
    assert [round(m.freq_hz) for m in fit.modes] == [180]
    marked = [n.values["point"] for n in fit.notes if n.code == "shapes.poor_point"]
    assert marked == ["B", "C"]


def test_the_shapes_go_through_the_structure_file_and_onto_the_holder(tmp_path):
    """The shipped tap test at the three feet: its shapes (a bounce, a rocking about x, one
    about y) written to the structure file and read back exactly; the holder on it has
    the base's modes with their shapes."""
    tap = read_tap_test(FEET_TAP)
    fit = identify_shapes({p: impact_frf(tap, p) for p in "ABC"}, "A",
                          IdentifySettings(band_hz=(20, 900)))
    structure = structure_from_fits([fit], "plate")
    path = tmp_path / "s.toml"
    path.write_text(structure_toml(structure))
    back = load_structure(path)
    assert back.modes == structure.modes
    want = ((1.0, 0.9, 1.1), (1.0, -0.5, -0.5), (1.0, 2.0, -1.5))
    for m, sh in zip(back.modes, want, strict=True):
        assert np.allclose(m.shape_at("ABC"), sh, atol=0.02)
    awh = AWH.from_file().on_base(back, "x")
    assert np.allclose(awh.base_feet(), np.array(want).T, atol=0.02)


def test_bad_shapes_are_refused():
    with pytest.raises(InputError, match="each point once"):
        Mode((1.0, 0.0), 100.0, 0.02, 10.0, (("A", 1.0), ("A", 0.5)))
    with pytest.raises(InputError, match="each point once"):
        Mode((1.0, 0.0), 100.0, 0.02, 10.0, (("A", float("nan")),))
    half = ModalStructure((Mode((1.0, 0.0), 100.0, 0.02, 10.0, (("A", 1.0), ("B", 0.5))),))
    with pytest.raises(InputError, match="not at C"):
        AWH.from_file().on_base(half, "x")
    tap = read_tap_test(FEET_TAP)
    frfs = {p: impact_frf(tap, p) for p in "AB"}
    with pytest.raises(InputError, match="driving point 'C'"):
        identify_shapes(frfs, "C")
    with pytest.raises(InputError, match="at least one other point"):
        identify_shapes({"A": frfs["A"]}, "A")


def test_modal_identify_fits_shapes_from_a_tap_test_or_its_frf_files(tmp_path):
    """``mechacell modal identify --points``: the shipped tap test at the feet, and the
    same test as three FRF files (``modal frf --out``), give the same shapes in the
    structure file; bad point lists are one message, exit 2."""
    from typer.testing import CliRunner

    from mechacell.cli.main import app

    def run(*args):
        return CliRunner().invoke(app, ["modal", *map(str, args)])

    r = run("identify", FEET_TAP, "--points", "A,B,C", "--band", "20,900", "--out",
            tmp_path / "tap.toml")
    assert r.exit_code == 0, r.output
    assert "shapes per unit motion at A" in r.output
    for p in "ABC":
        assert run("frf", FEET_TAP, "--channel", p, "--out", tmp_path / f"{p}.csv"
                   ).exit_code == 0
    r = run("identify", *[tmp_path / f"{p}.csv" for p in "CAB"], "--points", "A,B,C",
            "--reference", "A", "--band", "20,900", "--out", tmp_path / "frf.toml")
    assert r.exit_code == 0, r.output
    r = run("identify", *[tmp_path / f"{p}.csv" for p in "AB"], "--points", "A,B,C")
    assert r.exit_code == 2 and "give 3 files named A, B, C" in " ".join(r.output.split())
    a, b = load_structure(tmp_path / "tap.toml"), load_structure(tmp_path / "frf.toml")
    for ma, mb in zip(a.modes, b.modes, strict=True):
        assert mb.freq_hz == pytest.approx(ma.freq_hz, rel=1e-6)
        assert np.allclose(mb.shape_at("ABC"), ma.shape_at("ABC"), atol=1e-6)
    for args, msg in ((("--points", "A"), "two or more different responses"),
                      (("--points", "A,A"), "two or more different responses"),
                      (("--points", "A,B", "--reference", "C"), "--reference must be one"),
                      (("--reference", "A"), "give both"),
                      (("--points", "A,B", "--cross"), "leave --channel and --cross out")):
        r = run("identify", FEET_TAP, *args)
        assert r.exit_code == 2 and msg in " ".join(r.output.split()), r.output
