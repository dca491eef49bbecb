"""``mechacell cell``: the robot-held spindle as one structure at a pose."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import typer
from rich.table import Table

from ..errors import InputError
from ..io.files import require_suffix
from ._common import FORCE, check_outputs, console, friendly_errors, parse_floats, print_json

app = typer.Typer(help="The cell as one machine: a robot-held spindle whose structure "
                       "changes with the pose.", no_args_is_help=True)


def _spindle_modes(tool: Path | None):
    """The spindle and tool's own modes (``--tool``), or ``None``."""
    from ..structures import ModalStructure, load_structure

    if tool is None:
        return None
    spindle = load_structure(tool)
    if not isinstance(spindle, ModalStructure):
        raise InputError(f"--tool {tool}: give the spindle's modes ([[mode]]), not an FRF")
    return spindle


#: the options every cell command takes for the arm: its links' inertias and the tool
#: frame's mount
_INERTIAS = typer.Option(None, help="the links' masses and inertias (TOML [[link]] name, "
                         "mass_kg, com_m, inertia_kgm2) in place of the URDF's")
_TOOL_RPY = typer.Option("0,0,0", help="the tool frame (the load point's) turned from the "
                         "tip's: roll,pitch,yaw [deg] (its z is the spindle's axis)")


def _arm(urdf: Path, tip: str, offset_mm: str, inertias: Path | None, tool_rpy_deg: str):
    """The arm the cell commands' flags describe (:class:`~mechacell.cell.ArmDynamics`)."""
    from ..cell import ArmDynamics

    deg = parse_floats(tool_rpy_deg, "--tool-rpy-deg")
    if deg.size != 3:
        raise InputError(f"--tool-rpy-deg needs 3 angles roll,pitch,yaw [deg], got "
                         f"{tool_rpy_deg!r}")
    return ArmDynamics.from_urdf(urdf, tip, _offset(offset_mm), inertias, np.radians(deg))


def _offset(text: str) -> np.ndarray:
    mm = parse_floats(text, "--offset-mm")
    if mm.size != 3:
        raise InputError(f"--offset-mm needs 3 values x,y,z [mm], got {text!r}")
    return mm * 1e-3


