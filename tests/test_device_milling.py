"""Milling with the spindle platform's whole sampled loop in the cut
(mechacell.machining.device_milling), checked against the linear methods where the loop
is linear, and for what its limits do where it is not."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest

from mechacell.control.graph import parallel_graphs
from mechacell.errors import InputError
from mechacell.machining.device_milling import DeviceLoop, loop_border
from mechacell.machining.files import default_process
from mechacell.machining.process import Tool
from mechacell.machining.stability import lobes, period_sampled, spectral_radius_at
from mechacell.machining.timedomain import simulate_milling
from mechacell.scenarios.spindle.campaign import SpindleCampaign
from mechacell.scenarios.spindle.chatter import spindle_milling_loop, spindle_structures
from mechacell.scenarios.spindle.controllers import pd_graph
from mechacell.sim import simulate
from mechacell.sim.plant import Plant, parallel_plants


@pytest.fixture(scope="module")
def campaign():
    return SpindleCampaign()


@pytest.fixture(scope="module")
def active_structure(campaign):
    return spindle_structures(("pd",), campaign)["active (pd)"]


def _linear(loop: DeviceLoop, unlimited: bool = False, campaign=None) -> DeviceLoop:
    """The loop with its DAC steps off (and, ``unlimited``, every range limit removed):
    a linear sampled loop, what the lobes' SampledStructure is."""
    p = loop.plant
    acts = [dc.replace(a, dac=None) for a in p.actuators]
    if not unlimited:
        return dc.replace(loop, plant=Plant(p.system, acts, p.sensors, p.monitors))
    acts = [dc.replace(a, amplifier=dc.replace(a.amplifier, v_min=-1e5, v_max=1e5))
            for a in acts]
    ax = campaign.axis_for("pd")
    wide = dc.replace(ax, voltage_min=-1e4, voltage_max=1e4)
    g = pd_graph(wide, campaign.design("pd"), campaign.dt)
    return dc.replace(loop, plant=Plant(p.system, acts, p.sensors, p.monitors),
                      controller=parallel_graphs([g, g], ["x_", "y_"]))


def test_two_axes_side_by_side_run_as_each_alone(campaign):
    ax = campaign.axis_for("pd")
    g = pd_graph(ax, campaign.design("pd"), campaign.dt)
    p = ax.plant("active", accel_noise=0.0, current_limit=True)
    n = 2000 * 4
    t = np.arange(n) / 4e4
    d1 = np.zeros((n, p.n_disturbances))
    d2 = np.zeros((n, p.n_disturbances))
    d1[:, 0] = 30 * np.sin(2 * np.pi * 200 * t)
    d2[:, 0] = 20 * np.sin(2 * np.pi * 510 * t)
    r1, r2 = simulate(p, g, 0.2, disturbances=d1), simulate(p, g, 0.2, disturbances=d2)
    both = simulate(parallel_plants([p, p], ["x_", "y_"]),
                    parallel_graphs([g, g], ["x_", "y_"]), 0.2,
                    disturbances=np.hstack([d1, d2]))
    ny = p.system.noutputs
    for part, alone in ((both.outputs[:, :ny], r1), (both.outputs[:, ny:], r2)):
        assert np.abs(part - alone.outputs).max() <= 1e-12 * np.abs(alone.outputs).max()
    assert np.array_equal(both.dac[:, 0], r1.dac[:, 0])
    assert np.array_equal(both.dac[:, 1], r2.dac[:, 0])
    assert both.output("y_x1").shape == r2.output("x1").shape
    assert len(both.events) == len(r1.events) + len(r2.events)


