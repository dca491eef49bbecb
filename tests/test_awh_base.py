"""The workpiece holder on a flexible base: the model's limits and closed forms, the
sensing choice, and the budget against the campaign's nonlinear simulation."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mechacell.devices.awh import AWH
from mechacell.errors import InputError
from mechacell.structures import ModalStructure, Mode


def _base(*modes, direction=(1.0, 0.0)):
    return ModalStructure(tuple(Mode(direction, f, z, m) for f, z, m in modes), "base")


def _dc(sys):
    a, b, c, d = (np.asarray(x) for x in (sys.A, sys.B, sys.C, sys.D))
    return d - c @ np.linalg.solve(a, b)


def test_a_rigid_base_gives_back_the_thesis_model():
    """A base a million times heavier and stiffer than the holder leaves every response
    of the thesis's model as it was."""
    import control

    awh = AWH.from_file()
    on = awh.on_base(_base((1e5, 0.05, 1e7)), "x")
    w = 2 * np.pi * np.geomspace(10, 20_000, 40)
    ref = control.frequency_response(awh.statespace(), w).complex
    got = control.frequency_response(on.statespace(), w).complex
    assert ref.shape == got.shape          # same inputs and outputs
    # per output, over every input (line A's force has no moment about y: that pair
    # is rounding noise in both models)
    scale = np.max(np.abs(ref), axis=(1, 2), keepdims=True)
    assert np.max(np.abs(got - ref) / scale) < 1e-4


def test_static_closed_forms_on_a_base():
    """A z force F at the centre, stacks shorted (no charge dynamics): each line carries
    F/3, the gap closes by F/(3k), and the platform moves by that plus the base's
    F/k_b per mode; a voltage on all stacks lifts the platform by the free stroke and
    leaves the base where it was (no outside force)."""
    awh = AWH.from_file()
    kb = [(180.0, 0.04, 60.0), (520.0, 0.03, 25.0)]
    on = awh.on_base(_base(*kb), "x")
    dc = _dc(on.statespace(electrical=False))
    f = np.full(3, 1.0 / 3.0)                      # line forces of a unit z force
    k = awh.k_actuator
    gap, z = dc[:3, 3:] @ f, dc[3, 3:] @ f
    k_base = sum(m * (2 * np.pi * fr) ** 2 for fr, _, m in kb)
    assert np.allclose(gap, 1 / (3 * k), rtol=1e-9)
    # the modes are in series: each takes the whole force
    compliance = sum(1 / (m * (2 * np.pi * fr) ** 2) for fr, _, m in kb)
    assert z == pytest.approx(1 / (3 * k) + compliance, rel=1e-9)
    assert compliance > 1 / k_base                  # series, not parallel
    v = np.ones(3)
    lift = dc[:3, :3] @ v
    assert np.allclose(lift, awh.actuator.transformer_ratio / k, rtol=1e-9)
    assert np.allclose(dc[9:12, :3] @ v, lift, rtol=1e-9)    # the base stays put


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.floats(20, 3000), st.floats(0.005, 0.2), st.floats(1, 500)),
                min_size=1, max_size=3))
def test_any_base_leaves_the_holder_stable_and_the_tilts_alone(modes):
    """Passive on any base: every pole in the left half-plane. The base only translates,
    so the tilt pattern's plant is the rigid base's, whichever the sensing."""
    import control

    from mechacell.scenarios.awh.tuning import pattern_plant

    awh = AWH.from_file()
    for sensing in ("relative", "absolute"):
        on = awh.on_base(_base(*modes), "x", sensing=sensing)
        assert np.max(np.linalg.eigvals(np.asarray(on.statespace().A)).real) < 0
        w = 2 * np.pi * np.geomspace(10, 5000, 30)
        tilt = control.frequency_response(pattern_plant(on, "theta_x"), w).complex
        ref = control.frequency_response(pattern_plant(awh, "theta_x"), w).complex
        assert np.allclose(tilt, ref, rtol=1e-9)


def test_the_pattern_projection_is_the_stage_on_a_rigid_base():
    """The projected MIMO plant (any base or absolute sensing) against the 1-DOF stage
    the thesis's tuning uses: the same response, reduced to the stage's order."""
    import control

    from mechacell.scenarios.awh.tuning import pattern_plant

    awh = AWH.from_file()
    w = 2 * np.pi * np.geomspace(10, 20_000, 60)
    for dof in ("z", "theta_x"):
        stage = pattern_plant(awh, dof)
        proj = pattern_plant(awh.scaled(sensing="absolute"), dof)
        assert proj.nstates == stage.nstates
        assert np.allclose(control.frequency_response(proj, w).complex,
                           control.frequency_response(stage, w).complex, rtol=1e-9)


def test_what_each_sensing_holds_on_a_soft_base():
    """On a soft base, with the same rejection loop: the gap sensors hold the gap, the
    workpiece rides the base; absolute sensing holds the workpiece in space, the stacks
    taking up the base's motion. At the band's low end (100 Hz, the base at 60 Hz)."""
    from mechacell.scenarios.awh.budget import budget
    from mechacell.scenarios.awh.campaign import AWHCampaign
    from mechacell.scenarios.awh.chatter import awh_structures

    base = _base((60.0, 0.03, 30.0))
    out = {}
    for sensing in ("relative", "absolute"):
        camp = AWHCampaign(AWH.from_file().on_base(base, "x", sensing=sensing))
        s = awh_structures(camp)
        out[sensing] = {k: abs(s[k].frf([100.0])[0, 1, 1]) for k in s}
        out[sensing]["gap"] = budget(camp, [(100.0, 100.0)]).lines[0].elongation_m
    rel, ab = out["relative"], out["absolute"]
    assert set(rel) == {"absent", "passive", "active", "gap"}
    # held gap: the workpiece moves about as the base does
    assert rel["active"] == pytest.approx(rel["absent"], rel=0.1)
    # held in space: far less, while the stacks move by about the base's motion
    assert ab["active"] < 0.5 * ab["absent"]
    assert ab["gap"] > 5 * rel["gap"]


def test_the_budget_agrees_with_the_campaign_simulation():
    """Test 3 of the thesis campaign (3 kN on each line at 500 and 1000 Hz) on the
    prototype: the budget's sampled closed loop against the nonlinear simulation's
    containment of the lines (hysteresis and creep included), within 3 points; and
    its stroke and current against what the simulation logs."""
    from mechacell.scenarios.awh.budget import budget
    from mechacell.scenarios.awh.campaign import AWHCampaign

    camp = AWHCampaign()
    b = budget(camp, [(500.0, 9000.0), (1000.0, 9000.0)])
    run = camp.run_test(3)
    sim = 1 - run.act_cl[:, 0] / run.act_ol[:, 0]
    assert np.allclose(b.containment, sim, atol=0.03)
    # the step current: the budget says beyond; the simulation is current-limited
    assert "current_step" in b.exceeded
    assert any(e.kind == "amplifier_current_limit" for e in run.events)


def test_bad_bases_are_refused():
    awh = AWH.from_file()
    with pytest.raises(InputError, match="no mode along y"):
        awh.on_base(_base((100.0, 0.02, 10.0)), "y")
    with pytest.raises(InputError, match="sensing"):
        awh.scaled(sensing="laser")
    with pytest.raises(InputError, match="rigid base"):
        awh.on_base(_base((100.0, 0.02, 10.0)), "x").statespace(full_scheme=True)