@app.command("structure")
@friendly_errors
def structure_cmd(urdf: Path = typer.Argument(..., help="the arm's URDF (with inertias)"),
                  tip: str = typer.Option(..., help="the link or frame holding the spindle"),
                  stiffness: Path = typer.Option(..., help="joint-stiffness file (TOML: "
                                                 "[[joint]] name, stiffness_nm_per_rad; "
                                                 "damping_ratio)"),
                  joints: str = typer.Option(..., help="the pose q1,q2,... [rad]"),
                  offset_mm: str = typer.Option("0,0,0", help="the tool point from the tip, "
                                                "in its axes [mm]"),
                  inertias: Path = _INERTIAS,
                  tool_rpy_deg: str = _TOOL_RPY,
                  feed_angle_deg: float = typer.Option(0.0, help="the feed's angle from the "
                                                       "tip frame's x about its z [deg]"),
                  tool: Path = typer.Option(None, "--tool", "--spindle", help="the spindle "
                                            "and tool's own modes (structure TOML, x and y "
                                            "of the tip frame)"),
                  out: Path = typer.Option(None, help="write the structure here (TOML): "
                                           "chatter lobes, simulate and the devices read it"),
                  process_file: Path = typer.Option(None, "--process", help="a process file "
                                                    "(TOML): adds the mode-coupling depth "
                                                    "and the mean force's direction"),
                  rpm: float = typer.Option(None, help="with --process: the critical depth "
                                            "at this speed [rpm]"),
                  method: str = typer.Option("zoa", help="with --rpm: the lobes' method, zoa "
                                             "or sdm"),
                  force: bool = FORCE,
                  json_out: bool = typer.Option(False, "--json", help="print one JSON object")):
    """The tool point at a pose: the arm's modes (pinocchio's mass matrix and Jacobian, the
    joints' springs), its static compliance, and the structure in the cutting plane with
    the spindle's modes added; with a process, its chatter there (docs/cell.md)."""
    from ..cell import (
        arm_modes,
        chatter_of,
        load_joint_stiffness,
        plane_stiffness,
        structure_at,
        tool_compliance,
    )
    from ..structures import structure_toml

    if out is not None:
        require_suffix(out, ".toml", "a structure file")
    check_outputs(force, files=[out])
    if not math.isfinite(feed_angle_deg):
        raise InputError(f"--feed-angle-deg must be finite, got {feed_angle_deg!r}")
    if rpm is not None and process_file is None:
        raise InputError("--rpm needs --process (the cut whose depth it is)")
    if rpm is not None and not (math.isfinite(rpm) and rpm > 0):
        raise InputError(f"--rpm must be a finite number > 0, got {rpm!r}")
    if method not in ("zoa", "sdm"):
        raise InputError(f"--method must be zoa or sdm, got {method!r}")
    arm = _arm(urdf, tip, offset_mm, inertias, tool_rpy_deg)
    k = load_joint_stiffness(stiffness, arm.joint_names)
    q = parse_floats(joints, "--joints")
    spindle = _spindle_modes(tool)
    s = structure_at(arm, k, q, feed_angle=math.radians(feed_angle_deg), tool=spindle,
                     name=f"{urdf.stem} at the pose")
    modes = arm_modes(arm, k, q)
    c = tool_compliance(arm, k, q)
    cut_process = None
    if process_file is not None:
        from ..machining.files import load_process

        cut_process = load_process(process_file)
    plane = plane_stiffness(arm, k, q, feed_angle=math.radians(feed_angle_deg),
                            process=cut_process)
    doc = {"joints": list(arm.joint_names), "pose_rad": q.tolist(),
           "arm_modes_hz": modes.freq_hz.tolist(),
           "compliance_um_per_n": (c * 1e6).tolist(),
           "stiffness_n_per_um_along_tool_axes": (1e-6 / np.diag(c)).tolist(),
           "cutting_plane": plane.as_dict(),
           "modes": [{"freq_hz": m.freq_hz, "damping": m.damping, "mass_kg": m.mass_kg,
                      "direction": list(m.unit)} for m in s.modes]}
    cut = None
    if cut_process is not None:
        cut = chatter_of(s, plane, cut_process, rpm=rpm, method=method)
        doc["chatter"] = cut.as_dict()
    if out is not None:
        from ..io.files import write_text_new

        comments = [f"mechacell cell structure: {urdf.name} to {tip} at q = {q.tolist()} "
                    f"rad, feed {feed_angle_deg:g} deg from the tip's x; joints from "
                    f"{stiffness.name}" + (f", spindle from {tool.name}" if tool else "")]
        doc["out"] = str(write_text_new(out, structure_toml(s, comments), overwrite=force))
    if json_out:
        print_json(doc)
        return
    tab = Table(title=f"{urdf.stem} to {tip}: the tool point at the pose")
    for col in ("mode", "f [Hz]", "ζ", "mass [kg]", "direction (feed, normal)"):
        tab.add_column(col, justify="right")
    for i, m in enumerate(s.modes):
        tab.add_row(str(i + 1), f"{m.freq_hz:.1f}", f"{m.damping:.3f}", f"{m.mass_kg:.4g}",
                    f"({m.unit[0]:+.3f}, {m.unit[1]:+.3f})")
    console.print(tab)
    kx, ky, kz = doc["stiffness_n_per_um_along_tool_axes"]
    console.print(f"static stiffness along the tip's x, y, z: {kx:.3g}, {ky:.3g}, {kz:.3g} "
                  "N/µm" + (f"; wrote {doc['out']}" if out is not None else ""))
    if cut is not None:
        c = doc["chatter"]
        couple = ("no mode coupling" if c["mode_coupling_depth_mm"] is None else
                  f"mode coupling from {c['mode_coupling_depth_mm']:.3g} mm "
                  f"({c['mode_coupling_hz']:.1f} Hz)")
        at = ("" if rpm is None else f"no chatter at any depth at {rpm:g} rpm; "
              if c["critical_depth_mm"] is None else
              f"critical depth {c['critical_depth_mm']:.3g} mm at {rpm:g} rpm "
              f"({c['chatter_hz']:.1f} Hz, overlap {c['overlap']:g}); ")
        console.print(at + couple)


