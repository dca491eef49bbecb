"""Milling stability against closed forms, convergence and the time-domain simulation."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from mechacell.cli.main import app
from mechacell.errors import InputError
from mechacell.machining import (
    Cutting,
    MeasuredFRF,
    ModalStructure,
    Mode,
    Process,
    StateSpaceStructure,
    Tool,
    sdm_lobes,
    spectral_radius_at,
    zoa_lobes,
)
from mechacell.machining.process import directional_matrix, mean_directional_matrix
from mechacell.machining.stability import zoa_floor
from mechacell.machining.timedomain import simulate_milling

EXAMPLES = Path(__file__).parent.parent / "examples" / "machining"
#: the 1-DOF benchmark of the semi-discretization papers
FN, ZETA, MASS = 922.0, 0.011, 0.03993
ONE = ModalStructure((Mode((1.0, 0.0), FN, ZETA, MASS),), "1 DOF")
TWO = ModalStructure((Mode((1.0, 0.0), FN, ZETA, MASS), Mode((0.0, 1.0), FN, ZETA, MASS)))
BENCH = Cutting(6e8, 2e8)


def cut(immersion, milling="down", teeth=2, pitch=None):
    return Process(Tool(teeth, pitch_deg=pitch), BENCH, immersion, milling)


@given(imm=st.floats(0.01, 1.0), up=st.booleans(), teeth=st.integers(1, 6))
@settings(max_examples=25, deadline=None)
def test_mean_directional_matrix_is_the_average_of_the_periodic_one(imm, up, teeth):
    pr = cut(imm, "up" if up else "down", teeth)
    phase = np.linspace(0, 2 * np.pi, 200_001)[:-1]
    numeric = directional_matrix(pr, phase).mean(axis=0)
    scale = BENCH.kt * teeth
    assert np.allclose(mean_directional_matrix(pr), numeric, atol=2e-4 * scale)


def test_zoa_floor_of_a_slot_is_the_closed_form():
    """1 DOF in x, slotting: H0_xx = N Kr / 4 and min Re G = -1 / (4 k ζ (1 + ζ)), so the
    lowest border is 8 k ζ (1 + ζ) / (N Kr)."""
    k = MASS * (2 * np.pi * FN) ** 2
    closed = 8 * k * ZETA * (1 + ZETA) / (2 * BENCH.kr)
    floor, hz = zoa_floor(ONE, cut(1.0))
    assert floor == pytest.approx(closed, rel=2e-3)
    assert hz == pytest.approx(FN * math.sqrt(1 + 2 * ZETA), rel=2e-3)  # where Re G is least


def test_discretization_equals_zoa_when_the_force_direction_is_constant():
    """Four teeth slotting: the teeth in the cut always sum to the same directional
    matrix, so the time-periodic system is time-invariant and the zeroth-order method
    exact; the discretization must converge onto it."""
    rpm = np.array([5000.0, 9000.0, 14000.0, 21000.0])
    z = zoa_lobes(ONE, cut(1.0, teeth=4), rpm).critical_depth_m
    s = sdm_lobes(ONE, cut(1.0, teeth=4), rpm, steps=60).critical_depth_m
    assert np.allclose(s, z, rtol=5e-3)


def test_discretization_converges():
    rpm = np.array([5000.0, 7500.0, 10000.0, 15000.0, 20000.0])
    for imm in (0.05, 0.1):
        coarse = sdm_lobes(ONE, cut(imm), rpm).critical_depth_m
        fine = sdm_lobes(ONE, cut(imm), rpm, steps=80, steps_per_cycle=60).critical_depth_m
        assert np.allclose(coarse, fine, rtol=5e-3)


def test_low_immersion_has_period_doubling_lobes_the_zoa_cannot_see():
    rpm = np.linspace(5000, 25000, 81)
    s = sdm_lobes(ONE, cut(0.05), rpm)
    z = zoa_lobes(ONE, cut(0.05), rpm)
    flip = np.array([k == "flip" for k in s.kind])
    assert 0.2 < flip.mean() < 0.6
    # on the flip lobes the cut chatters far below what the ZOA allows
    assert np.median(s.critical_depth_m[flip] / z.critical_depth_m[flip]) < 0.7
    # a flip border chatters at half the tooth-passing frequency plus a harmonic
    tooth = 2 * s.rpm[flip] / 60.0
    frac = np.mod(s.chatter_hz[flip] / tooth, 1.0)
    assert np.allclose(frac, 0.5, atol=1e-6)


def test_time_domain_growth_is_the_spectral_radius():
    """Two independent routes to one number: the discretized Floquet map's spectral
    radius and the growth of the simulated once-per-tooth differences."""
    for rpm, imm in ((7883.0, 1.0), (11237.0, 1.0), (12000.0, 0.05)):
        a = sdm_lobes(ONE, cut(imm), [rpm]).critical_depth_m[0]
        rho = spectral_radius_at(ONE, cut(imm), rpm, 0.9 * a)
        run = simulate_milling(ONE, cut(imm), rpm, 0.9 * a, periods=400)
        assert not run.chatter
        assert run.growth_per_period == pytest.approx(rho, abs=0.01)


def _agreement(structure, process, rpm, method: str = "sdm", periods: int = 300):
    lob = (sdm_lobes if method == "sdm" else zoa_lobes)(structure, process, rpm)
    verdicts = []
    for r, a in zip(rpm, lob.critical_depth_m, strict=True):
        if not np.isfinite(a):              # stable up to the search's cap
            verdicts.append(not simulate_milling(structure, process, r, 0.9 * lob.max_depth_m,
                                                 periods=100).chatter)
            continue
        for f, want in ((0.9, False), (1.1, True)):
            verdicts.append(simulate_milling(structure, process, r, f * a,
                                             periods=periods).chatter == want)
    return np.mean(verdicts)


@pytest.mark.parametrize("imm, milling", [(0.05, "down"), (0.05, "up"), (1.0, "down")])
def test_lobes_agree_with_the_time_domain_10_percent_either_side(imm, milling):
    rpm = np.random.default_rng(3).uniform(5000, 25000, 5)
    assert _agreement(ONE, cut(imm, milling), rpm) >= 0.95


def test_zoa_agrees_with_the_time_domain_where_the_force_direction_holds():
    """The zeroth-order method on its own ground (four teeth in a slot: the teeth in the
    cut always sum to the same H, the case where it equals the discretization): its
    borders, 10 % either side, against the time domain. 600 tooth periods: 10 % inside
    the border a slot's cut decays by only 0.4 % a period at 24,000 rpm."""
    rpm = np.random.default_rng(4).uniform(5000, 25000, 6)
    assert _agreement(ONE, cut(1.0, teeth=4), rpm, "zoa", periods=600) >= 0.95


