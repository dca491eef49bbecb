"""The thesis's experiments as ``mechacell reproduce`` runs them.

Each experiment is a function ``(profile, out_dir) -> ExperimentResult`` that calls the
library, puts every published number beside mechacell's (``Comparison``), draws the figures
the thesis shows and states each mismatch with its cause. ``quick`` trims only what
costs time and does not change the model (data set sizes, training iterations).

Each experiment imports what it runs inside its function: ``reproduce --only NAME`` then
loads only that experiment's part of the library (torch for the IK ones alone).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..comparison import Comparison, find
from .figures import save
from .results import ExperimentResult

__all__ = ["EXPERIMENTS"]


def _claimed(subject: str, quantity: str, claim: str, ours: float) -> Comparison:
    """mechacell's ``ours`` beside the published number ``claim`` of claims.toml."""
    from ..io.thesis import thesis_claims

    c = thesis_claims()[claim]
    return Comparison({"subject": subject}, quantity, c.value, float(ours), c.unit,
                      c.tolerance, c.mode, c.source)


def _fig(res: ExperimentResult, fig, path: Path, caption: str) -> None:
    save(fig, path, overwrite=True)   # the run owns its figures folder: a rerun replaces them
    res.figures.append((str(path), caption))


# --- piezo ------------------------------------------------------------------------------
def piezo(profile: str, out: Path) -> ExperimentResult:
    from .piezo_demo import run_piezo_demo

    res = ExperimentResult("piezo", "Piezo models: hysteresis loops, creep, amplifier limit")
    s = run_piezo_demo(out, overwrite=True)
    captions = ["PST 150/10/40 hysteresis at 1-200 Hz (cf. Figure 20)",
                "PST 1000/25/40 loop at 200 Hz (cf. Figure 44)",
                "Creep after a full-stroke step (cf. Figure 21)",
                "SVR150/3 current limit into the stack (cf. Figure 65)"]
    res.figures += list(zip(s["figures"], captions, strict=True))
    res.numbers.append(_claimed("creep", "drift in 16 s after a full step (log law)",
                                "creep_drift_16s_log_law", s["creep"]["drift_16s_um_log_law"]))
    res.numbers.append(_claimed("creep", "drift in 16 s (fitted lags)", "creep_drift_16s_lags",
                                s["creep"]["drift_16s_um_lags"]))
    res.numbers.append(_claimed("amplifier", "largest undistorted sine at 100 Hz, loaded",
                                "amplifier_max_sine_100hz_loaded",
                                s["amplifier"]["max_undistorted_amplitude_v"]))
    _identification(res, out, profile)
    loops = s["pst150_loops"]
    res.notes.append("PST 150 stroke and hysteresis width with frequency (the Bouc-Wen "
                     "parameters are chosen, not fitted: the thesis prints its loops only "
                     "as a figure): " + ", ".join(
                         f"{lp['freq_hz']:g} Hz {lp['stroke_um']:.1f} µm, "
                         f"{lp['hysteresis_pct']:.1f} %" for lp in loops))
    return res


def _identification(res: ExperimentResult, out: Path, profile: str) -> None:
    """Identify the catalog stack's Bouc-Wen model back from a simulated record with
    sensor noise: the fitting pipeline the thesis used on its measured loops (Figure 20),
    checked on a case whose answer is known."""
    from ..piezo import load_actuator
    from ..piezo.identify import fit_hysteresis
    from . import piezo_figures as pf

    pst = load_actuator("pst150")
    dt = 1e-3
    t = np.arange(0.0, 2.0, dt)
    v = 75.0 - 75.0 * np.cos(2 * np.pi * t)
    x_true = pst.free_displacement(v, dt)
    noise = 0.02e-6
    x = x_true + np.random.default_rng(0).normal(0.0, noise, x_true.size)
    fit = fit_hysteresis((t, v, x), "asymmetric", n_starts=2 if profile == "quick" else 8,
                         seed=0)
    err = float(np.sqrt(np.mean((fit.predict(v, dt) - x_true) ** 2)))
    case = {"subject": "identification"}
    res.numbers.append(Comparison(case, "Bouc-Wen fit RMSE on a noisy record", None,
                                  fit.rmse * 1e6, "µm"))
    res.numbers.append(Comparison(case, "fitted model against the true loop", None,
                                  err * 1e6, "µm"))
    res.notes.append(f"Identification round trip: a 0-150 V, 1 Hz record of the catalog "
                     f"PST 150 with {noise * 1e6:.2f} µm sensor noise is fitted to "
                     f"{fit.rmse * 1e6:.3f} µm RMSE; the fitted model is within "
                     f"{err * 1e6:.3f} µm of the true loop (the thesis publishes no fit "
                     f"numbers, only Figure 20).")
    _fig(res, pf.plot_fit(v, x, fit.predict(v, dt), "Bouc-Wen identification round trip"),
         out / "piezo_fit.png", "Asymmetric Bouc-Wen fitted to a noisy record (measured "
         "against fitted)")