def test_the_linear_loop_agrees_with_the_full_discretization(active_structure, campaign):
    """Points 10 % either side of the P/PD border: the loop with a linear chain, a tiny
    feed (its forced motion far from every limit) and no edge forces chatters exactly
    where the FDM on the linear sampled structure says."""
    cut = default_process("spindle-demo")
    cut = dc.replace(cut, feed_per_tooth_m=1e-6,
                     cutting=dc.replace(cut.cutting, kte=0.0, kre=0.0))
    loop = _linear(spindle_milling_loop(campaign, "active", "pd", hysteresis=False, creep=False,
                                        current_limit=False, accel_noise=0.0))
    agree = 0
    speeds = np.linspace(2400, 5800, 5)
    for rpm in speeds:
        r = active_structure.snap_rpm(rpm, cut.tool.teeth)
        border = lobes(active_structure, cut, [r], "sdm").critical_depth_m[0]
        for factor in (0.9, 1.1):
            run = loop.simulate(cut, r, factor * border)
            agree += run.chatter == (factor > 1)
            assert run.events == [] or factor > 1
    assert agree == 2 * len(speeds)


def test_without_its_limits_the_loop_is_the_linear_structure_at_a_real_feed(
        campaign, active_structure):
    """At the demo feed the forced motion is tens of micrometres: with the ranges
    removed, the loop's motion is the linear sampled structure's (same cut, same
    verdict), so what the limits change is theirs, not the loop's."""
    cut = default_process("spindle-demo")
    loop = _linear(spindle_milling_loop(campaign, "active", "pd", hysteresis=False, creep=False,
                                        current_limit=False, accel_noise=0.0),
                   unlimited=True, campaign=campaign)
    for depth in (0.5e-3, 0.8e-3):
        a = simulate_milling(active_structure, cut, 3300, depth)
        b = loop.simulate(cut, 3300, depth)
        assert a.chatter == b.chatter
        amp_a, amp_b = np.abs(a.displacement).max(), np.abs(b.displacement).max()
        assert abs(amp_b - amp_a) <= 0.03 * amp_a


def test_an_uneven_cutter_on_the_spindle_leaves_the_chip_where_the_lobes_assume_it_stays(
        campaign):
    """Why the linear time domain and the lobes part on an uneven cutter here: between
    uneven passes the forced vibration (tens of µm against a 0.1 mm feed) differs, so the
    teeth leave the thin chip near the exit on a few per cent of their cut at half the
    border already. The even cutter's passes repeat, and its teeth never leave it."""
    cut = default_process("spindle-demo")
    uneven = dc.replace(cut, tool=dc.replace(cut.tool, pitch_deg=(160.0, 200.0)))
    passive = spindle_structures((), campaign)["passive"]
    for process, lost in ((cut, False), (uneven, True)):
        border = lobes(passive, process, [3300.0], "sdm").critical_depth_m[0]
        run = simulate_milling(passive, process, 3300, 0.5 * border, periods=600)
        assert not run.chatter
        assert (run.contact_lost > 0.01) == lost and run.thrown_out == 0.0
        assert run.as_dict()["contact_lost_share"] == run.contact_lost


def test_an_unequal_pitch_cutter_in_the_loop_cuts_as_on_the_linear_structure(campaign):
    """With the pitch 170/190 deg, each tooth meets the surface its predecessor left: the
    passive loop (its chain linear, held at mid-stroke) gives the linear time domain's
    verdict and motion on the same structure, on both sides of the SDM's border, with
    the cutting steps made fine enough for the teeth's angles."""
    cut = default_process("spindle-demo")
    uneven = dc.replace(cut, tool=dc.replace(cut.tool, pitch_deg=(170.0, 190.0)))
    passive = spindle_structures((), campaign)["passive"]
    loop = _linear(spindle_milling_loop(campaign, "passive", hysteresis=False, creep=False,
                                        accel_noise=0.0))
    border = lobes(passive, uneven, [3300.0], "sdm").critical_depth_m[0]
    assert border != lobes(passive, cut, [3300.0], "sdm").critical_depth_m[0]
    for factor in (0.5, 1.2):
        a = simulate_milling(passive, uneven, 3300, factor * border)
        b = loop.simulate(uneven, 3300, factor * border)
        assert a.chatter == b.chatter == (factor > 1)
        assert b.steps_per_tooth >= 360
        amp_a, amp_b = np.abs(a.displacement).max(), np.abs(b.displacement).max()
        assert abs(amp_b - amp_a) <= 0.03 * amp_a
        # the forced lines of an uneven cutter are the spindle's harmonics: not chatter
        spindle_hz = 1.0 / (uneven.tool.teeth * b.tooth_period_s)
        for f in a.chatter_hz + b.chatter_hz:
            assert abs(f / spindle_hz - round(f / spindle_hz)) * spindle_hz > 1.0


