"""The active workpiece holder as the workpiece side of a cut, for the chatter methods.

The holder moves along its own z (and tilts about x and y); the milling model is 2-D in
the plane normal to the tool's axis. So the tool's axis is chosen horizontal, with the
cut's normal direction (y of the milling model) along the holder's z: the normal force
``Fy`` on the tool pushes the workpiece down, and the holder's z at the tool point is
the tool-workpiece displacement's y with its sign turned. The holder is rigid in the feed
direction (its model has no in-plane motion), and so is the tool here: the relative
structure is flexible along y only.

A force ``F`` along z at the tool point ``p = (px, py)`` on the platform is the
generalised force ``[F, F py, -F px]`` on ``S = [z, θx, θy]``, the line forces
``T⁻ᵀ [1, py, -px]ᵀ F`` (``B = Tᵀ``), and the platform's z at ``p`` is
``[1, py, -px] S`` (the rows of T at the attachment points).

Configurations: ``passive`` (the stacks held where the set-point put them) and
``active`` (the campaign's rejection PID on each actuator line, as in its disturbance
tests). There is no ``absent`` on the thesis's rigid base: without the holder the
workpiece is rigid there; on a measured base, ``absent`` is the base alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import block_diag

from ...devices.awh.geometry import ACTUATORS, DOFS
from ...errors import InputError
from ...machining.device_milling import DeviceLoop
from ...structures import ModalStructure, SampledStructure, StateSpaceStructure
from .tuning import hysteresis_lowpass

__all__ = ["awh_structures", "base_at_point", "base_motion_at", "unstable_loops",
           "awh_milling_loop", "loop_matrices", "LoopMatrices", "tool_point_maps",
           "AWH_CONFIGURATIONS"]

AWH_CONFIGURATIONS = ("passive", "active")


def tool_point_maps(awh, point):
    """The line forces per unit z force at the tool ``point`` (x, y) [m], and the row
    giving the platform's z there; a point off the platform is refused."""
    p = np.asarray(point, dtype=float)
    if p.shape != (2,) or not np.all(np.isfinite(p)) or np.hypot(*p) > awh.radius:
        shown = (f"({', '.join(f'{v * 1e3:g}' for v in p.ravel())}) mm" if p.size <= 3
                 else repr(point))
        raise InputError(f"the tool point must be (x, y) within the platform's radius "
                         f"{awh.radius * 1e3:.0f} mm, got {shown}")
    row = np.array([1.0, p[1], -p[0]])
    return np.linalg.solve(awh.t.T, row), row


@dataclass(frozen=True)
class LoopMatrices:
    """The holder's linear sampled loop, continuous plant and discrete controller.

    States: the plant's (charges, DOFs, sensor filters), then the stacks' fitted
    low-pass (none where the stacks have no hysteresis model). ``b_f`` takes the force
    on the tool (Fx, Fy) [N], ``b_u`` the amplifier's
    output per line [V] (through the low-pass), ``c_r`` gives the tool-workpiece
    displacement (x, y) [m], ``c_y`` the sensed lines [m], ``c`` every output of the
    plant (:meth:`~mechacell.devices.awh.AWH.statespace`'s, sensor filters after);
    ``controller`` (A, B, C, D) maps the sensed lines to ``u`` at period ``h``."""

    a: np.ndarray
    b_f: np.ndarray
    b_u: np.ndarray
    c_r: np.ndarray
    c_y: np.ndarray
    c: np.ndarray
    controller: tuple
    h: float
    #: the line forces per unit z force at the tool point, and the row giving z there
    lines: np.ndarray
    row: np.ndarray
    #: the plant's states (the first ``n_plant``; the low-pass's after, if any) and
    #: its input matrix of the stack voltages
    n_plant: int = 0
    b_v: np.ndarray | None = None
    #: the stacks' fitted low-pass (:class:`~mechacell.piezo.amplifier.LowPass`)
    lowpass: object = None
    #: the names of ``c``'s rows, the plant's output labels
    outputs: tuple[str, ...] = ()

    def output_rows(self, names) -> np.ndarray:
        """The rows of ``c`` of the outputs ``names`` (``"F_A"``, ...)."""
        try:
            return self.c[[self.outputs.index(n) for n in names]]
        except ValueError:
            raise KeyError(f"outputs {list(names)}: the loop has {list(self.outputs)}"
                           ) from None


