"""Run the spindle platform's thesis campaign (§4.2): each test on the primary alone, with
the device passive and with the device active, on the same disturbance.

A test's components are defined as the thesis defines them, by the amplitude they cause
on the primary without the device (the active-resonator tests: on the passive device);
the force amplitudes follow from the device model. Controllers are designed once per
device (``design.py``) and serve every test.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np

from ...codegen import CController
from ...control.response import frequency_response
from ...devices.spindle import SpindleAxis
from ...errors import InputError
from ...io.cache import cached_json
from ...sim.analysis import containment_pct
from ...sim.disturbances import RampIn, Sines
from ...sim.engine import DEFAULT_SUBSTEPS, simulate
from ...sim.result import LimitEvent, SimResult
from . import design
from .controllers import ara_controller, cascade_graph, held_graph, pd_graph
from .design import (
    CascadeDesign,
    PDDesign,
    cascade_controller,
    closed_loop,
    discretized,
    tune_cascade,
    tune_pd,
)
from .spec import SpindleCampaignSpec, load_spindle_campaign

log = logging.getLogger(__name__)

__all__ = ["SpindleCampaign", "SpindleResult", "ActiveSetup", "CONTROLLERS"]

CONTROLLERS = ("ara", "cascade", "pd", "p")


@dataclass
class SpindleResult:
    """One test with one controller: amplitudes per component [m] and limit events."""

    test: int
    controller: str
    hysteresis: bool
    freqs_hz: list[float]
    primary: np.ndarray
    passive: np.ndarray
    active: np.ndarray
    reference: str            # which configuration containment is measured against
    events: list[LimitEvent] = field(default_factory=list)
    series: dict[str, SimResult] | None = None

    def containment(self) -> np.ndarray:
        ref = self.passive if self.reference == "passive" else self.primary
        return containment_pct(ref, self.active)

    def as_dict(self) -> dict:
        comps = [{"freq_hz": f, "primary_um": float(p * 1e6), "passive_um": float(q * 1e6),
                  "active_um": float(a * 1e6), "containment_pct": float(c)}
                 for f, p, q, a, c in zip(self.freqs_hz, self.primary, self.passive,
                                          self.active, self.containment(), strict=True)]
        return {"test": self.test, "controller": self.controller,
                "hysteresis": self.hysteresis, "containment_reference": self.reference,
                "components": comps, "limit_events": [e.as_dict() for e in self.events]}


@dataclass(frozen=True)
class ActiveSetup:
    """The active configuration of one test (:meth:`SpindleCampaign.active_setup`)."""

    axis: SpindleAxis
    graph: object
    plant: object
    freqs: list[float]
    components: list[tuple[float, float]]
    reference: str
    hysteresis: bool
    #: the plant's analog acceleration path into the amplifier input [V per m/s²] (the
    #: active resonator's mass term; 0 for the feedback loops)
    analog_gain: float = 0.0


@lru_cache(maxsize=4)
def _designs(axis: SpindleAxis, spec_json: str):
    """The three feedback designs; stored on disk (keyed by the device, the campaign file
    and the package's fingerprint, :mod:`mechacell.io.cache`), since they take seconds."""

    spec = SpindleCampaignSpec.model_validate_json(spec_json)

    def compute():
        log.info("designing the spindle platform's controllers (P, P/PD, cascade: about a "
                 "minute, then cached)")
        p = tune_pd(axis, spec, derivative=False)
        return {"cascade": design.to_dict(tune_cascade(axis, spec)),
                "pd": design.to_dict(tune_pd(axis, spec, p_design=p)),
                "p": design.to_dict(p)}

    raw = cached_json("spindle-designs", [repr(axis), spec_json], compute)
    return {k: design.from_dict(v) for k, v in raw.items()}


class SpindleCampaign:
    """The thesis campaign on one axis of a device (the prototype by default)."""

    def __init__(self, axis: SpindleAxis | None = None,
                 spec: SpindleCampaignSpec | None = None):
        self.spec = spec or load_spindle_campaign()
        self.axis = axis or SpindleAxis.from_file(self.spec.device)
        self.dt = 1.0 / self.spec.fs_hz

    @classmethod
    def on_structure(cls, structure, direction: str = "x",
                     spec: SpindleCampaignSpec | None = None,
                     device=None) -> SpindleCampaign:
        """The campaign with the device (the campaign's, or the device file ``device``)
        on a measured primary (a modal structure, see :meth:`SpindleAxis.on_structure`);
        the controllers are redesigned for it by the campaign's rules."""
        spec = spec or load_spindle_campaign()
        axis = SpindleAxis.from_file(device or spec.device)
        return cls(axis.on_structure(structure, direction), spec)

    def axis_for(self, controller: str) -> SpindleAxis:
        """The axis as ``controller`` reads it: the feedback loops (cascade, P/PD) through
        the campaign's anti-alias filter, the active resonator (which needs the
        acceleration's phase up to 1.3 kHz) through the accelerometers' own band."""
        aa = self.spec.antialias_hz
        if controller == "ara" or aa is None or aa >= self.axis.accel_bandwidth_hz:
            return self.axis
        return replace(self.axis, accel_bandwidth_hz=aa)

    def design(self, controller: str) -> CascadeDesign | PDDesign:
        if controller not in ("cascade", "pd", "p"):
            raise InputError(f"no design for controller {controller!r}")
        return _designs(self.axis_for(controller), self.spec.model_dump_json())[controller]

    def loop_controller(self, controller: str):
        """The designed feedback loop's controller as a discrete ``control.StateSpace``
        at the campaign's rate, and the accelerometers it reads (the linear analyses'
        view of it: containment, lobes, noise)."""

        d = self.design(controller)
        if controller == "cascade":
            ctrl = cascade_controller(self.axis_for(controller), d.inner, d.outer_kp,
                                      d.observer_pole_hz, d.integrator_corner_hz, self.dt)
            return discretized(ctrl, self.dt), ("aa", "a1")
        return discretized(d.controller(), self.dt), ("a1",)

    def disturbance(self, comps):
        """The disturbance inputs of a test's ``(freq_hz, force_n)`` components on the
        plant's sub-step grid over the protocol's duration."""
        p = self.spec.protocol
        env = RampIn(p.disturbance_start_s, p.disturbance_rise_s, p.duration_s + 1.0)
        sines = Sines(tuple(f for f, _ in comps), tuple(a for _, a in comps)) * env
        n = int(round(p.duration_s * self.spec.fs_hz)) * DEFAULT_SUBSTEPS
        t = np.arange(n) / (self.spec.fs_hz * DEFAULT_SUBSTEPS)
        return _columns(sines(t), n)

    def _amplitudes(self, res: SimResult, freqs):
        t0, t1 = self.spec.protocol.analysis_window_s
        return res.amplitudes("x1", freqs, t_start=t0, t_end=t1)

    def active_setup(self, controller: str, test_id: int, *, hysteresis: bool = True,
                     creep: bool = True) -> ActiveSetup:
        """The active configuration of one test: the controller graph, its plant, the
        disturbance components, and what containment is measured against."""
        if controller not in CONTROLLERS:
            raise InputError(f"controller must be one of {', '.join(CONTROLLERS)}, got "
                             f"{controller!r}")
        ax = self.axis_for(controller)
        analog = 0.0
        if controller == "ara":
            t = self.spec.get_ara_test(test_id)
            freqs = [t.freq_hz]
            comps = [(t.freq_hz, ax.force_for_amplitude(t.freq_hz, t.passive_um * 1e-6,
                                                        "passive"))]
            reference = "passive"
            tuned_hz = t.tuned_hz
        else:
            t = self.spec.get_test(test_id)
            freqs = [c.freq_hz for c in t.components]
            comps = [(c.freq_hz, ax.force_for_amplitude(c.freq_hz, c.primary_um * 1e-6))
                     for c in t.components]
            reference = "primary"
            tuned_hz = None            # the other tests' controllers are not tuned per test
        graph, analog, hysteresis, creep = self.active_loop(
            controller, tuned_hz, hysteresis=hysteresis, creep=creep)
        plant = ax.plant("active", hysteresis=hysteresis, creep=creep,
                         analog_acceleration_gain=analog)
        return ActiveSetup(ax, graph, plant, freqs, comps, reference, hysteresis, analog)

    def active_loop(self, controller: str, tuned_hz: float | None = None, *,
                    hysteresis: bool = True, creep: bool = True):
        """``(graph, analog_gain, hysteresis, creep)`` of the active configuration under
        ``controller``: its graph, the plant's analog acceleration path (the active
        resonator's mass term, tuned to ``tuned_hz``; 0 otherwise), and whether the
        stacks keep their hysteresis and creep (the thesis's resonator runs on linear
        stacks, §4.2.2)."""
        ax = self.axis_for(controller)
        if controller == "ara":
            graph, analog = ara_controller(ax, tuned_hz, self.dt)
            linear = self.spec.ara.linear_pea
            return graph, analog, hysteresis and not linear, creep and not linear
        d = self.design(controller)
        graph = (cascade_graph if controller == "cascade" else pd_graph)(ax, d, self.dt)
        return graph, 0.0, hysteresis, creep

    def run(self, controller: str, test_id: int, *, hysteresis: bool = True,
            creep: bool = True, keep_series: bool = False, seed: int = 0,
            c_code: bool = False) -> SpindleResult:
        """One test; ``controller`` in :data:`CONTROLLERS` (``ara`` runs the ARA tests).
        ``c_code`` runs the controller's exported C (:class:`~mechacell.codegen.
        CController`, needs a C compiler) in place of the Python graph."""
        setup = self.active_setup(controller, test_id, hysteresis=hysteresis, creep=creep)
        ax, p = setup.axis, self.spec.protocol
        dist = self.disturbance(setup.components)
        runs = {}
        held = held_graph(ax, self.dt)
        runs["primary"] = simulate(ax.plant("primary", hysteresis=False, creep=False), held,
                                   p.duration_s, disturbances=dist, fs=self.spec.fs_hz)
        runs["passive"] = simulate(ax.plant("passive", hysteresis=False, creep=False), held,
                                   p.duration_s, disturbances=dist, fs=self.spec.fs_hz)
        graph = setup.graph
        if c_code:
            graph = CController(graph)
        runs["active"] = simulate(setup.plant, graph, p.duration_s, disturbances=dist,
                                  fs=self.spec.fs_hz, seed=seed)
        amps = {k: self._amplitudes(r, setup.freqs) for k, r in runs.items()}
        return SpindleResult(test_id, controller, setup.hysteresis, setup.freqs,
                             amps["primary"], amps["passive"], amps["active"],
                             setup.reference, runs["active"].events,
                             runs if keep_series else None)

    def bode(self, freqs_hz, controller: str = "pd") -> dict[str, np.ndarray]:
        """|x1 / F_ext| [m/N] of the primary, passive and active configurations, the
        active one with ``controller``'s linear design (Figure 35)."""

        ax = self.axis_for(controller)
        d = self.design(controller)
        if controller == "cascade":
            ctrl = cascade_controller(ax, d.inner, d.outer_kp, d.observer_pole_hz,
                                      d.integrator_corner_hz, self.dt)
            loop = closed_loop(ax, ctrl, self.dt, ("aa", "a1"))
        else:
            loop = closed_loop(ax, d.controller(), self.dt, ("a1",))
        w = 2 * np.pi * np.asarray(freqs_hz, dtype=float)
        active = np.abs(frequency_response(loop, w)[0, 1])
        return {"primary": np.abs(ax.force_response(freqs_hz, "primary")),
                "passive": np.abs(ax.force_response(freqs_hz, "passive")),
                "active": active}

    def tests_for(self, controller: str) -> list[int]:
        tests = self.spec.ara_test if controller == "ara" else self.spec.test
        return [t.id for t in tests]

    def run_all(self, controllers=CONTROLLERS, *, hysteresis: bool = True
                ) -> list[SpindleResult]:
        return [self.run(c, t, hysteresis=hysteresis) for c in controllers
                for t in self.tests_for(c)]


def _columns(f_ext, n):
    """The plant's disturbance inputs ``[f_ext, f_c]`` (no coupling in single-axis runs)."""
    out = np.zeros((n, 2))
    out[:, 0] = f_ext
    return out
