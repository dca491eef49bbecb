"""Tap test -> FRF -> modal model, checked against structures whose modes are known."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mechacell.errors import InputError
from mechacell.modal import (
    FRF,
    Channel,
    IdentifySettings,
    ImpactSettings,
    TapTest,
    find_hits,
    identify,
    impact_frf,
    load_frf,
    random_modal_structure,
    read_tap_test,
    structure_from_fits,
    synthetic_tap_test,
)
from mechacell.structures import ModalStructure, Mode, load_structure, structure_toml

DATA = Path(__file__).parent / "data" / "tap"


def _structure(modes) -> ModalStructure:
    return ModalStructure(tuple(Mode((1.0, 0.0), f, z, m) for f, z, m in modes))


def _receptance(st):
    return lambda f: st.frf(f)[:, 0, 0]


def test_identification_recovers_random_structures_with_noise_and_a_double_hit():
    """The issue's acceptance: 10 random 2-5 mode structures (close modes included),
    0.5 % noise, a double hit: frequency within 0.5 %, damping within 10 %, modal mass
    (the residue) within 5 % on at least 9 of 10."""
    good = 0
    for seed in range(10):
        st = random_modal_structure(np.random.default_rng(seed))
        tap = synthetic_tap_test(_receptance(st), fs=5120, hits=5, spacing_s=2.0,
                                 width_s=4e-4, noise=0.005, double_hit=2, seed=seed)
        frf = impact_frf(tap)
        assert frf.n_averages == 4 and any(n.code == "frf.hit_rejected"
                                           and n.values["why"].startswith("double hit")
                                           for n in frf.notes)
        fit = identify(frf, IdentifySettings(band_hz=(20, 2000)))
        ok = len(fit.modes) == len(st.modes)
        for true, got in zip(st.modes, fit.modes, strict=False):
            ok &= (abs(got.freq_hz / true.freq_hz - 1) <= 0.005
                   and abs(got.damping / true.damping - 1) <= 0.10
                   and abs(got.mass_kg / true.mass_kg - 1) <= 0.05)
        good += bool(ok)
    assert good >= 9


def test_exponential_window_is_removed_exactly():
    """Without noise, H1 equals the structure's FRF with every pole moved left by 1/τ
    (the window's identity), and the identified modes are the structure's."""
    st = _structure([(120.0, 0.01, 2.0), (450.0, 0.02, 5.0)])
    tap = synthetic_tap_test(_receptance(st), fs=4096, hits=3, spacing_s=2.0,
                             quantity="displacement")
    frf = impact_frf(tap)
    shift = 1.0 / frf.window_decay_s
    jw = 2j * np.pi * frf.freq_hz
    truth = sum(1.0 / (m.mass_kg * ((jw + shift) ** 2 + 2 * m.damping * 2 * np.pi
                                    * m.freq_hz * (jw + shift) + (2 * np.pi * m.freq_hz) ** 2))
                for m in st.modes)
    band = (frf.freq_hz > 20) & (frf.freq_hz < 1500)
    err = np.abs(frf.h - truth)[band] / np.abs(truth)[band]
    assert np.max(err) < 1e-2         # the band-limited record, not the window
    assert frf.coherence is not None and np.min(frf.coherence[band]) > 0.9999
    fit = identify(frf, IdentifySettings(band_hz=(20, 1500)))
    for true, got in zip(st.modes, fit.modes, strict=False):
        assert got.freq_hz == pytest.approx(true.freq_hz, rel=1e-4)
        assert got.damping == pytest.approx(true.damping, rel=1e-3)
        assert got.mass_kg == pytest.approx(true.mass_kg, rel=1e-3)
    assert fit.fit_error < 1e-4


def test_h2_resists_force_noise_where_h1_is_biased_low():
    st = _structure([(200.0, 0.02, 1.0)])
    tap = synthetic_tap_test(_receptance(st), fs=2048, hits=8, spacing_s=1.0,
                             width_s=1e-3, force_noise=0.05, seed=3)
    h1 = impact_frf(tap, settings=ImpactSettings(estimator="H1"))
    h2 = impact_frf(tap, settings=ImpactSettings(estimator="H2"))
    k = int(np.argmin(np.abs(h1.freq_hz - 200.0)))
    ref = impact_frf(synthetic_tap_test(_receptance(st), fs=2048, hits=8, spacing_s=1.0,
                                        width_s=1e-3))
    assert abs(h1.h[k]) < 0.9 * abs(ref.h[k])          # input noise biases H1 low
    assert abs(h2.h[k]) == pytest.approx(abs(ref.h[k]), rel=0.05)
    assert np.median(h1.coherence) < 0.9              # and shows in the coherence


def test_measured_impact_test_fits_within_ten_percent():
    """LADISK's measured record (a cross FRF, see tests/data/tap/README.md): five hits,
    the hammer's band found, the modal model within 10 % (the figure is reported in
    docs/design.md; the bound guards against a regression)."""
    tap = read_tap_test(DATA / "ladisk_impact.mat")
    frf = impact_frf(tap)
    assert frf.n_averages == 5 and frf.measured_as == "acceleration"
    assert 5000 < frf.usable_to_hz < 8000
    fit = identify(frf, IdentifySettings(band_hz=(200, 6000), driving_point=False))
    assert fit.fit_error < 0.10
    freqs = [m.freq_hz for m in fit.modes]
    for f in (900.0, 2640.0, 3669.0, 5969.0):          # the FRF's clear peaks
        assert min(abs(np.array(freqs) - f)) < 0.01 * f
    with pytest.raises(InputError, match="no positive modal mass"):
        structure_from_fits([fit])


def test_driving_point_drops_a_negative_mass_and_says_so():
    tap = read_tap_test(DATA / "ladisk_impact.mat")
    fit = identify(impact_frf(tap), IdentifySettings(band_hz=(200, 6000)))
    assert all(m.mass_kg > 0 for m in fit.modes)
    assert any(n.code == "fit.pole_dropped" and n.values["why"].startswith("negative_mass")
               for n in fit.notes)


def test_manual_modes_and_a_mode_that_is_not_there():
    st = _structure([(150.0, 0.02, 1.0), (600.0, 0.01, 3.0)])
    frf = impact_frf(synthetic_tap_test(_receptance(st), fs=4096, spacing_s=1.0,
                                        noise=0.002))
    fit = identify(frf, IdentifySettings(band_hz=(20, 1500), modes_hz=(600.0,)))
    assert [round(m.freq_hz) for m in fit.modes] == [600]
    with pytest.raises(InputError, match="no stable pole within 5 % of 1000 Hz"):
        identify(frf, IdentifySettings(band_hz=(20, 1500), modes_hz=(1000.0,)))


def test_structure_file_round_trip(tmp_path):
    st = _structure([(150.0, 0.02, 1.0), (600.0, 0.01, 3.0)])
    tap = synthetic_tap_test(_receptance(st), fs=4096, spacing_s=1.0, name="y")
    fit = identify(impact_frf(tap), IdentifySettings(band_hz=(20, 1500)))
    built = structure_from_fits([fit], "tool")
    path = tmp_path / "s.toml"
    path.write_text(structure_toml(built, ["a comment"]))
    back = load_structure(path)
    assert back.modes == built.modes
    assert all(np.allclose(m.unit, (0, 1)) for m in back.modes)


def test_frf_csv_round_trip_keeps_coherence_window_and_form(tmp_path):
    st = _structure([(150.0, 0.02, 1.0)])
    frf = impact_frf(synthetic_tap_test(_receptance(st), fs=2048, spacing_s=1.0,
                                        width_s=1e-3, noise=0.01, name="x"))
    path = frf.save(tmp_path / "tap_x.csv")
    back = load_frf(path)
    assert np.array_equal(back.h, frf.h) and np.array_equal(back.coherence, frf.coherence)
    assert back.window_decay_s == frf.window_decay_s
    assert back.measured_as == "acceleration" and back.direction == "x"
    with pytest.raises(InputError, match="exists"):
        frf.save(path)


# --- bad input -------------------------------------------------------------------------
def _tap(force, resp, fs=1000.0):
    t = np.arange(len(force)) / fs
    return TapTest(t, np.asarray(force, float),
                   (Channel("x", "acceleration", np.asarray(resp, float), "m_s2"),), "t")


def test_no_hit_is_an_error():
    rng = np.random.default_rng(0)
    with pytest.raises(InputError, match="no hit"):
        find_hits(_tap(rng.standard_normal(4000) * 0.01, rng.standard_normal(4000)))
    with pytest.raises(InputError, match="no hit"):
        find_hits(_tap(np.zeros(4000), np.zeros(4000)))


def test_clipped_response_is_rejected():
    st = _structure([(100.0, 0.02, 1.0)])
    tap = synthetic_tap_test(_receptance(st), fs=2048, hits=3, spacing_s=1.0, width_s=1e-3)
    x = tap.channels[0].values.copy()
    first = slice(0, 2048)
    cap = 0.5 * np.max(x[first])
    x[first] = np.clip(x[first], -cap, cap)
    clipped = TapTest(tap.t, tap.force, (Channel("x", "acceleration", x, "m_s2"),), "c")
    frf = impact_frf(clipped)
    assert frf.n_averages == 2 and any(n.code == "frf.hit_rejected"
                                       and n.values["why"] == "clipped (x)"
                                       for n in frf.notes)
    everything = TapTest(tap.t, tap.force, (Channel("x", "acceleration",
                                                     np.clip(x, -cap, cap), "m_s2"),), "c")
    with pytest.raises(InputError, match="every hit was rejected"):
        impact_frf(everything)


def test_files_without_units_or_force_are_refused(tmp_path):
    p = tmp_path / "tap.csv"
    p.write_text("t,force_n,accel\n0,0,0\n" + "\n".join(f"{k / 1e3},0,0" for k in
                                                        range(1, 40)))
    with pytest.raises(InputError, match="have no unit"):
        read_tap_test(p)
    p.write_text("t,hammer,x_m_s2\n" + "\n".join(f"{k / 1e3},0,0" for k in range(40)))
    with pytest.raises(InputError, match="no force column"):
        read_tap_test(p)
    p.write_text("t,force_n,x_m_s2\n0,0,0\n0.001,nan,0\n" +
                 "\n".join(f"{k / 1e3},0,0" for k in range(2, 40)))
    with pytest.raises(InputError, match="force"):
        read_tap_test(p)


def test_an_frf_with_one_frequency_is_refused(tmp_path):
    with pytest.raises(InputError, match="at least 3"):
        FRF(np.array([10.0]), np.array([1e-6 + 0j]))
    p = tmp_path / "one.csv"
    p.write_text("freq_hz,re,im\n10,1e-6,0\n")
    with pytest.raises(InputError):
        load_frf(p)


# --- the command line --------------------------------------------------------------------
def test_cli_frf_and_identify(tmp_path):
    from typer.testing import CliRunner

    from mechacell.cli.main import app

    st = _structure([(150.0, 0.02, 1.0), (600.0, 0.01, 3.0)])
    tap = synthetic_tap_test(_receptance(st), fs=4096, hits=4, spacing_s=1.0,
                             noise=0.002, double_hit=1)
    csv = tmp_path / "tap.csv"
    rows = ["t,force_n,x_m_s2"] + [f"{float(t)!r},{float(f)!r},{float(x)!r}" for t, f, x in
                                   zip(tap.t, tap.force, tap.channels[0].values, strict=False)]
    csv.write_text("\n".join(rows) + "\n")
    run = CliRunner().invoke
    r = run(app, ["modal", "frf", str(csv), "--out", str(tmp_path / "x.csv"), "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert out["n_averaged"] == 3 and out["direction"] == "x"
    assert any(r["code"] == "frf.hit_rejected" and r["values"]["why"].startswith("double hit")
               for r in out["note_records"])
    r = run(app, ["modal", "identify", str(tmp_path / "x.csv"), "--band", "20,1500",
                  "--out", str(tmp_path / "s.toml"), "--json"])
    assert r.exit_code == 0, r.output
    modes = json.loads(r.stdout)["fits"][0]["modes"]
    assert [round(m["freq_hz"]) for m in modes] == [150, 600]
    assert load_structure(tmp_path / "s.toml").modes[1].mass_kg == pytest.approx(3.0,
                                                                                 rel=0.02)
    again = run(app, ["modal", "identify", str(csv), "--out", str(tmp_path / "s.toml")])
    assert again.exit_code == 2 and "exists" in again.output
    missing = run(app, ["modal", "identify", str(csv), "--modes", "5000", "--json"])
    assert missing.exit_code == 2
    assert "no stable pole" in json.loads(missing.stdout)["error"]["message"]


# --- the device on a measured structure --------------------------------------------------
@pytest.mark.slow
def test_the_thesis_primary_through_a_tap_test_gives_the_campaigns_containment(tmp_path):
    """The issue's check on the thesis's own primary: made into a tap test (0.5 % noise,
    a double hit), identified, the device put on the identified structure with its
    controllers redesigned: the cascade's containment of test 3 within 5 points of the
    prototype's."""
    from mechacell.devices.spindle import SpindleAxis
    from mechacell.scenarios.spindle.campaign import SpindleCampaign

    proto = SpindleAxis.from_file()
    f1 = np.sqrt(proto.primary_stiffness / proto.primary_mass) / (2 * np.pi)
    st = _structure([(f1, proto.primary_damping_ratio, proto.primary_mass)])
    tap = synthetic_tap_test(_receptance(st), fs=4096, hits=5, spacing_s=2.0,
                             noise=0.005, double_hit=1)
    fit = identify(impact_frf(tap), IdentifySettings(band_hz=(10, 1000)))
    path = tmp_path / "primary.toml"
    path.write_text(structure_toml(structure_from_fits([fit], "tapped")))
    measured = proto.on_structure(load_structure(path))
    assert measured.primary_mass == pytest.approx(proto.primary_mass, rel=0.02)
    assert measured.primary_stiffness == pytest.approx(proto.primary_stiffness, rel=0.02)
    ours = SpindleCampaign(measured).run("cascade", 3).containment()
    theirs = SpindleCampaign(proto).run("cascade", 3).containment()
    assert np.all(np.abs(ours - theirs) <= 5.0)


