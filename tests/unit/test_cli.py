"""End to end: `corofsi run` / `python -m corofsi` and `run_case` on tiny static, modal and dynamic cases;
the summary keys of shared/CASES.md; status mapping; one-line errors with exit code 2."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
import textwrap
import types
from pathlib import Path

import h5py
import meshio
import numpy as np
import pytest
from corofsi import cli
from corofsi.analysis import RunOptions, run_case
from corofsi.case import load_case
from corofsi.errors import ConvergenceError, DivergenceError, SolverError

A = 0.3
MATERIAL = {"thickness": 1.0e-3, "E": 70.0e9, "nu": 0.3, "rho": 2700.0}
TINY = {
    "name": "tiny",
    "structure": {
        "length_x": A,
        "length_y": A,
        "nx": 4,
        "ny": 4,
        **MATERIAL,
        "fix": [{"edge": "ymin", "dofs": ["u", "v", "w", "rx", "ry", "rz"]}],
    },
    "loads": {"point": [{"at": [A, A], "force": [0.0, 0.0, 1.0]}]},
    "monitor": [{"at": [A, A]}, {"at": [0.2, 0.25]}],
    "analysis": {"type": "static"},
}
TINY_TOML = textwrap.dedent(
    """
    name = "tiny"
    [structure]
    length_x = 0.3
    length_y = 0.3
    nx = 4
    ny = 4
    thickness = 1.0e-3
    E = 70.0e9
    nu = 0.3
    rho = 2700.0
    [[structure.fix]]
    edge = "ymin"
    dofs = ["u", "v", "w", "rx", "ry", "rz"]
    [[loads.point]]
    at = [0.3, 0.3]
    force = [0.0, 0.0, 1.0]
    [[monitor]]
    at = [0.3, 0.3]
    [analysis]
    type = "{kind}"
    """
)
HEAD_KEYS = {"name", "analysis", "corofsi_version", "kernels", "wall_time_s", "status"}


def env() -> dict[str, str]:
    import corofsi

    return dict(os.environ, PYTHONPATH=str(Path(corofsi.__file__).parents[1]))


def corofsi_cmd(*args: str | Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "corofsi", *map(str, args)],
        capture_output=True,
        text=True,
        env=env(),
        timeout=300,
    )


# ------------------------------------------------------------------------------------------- static


def test_static_run_case_summary_and_files(tmp_path: Path):
    out = tmp_path / "static"
    s = run_case(TINY, out=out, progress=False)
    assert HEAD_KEYS | {"monitors", "max_abs_w", "iterations"} <= set(s)
    assert s["status"] == "ok" and s["analysis"] == "static" and s["name"] == "tiny"
    assert s["iterations"] == [1]
    assert [m["at"] for m in s["monitors"]] == [[A, A], [0.2, 0.25]]
    for m in s["monitors"]:
        assert set(m) == {"at", "u", "v", "w", "rx", "ry", "rz"}
    tip = s["monitors"][0]
    assert tip["w"] > 0 and np.isclose(tip["w"], s["max_abs_w"], rtol=1e-12)  # loaded corner deflects most
    assert json.loads((out / "summary.json").read_text()) == json.loads(json.dumps(s))
    assert load_case(json.loads((out / "case.json").read_text())) == load_case(TINY)
    assert (out / "deflection.png").stat().st_size > 1000
    vtu = meshio.read(out / "static.vtu")
    assert vtu.points.shape == (25, 3) and vtu.point_data["displacement"].shape == (25, 3)
    assert np.isclose(np.max(np.abs(vtu.point_data["displacement"][:, 2])), s["max_abs_w"], rtol=1e-12)

    # the whole pipeline is linear: twice the load, twice the deflection
    double = copy.deepcopy(TINY)
    double["loads"]["point"][0]["force"] = [0.0, 0.0, 2.0]
    double["output"] = {"plots": False, "vtu": False}
    s2 = run_case(double, out=tmp_path / "double", progress=False)
    assert np.isclose(s2["max_abs_w"], 2 * s["max_abs_w"], rtol=1e-9)


def test_corotational_static_runs_load_steps_and_agrees_with_linear_at_small_loads(tmp_path: Path):
    small = copy.deepcopy(TINY)
    small["loads"]["point"][0]["force"] = [0.0, 0.0, 1e-3]
    small["output"] = {"plots": False, "vtu": False}
    linear = run_case(small, out=tmp_path / "lin", progress=False)
    small["structure"]["model"] = "corotational"
    small["analysis"] = {"type": "static", "load_steps": 4}
    del small["output"]
    nl = run_case(small, out=tmp_path / "nl", progress=False)
    assert nl["status"] == "ok" and len(nl["iterations"]) == 4 and nl["load_factors"][-1] == 1.0
    assert np.isclose(nl["max_abs_w"], linear["max_abs_w"], rtol=1e-4)  # w / L ~ 2e-5: linear regime
    assert (tmp_path / "nl" / "static.pvd").exists() and (tmp_path / "nl" / "load_path.png").exists()
    # at w / L ~ 2 % the cantilever stiffens (the tip moves inwards): below the linear value
    big = copy.deepcopy(small)
    big["loads"]["point"][0]["force"] = [0.0, 0.0, 1.0]
    big["output"] = {"plots": False, "vtu": False}
    nl_big = run_case(big, out=tmp_path / "big", progress=False)
    assert nl_big["max_abs_w"] < 1000 * linear["max_abs_w"] * 0.99


def test_fixed_point_force_far_above_acts_like_a_vertical_load(tmp_path: Path):
    """Paper eq. 17: a force towards a point 1 km above the tip is, at small deflection, the same as a
    vertical point load of its magnitude (linear and corotational runners)."""
    quiet = {"plots": False, "vtu": False}
    vertical = copy.deepcopy(TINY) | {"output": quiet}
    vertical["loads"]["point"][0]["force"] = [0.0, 0.0, 1e-3]
    reference = run_case(vertical, out=tmp_path / "ref", progress=False)
    cable = copy.deepcopy(vertical)
    cable["loads"] = {"fixed_point": [{"at": [A, A], "magnitude": 1e-3, "target": [A, A, 1000.0]}]}
    linear = run_case(cable, out=tmp_path / "lin", progress=False)
    assert np.isclose(linear["max_abs_w"], reference["max_abs_w"], rtol=1e-12)
    cable["structure"]["model"] = "corotational"
    nl = run_case(cable, out=tmp_path / "nl", progress=False)
    assert nl["status"] == "ok" and np.isclose(nl["max_abs_w"], reference["max_abs_w"], rtol=1e-4)


def test_loads_preserve_resultants():
    """Off-node point loads spread with the shape functions keep their force and moment; uniform
    pressure sums to p times the area."""
    case = load_case(
        {
            **TINY,
            "loads": {
                "point": [{"at": [0.13, 0.21], "force": [1.0, -2.0, 3.0], "moment": [0.1, 0.2, 0.3]}],
                "pressure": [{"value": 50.0}],
            },
        }
    )
    model = case.build_model()
    f = case.load_set(model).nodal()
    nodes = case.structure.mesh.nodes
    pressure = np.asarray(model.pressure_load(50.0))
    point = f - pressure
    assert np.allclose(point[:, :3].sum(axis=0), [1.0, -2.0, 3.0], atol=1e-12)
    moment = np.cross(nodes, point[:, :3]).sum(axis=0) + point[:, 3:].sum(axis=0)
    expected = np.cross([0.13, 0.21, 0.0], [1.0, -2.0, 3.0]) + [0.1, 0.2, 0.3]
    assert np.allclose(moment, expected, atol=1e-12)
    assert np.isclose(pressure[:, 2].sum(), 50.0 * A * A, rtol=1e-12)


# -------------------------------------------------------------------------------------------- modal


def test_modal_run_case_summary_and_files(tmp_path: Path):
    out = tmp_path / "modal"
    s = run_case({**TINY, "analysis": {"type": "modal", "modes": 4}}, out=out, progress=False)
    assert HEAD_KEYS | {"frequencies_hz"} <= set(s) and s["status"] == "ok"
    f = np.asarray(s["frequencies_hz"])
    assert f.shape == (4,) and np.all(f > 0) and np.all(np.diff(f) >= 0)
    assert (out / "modes.png").stat().st_size > 1000
    assert [p.name for p in sorted((out / "modes").glob("*.vtu"))] == [f"mode_0{k}.vtu" for k in range(1, 5)]
    assert "mode_04.vtu" in (out / "modes.pvd").read_text()
    with h5py.File(out / "modes.h5") as h5:
        shapes = h5["shapes"][()]
        assert np.allclose(h5["frequencies_hz"][()], f)
    # mass-normalised: phi_i^T M phi_j = delta_ij
    model = load_case(TINY).build_model()
    rows, cols, vals = model.mass()
    m = np.zeros((6 * model.n_nodes,) * 2)
    np.add.at(m, (np.asarray(rows), np.asarray(cols)), np.asarray(vals))
    phi = shapes.reshape(4, -1)
    assert np.allclose(phi @ m @ phi.T, np.eye(4), atol=1e-8)


# ---------------------------------------------------------------------------------- command line


def test_cli_runs_static_and_modal_cases(tmp_path: Path):
    for kind in ("static", "modal"):
        path = tmp_path / f"{kind}.toml"
        path.write_text(TINY_TOML.replace("{kind}", kind))
        out = tmp_path / f"out-{kind}"
        proc = corofsi_cmd("run", path, "--out", out, "--no-progress")
        assert proc.returncode == 0, proc.stderr
        assert f"{kind} 'tiny': ok" in proc.stdout
        summary = json.loads((out / "summary.json").read_text())
        assert HEAD_KEYS <= set(summary) and summary["status"] == "ok"
        assert ("frequencies_hz" if kind == "modal" else "max_abs_w") in summary
    assert "frequencies [Hz]" in proc.stdout


def test_console_script_is_installed(tmp_path: Path):
    script = Path(sys.executable).with_name("corofsi")
    assert script.exists(), f"no corofsi console script next to {sys.executable}"
    proc = subprocess.run([str(script), "--version"], capture_output=True, text=True, env=env(), timeout=60)
    assert proc.returncode == 0 and proc.stdout.startswith("corofsi ")


def test_console_exits_with_the_status_of_main_after_freezing_the_collector(monkeypatch):
    """The command's entry point: main's status as the exit status, the objects left frozen out of the
    garbage collector just before (a faster interpreter shutdown); main itself never freezes."""
    calls: list[str] = []
    monkeypatch.setattr(cli, "main", lambda: calls.append("main") or 3)
    monkeypatch.setattr(cli.gc, "freeze", lambda: calls.append("freeze"))
    with pytest.raises(SystemExit) as exit_:
        cli.console()
    assert exit_.value.code == 3 and calls == ["main", "freeze"]


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (
            TINY_TOML.replace("thickness = 1.0e-3", "thickness = -0.001"),
            "structure.thickness = -0.001: must be > 0",
        ),
        (TINY_TOML.replace('edge = "ymin"', 'edge = "rooot"'), 'structure.fix[0].edge = "rooot"'),
        (
            TINY_TOML.replace("at = [0.3, 0.3]\n[analysis]", "at = [0.5, 0.3]\n[analysis]"),
            "monitor[0].at = [0.5, 0.3]",
        ),
        (TINY_TOML.replace("nu = 0.3", "nu = 0.3\nnuu = 1"), "structure.nuu = 1: unknown key"),
        (TINY_TOML.replace("[structure", "[structure]]", 1), "not valid TOML"),
    ],
)
def test_cli_bad_case_is_one_line_exit_2(tmp_path: Path, text: str, expected: str):
    path = tmp_path / "bad.toml"
    path.write_text(text.replace("{kind}", "static"))
    proc = corofsi_cmd("run", path, "--out", tmp_path / "out")
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert expected in proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()  # validated before any work


def test_cli_usage_errors(tmp_path: Path):
    proc = corofsi_cmd("run", tmp_path / "missing.toml")
    assert proc.returncode == 2 and "not found" in proc.stderr and "Traceback" not in proc.stderr
    assert corofsi_cmd("fly").returncode == 2
    proc = corofsi_cmd("run", tmp_path / "x.toml", "--scheduler", "tcp://127.0.0.1:8786")
    assert proc.returncode == 2
    good = tmp_path / "good.toml"
    good.write_text(TINY_TOML.replace("{kind}", "static"))
    proc = corofsi_cmd("run", good, "--scheduler", "tcp://127.0.0.1:8786", "--out", tmp_path / "o")
    assert proc.returncode == 2 and "only a sweep uses a scheduler" in proc.stderr


def test_cli_solver_error_is_one_line(tmp_path: Path):
    path = tmp_path / "free.toml"  # no supports: a singular stiffness
    text = TINY_TOML.replace("{kind}", "static").replace('[[structure.fix]]\nedge = "ymin"\n', "")
    path.write_text(text.replace('dofs = ["u", "v", "w", "rx", "ry", "rz"]\n', ""))
    proc = corofsi_cmd("run", path, "--out", tmp_path / "out", "--no-progress")
    assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "error" and summary["message"]


def test_demo_fallback_runs_the_plate_and_says_so(tmp_path: Path, monkeypatch, capsys):
    monkeypatch.setattr(cli, "_aeroelastic_paper_demo", lambda: None)
    assert cli.main(["demo", "--out", str(tmp_path / "demo"), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "not available" in text and "8x8 cantilevered aluminium plate" in text
    modal = json.loads((tmp_path / "demo" / "modal" / "summary.json").read_text())
    static = json.loads((tmp_path / "demo" / "static" / "summary.json").read_text())
    assert modal["status"] == static["status"] == "ok"
    # the plate's thickness is chosen so that Leissa's lambda_1 gives f1 = 2.99 Hz; 8 x 8 within 3 %
    assert abs(modal["frequencies_hz"][0] - 2.99) / 2.99 < 0.03


# ---------------------------------------------------------------------------------- status mapping


def fake_runner(monkeypatch: pytest.MonkeyPatch, run) -> None:
    module = types.ModuleType("corofsi.analysis.modal")
    module.run = run  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "corofsi.analysis.modal", module)


MODAL = {**TINY, "analysis": {"type": "modal"}}


@pytest.mark.parametrize(
    ("error", "status"), [(ConvergenceError, "not_converged"), (DivergenceError, "diverged")]
)
def test_failed_runs_still_write_a_summary(tmp_path: Path, monkeypatch, error, status):
    def run(case, out, progress):
        exc = error("step 3, iteration 30: residual 1.2e-3")
        exc.summary = {"steps": 3, "monitors": []}
        raise exc

    fake_runner(monkeypatch, run)
    s = run_case(MODAL, out=tmp_path, progress=False)
    assert s["status"] == status and s["message"] == "step 3, iteration 30: residual 1.2e-3"
    assert s["steps"] == 3
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == status


def test_other_errors_write_status_error_and_propagate(tmp_path: Path, monkeypatch):
    def run(case, out, progress):
        raise SolverError("singular stiffness: missing supports?")

    fake_runner(monkeypatch, run)
    with pytest.raises(SolverError):
        run_case(MODAL, out=tmp_path, progress=False)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "error" and "singular stiffness" in s["message"]
    assert HEAD_KEYS <= set(s)


def test_runner_options_reach_the_runner(tmp_path: Path, monkeypatch):
    """Every runner takes (case, out, RunOptions): the dispatcher decides nothing by signature."""
    seen = {}

    def run(case, out, options):
        seen["options"] = options
        return {"frequencies_hz": [1.0], "status": "ok"}

    fake_runner(monkeypatch, run)
    s = run_case(MODAL, out=tmp_path, progress=False, resume=True)
    assert seen["options"] == RunOptions(progress=False, resume=True, scheduler=None)
    assert s["frequencies_hz"] == [1.0]
    changed = copy.deepcopy(MODAL)
    changed["structure"]["thickness"] = 2e-3
    with pytest.raises(Exception, match="--resume: the case differs"):
        run_case(changed, out=tmp_path, progress=False, resume=True)


# ------------------------------------------------------------------------------------------ dynamic


def free_vibration_case(n_periods: float = 2.0, per_period: int = 40) -> tuple[dict, float]:
    quiet = {"plots": False, "vtu": False}
    f1 = run_case({**TINY, "analysis": {"type": "modal", "modes": 1}, "output": quiet}, progress=False)[
        "frequencies_hz"
    ][0]
    period = 1.0 / f1
    case = {
        **TINY,
        "loads": {},
        "analysis": {
            "type": "dynamic",
            "integrator": "newmark",
            "dt": period / per_period,
            "t_end": n_periods * period,
            "initial": {"mode": 1, "amplitude": 0.01},
        },
        "output": {"snapshot_every": 10},
    }
    return case, f1


def test_dynamic_free_vibration_of_mode_1(tmp_path: Path):
    case, f1 = free_vibration_case()
    s = run_case(case, out=tmp_path, progress=False)
    assert HEAD_KEYS | {"monitors", "energy_drift", "steps"} <= set(s) and s["status"] == "ok"
    assert s["steps"] == 80
    tip = s["monitors"][0]
    assert set(tip) == {"at", "max_w", "min_w", "max_abs_w", "t_max_abs_w"}
    # mode 1 scaled to a largest translation of 0.01 m (a flat plate's bending mode is all w); the free
    # edge swings +-0.01 m
    assert np.isclose(s["max_abs_w"], 0.01, rtol=1e-9)
    assert 0.009 < tip["max_abs_w"] <= 0.01 + 1e-12
    assert tip["min_w"] < -0.009 and tip["max_w"] > 0.009
    # the trapezoidal rule conserves the energy of an undamped linear system
    assert s["energy_drift"] < 1e-8 and s["energy_drift_kind"] == "energy"
    with h5py.File(tmp_path / "history.h5") as h5:
        t = h5["time"][()]
        w = h5["monitors/displacement"][:, 0, 2]
    assert len(t) == 81
    # period from the zero crossings: trapezoidal period error (omega dt)^2 / 12 = 0.2 % at 40 steps/period
    i = np.flatnonzero(np.sign(w[:-1]) != np.sign(w[1:]))
    crossings = t[i] - w[i] * (t[i + 1] - t[i]) / (w[i + 1] - w[i])  # linear interpolation
    period = 2 * np.mean(np.diff(crossings))
    assert abs(1 / period - f1) / f1 < 0.01
    for name in ("monitors.png", "energy.png", "dynamic.pvd", "snapshots/step_000080.vtu"):
        assert (tmp_path / name).exists(), name


def test_dynamic_resume_after_interrupt_matches_an_uninterrupted_run(tmp_path: Path, monkeypatch):
    import corofsi.nonlinear as nonlinear

    case, _ = free_vibration_case(n_periods=1.0, per_period=30)
    full = run_case(case, out=tmp_path / "full", progress=False)

    class Interrupted(nonlinear.Dynamics):  # type: ignore[misc, name-defined]
        calls = 0

        def step(self, *args, **kwargs):
            Interrupted.calls += 1
            if Interrupted.calls > 12:
                raise KeyboardInterrupt
            return super().step(*args, **kwargs)

    monkeypatch.setattr(nonlinear, "Dynamics", Interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_case(case, out=tmp_path / "cut", progress=False)
    assert json.loads((tmp_path / "cut" / "summary.json").read_text())["status"] == "interrupted"
    with h5py.File(tmp_path / "cut" / "history.h5") as h5:
        assert h5.attrs["n_rows"] == 13  # t = 0 and 12 steps were flushed
    monkeypatch.undo()
    resumed = run_case(case, out=tmp_path / "cut", progress=False, resume=True)
    assert resumed["status"] == "ok" and resumed["steps"] == full["steps"] == 30
    with h5py.File(tmp_path / "full" / "history.h5") as a, h5py.File(tmp_path / "cut" / "history.h5") as b:
        assert np.allclose(a["time"][()], b["time"][()])
        assert np.allclose(
            a["monitors/displacement"][()], b["monitors/displacement"][()], rtol=1e-7, atol=1e-12
        )


@pytest.mark.slow
def test_demo_runs_the_paper_case(tmp_path: Path):
    """`corofsi demo` end to end: the paper's 44 m/s case when the aeroelastic analysis is built."""
    proc = corofsi_cmd("demo", "--out", tmp_path / "demo", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert "the paper's aeroelastic plate case" in proc.stdout
    summary = json.loads((tmp_path / "demo" / "summary.json").read_text())
    assert summary["analysis"] == "aeroelastic" and summary["status"] in ("ok", "diverged")
    assert summary["response"] in ("damped", "lco", "divergent")
    # the linear flutter analyses of the same model, and the paper-discretisation plate printed beside
    assert "linear flutter, the march's lattice and dt (discrete)" in proc.stdout
    assert "linear flutter, continuous, lattice extrapolated" in proc.stdout
    assert "paper-plate-corotational-44ms-paper-discretisation" in proc.stdout
    at_flutter = json.loads((tmp_path / "demo" / "linear_at_flutter" / "summary.json").read_text())
    flutter = json.loads((tmp_path / "demo" / "linear_flutter" / "summary.json").read_text())
    assert at_flutter["speed"] == pytest.approx(flutter["flutter_speed"], abs=0.01)
    assert abs(at_flutter["modal_damping"][1]) < 0.003  # the flutter pole neutral at its speed


def test_mesh_file_case_matches_the_rectangle_generator(tmp_path: Path):
    """The same plate read from an Abaqus file (nodes shuffled, an unused point, a named root set, quads
    numbered clockwise) gives the rectangle generator's frequencies."""
    rect = load_case({**TINY, "analysis": {"type": "modal", "modes": 4}})
    mesh = rect.structure.mesh
    rng = np.random.default_rng(3)
    perm = rng.permutation(mesh.n_nodes)  # new index of old node i is where(perm == i)
    inverse = np.argsort(perm)
    points = np.vstack([mesh.nodes[perm], [[5.0, 5.0, 0.0]]])
    quads = inverse[mesh.elements][:, ::-1]
    root = inverse[mesh.edge_nodes("ymin")]
    meshio.write(tmp_path / "plate.inp", meshio.Mesh(points, [("quad", quads)], point_sets={"ROOT": root}))
    case = {
        "name": "from-file",
        "structure": {"mesh": "plate.inp", **MATERIAL, "fix": [{"set": "ROOT", "dofs": "all"}]},
        "monitor": [{"at": [A, A]}],
        "analysis": {"type": "modal", "modes": 4},
    }
    (tmp_path / "case.toml").write_text(
        'name = "from-file"\n[structure]\nmesh = "plate.inp"\nthickness = 1.0e-3\nE = 70.0e9\nnu = 0.3\n'
        'rho = 2700.0\n[[structure.fix]]\nset = "ROOT"\ndofs = "all"\n[analysis]\ntype = "modal"\nmodes = 4\n'
        "[output]\nplots = false\nvtu = false\n"
    )
    from_file = run_case(tmp_path / "case.toml", out=tmp_path / "out", progress=False)
    from_rect = run_case(
        {**TINY, "analysis": {"type": "modal", "modes": 4}}, out=tmp_path / "rect", progress=False
    )
    assert np.allclose(from_file["frequencies_hz"], from_rect["frequencies_hz"], rtol=1e-9)
    assert load_case(case, base_dir=tmp_path).structure.mesh.n_nodes == mesh.n_nodes


SWEPT_TOML = """
name = "forward-swept"
[structure]
planform = "tapered"
root_chord = 0.3
tip_chord = 0.15
span = 0.6
sweep_deg = -30.0
nx = 4
ny = 6
thickness = 2.0e-3
E = 70.0e9
nu = 0.3
rho = 2700.0
[[structure.fix]]
edge = "root"
dofs = "all"
[flow]
speed = {speed}
alpha_deg = 2.0
panels_x = 4
panels_y = 8
mirror_root = true
[analysis]
type = "static_aeroelastic"
[output]
plots = false
"""


def test_cli_static_aeroelastic_of_a_swept_plate(tmp_path: Path):
    """A planform plate from a TOML file: below divergence ok with the lift effectiveness; past it the
    one-line report says diverged and the exit status is non-zero."""
    path = tmp_path / "swept.toml"
    path.write_text(SWEPT_TOML.replace("{speed}", "20.0"))
    proc = corofsi_cmd("run", path, "--out", tmp_path / "ok", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert "static_aeroelastic 'forward-swept': ok" in proc.stdout and "lift_effectiveness" in proc.stdout
    s = json.loads((tmp_path / "ok" / "summary.json").read_text())
    assert s["CL"] > s["CL_rigid"] > 0 and s["divergence_speed_estimate"] > 20.0
    path.write_text(SWEPT_TOML.replace("{speed}", f"{1.2 * s['divergence_speed_estimate']:.3f}"))
    proc = corofsi_cmd("run", path, "--out", tmp_path / "past", "--no-progress")
    assert "diverged" in proc.stdout + proc.stderr
    assert json.loads((tmp_path / "past" / "summary.json").read_text())["status"] == "diverged"


def test_flutter_report_reads_as_the_analysis_found_it(tmp_path: Path):
    """`corofsi run` on a flutter case (the small plate of test_flutter.py, one lattice, a linear plate at
    0.5 deg): the flutter speed, frequency and branch, the divergence speed, which comes first in the
    searched range, the method and the linearisation point, the lattice, in words; the runner's note that
    a linear plate at incidence is linearised about the flat plate reaches summary.json and the report."""
    from test_flutter import _case as flutter_case

    case = flutter_case(speed_range=[20.0, 65.0], lattice_extrapolation=False)
    case["flow"]["alpha_deg"] = 0.5
    case["output"] = {"plots": False}
    s = run_case(case, out=tmp_path, progress=False)
    assert s["status"] == "ok" and "undeformed flat plate" in s["message"]
    assert "undeformed flat plate" in json.loads((tmp_path / "summary.json").read_text())["message"]
    text = cli.report(s)
    lines = text.splitlines()
    assert (
        lines[0].startswith("flutter 'small-plate-flutter': ok in ") and "undeformed flat plate" in lines[0]
    )
    vf, ff, vd = s["flutter_speed"], s["flutter_frequency_hz"], s["divergence_speed"]
    assert f"  flutter speed     {vf:.2f} m/s at {ff:.3f} Hz, the branch of structural mode 2" in lines
    assert f"  divergence speed  {vd:.2f} m/s" in lines and vf < vd
    assert "  first instability flutter, in 20-65 m/s" in lines
    assert "  model             continuous method, linearised about the undeformed plate" in lines
    assert "  lattice           6 x 10 (the case's)" in lines
    assert "flutter_speed =" not in text and lines[-1] == f"  results in {tmp_path}"


def test_flutter_report_says_what_comes_first_and_on_which_lattice():
    """The flutter lines of `corofsi run` for what the runner may write: divergence before flutter, no
    instability in the range, the equilibrium of a corotational plate, the two lattices of the
    extrapolation and an in-plane mode left out."""
    base = {"analysis": "flutter", "name": "p", "status": "ok", "wall_time_s": 1.0, "out": "o"}
    base |= {"speed_range": [5.0, 60.0], "speeds": [10.0, 30.0], "method": "discrete"}
    diverges = dict(base, flutter_speed=55.04, flutter_frequency_hz=31.2, flutter_mode=3)
    diverges |= {"divergence_speed": 33.62, "first_instability": "divergence", "uncoupled_modes": [12]}
    lines = cli.report(diverges).splitlines()
    assert "  flutter speed     55.04 m/s at 31.200 Hz, the branch of structural mode 3" in lines
    assert "  divergence speed  33.62 m/s" in lines
    assert "  first instability divergence: the plate diverges before it flutters" in lines
    assert any(ln.startswith("  uncoupled modes   12 (in-plane") for ln in lines)
    stable = dict(base, flutter_speed=None, flutter_frequency_hz=None, divergence_speed=None)
    stable |= {"first_instability": None, "linearised_about": "static aeroelastic equilibrium"}
    stable["equilibrium_tip_deflection_m"] = [0.00106, 0.00661]
    lines = cli.report(stable).splitlines()
    assert "  flutter speed     none in 5-60 m/s" in lines and "  divergence speed  none in 5-60 m/s" in lines
    assert "  first instability none: stable over 5-60 m/s" in lines
    assert "  model             discrete method, linearised about the static aeroelastic equilibrium" in lines
    assert "  equilibrium       tip deflection 1.06 mm at 10, 6.61 mm at 30 m/s" in lines
    extrapolated = dict(base, flutter_speed=47.35, flutter_frequency_hz=4.904, flutter_mode=2)
    extrapolated |= {"divergence_speed": 61.18, "first_instability": "flutter", "lattice_extrapolation": True}
    extrapolated["reported_lattice"] = (
        "extrapolated: first-order Richardson of 6 x 10 (the case's) and 12 x 20"
    )
    extrapolated["lattices"] = [
        {"panels": [6, 10], "flutter_speed": 41.8, "flutter_frequency_hz": 5.438, "divergence_speed": 60.73},
        {"panels": [12, 20], "flutter_speed": None, "flutter_frequency_hz": None, "divergence_speed": None},
    ]
    lines = cli.report(extrapolated).splitlines()
    assert (
        "  lattice           extrapolated: first-order Richardson of 6 x 10 (the case's) and 12 x 20" in lines
    )
    assert "    on 6 x 10: flutter 41.80 m/s at 5.438 Hz, divergence 60.73 m/s" in lines
    assert "    on 12 x 20: no flutter, no divergence" in lines
