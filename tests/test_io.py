import numpy as np
import pytest
import scipy.io

from mechacell.errors import InputError
from mechacell.io.measurements import read_loop

T = np.arange(0, 0.05, 1e-4)
V = 75 + 75 * np.sin(2 * np.pi * 40 * T)
X_UM = 0.2 * V


def write_csv(path, header="t,v,x", rows=None):
    rows = rows if rows is not None else [f"{a},{b},{c}" for a, b, c in zip(T, V, X_UM,
                                                                           strict=True)]
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    return path


def test_csv_roundtrip_in_si(tmp_path):
    rec = read_loop(write_csv(tmp_path / "loop.csv"))
    np.testing.assert_allclose(rec.x, X_UM * 1e-6)
    np.testing.assert_allclose(rec.v, V)
    assert rec.dt == pytest.approx(1e-4)


@pytest.mark.parametrize("header, rows, message", [
    ("t,v", None, "missing column 'x'"),
    ("t,v,x", ["0,1,2", "1e-4,nan,2"] + [f"{i}e-4,1,2" for i in range(2, 20)], "non-finite"),
    ("t,v,x", ["0,1,2", "0,1,2"] + [f"{i}e-4,1,2" for i in range(2, 20)], "increase strictly"),
    ("t,v,x", ["0,1,2", "1e-4,1"] + [f"{i}e-4,1,2" for i in range(2, 20)], "no value"),
    ("t,v,x", ["0,1,abc"] + [f"{i}e-4,1,2" for i in range(1, 20)], "not a number"),
])
def test_csv_bad_input(tmp_path, header, rows, message):
    if rows is None:
        rows = [f"{a},{b}" for a, b in zip(T, V, strict=True)]
    with pytest.raises(InputError, match=message):
        read_loop(write_csv(tmp_path / "bad.csv", header, rows))


def test_mat_v5_vectors_and_mismatch(tmp_path):
    p = tmp_path / "loop.mat"
    scipy.io.savemat(p, {"t": T, "v": V, "x": X_UM})
    rec = read_loop(p)
    np.testing.assert_allclose(rec.x, X_UM * 1e-6)
    scipy.io.savemat(p, {"t": T, "v": V, "x": X_UM[:-3]})
    with pytest.raises(InputError, match="mismatched lengths"):
        read_loop(p)


def _dspace_struct():
    y = np.zeros((1, 2), dtype=[("Name", "O"), ("Path", "O"), ("Data", "O")])
    y[0, 0] = ("ADC1", "Model Root/Sensor", X_UM)
    y[0, 1] = ("DAC1", "Model Root/Amplifier", V)
    return {"X": {"Data": T, "Name": "Time"}, "Y": y}


def test_mat_v5_dspace_recording(tmp_path):
    p = tmp_path / "rec.mat"
    scipy.io.savemat(p, {"run1": _dspace_struct()})
    rec = read_loop(p, signals={"v": "DAC1", "x": "Sensor"})
    np.testing.assert_allclose(rec.v, V)
    np.testing.assert_allclose(rec.t, T)
    with pytest.raises(InputError, match="no signal named 'ADC7'"):
        read_loop(p, signals={"v": "DAC1", "x": "ADC7"})


def _write_v73(path, build):
    import h5py

    with h5py.File(path, "w", userblock_size=512) as f:
        build(f)
    header = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: test HDF5 schema 1.00 ."
    with open(path, "r+b") as fh:
        fh.write(header.ljust(116, b" ") + b"\0" * 8 + b"\x00\x02" + b"IM")


def _char(f, name, text, group):
    ds = group.create_dataset(name, data=np.array([[ord(c)] for c in text], dtype=np.uint16))
    ds.attrs["MATLAB_class"] = np.bytes_("char")
    return ds


def test_mat_v73_vectors(tmp_path):
    p = tmp_path / "loop73.mat"
    _write_v73(p, lambda f: [f.create_dataset(k, data=a[None, :]) for k, a in
                             (("t", T), ("v", V), ("x", X_UM))])
    rec = read_loop(p)
    np.testing.assert_allclose(rec.x, X_UM * 1e-6)


def test_mat_v73_dspace_recording(tmp_path):
    import h5py

    def build(f):
        refs = f.create_group("#refs#")
        rec = f.create_group("rec")
        x = rec.create_group("X")
        x.create_dataset("Data", data=T[None, :])
        _char(f, "Name", "Time", x)
        names, datas = [], []
        for i, (name, data) in enumerate((("ADC1", X_UM), ("DAC1", V))):
            names.append(_char(f, f"n{i}", name, refs).ref)
            datas.append(refs.create_dataset(f"d{i}", data=data[None, :]).ref)
        y = rec.create_group("Y")
        y.create_dataset("Name", data=np.array([names]).T, dtype=h5py.ref_dtype)
        y.create_dataset("Data", data=np.array([datas]).T, dtype=h5py.ref_dtype)

    p = tmp_path / "rec73.mat"
    _write_v73(p, build)
    rec = read_loop(p, signals={"v": "DAC1", "x": "ADC1"})
    np.testing.assert_allclose(rec.v, V)
    np.testing.assert_allclose(rec.x, X_UM * 1e-6)


def test_mat_without_signals_and_unknown_format(tmp_path):
    p = tmp_path / "other.mat"
    scipy.io.savemat(p, {"voltage": V})
    with pytest.raises(InputError, match="no variable named"):
        read_loop(p)
    q = tmp_path / "loop.xlsx"
    q.write_text("x")
    with pytest.raises(InputError, match="unknown data format"):
        read_loop(q)
    with pytest.raises(InputError, match="not found"):
        read_loop(tmp_path / "missing.csv")
    broken = tmp_path / "broken.mat"
    broken.write_bytes(b"not a mat file at all" * 10)
    with pytest.raises(InputError, match="MATLAB"):
        read_loop(broken)
