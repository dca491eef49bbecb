"""The workpiece holder's campaign (thesis §3.3, §4.3): the tests of Table 2, the PID
tuning, the runner and the comparison with Tables 3-4; the open-loop calibration."""

from .campaign import AWHCampaign, StepResult, TestResult
from .spec import CampaignSpec, load_awh_campaign

__all__ = ["AWHCampaign", "TestResult", "StepResult", "CampaignSpec", "load_awh_campaign"]