def loop_matrices(campaign, point=(0.0, 0.0), *, controller: bool = True,
                  pid_set: str = "rejection") -> LoopMatrices:
    """The holder's rejection loop at the tool ``point`` [m] as matrices (the campaign's
    rejection PID on each line, the stacks as its tuning linearised them).
    ``controller=False`` leaves the PID out (``controller`` None) and does not tune;
    ``pid_set="tracking"`` closes the positioning set instead."""
    import control

    awh = campaign.awh
    lines, row = tool_point_maps(awh, point)
    plant = awh.plant(hysteresis=False, creep=False).with_sensor_states()
    sys = control.ss(plant.system)
    a, b, c = np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C)
    out_at = {n: i for i, n in enumerate(sys.output_labels)}
    in_at = {n: i for i, n in enumerate(sys.input_labels)}
    dof = [out_at[n] for n in DOFS]                       # z, theta_x, theta_y
    volts = [in_at[f"v_{x}"] for x in ACTUATORS]
    # force on the tool (Fx, Fy) -> the reaction -Fy along the holder's z at the point
    b_f = np.column_stack([np.zeros(a.shape[0]),
                           -b[:, [in_at[f"f_{x}"] for x in ACTUATORS]] @ lines])
    c_r = np.vstack([np.zeros(a.shape[0]), -row @ c[dof]])
    # the stacks as the campaign linearises their hysteresis (a fitted low-pass on each
    # voltage, what its PIDs were tuned on: on the bare linear stacks the rejection set
    # is unstable)
    if controller:
        lp = campaign.tuning.lowpass
    else:
        rj = campaign.spec.controller.rejection
        lp = hysteresis_lowpass(awh, rj.lowpass_fit_amplitude_v, rj.band_hz)
    n = a.shape[0]
    if np.isfinite(lp.cutoff_hz):
        wc = 2 * np.pi * lp.cutoff_hz
        a = np.block([[a, b[:, volts]], [np.zeros((3, n)), -wc * np.eye(3)]])
        b_u = np.vstack([np.zeros((n, 3)), wc * lp.gain * np.eye(3)])
        b_f = np.vstack([b_f, np.zeros((3, 2))])
        c_r = np.hstack([c_r, np.zeros((2, 3))])
        c = np.hstack([c, np.zeros((c.shape[0], 3))])
    else:                        # stacks without a hysteresis model: no low-pass
        b_u = b[:, volts] * lp.gain
    h = 1.0 / campaign.spec.fs_hz
    ctrl = None
    if controller:
        if pid_set not in ("rejection", "tracking"):
            raise InputError(f"pid_set must be rejection or tracking, got {pid_set!r}")
        pid = control.ss(getattr(campaign.tuning, pid_set).transfer_function(h))
        # the line's PID drives its DAC on the error (set-point - measurement); the
        # amplifier's gain turns the command into stack volts
        k = -awh.amplifier.gain * pid
        ctrl = tuple(block_diag(*[np.asarray(m)] * 3) for m in (k.A, k.B, k.C, k.D))
    c_y = c[[sn.output for sn in plant.sensors]]
    return LoopMatrices(a, b_f, b_u, c_r, c_y, c, ctrl, h, lines, row, n, b[:, volts], lp,
                        tuple(sys.output_labels))


def base_motion_at(awh, point=(0.0, 0.0)) -> np.ndarray:
    """Each base mode's motion along z under the tool ``point`` [m], per unit of its
    coordinate: its plane through the feet read at the point, ``row · T⁻¹ φ``."""
    _, row = tool_point_maps(awh, point)
    return row @ awh.base_plane()


def base_at_point(awh, point=(0.0, 0.0)):
    """The base alone under the tool ``point`` [m] (the workpiece clamped on it without
    the holder), as the chatter methods' structure, flexible along y.

    A base mode moves the plane through the feet by ``T⁻¹ φ`` (``[z, θx, θy]`` per unit
    of its coordinate), so at the point it moves ``row · T⁻¹ φ`` and acts there as the
    mass ``m / (row · T⁻¹ φ)²``; a mode with a node under the point is left out. A base
    that translates (φ = 1 at every foot) is the same everywhere.
    """
    from dataclasses import replace


    at = base_motion_at(awh, point)
    modes = tuple(replace(b, direction=(0.0, 1.0), mass_kg=b.mass_kg / float(c) ** 2,
                          shape=()) for b, c in zip(awh.base, at, strict=True)
                  if abs(c) > 1e-6)
    if not modes:
        raise InputError("every base mode has a node under the tool point: the base "
                         "alone does not move there")
    return ModalStructure(modes, name="the base alone")