@app.command("identify-stiffness")
@friendly_errors
def identify_stiffness_cmd(
        deflections: Path = typer.Argument(..., help="deflection CSV: the joints (named as "
                                           "in the URDF) [rad], fx_n,fy_n,fz_n "
                                           "[,mx_nm,my_nm,mz_nm], dx_um,dy_um,dz_um "
                                           "[,rx_urad,ry_urad,rz_urad], base frame"),
        robot: Path = typer.Option(..., "--robot", help="the arm's URDF"),
        tip: str = typer.Option(..., help="the link or frame the load is applied through"),
        offset_mm: str = typer.Option("0,0,0", help="where the load is applied and the "
                                      "displacement measured, from the tip [mm]"),
        inertias: Path = _INERTIAS,
        tool_rpy_deg: str = _TOOL_RPY,
        damping_ratio: float = typer.Option(None, help="the arm modes' damping ratio to write "
                                            "(a static test measures none)"),
        out: Path = typer.Option(..., help="joint-stiffness file to write (TOML): cell "
                                 "structure and cell plan read it"),
        force: bool = FORCE,
        json_out: bool = typer.Option(False, "--json", help="print one JSON object")):
    """The joints' stiffnesses from static deflections at several poses: least squares on
    the joint compliances, each with its standard deviation (docs/cell.md). Measure the
    rotations too where you can: they carry the wrist."""
    from ..cell import identify_arm_stiffness, read_deflections, stiffness_toml
    from ..io.files import write_text_new

    require_suffix(out, ".toml", "a joint-stiffness file")
    check_outputs(force, files=[out])
    if damping_ratio is not None and not (math.isfinite(damping_ratio)
                                          and 0 < damping_ratio < 1):
        raise InputError(f"--damping-ratio must be in (0, 1), got {damping_ratio!r}")
    arm = _arm(robot, tip, offset_mm, inertias, tool_rpy_deg)
    data = read_deflections(deflections, arm.joint_names)
    fit = identify_arm_stiffness(arm, data)
    comments = [f"mechacell cell identify-stiffness: {robot.name} to {tip}, "
                f"{fit.measurements} measurements of {deflections.name}; residual "
                f"{fit.residual_rms_m * 1e6:.3g} um rms"
                + ("" if fit.residual_rms_rad is None
                   else f", {fit.residual_rms_rad * 1e6:.3g} urad rms"),
                "std_nm_per_rad: each stiffness's standard deviation from the fit"]
    if damping_ratio is None:
        comments.append("damping_ratio not measured (a static test): the reader's default "
                        "0.05 applies until tap tests give it")
    doc = fit.as_dict(arm.joint_names)
    doc["out"] = str(write_text_new(out, stiffness_toml(fit, arm.joint_names,
                                                        damping_ratio=damping_ratio,
                                                        comments=comments),
                                    overwrite=force))
    if json_out:
        print_json(doc)
        return
    tab = Table(title=f"{robot.stem}: joint stiffness from {fit.measurements} deflections")
    for col in ("joint", "k [N m/rad]", "± std", "± %"):
        tab.add_column(col, justify="right")
    for j in doc["joints"]:
        k, s = j["stiffness_nm_per_rad"], j["std_nm_per_rad"]
        tab.add_row(j["name"], f"{k:.4g}", f"{s:.2g}", f"{100 * s / k:.2g}")
    console.print(tab)
    console.print(f"residual {doc['residual_rms_um']:.3g} µm rms"
                  + ("" if fit.residual_rms_rad is None
                     else f", {doc['residual_rms_urad']:.3g} µrad rms")
                  + f"; wrote {doc['out']}")


_PATH_COLUMNS = ("x_mm", "y_mm", "z_mm", "axis_x", "axis_y", "axis_z", "feed_x", "feed_y",
                 "feed_z")


