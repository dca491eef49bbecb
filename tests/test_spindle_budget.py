"""The spindle platform's budget against a disturbance, checked against closed forms and
against the campaign's simulation."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mechacell.devices.spindle import SpindleAxis
from mechacell.errors import InputError
from mechacell.machining import Cutting, Process, Tool
from mechacell.machining.process import static_force_harmonics
from mechacell.scenarios.spindle.budget import budget


def test_full_cancellation_moves_the_mass_by_force_over_its_inertia():
    """With the primary held still (containment 1) the only force the device can put on
    it is the moving mass's inertia: |e| = F / (Ma ω²), whatever the stack; and the stack
    voltage is the quasi-static |ka − Ma ω² + iω ca| |e| / Tem below the R0-C corner."""
    ax = SpindleAxis.from_file()
    for f in (80.0, 200.0, 300.0):
        w = 2 * np.pi * f
        line = budget(ax, [(f, 10.0)], 1.0).lines[0]
        assert line.elongation_m == pytest.approx(10.0 / (ax.absorber_mass * w * w),
                                                  rel=1e-6)
        z = abs(ax.ka - ax.absorber_mass * w * w
                + 1j * w * (ax.ca + ax.ca_electrical))
        assert line.voltage_v == pytest.approx(z * line.elongation_m / ax.tem, rel=0.01)


def test_held_command_steps_are_budgeted_against_r0_times_the_current():
    """A sine of amplitude V held at dt steps by at most 2 V sin(ω dt / 2) from one
    sample to the next; the amplifier's current limit cuts in beyond R0 × I_peak."""
    ax = SpindleAxis.from_file()
    b = budget(ax, [(500.0, 5.0)], 0.5, 1e-4)
    line = b.lines[0]
    assert line.step_v == pytest.approx(2 * line.voltage_v * np.sin(np.pi * 500.0 * 1e-4))
    assert b.limits["current_step"] == pytest.approx(ax.r0 * ax.amplifier.peak_current)
    noisy = budget(ax, [(500.0, 5.0)], 0.5, 1e-4, noise_step_v=0.1)
    assert noisy.usage["current_step"] == pytest.approx(
        (line.step_v + 0.1) / b.limits["current_step"])
    assert "current_step" not in budget(ax, [(500.0, 5.0)], 0.5).usage


def test_usage_adds_harmonics_and_flags_a_force_beyond_the_stack():
    ax = SpindleAxis.from_file()
    one = budget(ax, [(200.0, 5.0)], 0.5)
    two = budget(ax, [(200.0, 5.0), (200.0, 5.0)], 0.5)
    for k in one.usage:
        assert two.usage[k] == pytest.approx(2 * one.usage[k])
    huge = budget(ax, [(200.0, 4000.0)], 0.5)
    assert "force" in huge.exceeded and huge.as_dict()["usage_pct"]["force"] > 100
    with pytest.raises(InputError, match="containment"):
        budget(ax, [(200.0, 5.0)], 0.0)
    with pytest.raises(InputError, match="frequency > 0"):
        budget(ax, [(float("nan"), 5.0)], 0.5)


def test_static_force_of_a_slot_has_the_closed_form_mean():
    """Slotting with equal pitch and no edge force: the mean force over a revolution is
    (−N a fz Kr / 4, N a fz Kt / 4), from ∫ sin²φ over the half turn in the cut."""
    cut = Process(Tool(4, 0.02), Cutting(8e8, 3e8), immersion=1.0, feed_per_tooth_m=1e-4)
    mean, comps = static_force_harmonics(cut, 6000.0, 2e-3, harmonics=3)
    n, a, fz = 4, 2e-3, 1e-4
    assert mean[0] == pytest.approx(-n * a * fz * 3e8 / 4, rel=1e-3)
    assert mean[1] == pytest.approx(n * a * fz * 8e8 / 4, rel=1e-3)
    assert [c[0] for c in comps] == [400.0, 800.0, 1200.0]


