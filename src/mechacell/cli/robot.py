"""``mechacell robot``: forward kinematics, DH identification, validation, trajectories."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import typer
from rich.table import Table

from ..errors import InputError, require_int, require_positive
from ..io.files import check_new, require_suffix, write_text_new
from ._common import (
    FORCE,
    TIP,
    check_outputs,
    console,
    friendly_errors,
    parse_joints,
    print_json,
    styled,
)

app = typer.Typer(help="Serial robots: FK, DH identification, validation trajectories.",
                  no_args_is_help=True)

ROBOT_HELP = "catalog name (irb140, lrmate200ic), a robot TOML file or a URDF (.urdf)"


@app.command("fk")
@friendly_errors
def fk_cmd(robot: str = typer.Argument(..., help=ROBOT_HELP),
           tip: str = TIP,
           joints: str = typer.Option(None, help="joint values q1,q2,... [rad; mm for a "
                                      "prismatic joint]"),
           joints_file: Path = typer.Option(None, "--joints-file", help="CSV with columns "
                                            "q1..qn, a joint vector a row (units as "
                                            "--joints): its poses as CSV x,y,z,qw,qx,qy,qz "
                                            "[mm], the columns ik solve --poses reads"),
           out: Path = typer.Option(None, help="with --joints-file: write the poses CSV "
                                    "here (default: stdout)"),
           force: bool = FORCE,
           json_out: bool = typer.Option(False, "--json", help="print one JSON object")):
    """Forward kinematics of a joint vector (tool position, rotation and quaternion), or
    of every row of --joints-file at once."""
    from ..robotics import load_robot, rotation_to_quaternion
    from ..robotics.joints_file import (
        POSE_COLUMNS,
        pose_rows,
        poses_csv,
        read_joints,
        require_within_limits,
    )

    if (joints is None) == (joints_file is None):
        raise InputError("give exactly one of --joints or --joints-file")
    if out is not None and joints_file is None:
        raise InputError("--out is for --joints-file (one pose prints)")
    if out is not None:
        check_new(require_suffix(out, ".csv", "CSV"), overwrite=force)
    rb = load_robot(robot, tip)
    if joints_file is not None:
        rows = pose_rows(rb.fk(read_joints(joints_file, rb)))
        if out is not None:
            write_text_new(out, poses_csv(rows), overwrite=force)
        if json_out:
            print_json({"robot": rb.name, "n": len(rows),
                        **({"out": str(out)} if out is not None else
                           {"columns": list(POSE_COLUMNS), "poses": rows.tolist()})})
        elif out is None:
            sys.stdout.write(poses_csv(rows))
        else:
            console.print(f"wrote {out}: {len(rows)} poses of {rb.name}")
        return
    q = parse_joints(joints, rb, "--joints")
    require_within_limits(rb, q)
    t = rb.fk(q[None])[0]
    res = {"position_mm": (t[:3, 3] * 1e3).tolist(), "rotation": t[:3, :3].tolist(),
           "quaternion": rotation_to_quaternion(t[None, :3, :3])[0].tolist()}
    if json_out:
        print_json(res)
        return
    console.print(f"{rb.name}: position [mm] {np.round(res['position_mm'], 4).tolist()}")
    console.print(f"quaternion [w, x, y, z] {np.round(res['quaternion'], 6).tolist()}")


def _dh_table(rb, title):
    table = Table(title=title)
    for col in ("joint", "theta offset [rad]", "d [mm]", "a [mm]", "alpha [rad]"):
        table.add_column(col, justify="right")
    for k in range(rb.n_joints):
        table.add_row(str(k + 1), f"{rb.theta_offset[k]:.6f}", f"{rb.d[k] * 1e3:.4f}",
                      f"{rb.a[k] * 1e3:.4f}", f"{rb.alpha[k]:.6f}")
    return table


@app.command("identify-dh")
@friendly_errors
def identify_cmd(jog: Path = typer.Argument(..., help="jog CSV: joint, q1..qn [rad], x,y,z [mm]"),
                 out: Path = typer.Option(None, help="write the identified robot TOML here"),
                 force: bool = typer.Option(False, help="replace --out if it exists"),
                 min_samples: int = typer.Option(10, help="least samples per joint jog "
                                                 "(fewer than 100 get a warning with the "
                                                 "expected accuracy)"),
                 min_sweep: float = typer.Option(0.5, help="least swept angle per joint [rad]"),
                 json_out: bool = typer.Option(False, "--json", help="print one JSON object")):
    """Identify a DH model from joint-by-joint jog measurements."""
    from ..robotics import robot_to_toml
    from ..robotics.identify import identify_dh, read_jog

    if out is not None:
        check_new(require_suffix(out, ".toml", "a robot file"), overwrite=force)
    ident = identify_dh(read_jog(jog), name=f"identified from {jog.name}",
                        min_samples=min_samples, min_sweep=min_sweep)
    rb = ident.robot
    result = {"dh": [{"theta_offset": float(rb.theta_offset[k]), "d_mm": float(rb.d[k] * 1e3),
                      "a_mm": float(rb.a[k] * 1e3), "alpha": float(rb.alpha[k])}
                     for k in range(rb.n_joints)],
              "base": rb.base.tolist(), "pairs": [p.__dict__ for p in ident.pairs],
              "warnings": ident.warnings, "jog_rms_mm_geometric": ident.rms_before * 1e3,
              "jog_rms_mm_calibrated": ident.rms_after * 1e3,
              "expected_error_mm": {k: v * 1e3 for k, v in ident.expected_error.items()}}
    if out is not None:
        write_text_new(out, robot_to_toml(rb, f"Identified by mechacell from {jog.name}.\n"
                                              "Limits are placeholders: set the robot's own."),
                       overwrite=force)
        result["out"] = str(out)
    if json_out:
        print_json(result)
        return
    console.print(_dh_table(rb, f"DH identified from {jog.name}"))
    for p in ident.pairs:
        console.print(f"axes {p.joints[0]}-{p.joints[1]}: {p.case}, {p.angle_deg:.4f} deg, "
                      f"{p.distance_mm:.4f} mm apart")
    for w in ident.warnings:
        console.print(styled("warning:", "yellow", f" {w}"))
    console.print(f"jog residual: {result['jog_rms_mm_geometric']:.4f} mm geometric, "
                  f"{result['jog_rms_mm_calibrated']:.4f} mm calibrated")
    exp = result["expected_error_mm"]
    if exp:
        console.print(f"expected model error (rms, from the jog's noise and coverage): "
                      f"{exp['jogged']:.4f} mm within the jogged ranges, {exp['limits']:.4f} mm "
                      "over +-180 deg")
    if out is not None:
        console.print(f"wrote {out}")


@app.command("validate")
@friendly_errors
def validate_cmd(robot: str = typer.Argument(..., help=ROBOT_HELP),
                 tip: str = TIP,
                 jog: Path = typer.Option(None, help="jog CSV to identify and validate"),
                 threshold: float = typer.Option(0.06, help="largest acceptable MEE [mm]"),
                 min_samples: int = typer.Option(10, help="least samples per joint jog"),
                 out: Path = typer.Option(None, help="write the chosen model's TOML here"),
                 force: bool = typer.Option(False, help="replace --out if it exists"),
                 json_out: bool = typer.Option(False, "--json", help="print one JSON object")):
    """Validate a robot model (thesis Figure 100): MEE on the four trajectories."""
    from ..robotics import load_robot, robot_to_toml
    from ..robotics.identify import read_jog
    from ..robotics.validation import validation_workflow

    require_positive("--threshold", threshold)
    if out is not None:
        check_new(require_suffix(out, ".toml", "a robot file"), overwrite=force)
    ref = load_robot(robot, tip)
    require_int("--min-samples", min_samples, low=3)
    report = validation_workflow(ref, read_jog(jog) if jog else None, threshold_mm=threshold,
                                 min_samples=min_samples)
    model = report.pop("identified_robot", None)
    if out is not None:
        chosen = model if report["model"] == "identified" else ref
        write_text_new(out, robot_to_toml(chosen, report["decision"]), overwrite=force)
        report["out"] = str(out)
    if json_out:
        print_json(report)
        return
    console.print(f"{ref.name}: IK(FK) round trip on the trajectories within "
                  f"{report['round_trip_max_error_mm']:.2e} mm")
    if "tool_point" in report:
        tp = report["tool_point"]
        console.print(f"tool point {np.round(tp['offset_mm'], 3).tolist()} mm in the last "
                      f"frame ({tp['source']}; the reference at that point is "
                      f"{tp['jog_rms_mm']:.4f} mm rms from the jog)")
    if "mee" in report:
        table = Table(title="FK model error (cf. thesis Table 14)")
        for col in ("path", "MEE [mm]", "low", "high"):
            table.add_column(col, justify="right")
        for r in report["mee"]:
            table.add_row(r["name"], f"{r['mee_mm']:.4f}", f"{r['low_change_pct']:+.1f} %",
                          f"{r['high_change_pct']:+.1f} %")
        console.print(table)
    for w in report.get("identification", {}).get("warnings", []):
        console.print(styled("warning:", "yellow", f" {w}"))
    console.print(report["decision"])


@app.command("trajectories")
@friendly_errors
def trajectories_cmd(robot: str = typer.Argument(..., help=ROBOT_HELP),
                     tip: str = TIP,
                     plot: Path = typer.Option(..., help="PNG of the workspace and paths"),
                     force: bool = FORCE,
                     json_out: bool = typer.Option(False, "--json",
                                                   help="print one JSON object")):
    """The four validation trajectories, placed and solved, drawn over the workspace."""
    check_outputs(force, plots=[plot])
    from ..report.figures import save
    from ..report.robot_figures import plot_workspace_and_trajectories
    from ..robotics import load_robot
    from ..robotics.trajectories import validation_trajectories

    rb = load_robot(robot, tip)
    trs = validation_trajectories(rb)
    save(plot_workspace_and_trajectories(rb, trs), plot, overwrite=force)
    rows = [{"name": t.name, "level": t.level, "points": int(t.points.shape[0]),
             "center_mm": (t.points.mean(axis=0) * 1e3).tolist(),
             "extent_mm": (np.ptp(t.points, axis=0) * 1e3).tolist()} for t in trs]
    if json_out:
        print_json({"robot": rb.name, "trajectories": rows, "plot": str(plot)})
        return
    for r in rows:
        console.print(f"{r['name']:10s} {r['level']:8s} {r['points']:4d} points, extent "
                      f"{np.round(r['extent_mm'], 1).tolist()} mm")
    console.print(f"wrote {plot}")


@app.command("import-urdf")
@friendly_errors
def import_urdf_cmd(urdf: Path = typer.Argument(..., help="URDF file of a serial robot"),
                    out: Path = typer.Option(..., help="robot TOML to write"),
                    tip: str = typer.Option(None, help="the tool link (default: the only "
                                            "leaf of the tree)"),
                    name: str = typer.Option(None, help="the robot's name (default: the "
                                             "URDF's)"),
                    force: bool = FORCE,
                    json_out: bool = typer.Option(False, "--json", help="print one JSON object")):
    """Convert a URDF chain to a DH robot file (base and tool frames kept; the residual
    against the URDF's own chain is reported). Every robot argument also takes a .urdf."""
    from ..robotics import robot_to_toml
    from ..robotics.urdf import read_urdf

    check_new(require_suffix(out, ".toml", "a robot file"), overwrite=force)
    imp = read_urdf(urdf, tip=tip, name=name)
    write_text_new(out, robot_to_toml(imp.robot, f"Converted by mechacell from {urdf.name}, "
                                                 f"{imp.root} -> {imp.tip}.\nDH residual "
                                                 f"{imp.residual_m * 1e3:.2g} mm over 256 "
                                                 "random configurations."), overwrite=force)
    doc = {**imp.as_dict(), "out": str(out)}
    if json_out:
        print_json(doc)
        return
    console.print(_dh_table(imp.robot, f"{imp.robot.name}: {imp.root} -> {imp.tip}"))
    console.print(f"joints: {', '.join(imp.joints)}; {'; '.join(imp.pairs)}")
    console.print(f"DH residual against the URDF's chain: {doc['dh_residual_mm']:.2g} mm, "
                  f"{doc['dh_residual_deg']:.2g} deg; wrote {out}")


@app.command("export-urdf")
@friendly_errors
def export_urdf_cmd(robot: str = typer.Argument(..., help=ROBOT_HELP),
                    tip: str = TIP,
                    out: Path = typer.Option(..., help="URDF file to write"),
                    force: bool = FORCE,
                    json_out: bool = typer.Option(False, "--json", help="print one JSON object")):
    """Write a robot's kinematic chain as URDF (base_link, link1..n, tool0)."""
    from ..robotics import load_robot
    from ..robotics.urdf import read_urdf, robot_to_urdf

    check_new(require_suffix(out, ".urdf", "URDF"), overwrite=force)
    rb = load_robot(robot, tip)
    write_text_new(out, robot_to_urdf(rb), overwrite=force)
    back = read_urdf(out).robot
    q = np.random.default_rng(0).uniform(rb.limits[:, 0], rb.limits[:, 1], (256, rb.n_joints))
    diff = float(np.max(np.abs(back.fk(q) - rb.fk(q))))
    doc = {"out": str(out), "joints": rb.n_joints, "round_trip_max_diff": diff}
    if json_out:
        print_json(doc)
        return
    console.print(f"wrote {out}: {rb.n_joints} joints; read back, its FK equals the robot's "
                  f"to {diff:.2g} (m and rotation entries)")
