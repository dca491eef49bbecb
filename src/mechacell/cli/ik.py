"""``mechacell ik``: data sets, training (optionally with the GA search), evaluation,
solving poses and ONNX export of learned IK models."""

from __future__ import annotations

import contextlib
import logging
import sys
import time
from pathlib import Path

import numpy as np
import typer
from rich.table import Table

from ..errors import InputError, require_int, require_positive
from ._common import TIP, console, err_console, friendly_errors, parse_joints, print_json

#: a learned joint whose test R^2 stays below this is said to have learned little (the
#: UR5's sequential networks, every joint +-2 pi: about 0)
R2_FLOOR = 0.5
#: the share of ``ik train --time-budget`` kept for evaluating and saving the model
AFTER_TRAINING_SHARE = 0.05
#: progress lines when piped (the library's own are "mechacell.ik.*")
log = logging.getLogger("mechacell.ik")

app = typer.Typer(help="Learned inverse kinematics.", no_args_is_help=True)


@app.command("dataset")
@friendly_errors
def dataset_cmd(robot: str = typer.Argument(..., help="catalog name, robot TOML file "
                                                   "or URDF (.urdf)"),
                tip: str = TIP,
                n: int = typer.Option(10_000, help="number of unique joint samples"),
                seed: int = typer.Option(0, help="random seed"),
                out: Path = typer.Option(..., help="output .npz file (not overwritten)"),
                json_out: bool = typer.Option(False, "--json", help="print one JSON object")):
    """Unique random joint samples of the learned joints, their FK poses, a 70/15/15 split."""
    from ..ik.dataset import make_dataset
    from ..io.files import check_new
    from ..robotics import load_robot

    check_new(out, ".npz")    # before the work: a taken name costs nothing
    ds = make_dataset(load_robot(robot, tip), n=n, seed=seed)
    path = ds.save(out)
    summary = {"out": str(path), "n": n, "train": int(ds.train.size), "val": int(ds.val.size),
               "test": int(ds.test.size), "meta": ds.meta}
    if json_out:
        print_json(summary)
        return
    console.print(f"wrote {path}: {n} samples ({ds.train.size} train, {ds.val.size} val, "
                  f"{ds.test.size} test) of {ds.meta['robot']}")


