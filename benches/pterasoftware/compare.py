"""Side-by-side run of corofsi's unsteady vortex lattice and PteraSoftware 5.1 on the same wing and steps.

PteraSoftware lives in its own virtual environment (never a corofsi dependency)::

    python -m venv tgt/ptera-venv && tgt/ptera-venv/bin/pip install pterasoftware==5.1.0
    python benches/pterasoftware/compare.py [--m 13 --n 30 --steps 150] [--ptera-python PATH]

The wing is the paper's plate (0.3 m x 0.3 m, flat, one side, no image), V = 20 m/s, alpha = 5 deg,
dt = dx / V, an impulsive start with a prescribed wake that grows to `steps` rows. Both codes time the
solver only (PteraSoftware's numba kernels are compiled first on a tiny problem). corofsi runs twice:
with its own kernels (Katz & Plotkin cut-off) and with PteraSoftware's smoothed bound-vortex core
(r_c = 0.03 x mean chord) and first-order dGamma/dt, to compare like with like, and once more with the
fast-load option (wake velocity at the collocation points only).

The same impulsive start also goes through ``corofsi run CASE.toml`` (an ``aero`` case, as its own
process: interpreter start, imports, case parsing, lattice setup, the march with its history rows, the VTU
snapshots and the plot), with the default loads and with ``flow.wake_velocity = "collocation"``: that
process's whole wall time per step (the median of three processes, corofsi's bytecode compiled as an
installed package has it: ``compile_bytecode``) against PteraSoftware's solver time per step; and
the step's own profile (``UnsteadyVLM.step_profile``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from corofsi import _core, aero

HERE = Path(__file__).resolve().parent


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


ROOT = HERE.parents[1]


def run_corofsi(chord, span, m, n, speed, alpha, dt, steps, **kw):
    grid = aero.rectangular_grid(chord, span, m, n, y0=0.0)
    vlm = aero.UnsteadyVLM(grid, speed=speed, alpha_deg=alpha, dt=dt, wake_rows=steps + 1, **kw)
    cl = np.empty(steps)
    t0 = time.perf_counter()
    for k in range(steps):
        vlm.step()
        cl[k] = vlm.CL
    return time.perf_counter() - t0, cl


def run_cli(chord, span, m, n, speed, alpha, steps, wake_velocity):
    """``corofsi run CASE.toml`` of the impulsive start (an ``aero`` case, default outputs) as its own
    process: (process wall time, the summary's wall_time_s, final C_L)."""
    case = f"""name = "impulsive-{m}x{n}"
[wing]
chord = {chord}
span = {span}
planform = "rectangle"
[flow]
speed = {speed}
alpha_deg = {alpha}
panels_x = {m}
panels_y = {n}
wake_rows = {steps + 1}
wake_velocity = "{wake_velocity}"
[analysis]
type = "aero"
steady = false
steps = {steps}
"""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "impulsive.toml"
        path.write_text(case)
        compile_bytecode()
        walls = []
        for k in range(CLI_REPEATS):
            out = Path(tmp) / f"out{k}"
            cmd = [sys.executable, "-m", "corofsi", "run", str(path), "--out", str(out)]
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            walls.append(time.perf_counter() - t0)
        summary = json.loads((out / "summary.json").read_text())
    return float(np.median(walls)), float(summary["wall_time_s"]), float(summary["CL"])


CLI_REPEATS = 3
"""``corofsi run`` processes timed per variant; the median is reported (this box's speed drifts by tens of
percent between runs of one binary)."""


def compile_bytecode() -> None:
    """Compile corofsi's modules to bytecode (``__pycache__`` beside them, ignored by git), as ``pip install
    .`` leaves an installed package: an editable install under ``PYTHONDONTWRITEBYTECODE=1`` (as on the
    project's machines) would otherwise compile every corofsi module from source in every timed process.
    numpy, matplotlib and the other installed packages have their bytecode already."""
    import corofsi

    package = Path(corofsi.__file__).parent
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(package)], check=True)


