"""Sizing the spindle platform: the passive optimum it starts from, the candidates'
budgets and the pick."""

from __future__ import annotations

import numpy as np
import pytest

from mechacell.devices.spindle import SpindleAxis
from mechacell.errors import InputError
from mechacell.scenarios.pipeline.sizing import NONE_WITHIN
from mechacell.scenarios.spindle.sizing import INERTIAL, candidate_axis, den_hartog, size_spindle


def test_den_hartog_optimum_gives_the_closed_form_peak():
    """A 2-DOF primary + absorber at Den Hartog's tuning and damping: the largest
    |x1| over the static deflection, found on a fine grid, is sqrt(1 + 2/μ), the height
    of the fixed points (within 1 %: the damping formula levels the two peaks only
    approximately, so the curve rises a little above them)."""
    m1, f1 = 5.0, 73.0
    k1 = m1 * (2 * np.pi * f1) ** 2
    for mu in (0.05, 0.1, 0.22):
        opt = den_hartog(m1, f1, mu)
        ma, ka = opt["absorber_mass_kg"], opt["stiffness_n_per_m"]
        ca = opt["damping_n_s_per_m"]
        assert ca == pytest.approx(2 * opt["damping_ratio"] * np.sqrt(ka * ma))
        w = 2 * np.pi * np.linspace(0.5 * f1, 1.5 * f1, 200001)
        za = ka + 1j * w * ca
        x1 = 1.0 / (k1 - m1 * w * w + za - za * za / (za - ma * w * w))
        assert np.max(np.abs(x1)) * k1 == pytest.approx(opt["peak_amplification"],
                                                        rel=0.01)


def _harmonics(scale=1.0):
    return [(200.0, 21.3 * scale), (400.0, 15.2 * scale), (600.0, 2.0 * scale)]


def test_sizing_picks_the_lightest_candidate_with_margin():
    base = SpindleAxis.from_file()
    s = size_spindle(base, _harmonics(), 0.5)
    assert s.chosen is not None and s.chosen.worst <= 0.8
    lighter = [c for c in s.candidates if c.mass_kg < s.chosen.mass_kg]
    assert all(c.worst > 0.8 for c in lighter)
    assert INERTIAL in [n.kind for n in s.notes]
    ax = candidate_axis(base, s.chosen.actuator, s.chosen.amplifier, s.chosen.mass_kg)
    assert ax.absorber_mass == s.chosen.mass_kg and ax.primary_mass == base.primary_mass


def test_a_disturbance_no_candidate_can_take_is_said():
    s = size_spindle(SpindleAxis.from_file(), _harmonics(200.0), 0.5)
    assert s.chosen is None
    assert any(n.kind is NONE_WITHIN and n.values["max_usage_pct"] == 80 for n in s.notes)
    with pytest.raises(InputError, match="max_usage"):
        size_spindle(SpindleAxis.from_file(), _harmonics(), 0.5, max_usage=1.5)


@pytest.mark.slow
def test_the_thesis_stack_sized_for_its_own_campaign_gives_back_its_mass():
    """The thesis's primary and its largest 200 Hz test (test 3, 7.3 µm), at the
    containment the cascade reaches there: among the thesis's PST 150 with every
    amplifier and the mass grid, the lightest mass within 80 % of every limit is 1 kg,
    the grid's nearest to the prototype's 1.109 kg (0.5 kg needs 163 % of the stroke).
    The SVR150/3 it was built with is not taken: at 1 kg it needs about nine times its
    60 mA, the current limit the thesis's benches ran into (§5.2.4)."""
    from mechacell.scenarios.spindle.campaign import SpindleCampaign
    from mechacell.scenarios.spindle.machine import linear_containment
    from mechacell.scenarios.spindle.sizing import size_spindle

    camp = SpindleCampaign()
    ax = camp.axis
    test = camp.spec.get_test(3)
    comps = [(c.freq_hz, ax.force_for_amplitude(c.freq_hz, c.primary_um * 1e-6))
             for c in test.components]
    kappa = float(linear_containment(camp, "cascade", [comps[0][0]])[0])
    sz = size_spindle(ax, comps, kappa, dt=camp.dt, actuators=["pst150-10-40-vs15"])
    assert sz.chosen is not None and sz.chosen.mass_kg == 1.0
    assert sz.chosen.amplifier != "svr150-3"
    svr = {c.mass_kg: c.budget.usage for c in sz.candidates if c.amplifier == "svr150-3"}
    assert svr[1.0]["current"] > 5 and svr[0.5]["stroke"] > 1


def test_flexures_tried_trade_stroke_and_tension_and_the_softest_wins_here():
    """The flexures stand in parallel with the stack: stiffer ones take stroke (the
    elongation shares as kp/(kp+kf)) and hold a bare stack under more compression at its
    bias, but the stack's dynamic force is mostly their own reaction, so the tension's
    usage rises with kf too and the softest flexures tried are taken; without a list the
    sizing keeps the device file's."""
    base = SpindleAxis.from_file()
    kfs = [2.8e6, 7e6, 14e6, 28e6]
    s = size_spindle(base, _harmonics(), 0.5, actuators=["sa050536"], amplifiers=["pd200"],
                     masses=(0.5,), flexures=kfs)
    assert [c.flexure_stiffness for c in s.candidates] == kfs
    for limit in ("stroke", "tension"):
        use = [c.budget.usage[limit] for c in s.candidates]
        assert all(a < b for a, b in zip(use, use[1:], strict=False)), (limit, use)
    assert s.chosen.flexure_stiffness == 2.8e6
    assert s.as_dict()["chosen"]["flexure_n_per_um"] == pytest.approx(2.8)
    kept = size_spindle(base, _harmonics(), 0.5, actuators=["sa050536"], masses=(0.5,))
    assert {c.flexure_stiffness for c in kept.candidates} == {base.flexure_stiffness}
    with pytest.raises(InputError, match="flexure"):
        size_spindle(base, _harmonics(), 0.5, flexures=[0.0])
