"""The acceptance of issue 21 on limits: a simulation of the designed device under the
cut it was designed for logs no limit event that the report did not predict."""

from __future__ import annotations

from pathlib import Path

import pytest

from mechacell.machining.files import default_process
from mechacell.modal import IdentifySettings, identify, impact_frf, read_tap_test

TAP = Path(__file__).resolve().parent.parent / "examples" / "data" / "tap_spindle.csv"

#: the simulator's limit events (kind, or kind and the monitor's channel) and the
#: budget's limits that predict them
PREDICTED_BY = {"amplifier_current_limit": {"current", "current_step"},
                "amplifier_output_range": {"voltage"}, "controller_saturation": {"voltage"},
                "dac_saturation": {"voltage"},
                ("limit_exceeded", "pea_elongation"): {"stroke"},
                ("limit_exceeded", "pea_voltage"): {"voltage"},
                ("limit_exceeded", "pea_tension"): {"tension"}}


def _simulate(design):
    from mechacell.sim import simulate

    camp = design.campaign
    setup = camp.active_setup(design.controller, 1)
    plant = setup.axis.plant("active", hysteresis=True, creep=False, current_limit=True)
    comps = [(x.freq_hz, x.force_n) for x in design.budget.lines]
    return simulate(plant, setup.graph, camp.spec.protocol.duration_s,
                    disturbances=camp.disturbance(comps), fs=camp.spec.fs_hz)


@pytest.mark.slow
@pytest.mark.parametrize("depth_mm, keep", [(0.1, False), (1.0, True)])
def test_no_limit_event_the_report_did_not_predict(depth_mm, keep):
    """With the current limit simulated (the campaign's §4.2 runs leave it out). The
    sized device at 0.1 mm: the budget stays within every limit and the simulation logs
    nothing once the disturbance is on (the start-up step to the bias is a transient the
    budget leaves out). The thesis's device kept at 1 mm: the budget says the current
    is far beyond the SVR150/3's, and the simulation is current-limited."""
    from mechacell.scenarios.spindle.machine import design_on_machine

    fit = identify(impact_frf(read_tap_test(TAP)), IdentifySettings(band_hz=(10, 800)))
    design = design_on_machine([fit], default_process("spindle-demo"), 6000.0,
                               depth_mm * 1e-3, lobe_rpm=[6000.0], keep_device=keep)
    run = _simulate(design)
    start = design.campaign.spec.protocol.disturbance_start_s
    seen = {(e.kind, e.channel) for e in run.events_between(start, float("inf"))}
    predicted = set(design.budget.exceeded)
    for kind, channel in seen:
        why = PREDICTED_BY.get((kind, channel), PREDICTED_BY.get(kind, set()))
        assert why & predicted, (kind, channel, predicted)
    if keep:
        assert "amplifier_current_limit" in {k for k, _ in seen}
    else:
        assert not predicted