# --- spindle ----------------------------------------------------------------------------
#: what each spindle controller is, for the mismatch statements (no numbers: those come
#: from the comparison rows, so a statement cannot outlive the numbers it explains)
_SPINDLE_DESIGNS = {
    "ara": "The active resonator is tuned from the absorber's mass, damping and stiffness; "
           "the continuous, unsampled loop amplifies as the simulation does when detuned "
           "(tests/test_spindle_campaign.py), so the amplification is set by the primary "
           "structure, which the thesis does not give.",
    "cascade": "The cascade's outer loop is a virtual mass on the primary; its inner PI "
               "meets the thesis's two margins through a command filter whose corner is "
               "solved for. The thesis's primary structure and filters are not published.",
    "pd": "The P/PD's band-pass has its first-order low-pass edge below the band, so the "
          "loop feeds back the displacement's integral, a virtual damper, under a "
          "calibrated sensitivity bound (docs/spindle.md: a looser bound trades the high "
          "rows for the low ones).",
}


def spindle_mismatch(controller: str, rows) -> str | None:
    """The rows of ``controller`` outside tolerance, stated from the rows, with what the
    design is and, where the thesis's own rows invert (a higher frequency contained more),
    that inversion; ``None`` when every row of the controller is within tolerance."""
    mine = [r for r in rows if r["controller"] == controller]
    bad = [r for r in mine if not r.ok]
    if not bad:
        return None

    def what(r):
        lin = "" if r["hysteresis"] else " (no hysteresis)"
        return (f"test {r['test']}{lin} {r['freq_hz']:g} Hz {r.quantity}: "
                f"{r.ours:.1f} {r.unit} against {r.thesis:.1f} {r.unit}"
                + (f" ({r.cause})" if r.cause else ""))

    text = f"{len(bad)} of {len(mine)} rows off ({'; '.join(map(what, bad))})."
    pct = sorted((r for r in mine if r.quantity == "containment" and r["hysteresis"]),
                 key=lambda r: r["freq_hz"])
    for lo, hi in zip(pct, pct[1:], strict=False):
        if hi["freq_hz"] > lo["freq_hz"] and hi.thesis > lo.thesis + 1.0 and hi in bad \
                and hi.ours < lo.ours:
            text += (f" The thesis contains more at {hi['freq_hz']:g} Hz (test {hi['test']}, "
                     f"{hi.thesis:g} %) than at {lo['freq_hz']:g} Hz (test {lo['test']}, "
                     f"{lo.thesis:g} %); the twin contains less at the higher frequency "
                     f"({hi.ours:.1f} % against {lo.ours:.1f} %).")
    design = _SPINDLE_DESIGNS.get(controller)
    return text + (f" {design}" if design else "")


