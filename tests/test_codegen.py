"""The C export of controller graphs: equal to the Python graph, in the loop, refusing
what it cannot do (mechacell.codegen, issue 22)."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from functools import lru_cache

import numpy as np
import pytest
from typer.testing import CliRunner

from mechacell.cli.main import app
from mechacell.codegen import (
    DOUBLE_TOLERANCE,
    CController,
    TestVectors,
    check_folder_sources,
    emit_c,
    export_c,
    vectors_from_inputs,
)
from mechacell.codegen.toolchain import compile_c
from mechacell.control import FIR, PID, ControllerGraph, Linear, LTIBlock, PIDParams
from mechacell.control.filters import bandpass, lowpass
from mechacell.errors import InputError, ToolchainError

pytestmark = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                                reason="no C compiler on this machine (CI installs gcc)")

STRICT = ("-Werror",)
SAMPLES = 2000


@lru_cache(maxsize=1)
def _awh():
    from mechacell.scenarios.awh.campaign import AWHCampaign

    return AWHCampaign()


@lru_cache(maxsize=1)
def _spindle():
    from mechacell.scenarios.spindle.campaign import SpindleCampaign

    return SpindleCampaign()


@lru_cache(maxsize=8)
def _device_export(which: str):
    if which == "awh":
        from mechacell.scenarios.awh.deploy import export_graph

        return export_graph(_awh(), SAMPLES)
    if which.startswith("bench"):
        from mechacell.scenarios.spindle.deploy import bench_export_graph

        _, bench, controller, axis = which.split("-")
        return bench_export_graph(bench, controller, axis, SAMPLES)
    from mechacell.scenarios.spindle.deploy import export_graph

    return export_graph(_spindle(), which, "x", SAMPLES)


DEVICES = ["awh", "pd", "p", "cascade", "ara", "bench-low-p-x", "bench-high-pd-y"]


@pytest.mark.parametrize("which", DEVICES)
def test_the_double_export_of_every_device_controller_equals_the_python_graph(which,
                                                                               tmp_path):
    graph, vectors, ports = _device_export(which)
    name = "c_" + which.replace("-", "_")
    res = export_c(graph, tmp_path, vectors, name=name, prefix=name, ports=ports)
    check = check_folder_sources(tmp_path, name, extra=STRICT)
    assert check.samples == SAMPLES
    assert check.relative <= DOUBLE_TOLERANCE
    # the outputs move (a replay of constants would pass trivially)
    assert np.ptp(vectors.out, axis=0).min() > 1e-3
    if which == "awh":
        assert res.source.switchable and set(vectors.sets) == {0, 1}
        assert "void c_awh_switch(c_awh_state *s, int set);" in res.source.header


@pytest.mark.parametrize("which", ["awh", "cascade"])
def test_a_float_export_differs_by_rounding_only(which, tmp_path):
    graph, vectors, ports = _device_export(which)
    export_c(graph, tmp_path, vectors, name="f", prefix="f", real="float", ports=ports)
    check = check_folder_sources(tmp_path, "f", extra=STRICT)
    # single precision: about 1e-7 relative per operation, 1e-6..1e-5 after the filters
    assert 0 < check.relative < 1e-4
    assert "typedef float f_real;" in (tmp_path / "f.h").read_text()


def _random_graph(rng) -> ControllerGraph:
    """Every block kind, a one-sample placeholder, a switching PID, random settings."""
    g = ControllerGraph(n_measurements=2, n_references=1, dt=1e-4)
    prev = g.previous()
    f = g.add(LTIBlock(lowpass(rng.uniform(50, 2000), int(rng.integers(1, 4)))),
              g.measurement(0))
    bp = g.add(LTIBlock(bandpass(rng.uniform(5, 50), rng.uniform(300, 900))),
               g.measurement(1))
    a = PIDParams(kp=rng.uniform(0.5, 3), ti=rng.uniform(1e-3, 1e-1),
                  td=rng.uniform(0, 1e-3), n=rng.uniform(5, 20), b=rng.uniform(0, 1),
                  c=rng.uniform(0, 1), u_min=-rng.uniform(0.2, 2), u_max=rng.uniform(0.2, 2))
    b = PIDParams(kp=rng.uniform(0.5, 3), ti=rng.uniform(1e-3, 1e-1))
    u = g.add(PID(a, b, switch_times=(rng.uniform(0.02, 0.08),)), g.reference(0), f)
    w = g.add(FIR(rng.standard_normal(int(rng.integers(1, 30)))), bp)
    s = g.add(Linear(rng.standard_normal((2, 3)), bias=rng.standard_normal(2), lo=[-3, -5],
                     hi=[3, 5]), u, w, prev)
    g.close(prev, s[0])
    g.set_outputs([s[0], s[1], u])
    return g


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_graphs_of_every_block_kind_run_the_same_in_c(seed):
    rng = np.random.default_rng(seed)
    g = _random_graph(rng)
    n = 1200
    meas = np.cumsum(rng.standard_normal((n, 2)), axis=0) * 0.05
    ref = np.sign(np.sin(np.arange(n) * 2e-2))[:, None]
    ctrl = CController(g)
    want = vectors_from_inputs(g, meas, ref).out
    got = ctrl.run(meas, ref)
    span = np.ptp(want, axis=0)
    assert np.all(span > 0)
    assert np.max(np.abs(got - want) / span) <= DOUBLE_TOLERANCE


def test_the_switch_is_bumpless_in_c_as_in_python():
    """A PID switched to a set with other gains carries its output on: the step in the
    output at the switch is no larger than the steps around it."""
    g = ControllerGraph(n_measurements=1, n_references=1, dt=1e-4)
    u = g.add(PID(PIDParams(kp=1.0, ti=0.01), PIDParams(kp=8.0, ti=0.002),
                  switch_times=(0.05,)), g.reference(0), g.measurement(0))
    g.set_outputs([u])
    n = 1000
    meas = 0.2 * np.sin(np.arange(n) * 1e-2)[:, None]
    ref = np.ones((n, 1))
    out = CController(g).run(meas, ref)[:, 0]
    k = 500
    assert abs(out[k] - out[k - 1]) < 3 * np.max(np.abs(np.diff(out[k - 20:k])))
    np.testing.assert_allclose(out, vectors_from_inputs(g, meas, ref).out[:, 0], rtol=0,
                               atol=1e-12 * np.ptp(out))


def test_two_exported_controllers_link_into_one_program(tmp_path):
    for which in ("awh", "pd"):
        graph, vectors, ports = _device_export(which)
        export_c(graph, tmp_path, vectors, name=f"ctl_{which}", prefix=f"ctl_{which}",
                 ports=ports, force=True)
    (tmp_path / "main.c").write_text("""
