"""``type = "aeroelastic"``: the plate in the flow, marched in time by the staggered scheme (paper §5.2).

The procedure of the paper's section 5.2:

1. natural frequencies and mass-normalised modes of the structure;
2. the lattice on the plate's planform (``[flow]``: ``panels_x`` x ``panels_y`` vortex rings), the time
   step dt = chordwise panel length / V unless given, and the steady flow on the initial shape;
3. optionally (``static_preload``; on by default when the case has ``[loads]``) the static aeroelastic
   equilibrium under the steady aerodynamic loads plus the dead loads (gravity, dead pressures, point
   loads), which then stay on, constant, through the march (their work: ``energy/dead_work``);
4. the initial deformation in one or more mode shapes (``initial``: each scaled to its largest
   translation) or the same as an initial velocity;
5. the time march by the improved serial staggered scheme (``corofsi.coupling.iss``, paper eqs. 15-16)
   or the conventional one, loads and displacements moved by the infinite plate spline;
6. the least-squares decomposition of the response (Bennett & Desmarais 1975): the modal coordinates
   q = Phi^T M u are fitted with damped sinusoids whose poles they share; each tracked structural mode
   reports the pole that dominates its coordinate (at flutter, modes 1 and 2 share one);
7. the response class (damped / lco / divergent) and each monitor's limit-cycle amplitude.

Results (``shared/CASES.md``): ``monitors`` (``{at, max_w, min_w, max_abs_w, t_max_abs_w}`` plus
``lco_amplitude``), ``modal_damping`` and ``modal_frequency_hz`` (lists aligned with ``tracked_modes``),
``lco_amplitude`` (per monitor, half peak-to-peak of w over the last quarter), ``response``; also
``lco_amplitude_predicted`` (the response monitor's cycle amplitude extrapolated from its envelope by a
Stuart-Landau fit, :func:`corofsi.post.damping.envelope_saturation`; null when it predicts none),
``lco_frequency_hz``, ``structural_frequencies_hz``, ``speed``, ``dt``, ``steps``, ``wake_rows``,
``energy_balance_error``, ``fit_r_squared``. A run stopped by the divergence guard (a translation above
``divergence_limit``, default half the plate's largest side, or a failed structural solve) keeps its
finite history and reports ``status = "diverged"`` with ``response = "divergent"``.

Files: ``history.h5`` (flushed every ``output.history_every`` steps; ``--resume`` continues it),
``tip_history.png`` (fig. 12), ``mode_decomposition.png`` (fig. 13), ``uvw.png`` (fig. 14),
``phase_portrait.png`` (fig. 15), ``energy.png``, ``snapshots/*.vtu`` with ``aeroelastic.pvd``.

Monitors: the case's ``[[monitor]]`` points, or when it has none the paper's (0.75c, 0.75b),
(0.5c, 0.75b) and the tip's trailing-edge corner (c, b), with the root at y = 0.

The paper's case, its calibration and demo (what ``corofsi demo`` runs) are a study beside this engine:
:mod:`corofsi.studies.paper` (its names are also importable from here, as before).
"""

from __future__ import annotations

import math
import os
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from corofsi.analysis import RunOptions
from corofsi.analysis.march import March, unsteady_lattice, write_flow_snapshot, write_structure_snapshot
from corofsi.case import AeroelasticAnalysis, Case, load_case
from corofsi.coupling.iss import AeroelasticCoupling, march
from corofsi.errors import CaseError
from corofsi.post import damping as fits
from corofsi.post.modes import ModalProjector

__all__ = [
    "AeroelasticRun",
    "build",
    "default_monitors",
    "modal_decomposition",
    "plate_lattice",
    "plots",
    "run",
    "simulate",
    "static_preload",
    "summarise",
]


