"""The base every learned IK model derives from, on scikit-learn's rules.

The constructor stores its parameters under their own names and nothing else
(:meth:`IKModel.get_params` reads them back, :meth:`~IKModel.set_params` writes them);
:meth:`~IKModel.fit` learns, into attributes ending in ``_``, and returns the model;
:meth:`~IKModel.predict` before ``fit`` raises :class:`~mechacell.errors.NotFittedError`.

What the solvers, the data sets and the command line ask of a model is declared here
with the answer of a one-branch model that reads the pose directly; a scheme that knows
better (the wrist scheme's branches, its own data robot, its closed-form wrist) says so by
overriding, never by an attribute the callers must look for.
"""

from __future__ import annotations

import abc
import inspect
from typing import ClassVar

import numpy as np

from ..errors import InputError, NotFittedError
from ..robotics.robot import Robot
from .newton import gauss_newton

__all__ = ["IKModel"]


class IKModel(abc.ABC):
    """A learned inverse kinematics: pose features (N, 9) in, learned joints out."""

    #: the scheme's name, as model files and the command line write it
    scheme: ClassVar[str]
    #: joints whose answers come back in a window of one turn (judged modulo 2 pi)
    turn_joints: ClassVar[tuple[int, ...]] = ()

    # -- scikit-learn's parameter protocol ------------------------------------------------
    @classmethod
    def param_names(cls) -> list[str]:
        """The constructor's parameters, in order (scikit-learn's ``_get_param_names``)."""
        sig = inspect.signature(cls.__init__)
        return [p.name for p in sig.parameters.values()
                if p.name != "self" and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]

    def get_params(self) -> dict:
        """The constructor's arguments, as stored."""
        return {name: vars(self)[name] for name in self.param_names()}

    def set_params(self, **params) -> IKModel:
        """Set constructor parameters by name (an unknown name is an error); the model."""
        unknown = sorted(set(params) - set(self.param_names()))
        if unknown:
            raise InputError(f"{type(self).__name__} has no parameter(s) {', '.join(unknown)};"
                             f" it takes {', '.join(self.param_names())}",
                             parameter=unknown[0])
        self._apply_params(params)
        return self

    def _apply_params(self, params: dict) -> None:
        """Store the parameters (a model that derives state from them rebuilds it)."""
        vars(self).update(params)

    def is_fitted(self) -> bool:
        """Whether :meth:`fit` has run (a learned attribute, ending in ``_``, exists)."""
        return any(k.endswith("_") and not k.startswith("_") for k in vars(self))

    def check_fitted(self) -> None:
        if not self.is_fitted():
            raise NotFittedError(f"this {type(self).__name__} is not trained yet; call fit "
                                 "with a data set first")

    # -- learning and answering -----------------------------------------------------------
    @abc.abstractmethod
    def fit(self, dataset, progress=None, checkpoint=None) -> IKModel:
        """Learn from ``dataset`` (an :class:`~mechacell.ik.dataset.IKDataset`; its train
        and validation parts); ``progress(network, iteration, validation_mse)`` follows
        it; a :class:`~mechacell.ik.checkpoint.TrainingCheckpoint` keeps each finished
        network and gives back those a killed run finished. Returns the model."""

    @abc.abstractmethod
    def predict(self, x) -> np.ndarray:
        """Learned joints [rad] for pose features ``x`` (N, 9)."""

    @abc.abstractmethod
    def outside_workspace(self, x, margin: float) -> np.ndarray:
        """(N,) bool: poses outside the learned workspace by more than ``margin`` of a
        feature's span (an answer there is an extrapolation)."""

    # -- what the data sets and solvers ask, with a one-branch model's answers ------------
    def data_robot_for(self, robot: Robot) -> Robot:
        """The robot whose learned ranges the training data are drawn in."""
        return robot

    def keeps_sample(self):
        """A filter ``q -> (N,) bool`` of the data set's samples, or None to keep all."""
        return None

    def branches(self) -> list[str | None]:
        """Every branch the model answers on (None: the one of its learned ranges)."""
        return [None]

    def branch_of(self, branch: str | None) -> str | None:
        """The whole branch an asked one means (None: the model's default); a model of one
        branch takes none and answers None, that of its learned ranges."""
        if branch is not None:
            raise InputError(f"branch is for the wrist scheme; this {self.scheme} model has "
                             "one branch, that of its learned ranges", parameter="branch")
        return None

    def branches_at(self, q) -> list[str | None]:
        """The whole branch each learned joint vector of ``q`` (N, n_learn) lies on (a
        model of one branch: None, that of its learned ranges)."""
        return [None] * np.asarray(q).shape[0]

    def joint_ranges(self, robot: Robot, branch: str | None = None) -> np.ndarray:
        """(n_learn, 2) ranges the answers on ``branch`` should lie in."""
        return robot.learn_ranges

    def on_branch(self, q) -> np.ndarray:
        """(N,) bool: learned joint vectors (N, n_learn) on the branch this model answers
        on, beyond what its ranges say (a model of one branch: all)."""
        return np.ones(np.asarray(q).shape[0], dtype=bool)

    def solve_features(self, x, poses, robot: Robot, margin: float, steps: int = 0,
                       damping: float = 1e-6, branch: str | None = None):
        """Learned joints for features ``x`` of ``poses`` (N, 4, 4), refined by ``steps``
        damped Gauss-Newton steps on ``robot``'s FK where the pose lies inside the learned
        workspace, and the (N,) rows outside it."""
        outside = self.outside_workspace(x, margin)
        q = self.predict(x)
        inside = ~outside
        if steps and inside.any():
            # a pose outside the learned workspace keeps its (flagged) guess
            q[inside] = gauss_newton(robot, q[inside], poses[inside], steps, damping)
        return q, outside
