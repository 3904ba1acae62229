"""``type = "aero"``: a rigid wing (``[wing]``) in the flow, steady or an impulsive start, optionally in
harmonic plunge or pitch (``analysis.motion``).

Results (``shared/CASES.md``): ``CL``, ``CDi``, ``CMy`` of the final state (C_My about the y axis through
the leading edge x = 0, nose up positive; reference chord the wing's ``chord``, reference area
``chord x span``), and for unsteady runs ``time`` and ``CL_history``; also ``steps``, ``dt``, ``panels``.
Files: ``history.h5`` (unsteady: ``time``, ``CL``, ``CDi``, ``CMy`` per step), ``cl_history.png``,
``surface.vtu``/``wake.vtu`` (steady) or ``surface/step_NNNNN.vtu`` + ``wake/...`` with ``surface.pvd``
and ``wake.pvd`` (unsteady), cell data ``gamma`` and the pressure jump ``delta_p``.

The motion moves the lattice itself (so the influence matrix is refactorised every step): plunge
z(t) = A sin(2 pi f t) (A in m), pitch alpha(t) = A sin(2 pi f t) (A in degrees, nose up) about the line
x = pitch_axis * chord; each collocation point gets its rigid-body velocity.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from corofsi import aero
from corofsi._prefetch import Prefetch
from corofsi.analysis import RunOptions
from corofsi.analysis.march import March, unsteady_lattice, write_flow_snapshot
from corofsi.case import AeroAnalysis, Case, Flow, Motion, Wing, resolve
from corofsi.errors import CaseError

__all__ = ["run", "wing_grid"]


def wing_grid(wing: Wing, flow: Flow) -> NDArray[np.float64]:
    """The corner grid of ``[wing]`` with the ``[flow]`` lattice keys; a half wing (0 .. span/2) when
    ``flow.mirror_root`` (its image completes it)."""
    return resolve.wing_grid(wing, flow)


def _write_snapshot(out: Path, surface: str, wake: str, vlm: aero.UnsteadyVLM) -> None:
    write_flow_snapshot(out / surface, out / wake, vlm)


def _motion(motion: Motion | None, chord: float) -> tuple[Callable[..., Any], Callable[..., Any]] | None:
    """(geometry(t, grid) -> grid, velocity(t, points) -> (.., 3)) of the harmonic motion (None: rigid)."""
    if motion is None:
        return None
    omega = 2 * math.pi * float(motion.frequency_hz)
    amp = float(motion.amplitude)
    if motion.kind == "plunge":

        def geometry(t, grid):
            g = grid.copy()
            g[..., 2] += amp * math.sin(omega * t)
            return g

        def velocity(t, pts):
            v = np.zeros_like(pts)
            v[..., 2] = amp * omega * math.cos(omega * t)
            return v

        return geometry, velocity
    if motion.kind == "pitch":
        a0 = math.radians(amp)
        xp = motion.pitch_axis * chord

        def geometry(t, grid):
            a = a0 * math.sin(omega * t)
            g = grid.copy()
            dx, dz = grid[..., 0] - xp, grid[..., 2]
            # nose up: a positive rotation about +y takes x toward -z
            g[..., 0] = xp + math.cos(a) * dx + math.sin(a) * dz
            g[..., 2] = -math.sin(a) * dx + math.cos(a) * dz
            return g

        def velocity(t, pts):
            rate = a0 * omega * math.cos(omega * t)
            v = np.zeros_like(pts)
            v[..., 0] = rate * pts[..., 2]
            v[..., 2] = -rate * (pts[..., 0] - xp)
            return v

        return geometry, velocity
    raise ValueError(f"analysis.motion.kind = {motion.kind!r}: must be 'plunge' or 'pitch'")


def run(case: Case, out: Path, options: RunOptions) -> dict[str, Any]:
    analysis = case.analysis_as(AeroAnalysis)
    flow = case.stream
    if case.wing is None or flow.speed is None or not isinstance(analysis.dt, float):
        raise CaseError("aero: needs a [wing] and a resolved [flow] (read the case with load_case)")
    wing = case.wing
    out = Path(out)
    grid = wing_grid(wing, flow)
    half = flow.mirror_root
    span = wing.span
    speed = flow.speed
    dt = analysis.dt
    vlm = unsteady_lattice(
        case,
        grid,
        speed=speed,
        dt=dt,
        reference_area=wing.chord * span * (0.5 if half else 1.0),
        reference_chord=wing.chord,
    )
    summary: dict[str, Any] = {"dt": dt, "panels": [vlm.m, vlm.n], "mirror_root": half}
    if analysis.steady:
        vlm.solve_steady()
        if case.output.vtu:
            _write_snapshot(out, "surface.vtu", "wake.vtu", vlm)
        summary.update(CL=vlm.CL, CDi=vlm.CDi, CMy=vlm.CMy, steps=0)
        return summary

    steps = analysis.n_steps
    move = _motion(analysis.motion, wing.chord)
    times, cl, cdi, cmy = (np.empty(steps) for _ in range(4))
    # matplotlib (corofsi.plots, for cl_history.png) imports on a background thread while the lattice
    # marches, the steps releasing the GIL; joined when the march ends (corofsi._prefetch)
    plots = Prefetch("corofsi.plots", enabled=case.output.plots)
    with plots, March(out, case.output, n_steps=steps, desc=case.name, progress=options.progress) as m:
        m.start_history({"analysis": "aero"}, snapshot_dirs=("surface", "wake"))
        m.start_progress()
        for k in range(steps):
            if move is not None:
                geometry, velocity = move
                t = vlm.time + dt
                g = geometry(t, grid)
                vlm.update_geometry(g, None)
                vlm.update_geometry(g, velocity(t, vlm.collocation_points))
            vlm.step()
            times[k], cl[k], cdi[k], cmy[k] = vlm.time, vlm.CL, vlm.CDi, vlm.CMy
            m.record({"time": vlm.time, "CL": vlm.CL, "CDi": vlm.CDi, "CMy": vlm.CMy})
            if m.snapshot_due(k + 1):
                s, w = f"surface/step_{k + 1:05d}.vtu", f"wake/step_{k + 1:05d}.vtu"
                _write_snapshot(out, s, w, vlm)
                m.add_snapshot("surface", vlm.time, s)
                m.add_snapshot("wake", vlm.time, w)
            m.advance()
    m.write_pvd("surface", out / "surface.pvd")
    m.write_pvd("wake", out / "wake.pvd")
    if case.output.plots:
        _plot_history(out / "cl_history.png", times, cl, wing.chord, speed)
    summary.update(
        CL=float(cl[-1]),
        CDi=float(cdi[-1]),
        CMy=float(cmy[-1]),
        steps=steps,
        time=times.tolist(),
        CL_history=cl.tolist(),
    )
    return summary


def _plot_history(path: Path, t: np.ndarray, cl: np.ndarray, chord: float, speed: float) -> None:
    """cl_history.png: C_L against the distance travelled in chords (corofsi.plots' style and canvas;
    the user's matplotlib backend is left alone)."""
    from corofsi.plots import new_figure, save, style

    with style():
        fig, axes = new_figure(1, 1, width=7.0, height=4.0)
        ax = axes[0, 0]
        ax.plot(speed * t / chord, cl, lw=1.2)
        ax.set_xlabel("distance travelled  V t / c")
        ax.set_ylabel("C_L")
        ax.set_title("Lift history (unsteady vortex lattice)")
        save(fig, path)