def __getattr__(name: str) -> Any:
    """The paper study's names, from their old home (``corofsi.studies.paper`` holds them; its
    ``paper_sweep_case`` lived in ``analysis.sweep``). Imported on use: the study imports this module."""
    from corofsi.studies import paper

    if name in paper.__all__ and name != "paper_sweep_case":
        return getattr(paper, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


_ROW_ENERGY = ("kinetic", "strain", "aero_work", "total")


STRUCTURE_STEP_HALVINGS = 3
"""A coupled step whose structural corrector fails is retried in halves down to dt/8 (same fluid load)."""


# ------------------------------------------------------------------------------------------- building


@dataclass
class AeroelasticRun:
    """Everything one aeroelastic run builds once: model, modes, lattice, solvers, coupling, monitors."""

    case: Case
    speed: float
    dt: float
    n_steps: int
    model: Any
    frequencies_hz: NDArray[np.float64]
    shapes: NDArray[np.float64]
    projector: ModalProjector
    corners: NDArray[np.float64]
    flow: Any
    dynamics: Any
    coupling: AeroelasticCoupling
    monitor_points: list[list[float]]
    monitor_labels: list[str]
    monitor_matrix: NDArray[np.float64]
    tracked: list[int]
    wake_rows: int
    divergence_limit: float
    scheme: str
    initial_displacement: NDArray[np.float64] = field(repr=False)
    initial_velocity: NDArray[np.float64] = field(repr=False)


def plate_lattice(case: Case) -> NDArray[np.float64]:
    """Corners (M+1, N+1, 3) of the vortex lattice on the plate's own planform, leading to trailing edge
    (:func:`corofsi.coupling.lattice.planform_lattice` with the ``[flow]`` keys panels_x, panels_y,
    spacing_y, mirror_root). A plate the lattice cannot cover (a hole, an edge that folds back) is a
    :class:`~corofsi.errors.CaseError` naming the problem (the parser refuses it first)."""
    from corofsi.coupling.lattice import planform_lattice
    from corofsi.errors import InputError

    stream = case.stream
    try:
        return planform_lattice(
            case.plate.mesh.planform(),
            stream.panels_x,
            stream.panels_y,
            stream.spacing_y,
            mirror_root=stream.mirror_root,
        )
    except InputError as exc:  # MeshError too
        raise CaseError(f"[flow] lattice on the plate: {exc}") from None


def default_monitors(case: Case) -> list[tuple[list[float], str]]:
    """The monitors of a case without ``[[monitor]]``: the paper's (0.75 c, 0.75 b) and (0.5 c, 0.75 b)
    on the local chord c(y) at 75 % of the span b from the root, and the tip's trailing-edge corner —
    points on the plate whatever its planform."""
    pf = case.plate.mesh.planform()
    y = pf.y_root + 0.75 * pf.span
    le, c = float(pf.x_leading_edge(y)), float(pf.chord(y))
    return [
        ([le + 0.75 * c, y], "0.75c, 0.75b"),
        ([le + 0.5 * c, y], "0.5c, 0.75b"),
        ([float(pf.x_trailing_edge(pf.y_tip)), pf.y_tip], "tip"),
    ]


def _monitor_matrix(case: Case) -> tuple[list[list[float]], list[str], NDArray[np.float64]]:
    mesh = case.plate.mesh
    if case.monitors:
        mon = case.monitor_interpolation()
        return mon.points, [m.label for m in case.monitors], np.asarray(mon.matrix)
    pts, labels, rows = [], [], []
    for at, label in default_monitors(case):
        loc = mesh.locate(at)
        if loc is None:  # a faceted 3-D shell whose projection misses the point: the nearest node
            node, _ = mesh.nearest_node(at)
            weights = np.zeros(mesh.n_nodes)
            weights[node] = 1.0
        else:
            weights = np.zeros(mesh.n_nodes)
            for n_, w_ in zip(loc.nodes, loc.weights, strict=True):
                weights[n_] += w_
        pts.append(at)
        labels.append(label)
        rows.append(weights)
    return pts, labels, np.array(rows)


def _modal_state(shapes: NDArray, modes: tuple[int, ...], amplitudes: tuple[float, ...]) -> NDArray:
    total = np.zeros(shapes.shape[1:])
    for k, amp in zip(modes, amplitudes, strict=True):
        phi = shapes[k - 1]
        peak = float(np.max(np.linalg.norm(phi[:, :3], axis=1))) or 1.0
        total += amp * phi / peak
    return total


def _orient_modes(shapes: NDArray) -> NDArray:
    """Signs fixed so each mode's largest |w| is positive (eigen-solvers return either sign)."""
    out = shapes.copy()
    for k in range(out.shape[0]):
        w = out[k, :, 2]
        i = int(np.argmax(np.abs(w)))
        if w[i] < 0:
            out[k] *= -1.0
    return out


def build(case: Case) -> AeroelasticRun:
    """Build the model, modes, lattice, solvers and coupling of an aeroelastic case (a resolved one:
    :func:`corofsi.case.load_case`; one speed of a sweep: :func:`corofsi.case.resolve.speed_case`)."""
    from corofsi.nonlinear import Dynamics

    analysis = case.analysis_as(AeroelasticAnalysis)
    plate, stream = case.plate, case.stream
    if stream.speed is None:
        raise CaseError("flow.speed: missing (a sweep runs each speed's case, speed_case)")
    v = stream.speed
    dt = case.time_step()
    n_steps = max(1, math.ceil(analysis.t_end / dt - 1e-9))
    model = case.build_model()
    init = analysis.initial
    n_track = analysis.modes
    n_modes = max(n_track, max(init.mode) if init.mode else 1)
    freqs, shapes = model.modes(n_modes, lumped=plate.lumped_mass)
    freqs = np.asarray(freqs, dtype=float)
    order = np.argsort(freqs, kind="stable")
    freqs, shapes = freqs[order], _orient_modes(np.asarray(shapes, dtype=float)[order])
    projector = ModalProjector.from_mass(shapes, model.mass(lumped=plate.lumped_mass), freqs)
    corners = plate_lattice(case)
    wake_rows = case.wake_rows()
    flow = unsteady_lattice(case, corners, speed=v, dt=dt)
    scheme = case.dynamics_scheme()
    substeps = analysis.structure_substeps
    dynamics = Dynamics(
        model,
        scheme,
        dt / substeps,
        rayleigh=plate.rayleigh,
        lumped_mass=plate.lumped_mass,
        tol=analysis.tolerance,
        max_iterations=analysis.max_iterations,
        modified_newton=analysis.tangent == "modified",
        max_step_halvings=STRUCTURE_STEP_HALVINGS,
    )
    coupling = AeroelasticCoupling(
        dynamics,
        flow,
        plate.mesh.nodes,
        corners,
        dt,
        scheme=analysis.coupling,
        subiterations=analysis.subiterations,
        relaxation=analysis.relaxation,
        integrator=scheme,
        flow_surface=stream.surface,
        structure_substeps=substeps,
        structure_load=analysis.structure_load,
        dead_load=case.load_set(model).nodal(None) if case.loads.any else None,
    )
    pts, labels, mon = _monitor_matrix(case)
    if analysis.divergence_limit is None:
        raise CaseError("analysis.divergence_limit: not resolved (read the case with load_case)")
    limit = analysis.divergence_limit
    shape = _modal_state(shapes, init.mode, init.amplitude) if init.mode else np.zeros((model.n_nodes, 6))
    zero = np.zeros((model.n_nodes, 6))
    disp, vel = (zero, shape) if init.velocity else (shape, zero.copy())
    return AeroelasticRun(
        case=case,
        speed=v,
        dt=dt,
        n_steps=n_steps,
        model=model,
        frequencies_hz=freqs,
        shapes=shapes,
        projector=projector,
        corners=corners,
        flow=flow,
        dynamics=dynamics,
        coupling=coupling,
        monitor_points=pts,
        monitor_labels=labels,
        monitor_matrix=mon,
        tracked=list(range(1, n_track + 1)),
        wake_rows=wake_rows,
        divergence_limit=limit,
        scheme=scheme,
        initial_displacement=disp,
        initial_velocity=vel,
    )


def static_preload(r: AeroelasticRun, iterations: int = 50, tol: float = 1e-8) -> NDArray[np.float64]:
    """Static aeroelastic equilibrium: steady loads on the deformed shape plus the dead loads (gravity,
    ``[loads]``), by :func:`corofsi.coupling.equilibrium.static_equilibrium` on the run's own lattice;
    the nodal displacement (n, 6). A preload past divergence raises :class:`DivergenceError`."""
    from corofsi.coupling.equilibrium import static_equilibrium
    from corofsi.errors import DivergenceError

    eq = static_equilibrium(
        r.model,
        r.flow,
        r.corners,
        nonlinear=r.case.plate.model == "corotational",
        dead_load=r.coupling.dead_load,
        tolerance=tol,
        max_iterations=iterations,
        stability=False,
        divergence_limit=r.divergence_limit,
    )
    if eq.diverged:
        raise DivergenceError(f"static preload: {eq.message}")
    return eq.displacement


# ------------------------------------------------------------------------------------------- marching


def _row(r: AeroelasticRun, step: int, info: Any) -> dict[str, Any]:
    d = np.asarray(r.dynamics.displacement, dtype=float)
    v = np.asarray(r.dynamics.velocity, dtype=float)
    e = r.coupling.energies()
    force = np.asarray(info.aero_force) if info is not None else r.coupling.loads[:, :3].sum(axis=0)
    return {
        "time": step * r.dt,
        "step": step,
        "monitors/displacement": r.monitor_matrix @ d,
        "monitors/velocity": r.monitor_matrix @ v,
        "modal/q": r.projector.coordinates(d),
        "energy/kinetic": float(e.get("kinetic", 0.0)),
        "energy/strain": float(e.get("strain", 0.0)),
        "energy/aero_work": float(e["aero_work"]),
        "energy/damping_work": float(e.get("damping_work", 0.0)),
        "energy/dead_work": float(e.get("dead_work", 0.0)),
        "energy/total": float(e["total"]),
        "aero/force": force,
        "iterations": int(info.structure_iterations) if info is not None else 0,
        "subiterations": int(info.subiterations) if info is not None else 0,
        "max_abs_w": float(np.max(np.abs(d[:, 2]))),
    }


def _state(r: AeroelasticRun, step: int) -> dict[str, Any]:
    c = r.coupling
    state: dict[str, Any] = {
        "displacement": np.array(r.dynamics.displacement, dtype=float),
        "velocity": np.array(r.dynamics.velocity, dtype=float),
        "x_half": c.x_half.copy(),
        "loads": c.loads.copy(),
        "aero_work": c.aero_work,
        "dead_work": c.dead_work,
        "step": step,
        "time": step * r.dt,
    }
    if hasattr(r.flow, "save_state"):
        for k, val in dict(r.flow.save_state()).items():
            state[f"flow_{k}"] = np.asarray(val)
    return state


SNAPSHOT_SERIES = ("structure", "lattice", "wake")
"""The ParaView series of a coupled run, parts 0, 1, 2 of ``aeroelastic.pvd`` (one time axis); each also
has its own ``<series>.pvd``. Folders: ``snapshots/`` (the plate), ``lattice/``, ``wake/``."""
_SNAPSHOT_DIRS = ("snapshots", "lattice", "wake")


def _snapshot(r: AeroelasticRun, m: March, step: int) -> None:
    """The plate (displacements, rotations), its bound lattice (Γ, Δp, ΔCp per panel on the surface the
    flow was last solved on: the deformed one, also in a transpiration run) and the wake (Γ per ring)."""
    mesh = r.case.plate.mesh
    assert m.out is not None
    t = step * r.dt
    names = [f"{d}/step_{step:06d}.vtu" for d in _SNAPSHOT_DIRS]
    write_structure_snapshot(m.out / names[0], mesh.nodes, mesh.elements, r.dynamics.displacement)
    write_flow_snapshot(m.out / names[1], m.out / names[2], r.flow, r.coupling.surface(r.coupling.x_half))
    for series, name in zip(SNAPSHOT_SERIES, names, strict=True):
        m.add_snapshot(series, t, name)


def write_collections(m: March, out: Path) -> None:
    """``aeroelastic.pvd`` (plate, lattice and wake as parts of one time axis) and one ``.pvd`` each."""
    m.write_pvd(SNAPSHOT_SERIES, out / "aeroelastic.pvd")
    for series in SNAPSHOT_SERIES:
        m.write_pvd(series, out / f"{series}.pvd")


def simulate(
    r: AeroelasticRun,
    out: Path | None,
    *,
    progress: bool = False,
    resume: bool = False,
    on_step: Callable[[int], None] | None = None,
) -> tuple[str, str, dict[str, NDArray]]:
    """March ``r`` to its end, writing ``out/history.h5`` as it goes (``out=None``: in memory only).

    Returns (status, message, history arrays). ``status``: ``"ok"`` or ``"diverged"`` (the guard
    stopped it; the history holds every finite step). ``resume`` continues from the stored state: with
    a flow that can save/restore its state directly, else by replaying the stored steps (deterministic).
    """
    case = r.case
    mesh = case.plate.mesh
    m = March(out, case.output, n_steps=r.n_steps, desc=case.name, progress=progress, resume=resume)
    rows: dict[str, list] | None = {} if out is None else None  # in memory when there are no files
    flush_every = case.output.history_every  # 0: the writer flushes about once a second
    with m:
        state = m.resume_state()
        if state is not None:
            start = int(state["step"])
            flow_state = {k[5:]: v for k, v in state.items() if k.startswith("flow_")}
            if flow_state and hasattr(r.flow, "restore_state"):
                r.coupling.initialize(r.initial_displacement, r.initial_velocity)
                r.flow.restore_state(flow_state)
                r.coupling.restore(
                    state["displacement"],
                    state["velocity"],
                    state["x_half"],
                    state["loads"],
                    float(state["aero_work"]),
                    start,
                    dead_work=float(state.get("dead_work", 0.0)),
                )
            else:  # replay: the scheme is deterministic, so the replayed state is the stored one
                _initialize(r)
                for _ in range(start):
                    r.coupling.advance()
            for series, folder in zip(SNAPSHOT_SERIES, _SNAPSHOT_DIRS, strict=True):
                m.adopt_snapshots(series, folder, r.dt, start)
        else:
            start = 0
            _initialize(r)
            if out is not None:
                m.start_history(
                    attrs={
                        "case": case.name,
                        "speed": r.speed,
                        "dt": r.dt,
                        "scheme": r.scheme,
                        "coupling": case.analysis_as(AeroelasticAnalysis).coupling,
                        "monitor_points": r.monitor_points,
                        "monitor_labels": r.monitor_labels,
                        "columns_monitors/displacement": "u v w rx ry rz",
                        "wake_rows": r.wake_rows,
                    },
                    arrays={
                        "mesh/nodes": mesh.nodes,
                        "mesh/elements": mesh.elements,
                        "modes/frequencies_hz": r.frequencies_hz,
                        "modes/shapes": r.shapes,
                        "monitors/weights": r.monitor_matrix,
                    },
                    snapshot_dirs=_SNAPSHOT_DIRS,
                )
                m.record(_row(r, 0, None), state=_state(r, 0))
                m.flush()
            if m.snapshot_due(0):
                _snapshot(r, m, 0)
        if rows is not None:
            for k, val in _row(r, start, None).items():
                rows[k] = [val]
        m.start_progress(initial=start)

        def record(info: Any) -> bool:
            step = r.coupling.steps
            row = _row(r, step, info)
            if rows is None:
                keep = step == r.n_steps or flush_every == 0 or step % flush_every == 0
                m.record(row, state=_state(r, step) if keep else None)
            else:
                for k, val in row.items():
                    rows[k].append(val)
            if m.snapshot_due(step):
                _snapshot(r, m, step)
            m.advance()
            if on_step is not None:
                on_step(step)
            return False

        status, message = march(
            r.coupling, r.n_steps - start, on_step=record, divergence_limit=r.divergence_limit
        )
    if out is not None:
        write_collections(m, out)
    hist = m.read_history() if rows is None else {k: np.asarray(v) for k, v in rows.items()}
    status = "diverged" if status == "divergent" else "ok"
    return status, message, hist


def _initialize(r: AeroelasticRun) -> None:
    base = static_preload(r) if r.case.analysis_as(AeroelasticAnalysis).static_preload else 0.0
    r.coupling.initialize(r.initial_displacement + base, r.initial_velocity)


# ------------------------------------------------------------------------------------------- results


def modal_decomposition(
    t: NDArray, q: NDArray, n_track: int, *, skip: float = 0.1
) -> tuple[list[float], list[float], list[float], fits.CommonPoleFit | None]:
    """Damping ratio and frequency of each tracked mode from a common-pole fit of the modal coordinates.

    The first ``skip`` fraction of the record (the start-up of the wake) is left out. Returns
    (damping per mode, frequency per mode [Hz], R^2 per mode, the fit) — NaN where the fit failed.
    """
    nan = [float("nan")] * n_track
    sel = t >= t[0] + skip * (t[-1] - t[0])
    if np.count_nonzero(sel) < 30:
        return nan, nan, nan, None
    try:
        fit = fits.fit_common_poles(t[sel], q[sel, :n_track], n_track, extra_terms=2)
    except Exception:  # a degenerate record (e.g. all zero): report NaN, never fail the run for it
        return nan, nan, nan, None
    zeta, freq = [], []
    for j in range(n_track):
        k = fit.dominant(j)
        zeta.append(float(fit.damping_ratios[k]))
        freq.append(float(fit.frequencies_hz[k]))
    return zeta, freq, [float(x) for x in fit.r_squared], fit


def summarise(r: AeroelasticRun, hist: dict[str, NDArray], status: str, message: str) -> dict[str, Any]:
    """The CASES.md summary of an aeroelastic run from its history arrays."""
    t = np.asarray(hist["time"], dtype=float)
    disp = np.asarray(hist["monitors/displacement"], dtype=float)
    w = disp[:, :, 2]
    monitors = []
    lco = []
    for i, at in enumerate(r.monitor_points):
        k = int(np.argmax(np.abs(w[:, i])))
        amp = fits.lco_amplitude(t, w[:, i])
        lco.append(amp)
        monitors.append(
            {
                "at": list(at),
                "name": r.monitor_labels[i],
                "max_w": float(np.max(w[:, i])),
                "min_w": float(np.min(w[:, i])),
                "max_abs_w": float(abs(w[k, i])),
                "t_max_abs_w": float(t[k]),
                "lco_amplitude": amp,
                "mean_w_last_quarter": float(np.mean(w[t >= t[0] + 0.75 * (t[-1] - t[0]), i])),
            }
        )
    main = int(np.argmax(np.max(np.abs(w), axis=0))) if w.size else 0
    if t.size >= 8:
        response = fits.classify_response(
            t, w[:, main], stopped_divergent=status == "diverged", linear=r.case.plate.model == "linear"
        )
        trend = fits.response_trend(t, w[:, main])
        lco_f = fits.lco_frequency(t, w[:, main])
        sat = fits.envelope_saturation(t, w[:, main], window=fits.SATURATION_WINDOW)
    else:
        response, trend, lco_f = ("divergent" if status == "diverged" else "damped"), None, 0.0
        sat = None
    predicted = sat.saturation_amplitude if sat is not None and sat.r_squared >= 0.6 else math.nan
    q = np.asarray(hist["modal/q"], dtype=float)
    zeta, freq, r2, _ = modal_decomposition(t, q, len(r.tracked))
    e_tot = np.asarray(hist["energy/total"], dtype=float)
    work = np.asarray(hist["energy/aero_work"], dtype=float)
    # kinetic + strain + dissipated (structural damping) - aerodynamic work - dead-load work is conserved
    dissipated = np.asarray(hist.get("energy/damping_work", np.zeros_like(work)), dtype=float)
    dead = np.asarray(hist.get("energy/dead_work", np.zeros_like(work)), dtype=float)
    scale = max(float(np.max(np.abs(e_tot))), 1e-300)
    balance = (
        float(np.max(np.abs(e_tot + dissipated - e_tot[0] - work - dead)) / scale) if e_tot.size else 0.0
    )
    summary: dict[str, Any] = {
        "monitors": monitors,
        "tracked_modes": r.tracked,
        "modal_damping": zeta,
        "modal_frequency_hz": freq,
        "fit_r_squared": r2,
        "lco_amplitude": lco,
        "lco_frequency_hz": lco_f if response == "lco" else None,
        "lco_amplitude_predicted": predicted if math.isfinite(predicted) and status == "ok" else None,
        "response": response,
        "envelope_damping": trend.equivalent_damping if trend is not None else None,
        "response_monitor": r.monitor_labels[main] if r.monitor_labels else None,
        "structural_frequencies_hz": [float(f) for f in r.frequencies_hz],
        "speed": r.speed,
        "dt": r.dt,
        "steps": int(hist["step"][-1]) if len(hist["step"]) else 0,
        "steps_planned": r.n_steps,
        "t_end": float(t[-1]) if t.size else 0.0,
        "wake_rows": r.wake_rows,
        "coupling": r.case.analysis_as(AeroelasticAnalysis).coupling,
        "scheme": r.scheme,
        "energy_balance_error": balance,
        "flow_surface": r.coupling.flow_surface,
        "structure_substeps": r.coupling.structure_substeps,
    }
    if status != "ok":
        summary["status"] = status
        summary["message"] = message
    else:
        note = short_record_note(t, trend, r.frequencies_hz, response)
        if note is not None:
            summary["message"] = note
    return summary


def short_record_note(
    t: NDArray[np.float64],
    trend: fits.ResponseTrend | None,
    frequencies_hz: NDArray[np.float64],
    response: str,
) -> str | None:
    """A note for a finished run too short for its ``response`` to be a finding, else None.

    Under 8 samples nothing is fitted (``response`` is a default); with fewer than two cycles in the
    last half of the record and motion left in it, :func:`~corofsi.post.damping.classify_response`
    judges from the amplitude alone. The note says so, and how long a run decides it: four periods of
    the slowest structural mode retained. A record whose motion has died out (or never started) is
    a finding, whatever its cycle count.
    """
    f_low = float(np.min(frequencies_hz)) if len(frequencies_hz) else 0.0
    advice = ""
    if f_low > 0:
        advice = f"; a t_end of at least {4.0 / f_low:.3g} s (four periods of mode 1) decides it"
    if trend is None:
        return (
            f"{t.size} samples: too short to classify the response or fit the modes; "
            f"response {response!r} is a default, not a finding{advice}"
        )
    died_out = trend.final_amplitude <= fits.NEGLIGIBLE_AMPLITUDE * trend.peak_amplitude
    if trend.cycles < 2 and not died_out:  # no motion left (or none at all) is a finding: damped
        return (
            f"{trend.cycles} cycle(s) in the last half of the record: too short to judge the response's "
            f"trend; {response!r} is judged from the amplitude alone{advice}"
        )
    return None


def plots(r: AeroelasticRun, hist: dict[str, NDArray], out: Path) -> None:
    """The paper's figures 12-15 and the energy plot for one run."""
    from corofsi.post import plots as figs

    t = np.asarray(hist["time"], dtype=float)
    disp = np.asarray(hist["monitors/displacement"], dtype=float)
    vel = np.asarray(hist["monitors/velocity"], dtype=float)
    labels = r.monitor_labels
    tip = labels.index("tip") if "tip" in labels else len(labels) - 1
    first = 0
    second = 1 if len(labels) > 1 else 0
    figs.plot_tip_history(t, disp[:, tip, 2], speed=r.speed, label=labels[tip], path=out / "tip_history.png")
    q = np.asarray(hist["modal/q"], dtype=float)
    contrib = r.projector.contributions(q, r.monitor_matrix[first])
    figs.plot_mode_decomposition(
        t,
        disp[:, first, 2],
        {
            f"mode {k + 1} ({r.frequencies_hz[k]:.2f} Hz)": contrib[:, k]
            for k in range(min(4, contrib.shape[1]))
        },
        speed=r.speed,
        point=r.monitor_points[first],
        path=out / "mode_decomposition.png",
    )
    figs.plot_uvw(
        t,
        disp[:, second, 0],
        disp[:, second, 1],
        disp[:, second, 2],
        speed=r.speed,
        point=r.monitor_points[second],
        path=out / "uvw.png",
    )
    figs.plot_phase_portrait(
        disp[:, second, 2], vel[:, second, 2], t=t, speed=r.speed, path=out / "phase_portrait.png"
    )
    figs.plot_energy(
        t,
        {
            "kinetic": hist["energy/kinetic"],
            "strain": hist["energy/strain"],
            "kinetic + strain": hist["energy/total"],
            "aerodynamic work": hist["energy/aero_work"],
            **(
                {"dissipated (structural damping)": hist["energy/damping_work"]}
                if "energy/damping_work" in hist
                else {}
            ),
            **(
                {"dead-load work (gravity, [loads])": hist["energy/dead_work"]}
                if "energy/dead_work" in hist and np.any(hist["energy/dead_work"])
                else {}
            ),
        },
        speed=r.speed,
        path=out / "energy.png",
    )


def run(case: Case, out: Path, options: RunOptions) -> dict[str, Any]:
    """The ``aeroelastic`` runner (see the module doc)."""
    r = build(case)
    start = _time.perf_counter()
    status, message, hist = simulate(r, out, progress=options.progress, resume=options.resume)
    summary = summarise(r, hist, status, message)
    summary["march_wall_time_s"] = _time.perf_counter() - start
    if case.output.plots:
        plots(r, hist, out)
    return summary


def run_case_dict(case: dict[str, Any] | Case, out: str | os.PathLike | None = None, **kw: Any) -> dict:
    """Convenience: build and run an aeroelastic case dict without the dispatcher (no summary.json)."""
    c = load_case(case)
    r = build(c)
    status, message, hist = simulate(r, Path(out) if out is not None else None, **kw)
    return summarise(r, hist, status, message) | {"history": hist}