@pytest.mark.slow
@pytest.mark.parametrize("structure", [ONE, TWO], ids=["1dof", "2dof"])
@pytest.mark.parametrize("imm, milling", [(1.0, "down"), (0.1, "down"), (0.05, "down"),
                                          (0.05, "up")])
def test_benchmark_agrees_with_the_time_domain(structure, imm, milling):
    rpm = np.random.default_rng(5).uniform(5000, 25000, 12)
    assert _agreement(structure, cut(imm, milling), rpm) >= 0.95


def test_unequal_pitch():
    even = sdm_lobes(ONE, cut(0.5, teeth=2), [9000.0, 15000.0]).critical_depth_m
    same = sdm_lobes(ONE, cut(0.5, teeth=2, pitch=(180.0, 180.0)),
                     [9000.0, 15000.0]).critical_depth_m
    assert np.allclose(same, even)
    pr = cut(0.5, teeth=2, pitch=(160.0, 200.0))
    uneven = sdm_lobes(ONE, pr, [9000.0], steps=60)
    a = uneven.critical_depth_m[0]
    below = simulate_milling(ONE, pr, 9000.0, 0.9 * a)
    assert not below.chatter
    assert below.contact_lost == 0.0     # the linear method's assumption holds here
    assert simulate_milling(ONE, pr, 9000.0, 1.1 * a).chatter