def spindle(profile: str, out: Path) -> ExperimentResult:
    from ..scenarios.spindle.campaign import SpindleCampaign
    from ..scenarios.spindle.compare import compare, conclusions
    from . import spindle_figures as sf

    res = ExperimentResult("spindle", "Spindle platform: ARA, cascade and P/PD (§4.2)")
    camp = SpindleCampaign()
    rows = compare(camp)
    res.numbers += rows
    for c in sorted({r["controller"] for r in rows}):
        stated = spindle_mismatch(c, rows)
        if stated:
            res.mismatches.append(f"{c}: {stated}")
    for c in conclusions(rows):
        (res.notes if c.holds else res.mismatches).append(
            f"Conclusion '{c.claim}': {'holds' if c.holds else 'does not hold'} ({c.detail}).")
    freqs = np.geomspace(10.0, 3000.0, 300)
    _fig(res, sf.plot_bode(freqs, camp.bode(freqs, "pd")), out / "spindle_bode.png",
         "Force to primary displacement: primary, passive, active P/PD (cf. Figure 35)")
    from ..devices.spindle import max_inertial_force

    f = np.linspace(80.0, 300.0, 200)
    _fig(res, sf.plot_force_curve(f, {"1 kg, 1 µm": max_inertial_force(f, 1.0, 2e-6),
                                      "device": camp.axis.max_force(f)}),
         out / "spindle_force.png", "Maximum inertial force (cf. Figures 4 and 13)")
    import control

    _fig(res, sf.plot_poles(control.poles(camp.axis.eq51())), out / "spindle_eq51_poles.png",
         "Voltage to PEA displacement, eq. 51: one real pole and a complex pair (cf. "
         "Figure 25)")
    t4 = camp.run("pd", 4, keep_series=True)
    _fig(res, sf.plot_test(t4, camp.spec.protocol.analysis_window_s),
         out / "spindle_pd_test4.png", "P/PD test 4 (80 + 300 Hz): time, FFT, PEA (cf. "
         "Figures 39 and 42)")
    return res


def spindle_benches(profile: str, out: Path) -> ExperimentResult:
    from ..scenarios.spindle.bench import all_rows

    res = ExperimentResult("spindle-benches",
                           "Spindle platform benches: digital twins (Chapter 5)")
    rows = all_rows()
    res.numbers += rows
    res.mismatches.append(_high_bench_mismatch([r for r in rows if r["bench"] == "high"]))
    coupling = coupling_mismatch(rows)
    if coupling:
        res.mismatches.append(coupling)
    return res


def coupling_mismatch(rows) -> str | None:
    """The low bench's coupling rows that the twin contains far better than measured
    (closed loop under half the thesis's, by more than the tolerance), stated from the
    rows; ``None`` when there are none, so the statement cannot outlive its cause."""
    bad = [r for r in rows if r.quantity == "closed loop" and r["bench"] == "low (coupling)"
           and r.thesis - r.ours > r.tolerance and r.ours < 0.5 * r.thesis]
    if not bad:
        return None
    where = "; ".join(f"{r['axis'].upper()} test {r['test']} at {r['volts']:g} V: measured "
                      f"{r.thesis:.1f} µm, twin {r.ours:.2f} µm" for r in bad)
    return (f"Low bench, coupling tests the twin contains far better than measured ({where}): "
            "its coupling is one force per volt, not the thesis's 'force limitation ... "
            "and the mechanical scheme of the structure'.")


def _high_bench_mismatch(rows) -> str:
    """The high bench's differences, in numbers computed from its rows."""
    from ..scenarios.spindle.bench import readings

    pairs = readings(rows)
    th_ol = np.array([ol.thesis for _, ol, _ in pairs])
    tw_ol = np.array([ol.ours for _, ol, _ in pairs])
    worst = np.max(np.abs(tw_ol - th_ol) / np.maximum(th_ol, 0.3))
    # containment where the reading is above one sensor step
    both = [(1 - cl.thesis / ol.thesis, 1 - cl.ours / ol.ours) for _, ol, cl in pairs
            if ol.thesis >= 0.3 and ol.ours >= 0.3]
    th, tw = (100 * np.array(x) for x in zip(*both, strict=True))
    # side peaks, one per test and controller: multi-frequency tests against single ones
    lines = {}
    for c, _, _ in pairs:
        key = (c["axis"], c["test"], c["controller"])
        lines[key] = lines.get(key, 0) + 1
    peak = {(r["axis"], r["test"], r["controller"]): r for r in rows
            if r.quantity == "side peak"}
    peak_hz = {(r["axis"], r["test"], r["controller"]): r.ours for r in rows
               if r.quantity == "side peak frequency"}
    top_key = max((k for k in peak if lines[k] > 1), key=lambda k: peak[k].ours)
    axis, test, ctrl = top_key
    other = peak.get((axis, test, "pd" if ctrl == "p" else "p"))
    single = max(peak[k].ours for k in peak if lines[k] == 1)
    top_um, top_hz = peak[top_key].ours, peak_hz[top_key]
    return (f"High bench: two structural modes per axis (calibrated) leave the open-loop "
            f"readings off by up to {100 * worst:.0f} % (Tables 10-11 repeat one reading "
            f"up to 2x apart); the closed loops follow the saturation trend but contain "
            f"less than measured in {int(np.sum(tw < th))} of {len(th)} rows (mean "
            f"{np.mean(tw):.0f} % against the thesis's {np.mean(th):.0f} %). Side peaks: "
            f"the twin's multi-frequency tests make intermodulation lines (largest "
            f"{top_um:.2f} µm at {top_hz:.0f} Hz, {axis.upper()} test {test} with "
            f"{ctrl.upper()}"
            + (f"; {other.ours:.2f} µm with {other['controller'].upper()}" if other else "")
            + f"), but its single-frequency tests stay below {single:.2f} µm, where the "
            f"thesis's P made a new peak in X test 5.")


