import pytest

from mechacell.errors import InputError
from mechacell.piezo.catalog import list_catalog, load_actuator, load_amplifier


def test_derived_values_are_computed():
    pea = load_actuator("pst150")
    assert pea.linear.stiffness == pytest.approx(60e6)
    assert pea.linear.capacitance == pytest.approx(7.2e-6)
    # Tem = Km * stroke / span (blocked force over voltage span)
    assert pea.transformer_ratio == pytest.approx(60e6 * 40e-6 / 180.0)
    assert pea.blocked_force == pytest.approx(2400.0)


@pytest.mark.parametrize("ref", ["pst150", "PST 150/10/40 VS15", "pst1000-25",
                                 "pst1000-16-40-vs25"])
def test_every_actuator_loads(ref):
    assert load_actuator(ref).linear.stiffness > 0


@pytest.mark.parametrize("ref", ["svr150-3", "SVR150/3", "le500-200"])
def test_every_amplifier_loads(ref):
    amp = load_amplifier(ref)
    assert amp.v_max > amp.v_min


def test_catalog_lists_the_thesis_parts():
    cat = list_catalog()
    assert {"pst150-10-40-vs15", "pst1000-25-40-vs35", "pst1000-16-40-vs25"} <= set(
        cat["actuator"])
    assert {"svr150-3", "le500-200"} <= set(cat["amplifier"])


GOOD = """name = "my stack"
stroke_um = 20.0
stiffness_n_per_um = 100.0
capacitance_uf = 1.0
voltage_min = 0.0
voltage_max = 150.0
"""


def test_user_file(tmp_path):
    p = tmp_path / "mine.toml"
    p.write_text(GOOD)
    assert load_actuator(p).linear.d33 == pytest.approx(20e-6 / 150.0)


@pytest.mark.parametrize("change, field", [
    ("capacitance_uf = -1.0", "capacitance_uf"),
    ("stiffness_n_per_um = nan", "stiffness_n_per_um"),
    ("voltage_min = 200.0", "voltage_min"),
    ("colour = 'red'", "colour"),
])
def test_bad_actuator_file_names_the_field(tmp_path, change, field):
    key = change.split(" = ")[0]
    lines = [ln for ln in GOOD.splitlines() if not ln.startswith(key + " ")]
    p = tmp_path / "bad.toml"
    p.write_text("\n".join(lines + [change]) + "\n")
    with pytest.raises(InputError, match=field):
        load_actuator(p)


def test_unknown_and_malformed(tmp_path):
    with pytest.raises(InputError, match="unknown actuator"):
        load_actuator("pst9999")
    p = tmp_path / "broken.toml"
    p.write_text("name = ")
    with pytest.raises(InputError, match="not valid TOML"):
        load_actuator(p)
