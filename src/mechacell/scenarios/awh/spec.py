"""The workpiece-holder campaign file (``data/scenarios/awh.toml``), validated."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, model_validator

from ...piezo.catalog import load_spec
from ...schema import StrictModel
from ..tests import pick_test

__all__ = ["CampaignSpec", "TestSpec", "Component", "load_awh_campaign"]



class _Tracking(StrictModel):
    bandwidth_hz: float = Field(gt=0)
    proportional_ratio: float = Field(ge=0)
    b: float = 0.0
    c: float = 0.0
    min_phase_margin_deg: float = Field(gt=0, lt=180)


class _Rejection(StrictModel):
    band_hz: tuple[float, float]
    max_sensitivity: float = Field(gt=1)
    min_containment: float = Field(ge=0, lt=1)
    derivative_filter_n: tuple[float, float]
    b: float = 1.0
    c: float = 0.0
    lowpass_fit_amplitude_v: float = Field(gt=0)

    @model_validator(mode="after")
    def _band(self):
        if not 0 < self.band_hz[0] < self.band_hz[1]:
            raise ValueError(f"band_hz must be 0 < lo < hi, got {self.band_hz}")
        if not 0 < self.derivative_filter_n[0] < self.derivative_filter_n[1]:
            raise ValueError(f"derivative_filter_n must be a range 0 < lo < hi, got "
                             f"{self.derivative_filter_n}")
        return self


class _Controller(StrictModel):
    command_limits_v: tuple[float, float]
    tracking: _Tracking
    rejection: _Rejection


class _Protocol(StrictModel):
    duration_s: float = Field(gt=0)
    home_um: float
    mid_stroke_um: float
    switch_times_s: tuple[float, float]
    disturbance_start_s: float = Field(ge=0)
    disturbance_rise_s: float = Field(gt=0)
    disturbance_stop_s: float
    return_home_s: float
    analysis_window_s: tuple[float, float]


class _Steps(StrictModel):
    hold_s: float = Field(gt=0)
    duration_s: float = Field(gt=0)


class Component(StrictModel):
    freq_hz: float = Field(gt=0)
    forces_kn: tuple[float, float, float]


class TestSpec(StrictModel):
    id: int
    components: list[Component] = Field(min_length=1)


class CampaignSpec(StrictModel):
    device: str
    fs_hz: float = Field(gt=0)
    controller: _Controller
    protocol: _Protocol
    steps: _Steps
    test: list[TestSpec]

    def get_test(self, test_id: int) -> TestSpec:
        return pick_test(self.test, test_id)


def load_awh_campaign(ref: str | Path = "awh") -> CampaignSpec:
    """The campaign file by id (``awh``) or path."""
    spec, _ = load_spec("scenario", ref, CampaignSpec)
    return spec