#include <stdio.h>
#include "ctl_awh.h"
#include "ctl_pd.h"
int main(void)
{
    ctl_awh_state a; ctl_pd_state b;
    double m3[CTL_AWH_N_MEAS] = {1e-6, 2e-6, 3e-6}, r3[CTL_AWH_N_REF] = {2e-5, 2e-5, 2e-5};
    double o3[CTL_AWH_N_OUT], m2[CTL_PD_N_MEAS] = {0.1, -0.2}, o1[CTL_PD_N_OUT];
    int k;
    ctl_awh_init(&a); ctl_pd_init(&b);
    for (k = 0; k < 100; k++) {
        if (k == 50) ctl_awh_switch(&a, 1);
        ctl_awh_step(&a, m3, r3, o3);
        ctl_pd_step(&b, m2, 0, o1);
    }
    printf("%.17g %.17g %g\\n", o3[0], o1[0], CTL_AWH_DT);
    return 0;
}
""")
    exe = compile_c([tmp_path / "main.c", tmp_path / "ctl_awh.c", tmp_path / "ctl_pd.c"],
                    tmp_path / "main", extra=STRICT)
    words = subprocess.run([str(exe)], capture_output=True, text=True,
                           check=True).stdout.split()
    assert all(np.isfinite(float(w)) for w in words) and float(words[2]) == 1e-4


def test_the_c_controller_in_the_loop_gives_the_awh_containment_of_the_python_graph():
    camp = _awh()
    py = camp.run_test(1).as_dict()
    c = camp.run_test(1, c_code=True).as_dict()
    for a, b in zip(py["components"], c["components"], strict=True):
        for q, v in a["dof"].items():
            if v["containment_pct"] is not None:
                assert abs(v["containment_pct"] - b["dof"][q]["containment_pct"]) <= 0.1
                assert v["containment_pct"] > 10      # the test measures real containment


def test_the_c_controller_in_the_loop_gives_the_spindle_containment_of_the_python_graph():
    camp = _spindle()
    py = camp.run("pd", 1).containment()
    c = camp.run("pd", 1, c_code=True).containment()
    assert np.all(py > 10)
    np.testing.assert_allclose(c, py, rtol=0, atol=0.1)


def test_the_header_has_the_contract_api():
    g = ControllerGraph(n_measurements=1, dt=1e-4)
    g.set_outputs([g.add(Linear([[2.0]]), g.measurement(0))])
    src = emit_c(g)
    for text in ("#define MC_N_MEAS 1", "#define MC_N_REF 0", "#define MC_N_OUT 1",
                 "#define MC_DT 0.0001", "} mc_state;", "void mc_init(mc_state *s);",
                 "void mc_step(mc_state *s, const double *meas, const double *ref, "
                 "double *out);"):
        assert text in src.header
    assert "mc_switch" not in src.header              # no parameter sets, no switch
    assert "malloc" not in src.source and re.findall(r"#include <(\w+)\.h>", src.source) == [
        "math"]
    # file-scope data is const tables only: no mutable globals
    assert not re.findall(r"^(?:static )?(?!const)\w+ \w+(?:\[\d*\])?\s*[=;]", src.source,
                          flags=re.M)


def test_vectors_round_trip_through_their_csv(tmp_path):
    graph, vectors, _ = _device_export("awh")
    path = tmp_path / "v.csv"
    path.write_text(vectors.csv_text())
    back = TestVectors.read_csv(path, 3, 3, 3)
    assert np.array_equal(back.meas, vectors.meas) and np.array_equal(back.out, vectors.out)
    assert np.array_equal(back.sets, vectors.sets)
    assert path.read_text().splitlines()[0] == (
        "k,meas0,meas1,meas2,ref0,ref1,ref2,out0,out1,out2,set")


# --- refusals ---------------------------------------------------------------------------

class _Custom(Linear):
    kind = 99


def test_a_block_the_exporter_cannot_emit_is_named():
    g = ControllerGraph(n_measurements=1, dt=1e-4)
    g.set_outputs([g.add(_Custom([[1.0]]), g.measurement(0), name="mystery")])
    with pytest.raises(InputError, match="'mystery'.*cannot be exported"):
        emit_c(g)


def test_bad_prefixes_real_types_and_schedules_are_refused():
    g = ControllerGraph(n_measurements=1, n_references=1, dt=1e-4)
    a, b = PIDParams(kp=1.0), PIDParams(kp=2.0)
    u1 = g.add(PID(a, b, (0.1,)), g.reference(0), g.measurement(0), name="one")
    u2 = g.add(PID(a, b, (0.2,)), g.reference(0), g.measurement(0), name="two")
    g.set_outputs([u1, u2])
    with pytest.raises(InputError, match="'one' and 'two' switch"):
        emit_c(g)
    h = ControllerGraph(n_measurements=1, dt=1e-4)
    h.set_outputs([h.add(Linear([[1.0]]), h.measurement(0))])
    for prefix in ("1abc", "a-b", "", "x" * 41):
        with pytest.raises(InputError, match="prefix"):
            emit_c(h, prefix=prefix)
    with pytest.raises(InputError, match="real type"):
        emit_c(h, real="long double")


def test_an_export_never_overwrites_a_folder_with_files_unless_forced(tmp_path):
    graph, vectors, ports = _device_export("p")
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match="holds files"):
        export_c(graph, tmp_path, vectors, name="p")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]
    export_c(graph, tmp_path, vectors, name="p", force=True)
    assert (tmp_path / "notes.txt").read_text() == "mine"
    assert (tmp_path / "p.c").is_file()


def test_a_missing_compiler_is_one_clear_error(monkeypatch, tmp_path):
    monkeypatch.setenv("CC", "/nonexistent/cc")
    g = ControllerGraph(n_measurements=1, dt=1e-4)
    g.set_outputs([g.add(Linear([[1.0]]), g.measurement(0))])
    with pytest.raises(ToolchainError, match="not on the PATH"):
        CController(g)
    res = CliRunner().invoke(app, ["spindle", "export-c", "--controller", "p", "--out",
                                   str(tmp_path / "o"), "--check"])
    assert res.exit_code == 7 and "Traceback" not in res.output
    assert not (tmp_path / "o").exists()        # refused before any work


def test_export_c_commands(tmp_path):
    runner = CliRunner()
    res = runner.invoke(app, ["awh", "export-c", "--out", str(tmp_path / "awh"), "--check",
                              "--samples", "600", "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["passed"] is True and doc["check"]["relative_to_range"] <= DOUBLE_TOLERANCE
    assert doc["parameter_sets"] == 2 and doc["prefix"] == "awh"
    # a taken folder: one message, exit 2, nothing replaced
    before = (tmp_path / "awh" / "awh_pid.c").read_text()
    res = runner.invoke(app, ["awh", "export-c", "--out", str(tmp_path / "awh")])
    assert res.exit_code == 2 and "holds files" in " ".join(res.output.split())
    assert (tmp_path / "awh" / "awh_pid.c").read_text() == before
    res = runner.invoke(app, ["spindle", "export-c", "--controller", "lqr", "--out",
                              str(tmp_path / "x")])
    assert res.exit_code == 2 and "controller must be one of" in res.output
    res = runner.invoke(app, ["spindle", "export-c", "--controller", "pd", "--axis", "z",
                              "--out", str(tmp_path / "x")])
    assert res.exit_code == 2 and "axis must be x or y" in res.output
    res = runner.invoke(app, ["spindle", "export-c", "--controller", "pd", "--bench", "low",
                              "--out", str(tmp_path / "x")])
    # the message as words: rich wraps it at the terminal's width
    assert res.exit_code == 2 and "has controllers p, not 'pd'" in " ".join(res.output.split())
    res = runner.invoke(app, ["spindle", "export-c", "--controller", "ara", "--bench", "low",
                              "--out", str(tmp_path / "x")])
    assert res.exit_code == 2 and "on a bench" in res.output
    res = runner.invoke(app, ["spindle", "export-c", "--controller", "ara", "--axis", "y",
                              "--out", str(tmp_path / "ara"), "--samples", "600", "--float",
                              "--check", "--json"])
    doc = json.loads(res.stdout)
    assert res.exit_code == 0 and doc["real"] == "float" and doc["passed"] is None
    assert doc["check"]["relative_to_range"] < 1e-4 and "analog path" in doc["notes"][0]


def test_block_names_that_are_c_keywords_or_clash_still_compile():
    g = ControllerGraph(n_measurements=1, dt=1e-4)
    prev = g.previous()
    a = g.add(Linear([[2.0, 0.5]]), g.measurement(0), prev, name="int")
    b = g.add(FIR([0.5, 0.5]), a, name="Int")
    c = g.add(Linear([[1.0]]), b, name="bus")
    d = g.add(Linear([[1.0]]), c, name="previous0")
    g.close(prev, d)
    g.set_outputs([d])
    meas = np.linspace(0, 1, 50)[:, None]
    got = CController(g).run(meas)
    np.testing.assert_array_equal(got, vectors_from_inputs(g, meas).out)


def test_the_c_controller_reports_the_limit_events_of_the_python_graph():
    """A PID driven into its limits by a disturbance: the run with the C code in the loop
    has the Python run's outputs and its controller-saturation events, sample for sample."""
    import control

    from mechacell.sim import ActuatorChannel, Plant, Sensor, simulate
    from mechacell.sim.disturbances import Sines

    m, c, k = 1.0, 60.0, 4e6
    sys = control.ss([[0, 1], [-k / m, -c / m]], [[0, 0], [1 / m, 1 / m]], [[1, 0]], [[0, 0]],
                     inputs=["f_act", "f_dist"], outputs=["x"], states=["x", "v"])
    plant = Plant(sys, [ActuatorChannel(dac=None, name="act")], [Sensor(0)])
    g = ControllerGraph(1, 1, 1e-4)
    g.set_outputs([g.add(PID(PIDParams(kp=2e6, ti=5e-3, td=2e-4, u_min=-40.0, u_max=40.0)),
                         g.reference(0), g.measurement(0), name="tight")])
    dist = lambda t: np.column_stack([Sines((150.0,), (200.0,))(t)])  # noqa: E731
    py = simulate(plant, g, 0.2, disturbances=dist)
    cc = simulate(plant, CController(g), 0.2, disturbances=dist)
    assert [e.as_dict() for e in py.events] == [e.as_dict() for e in cc.events]
    assert any(e.kind == "controller_saturation" and e.channel == "tight" for e in py.events)
    np.testing.assert_array_equal(py.dac, cc.dac)