@app.command("plan")
@friendly_errors
def plan_cmd(urdf: Path = typer.Argument(..., help="the arm's URDF (with inertias)"),
             path: Path = typer.Option(..., "--path", help="toolpath CSV: x_mm,y_mm,z_mm, "
                                       "axis_x,axis_y,axis_z (tool axis), feed_x,feed_y,"
                                       "feed_z (base frame)"),
             tip: str = typer.Option(..., help="the link or frame holding the spindle"),
             stiffness: Path = typer.Option(..., help="joint-stiffness file (TOML)"),
             process_file: Path = typer.Option(..., "--process", help="process file (TOML)"),
             rpm: float = typer.Option(..., help="spindle speed [rpm]"),
             offset_mm: str = typer.Option("0,0,0", help="the tool point from the tip [mm]"),
             inertias: Path = _INERTIAS,
             tool_rpy_deg: str = _TOOL_RPY,
             rotations: int = typer.Option(36, help="samples of the rotation about the "
                                           "tool axis over a turn"),
             max_step_deg: float = typer.Option(30.0, help="largest joint move between "
                                                "points [deg]"),
             method: str = typer.Option("zoa", help="lobes: zoa (fast) or sdm"),
             tool: Path = typer.Option(None, "--tool", "--spindle", help="the spindle and "
                                       "tool's own modes (structure TOML)"),
             scheduler: str = typer.Option("local", help="where the postures' depths are "
                                           "computed: local (a Dask cluster of this "
                                           "machine's cores), serial, or tcp://HOST:PORT (a "
                                           "running Dask scheduler)"),
             workers: int = typer.Option(None, help="the local cluster's worker processes "
                                         "(default: one per core); 1 runs serially (on 2 "
                                         "cores, faster than the cluster: docs/cell.md)"),
             out: Path = typer.Option(..., help="joint trajectory CSV to write"),
             plot: Path = typer.Option(None, help="write the depth along the path here"),
             html_page: Path = typer.Option(None, "--html", help="write the plan's page "
                                            "here (self-contained HTML)"),
             force: bool = FORCE,
             json_out: bool = typer.Option(False, "--json", help="print one JSON object")):
    """The posture along a toolpath that cuts deepest: per point the tool-axis rotation
    and IK branch whose critical depth at --rpm is largest, the path's smallest one
    maximised under the joint-step bound (dynamic programming; docs/cell.md)."""
    import csv
    import io

    from ..cell import load_joint_stiffness, plan_path
    from ..io.files import write_text_new
    from ..io.measurements import read_csv_columns
    from ..machining.files import load_process

    require_suffix(out, ".csv", "CSV")
    if html_page is not None:
        require_suffix(html_page, ".html", "HTML")
    check_outputs(force, plots=[plot], files=[out, html_page])
    if method not in ("zoa", "sdm"):
        raise InputError(f"--method must be zoa or sdm, got {method!r}")
    if not (math.isfinite(max_step_deg) and 0 < max_step_deg <= 360):
        raise InputError(f"--max-step-deg must be in (0, 360], got {max_step_deg!r}")
    if not (math.isfinite(rpm) and rpm > 0):
        raise InputError(f"--rpm must be a finite number > 0, got {rpm!r}")
    cols = read_csv_columns(path, {c: c for c in _PATH_COLUMNS})
    pts = np.column_stack([cols[c] for c in _PATH_COLUMNS[:3]]) * 1e-3
    axes = np.column_stack([cols[c] for c in _PATH_COLUMNS[3:6]])
    feeds = np.column_stack([cols[c] for c in _PATH_COLUMNS[6:]])
    arm = _arm(urdf, tip, offset_mm, inertias, tool_rpy_deg)
    k = load_joint_stiffness(stiffness, arm.joint_names)
    spindle = _spindle_modes(tool)
    plan = plan_path(arm, k, pts, axes, feeds, load_process(process_file), rpm,
                     rotations=rotations, max_step=math.radians(max_step_deg),
                     method=method, tool=spindle, scheduler=scheduler,
                     workers=workers)
    text = io.StringIO()
    w = csv.writer(text, lineterminator="\n")
    w.writerow(["point", *arm.joint_names, "rotation_deg", "critical_depth_mm", "chatter_hz"])
    for i, p in enumerate(plan.chosen):
        if p is None:        # unreachable: a row of blanks keeps the points numbered
            w.writerow([i + 1, *([""] * (arm.n_joints + 3))])
            continue
        w.writerow([i + 1, *(f"{v:.9g}" for v in p.q), f"{math.degrees(p.rotation):.6g}",
                    f"{p.depth_m * 1e3:.6g}", f"{p.limiting_hz:.6g}"])
    doc = plan.as_dict() | {"joints": list(arm.joint_names),
                            "out": str(write_text_new(out, text.getvalue(),
                                                      overwrite=force))}
    if plot is not None:
        from ..report.cell_figures import plot_path_plan
        from ._common import save_plot

        save_plot(doc, "plot", plot, lambda: plot_path_plan(plan, rpm), force)
    if html_page is not None:
        from .. import __version__
        from ..report.cell_report import render_plan_page

        page = render_plan_page(plan, arm.joint_names, rpm, {
            "arm": urdf.name, "tip": tip, "joint stiffness": stiffness.name,
            "cut": process_file.name, "path": path.name, "rotations": rotations,
            "largest joint step": f"{max_step_deg:g}°", "lobes": method}, __version__)
        doc["html"] = str(write_text_new(html_page, page, overwrite=force))
    if json_out:
        print_json(doc)
        return
    fixed = doc["fixed_rotation_depth_mm"]
    console.print(f"{len(plan.chosen)} points: the path's smallest critical depth "
                  f"{doc['min_critical_depth_mm']:.3g} mm at {rpm:g} rpm, at point(s) "
                  f"{', '.join(str(i + 1) for i in plan.bottlenecks)}; the rotation held "
                  "at 0: " + ("no plan within the step" if fixed is None else
                              f"{fixed:.3g} mm") + "; the shallowest posture: "
                  f"{doc['shallowest_posture_depth_mm']:.3g} mm; wrote {out}")
    if plan.unreachable:
        console.print("unreachable (no posture within the joint limits): point(s) "
                      + ", ".join(str(i + 1) for i in plan.unreachable))
