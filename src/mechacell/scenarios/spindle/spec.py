"""The spindle campaign file (``data/scenarios/spindle.toml``), validated."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator

from ...piezo.catalog import load_spec
from ...schema import StrictModel
from ..tests import pick_test

__all__ = ["SpindleCampaignSpec", "SpindleTest", "AraTest", "load_spindle_campaign"]



def _range(name, pair):
    if not 0 < pair[0] < pair[1]:
        raise ValueError(f"{name} must be 0 < low < high, got {list(pair)}")


class _Protocol(StrictModel):
    duration_s: float = Field(gt=0)
    disturbance_start_s: float = Field(ge=0)
    disturbance_rise_s: float = Field(gt=0)
    analysis_window_s: tuple[float, float]

    @model_validator(mode="after")
    def _window(self):
        t0, t1 = self.analysis_window_s
        if not (self.disturbance_start_s + self.disturbance_rise_s <= t0 < t1
                <= self.duration_s):
            raise ValueError("analysis_window_s must lie after the ramp-in and within the "
                             f"run, got {list(self.analysis_window_s)}")
        return self


class _Ara(StrictModel):
    linear_pea: bool = True


class _Cascade(StrictModel):
    inner_gain_margin_db: float = Field(gt=0)
    inner_phase_margin_deg: float | None = Field(default=None, gt=0, lt=90)
    tt_over_ti: float = Field(gt=0)
    observer_pole_hz: float = Field(gt=0)
    integrator_corner_hz: tuple[float, float]
    max_sensitivity: float = Field(gt=1)

    @model_validator(mode="after")
    def _check(self):
        _range("cascade.integrator_corner_hz", self.integrator_corner_hz)
        return self

class _PD(StrictModel):
    bandpass_low_hz: tuple[float, float]
    bandpass_high_hz: tuple[float, float]
    bandpass_high_order: Literal[1, 2] = 2
    integrator_corner_hz: float = Field(gt=0)
    max_sensitivity: float = Field(gt=1)
    derivative_filter_n: float = Field(gt=0)

    @model_validator(mode="after")
    def _check(self):
        _range("pd.bandpass_low_hz", self.bandpass_low_hz)
        _range("pd.bandpass_high_hz", self.bandpass_high_hz)
        return self


class Component(StrictModel):
    freq_hz: float = Field(gt=0)
    primary_um: float = Field(gt=0)


class SpindleTest(StrictModel):
    id: int
    components: list[Component] = Field(min_length=1)


class AraTest(StrictModel):
    id: int
    freq_hz: float = Field(gt=0)
    passive_um: float = Field(gt=0)
    tuned_hz: float = Field(gt=0)


class SpindleCampaignSpec(StrictModel):
    device: str
    fs_hz: float = Field(gt=0)
    band_hz: tuple[float, float]
    objective: Literal["mean", "worst"] = "mean"
    #: first-order anti-alias corner of the accelerometer chains the feedback controllers
    #: (cascade, P/PD) read; None keeps the accelerometers' own band
    antialias_hz: float | None = Field(None, gt=0)
    protocol: _Protocol
    ara: _Ara
    cascade: _Cascade
    pd: _PD
    test: list[SpindleTest]
    ara_test: list[AraTest]

    @model_validator(mode="after")
    def _band(self):
        _range("band_hz", self.band_hz)
        return self

    def get_test(self, test_id: int) -> SpindleTest:
        return pick_test(self.test, test_id, "this controller's tests are")

    def get_ara_test(self, test_id: int) -> AraTest:
        return pick_test(self.ara_test, test_id, "this controller's tests are")


def load_spindle_campaign(ref: str | Path = "spindle") -> SpindleCampaignSpec:
    """The campaign file by id (``spindle``) or path."""
    spec, _ = load_spec("scenario", ref, SpindleCampaignSpec)
    return spec
