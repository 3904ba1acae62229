"""The bookkeeping every time-domain runner shares: restart, history, progress, snapshots, Ctrl-C.

A runner (``dynamic``, ``aeroelastic``, ``aero``) owns its physics — what one step is and what a row of
the history holds — and hands the rest to one :class:`March`::

    with March(out, case.output, n_steps=n, desc=case.name, progress=progress, resume=resume) as m:
        state = m.resume_state()                  # None: a fresh run (or nothing to resume)
        if state is None:
            m.start_history(attrs, arrays={"mesh/nodes": nodes, ...})
            m.record(row_0, state_0)
        m.start_progress(initial=first_step)
        for step in ...:
            ...                                   # the runner's step
            m.record(row, state)                  # history.h5, flushed every output.history_every rows
            if m.snapshot_due(step):
                m.add_snapshot("structure", t, name)   # the runner writes the VTU file
            m.advance()                           # the progress bar
    m.write_pvd("structure", out / "dynamic.pvd")

Leaving the ``with`` block for any reason — the end, a failed step, Ctrl-C — closes the progress bar and
the history writer, which flushes the rows still buffered: a killed run keeps everything it computed, and
``--resume`` continues from the last stored state. ``out = None`` keeps no files (the runner gathers its
rows in memory).

Cadences (``[output]``): VTU snapshots every ``snapshot_every`` steps, 0 meaning about
:data:`SNAPSHOTS_PER_RUN` per run, always including the last step; history flushes every
``history_every`` rows, 0 meaning about once a second (:class:`corofsi.output.HistoryWriter`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from tqdm import tqdm

from corofsi import output
from corofsi.case import Case, Output

if TYPE_CHECKING:
    from corofsi.aero import UnsteadyVLM

__all__ = [
    "SNAPSHOTS_PER_RUN",
    "March",
    "grid_quads",
    "snapshot_interval",
    "unsteady_lattice",
    "write_flow_snapshot",
    "write_structure_snapshot",
]

SNAPSHOTS_PER_RUN = 100
"""VTU snapshots of a run when ``output.snapshot_every = 0``."""


def snapshot_interval(out: Output, n_steps: int) -> int:
    """Steps between VTU snapshots: ``output.snapshot_every``, or about 100 per run when 0."""
    return out.snapshot_every or max(1, math.ceil(n_steps / SNAPSHOTS_PER_RUN))


def write_structure_snapshot(path: Path, nodes: NDArray, elements: NDArray, displacement: NDArray) -> None:
    """One VTU snapshot of the plate: its mesh with the nodal displacements and rotations."""
    output.write_vtu(
        path, nodes, elements, output.displacement_point_data(np.asarray(displacement, dtype=float))
    )


def grid_quads(rows: int, cols: int) -> NDArray[np.int64]:
    """Quads (rows·cols, 4) of a (rows+1, cols+1) point grid numbered row-major (a lattice's corner
    grid): cell (i, j) joins (i, j), (i, j+1), (i+1, j+1), (i+1, j), the row-major panel order."""
    i, j = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    p = (i * (cols + 1) + j).ravel()
    return np.column_stack([p, p + 1, p + cols + 2, p + cols + 1]).astype(np.int64)


def _snapshot_quads(rows: int, cols: int) -> NDArray[np.int64]:
    """:func:`grid_quads`, read-only, from a kept grid: a flow snapshot's lattice has the same quads
    every time, and the first ``rows`` rows of a taller grid are the quads of a growing wake."""
    return _kept_quads(1 << max(rows - 1, 0).bit_length(), cols)[: rows * cols]


@functools.lru_cache(maxsize=16)
def _kept_quads(rows: int, cols: int) -> NDArray[np.int64]:
    q = grid_quads(rows, cols)
    q.flags.writeable = False
    return q


def unsteady_lattice(
    case: Case,
    corners: NDArray,
    *,
    speed: float,
    dt: float,
    reference_area: float | None = None,
    reference_chord: float | None = None,
) -> UnsteadyVLM:
    """The unsteady vortex lattice of the case's ``[flow]`` on ``corners`` at ``speed``, stepped at
    ``dt``: the one place the time-domain runners (``aero``, ``aeroelastic``) read ``[flow]`` into a
    lattice. ``reference_area``, ``reference_chord``: of its coefficients (None: the lattice's own)."""
    from corofsi.aero import UnsteadyVLM

    flow = case.stream
    return UnsteadyVLM(
        corners,
        speed=speed,
        density=flow.density,
        alpha_deg=flow.alpha_deg,
        dt=dt,
        wake_rows=case.wake_rows(),
        free_wake_rows=flow.free_wake_rows,
        mirror_y0=flow.mirror_root,
        wake_velocity_at_collocation=flow.wake_velocity_at_collocation,
        shed_vorticity_force=flow.shed_force,
        far_wake_chords=flow.far_wake_chords,
        reference_area=reference_area,
        reference_chord=reference_chord,
    )


def write_flow_snapshot(
    lattice_path: Path, wake_path: Path, flow: Any, corners: NDArray | None = None
) -> None:
    """One VTU snapshot of the flow: the bound lattice (cell data ``gamma`` Γ m²/s, ``delta_p`` the
    pressure jump F·n / A Pa, ``delta_cp`` = delta_p / (ρ V² / 2), ``force`` N per panel) on ``corners``
    (default the flow's own surface; a transpiration run passes the deformed surface), and the wake
    rings (``gamma``). A run without wake yet writes one zero-area ring (still a valid file)."""
    m, n = int(flow.m), int(flow.n)
    forces = np.asarray(flow.panel_forces, dtype=float)
    normals = np.asarray(flow.normals, dtype=float)
    delta_p = np.einsum("ijk,ijk->ij", forces, normals) / np.asarray(flow.areas, dtype=float)
    q = 0.5 * float(flow.density) * float(flow.speed) ** 2
    pts = np.asarray(flow.corners if corners is None else corners, dtype=float)
    output.write_vtu(
        lattice_path,
        pts.reshape(-1, 3),
        _snapshot_quads(m, n),
        cell_data={
            "gamma": np.asarray(flow.gamma, dtype=float).ravel(),
            "delta_p": delta_p.ravel(),
            "delta_cp": (delta_p / q).ravel(),
            "force": forces.reshape(-1, 3),
        },
    )
    wc = np.asarray(flow.wake_corners, dtype=float)
    rows = wc.shape[0] - 1
    if rows > 0:
        wg = np.asarray(flow.wake_gamma, dtype=float)
        quads = _snapshot_quads(rows, n)
        output.write_vtu(wake_path, wc.reshape(-1, 3), quads, cell_data={"gamma": wg.ravel()})
    else:
        output.write_vtu(
            wake_path, np.zeros((4, 3)), np.array([[0, 1, 2, 3]]), cell_data={"gamma": np.zeros(1)}
        )


class March:
    """One time-marching run's files and progress (see the module doc)."""

    def __init__(
        self,
        out: Path | None,
        settings: Output,
        *,
        n_steps: int,
        desc: str,
        progress: bool,
        resume: bool = False,
    ) -> None:
        self.out = Path(out) if out is not None else None
        self.settings = settings
        self.n_steps = int(n_steps)
        self.desc = desc
        self.progress = progress
        self.resume = resume
        self.history_path = self.out / "history.h5" if self.out is not None else None
        self.writer: output.HistoryWriter | None = None
        self.snapshot_every = snapshot_interval(settings, self.n_steps)
        self.snapshots: dict[str, list[tuple[float, str]]] = {}
        self._bar: tqdm | None = None

    # -- context manager: whatever ends the march, close the bar and the writer (which flushes)
    def __enter__(self) -> March:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """Close the progress bar and the history writer (flushing its buffered rows); idempotent."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        if self.writer is not None:
            self.writer.close()
            self.writer = None

    # -- restart
    def resume_state(self) -> dict[str, NDArray] | None:
        """With ``resume`` and an existing ``history.h5``: the state stored with its last flushed row
        (the writer stays open to append after it). ``None`` when there is nothing to resume (no file,
        or no stored state): the caller starts afresh with :meth:`start_history`."""
        if not (self.resume and self.history_path is not None and self.history_path.exists()):
            return None
        writer = output.HistoryWriter(self.history_path, resume=True, flush_every=self.settings.history_every)
        state = writer.last_state()
        if state is None or int(state["step"]) < 0:
            writer.close()
            return None
        self.writer = writer
        return state

    @property
    def history_attrs(self) -> Mapping[str, Any]:
        """The root attributes of the history file being written."""
        if self.writer is None:
            return {}
        return self.writer.file.attrs

    # -- history
    def start_history(
        self,
        attrs: Mapping[str, Any],
        arrays: Mapping[str, ArrayLike] | None = None,
        *,
        snapshot_dirs: tuple[str, ...] = ("snapshots",),
    ) -> None:
        """A fresh run: a new ``history.h5`` (replacing any earlier one) with root ``attrs`` and fixed
        ``arrays`` (mesh, modes, ...), and no VTU snapshots (``step_*.vtu`` in ``snapshot_dirs``) left
        from an earlier run. Nothing when the march keeps no files."""
        if self.out is None or self.history_path is None:
            return
        for folder in snapshot_dirs:
            for old in (self.out / folder).glob("step_*.vtu"):
                old.unlink()
        self.writer = output.HistoryWriter(
            self.history_path, flush_every=self.settings.history_every, attrs=attrs
        )
        for name, array in (arrays or {}).items():
            self.writer.put(name, array)

    def record(self, row: Mapping[str, ArrayLike], state: Mapping[str, ArrayLike] | None = None) -> None:
        """Append one row to the history (and the state to resume from after it)."""
        if self.writer is not None:
            self.writer.append(row, state=state)

    def flush(self) -> None:
        if self.writer is not None:
            self.writer.flush()

    def read_history(self) -> dict[str, NDArray]:
        """Every stored row of ``history.h5`` (close the march first)."""
        assert self.history_path is not None
        return output.read_history(self.history_path)

    # -- progress
    def start_progress(self, initial: int = 0) -> None:
        """The progress bar (on stderr when ``progress``), counting steps from ``initial``."""
        self._bar = tqdm(
            total=self.n_steps,
            initial=initial,
            disable=not self.progress,
            desc=self.desc,
            unit="step",
            dynamic_ncols=True,
            mininterval=0.5,
        )

    def advance(self, steps: int = 1) -> None:
        if self._bar is not None:
            self._bar.update(steps)

    # -- snapshots
    @property
    def writes_snapshots(self) -> bool:
        return self.out is not None and self.settings.vtu

    def snapshot_due(self, step: int) -> bool:
        """True when step ``step`` gets a VTU snapshot (every ``snapshot_every`` steps and the last)."""
        return self.writes_snapshots and (step % self.snapshot_every == 0 or step == self.n_steps)

    def add_snapshot(self, series: str, time: float, name: str) -> None:
        """Note a written snapshot file ``name`` (relative to ``out``) of ``series`` at ``time``, s."""
        self.snapshots.setdefault(series, []).append((time, name))

    def adopt_snapshots(self, series: str, folder: str, dt: float, upto: int) -> None:
        """A resumed run: note the snapshots ``folder/step_NNNNNN.vtu`` of steps up to ``upto`` that the
        interrupted run wrote (time = step · dt), so the collection lists the whole run."""
        if self.out is None:
            return
        for p in sorted((self.out / folder).glob("step_*.vtu")):
            step = int(p.stem.split("_")[1])
            if step <= upto:
                self.add_snapshot(series, step * dt, f"{folder}/{p.name}")

    def write_pvd(self, series: str | tuple[str, ...], path: Path) -> None:
        """The ParaView collection of ``series`` (nothing when it has no snapshots); several series
        (e.g. ``("structure", "lattice", "wake")``) are the parts 0, 1, ... of one collection on one time
        axis."""
        names = (series,) if isinstance(series, str) else tuple(series)
        entries: list[tuple[float, str, int]] = [
            (t, f, part) for part, s in enumerate(names) for t, f in self.snapshots.get(s, [])
        ]
        entries.sort(key=lambda e: (e[0], e[2]))
        if entries:
            output.write_pvd(path, entries)