# --- workpiece holder -------------------------------------------------------------------
def awh(profile: str, out: Path) -> ExperimentResult:
    from ..scenarios.awh.campaign import AWHCampaign
    from ..scenarios.awh.compare import compare, thesis_tables
    from . import awh_figures as af

    res = ExperimentResult("awh", "Active workpiece holder: steps and tests 1-10 (§4.3)")
    camp = AWHCampaign()
    rows = compare(camp.run_all())
    res.numbers += rows
    data = thesis_tables()
    steps = data.get("steps", {})
    for axis in ("z", "theta_x", "theta_y"):
        st = camp.run_step(axis, keep_series=axis == "theta_y")
        target = steps.get(axis, {}).get("settling_time_s")
        res.numbers.append(Comparison({"subject": "steps", "axis": axis}, "2 % settling",
                                      target, st.settling_time_s, "s",
                                      data["tolerance"]["settling_s"] if target else None,
                                      source=data["source"]["steps"]))
        if st.result is not None:
            _fig(res, af.plot_step(st), out / f"awh_step_{axis}.png",
                 f"Step on {axis} (cf. Figures 47-49)")
    _awh_device_numbers(res, camp, out)
    t5 = camp.run_test(5, keep_series=True)
    _fig(res, af.plot_test(t5, camp.spec.protocol.analysis_window_s), out / "awh_test5.png",
         "Test 5 (1 kHz, tilt pattern): DOFs and actuators, OL and CL (cf. Figure 50)")
    rj = camp.spec.controller.rejection
    res.notes.append(
        f"The rejection PID's containment floor ({100 * rj.min_containment:.0f} %) and "
        f"peak-sensitivity bound (Ms {rj.max_sensitivity:g}) are calibrated to Figure 46b's "
        "low-pass curve (58 % at 100 Hz, 28 % at 1 kHz), so that curve is a calibration; "
        "the curve without hysteresis and Tables 3-4 are predictions.")
    def ol(table, signal):
        return find(rows, "open loop", table=table, test=10, freq_hz=700.0, signal=signal)

    z700, a700, b700 = ol(3, "z"), ol(4, "A"), ol(4, "B")
    z1k = [c for c in rows if c.quantity == "containment" and c["table"] == 3
           and c["freq_hz"] == 1000.0 and c["signal"] == "z"]

    def span(vals, fmt):
        lo, hi = format(min(vals), fmt), format(max(vals), fmt)
        return lo if lo == hi else f"{lo}-{hi}"
    res.mismatches.append(
        "Table 3's 700 Hz rows of test 10 contradict the thesis's own Table 4 through T^-1 "
        f"(z {z700.thesis:.2f} µm is Table 4's B value; the pattern 0 / -1.5 / +3 kN "
        f"gives z {z700.ours:.2f} µm). Table 4's 700 Hz A and B open loops differ by "
        f"{100 * a700.relative_difference:+.0f} % and {100 * b700.relative_difference:+.0f} "
        "%: the tilt mode "
        "calibrated to the 1 kHz rows amplifies this mixed pattern above its static value, "
        "where the thesis's rows sit near it. The z mode is contained "
        f"{span([c.ours for c in z1k], '.0f')} % at 1 kHz against the "
        f"thesis's {span([c.thesis for c in z1k], 'g')} %: the floor binds "
        "on the tilt mode, which leaves the z loop more margin than the thesis's.")
    return res