@app.command("train")
@friendly_errors
def train_cmd(robot: str = typer.Argument(..., help="catalog name, robot TOML file "
                                                 "or URDF (.urdf)"),
              tip: str = TIP,
              scheme: str = typer.Option("auto", help="sequential-base | sequential-tcp | "
                                         "global | wrist | auto (wrist for all six joints "
                                         "of an arm with a spherical wrist, else "
                                         "sequential-base)"),
              all_joints: bool = typer.Option(False, "--all-joints", help="learn every "
                                              "joint, not only the robot file's [learn] "
                                              "ones (the file's ranges where it gives them)"),
              branch: str = typer.Option(None, help="wrist scheme: the configuration "
                                         "branch to learn, e.g. 'front,elbow+,wrist+' "
                                         "(default: the one most of the ranges hold)"),
              layers: str = typer.Option(None, help="hidden sizes per network, e.g. "
                                         "'20,20,20;25,20;20,20,20' (J1;J2;J3)"),
              n: int = typer.Option(10_000, help="data set size"),
              seed: int = typer.Option(0, help="seed of data, split and initial weights"),
              epochs: int = typer.Option(1000, help="training iterations per network"),
              time_budget: float = typer.Option(None, "--time-budget", help="minutes the "
                                                "whole command may take (sampling, "
                                                "training, evaluating, saving): the "
                                                "networks share what sampling leaves, "
                                                "each stopping at its share with its "
                                                "best weights"),
              goal: float = typer.Option(None, help="stop a network once its validation "
                                         "RMSE is at or below this [rad; m for a sliding "
                                         "joint]; 0 runs every iteration (default 1e-5)"),
              teacher: str = typer.Option("predicted", help="earlier joints as inputs in "
                                          "training: predicted | true"),
              search: str = typer.Option(None, help="'ga': search the layers first"),
              trials: int = typer.Option(30, help="GA trials per network"),
              workers: int = typer.Option(1, help="parallel search workers (processes)"),
              storage: str = typer.Option(None, help="optuna storage URL (default: a journal "
                                          "file next to --out)"),
              resume: bool = typer.Option(False, help="continue an interrupted search, "
                                          "or a training from the networks it finished "
                                          "(kept beside --out, same settings)"),
              search_epochs: int = typer.Option(150, help="training iterations per trial"),
              baseline: bool = typer.Option(True, help="start a new search from the default "
                                            "layers (enqueued as its first trials)"),
              prune: bool = typer.Option(True, help="stop trials whose validation error "
                                         "trails the median (Optuna's median pruner)"),
              grace_period: int = typer.Option(30, help="seconds without a heartbeat before "
                                               "a search trial's worker is taken as dead "
                                               "and its budget run again"),
              study_prefix: str = typer.Option(None, help="name of the search's studies "
                                               "(default: the robot file's hash and the "
                                               "seed); the same name on another machine "
                                               "with --resume joins the search"),
              out: Path = typer.Option(..., help="model file to write (.npz, not overwritten)"),
              json_out: bool = typer.Option(False, "--json", help="print one JSON object")):
    """Train a learned IK model; with --search ga, tune its layers with a genetic search."""
    from ..ik.api import (
        baseline_layers,
        build_model,
        dataset_for,
        default_scheme,
        evaluate_model,
        trajectory_summary,
    )
    from ..ik.checkpoint import TrainingCheckpoint, checkpoint_key
    from ..ik.persist import save_model
    from ..ik.training import TrainConfig
    from ..io.files import new_file
    from ..robotics import load_robot
    from ..robotics.robot import learning_every_joint
    from ..robotics.robot_file import read_robot_text

    started = time.monotonic()
    require_int("--epochs", epochs, low=1)
    require_int("--seed", seed, low=0)
    config = {"epochs": epochs, "seed": seed}
    if time_budget is not None:
        budget_s = require_positive("--time-budget", time_budget) * 60.0
        if search is not None:
            raise InputError("--time-budget bounds the training; a --search is bounded by "
                             "its --trials and --search-epochs")
    if goal is not None:
        config["goal"] = require_positive("--goal", goal, allow_zero=True)
    if search is not None and search != "ga":
        raise InputError(f"--search takes 'ga', got {search!r}")
    rb = load_robot(robot, tip)
    if all_joints:
        rb = learning_every_joint(rb)
    if scheme == "auto":
        scheme = default_scheme(rb)
    if branch is not None and scheme != "wrist":
        raise InputError(f"--branch is for the wrist scheme, not {scheme}")
    out = new_file(out, ".npz")   # before the work; its folder also holds the journal
    kept = out.with_name(f"{out.stem}.checkpoint.npz")
    if kept.exists() and not resume:
        raise InputError(f"{kept} holds the networks an interrupted training finished: "
                         "--resume continues it (with the same settings), or remove it")
    if resume and search is None and not kept.exists():
        raise InputError(f"nothing to resume: no {kept.name} beside --out (a training keeps "
                         "its finished networks there until it is done)")

    def build():
        return build_model(scheme, len(rb_asked.learn), layers, TrainConfig(**config),
                           teacher=teacher, robot=rb_asked, branch=branch or "wrist+")

    rb_asked = rb
    model = build()
    if scheme == "wrist":
        rb = model.learning_robot
    log.info(f"sampling {n} poses of {rb.name} to learn from")
    ds = dataset_for(model, rb, n=n, seed=seed)
    if time_budget is not None:
        # what sampling left, less the evaluation's and saving's share
        left = budget_s * (1.0 - AFTER_TRAINING_SHARE) - (time.monotonic() - started)
        if left <= 0:
            raise InputError(f"--time-budget {time_budget:g} min was spent sampling {n} "
                             "poses: give more time or a smaller --n")
        config["time_budget_s"] = left
        model = build()
    search_report = None
    if search is not None:
        from ..ik.search import run_search

        wrist = scheme == "wrist"
        # the wrist scheme's search tunes its arm: J1-J3 on the arm's inputs, in its
        # own studies (another data set than the robot's J1-J3 alone)
        searched = model.arm_dataset(ds) if wrist else ds
        prefix = study_prefix or (f"{rb.source_hash[:10]}-{seed}-wrist" if wrist else None)
        with _search_progress(quiet=json_out) as on_progress:
            search_report = run_search(
                rb, searched, scheme="sequential-base" if wrist else scheme, trials=trials,
                workers=workers, storage=storage or f"journal:{out.with_suffix('.search.log')}",
                resume=resume, epochs=search_epochs, seed=seed, on_progress=on_progress,
                baseline=baseline_layers(scheme) if baseline else None, prune=prune,
                grace_s=grace_period, study_prefix=prefix)
        layers = search_report.layers
        if wrist:
            model = build_model("wrist", 6, layers, TrainConfig(**config),
                                teacher=teacher, robot=model.robot, branch=model.branch,
                                arm_order=search_report.scheme.split("-")[1])
        else:
            scheme = search_report.scheme
            model = build_model(scheme, len(rb.learn), layers,
                                TrainConfig(**config), teacher=teacher)
    checkpoint = TrainingCheckpoint(kept, checkpoint_key(
        robot=rb.source_hash, scheme=model.scheme, layers=model.layers, teacher=teacher,
        branch=model.branch_of(None), data=ds.meta,
        config={k: v for k, v in config.items() if k != "time_budget_s"}))
    _fit(model, ds, epochs, quiet=json_out, checkpoint=checkpoint)
    metrics = evaluate_model(model, rb, ds)
    save_model(model, out, robot_toml=read_robot_text(robot, tip)[0], robot_sha256=rb.source_hash,
               dataset_meta=ds.meta | {"robot_ref": robot.lower()}, metrics=metrics)
    checkpoint.remove()
    warnings = [f"J{rb.learn[j] + 1} learned little (test R^2 {b['r2']:.2f} < {R2_FLOOR:g}): "
                "the model's answers there are only a first guess for ik solve --refine"
                for j, b in enumerate(metrics["test"]["per_joint"]) if b["r2"] < R2_FLOOR]
    for w in warnings:
        log.warning(w)
    summary = {"out": str(out), "scheme": scheme, "layers": model.layers,
               "learn_joints": [j + 1 for j in rb.learn],
               "branch": model.branch_of(None),
               "test": {k: metrics["test"][k] for k in ("mse_rad2", "rmse_rad", "maxe_rad")},
               "trajectories": trajectory_summary(metrics["trajectories"]),
               "search": None if search_report is None else search_report.as_dict(),
               "time_budget_s": None if time_budget is None else budget_s,
               "wall_s": time.monotonic() - started, "warnings": warnings}
    if json_out:
        print_json(summary)
        return
    learned = f"J{rb.learn[0] + 1}-J{rb.learn[-1] + 1}"
    console.print(f"wrote {out} ({scheme} scheme, {learned}"
                  + (f", {summary['branch']}" if summary["branch"] else "")
                  + f"): test RMSE {summary['test']['rmse_rad']:.3g} rad, trajectory "
                  f"MAE {summary['trajectories']['mae_mm_min']:.4f}-"
                  f"{summary['trajectories']['mae_mm_max']:.4f} mm")


