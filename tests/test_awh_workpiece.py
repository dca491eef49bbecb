"""A workpiece on the holder's platform: its mass and inertia in the dynamics, the
platform made as wide as its footprint, the device file that carries it, and
``design awh --workpiece-kg --workpiece-mm``."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from mechacell.cli.main import app
from mechacell.devices.awh import AWH
from mechacell.devices.awh.params import awh_device_toml
from mechacell.devices.awh.workpiece import Workpiece
from mechacell.errors import InputError

TAP = Path(__file__).resolve().parent.parent / "examples" / "data" / "tap_table.csv"


def test_a_block_on_the_top_face_has_the_parallel_axis_inertia():
    """About an axis in the face it stands on: its own inertia about its centre plus
    its mass times half its height squared."""
    w = Workpiece(2.0, (0.2, 0.1, 0.06))
    own_x = 2.0 * (0.1**2 + 0.06**2) / 12
    own_y = 2.0 * (0.2**2 + 0.06**2) / 12
    assert w.inertia_x == pytest.approx(own_x + 2.0 * 0.03**2, rel=1e-12)
    assert w.inertia_y == pytest.approx(own_y + 2.0 * 0.03**2, rel=1e-12)
    assert w.footprint == 0.2


@settings(max_examples=25, deadline=None)
@given(st.floats(0.05, 20.0), st.floats(0.01, 0.16), st.floats(0.01, 0.16),
       st.floats(0.005, 0.2))
def test_the_platforms_modes_fall_as_the_moving_mass_and_inertia_grow(m, lx, ly, lz):
    """The stacks' stiffness is unchanged, so each mode falls as the square root of what
    moves: z with the mass, the tilts with the inertias (a workpiece within the
    platform's footprint leaves the platform as it is)."""
    awh = AWH.from_file()
    w = Workpiece(m, (lx, ly, lz))
    loaded = awh.with_workpiece(w)
    assert loaded.radius == awh.radius and loaded.platform_mass == pytest.approx(awh.mass)
    k = awh.stiffness_matrix()
    bare = np.sqrt(np.diag(k) / np.diag(awh.mass_matrix()))
    got = np.sqrt(np.diag(k) / np.diag(loaded.mass_matrix()))
    scale = np.sqrt([awh.mass / (awh.mass + m), awh.inertia_x / (awh.inertia_x + w.inertia_x),
                     awh.inertia_y / (awh.inertia_y + w.inertia_y)])
    assert np.allclose(got, bare * scale, rtol=1e-12)
    # T's columns are orthogonal: the DOFs stay uncoupled, the modes are those ratios
    f = np.sort(loaded.natural_frequencies_hz())
    assert np.allclose(f, np.sort(got / (2 * math.pi)), rtol=1e-9)


def test_a_wider_workpiece_gets_a_wider_platform():
    """Twice the prototype's 160 mm: the plate scaled by 2 in plan (mass x4, inertia
    x16), the stacks on twice the radius; the workpiece on top of that."""
    awh = AWH.from_file()
    w = Workpiece(4.0, (0.32, 0.2, 0.03))
    big = awh.with_workpiece(w)
    assert big.side == pytest.approx(0.32) and big.radius == pytest.approx(2 * awh.radius)
    assert big.platform_mass == pytest.approx(4 * awh.mass)
    assert big.inertia_x == pytest.approx(16 * awh.inertia_x + w.inertia_x)
    assert big.inertia_y == pytest.approx(16 * awh.inertia_y + w.inertia_y)
    with pytest.raises(InputError, match="already carries"):
        big.with_workpiece(w)
    with pytest.raises(InputError, match="another holder"):
        awh.with_workpiece(Workpiece(4.0, (0.7, 0.2, 0.03)))


@pytest.mark.parametrize("mass, size", [(0.0, (0.1, 0.1, 0.1)), (float("nan"), (0.1, 0.1, 0.1)),
                                        (1.0, (0.1, 0.1)), (1.0, (0.1, -0.1, 0.1)),
                                        (1.0, (0.1, float("inf"), 0.1))])
def test_a_bad_workpiece_is_one_message(mass, size):
    with pytest.raises(InputError, match="workpiece"):
        Workpiece(mass, size)


def test_the_device_file_carries_the_workpiece_and_reads_back_the_same_holder(tmp_path):
    """The platform's section keeps the platform's own numbers, the workpiece has its
    own; reading the file adds it again."""
    awh = AWH.from_file().with_workpiece(Workpiece(3.0, (0.2, 0.15, 0.05)))
    path = tmp_path / "holder.toml"
    path.write_text(awh_device_toml(awh, "pst1000-25-40-vs35", "hv1000"))
    back = AWH.from_file(path)
    assert back.workpiece == awh.workpiece and back.side == pytest.approx(awh.side)
    for f in ("mass", "inertia_x", "inertia_y", "radius"):
        assert getattr(back, f) == pytest.approx(getattr(awh, f), rel=1e-12), f
    assert np.allclose(back.natural_frequencies_hz(), awh.natural_frequencies_hz(),
                       rtol=1e-12)
    data = tomllib.loads(path.read_text())
    assert data["workpiece"]["size_mm"] == pytest.approx([200.0, 150.0, 50.0])
    data["workpiece"]["size_mm"] = [200.0, 0.0, 5.0]
    path.write_text(tomli_w.dumps(data))
    with pytest.raises(InputError, match="size_mm"):
        AWH.from_file(path)


def _run(*args):
    return CliRunner().invoke(app, ["design", "awh", *map(str, args)])


def test_design_awh_refuses_half_a_workpiece(tmp_path):
    base = ["--tap-test", TAP, "--rpm", 6000, "--depth-mm", 1]
    for i, extra in enumerate((["--workpiece-kg", 3], ["--workpiece-mm", "100,100,20"],
                               ["--workpiece-kg", "nan", "--workpiece-mm", "100,100,20"],
                               ["--workpiece-kg", 3, "--workpiece-mm", "100,100"])):
        r = _run(*base, *extra, "--out", tmp_path / f"w{i}")
        assert r.exit_code == 2 and "workpiece" in r.output, r.output
    assert not list(tmp_path.iterdir())


@pytest.mark.slow
def test_design_awh_with_a_workpiece_sizes_for_what_moves(tmp_path):
    """A 3 kg block, 150 x 150 x 50 mm, on the shipped table: it takes the platform's
    tilt from 1.9 kHz to 1.5 kHz and its z mode from 6.5 to 3.0 kHz. The SA stacks,
    enough for the bare platform (the design without a workpiece takes the SA070718),
    now put its first mode inside the rejection band and are passed over; the sized
    holder's loop meets the rules, its budget stays within 80 %, the device file carries
    the workpiece, and a simulation under the cut meets no limit the budget did not
    predict."""
    from mechacell.machining.files import default_process
    from mechacell.modal import IdentifySettings, identify, impact_frf, read_tap_test
    from mechacell.scenarios.awh.machine import design_on_machine

    out = tmp_path / "d"
    r = _run("--tap-test", TAP, "--band", "20,1500", "--rpm", 6000, "--depth-mm", 0.5,
             "--lobe-rpm", "5000:7000:1000", "--workpiece-kg", 3, "--workpiece-mm",
             "150,150,50", "--out", out, "--json")
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    dev = res["device"]
    assert dev["workpiece"] == {"mass_kg": 3.0, "size_mm": [150.0, 150.0, 50.0]}
    assert dev["moving_mass_kg"] == pytest.approx(dev["platform_mass_kg"] + 3.0)
    assert dev["platform_mass_kg"] == pytest.approx(0.8) and dev["radius_mm"] == 54.0
    codes = [(r["code"], r["values"]) for r in res["note_records"]]
    assert any(c == "holder.workpiece_moves" and v["mass_kg"] == 3.0 for c, v in codes)
    assert any(c == "sizing.passed_over" and "SA070718" in v["actuator"] for c, v in codes)
    assert res["sizing"]["chosen"]["actuator"] not in ("sa050536", "sa070718")
    assert res["design"]["min_containment_pct"] >= 27.9
    assert max(res["budget"]["usage_pct"].values()) <= 80
    back = AWH.from_file(out / "device.toml")
    assert back.mass == pytest.approx(dev["moving_mass_kg"], rel=1e-12)
    assert back.workpiece == Workpiece(3.0, (0.15, 0.15, 0.05))

    fit = identify(impact_frf(read_tap_test(TAP)), IdentifySettings(band_hz=(20, 1500)))
    design = design_on_machine([fit], default_process("spindle-demo"), 6000.0, 0.5e-3,
                               lobe_rpm=[6000.0], workpiece=back.workpiece)
    run = design.simulate()
    p = design.campaign.spec.protocol
    seen = {e.kind for e in run.events_between(p.disturbance_start_s, p.disturbance_stop_s)}
    assert not design.budget.exceeded and not seen