def step_profile(chord, span, m, n, speed, alpha, dt, steps, **kw):
    """Share of each phase of ``UnsteadyVLM.step`` over the impulsive start (percent)."""
    grid = aero.rectangular_grid(chord, span, m, n, y0=0.0)
    vlm = aero.UnsteadyVLM(grid, speed=speed, alpha_deg=alpha, dt=dt, wake_rows=steps + 1, **kw)
    for _ in range(steps):
        vlm.step()
    p = dict(vlm.step_profile)
    p.pop("steps")
    total = sum(p.values())
    return {k: round(100 * v / total, 2) for k, v in p.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--m", type=int, default=13)
    ap.add_argument("--n", type=int, default=30)
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument(
        "--ptera-python", default=os.environ.get("PTERA_PYTHON", str(ROOT / "tgt/ptera-venv/bin/python"))
    )
    ap.add_argument("--out", default=str(HERE / "results.json"))
    a = ap.parse_args()
    chord = span = 0.3
    speed, alpha = 20.0, 5.0
    dt = chord / a.m / speed
    args = [str(v) for v in (chord, span, a.m, a.n, speed, alpha, dt, a.steps)]
    proc = subprocess.run(
        [a.ptera_python, str(HERE / "ptera_run.py"), *args], capture_output=True, text=True, check=True
    )
    ptera = json.loads(proc.stdout.strip().splitlines()[-1])
    cl_ptera = -np.array([c[2] for c in ptera["force_coefficients_W"]])  # wind axes: z points down
    t_own, cl_own = run_corofsi(chord, span, a.m, a.n, speed, alpha, dt, a.steps)
    rc = 0.03 * chord
    t_match, cl_match = run_corofsi(
        chord, span, a.m, a.n, speed, alpha, dt, a.steps, surface_core=rc, dgamma_dt_order=1
    )
    t_fast, cl_fast = run_corofsi(
        chord,
        span,
        a.m,
        a.n,
        speed,
        alpha,
        dt,
        a.steps,
        surface_core=rc,
        dgamma_dt_order=1,
        wake_velocity_at_collocation=True,
    )
    cli_wall, cli_summary_wall, cli_cl = run_cli(chord, span, a.m, a.n, speed, alpha, a.steps, "midpoints")
    cli_fast_wall, _, cli_fast_cl = run_cli(chord, span, a.m, a.n, speed, alpha, a.steps, "collocation")
    profile = step_profile(chord, span, a.m, a.n, speed, alpha, dt, a.steps)
    profile_fast = step_profile(
        chord, span, a.m, a.n, speed, alpha, dt, a.steps, wake_velocity_at_collocation=True
    )
    runs = (
        ("ptera", ptera["wall_s"]),
        ("own", t_own),
        ("match", t_match),
        ("fast", t_fast),
        ("cli", cli_wall),
        ("cli_fast", cli_fast_wall),
    )
    per = {k: v / a.steps for k, v in runs}
    res = {
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "cpu": cpu_model(),
        "load_average": os.getloadavg(),
        "kernels": _core.kernel_path(),
        "wing": f"{chord} m x {span} m flat plate, {a.m} x {a.n} panels, V = {speed} m/s, "
        f"alpha = {alpha} deg",
        "steps": a.steps,
        "dt": dt,
        "ptera_per_step_s": per["ptera"],
        "corofsi_per_step_s": per["own"],
        "corofsi_matched_per_step_s": per["match"],
        "speedup": per["ptera"] / per["own"],
        "speedup_matched": per["ptera"] / per["match"],
        "corofsi_matched_fast_per_step_s": per["fast"],
        "speedup_matched_fast": per["ptera"] / per["fast"],
        "CL_final_corofsi_matched_fast": float(cl_fast[-1]),
        "CL_rel_diff_matched_fast": float(cl_fast[-1] / cl_ptera[-1] - 1),
        "CL_final_ptera": float(cl_ptera[-1]),
        "CL_final_corofsi": float(cl_own[-1]),
        "CL_final_corofsi_matched": float(cl_match[-1]),
        "CL_rel_diff_own": float(cl_own[-1] / cl_ptera[-1] - 1),
        "CL_rel_diff_matched": float(cl_match[-1] / cl_ptera[-1] - 1),
        "CL_max_rel_diff_matched_after_5_steps": float(np.max(np.abs(cl_match[5:] / cl_ptera[5:] - 1))),
        "ptera_numba_warmup_s": ptera["warmup_s"],
        "corofsi_run_processes": f"median of {CLI_REPEATS}, corofsi's bytecode compiled beforehand",
        "corofsi_run_per_step_s": per["cli"],
        "corofsi_run_summary_wall_time_s": cli_summary_wall,
        "speedup_corofsi_run": per["ptera"] / per["cli"],
        "corofsi_run_collocation_per_step_s": per["cli_fast"],
        "speedup_corofsi_run_collocation": per["ptera"] / per["cli_fast"],
        "CL_final_corofsi_run": cli_cl,
        "CL_final_corofsi_run_collocation": cli_fast_cl,
        "step_profile_percent": profile,
        "step_profile_collocation_percent": profile_fast,
    }
    Path(a.out).write_text(json.dumps(res, indent=2))
    print(json.dumps(res, indent=2))
    print()
    print(f"| code | kernel | time per step | C_L after {a.steps} steps | vs PteraSoftware |")
    print("|---|---|---|---|---|")
    ms = {k: f"{v * 1e3:.2f} ms" for k, v in per.items()}
    print(
        f"| PteraSoftware 5.1 (numba) | smoothed core r_c = 0.03 c | {ms['ptera']} | {cl_ptera[-1]:.5f} | 1 |"
    )
    print(
        f"| corofsi | K&P cut-off (default) | {ms['own']} | {cl_own[-1]:.5f} "
        f"({res['CL_rel_diff_own']:+.2%}) | {res['speedup']:.0f}x faster |"
    )
    print(
        f"| corofsi | PteraSoftware's core, 1st-order dG/dt | {ms['match']} | {cl_match[-1]:.5f} "
        f"({res['CL_rel_diff_matched']:+.2%}) | {res['speedup_matched']:.0f}x faster |"
    )
    print(
        f"| corofsi, fast loads | PteraSoftware's core, 1st-order dG/dt | {ms['fast']} | {cl_fast[-1]:.5f} "
        f"({res['CL_rel_diff_matched_fast']:+.2%}) | {res['speedup_matched_fast']:.0f}x faster |"
    )
    print(
        "| `corofsi run` (the whole process: start, case, setup, march, history, VTU, plot) "
        f"| K&P cut-off, midpoints | "
        f"{ms['cli']} | {cli_cl:.5f} | {res['speedup_corofsi_run']:.0f}x faster |"
    )
    print(
        f'| `corofsi run`, `flow.wake_velocity = "collocation"` | K&P cut-off | {ms["cli_fast"]} | '
        f"{cli_fast_cl:.5f} | {res['speedup_corofsi_run_collocation']:.0f}x faster |"
    )
    sys.stdout.flush()


if __name__ == "__main__":
    main()