@contextlib.contextmanager
def _search_progress(quiet: bool):
    """A progress bar per study, fed by the search's ``on_progress`` callback."""
    if quiet or not sys.stderr.isatty():
        # piped or logged (or --json): one line per finished trial, as it happens
        seen: dict[str, int] = {}

        def on_progress(name, done, total):
            if seen.get(name) != done:
                seen[name] = done
                log.info(f"GA {name}: {done}/{total} trials")

        yield on_progress
        return
    from rich.progress import Progress

    with Progress(transient=True, console=err_console) as bar:
        tasks = {}

        def on_progress(name, done, total):
            if name not in tasks:
                tasks[name] = bar.add_task(f"GA {name}", total=total)
            bar.update(tasks[name], completed=done)

        yield on_progress


def _fit(model, ds, epochs: int, quiet: bool, checkpoint=None):
    """Train with one progress bar per network (iterations and validation MSE) on a
    terminal; piped, logged or with --json, a line on stderr every tenth of each
    network's budget, as it happens."""
    if quiet or not sys.stderr.isatty():
        every = max(1, epochs // 10)

        def lines(k, iteration, val_mse):
            if iteration <= 1 or iteration % every == 0:
                log.info(f"training network {k + 1}: iteration {iteration}/{epochs}, "
                         f"val MSE {val_mse:.2e}")

        return model.fit(ds, progress=lines, checkpoint=checkpoint)
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from ..ik.models import joint_order

    if model.scheme == "wrist":
        nets = ["J1", "J2", "J3"]
    elif model.scheme == "sequential":
        nets = [f"J{j + 1}" for j in joint_order(len(model.layers), model.order)]
    else:
        nets = ["all joints"]
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[val]}"),
                  TimeElapsedColumn(), console=err_console) as bar:
        tasks = [bar.add_task(f"training the {name} network on {ds.train.size} samples",
                              total=epochs, val="", start=False) for name in nets]

        def progress(k, iteration, val_mse):
            if iteration <= 1:
                bar.start_task(tasks[k])
                for t in tasks[:k]:     # early stopping ends a network before its budget
                    bar.update(t, total=bar.tasks[t].completed)
            bar.update(tasks[k], completed=iteration, val=f"val MSE {val_mse:.2e}")

        model.fit(ds, progress=progress, checkpoint=checkpoint)
        for t in tasks:
            bar.update(t, total=bar.tasks[t].completed)
    return model