def test_a_sampled_loops_revolution_is_its_tooth_period_squared(active_structure):
    """The unequal-pitch period of a sampled loop (a revolution, one delay per tooth) on
    an even cutter: its multiplier is the tooth period's squared."""
    class Uneven(Tool):
        equal_pitch = False

    cut = default_process("spindle-demo")
    forced = dc.replace(cut, tool=Uneven(2, cut.tool.diameter_m, pitch_deg=(180.0, 180.0)))
    r = active_structure.snap_rpm(3300, 2)
    for depth in (0.3e-3, 0.6e-3):
        rho = spectral_radius_at(active_structure, cut, r, depth)
        assert spectral_radius_at(active_structure, forced, r, depth) == pytest.approx(
            rho ** 2, rel=1e-8)
    # a pitch narrower than a sub-step still gets a delay of two or more
    narrow = dc.replace(cut, tool=dc.replace(cut.tool, pitch_deg=(0.5, 359.5)))
    mats = period_sampled(active_structure, narrow, r, 20, 20.0, 70.0)
    assert mats[8].min() >= 2 and mats[8].sum() == mats[0].shape[0]


def test_a_silent_controller_gives_the_passive_structures_uneven_lobes(campaign,
                                                                      active_structure):
    """The sampled loop with its controller's output zeroed is the passive device: its
    unequal-pitch lobes (the teeth on sub-steps, forcing linear) are those of the
    continuous revolution grid (every edge and pitch on a node, second order) within
    0.3 %."""
    passive = spindle_structures((), campaign)["passive"]
    ak, bk, ck, dk = active_structure.ctrl
    silent = dc.replace(active_structure, ctrl=(ak, bk, 0 * ck, 0 * dk))
    cut = default_process("spindle-demo")
    uneven = dc.replace(cut, tool=dc.replace(cut.tool, pitch_deg=(170.0, 190.0)))
    rpm = [silent.snap_rpm(r, 2) for r in (2400.0, 3300.0, 5200.0)]
    a = lobes(silent, uneven, rpm, "sdm", rtol=1e-4).critical_depth_m
    b = lobes(passive, uneven, rpm, "sdm", rtol=1e-4).critical_depth_m
    assert np.allclose(a, b, rtol=3e-3)


@pytest.mark.slow
def test_an_unequal_pitch_cutter_on_the_active_loop_agrees_with_the_time_domain(
        active_structure, campaign):
    """170/190 deg on the P/PD loop, 10 % either side of the full discretization's
    border where it is a Hopf one: the linear sampled time domain and the whole loop
    (its chain linear, no noise) agree. The teeth's angles rounded to the controller's
    sub-steps move ρ at the border by under 1e-3 against a grid 7-14 times finer. Where the
    border is a fold of the revolution (3300 rpm: the multiplier near +1, so the
    revolution-periodic forced motion of the uneven teeth swells), the teeth leave the
    chip more and more below the border, and the time domain's nonlinearity, which
    the linear method leaves out, decides."""
    cut = default_process("spindle-demo")
    cut = dc.replace(cut, feed_per_tooth_m=1e-6,
                     cutting=dc.replace(cut.cutting, kte=0.0, kre=0.0))
    uneven = dc.replace(cut, tool=dc.replace(cut.tool, pitch_deg=(170.0, 190.0)))
    loop = _linear(spindle_milling_loop(campaign, "active", "pd", hysteresis=False, creep=False,
                                        current_limit=False, accel_noise=0.0))
    lob = lobes(active_structure, uneven, [2400.0, 3300.0, 4400.0, 5200.0], "sdm")
    even = lobes(active_structure, cut, lob.rpm, "sdm")
    assert not np.allclose(lob.critical_depth_m, even.critical_depth_m, rtol=1e-3)
    assert lob.kind == ["hopf", "fold", "hopf", "hopf"]
    for r, a, kind in zip(lob.rpm, lob.critical_depth_m, lob.kind, strict=True):
        fine = spectral_radius_at(active_structure, uneven, r, a, steps=400)
        assert abs(fine - 1.0) < 1e-3
        if kind == "fold":
            lost = [simulate_milling(active_structure, uneven, r, f * a).contact_lost
                    for f in (0.3, 0.9)]
            assert lost[1] > 4 * lost[0] > 0
            continue
        for factor in (0.9, 1.1):
            alone = simulate_milling(active_structure, uneven, r, factor * a, periods=600)
            whole = loop.simulate(uneven, r, factor * a, periods=600)
            assert alone.chatter == whole.chatter == (factor > 1)