@pytest.mark.slow
def test_the_budget_predicts_the_simulations_limit_events():
    """The campaign's P/PD test 1 on the prototype: budgeted at the containment the
    simulation reaches, every limit is below 100 % and the simulation logs no limit
    event. Twelve times the force: the budget puts the voltage beyond its range, and the
    simulation's controller saturates at the range (the campaign models no current
    limit, §4.2: the current the budget flags is not simulated)."""
    from mechacell.scenarios.spindle.campaign import SpindleCampaign
    from mechacell.sim import simulate

    camp = SpindleCampaign()
    res = camp.run("pd", 1)
    setup = camp.active_setup("pd", 1)
    kappa = float(res.containment()[0]) / 100
    b = budget(camp.axis, setup.components, kappa)
    assert not b.exceeded and not res.events
    big = [(f, 12 * a) for f, a in setup.components]
    assert "voltage" in budget(camp.axis, big, 0.7).exceeded
    run = simulate(setup.plant, setup.graph, camp.spec.protocol.duration_s,
                   disturbances=camp.disturbance(big), fs=camp.spec.fs_hz)
    assert any(e.kind == "controller_saturation" for e in run.events)


def test_cli_budget(tmp_path):
    from typer.testing import CliRunner

    from mechacell.cli.main import app

    r = CliRunner().invoke(app, ["spindle", "budget", "--rpm", "6000", "--depth-mm", "1",
                                 "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert [x["freq_hz"] for x in out["lines"]][:2] == [200.0, 400.0]
    assert set(out["usage_pct"]) == {"stroke", "voltage", "current", "current_step", "force",
                                     "tension"}
    # the SVR150/3 has no continuous rating beside its peak: no current_rms line
    assert "current" in out["exceeded"]        # the SVR150/3's 60 mA at 200 Hz
    bad = CliRunner().invoke(app, ["spindle", "budget", "--rpm", "6000", "--depth-mm", "1",
                                   "--containment", "150"])
    assert bad.exit_code == 2


@pytest.mark.parametrize("actuator, kf_n_per_um", [("pst150-10-40-vs15", 25.72),
                                                    ("sa050536", 2.8), ("sa050536", 14.0)])
def test_the_tension_limit_is_where_the_simulated_stack_goes_into_tension(actuator,
                                                                          kf_n_per_um):
    """The stack sits at its bias under its own preload (400 N in the PST 150's casing,
    none for a bare SA stack) plus the flexures' push back, ``Tem v_mid kf/(kp + kf)``
    (360 N on the thesis's device); a sine on the bias goes into tension, in the
    simulation's monitor, when its stack-force amplitude passes that, and not at 90 % of
    it: the budget's tension limit. Open loop (the command is the reference), linear
    stack, below the absorber's resonance."""
    import dataclasses as dc

    from mechacell.control import ControllerGraph
    from mechacell.devices.spindle.model import response
    from mechacell.piezo.catalog import load_amplifier
    from mechacell.scenarios.spindle.sizing import candidate_axis
    from mechacell.sim import simulate

    base = SpindleAxis.from_file()
    if actuator == "pst150-10-40-vs15":          # the thesis's device, its stroke reading
        ax = dc.replace(base, amplifier=load_amplifier("pd200"))
    else:
        ax = candidate_axis(base, actuator, "pd200", 1.109, kf_n_per_um * 1e6)
    prestress = ax.actuator.prestress or 0.0
    limit = budget(ax, [(300.0, 1.0)], 0.5).limits["tension"]
    bias = ax.tem * ax.mid_voltage * ax.flexure_stiffness / ax.ka
    assert limit == pytest.approx(prestress + bias, rel=1e-12)
    if actuator.startswith("pst"):
        assert bias == pytest.approx(360.06, abs=0.05)
    # near the absorber's resonance the stack's force is many newtons per volt, so that
    # a sine within the voltage range reaches the limit
    f, fs = 0.95 * np.sqrt(ax.ka / ax.absorber_mass) / (2 * np.pi), 20_000.0
    g_fv = abs(response(ax.statespace("active"), [f], "f_pea", "v")[0])
    assert 1.1 * limit / g_fv < 0.5 * (ax.voltage_max - ax.voltage_min)
    plant = ax.plant("active", hysteresis=False, creep=False, accel_noise=0.0)
    graph = ControllerGraph(2, 1, 1 / fs)
    graph.set_outputs([graph.reference(0)])
    t = np.arange(int(0.2 * fs)) / fs
    gain = ax.amplifier.gain
    for share, tension in ((0.9, False), (1.1, True)):
        amp_v = share * limit / g_fv
        refs = (ax.mid_voltage + amp_v * np.sin(2 * np.pi * f * t) * (t > 0.05)) / gain
        run = simulate(plant, graph, 0.2, references=refs[:, None], fs=fs)
        hit = any(e.channel == "pea_tension" for e in run.events_between(0.1, 0.2))
        assert hit == tension, (share, run.events)