def _load(model_path: Path):
    """The model, its metadata and its robot (learning what the model learned)."""
    from ..ik.persist import load_model, model_robot

    model, meta = load_model(model_path)
    rb = model.learning_robot if model.scheme == "wrist" else model_robot(meta, str(model_path))
    return model, meta, rb


@app.command("eval")
@friendly_errors
def eval_cmd(model_path: Path = typer.Argument(..., metavar="MODEL"),
             json_out: bool = typer.Option(False, "--json", help="print one JSON object")):
    """Test-set and trajectory errors of a model, beside the thesis's (Tables 16-17, 20-21)."""
    from ..ik.api import dataset_for, evaluate_model
    from ..ik.thesis import scheme_name, side_by_side, thesis_results

    model, meta, rb = _load(model_path)
    d = meta["dataset"]
    ds = dataset_for(model, rb, n=d["n"], seed=d["seed"], split=tuple(d["split"]))
    m = evaluate_model(model, rb, ds)
    scheme = scheme_name(model)
    thesis = thesis_results(d.get("robot_ref", ""), scheme)
    result = {"test": {k: m["test"][k] for k in ("mse_rad2", "rmse_rad", "maxe_rad", "mae_rad",
                                                  "nrmse", "r2")},
              "per_joint": m["test"]["per_joint"],
              "trajectories": m["trajectories"], "scheme": scheme,
              "thesis": thesis, "tables": side_by_side(m, thesis)}
    if json_out:
        print_json(result)
        return
    _print_tables(rb.name, scheme, result["tables"], m["trajectories"])