def _awh_device_numbers(res: ExperimentResult, camp, out: Path) -> None:
    """Workspace, scheme gap, coupling Bode (Figure 43) and containment curve (46b)."""
    from ..scenarios.awh.compare import thesis_tables
    from ..scenarios.awh.tuning import containment_curve
    from . import awh_figures as af

    dev = camp.awh
    z, tx, ty = dev.workspace.half_ranges
    for label, claim, ours in (("z range", "awh_workspace_z", z * 1e6),
                               ("theta_x range", "awh_workspace_theta_x", tx * 1e6),
                               ("theta_y range", "awh_workspace_theta_y", ty * 1e6)):
        res.numbers.append(_claimed("workspace (READING-NOTES labels)", label, claim, ours))
    freqs = np.geomspace(10, 10_000, 300)
    res.numbers.append(_claimed("full vs simplified scheme (Figure 16)", "largest gap",
                                "awh_scheme_gap", dev.scheme_difference_db(freqs)))
    mag, ph = dev.coupling_bode(freqs)
    _fig(res, af.plot_coupling(freqs, mag, ph), out / "awh_coupling.png",
         "Coupling between the actuator lines (cf. Figure 43)")
    fc = np.geomspace(100, 1000, 31)
    curves = {"without hysteresis": containment_curve(dev, camp.tuning, fc, hysteresis=False),
              "with low-pass hysteresis": containment_curve(dev, camp.tuning, fc)}
    data = thesis_tables()
    f46 = data["figure46b"]
    pick = {"at_100_hz": lambda c: c[0], "at_1000_hz": lambda c: c[-1],
            "min_300_400_hz": lambda c: float(np.min(c[(fc >= 300) & (fc <= 400)]))}
    for key, curve in (("without_hysteresis", "without hysteresis"),
                       ("with_lowpass_hysteresis", "with low-pass hysteresis")):
        for point, thesis in f46[key].items():
            res.numbers.append(Comparison(
                {"subject": "Figure 46b", "curve": curve}, point.replace("_", " "), thesis,
                float(pick[point](curves[curve])), "%", data["tolerance"]["containment_pp"],
                source=data["source"]["figure46b"]))
    _fig(res, af.plot_containment(fc, curves), out / "awh_containment.png",
         "Linear containment of the rejection loop (cf. Figure 46b)")


# --- robots -----------------------------------------------------------------------------
def robots(profile: str, out: Path) -> ExperimentResult:
    from ..io.thesis import thesis_data
    from ..robotics import load_robot
    from ..robotics.identify import identify_dh, synthetic_jog
    from ..robotics.trajectories import validation_trajectories
    from ..robotics.validation import fk_validation
    from .robot_figures import plot_workspace_and_trajectories

    res = ExperimentResult("robots", "Robots: automatic DH identification and FK validation "
                                     "(Section II §3.2, §5.2)")
    from dataclasses import replace

    tool = (0.05, 0.0, 0.03)   # a tracked point off the flange axis (joint 6 must circle it)
    for ref in ("irb140", "lrmate200ic"):
        rb = load_robot(ref)
        truth = replace(rb, tool=np.asarray(tool))
        # the thesis identified from simulated (noise-free) jogs in RobotStudio
        ident = identify_dh(synthetic_jog(rb, tool=tool, noise=0.0),
                            name=f"{rb.name} (identified)")
        model = replace(ident.robot, learn=rb.learn, learn_ranges=rb.learn_ranges,
                        hold=rb.hold, trajectory_tilt=rb.trajectory_tilt)
        trs = validation_trajectories(rb)
        data = thesis_data("robots")
        table14, tol = data.get(ref, {}), data["tolerance"]
        for row in fk_validation(truth, model, trs):
            thesis = table14.get("fk_mee_um", {}).get(row["name"])
            res.numbers.append(Comparison({"robot": rb.name, "model": "identified FK",
                                           "trajectory": row["name"]}, "MEE", thesis,
                                          row["mee_mm"] * 1e3, "µm", tol["fk_mee_um"],
                                          tol["mode"], table14.get("source", "")))
        _fig(res, plot_workspace_and_trajectories(rb, trs), out / f"robot_{ref}.png",
             f"{rb.name}: workspace and the four validation trajectories (cf. Figure 101)")
    res.notes.append("The identified models reproduce the catalog DH tables (Tables 13 and "
                     "18) through the FK; the LR Mate's Table 14 counterpart is not printed.")
    return res


