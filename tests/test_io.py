"""Output layer: HDF5 layout, XDMF readable by meshio, checkpoint, plot, progress."""

import io
import json
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest

from sphdmg.io.hdf5 import OutputWriter
from sphdmg.io.plot import plot_gauges
from sphdmg.io.progress import Progress
from sphdmg.io.xdmf import write_xdmf

N = 10
TIMES = [0.0, 1.5e-6, 3.0e-6]
STEPS = [0, 150, 300]
DECK = {"title": "Flyer plate test", "end_time": 3e-6}


def _snapshot(k):
    rng = np.random.default_rng(k)
    return {
        "position": np.column_stack([rng.random((N, 2)), np.zeros(N)]),  # 2D, padded
        "velocity": rng.normal(size=(N, 3)),
        "stress_voigt": rng.normal(size=(N, 6)) * 1e9,
        "damage": rng.random(N),
        "body": (np.arange(N) >= 6).astype(np.int64),  # writer must store int32
        "extra": {"density": 2700.0 + rng.random(N), "neighbours": np.arange(N, dtype=np.int32)},
    }


@pytest.fixture
def result(tmp_path):
    path = tmp_path / "run.h5"
    snaps = [_snapshot(k) for k in range(3)]
    t = np.linspace(0, 3e-6, 31)
    gauges = {
        "front": {"time": t, "stress_xx": -5e9 * np.sin(t / 3e-6), "velocity_x": 100 * t / 3e-6},
        "back": {"time": t, "stress_xx": -2e9 * np.sin(t / 3e-6), "velocity_x": 50 * t / 3e-6},
    }
    energy = {"time": t, "kinetic": 1 - t, "strain": t, "total": np.ones_like(t)}
    with OutputWriter(path, json.dumps(DECK), ["flyer", "target"], 2) as out:
        for k, s in enumerate(snaps):
            out.write_snapshot(STEPS[k], TIMES[k], s["position"], s["velocity"],
                               s["stress_voigt"], s["damage"], s["body"], extra=s["extra"])
        out.write_gauges({"front": {"time": t[:5], "stress_xx": t[:5]}})  # rewritten below
        out.write_gauges(gauges)
        out.write_energy(energy)
        out.write_summary({"steps": 300, "wall_seconds": 1.25})
    return path, snaps, gauges, energy


def test_hdf5_layout(result):
    path, snaps, gauges, energy = result
    with h5py.File(path, "r") as f:
        assert json.loads(f.attrs["deck"]) == DECK
        assert json.loads(f.attrs["body_names"]) == ["flyer", "target"]
        assert f.attrs["dimension"] == 2
        assert sorted(f["snapshots"]) == ["000000", "000001", "000002"]
        for k, s in enumerate(snaps):
            g = f[f"snapshots/{k:06d}"]
            assert g.attrs["time"] == TIMES[k] and g.attrs["step"] == STEPS[k]
            assert set(g) == {"position", "velocity", "stress", "damage", "body",
                              "density", "neighbours"}
            for name, shape in [("position", (N, 3)), ("velocity", (N, 3)),
                                ("stress", (N, 6)), ("damage", (N,))]:
                assert g[name].shape == shape and g[name].dtype == np.float64
            assert g["body"].dtype == np.int32
            np.testing.assert_array_equal(g["position"][()], s["position"])
            np.testing.assert_array_equal(g["stress"][()], s["stress_voigt"])
            np.testing.assert_array_equal(g["body"][()], s["body"])
            np.testing.assert_array_equal(g["density"][()], s["extra"]["density"])
        for name, series in gauges.items():
            assert set(f[f"gauges/{name}"]) == set(series)
            for q, values in series.items():
                np.testing.assert_array_equal(f[f"gauges/{name}/{q}"][()], values)
        assert set(f["energy"]) == set(energy)
        np.testing.assert_array_equal(f["energy/total"][()], energy["total"])
        assert "checkpoint" not in f  # it has a file of its own (io.checkpoint)
        assert dict(f["summary"].attrs) == {"steps": 300, "wall_seconds": 1.25}


def test_snapshot_shape_is_checked(tmp_path):
    with OutputWriter(tmp_path / "bad.h5", "{}", ["a"], 3) as out:
        with pytest.raises(ValueError, match="position"):
            out.write_snapshot(0, 0.0, np.zeros((N, 2)), np.zeros((N, 3)), np.zeros((N, 6)),
                               np.zeros(N), np.zeros(N))