def _pair(ours, theirs) -> str:
    return f"{ours:.3g}" + ("" if theirs is None else f" ({theirs:.3g})")


def _print_tables(name, scheme, tables, rows):
    where = "" if any(r["thesis_mae_mm"] is not None for r in tables["trajectories"]) else \
        " (the thesis has no values for this robot and scheme)"
    t = Table(title=f"{name}, {scheme}: nominal trajectories, mechacell (thesis), "
                    f"cf. Tables 16/20{where}")
    for col in ("path", "MAE [mm]", "MSE [mm²]", "RMSE [mm]", "MAXE [mm]"):
        t.add_column(col, justify="right")
    for r in tables["trajectories"]:
        t.add_row(r["name"], *(_pair(r[k], r[f"thesis_{k}"])
                               for k in ("mae_mm", "mse_mm2", "rmse_mm", "maxe_mm")))
    console.print(t)
    t = Table(title="joint space, mechacell (thesis), cf. Tables 17/21")
    for col in ("set", "MSE [rad²]", "RMSE [rad]", "MAXE [rad]"):
        t.add_column(col, justify="right")
    for r in tables["parts"]:
        t.add_row(r["part"], *(_pair(r[k], r[f"thesis_{k}"])
                               for k in ("mse_rad2", "rmse_rad", "maxe_rad")))
    console.print(t)
    sized = [r for r in rows if r["level"] != "nominal"]
    if sized:
        console.print("paths at -20 % / +20 % size: MAE "
                      + ", ".join(f"{r['name']} {r['level']} {r['mae_mm']:.3g}" for r in sized)
                      + " mm")


def _poses_from(pose: str | None, poses: Path | None, quat_order: str = "wxyz") -> np.ndarray:
    """The targets of ``--pose`` (in ``--quat-order``) or of a ``--poses`` file."""
    from ..robotics.joints_file import poses_from_rows, read_poses
    from ..robotics.robot import QUATERNION_ORDERS

    if quat_order not in QUATERNION_ORDERS:
        raise InputError(f"--quat-order must be {' or '.join(QUATERNION_ORDERS)}, got "
                         f"{quat_order!r}")
    if (pose is None) == (poses is None):
        raise InputError("give exactly one of --pose or --poses")
    if pose is not None:
        return poses_from_rows([pose.split(",")], quat_order, "--pose")
    return read_poses(poses)


