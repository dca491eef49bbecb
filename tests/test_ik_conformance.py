"""Every learned IK model through one conformance suite (tests/ik_checks.py): scikit-learn's
rules for parameters and fitting, and answers checked through the robot's forward
kinematics, an oracle the model never sees. Small networks, briefly trained: the suite
checks the contract, not the accuracy (tests/test_ik_goals.py does that). A deliberately
broken model must fail it."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from ik_checks import FITTED, UNFITTED, check_fit, check_not_fitted

import mechacell.ik as ik
from mechacell.ik.api import build_model, dataset_for
from mechacell.ik.base import IKModel
from mechacell.ik.models import GlobalIK, SequentialIK
from mechacell.ik.training import TrainConfig
from mechacell.ik.wrist_ik import WristIK
from mechacell.robotics import load_robot

FAST = TrainConfig(epochs=40, patience=10)


@cache
def _sample(name: str):
    """(untrained model, its data set, the robot it answers for)."""
    rb = load_robot("irb140")
    if name == "wrist":
        model = build_model("wrist", 6, "10,10", FAST, robot=rb)
        rb = model.learning_robot
    elif name == "global":
        model = build_model("global", 3, "12,12", FAST)
    else:
        model = build_model(name, 3, "8,8", FAST)
    return model, dataset_for(model, rb, n=1200, seed=0), rb


@cache
def _fitted(name: str):
    model, data, rb = _sample(name)
    return type(model)(**model.get_params()).fit(data), data, rb


SAMPLES = ("sequential-base", "sequential-tcp", "global", "wrist")


def test_every_implementation_has_a_sample():
    def concrete(cls):
        for sub in cls.__subclasses__():
            if not sub.__abstractmethods__ and not sub.__name__.startswith("_"):
                yield sub
            yield from concrete(sub)

    assert set(concrete(IKModel)) <= {type(_sample(n)[0]) for n in SAMPLES}
    assert {SequentialIK, GlobalIK, WristIK} <= set(concrete(IKModel))
    assert "IKModel" in ik.__all__


@pytest.mark.parametrize("check", UNFITTED, ids=lambda c: c.__name__)
@pytest.mark.parametrize("name", SAMPLES)
def test_conformance_unfitted(name, check):
    check(*_sample(name))


@pytest.mark.parametrize("check", FITTED, ids=lambda c: c.__name__)
@pytest.mark.parametrize("name", SAMPLES)
def test_conformance_fitted(name, check):
    check(*_fitted(name))


# --- the suite must catch a broken implementation ----------------------------------------
class _ForgetsFitReturn(SequentialIK):
    def fit(self, dataset, progress=None):
        super().fit(dataset, progress)          # returns None, not the model


class _AnswersUnfitted(SequentialIK):
    def predict(self, x):
        return np.zeros((len(np.atleast_2d(x)), 3))     # zeros before fit, no error


class _RewritesParams(SequentialIK):
    def fit(self, dataset, progress=None):
        self.order = "tcp" if self.order == "base" else "base"
        return super().fit(dataset, progress)


@pytest.mark.parametrize("broken, check", [(_ForgetsFitReturn, check_fit),
                                           (_AnswersUnfitted, check_not_fitted),
                                           (_RewritesParams, check_fit)],
                         ids=lambda c: getattr(c, "__name__", ""))
def test_suite_fails_a_broken_implementation(broken, check):
    model, data, rb = _sample("sequential-base")
    check(model, data, rb)                   # the sound one passes
    with pytest.raises(AssertionError):
        check(broken(**model.get_params()), data, rb)