def test_the_revolution_grid_of_an_uneven_cutter_is_exact_on_an_even_one():
    """The unequal-pitch method (a grid over a revolution, every pitch and edge on a
    node, second order) on an even cutter: its multiplier over a revolution is the
    tooth-period method's squared, both converged (half and a twentieth immersion: the
    entry at 154.2 deg lies on no round grid)."""
    import dataclasses as dc

    class Uneven(Tool):
        equal_pitch = False

    for imm, rpm, depth in ((0.5, 9000.0, 1.0e-3), (0.05, 12000.0, 2.0e-3)):
        even = cut(imm)
        forced = dc.replace(even, tool=Uneven(2, pitch_deg=(180.0, 180.0)))
        assert not forced.tool.equal_pitch
        rho = spectral_radius_at(ONE, even, rpm, depth, steps=200)
        assert spectral_radius_at(ONE, forced, rpm, depth, steps=80) == pytest.approx(
            rho ** 2, rel=3e-5)


def test_uneven_lobes_converge_where_every_pitch_is_a_whole_number_of_steps():
    """160/200 deg, a twentieth immersion: the multiplier at the default steps is within
    1e-4 of 160 steps a cut's, and the error falls as the square of the step."""
    pr = cut(0.05, teeth=2, pitch=(160.0, 200.0))
    rho = [spectral_radius_at(ONE, pr, 12000.0, 2e-3, steps=k) for k in (20, 40, 160)]
    assert rho[0] == pytest.approx(rho[2], rel=1e-4)
    assert abs(rho[1] - rho[2]) < 0.4 * abs(rho[0] - rho[2])


def test_a_state_space_structure_gives_the_modal_lobes():
    import control

    a, b, c = ONE.statespace()
    ss = StateSpaceStructure.from_lti(control.ss(a, b, c, np.zeros((2, 2))))
    rpm = [8000.0, 16000.0]
    assert np.allclose(sdm_lobes(ss, cut(0.1), rpm).critical_depth_m,
                       sdm_lobes(ONE, cut(0.1), rpm).critical_depth_m)


def test_measured_frf_files_give_the_modal_zoa(tmp_path):
    """A CSV of the modal FRF and a UFF type-58 file of its accelerance (pyuff) both give
    the modal structure's zeroth-order lobes."""
    import pyuff

    f = np.linspace(300, 2000, 6000)
    g = ONE.frf(f)[:, 0, 0]
    (tmp_path / "x.csv").write_text("freq_hz,re,im\n" + "".join(
        f"{a:.10g},{b.real:.10g},{b.imag:.10g}\n" for a, b in zip(f, g, strict=True)))
    uff = pyuff.UFF(str(tmp_path / "x.uff"))
    uff.write_sets(pyuff.prepare_58(func_type=4, rsp_node=1, rsp_dir=1, ref_node=1,
                                    ref_dir=1, ordinate_spec_data_type=12,
                                    orddenom_spec_data_type=13, abscissa_spec_data_type=18,
                                    data=g * -(2 * np.pi * f) ** 2, x=f, binary=0),
                   mode="overwrite")
    rpm = np.linspace(6000, 20000, 15)
    want = zoa_lobes(ONE, cut(0.5), rpm).critical_depth_m
    for name in ("x.csv", "x.uff"):
        meas = MeasuredFRF.from_files(tmp_path / name, None)
        got = zoa_lobes(meas, cut(0.5), rpm).critical_depth_m
        assert np.allclose(got, want, rtol=2e-3), name


