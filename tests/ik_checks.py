"""The conformance checks every learned IK model (:class:`~mechacell.ik.base.IKModel`)
must pass, on scikit-learn's rules as ``sklearn/utils/estimator_checks.py`` states them
for estimators, plus what the solvers need. The oracle of the answers is the robot's
forward kinematics (``Robot.fk``, a DH chain the model never sees): a refined answer must
reach its pose through it.

Each check takes an untrained model, a data set and the robot, and raises
``AssertionError`` naming what broke.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mechacell.errors import InputError, NotFittedError
from mechacell.ik.base import IKModel
from mechacell.ik.refine import solve_poses
from mechacell.robotics.robot import pose_features


def _fail(check: str, why: str):
    raise AssertionError(f"{check}: {why}")


def same(a, b) -> bool:
    """Equality that sees through arrays, dataclasses, lists and dicts."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.shape(a) == np.shape(b) and np.array_equal(a, b)
    if dataclasses.is_dataclass(a) and type(a) is type(b):
        return all(same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, IKModel) and type(a) is type(b):
        return same(a.get_params(), b.get_params())
    return a == b


def _clone(model):
    return type(model)(**model.get_params())


def check_declares_interface(model, data, robot):
    if not isinstance(model, IKModel):
        _fail("interface", f"{type(model).__name__} is not an IKModel")
    if not isinstance(model.scheme, str) or not model.scheme:
        _fail("interface", "scheme is not a name")


def check_get_params_are_the_constructors(model, data, robot):
    params = model.get_params()
    if list(params) != type(model).param_names():
        _fail("get_params", f"keys {list(params)}, not the constructor's "
              f"{type(model).param_names()}")
    if not same(_clone(model).get_params(), params):
        _fail("get_params", "a model built from its own parameters has other parameters")


def check_set_params(model, data, robot):
    m = _clone(model)
    name = type(m).param_names()[0]
    value = m.get_params()[name]
    if m.set_params(**{name: value}) is not m:
        _fail("set_params", "does not return the model")
    if m.get_params()[name] is not value:
        _fail("set_params", f"{name} not stored as given")
    try:
        m.set_params(no_such_parameter=1)
    except InputError as e:
        if e.parameter != "no_such_parameter":
            _fail("set_params", f"the error names {e.parameter!r}, not the unknown name")
    else:
        _fail("set_params", "an unknown parameter is accepted")


def check_not_fitted(model, data, robot):
    m = _clone(model)
    if m.is_fitted():
        _fail("not fitted", "a fresh model says it is fitted")
    x, _ = data.part("test")
    try:
        m.predict(x[:3])
    except NotFittedError:
        pass
    else:
        _fail("not fitted", "predict before fit does not raise NotFittedError")


def check_fit(model, data, robot):
    m = _clone(model)
    params = m.get_params()
    before = set(vars(m))
    out = m.fit(data)
    if out is not m:
        _fail("fit", "does not return the model")
    if not m.is_fitted():
        _fail("fit", "the model does not say it is fitted after fit")
    learned = set(vars(m)) - before
    public = {k for k in learned if not k.startswith("_")}
    if not public or any(not k.endswith("_") for k in public):
        _fail("fit", f"learned attributes {sorted(public)} do not all end in '_'")
    if not same(m.get_params(), params):
        _fail("fit", "fit changed the constructor's parameters")


def check_predict(model, data, robot):
    x, q = data.part("test")
    y = model.predict(x)
    if y.shape != q.shape:
        _fail("predict", f"shape {y.shape} for {q.shape} joints")
    if not np.all(np.isfinite(y)):
        _fail("predict", "not finite on poses of its own data set")


def check_refined_answers_reach_the_poses(model, data, robot):
    """The oracle: the refined joints, run through the robot's FK, reach the asked pose."""
    _, q = data.part("test")
    r = model.joint_ranges(robot, None)      # a data set may reach a little beyond them
    q = q[np.all((q >= r[:, 0]) & (q <= r[:, 1]), axis=1)]
    full = robot.full_joints(q[:40])
    poses = robot.fk(full)
    sol = solve_poses(model, robot, poses, refine=True, steps=8)
    reached = robot.fk(robot.full_joints(sol.q))
    miss = np.linalg.norm(reached[:, :3, 3] - poses[:, :3, 3], axis=1)
    if np.mean(sol.ok) < 0.9:
        _fail("refine", f"{100 * np.mean(sol.ok):.0f} % of its own test poses solved")
    if not np.all(miss[sol.ok] <= 1e-6):
        _fail("refine", f"an answer called ok misses its pose by {miss[sol.ok].max():.3g} m")


def check_workspace(model, data, robot):
    x, _ = data.part("train")
    if model.outside_workspace(x, 0.02).mean() > 0.01:
        _fail("workspace", "its own training poses lie outside its workspace")
    far = pose_features(robot.fk(robot.full_joints(data.q[:5])))
    far[:, :3] += 10.0                        # 10 m away
    if not model.outside_workspace(far, 0.02).all():
        _fail("workspace", "poses 10 m away lie inside its workspace")


def check_branches(model, data, robot):
    branches = model.branches()
    if not branches:
        _fail("branches", "answers on no branch")
    if model.branch_of(None) not in branches:
        _fail("branches", "its default branch is not among its branches")
    for b in branches:
        ranges = model.joint_ranges(robot, b)
        if ranges.shape != (data.q.shape[1], 2) or np.any(ranges[:, 1] < ranges[:, 0]):
            _fail("branches", f"joint ranges of {b!r} have shape {ranges.shape} or are "
                  "reversed")
    # the joints of its own data set (on its branch, inside its ranges) are named as its
    # branch on every row; a row with no answer (NaN) still gets a name
    _, q = data.part("train")
    r = model.joint_ranges(robot, None)
    q = q[np.all((q >= r[:, 0]) & (q <= r[:, 1]), axis=1) & model.on_branch(q)][:20]
    named = model.branches_at(np.vstack([q, np.full((1, q.shape[1]), np.nan)]))
    if len(named) != q.shape[0] + 1 or set(named[:-1]) - {model.branch_of(None)}:
        _fail("branches", f"its own joints named {sorted(set(map(str, named)))}, not its "
              f"branch {model.branch_of(None)!r}")
    if branches == [None]:
        try:
            model.branch_of("wrist-")
        except InputError as e:
            if e.parameter != "branch":
                _fail("branches", "refusing a branch does not name the parameter")
        else:
            _fail("branches", "a model of one branch accepts another")


#: before fit, then after it (the caller passes the fitted model to these)
UNFITTED = (check_declares_interface, check_get_params_are_the_constructors,
            check_set_params, check_not_fitted, check_fit)
FITTED = (check_predict, check_refined_answers_reach_the_poses, check_workspace,
          check_branches)
