"""Modal fits that say when they are wrong: a sign-flipped driving point, an accelerance
read as a receptance, a record with a near-DC roll-off, an analyser's Latin-1 export.

Oracle: synthetic FRFs of two known modes (420 Hz, 3 %, 0.5 kg; 1100 Hz, 2 %, 0.8 kg)
in closed form."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from mechacell.cli.main import app
from mechacell.errors import InputError
from mechacell.modal import FRF, IdentifySettings, identify, load_frf
from mechacell.modal.frf import default_band, low_frequency_slope

MODES = [(420.0, 0.03, 0.5), (1100.0, 0.02, 0.8)]
F = np.arange(0.5, 2000.0, 0.5)


def receptance(f=F):
    w = 2 * np.pi * f
    return sum(1 / (m * ((2 * np.pi * fn) ** 2 - w**2 + 2j * z * 2 * np.pi * fn * w))
               for fn, z, m in MODES)


def write(path, h, header="freq_hz,re,im", encoding="utf-8", preamble="", sep=","):
    rows = [sep.join(repr(float(x)) for x in (f, g.real, g.imag)) for f, g in zip(F, h,
                                                                              strict=True)]
    path.write_bytes((preamble + header.replace(",", sep) + "\n" + "\n".join(rows)
                      + "\n").encode(encoding))
    return path


def masses(fit):
    return [m.mass_kg for m in fit.modes]


def assert_true_modes(fit, rel=0.02):
    assert [m.freq_hz for m in fit.modes] == pytest.approx([420.0, 1100.0], rel=1e-3)
    assert masses(fit) == pytest.approx([0.5, 0.8], rel=rel)


def test_a_sign_flipped_driving_point_is_named_and_flip_sign_fits_it():
    frf = FRF(F, -receptance(), name="tool")
    with pytest.raises(InputError, match="negative modal mass.*sign is turned over"):
        identify(frf)
    fit = identify(frf, IdentifySettings(flip_sign=True))
    assert_true_modes(fit)


def test_an_accelerance_read_as_receptance_is_named_and_converted_when_declared(tmp_path):
    acc = -(2 * np.pi * F) ** 2 * receptance()
    path = write(tmp_path / "tool_x.csv", acc)
    frf = load_frf(path)
    assert low_frequency_slope(frf) == pytest.approx(2.0, abs=0.3)
    with pytest.raises(InputError, match="accelerance"):
        identify(frf)
    fit = identify(load_frf(path, quantity="accelerance"))
    assert fit.frf.measured_as == "acceleration"
    assert_true_modes(fit)
    # a mobility declared as such
    mob = write(tmp_path / "m_x.csv", 2j * np.pi * F * receptance())
    assert_true_modes(identify(load_frf(mob, quantity="mobility")))
    with pytest.raises(InputError, match="quantity must be one of"):
        load_frf(mob, quantity="inertance")


def test_a_receptance_has_a_flat_low_frequency_slope():
    assert abs(low_frequency_slope(FRF(F, receptance()))) < 0.2


def test_a_near_dc_rolloff_is_left_out_of_the_default_band():
    """A 2 Hz second-order sensor high-pass: fitted from 0.5 Hz it adds a false mode and
    moves the masses; the band chosen from the data starts at a quarter of 420 Hz."""
    hp = (1j * F / 2) ** 2 / (1 + 1j * F / 2 / 0.7 + (1j * F / 2) ** 2)
    frf = FRF(F, receptance() * hp, name="tool")
    lo, hi, _ = default_band(frf)
    assert lo == pytest.approx(105.0, rel=0.01) and hi == F[-1]
    fit = identify(frf)
    assert_true_modes(fit)
    assert "fit.band_chosen" in [n.code for n in fit.notes]
    whole = identify(frf, IdentifySettings(band_hz=(0.5, 2000.0)))
    assert len(whole.modes) != 2 or masses(whole) != pytest.approx([0.5, 0.8], rel=0.02)


def test_the_band_starts_above_the_coherences_last_dip_before_the_first_peak():
    coh = np.where(F < 200.0, 0.3, 0.99)
    lo, _, why = default_band(FRF(F, receptance(), coh))
    assert lo == pytest.approx(200.0, abs=0.6) and "coherence" in why


def test_a_latin1_export_with_a_preamble_and_tabs_is_read(tmp_path):
    path = write(tmp_path / "export_x.txt", receptance(), encoding="latin-1", sep="\t",
                 preamble="Analyser export\nUnits: m/N (acc in m/s²)\nDate: 2026-01-01, 12:00\n")
    assert b"\xb2" in path.read_bytes()
    frf = load_frf(path)
    assert frf.freq_hz.size == F.size and frf.h == pytest.approx(receptance())
    assert_true_modes(identify(frf))


def test_cli_flip_sign_and_quantity(tmp_path):
    flip = write(tmp_path / "flip_x.csv", -receptance())
    res = CliRunner().invoke(app, ["modal", "identify", str(flip)])
    assert res.exit_code == 2 and "flip_sign" in " ".join(res.output.split())
    res = CliRunner().invoke(app, ["modal", "identify", str(flip), "--flip-sign", "--json"])
    assert res.exit_code == 0, res.output
    acc = write(tmp_path / "acc_x.csv", -(2 * np.pi * F) ** 2 * receptance())
    out = tmp_path / "s.toml"
    res = CliRunner().invoke(app, ["modal", "identify", str(acc), "--quantity",
                                   "accelerance", "--out", str(out), "--name", "a\nb\x01"])
    assert res.exit_code == 0, res.output
    # the hostile name round-trips: the chatter commands read the file back
    from mechacell.structures import load_structure

    s = load_structure(out)
    assert s.name == "a\nb\x01"
    assert [m.mass_kg for m in s.modes] == pytest.approx([0.5, 0.8], rel=0.02)


def test_a_latin1_piezo_recording_is_read_as_it_comes(tmp_path):
    from mechacell.io.measurements import read_loop

    rows = "".join(f"{k * 1e-4!r},{float(v)!r},{0.2 * float(v)!r}\n"
                   for k, v in enumerate(np.linspace(0, 100, 50)))
    path = tmp_path / "loop.csv"
    path.write_bytes(("# mesuré à 20 °C\nt,v,x\n" + rows).encode("latin-1"))
    loop = read_loop(path)
    assert loop.v.size == 50