def test_a_structure_across_the_axis_is_refused_and_a_slanted_mode_is_heavier():
    from mechacell.devices.spindle import SpindleAxis

    proto = SpindleAxis.from_file()
    along_y = ModalStructure((Mode((0.0, 1.0), 100.0, 0.02, 3.0),))
    with pytest.raises(InputError, match="no mode along x"):
        proto.on_structure(along_y)
    slanted = ModalStructure((Mode((1.0, 1.0), 100.0, 0.02, 3.0),
                              Mode((1.0, 0.0), 400.0, 0.01, 1.0)))
    ax = proto.on_structure(slanted)
    assert ax.primary_mass == pytest.approx(6.0)       # m / cos²45°
    assert ax.extra_modes[0][0] == pytest.approx(1.0)
    assert ax.primary_stiffness == pytest.approx(6.0 * (2 * np.pi * 100.0) ** 2)


def test_a_ready_frf_off_the_multiples_of_its_spacing():
    """A ready FRF whose grid does not start at a multiple of its spacing (20-1500 Hz in
    1500 points) is resampled for LSCF. Straight lines between the samples of a 2 %
    mode (five samples across its half-power width) made LSCF see a second pole beside
    it (249.75 and 250.73 Hz); a cubic spline, and tracks joined where a spurious pole
    broke them, give back both modes."""
    from mechacell.modal import FRF
    from mechacell.structures import ModalStructure, Mode

    st = ModalStructure((Mode((1.0, 0.0), 250.0, 0.02, 4.0),
                         Mode((1.0, 0.0), 900.0, 0.02, 2.0)), "fixture")
    f = np.linspace(20.0, 1500.0, 1500)
    fit = identify(FRF(f, st.frf(f)[:, 0, 0], name="x"), IdentifySettings())
    assert "fit.resampled" in [n.code for n in fit.notes]
    got = [(m.freq_hz, m.damping, m.mass_kg) for m in fit.modes]
    assert len(got) == 2
    for (fr, z, m), (f0, z0, m0) in zip(got, [(250.0, 0.02, 4.0), (900.0, 0.02, 2.0)],
                                        strict=True):
        assert fr == pytest.approx(f0, rel=1e-3) and z == pytest.approx(z0, rel=0.02)
        assert m == pytest.approx(m0, rel=0.01)


def test_a_record_too_short_for_the_order_is_capped():
    """A 23 ms record has 15 bins up to 1 kHz: LSCF's order (80 asked) is capped below
    them, with a note, rather than failing inside sdypy."""
    rec = _receptance(_structure([(180.0, 0.04, 60.0), (330.0, 0.03, 40.0)]))
    frf = impact_frf(synthetic_tap_test(rec, fs=2048.0, hits=1, spacing_s=0.0234,
                                        decay_s=0.0))
    bins = round(frf.freq_hz[-1] / frf.df)
    fit = identify(frf, IdentifySettings(min_presence=0.1))
    assert {"order": bins - 2, "bins": bins} in [n.values for n in fit.notes
                                                 if n.code == "fit.order_capped"]
    assert len(fit.stabilisation.orders) == bins - 2