def test_xdmf_read_by_meshio(result):
    meshio = pytest.importorskip("meshio")
    path, snaps, _, _ = result
    xdmf = path.with_suffix(".xdmf")
    assert xdmf.exists()
    # Regenerating from the closed file gives the same document.
    before = xdmf.read_text()
    assert write_xdmf(path) == xdmf and xdmf.read_text() == before

    with meshio.xdmf.TimeSeriesReader(xdmf) as reader:
        points, cells = reader.read_points_cells()
        np.testing.assert_array_equal(points, snaps[0]["position"])
        assert cells[0].type == "vertex" and len(cells[0].data) == N
        assert reader.num_steps == 3
        for k, s in enumerate(snaps):
            t, point_data, _ = reader.read_data(k)
            assert t == TIMES[k]
            np.testing.assert_array_equal(point_data["position"], s["position"])
            np.testing.assert_array_equal(point_data["velocity"], s["velocity"])
            assert "stress" not in point_data  # six Scalar columns meshio does not read (io.xdmf)
            np.testing.assert_array_equal(point_data["damage"], s["damage"])
            np.testing.assert_array_equal(point_data["body"], s["body"])
            np.testing.assert_array_equal(point_data["density"], s["extra"]["density"])


def test_xdmf_structure(result):
    path, _, _, _ = result
    root = ET.parse(path.with_suffix(".xdmf")).getroot()
    assert root.tag == "Xdmf" and root.get("Version").startswith("3")
    grids = root.findall("Domain/Grid/Grid")
    assert len(grids) == 3
    for k, grid in enumerate(grids):
        geometry = grid.find("Geometry")
        assert geometry.get("GeometryType") == "XYZ"
        assert geometry.find("DataItem").text.strip() == f"run.h5:/snapshots/{k:06d}/position"
        attrs = {a.get("Name"): a for a in grid.findall("Attribute")}
        assert "stress" not in attrs  # a Tensor6 of Voigt columns, which readers label in another order
        components = grid.findall("Information[@Name='stress']/Attribute")
        assert [a.get("Name") for a in components] == [f"stress_{c}" for c in ("xx", "yy", "zz", "yz", "xz", "xy")]
        assert all(a.get("AttributeType") == "Scalar" for a in components)
        assert attrs["velocity"].get("AttributeType") == "Vector"
        assert attrs["damage"].get("AttributeType") == "Scalar"
        assert attrs["body"].find("DataItem").get("NumberType") == "Int"
        assert all(a.get("Center") == "Node" for a in attrs.values())
    topology = grids[0].find("Topology")
    assert topology.get("TopologyType") == "Polyvertex"
    assert topology.get("NumberOfElements") == str(N)


class _TinyState:
    """What io.checkpoint reads of a state: its clock and persistent fields."""

    def __init__(self, step, seed):
        self.time, self.step = step * 1e-8, step
        rng = np.random.default_rng(seed)
        self.arrays = {"position": rng.random((N, 3)), "damage": rng.random(5 * N)}

    def persistent(self):
        return self.arrays

    def load_persistent(self, arrays, version):
        self.arrays = {k: arrays[k] for k in self.arrays}
        return set(self.arrays)


def _write(path, state, **attrs):
    from sphdmg.io.checkpoint import write_checkpoint

    t = np.arange(state.step + 1) * 1e-8
    write_checkpoint(path, state, {"energy_initial": 1.5, "first_dt": 1e-8, **attrs}, snapshots=3, result_file="run.h5",
                     deck_json=json.dumps(DECK), gauges={"front": {"time": t, "stress_xx": -t}},
                     energy={"time": t[::10], "total": np.ones_like(t[::10])})


def test_checkpoint_round_trip(tmp_path):
    from sphdmg.io.checkpoint import checkpoint_path, find_checkpoint, load_checkpoint, read_checkpoint

    path = checkpoint_path(tmp_path / "run.h5")
    assert path.name == "run.checkpoint.h5"
    written = _TinyState(300, 1)
    _write(path, written, tag="end")
    assert find_checkpoint(tmp_path / "run.h5") == path and find_checkpoint(path) == path
    checkpoint = read_checkpoint(path)
    assert (checkpoint.step, checkpoint.time, checkpoint.snapshots) == (300, 3e-6, 3)
    assert checkpoint.result_file == tmp_path / "run.h5"
    assert json.loads(checkpoint.deck_json) == DECK and checkpoint.attrs["tag"] == "end"
    np.testing.assert_array_equal(checkpoint.gauges["front"]["stress_xx"], -np.arange(301) * 1e-8)
    read_back = _TinyState(0, 2)
    assert load_checkpoint(checkpoint, read_back) == {"position", "damage"}
    assert (read_back.step, read_back.time) == (300, 3e-6)
    for key, array in written.arrays.items():
        np.testing.assert_array_equal(read_back.arrays[key], array)