# --- learned IK -------------------------------------------------------------------------
def ik(profile: str, out: Path) -> ExperimentResult:
    from ..ik.api import baseline_layers, build_model, evaluate_model
    from ..ik.dataset import make_dataset
    from ..ik.search import run_search
    from ..ik.thesis import scheme_name, side_by_side, thesis_results
    from ..ik.training import TrainConfig
    from ..io.thesis import thesis_data
    from ..robotics import load_robot

    # quick: the default small layers, no search; full: the thesis's data set and
    # training length with a GA search of 10 trials per network (100 iterations each,
    # median pruning, the default layers as the first trial): 83 min on 2 cores, shared.
    # The thesis gives no GA population or generation count, only its ~70 h; a bigger
    # search is `mechacell ik train --search ga --trials N`.
    n, epochs, trials, search_epochs = ((2000, 200, 0, 0) if profile == "quick"
                                        else (10_000, 1000, 10, 100))
    res = ExperimentResult("ik", "Learned inverse kinematics: sequential networks "
                                 "(Section II Ch. 4-5)")
    tol = thesis_data("ik")["tolerance"]
    for ref in ("irb140", "lrmate200ic"):
        rb = load_robot(ref)
        ds = make_dataset(rb, n=n, seed=0)
        scheme, layers = "sequential-base", None
        if trials:
            journal = out / f"ik_{ref}_{profile}_search.log"
            journal.unlink(missing_ok=True)
            search = run_search(rb, ds, scheme="sequential-base", trials=trials, workers=2,
                                storage=f"journal:{journal}", epochs=search_epochs, seed=0,
                                baseline=baseline_layers("sequential-base"))
            scheme, layers = search.scheme, search.layers
        model = build_model(scheme, len(rb.learn), layers,
                            TrainConfig(epochs=epochs, seed=0))
        model.fit(ds)
        m = evaluate_model(model, rb, ds)
        published = thesis_results(ref, scheme_name(model))
        tables = side_by_side(m, published)
        test = next(r for r in tables["parts"] if r["part"] == "test")
        case = {"robot": rb.name, "scheme": scheme_name(model)}
        res.numbers.append(Comparison(case | {"part": "test"}, "MSE", test["thesis_mse_rad2"],
                                      test["mse_rad2"], "rad²", tol["mse_rad2"], tol["mode"],
                                      published["sources"]["parts"]))
        for r in tables["trajectories"]:
            res.numbers.append(Comparison(case | {"trajectory": r["name"]}, "MAE",
                                          r["thesis_mae_mm"], r["mae_mm"], "mm",
                                          tol["mae_mm"], tol["mode"],
                                          published["sources"]["trajectories"]))
        how = "GA search" if trials else "no search"
        res.notes.append(f"{rb.name}: {scheme} with layers {layers or 'default'} ({how}).")
    budget = (f"GA search of {trials} trials per network ({search_epochs} iterations each, "
              "2 workers)" if trials else "no layer search")
    res.notes.append(f"{profile} profile: {n} samples, {budget}, final training {epochs} "
                     "iterations; the thesis's numbers are goals to beat, so 'pass' means "
                     "at or below them.")
    return res


