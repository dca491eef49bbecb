"""The one comparison record: how it judges, reads and round-trips."""

import math
from types import SimpleNamespace

import pytest
from hypothesis import given
from hypothesis import strategies as st

from mechacell.comparison import Comparison, case_text, find, limits_cause


def test_within_at_most_and_nothing_to_judge():
    case = {"controller": "pd", "test": 4, "hysteresis": True, "freq_hz": 80.0}
    assert Comparison(case, "active", 1.0, 1.2, "µm", 0.3).ok is True
    assert Comparison(case, "active", 1.0, 1.4, "µm", 0.3).ok is False
    assert Comparison(case, "MEE", 0.5, 0.1, "µm", 0.0, "at_most").ok is True
    assert Comparison(case, "MEE", 0.5, 0.6, "µm", 0.0, "at_most").ok is False
    assert Comparison(case, "x", None, 3.0).ok is None            # no thesis value
    assert Comparison(case, "x", 3.0, None, tolerance=1.0).ok is None   # no value of ours
    assert Comparison(case, "x", 3.0, 3.0).ok is None             # no tolerance
    assert Comparison(case, "x", 3.0, math.nan, tolerance=1.0).ok is False
    assert Comparison(case, "x", 3.0, math.inf, tolerance=0.0, mode="at_most").ok is False


@given(thesis=st.floats(-1e6, 1e6), ours=st.floats(-1e6, 1e6), tol=st.floats(0, 1e6))
def test_within_is_the_tolerance_band(thesis, ours, tol):
    row = Comparison({}, "q", thesis, ours, tolerance=tol)
    assert row.ok == (abs(ours - thesis) <= tol)
    assert row.difference == ours - thesis


def test_round_trip_and_the_earlier_layout():
    row = Comparison({"table": 3, "test": 1, "freq_hz": 100.0, "signal": "z"}, "open loop",
                     2.0, 2.1, "µm", 0.1, source="Table 3", cause="the run hit x")
    assert Comparison.from_dict(row.as_dict()) == row
    old = {"group": "creep", "label": "drift", "thesis": 1.0, "mechacell": 0.95,
           "unit": "µm", "tolerance": 0.1, "mode": "within", "pass": True}
    back = Comparison.from_dict(old)
    assert back.case == {"subject": "creep"} and back.quantity == "drift" and back.ok


def test_case_reads_as_text_and_rows_are_found():
    case = {"controller": "cascade", "test": 1, "hysteresis": False, "freq_hz": 80.0}
    assert case_text(case) == "cascade, test 1, no hysteresis, 80 Hz"
    rows = [Comparison(case, q, 1.0, 1.0) for q in ("primary", "active")]
    assert find(rows, "active", test=1).quantity == "active"
    with pytest.raises(LookupError, match="2 rows"):
        find(rows, test=1)
    with pytest.raises(LookupError, match="0 rows"):
        find(rows, "active", test=2)


def test_a_cause_is_the_limits_the_run_hit():
    ev = [SimpleNamespace(kind="limit_exceeded", channel="pea_voltage", fraction=0.43),
          SimpleNamespace(kind="amplifier_current_limit", channel="x", fraction=0.004),
          SimpleNamespace(kind="controller_saturation", channel="pid0", fraction=0.61)]
    text = limits_cause(ev)
    assert text == ("the run hit controller saturation on pid0 in 61 % of samples; "
                    "limit exceeded on pea_voltage in 43 % of samples")
    assert limits_cause(ev[1:2]) is None          # a few clipped samples explain nothing
    assert limits_cause([]) is None
