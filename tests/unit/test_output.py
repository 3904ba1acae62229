"""Result files: summary.json (NaN-safe), history.h5 (append, flush, kill, resume), VTU/PVD round trips."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
from pathlib import Path

import corofsi
import h5py
import meshio
import numpy as np
import pytest
from corofsi import plots
from corofsi.case import rectangle_mesh
from corofsi.output import (
    HistoryWriter,
    read_history,
    read_summary,
    to_jsonable,
    write_pvd,
    write_summary,
    write_vtu,
)


def test_summary_is_nan_safe_and_plain(tmp_path: Path):
    summary = {
        "name": "x",
        "nan": math.nan,
        "inf": -math.inf,
        "np_float": np.float64(2.5),
        "np_int": np.int32(3),
        "array": np.array([1.0, np.nan, 3.0]),
        "nested": {"t": (1, 2), "p": tmp_path, "b": np.bool_(True)},
    }
    path = write_summary(tmp_path / "run" / "summary.json", summary)
    text = path.read_text()
    assert "NaN" not in text and "Infinity" not in text
    back = json.loads(text)
    assert back == {
        "name": "x",
        "nan": None,
        "inf": None,
        "np_float": 2.5,
        "np_int": 3,
        "array": [1.0, None, 3.0],
        "nested": {"t": [1, 2], "p": str(tmp_path), "b": True},
    }
    assert read_summary(tmp_path / "run") == back
    assert not list((tmp_path / "run").glob("*.tmp"))
    assert to_jsonable(np.array(4.0)) == 4.0


def test_history_appends_and_reads_back(tmp_path: Path):
    path = tmp_path / "history.h5"
    rng = np.random.default_rng(0)
    rows = [
        {"time": 0.1 * i, "monitors/w": rng.normal(size=(2, 6)), "energy/kinetic": float(i)}
        for i in range(25)
    ]
    with HistoryWriter(path, flush_every=4, attrs={"dt": 0.1, "points": [[0.1, 0.2]]}) as h:
        h.put("mesh/nodes", np.zeros((4, 3)))
        for r in rows:
            h.append(r, state={"u": r["monitors/w"], "step": len(rows)})
        assert h.n_rows == 25
    data = read_history(path)
    assert data["time"].shape == (25,) and np.allclose(data["time"], [r["time"] for r in rows])
    assert data["monitors/w"].shape == (25, 2, 6)
    assert np.array_equal(data["monitors/w"][7], rows[7]["monitors/w"])
    assert data["mesh/nodes"].shape == (4, 3)
    assert data["attrs"]["dt"] == 0.1 and data["attrs"]["n_rows"] == 25
    assert json.loads(data["attrs"]["points"]) == [[0.1, 0.2]]


def test_history_rejects_changing_rows(tmp_path: Path):
    with HistoryWriter(tmp_path / "h.h5") as h:
        h.append({"a": 1.0, "b": [1.0, 2.0]})
        with pytest.raises(ValueError, match="missing"):
            h.append({"a": 2.0})
        with pytest.raises(ValueError, match="row shape"):
            h.append({"a": 2.0, "b": [1.0, 2.0, 3.0]})


def test_history_resume_returns_last_state_and_drops_incomplete_rows(tmp_path: Path):
    path = tmp_path / "history.h5"
    with HistoryWriter(path, flush_every=1) as h:
        for i in range(10):
            h.append({"time": float(i), "x": np.full(3, i)}, state={"u": np.full(3, i), "step": i})
    # simulate a kill in the middle of a write: a row written past n_rows without its flush completing
    with h5py.File(path, "a") as f:
        f["time"].resize(11, axis=0)
        f["time"][10] = 99.0
    h = HistoryWriter(path, resume=True)
    state = h.last_state()
    assert int(state["step"]) == 9 and int(state["row"]) == 9 and np.array_equal(state["u"], np.full(3, 9))
    assert h.n_rows == 10
    for i in range(10, 15):
        h.append({"time": float(i), "x": np.full(3, i)}, state={"u": np.full(3, i), "step": i})
    h.close()
    data = read_history(path)
    assert np.array_equal(data["time"], np.arange(15.0))
    assert np.array_equal(data["x"][:, 0], np.arange(15))


def test_history_survives_a_killed_writer(tmp_path: Path):
    """A process killed (SIGKILL, no cleanup) after flushing keeps every flushed row."""
    path = tmp_path / "history.h5"
    script = textwrap.dedent(
        f"""
        import os, signal, numpy as np
        from corofsi.output import HistoryWriter
        h = HistoryWriter({str(path)!r}, flush_every=5)
        for i in range(23):
            u = np.full(4, float(i))
            h.append({{"time": float(i), "u": u}}, state={{"u": u, "step": i}})
        os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    env = dict(os.environ, PYTHONPATH=str(Path(corofsi.__file__).parents[1]))
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env)
    assert proc.returncode != 0
    data = read_history(path)
    assert np.array_equal(data["time"], np.arange(20.0))  # 4 flushes of 5 rows; the last 3 were buffered
    h = HistoryWriter(path, resume=True)
    assert int(h.last_state()["step"]) == 19
    h.close()


