"""Run the workpiece holder's thesis campaign: step tests and disturbance tests 1–10.

Every test positions the platform to half stroke with the tracking PID, switches to the
rejection PID, lets the cutting force ramp in, switches back and returns home (the
thesis's protocol, timings in ``data/scenarios/awh.toml``). The same tuned controller
serves every test. The open loop (OL) is the plant with the stacks held at the closed
loop's mid-stroke command; a held voltage makes the Bouc-Wen operator and the creep lags
inert, so the OL runs the linear stage (no hysteresis, no creep: the same numbers,
faster). Amplitudes are sine fits over the steady
window.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from ...codegen import CController
from ...control.blocks import PID, Linear
from ...control.graph import ControllerGraph
from ...devices.awh import ACTUATORS, AWH, DOFS
from ...errors import InputError
from ...io.thesis import thesis_data
from ...sim.analysis import containment_pct, overshoot, settling_time
from ...sim.disturbances import Mix, RampIn, Sines
from ...sim.engine import DEFAULT_SUBSTEPS, simulate
from ...sim.result import LimitEvent, SimResult
from .spec import CampaignSpec, TestSpec, load_awh_campaign
from .tuning import Tuning, tune

log = logging.getLogger(__name__)

__all__ = ["AWHCampaign", "TestResult", "StepResult", "step_targets", "design_spec"]


def step_targets() -> dict[str, tuple[float, float, float]]:
    """The thesis's step set-points (§4.3.2, ``data/thesis/awh.toml``) in SI:
    [z m, theta_x rad, theta_y rad] per stepped axis."""

    # shifting the decimal exponent keeps the published decimal exact (v * 1e-6 rounds
    # twice and lands an ulp off)
    return {axis: tuple(float(f"{float(v)!r}e-6") for v in step["target"])
            for axis, step in thesis_data("awh")["steps"].items()}


#: units at the edges: name suffix and scale from SI
UNITS = {"z": ("z_um", 1e6), "theta_x": ("theta_x_urad", 1e6), "theta_y": ("theta_y_urad", 1e6)}


@dataclass
class TestResult:
    """One disturbance test: OL/CL amplitudes per component, DOF and actuator (SI)."""

    test: int
    freqs_hz: list[float]
    dof_ol: np.ndarray          # (n_freq, 3) [m, rad, rad]
    dof_cl: np.ndarray
    act_ol: np.ndarray          # (n_freq, 3) [m]
    act_cl: np.ndarray
    events: list[LimitEvent] = field(default_factory=list)
    closed: SimResult | None = None
    open: SimResult | None = None

    def as_dict(self) -> dict:
        comps = []
        for k, f in enumerate(self.freqs_hz):
            dof = {}
            for j, name in enumerate(DOFS):
                key, scale = UNITS[name]
                dof[key] = _row(self.dof_ol[k, j], self.dof_cl[k, j], scale)
            act = {f"{a}_um": _row(self.act_ol[k, i], self.act_cl[k, i], 1e6)
                   for i, a in enumerate(ACTUATORS)}
            comps.append({"freq_hz": f, "dof": dof, "actuators": act})
        return {"test": self.test, "components": comps,
                "limit_events": [e.as_dict() for e in self.events]}


def _row(ol, cl, scale) -> dict:
    # a component the pattern leaves (nearly) still has no meaningful containment
    pct = float(containment_pct(ol, cl)) if ol * scale > 1e-3 else None
    return {"ol": float(ol * scale), "cl": float(cl * scale), "containment_pct": pct}


@dataclass
class StepResult:
    axis: str
    target: np.ndarray          # [z, theta_x, theta_y] SI
    settling_time_s: float
    overshoot: float            # in the axis's SI unit
    final: float
    result: SimResult | None = None

    def as_dict(self) -> dict:
        key, scale = UNITS[self.axis]
        return {"axis": self.axis, "target": float(self.target[DOFS.index(self.axis)] * scale),
                "unit": key.split("_")[-1], "settling_time_s": self.settling_time_s,
                "overshoot": self.overshoot * scale, "final": self.final * scale}


#: the share of the stack's voltage range the hysteresis low-pass is fitted at
LOWPASS_FIT_SHARE = 0.1


def design_spec(awh: AWH, spec: CampaignSpec) -> CampaignSpec:
    """The campaign's rules carried over to ``awh``'s stack and amplifier as the thesis
    set them for its own: the command range is the stack's voltage range through the
    amplifier's gain, the hysteresis low-pass is fitted at ``LOWPASS_FIT_SHARE`` of the
    stack's voltage range (the thesis's 100 V of 1000 V), and the platform sits at half
    its stroke. On the prototype it gives back the campaign file."""
    act, amp = awh.actuator, awh.amplifier
    lo, hi = ((v - amp.offset) / amp.gain for v in (act.voltage_min, act.voltage_max))
    ctrl = spec.controller.model_copy(update={
        "command_limits_v": (lo, hi),
        "rejection": spec.controller.rejection.model_copy(
            update={"lowpass_fit_amplitude_v": LOWPASS_FIT_SHARE * act.voltage_span})})
    prot = spec.protocol.model_copy(update={"mid_stroke_um": 0.5 * awh.stroke * 1e6})
    return spec.model_copy(update={"controller": ctrl, "protocol": prot})


@lru_cache(maxsize=8)
def _tuned(awh: AWH, spec_json: str) -> Tuning:
    log.info("tuning the workpiece holder's controllers (cached once stored)")
    return tune(awh, CampaignSpec.model_validate_json(spec_json))


class AWHCampaign:
    """The thesis campaign on a device (the prototype by default)."""

    def __init__(self, awh: AWH | None = None, spec: CampaignSpec | None = None, *,
                 hysteresis: bool = True, creep: bool = True):
        self.spec = spec or load_awh_campaign()
        self.awh = awh or AWH.from_file(self.spec.device)
        self.hysteresis = hysteresis
        self.creep = creep

    @classmethod
    def for_device(cls, awh: AWH, spec: CampaignSpec | None = None) -> AWHCampaign:
        """The campaign (``spec``, default the packaged file) on another holder, its
        rules carried over to that holder's stack and amplifier (:func:`design_spec`)."""
        return cls(awh, design_spec(awh, spec or load_awh_campaign()))

    @classmethod
    def on_base(cls, structure, direction: str = "x", *, device=None,
                sensing: str | None = None) -> AWHCampaign:
        """The campaign with the holder (the campaign's, or the device file ``device``)
        on a measured base (:meth:`AWH.on_base`), its rules carried over to the device
        (:meth:`for_device`); the loops are tuned for it."""
        spec = load_awh_campaign()
        awh = AWH.from_file(device or spec.device).on_base(structure, direction,
                                                           sensing=sensing)
        return cls.for_device(awh, spec)

    @property
    def tuning(self) -> Tuning:
        return _tuned(self.awh, self.spec.model_dump_json())

    # --- pieces ----------------------------------------------------------------------------
    def controller(self, switch_times=()) -> ControllerGraph:
        tu = self.tuning
        g = ControllerGraph(n_measurements=3, n_references=3, dt=1.0 / self.spec.fs_hz)
        outs = [g.add(PID(tu.tracking, tu.rejection, switch_times), g.reference(i),
                      g.measurement(i), name=f"pid_{ACTUATORS[i]}") for i in range(3)]
        g.set_outputs(outs)
        return g

    def _held(self, command) -> ControllerGraph:
        g = ControllerGraph(n_measurements=3, dt=1.0 / self.spec.fs_hz)
        outs = g.add(Linear(np.zeros((3, 3)), bias=np.asarray(command, dtype=float)),
                     *[g.measurement(i) for i in range(3)])
        g.set_outputs(outs)
        return g

    def references(self, setpoints):
        """A reference function from ``[(t_start, S), ...]`` (DOF set-points, held)."""
        ws = self.awh.workspace
        table = [(t0, ws.require(np.asarray(s, dtype=float))) for t0, s in setpoints]

        def ref(t):
            out = np.zeros((t.size, 3))
            for t0, z in table:
                out[t >= t0] = z
            return out
        return ref

    def disturbance(self, test: TestSpec, envelope: RampIn | None = None) -> Mix:
        """The cutting forces of ``test`` on the three actuators, under the protocol's
        envelope (the tool entering and leaving the cut) or ``envelope``."""
        p = self.spec.protocol
        env = envelope or RampIn(p.disturbance_start_s, p.disturbance_rise_s,
                                 p.disturbance_stop_s)
        lines = []
        for i in range(3):
            comps = [(c.freq_hz, c.forces_kn[i] * 1e3) for c in test.components
                     if c.forces_kn[i] != 0]
            lines.append(Sines(tuple(f for f, _ in comps), tuple(a for _, a in comps)) * env
                         if comps else None)
        return Mix(tuple(lines))

    # --- experiments -----------------------------------------------------------------------
    def run_test(self, test_id: int, *, keep_series: bool = False,
                 c_code: bool = False) -> TestResult:
        """One disturbance test, open and closed loop. ``c_code`` runs the controller's
        exported C (:class:`~mechacell.codegen.CController`, needs a C compiler)
        in place of the Python graph."""
        test = self.spec.get_test(test_id)
        p = self.spec.protocol
        mid = np.array([p.mid_stroke_um * 1e-6, 0.0, 0.0])
        home = np.array([p.home_um * 1e-6, 0.0, 0.0])
        plant = self.awh.plant(hysteresis=self.hysteresis, creep=self.creep)
        refs = self.references([(0.0, mid), (p.return_home_s, home)])
        # one evaluation on the plant's sub-step grid serves both runs
        n_sub = int(round(p.duration_s * self.spec.fs_hz)) * DEFAULT_SUBSTEPS
        dist = self.disturbance(test)(np.arange(n_sub) / (self.spec.fs_hz * DEFAULT_SUBSTEPS))
        graph = self.controller(p.switch_times_s)
        if c_code:
            graph = CController(graph)
        cl = simulate(plant, graph, p.duration_s,
                      disturbances=dist, references=refs, fs=self.spec.fs_hz)
        t0, t1 = p.analysis_window_s
        steady = (cl.t >= t0) & (cl.t <= t1)
        held = np.mean(cl.dac[steady], axis=0)
        ol = simulate(self.awh.plant(hysteresis=False, creep=False), self._held(held),
                      p.duration_s, disturbances=dist, fs=self.spec.fs_hz)
        freqs = [c.freq_hz for c in test.components]
        amps = {}
        names = [f"z_{a}" for a in ACTUATORS] + list(DOFS)
        for tag, res in (("cl", cl), ("ol", ol)):
            both = res.amplitudes(names, freqs, t_start=t0, t_end=t1).reshape(len(freqs), 6)
            amps[tag, "act"], amps[tag, "dof"] = both[:, :3], both[:, 3:]
        return TestResult(test_id, freqs, amps["ol", "dof"], amps["cl", "dof"],
                          amps["ol", "act"], amps["cl", "act"], cl.events,
                          cl if keep_series else None, ol if keep_series else None)

    def run_step(self, axis: str, *, target=None, keep_series: bool = False) -> StepResult:
        if axis not in DOFS:
            raise InputError(f"axis must be one of {', '.join(DOFS)}, got {axis!r}")
        s = np.asarray(step_targets()[axis] if target is None else target, dtype=float)
        st = self.spec.steps
        t_step = 0.1
        refs = self.references([(t_step, s), (t_step + st.hold_s, np.zeros(3))])
        res = simulate(self.awh.plant(hysteresis=self.hysteresis, creep=self.creep),
                       self.controller(), st.duration_s, references=refs, fs=self.spec.fs_hz)
        j = DOFS.index(axis)
        y = res.output(axis)
        hold = res.t < t_step + st.hold_s
        ts = settling_time(res.t[hold], y[hold], t_step=t_step, final=s[j], initial=0.0)
        ov = overshoot(res.t[hold], y[hold], t_step=t_step, final=s[j], initial=0.0)
        return StepResult(axis, s, ts, ov, float(y[hold][-1]), res if keep_series else None)

    def run_all(self) -> list[TestResult]:
        return [self.run_test(t.id) for t in self.spec.test]