# --- beyond the thesis: chatter --------------------------------------------------------
def chatter(profile: str, out: Path) -> ExperimentResult:
    """The spindle platform's lobes with the device absent, passive and active: what it
    buys in depth of cut (numbers of mechacell's only, not counted in the thesis tally)."""
    from ..machining import rpm_grid
    from ..machining.files import default_process
    from ..machining.gain import device_gain
    from ..machining.timedomain import simulate_milling
    from ..scenarios.spindle.campaign import SpindleCampaign
    from ..scenarios.spindle.chatter import spindle_structures
    from . import chatter_figures as cf

    res = ExperimentResult("chatter", "Beyond the thesis: chatter on the spindle platform")
    process = default_process("spindle-demo")
    rpm = rpm_grid("1500:6000:150" if profile == "quick" else "1000:8000:50")
    campaign = SpindleCampaign()
    structures = spindle_structures(("pd", "cascade"), campaign)
    gains = device_gain(structures, process, rpm, "sdm")
    for name, lob in gains.lobes.items():
        case = {"subject": "spindle platform", "configuration": name}
        res.numbers.append(Comparison(case, "lowest critical depth", None,
                                      lob.min_critical_depth_m * 1e3, "mm"))
        speed, depth = lob.best_pocket
        res.numbers.append(Comparison(case, f"best pocket (at {speed:.0f} rpm)", None,
                                      depth * 1e3, "mm"))
        if name in gains.active:
            res.numbers.append(Comparison(case, "gain in lowest depth over passive", None,
                                          gains.gain(name), "×"))
    # the border checked in time, 10 % either side, at the active designs' lowest points
    agree, tried = 0, 0
    for name in gains.active:
        lob = gains.lobes[name]
        for k in np.argsort(lob.critical_depth_m)[:2]:
            for f in (0.9, 1.1):
                run = simulate_milling(structures[name], process, float(lob.rpm[k]),
                                       f * float(lob.critical_depth_m[k]))
                agree += run.chatter == (f > 1)
                tried += 1
    res.numbers.append(Comparison({"subject": "spindle platform"},
                                  "time-domain checks agreeing with the border", None,
                                  100.0 * agree / tried, "%"))
    res.numbers += _whole_loop_numbers(gains, process, campaign)
    _fig(res, cf.plot_lobes(gains.lobes, "Spindle platform: stable below each curve"),
         out / "chatter_spindle_lobes.png", "Lobes with the device absent, passive and "
         "active (P/PD, cascade), full discretization")
    res.notes.append(
        f"Process: {process.tool.teeth} teeth, {process.tool.diameter_m * 1e3:g} mm, "
        f"ae/D = {process.immersion:g}, {process.milling}-milling, "
        f"{process.cutting.source.split(':')[0]} (data/machining/processes/"
        "spindle-demo.toml, chosen: the thesis names no cut); speeds "
        f"{rpm[0]:.0f}-{rpm[-1]:.0f} rpm. The lobes are the linear border: the stack's "
        "stroke, voltage and current limits are not in them; the whole loop's numbers "
        "(at the P/PD lobes' lowest speed) have them, with the hysteresis and the noise. "
        "The workpiece holder is the workpiece side with the tool's axis horizontal (the "
        "cut's normal along its z). See docs/chatter.md.")
    res.notes += [n.text for n in gains.notes]
    return res


def _whole_loop_numbers(gains, process, campaign) -> list:
    """The spindle platform's whole loop at the P/PD lobes' lowest speed (where chatter
    starts and where the first limit is hit), and the workpiece holder's zeroth-order
    floors (how far it is from chatter at any speed)."""
    from ..machining.device_milling import loop_border
    from ..machining.stability import zoa_floor
    from ..scenarios.awh.campaign import AWHCampaign
    from ..scenarios.awh.chatter import awh_structures
    from ..scenarios.spindle.chatter import spindle_milling_loop

    lob = gains.lobes["active (pd)"]
    k = int(np.argmin(lob.critical_depth_m))
    speed, depth = float(lob.rpm[k]), float(lob.critical_depth_m[k])
    out = []
    for conf in ("passive", "active"):
        b = loop_border(spindle_milling_loop(campaign, conf, "pd"), process, speed, 3 * depth)
        case = {"subject": "spindle platform, whole loop", "configuration": conf,
                "rpm": round(b.rpm)}
        if np.isfinite(b.critical_depth_m):
            out.append(Comparison(case, "chatter from", None, b.critical_depth_m * 1e3,
                                  "mm"))
        if np.isfinite(b.first_limit_depth_m):
            out.append(Comparison(case | {"limit": b.first_limit}, "first limit at", None,
                                  b.first_limit_depth_m * 1e3, "mm"))
    for conf, s in awh_structures(AWHCampaign()).items():
        out.append(Comparison({"subject": "workpiece holder", "configuration": conf},
                              "zeroth-order floor (any speed)", None,
                              zoa_floor(s, process)[0] * 1e3, "mm"))
    return out


EXPERIMENTS = {"piezo": piezo, "spindle": spindle, "spindle-benches": spindle_benches,
               "awh": awh, "robots": robots, "ik": ik, "chatter": chatter}