def test_cli_lobes_json_is_the_contract(tmp_path):
    res = CliRunner().invoke(app, ["chatter", "lobes", "--structure",
                                   str(EXAMPLES / "benchmark_1dof.toml"), "--teeth", "2",
                                   "--kt", "6e8", "--kn", "2e8", "--immersion", "0.05",
                                   "--milling", "down", "--rpm", "5000:25000:2000",
                                   "--plot", str(tmp_path / "l.png"), "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert {"rpm", "critical_depth_mm", "kind", "chatter_hz", "method",
            "min_critical_depth_mm"} <= set(out)
    assert len(out["rpm"]) == len(out["critical_depth_mm"]) == len(out["kind"]) == 11
    assert out["method"] == "sdm" and set(out["kind"]) <= {"hopf", "flip", "fold", "none"}
    assert out["min_critical_depth_mm"] == pytest.approx(min(out["critical_depth_mm"]))
    assert (tmp_path / "l.png").stat().st_size > 10_000


def test_cli_kr_alias_process_file_and_zoa():
    base = ["chatter", "lobes", "--structure", str(EXAMPLES / "benchmark_2dof.toml"),
            "--rpm", "8000:9000:1000", "--method", "zoa", "--json"]
    a = CliRunner().invoke(app, [*base, "--teeth", "2", "--kt", "767.01e6", "--kr",
                                 "168.8e6", "--kte", "27.7e3", "--kre", "26.6e3",
                                 "--immersion", "1"])
    b = CliRunner().invoke(app, [*base, "--process", str(EXAMPLES / "slot_al7075.toml")])
    assert a.exit_code == 0 and b.exit_code == 0, a.output + b.output
    assert json.loads(a.stdout)["critical_depth_mm"] == json.loads(b.stdout)["critical_depth_mm"]


def test_cli_simulate_json_is_the_contract(tmp_path):
    args = ["chatter", "simulate", "--structure", str(EXAMPLES / "benchmark_1dof.toml"),
            "--teeth", "2", "--kt", "6e8", "--kn", "2e8", "--immersion", "0.05",
            "--rpm", "12000", "--json"]
    calm = json.loads(CliRunner().invoke(app, [*args, "--depth-mm", "1.2"]).stdout)
    rough = json.loads(CliRunner().invoke(app, [*args, "--depth-mm", "3.0",
                                                "--plot", str(tmp_path / "s.png")]).output)
    assert {"chatter", "growth_per_period", "chatter_hz"} <= set(calm)
    assert calm["chatter"] is False and calm["chatter_hz"] == []
    assert rough["chatter"] is True and rough["chatter_hz"]
    assert any(abs(f - FN) < 100 for f in rough["chatter_hz"])      # near the mode
    assert (tmp_path / "s.png").exists()


@pytest.mark.parametrize("immersion, milling", [(0.5, "down"), (1.0, "down"), (0.1, "up")])
def test_zoa_lobes_never_fall_below_their_floor(immersion, milling):
    """The border at any speed is -1/(2 Re λ) at its crossing frequency, so no lobe lies
    below the floor min -1/(2 Re λ). Two equal directions make G H0's two eigenvalues
    swap places in eigvals' output from one frequency to the next; a crossing looked for
    across the swap is a false border (it put the spindle's passive lobes at 0.149 mm
    under a 0.328 mm floor)."""
    from mechacell.machining.stability import zoa_lobes
    from mechacell.structures import load_structure

    s = load_structure(EXAMPLES / "benchmark_2dof.toml")
    cut = Process(Tool(2, 0.02), Cutting(6e8, 2e8), immersion, milling, 1e-4)
    lob = zoa_lobes(s, cut, np.arange(2000.0, 25001.0, 50.0))
    floor, _ = zoa_floor(s, cut)
    assert np.nanmin(lob.critical_depth_m) >= floor * (1 - 1e-3)
    assert np.nanmin(lob.critical_depth_m) <= floor * 1.05      # and the floor is reached


def test_an_uneven_cutters_forced_lines_are_the_spindles_harmonics_not_chatter():
    """With unequal pitch the cut repeats each revolution: its forced lines sit at the
    spindle's harmonics (55 Hz here), which are not chatter; a growing line between them
    is."""
    import dataclasses as dc

    from mechacell.machining.files import default_process
    from mechacell.machining.timedomain import judge_run

    cut = default_process("spindle-demo")
    uneven = dc.replace(cut, tool=dc.replace(cut.tool, pitch_deg=(170.0, 190.0)))
    tau, steps = 1 / 110.0, 400
    dt = tau / steps
    t = dt * np.arange(600 * steps)
    forced = 1e-5 * np.sin(2 * np.pi * 55.0 * t) + 4e-6 * np.sin(2 * np.pi * 165.0 * t)
    growing = 1e-8 * np.exp(1.5 * t) * np.sin(2 * np.pi * 73.3 * t)
    out = np.column_stack([forced + growing, 0.5 * forced])
    run = judge_run(out, np.zeros_like(out), np.zeros(len(t), dtype=np.int64), -1, dt, tau,
                    steps, uneven)
    assert run.chatter
    assert run.chatter_hz and all(abs(f - 73.3) < 1.0 for f in run.chatter_hz)


def test_a_pitch_that_does_not_fit_the_teeth_is_one_plain_message():
    with pytest.raises(InputError, match=r"2 positive angles summing to 360, got "
                                         r"\[100\.0, 100\.0, 160\.0\]"):
        Tool(2, pitch_deg=(100.0, 100.0, 160.0))
    for bad in ((-10.0, 370.0), (float("nan"), 180.0), (180.0, 170.0)):
        with pytest.raises(InputError, match="summing to 360"):
            Tool(2, pitch_deg=bad)


def test_the_closed_form_eigenvalues_are_lapacks():
    """The zeroth order's 2x2 eigenvalues in closed form against numpy's LAPACK ones, on
    random complex matrices, rank-one ones (a structure flexible along one direction)
    and ones whose eigenvalues differ by 12 orders of magnitude (cancellation)."""
    from mechacell.machining.stability import eigvals_2x2

    rng = np.random.default_rng(3)
    a = rng.normal(size=(500, 2, 2)) + 1j * rng.normal(size=(500, 2, 2))
    u = rng.normal(size=(200, 2, 1)) + 1j * rng.normal(size=(200, 2, 1))
    v = rng.normal(size=(200, 1, 2))
    scale = np.diag([1.0, 1e-12])
    q = np.linalg.qr(rng.normal(size=(200, 2, 2)))[0]
    stiff = q @ scale @ np.transpose(q, (0, 2, 1))
    for m in (a, u @ v, stiff.astype(complex)):
        ours, theirs = eigvals_2x2(m), np.linalg.eigvals(m)
        for o, t, mm in zip(ours, theirs, m, strict=True):
            size = np.linalg.norm(mm)
            got, want = sorted(o, key=abs), sorted(t, key=abs)
            np.testing.assert_allclose(got[1], want[1], rtol=1e-12, atol=1e-14 * size)
            # the small one: relative to itself where LAPACK resolves it
            np.testing.assert_allclose(got[0], want[0], rtol=1e-6, atol=1e-14 * size)


def test_two_branches_are_followed_as_the_general_matching_does():
    """The two-branch shortcut (counting swaps) against the general composition of the
    permutations row by row, on eigenvalues that cross and swap."""
    from mechacell.machining import stability

    rng = np.random.default_rng(4)
    t = np.linspace(0, 1, 3000)
    lam = np.stack([np.exp(2j * np.pi * t) + 0.01 * rng.normal(size=t.size),
                    0.5 * np.exp(-4j * np.pi * t)], axis=1)
    shuffled = np.where(rng.random(t.size)[:, None] < 0.5, lam, lam[:, ::-1])
    fast = stability._follow_branches(shuffled)
    three = np.concatenate([shuffled, np.full((t.size, 1), 50.0 + 0j)], axis=1)
    slow = stability._follow_branches(three)[:, :2]            # the general loop
    np.testing.assert_array_equal(fast, slow)
    np.testing.assert_array_equal(fast, lam)