def test_the_loop_starts_at_rest_and_its_noise_is_not_chatter(campaign):
    cut = default_process("spindle-demo")
    loop = spindle_milling_loop(campaign, "active", "pd")          # noise, DAC, hysteresis, creep
    idle = loop.simulate(cut, 3300, 0.0)
    assert not idle.chatter and idle.events == []
    # before the kick that starts any chatter (at a fifth of the run): the noise's
    # tens of nanometres, no start-up step
    assert np.abs(idle.displacement[:len(idle.displacement) // 5]).max() < 1e-7
    light = loop.simulate(cut, 3300, 0.05e-3)
    assert not light.chatter and light.events == []


def test_the_limits_are_reported_and_the_border_found(campaign):
    """The whole chain at the demo process, 3300 rpm: the passive device's border is the
    linear one (the process's own nonlinearity aside); the active one's controller
    saturates on the forced motion well below its linear border, and the search says so."""
    cut = default_process("spindle-demo")
    structures = spindle_structures(("pd",), campaign)
    passive = loop_border(spindle_milling_loop(campaign, "passive"), cut, 3300, 1e-3)
    linear = lobes(structures["passive"], cut, [passive.rpm], "sdm").critical_depth_m[0]
    assert passive.first_limit == "" and np.isinf(passive.first_limit_depth_m)
    assert abs(passive.critical_depth_m - linear) <= 0.05 * linear
    active = loop_border(spindle_milling_loop(campaign, "active", "pd"), cut, 3300, 1.5e-3)
    linear_active = lobes(structures["active (pd)"], cut, [active.rpm],
                          "sdm").critical_depth_m[0]
    assert "controller_saturation" in active.first_limit
    assert active.first_limit_depth_m < 0.6 * linear_active
    assert np.isfinite(active.critical_depth_m)
    d = active.as_dict()
    assert d["first_limit_depth_mm"] == pytest.approx(active.first_limit_depth_m * 1e3)
    assert any(t["chatter"] for t in d["tried"]) and any(t["limits"] for t in d["tried"])


def test_bad_loops_and_cuts_are_refused(campaign):
    cut = default_process("spindle-demo")
    loop = spindle_milling_loop(campaign, "passive")
    with pytest.raises(InputError, match="force_inputs"):
        DeviceLoop.at(loop.plant, loop.controller, (0, 9), (0, 8))
    with pytest.raises(InputError, match="tool_outputs"):
        DeviceLoop.at(loop.plant, loop.controller, (0, 2), (0, 99))
    with pytest.raises(InputError, match="force map"):
        dc.replace(loop, force_map=np.ones((3, 2))).simulate(cut, 3000, 1e-4)
    with pytest.raises(InputError, match="references"):
        dc.replace(loop, references=(1.0,)).simulate(cut, 3000, 1e-4)
    with pytest.raises(InputError, match="lead-in"):
        loop.simulate(cut, 3000, 1e-4, lead_in_s=float("nan"))
    with pytest.raises(InputError, match="depth"):
        loop.simulate(cut, 3000, -1e-4)
    with pytest.raises(InputError, match="configuration"):
        spindle_milling_loop(campaign, "floating")
    with pytest.raises(InputError, match="controller"):
        spindle_milling_loop(campaign, "active", "lqr")


@pytest.mark.slow
def test_cli_simulate_and_compare_with_the_whole_loop(tmp_path):
    import json

    from typer.testing import CliRunner

    from mechacell.cli.main import app

    proc = ["--teeth", "2", "--material", "al7075-t6", "--immersion", "0.5"]
    res = CliRunner().invoke(app, ["chatter", "simulate", "--device", "spindle", *proc,
                                   "--rpm", "3300", "--depth-mm", "0.3", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert {"chatter", "growth_per_period", "chatter_hz", "limit_events"} <= set(out)
    assert out["rpm"] == pytest.approx(3296.7, abs=0.1) and out["rpm_asked"] == 3300
    assert any(e["kind"] == "controller_saturation" for e in out["limit_events"])
    res = CliRunner().invoke(app, ["chatter", "compare", "--rpm", "3000:3600:300",
                                   "--method", "zoa", "--limits", "--json"])
    assert res.exit_code == 0, res.output
    loop = json.loads(res.stdout)["loop"]
    assert set(loop) == {"passive", "active"}
    assert {"critical_depth_mm", "first_limit_depth_mm", "first_limit",
            "linear_depth_mm", "tried"} <= set(loop["active"])
    res = CliRunner().invoke(app, ["chatter", "simulate", "--device", "spindle",
                                   "--controller", "ara", "--tuned-hz", "200", *proc,
                                   "--rpm", "3000", "--depth-mm", "0.05", "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["controller"] == "ara"
    res = CliRunner().invoke(app, ["chatter", "simulate", "--device", "awh", *proc,
                                   "--rpm", "6000", "--depth-mm", "2", "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["limit_events"] == []
    for args, msg in ((["--device", "robot"], "spindle or awh"),
                      (["--device", "awh", "--configuration", "absent"], "configuration"),
                      (["--device", "spindle", "--configuration", "floating"],
                       "configuration"),
                      ([], "give --structure")):
        bad = CliRunner().invoke(app, ["chatter", "simulate", *args, *proc, "--rpm", "3300",
                                       "--depth-mm", "0.3"])
        assert bad.exit_code == 2 and msg in bad.output, bad.output


@pytest.fixture(scope="module")
def awh_campaign():
    from mechacell.scenarios.awh.campaign import AWHCampaign

    return AWHCampaign()


def test_the_workpiece_holder_side_is_the_holders_own_response(awh_campaign):
    """The passive structure's y-y compliance at the platform's centre and off it is the
    holder's z response at that point to a unit z force there (its own force model),
    and the feed direction is rigid."""
    from mechacell.scenarios.awh.chatter import awh_structures, tool_point_maps

    awh = awh_campaign.awh
    freqs = np.array([200.0, 1000.0, 1900.0, 4000.0])
    for point in ((0.0, 0.0), (0.02, -0.01)):
        s = awh_structures(awh_campaign, point)["passive"]
        lines, row = tool_point_maps(awh, point)
        oracle = awh.force_response(freqs, lines)[:, 3:6] @ row
        g = s.frf(freqs)
        assert np.allclose(g[:, 1, 1], oracle, rtol=1e-9, atol=0)
        assert np.all(g[:, 0, :] == 0) and np.all(g[:, :, 0] == 0)
    with pytest.raises(InputError, match="radius"):
        awh_structures(awh_campaign, (1.0, 0.0))


def test_the_workpiece_holder_is_far_from_chatter_and_holds_its_set_point(awh_campaign):
    """The holder is a thousand times stiffer than the spindle primary: the zeroth-order
    floor of both its configurations lies metres deep for the demo cut. Its whole loop
    runs the campaign's protocol before the cut (tracking to mid-stroke, the rejection
    set) and cuts 10 mm deep without chatter; the held holder meets no limit, the
    active one only its amplifiers' current limit (the command's steps at the
    tooth-passing harmonics pass R0 x I_peak for a few per cent of the time)."""
    from mechacell.machining.stability import zoa_floor
    from mechacell.scenarios.awh.chatter import awh_milling_loop, awh_structures

    cut = default_process("spindle-demo")
    for name, s in awh_structures(awh_campaign).items():
        assert zoa_floor(s, cut)[0] > 0.5, name
    mid = awh_campaign.spec.protocol.mid_stroke_um * 1e-6
    for conf in ("passive", "active"):
        run = awh_milling_loop(awh_campaign, conf).simulate(cut, 6000, 10e-3)
        assert not run.chatter
        if conf == "passive":
            assert run.events == []
        else:
            assert {e.kind for e in run.events} == {"amplifier_current_limit"}
            assert max(e.fraction for e in run.events) < 0.1
        z = run.samples.output("z")
        assert abs(np.mean(z) - mid) < (0.01 if conf == "active" else 0.1) * mid
    with pytest.raises(InputError, match="configuration"):
        awh_milling_loop(awh_campaign, "absent")


@pytest.mark.slow
def test_the_holder_on_a_soft_table_agrees_with_the_time_domain(tmp_path):
    """On a soft table (60 kg at 180 Hz, 25 kg at 520 Hz) the holder's borders lie tens of
    millimetres deep, not the metres of the thesis's rigid base: five speeds 10 % either
    side of the full discretization's border, passive and active, agree with the time
    domain on the same structure. The cut is the linear method's (a 1 µm feed, no edge
    forces): at the demo feed, 50 mm deep, the table's forced motion throws the teeth out
    of the chip on 7 % of their cut, and the passive verdicts part at 3000 and 7500 rpm."""
    from mechacell.scenarios.awh.campaign import AWHCampaign
    from mechacell.scenarios.awh.chatter import awh_structures
    from mechacell.structures import load_structure

    table = tmp_path / "table.toml"
    table.write_text('name = "soft table"\n'
                     '[[mode]]\ndirection = "x"\nfreq_hz = 180.0\ndamping = 0.04\n'
                     'mass_kg = 60.0\n'
                     '[[mode]]\ndirection = "x"\nfreq_hz = 520.0\ndamping = 0.03\n'
                     'mass_kg = 25.0\n')
    structures = awh_structures(AWHCampaign.on_base(load_structure(table)))
    cut = default_process("spindle-demo")
    cut = dc.replace(cut, feed_per_tooth_m=1e-6,
                     cutting=dc.replace(cut.cutting, kte=0.0, kre=0.0))
    agree = []
    for name in ("passive", "active"):
        s = structures[name]
        lob = lobes(s, cut, [3000.0, 4500.0, 6000.0, 7500.0, 9000.0], "sdm", max_depth_m=0.5)
        assert np.all((lob.critical_depth_m > 0.02) & (lob.critical_depth_m < 0.2)), name
        agree += [simulate_milling(s, cut, r, f * a).chatter == (f > 1)
                  for r, a in zip(lob.rpm, lob.critical_depth_m, strict=True)
                  for f in (0.9, 1.1)]
    assert len(agree) == 20 and np.mean(agree) >= 0.95


@pytest.mark.slow
def test_cli_compare_on_the_workpiece_holder():
    import json

    from typer.testing import CliRunner

    from mechacell.cli.main import app

    res = CliRunner().invoke(app, ["chatter", "compare", "--device", "awh", "--rpm",
                                   "3000:9000:3000", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert set(out["configurations"]) == {"passive", "active"}
    assert out["gain"] == {"active": None} and out["method"] == "zoa"
    assert all(c["zoa_floor_mm"] > 500 for c in out["configurations"].values())
    res = CliRunner().invoke(app, ["chatter", "compare", "--device", "awh", "--rpm",
                                   "3000:6000:3000", "--limits"])
    assert res.exit_code == 0 and "whole loop" in res.output, res.output
    res = CliRunner().invoke(app, ["chatter", "compare", "--device", "awh", "--rpm",
                                   "3000:6000:3000", "--limits", "--json"])
    active = json.loads(res.stdout)["loop"]["active"]
    # no border below the 50 mm searched; the amplifiers' current limit well before it
    # (the whole loop is free of it at 3 mm, current-limited from 4 mm at 6000 rpm)
    assert active["linear_depth_mm"] is None and active["critical_depth_mm"] is None
    assert 2.0 < active["first_limit_depth_mm"] < 10.0
    assert "current" in active["first_limit"]
    res = CliRunner().invoke(app, ["chatter", "compare", "--rpm", "3000:3600:300",
                                   "--method", "zoa", "--computation-delay", "--json"])
    assert res.exit_code == 0 and json.loads(res.stdout)["computation_delay"] is True
    bad = CliRunner().invoke(app, ["chatter", "compare", "--device", "awh",
                                   "--computation-delay"])
    assert bad.exit_code == 2
    assert "--computation-delay is for --device spindle" in " ".join(bad.output.split())
    bad = CliRunner().invoke(app, ["chatter", "compare", "--device", "awh", "--structure",
                                   "no-such-base.toml"])
    assert bad.exit_code == 2 and "no-such-base.toml" in bad.output


def test_the_active_resonator_in_the_cut(campaign):
    """The resonator's linear form is its graph (a FIR shift register whose impulse
    response is the weights, over Tem to the stack volts), and it does what the thesis
    built it for: at the tuned frequency it contains the primary's motion under a force
    (measured 81 % against the passive device at 200 Hz); its whole loop cuts."""
    import control

    from mechacell.control.blocks import FIR
    from mechacell.scenarios.spindle.chatter import ara_loop
    from mechacell.scenarios.spindle.controllers import ara_controller

    def pulse_response(sys, n):
        u = np.zeros(n)
        u[0] = 1.0
        return np.squeeze(control.forced_response(sys, T=np.arange(n) * sys.dt, U=u).outputs)

    w = np.array([0.5, -1.0, 2.0, 0.25])
    assert np.allclose(pulse_response(FIR(w).statespace(1e-4), 6), np.r_[w, 0, 0])
    k, measured, analog = ara_loop(campaign, 200.0)
    graph, _ = ara_controller(campaign.axis_for("ara"), 200.0, campaign.dt)
    meas = np.zeros((40, 2))
    meas[0, 0] = 1.0
    dac, _ = graph.compile().run(meas)
    volts = (dac[:, 0] - dac[-1, 0]) * campaign.axis.amplifier.gain
    assert measured == ("aa",) and analog < 0
    assert np.allclose(volts, pulse_response(k, 40), atol=1e-12 * np.abs(volts).max())
    s = spindle_structures(("ara",), campaign, tuned_hz=200.0)
    f = np.array([200.0])
    g_ara = abs(s["active (ara)"].frf(f)[0, 0, 0])
    g_passive = abs(s["passive"].frf(f)[0, 0, 0])
    assert g_ara < 0.3 * g_passive
    run = spindle_milling_loop(campaign, "active", "ara", tuned_hz=200.0).simulate(
        default_process("spindle-demo"), 3000, 0.05e-3)
    assert not run.chatter
    with pytest.raises(InputError, match="tuned_hz"):
        spindle_structures(("ara",), campaign, tuned_hz=-5.0)


def test_the_noise_budget_is_the_simulated_loops_with_and_without_the_current_limit(
        campaign):
    """Issue 21's noise chain, traced: with the tool away (depth 0) and the stacks
    linear, the command's sample-to-sample steps in the simulated P/PD loop have the
    standard deviation the budget's linear estimate gives (its 4 sigma over 4), from the
    accelerometers' noise alone. The current limit (R0 in the stage, the chain's load
    deciding when it acts) changes nothing while it does not act: the same run to the
    bit, and no limit event. The benches' lumped load (the stage following the
    amplifier's output into the loaded capacitance) lags where the loop crosses over:
    there the loop oscillates at idle, current-limited a third of the time and more,
    without any noise; that is why the device's runs do not use it."""
    from mechacell.scenarios.spindle.machine import NOISE_PEAK_SIGMAS, noise_step_v

    cut = default_process("spindle-demo")
    gain = campaign.axis.amplifier.gain
    sigma = noise_step_v(campaign, "pd") / NOISE_PEAK_SIGMAS

    def run(current_limit, noise, lumped=False):
        loop = spindle_milling_loop(campaign, "active", "pd", hysteresis=False,
                                    creep=False, current_limit=current_limit,
                                    accel_noise=noise)
        if lumped:
            p = campaign.axis_for("pd").plant("active", hysteresis=False, creep=False,
                                              current_limit=True, lumped_load=True,
                                              accel_noise=noise)
            loop = dc.replace(loop, plant=parallel_plants([p, p], ["x_", "y_"]))
        return loop.simulate(cut, 3300, 0.0)

    def steps(r):
        limited = [e.fraction for e in r.events if e.kind == "amplifier_current_limit"]
        return np.std(np.diff(r.samples.dac[:, 0]) * gain), max(limited, default=0.0)

    ideal, limited = run(False, None), run(True, None)
    assert np.array_equal(ideal.samples.dac, limited.samples.dac)
    assert not limited.events
    s, _ = steps(ideal)
    assert abs(s - sigma) <= 0.1 * sigma
    quiet, _ = steps(run(True, 0.0))
    assert quiet < 0.2 * sigma                          # the DAC's steps alone
    cycle, fraction = steps(run(True, 0.0, lumped=True))
    assert cycle > 3 * sigma and fraction > 0.3


@pytest.mark.slow
def test_the_resonators_lobes_agree_with_the_time_domain(campaign):
    """Ten points 10 % either side of the resonator's border (tuned to the primary's
    mode, the compare default): the full discretization and the time domain on the same
    sampled loop agree. 600 tooth periods: at 5455 rpm, 10 % inside, the cut decays by
    only 0.995 a period, and 300 periods leave it above the limit-cycle sign's floor."""
    s = spindle_structures(("ara",), campaign)["active (ara)"]
    cut = default_process("spindle-demo")
    lob = lobes(s, cut, [1800.0, 2600.0, 3500.0, 4400.0, 5500.0], "sdm")
    verdicts = [simulate_milling(s, cut, r, f * a, periods=600).chatter == (f > 1)
                for r, a in zip(lob.rpm, lob.critical_depth_m, strict=True)
                for f in (0.9, 1.1)]
    assert np.mean(verdicts) >= 0.95


def test_a_computation_delay_enters_the_lobes_as_the_simulator_runs_it(campaign):
    """The command applied one sample late: the lobes' sampled structure with a command
    register (SampledStructure.with_delay) and the whole loop's DAC held one extra
    sample (the simulator's delay) agree 10 % either side of the delayed border."""
    cut = default_process("spindle-demo")
    cut = dc.replace(cut, feed_per_tooth_m=1e-6,
                     cutting=dc.replace(cut.cutting, kte=0.0, kre=0.0))
    s = spindle_structures(("pd",), campaign, delay=True)["active (pd)"]
    assert s.name.endswith("1 sample late") and s.sizes[1] == 14
    loop = _linear(spindle_milling_loop(campaign, "active", "pd", hysteresis=False,
                                        creep=False, accel_noise=0.0, delay=True))
    for rpm in (2400.0, 4400.0):
        r = s.snap_rpm(rpm, cut.tool.teeth)
        border = lobes(s, cut, [r], "sdm").critical_depth_m[0]
        for factor in (0.9, 1.1):
            assert loop.simulate(cut, r, factor * border).chatter == (factor > 1)
    with pytest.raises(InputError, match="whole number"):
        s.with_delay(-1)