def unstable_loops(campaign) -> dict[str, float]:
    """The PID sets whose sampled loop around the whole holder is unstable, with the
    growth rate of its fastest-growing pole [1/s].

    The campaign's rules tune each line pattern's loop on its own SISO plant (the other
    loops open). On a rigid base, or one that only translates, the patterns are
    decoupled and that is the loop; a base that rocks under the feet couples them, and
    the three loops together can be unstable where each pattern's is not (a plate's
    rocking mode under absolute sensing, measured): the design checks it here.
    """
    out = {}
    for which in ("tracking", "rejection"):
        m = loop_matrices(campaign, pid_set=which)
        loop = SampledStructure(m.a, m.b_f, m.b_u, m.c_r, m.c_y, m.controller, m.h)
        growth = float(np.max(loop.poles().real))
        if growth >= 0:
            out[which] = growth
    return out


def awh_structures(campaign, point=(0.0, 0.0)) -> dict:
    """``{"passive": ..., "active": ...}``: the holder at the tool ``point`` [m] as the
    structure of the chatter methods (force on the tool in, tool-workpiece displacement
    out; flexible along y only). On a flexible base (``AWH.base``) ``absent`` is added:
    the workpiece clamped on the base without the holder."""
    m = loop_matrices(campaign, point)
    n = m.n_plant               # the plant without the low-pass (the passive holder)
    out = {}
    if campaign.awh.base:
        out["absent"] = base_at_point(campaign.awh, point)
    out["passive"] = StateSpaceStructure(m.a[:n, :n], m.b_f[:n], m.c_r[:, :n],
                                         name="workpiece holder, passive")
    out["active"] = SampledStructure(m.a, m.b_f, m.b_u, m.c_r, m.c_y, m.controller, m.h,
                                     name="workpiece holder, active (rejection PID)")
    return out


def awh_milling_loop(campaign, configuration: str = "active", point=(0.0, 0.0), *,
                     hysteresis: bool = True, creep: bool = True):
    """The holder's whole sampled loop as the workpiece side of a cut
    (:class:`~mechacell.machining.device_milling.DeviceLoop`): its three stacks with
    their amplifiers, hysteresis and creep, the eddy sensors, the stroke monitors.

    The loop runs the campaign's protocol before the tool reaches the part: the tracking
    set moves the platform to mid-stroke, the rejection set takes over at the
    protocol's switch, and the cut starts when its disturbance did (the lead-in).
    ``passive`` holds the stacks at the commands that hold mid-stroke."""

    if configuration not in AWH_CONFIGURATIONS:
        raise InputError(f"configuration must be one of {', '.join(AWH_CONFIGURATIONS)} for "
                         f"the workpiece holder, got {configuration!r}")
    awh, p = campaign.awh, campaign.spec.protocol
    lines, row = tool_point_maps(awh, point)
    plant = awh.plant(hysteresis=hysteresis, creep=creep)
    ny = plant.system.noutputs
    f_map = np.zeros((plant.n_disturbances, 2))
    f_map[:, 1] = -lines
    t_map = np.zeros((2, ny))
    t_map[1, 3:6] = -row
    mid = np.array([p.mid_stroke_um * 1e-6, 0.0, 0.0])
    refs = campaign.references([(0.0, mid)])(np.zeros(1))[0]
    if configuration == "active":
        graph = campaign.controller(p.switch_times_s[:1])
        return DeviceLoop(plant, graph, f_map, t_map, fs=campaign.spec.fs_hz,
                          name="workpiece holder, active (rejection PID)",
                          references=tuple(refs), lead_in_s=p.disturbance_start_s)
    # the held commands: the stack voltages whose static elongations are mid-stroke's
    sys = plant.system
    g0 = -(np.asarray(sys.C) @ np.linalg.solve(np.asarray(sys.A), np.asarray(sys.B)))
    volts = np.linalg.solve(g0[:3, :3], awh.t @ mid)
    hold = (volts - awh.amplifier.offset) / awh.amplifier.gain
    return DeviceLoop(plant, campaign._held(hold), f_map, t_map, fs=campaign.spec.fs_hz,
                      name="workpiece holder, passive", lead_in_s=p.disturbance_start_s)