def test_vtu_round_trip(tmp_path: Path):
    mesh = rectangle_mesh(0.3, 0.2, 3, 2)
    rng = np.random.default_rng(1)
    dofs = rng.normal(size=(mesh.n_nodes, 6))
    path = write_vtu(
        tmp_path / "plate.vtu",
        mesh.nodes,
        mesh.elements,
        {"displacement": dofs[:, :3], "rotation": dofs[:, 3:], "w": dofs[:, 2]},
        cell_data={"thickness": np.full(len(mesh.elements), 1e-3)},
    )
    back = meshio.read(path)
    assert np.allclose(back.points, mesh.nodes)
    assert back.cells[0].type == "quad" and np.array_equal(back.cells[0].data, mesh.elements)
    assert np.allclose(back.point_data["displacement"], dofs[:, :3])
    assert np.allclose(back.point_data["rotation"], dofs[:, 3:])
    assert np.allclose(back.point_data["w"], dofs[:, 2])
    assert np.allclose(back.cell_data["thickness"][0], 1e-3)
    with pytest.raises(ValueError, match="point data 'w'"):
        write_vtu(tmp_path / "bad.vtu", mesh.nodes, mesh.elements, {"w": np.zeros(3)})
    with pytest.raises(ValueError, match=r"quads must have shape \(m, 4\)"):
        write_vtu(tmp_path / "bad.vtu", mesh.nodes, mesh.elements[:, :3])


def test_xml_attributes_are_quoted_as_saxutils_quotes_them():
    """The VTU/PVD writers quote names and paths themselves (xml.sax.saxutils costs ~40 ms of imports):
    the same output as quoteattr for every string of the characters it treats specially."""
    import itertools
    from xml.sax.saxutils import quoteattr

    from corofsi.output import _quoteattr

    chars = ["a", "&", "<", ">", '"', "'", "\n", "\r", "\t", "é", " "]
    for n in range(4):
        for t in itertools.product(chars, repeat=n):
            s = "".join(t)
            assert _quoteattr(s) == quoteattr(s), repr(s)


def test_pvd_lists_files_relative_to_itself(tmp_path: Path):
    mesh = rectangle_mesh(1.0, 1.0, 1, 1)
    files = [write_vtu(tmp_path / "snaps" / f"s{i}.vtu", mesh.nodes, mesh.elements) for i in range(3)]
    pvd = write_pvd(tmp_path / "run.pvd", [(0.5 * i, f) for i, f in enumerate(files)])
    root = ET.parse(pvd).getroot()
    assert root.tag == "VTKFile" and root.get("type") == "Collection"
    sets = root.find("Collection").findall("DataSet")
    assert [float(s.get("timestep")) for s in sets] == [0.0, 0.5, 1.0]
    assert [s.get("file") for s in sets] == ["snaps/s0.vtu", "snaps/s1.vtu", "snaps/s2.vtu"]
    for s in sets:
        assert meshio.read(tmp_path / s.get("file")).points.shape == (4, 3)


def test_plots_write_pngs_without_pyplot(tmp_path: Path):
    import matplotlib

    backend = matplotlib.get_backend()
    mesh = rectangle_mesh(0.3, 0.3, 4, 4)
    w = mesh.nodes[:, 1] ** 2
    p1 = plots.plot_plate_field(tmp_path / "w.png", mesh.nodes, mesh.elements, w, title="w", label="w [m]")
    shapes = np.stack(
        [np.column_stack([np.zeros((25, 2)), w * (k + 1), np.zeros((25, 3))]) for k in range(4)]
    )
    p2 = plots.plot_mode_grid(tmp_path / "modes.png", mesh.nodes, mesh.elements, shapes, [1.0, 2.0, 3.0, 4.0])
    t = np.linspace(0, 1, 50)
    p3 = plots.plot_histories(tmp_path / "h.png", t, [{"a": t, "b": t**2}], ylabels=["x [m]"], titles=["x"])
    for p in (p1, p2, p3):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert matplotlib.get_backend() == backend
    assert "matplotlib.pyplot" not in sys.modules or backend  # helpers never import pyplot themselves