@app.command("solve")
@friendly_errors
def solve_cmd(model_path: Path = typer.Argument(..., metavar="MODEL"),
              pose: str = typer.Option(None, help="x,y,z then the unit quaternion in "
                                       "--quat-order: x,y,z,qw,qx,qy,qz by default (mm)"),
              quat_order: str = typer.Option("wxyz", "--quat-order", help="the order of "
                                             "--pose's quaternion: wxyz (scalar first, the "
                                             "default) or xyzw (scalar last, as ROS writes "
                                             "it); a norm off 1 by more than 1e-3 is refused"),
              poses: Path = typer.Option(None, help="CSV with columns x,y,z,qw,qx,qy,qz"),
              refine: bool = typer.Option(False, help="refine on the FK (Gauss-Newton), "
                                          "then solve what the model missed numerically"),
              numeric: bool = typer.Option(True, help="with --refine: the numeric stage "
                                           "(multi-start damped least squares) for the "
                                           "poses the model misses"),
              tol_mm: float = typer.Option(None, "--tol-mm", help="position tolerance of "
                                           "ok [mm] (default 1e-3 refined, 1 unrefined)"),
              tol_deg: float = typer.Option(None, "--tol-deg", help="orientation tolerance "
                                            "of ok [deg] (default 0.01 refined, 1 unrefined)"),
              branch: str = typer.Option(None, help="wrist-scheme models: the branch "
                                         "(wrist+ | wrist-, or the model's whole branch "
                                         "such as front,elbow+,wrist-), or 'all' for "
                                         "every branch the model has (default: the "
                                         "model's own)"),
              tool_axis_free: bool = typer.Option(False, "--tool-axis-free", help="only the "
                                                  "position and the tool's z axis bind: the "
                                                  "turn about it is chosen away from joint "
                                                  "limits and singularities"),
              path: bool = typer.Option(False, "--path", help="the poses are one path, "
                                        "in order: turn joints unwrapped from pose to "
                                        "pose, and with --tool-axis-free the turns chosen "
                                        "along the whole path"),
              max_turn_step_deg: float = typer.Option(6.0, "--max-turn-step-deg",
                                                      help="with --path --tool-axis-free: "
                                                      "the largest change of the turn "
                                                      "between neighbours [deg]"),
              near: str = typer.Option(None, help="joints q1,..,qn [rad; mm for a "
                                       "prismatic joint] to answer nearest: per pose, of "
                                       "every branch the model has, the answer closest to "
                                       "them, turn joints shifted toward them (the next "
                                       "pose of a path from where the robot stands)"),
              json_out: bool = typer.Option(False, "--json", help="print one JSON object")):
    """Joint solutions for poses. ok means the returned joints reach the position within
    --tol-mm and the orientation within --tol-deg; any other pose is flagged with why.
    Every answer of one call is on one branch (or, with --branch all, one per branch;
    with --near, each pose's nearest)."""
    from ..errors import require_positive
    from ..ik.path import solve_path
    from ..ik.refine import solve_poses
    from ..ik.tool_axis import solve_tool_axis_free

    tols = {}
    if tol_mm is not None:
        mm = require_positive("--tol-mm", tol_mm)
        tols["tol" if refine else "unrefined_tol"] = mm * 1e-3
    if tol_deg is not None:
        deg = require_positive("--tol-deg", tol_deg)
        tols["tol_rad" if refine else "unrefined_tol_rad"] = np.deg2rad(deg)
    model, _, rb = _load(model_path)
    targets = _poses_from(pose, poses, quat_order)
    if near is not None:
        if branch is not None or path or tool_axis_free:
            raise InputError("--near chooses each pose's branch and turns: it takes no "
                             "--branch, --path or --tool-axis-free")
        from ..ik.nearest import solve_near

        q_near = parse_joints(near, rb, "--near")[list(rb.learn)]
        found = solve_near(model, rb, targets, q_near, refine=refine, numeric=numeric, **tols)
        rows = _solution_rows(rb, found.solutions,
                              [model.branch_of(b) for b in found.branch],
                              [{"distance_from_near": float(d)} if np.isfinite(d) else {}
                               for d in found.distance])
        _print_solutions({"solutions": rows}, json_out)
        return
    if branch == "all":
        branches = model.branches()
    else:
        branches = [branch]
    max_step = np.deg2rad(require_positive("--max-turn-step-deg", max_turn_step_deg))
    rows = []
    paths = []
    for br in branches:
        extra = [{} for _ in range(len(targets))]
        choice = None
        if path:
            along = solve_path(model, rb, targets, tool_axis_free=tool_axis_free,
                               max_turn_step=max_step, refine=refine, branch=br,
                               numeric=numeric, **tols)
            sol, choice = along.solutions, along.tool_axis
            extra = [{"joint_step_deg": float(np.rad2deg(d))} for d in along.step]
            paths.append({**({"branch": model.branch_of(br)} if br else {}),
                          "largest_joint_step_deg": float(np.rad2deg(along.step.max())),
                          "turn_jumps": along.turn_jumps,
                          **({"axis_jumps": along.axis_jumps} if tool_axis_free else {})})
        elif tool_axis_free:
            choice = solve_tool_axis_free(model, rb, targets, refine=refine, branch=br,
                                          numeric=numeric, **tols)
            sol = choice.solutions
        else:
            sol = solve_poses(model, rb, targets, refine=refine, branch=br,
                              numeric=numeric, **tols)
        if choice is not None:
            extra = [e | {"tool_axis_angle_deg": float(np.rad2deg(a)),
                          "manipulability": float(m), "limit_margin": float(g)}
                     for e, a, m, g in zip(extra, choice.angle, choice.manipulability,
                                           choice.limit_margin, strict=True)]
        # an answer's own branch: without --branch, a pose off the model's is solved on
        # another
        asked = model.branch_of(br)
        named = [b if ok else asked for b, ok in zip(model.branches_at(sol.q), sol.ok,
                                                     strict=True)]
        rows += _solution_rows(rb, sol, named, extra)
    rows.sort(key=lambda r: r["pose"])
    _print_solutions({"solutions": rows, **({"paths": paths} if path else {})}, json_out)