def test_a_checkpoint_interrupted_while_written_leaves_the_previous_one(tmp_path, monkeypatch):
    from sphdmg.io.checkpoint import read_checkpoint

    path = tmp_path / "run.checkpoint.h5"
    _write(path, _TinyState(100, 1))
    calls = []

    def dies_half_way(self, name, **kwargs):
        calls.append(name)
        if len(calls) == 2:  # the second field: the new file holds half a state
            raise KeyboardInterrupt
        return create_dataset(self, name, **kwargs)

    create_dataset = h5py.Group.create_dataset
    monkeypatch.setattr(h5py.Group, "create_dataset", dies_half_way)
    with pytest.raises(KeyboardInterrupt):
        _write(path, _TinyState(200, 2))
    monkeypatch.undo()
    assert read_checkpoint(path).step == 100  # whole, and the earlier one


def test_a_file_without_checkpoint_says_so(tmp_path):
    from sphdmg.io.checkpoint import find_checkpoint, read_checkpoint
    from sphdmg.state import CheckpointError

    path = tmp_path / "nockpt.h5"
    with OutputWriter(path, "{}", ["a"], 1):
        pass
    with pytest.raises(CheckpointError, match="no checkpoint beside it"):
        find_checkpoint(path)
    with pytest.raises(CheckpointError, match="not a sphdmg checkpoint"):
        read_checkpoint(path)
    (tmp_path / "text.checkpoint.h5").write_text("not HDF5")
    with pytest.raises(CheckpointError, match="cannot be read as a checkpoint"):
        read_checkpoint(tmp_path / "text.checkpoint.h5")


def test_plot_gauges(result, tmp_path):
    path, _, gauges, _ = result
    t = gauges["front"]["time"]
    png = plot_gauges(path, tmp_path / "stress.png",
                      reference={"analytic": (t, -4e9 * np.ones_like(t))})
    assert png.stat().st_size > 1000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert plot_gauges(path, tmp_path / "v.png", quantity="velocity_x").stat().st_size > 1000
    with pytest.raises(ValueError, match="stress_yy"):
        plot_gauges(path, tmp_path / "none.png", quantity="stress_yy")


def test_progress_silent_for_short_run():
    stream = io.StringIO()
    bar = Progress(1e-5, stream=stream, min_seconds=60.0)
    for i in range(100):
        bar.update(i * 1e-7, i)
    bar.close()
    assert stream.getvalue() == ""


def test_progress_plain_lines_when_not_a_tty():
    stream = io.StringIO()
    bar = Progress(1e-5, stream=stream, min_seconds=0.0)
    for i in range(101):
        bar.update(i * 1e-7, i)
    bar.close()
    lines = stream.getvalue().splitlines()
    assert 1 <= len(lines) <= 11 and "\r" not in stream.getvalue()
    assert "step 0" in lines[0] and "100.0 %" in lines[-1]


def test_progress_redraws_on_a_tty():
    class Tty(io.StringIO):
        def isatty(self):
            return True

    stream = Tty()
    bar = Progress(1e-5, stream=stream, min_seconds=0.0)
    for i in range(1000):  # fast loop: throttled to very few frames
        bar.update(i * 1e-8, i)
    bar.close()
    text = stream.getvalue()
    assert text.startswith("\r[") and text.endswith("\n") and text.count("\r") <= 5
    assert "step 999" in text  # close() draws the final state


def test_several_result_files_are_overlaid_by_label(result, tmp_path):
    from sphdmg.io.plot import overlay_curves

    path = result[0]
    other = tmp_path / "other.h5"
    other.write_bytes(path.read_bytes())
    curves, _ = overlay_curves([path, other], "stress_xx", labels=["mode 2", "mode 3"], gauge="front")
    assert list(curves) == ["mode 2", "mode 3"]
    curves, _ = overlay_curves([path, other], "stress_xx")
    # gauges in the file's (alphabetical) order
    assert list(curves) == ["run: back", "run: front", "other: back", "other: front"]
    assert list(overlay_curves(path, "stress_xx")[0]) == ["back", "front"]  # one file: by gauge, as before
    with pytest.raises(ValueError, match="2 labels for 1 files"):
        overlay_curves([path], "stress_xx", labels=["a", "b"])
    with pytest.raises(ValueError, match=r"no gauge 'side' recording 'stress_xx' .* \(available: \['back', 'front'\]\)"):
        overlay_curves(path, "stress_xx", gauge="side")
    assert plot_gauges([path, other], tmp_path / "both.png", gauge="back").stat().st_size > 1000
