"""The flow in ParaView (issue 12): a coupled run writes the plate, its bound lattice (Γ, Δp, ΔCp per panel,
on the deformed surface) and the wake (Γ per ring) every output.snapshot_every steps on one time axis;
read back with meshio."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest
from corofsi.analysis import aeroelastic
from corofsi.case import load_case


def swept_case(**output) -> dict:
    return {
        "name": "swept-flow",
        "structure": {
            "planform": "tapered",
            "root_chord": 0.3,
            "tip_chord": 0.15,
            "span": 0.6,
            "sweep_deg": 30.0,
            "nx": 4,
            "ny": 6,
            "thickness": 2e-3,
            "E": 70e9,
            "nu": 0.3,
            "rho": 2700.0,
            "fix": [{"edge": "root", "dofs": "all"}],
        },
        "flow": {"speed": 20.0, "alpha_deg": 3.0, "panels_x": 4, "panels_y": 6, "mirror_root": True},
        "analysis": {
            "type": "aeroelastic",
            "t_end": 10 * 0.3 / 4 / 20.0,
            "initial": {"mode": 1, "amplitude": 0.005},
        },
        "output": {"snapshot_every": 3, "plots": False, **output},
    }


@pytest.mark.parametrize("surface", ["deformed", "transpiration"])
def test_coupled_run_writes_lattice_and_wake_on_the_structures_time_axis(tmp_path, surface):
    case = load_case(swept_case())
    r = aeroelastic.build(case)
    r.coupling.flow_surface = surface
    status, _, _ = aeroelastic.simulate(r, tmp_path)
    assert status == "ok" and r.n_steps == 10
    root = ET.parse(tmp_path / "aeroelastic.pvd").getroot()
    entries = [(float(d.get("timestep")), int(d.get("part")), d.get("file")) for d in root.iter("DataSet")]
    times = sorted({t for t, _, _ in entries})
    assert times == pytest.approx([0.0, 3 * r.dt, 6 * r.dt, 9 * r.dt, 10 * r.dt])
    for t in times:  # every time has the plate, the lattice and the wake
        assert sorted(p for tt, p, _ in entries if tt == t) == [0, 1, 2]
    for series in ("structure", "lattice", "wake"):
        assert (tmp_path / f"{series}.pvd").is_file()

    m, n = r.flow.m, r.flow.n
    lattice = meshio.read(tmp_path / "lattice" / "step_000010.vtu")
    assert lattice.points.shape == ((m + 1) * (n + 1), 3)
    gamma = lattice.cell_data["gamma"][0]
    assert np.allclose(gamma, np.asarray(r.flow.gamma).ravel())
    # on the surface the flow was solved on, deformed (also for transpiration, whose own grid stays flat)
    surf = r.coupling.surface(r.coupling.x_half)
    assert np.allclose(lattice.points, surf.reshape(-1, 3))
    assert np.max(np.abs(lattice.points[:, 2])) > 1e-4
    # the pressure jump integrates to the normal force; delta_cp is it over the dynamic pressure
    dp = lattice.cell_data["delta_p"][0]
    normals = np.asarray(r.flow.normals).reshape(-1, 3)
    areas = np.asarray(r.flow.areas).ravel()
    force = np.asarray(r.flow.panel_forces).reshape(-1, 3)
    assert np.sum(dp * areas) == pytest.approx(np.sum(np.einsum("ij,ij->i", force, normals)), rel=1e-12)
    assert np.allclose(lattice.cell_data["delta_cp"][0], dp / (0.5 * 1.225 * 20.0**2))
    assert np.all(dp[:n] > 0)  # leading-edge row lifts (alpha 3 deg)

    wake = meshio.read(tmp_path / "wake" / "step_000010.vtu")
    rows = np.asarray(r.flow.wake_gamma).shape[0]
    assert rows >= 10
    assert wake.cell_data["gamma"][0].shape == (rows * n,)
    assert np.allclose(wake.cell_data["gamma"][0], np.asarray(r.flow.wake_gamma).ravel())
    plate = meshio.read(tmp_path / "snapshots" / "step_000010.vtu")
    assert np.allclose(plate.point_data["displacement"], np.asarray(r.dynamics.displacement)[:, :3])


def test_aero_runner_writes_delta_cp_too(tmp_path):
    from corofsi.analysis import run_case

    run_case(
        {
            "wing": {"chord": 1.0, "span": 4.0, "planform": "tapered", "taper_ratio": 0.5, "sweep_deg": 20.0},
            "flow": {"speed": 10.0, "alpha_deg": 4.0, "panels_x": 4, "panels_y": 8},
            "analysis": {"type": "aero"},
            "output": {"plots": False},
        },
        out=tmp_path,
        progress=False,
    )
    lattice = meshio.read(tmp_path / "surface.vtu")
    assert {"gamma", "delta_p", "delta_cp", "force"} <= set(lattice.cell_data)
    assert np.allclose(
        lattice.cell_data["delta_cp"][0], lattice.cell_data["delta_p"][0] / (0.5 * 1.225 * 100.0)
    )


def test_snapshot_quads_are_the_grid_quads_of_every_wake_length():
    """The snapshots reuse kept quads (a growing wake is the first rows of a taller grid): the same
    connectivity as grid_quads for every row count, read-only so that no writer can change the kept one."""
    from corofsi.analysis.march import _snapshot_quads, grid_quads

    for cols in (1, 6, 30):
        for rows in range(0, 70):
            q = _snapshot_quads(rows, cols)
            assert q.dtype == np.int64 and np.array_equal(q, grid_quads(rows, cols)), (rows, cols)
            assert not q.flags.writeable