def _solution_rows(rb, sol, named, extra) -> list[dict]:
    """One JSON row per pose of ``sol``: its joints, errors, stage, branch (``named``,
    per pose) and ``extra`` (per pose)."""
    stages = sol.stage or ("",) * len(sol.ok)
    rows = []
    for i, (q, e, o, ok, why, stage) in enumerate(zip(sol.q, sol.position_error,
                                                      sol.orientation_error, sol.ok,
                                                      sol.reason, stages, strict=True)):
        rows.append({"pose": i, "joints_rad": rb.full_joints(q[None])[0].tolist(),
                     "position_error_mm": float(e * 1e3),
                     "orientation_error_deg": float(np.rad2deg(o)), "ok": bool(ok),
                     **({"stage": stage} if stage else {}),
                     **({"branch": named[i]} if named[i] else {}), **extra[i],
                     **({"reason": why} if why else {})})
    return rows


def _print_solutions(out: dict, json_out: bool) -> None:
    if json_out:
        print_json(out)
        return
    for s in out["solutions"]:
        flag = ((f"ok ({s['stage']})" if s.get("stage") else "ok") if s["ok"]
                else f"NOT OK ({s.get('reason')})")
        where = f" [{s['branch']}]" if "branch" in s else ""
        if "tool_axis_angle_deg" in s:
            where += (f" turned {s['tool_axis_angle_deg']:.1f} deg about the tool axis "
                      f"(manipulability {s['manipulability']:.3g}, limit margin "
                      f"{s['limit_margin']:.2f})")
        console.print(f"pose {s['pose']}{where}: joints "
                      f"{np.round(s['joints_rad'], 6).tolist()} rad, error "
                      f"{s['position_error_mm']:.2e} mm, {s['orientation_error_deg']:.3g} deg, "
                      f"{flag}")
    for p in out.get("paths", []):
        where = f" [{p['branch']}]" if "branch" in p else ""
        jumps = [f"turn joints at pose(s) {p['turn_jumps']}"] if p["turn_jumps"] else []
        if p.get("axis_jumps"):
            jumps.append(f"the tool-axis turn at pose(s) {p['axis_jumps']}")
        console.print(f"path{where}: largest joint step {p['largest_joint_step_deg']:.3g} "
                      f"deg; " + ("jumps: " + "; ".join(jumps) if jumps else "no jump"))


@app.command("export")
@friendly_errors
def export_cmd(model_path: Path = typer.Argument(..., metavar="MODEL"),
               onnx: Path = typer.Option(..., help="ONNX file to write (not overwritten)"),
               json_out: bool = typer.Option(False, "--json", help="print one JSON object")):
    """Export a model to ONNX (checked with onnxruntime where it is installed)."""
    from ..ik.export import export_onnx

    model, _, _ = _load(model_path)
    report = export_onnx(model, onnx)
    if json_out:
        print_json(report)
        return
    console.print(f"wrote {onnx}" + (f", onnxruntime agrees to {report['max_abs_diff_rad']:.2e} "
                                     "rad" if report.get("checked") else ""))
