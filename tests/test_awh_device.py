"""Workpiece holder: kinematics, workspace, dynamics against closed forms and the thesis."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mechacell.devices.awh import (
    AWH,
    exact_actuator_travel,
    exact_dof,
    small_angle_error,
    t_inverse,
    t_matrix,
    workspace,
)
from mechacell.errors import InputError

R = 0.054


def test_inverse_is_the_inverse_and_matches_the_thesis_numbers():
    assert np.allclose(t_matrix(R) @ t_inverse(R), np.eye(3))
    ti = t_inverse(R)
    # READING-NOTES' checks against Table 3 and the step tests
    assert ti @ np.array([6.67, -3.34, -3.34]) * 1e-6 == pytest.approx(
        [0, 123.6e-6, 0], abs=0.1e-6)
    assert (ti @ np.array([0, -6.67, 6.67]) * 1e-6)[2] == pytest.approx(142.6e-6, abs=0.1e-6)
    assert ti @ np.array([30, 15, 15]) * 1e-6 == pytest.approx([20e-6, 185.2e-6, 0], abs=0.05e-6)
    assert (ti @ np.array([20, 15, 25]) * 1e-6)[2] == pytest.approx(106.9e-6, abs=0.1e-6)


def test_workspace_from_the_geometry():
    ws = workspace(R, 40e-6)
    z, tx, ty = ws.half_ranges
    assert z == pytest.approx(20e-6)
    assert tx == pytest.approx(493.8e-6, abs=0.05e-6)   # 80 um / 3R
    assert ty == pytest.approx(427.7e-6, abs=0.05e-6)   # 40 um / (sqrt(3) R)
    assert ws.contains(ws.mid)
    with pytest.raises(InputError, match="actuator A"):
        ws.require(np.array([20e-6, 400e-6, 0.0]))


@settings(max_examples=50, deadline=None)
@given(st.floats(0, 40e-6), st.floats(0, 40e-6), st.floats(0, 40e-6))
def test_exact_inverse_round_trips(za, zb, zc):
    z = np.array([za, zb, zc])
    s = exact_dof(z, R)
    assert np.allclose(exact_actuator_travel(s, R), z, atol=1e-15)


def test_small_angle_error_is_tiny_here_and_grows_for_a_small_platform():
    big = small_angle_error(workspace(R, 40e-6))
    small = small_angle_error(workspace(0.01, 40e-6))
    assert big["max_travel_error_m"] < 1e-11            # third order in the angles
    assert small["max_lateral_shift_m"] > 4 * big["max_lateral_shift_m"]


@pytest.fixture(scope="module")
def awh():
    return AWH.from_file()


def test_stiffness_is_t_transpose_k_t(awh):
    k = awh.stiffness_matrix()
    assert np.allclose(k, k.T)
    assert np.all(np.linalg.eigvalsh(k) > 0)
    ka = awh.k_actuator
    assert np.allclose(k, np.diag([3 * ka, 1.5 * ka * R**2, 1.5 * ka * R**2]))


def test_quasi_static_lines_are_decoupled(awh):
    # Z = T K^-1 T^T F = F / k: a 3 kN line force gives 6.67 um on its own line only
    r = awh.force_response([1.0], [3e3, 0.0, 0.0])[0]
    assert abs(r[0]) == pytest.approx(3e3 / 450e6, rel=1e-3)
    assert abs(r[1]) < 1e-3 * abs(r[0])


def test_charge_port_stiffens_the_stacks_when_the_amplifier_cannot_follow(awh):
    from dataclasses import replace

    slow_amp = replace(awh.amplifier, output_resistance=1e7)   # R0 Cp ~ 9 s
    dev = awh.scaled(amplifier=slow_amp)
    r = abs(dev.force_response([50.0], [3e3, 3e3, 3e3])[0, 0])
    assert r == pytest.approx(3e3 / (awh.k_actuator + awh.k_electric), rel=2e-2)


def test_modal_stage_matches_the_mimo_plant(awh):
    import control

    sys = awh.statespace()
    for j, dof in enumerate(("z", "theta_x", "theta_y")):
        w = awh.t[:, j] / np.linalg.norm(awh.t[:, j])
        stage = awh.modal_stage(dof, k_amp=1.0).statespace()
        for f in (10.0, 800.0, 3000.0):
            h = control.frequency_response(sys, [2 * np.pi * f]).complex[:3, :3, 0]
            g = np.squeeze(control.frequency_response(stage, [2 * np.pi * f]).complex[0, 0])
            assert w @ h @ w == pytest.approx(g, rel=1e-6)


def test_full_scheme_statics_and_the_thesis_bound(awh):
    r_full = abs(awh.force_response([1.0], [3e3, 3e3, 3e3], full_scheme=True)[0, 0])
    series = 1 / (1 / awh.k_actuator + 1 / awh.rod_stiffness)
    assert r_full == pytest.approx(3e3 / series, rel=1e-3)
    assert awh.scheme_difference_db(np.geomspace(10, 10_000, 200)) < 4.93


def test_open_loop_predicts_the_rows_the_calibration_did_not_fit(awh):
    """The inertia is fitted to Table 4's tilt rows only: its z rows (a net force) and
    test 10's 500 Hz mixed pattern are predictions, each within the campaign's 5 % OL
    tolerance. (Test 10's 700 Hz rows are the report's stated miss: Tables 3 and 4
    contradict each other there through T^-1; A is 21 % low, B 16 % high.)"""
    from mechacell.scenarios.awh.calibrate import open_loop_targets, residuals

    z_rows = [t for t in open_loop_targets() if np.sum(t[1]) != 0]
    mixed = [t for t in open_loop_targets(mixed=True) if t[0] == 500.0]
    assert len(z_rows) >= 6 and len(mixed) == 3
    assert np.max(np.abs(residuals(awh, z_rows))) < 0.05
    assert np.max(np.abs(residuals(awh, mixed))) < 0.05


def test_device_file_errors_name_the_field(tmp_path):
    bad = tmp_path / "awh.toml"
    from importlib import resources

    text = (resources.files("mechacell") / "data" / "devices" / "awh.toml").read_text()
    bad.write_text(text.replace("mass_kg = 0.8", "mass_kg = -1"))
    with pytest.raises(InputError, match="platform.mass_kg"):
        AWH.from_file(bad)


def test_natural_frequencies_closed_form(awh):
    f = awh.natural_frequencies_hz()
    fz = math.sqrt(3 * awh.k_actuator / awh.mass) / (2 * math.pi)
    assert fz == pytest.approx(f[-1], rel=1e-9)
