import numpy as np
import pytest

from mechacell.errors import InputError
from mechacell.piezo.linear import LinearStack


def pst150():
    return LinearStack.from_datasheet(stroke=40e-6, voltage_span=180.0, stiffness=60e6,
                                      capacitance=7.2e-6)


def test_static_stroke_and_blocked_force():
    pea = pst150()
    assert pea.free_stroke(180.0) == pytest.approx(40e-6)
    # blocked force = Km * free stroke (eq. 6 at zero elongation)
    assert pea.blocked_force(180.0) == pytest.approx(60e6 * 40e-6)
    assert pea.force(180.0, 0.0) == pytest.approx(pea.blocked_force(180.0))
    # zero force at free elongation
    assert pea.force(180.0, pea.free_stroke(180.0)) == pytest.approx(0.0, abs=1e-9)


def test_eq5_and_eq6_are_inverse():
    pea = pst150()
    v, f = 90.0, 500.0
    dl = pea.elongation(v, f)
    # eq. 6 gives the force the stack exerts; under compressive load f it balances -f
    assert pea.force(v, dl) == pytest.approx(f)


def test_stroke_against_spring_is_series_division():
    pea = pst150()
    kf = 25.72e6
    s = pea.stroke_against_spring(180.0, kf)
    # force balance: Km (d33 V - s) = kf s
    assert pea.stiffness * (pea.free_stroke(180.0) - s) == pytest.approx(kf * s)


def test_from_layers_closed_form():
    area, h, n = 1e-4, 1e-4, 400
    s33, d33, eps = 20e-12, 600e-12, 3000 * 8.854e-12
    pea = LinearStack.from_layers(area=area, thickness=h, n_layers=n, s33e=s33, d33=d33,
                                  eps33t=eps)
    assert pea.stiffness == pytest.approx(area / (n * h * s33))
    assert pea.d33 == pytest.approx(n * d33)
    assert pea.capacitance == pytest.approx(n * eps * area / h)


def test_charge_eq7():
    pea = pst150()
    assert pea.charge(100.0) == pytest.approx(7.2e-4)
    assert pea.charge(0.0, 100.0) == pytest.approx(-pea.d33 * 100.0)


@pytest.mark.parametrize("field", ["stiffness", "d33", "capacitance"])
def test_rejects_non_positive(field):
    kwargs = {"stiffness": 1e6, "d33": 1e-7, "capacitance": 1e-6} | {field: -1.0}
    with pytest.raises(InputError, match=field):
        LinearStack(**kwargs)
    kwargs[field] = np.nan
    with pytest.raises(InputError, match=field):
        LinearStack(**kwargs)
