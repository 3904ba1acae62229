"""Result files: ``summary.json``, ``history.h5`` (appended and flushed as a run goes), VTU and PVD.

Layouts (see ``shared/CASES.md``, "Results in DIR"):

- ``summary.json`` — one JSON object, NaN/inf written as ``null`` (JSON has no NaN), NumPy scalars and
  arrays as plain numbers and lists, written atomically (a temporary file renamed over the old one).
- ``history.h5`` — one row per time step. Every appended quantity is a resizable dataset whose first axis
  is the row; the root attribute ``n_rows`` says how many rows are complete. The last state needed to
  continue a run (displacement, velocity, time, step, ...) lives in the group ``state`` and is written at
  the same flush as the rows, so a killed run keeps every flushed row and can resume from the last one.
- ``*.vtu`` — unstructured grids of 4-node quads with point data (displacement vectors for ParaView's
  "Warp By Vector"); ``*.pvd`` — ParaView collections of VTU files over time (or over mode number).
"""

from __future__ import annotations

import json
import math
import os
import time as _time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import h5py
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "HistoryWriter",
    "read_history",
    "read_summary",
    "to_jsonable",
    "write_pvd",
    "write_summary",
    "write_vtu",
]


# --------------------------------------------------------------------------------------------- summary


def to_jsonable(value: Any) -> Any:
    """Convert ``value`` to plain JSON types: NaN/inf become ``None``, NumPy scalars and arrays become
    numbers and (nested) lists, paths and other objects become strings, tuples become lists."""
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.ndarray):
        return [to_jsonable(v) for v in value.tolist()] if value.ndim else to_jsonable(value.item())
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple | set | frozenset):
        return [to_jsonable(v) for v in value]
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return str(value)


def write_summary(path: str | os.PathLike, summary: Mapping[str, Any]) -> Path:
    """Write ``summary`` as indented JSON (NaN-safe, see :func:`to_jsonable`) atomically; return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(to_jsonable(summary), indent=2, allow_nan=False)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text + "\n", encoding="utf-8")
    os.replace(tmp, path)
    return path


def read_summary(path: str | os.PathLike) -> dict[str, Any]:
    """Read a ``summary.json`` (a file or the run directory holding it)."""
    path = Path(path)
    if path.is_dir():
        path = path / "summary.json"
    return json.loads(path.read_text(encoding="utf-8"))


# --------------------------------------------------------------------------------------------- history


class HistoryWriter:
    """Append per-step rows to an HDF5 file, flushing every ``flush_every`` rows (and at least every
    ``flush_seconds`` seconds), so that a killed run keeps everything up to its last flush.

    >>> with HistoryWriter("history.h5") as h:                         # doctest: +SKIP
    ...     for step in range(n):
    ...         h.append({"time": t, "monitors/w": w_mon}, state={"displacement": u, "velocity": v})
    >>> h = HistoryWriter("history.h5", resume=True); h.last_state()   # doctest: +SKIP

    ``flush_every = 0`` flushes about once a second (a flush of a typical row costs a few ms).
    Each key of a row becomes a dataset of shape ``(n_rows, *shape)`` (keys may contain ``/`` to group
    them); the first row fixes every key's shape and dtype, and later rows must give the same keys.
    ``state`` (optional, per row) is the information needed to continue the run from that row; only the
    latest one is stored, in the group ``state``, together with the rows at each flush.

    ``resume=True`` reopens an existing file, drops rows that were written but not completed by a flush
    (a run killed mid-write), and continues appending; :meth:`last_state` returns the stored state.
    Without ``resume`` an existing file is replaced. ``attrs`` are stored as root attributes (new runs
    only; on resume they are left as they were).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        resume: bool = False,
        flush_every: int = 1,
        flush_seconds: float = float("inf"),
        attrs: Mapping[str, Any] | None = None,
    ) -> None:
        if flush_every < 0:
            raise ValueError(f"flush_every = {flush_every}: must be >= 0 (0: about once a second)")
        self.path = Path(path)
        if flush_every == 0:  # automatic: bounded loss (one second of work) at a small cost per row
            flush_every, flush_seconds = 10_000, min(flush_seconds, 1.0)
        self.flush_every = int(flush_every)
        self.flush_seconds = float(flush_seconds)
        self._buffer: dict[str, list[np.ndarray]] = {}
        self._n_buffered = 0
        self._pending_state: dict[str, np.ndarray] | None = None
        self._shapes: dict[str, tuple[int, ...]] | None = None
        self._dsets: dict[str, h5py.Dataset] = {}
        self._state_dsets: dict[str, h5py.Dataset] = {}
        self._last_flush = _time.monotonic()
        if resume and self.path.exists():
            self._file = h5py.File(self.path, "a")
            self._n_rows = int(self._file.attrs.get("n_rows", 0))
            for name in self._appended_names():
                dset = self._file[name]
                if dset.shape[0] != self._n_rows:  # rows written after the last completed flush
                    dset.resize(self._n_rows, axis=0)
            self._file.flush()
            names = self._appended_names()
            self._shapes = {k: self._file[k].shape[1:] for k in names} or None
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = h5py.File(self.path, "w")
            self._n_rows = 0
            self._file.attrs["n_rows"] = 0
            self._file.attrs["state_row"] = -1
            for key, value in (attrs or {}).items():
                self._file.attrs[key] = _attr_value(value)
            self._file.flush()

    # -- context manager
    def __enter__(self) -> HistoryWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def n_rows(self) -> int:
        """Rows stored so far (flushed or still buffered)."""
        return self._n_rows + self._n_buffered

    @property
    def file(self) -> h5py.File:
        """The open h5py file (for reading back what was written)."""
        return self._file

    def _appended_names(self) -> list[str]:
        names: list[str] = []

        def visit(name: str, obj: object) -> None:
            if isinstance(obj, h5py.Dataset) and obj.attrs.get("appended", False):
                names.append(name)

        self._file.visititems(visit)
        return names

    def append(self, row: Mapping[str, ArrayLike], state: Mapping[str, ArrayLike] | None = None) -> None:
        """Add one row (``{name: scalar or array}``); optionally the state to resume from after it."""
        arrays = {k: np.asarray(v) for k, v in row.items()}
        if self._shapes is None:  # the first row defines the schema
            self._shapes = {k: a.shape for k, a in arrays.items()}
        elif set(arrays) != set(self._shapes):
            missing, extra = sorted(set(self._shapes) - set(arrays)), sorted(set(arrays) - set(self._shapes))
            raise ValueError(f"history row keys changed: missing {missing}, new {extra}")
        for k, a in arrays.items():
            if a.shape != self._shapes[k]:
                raise ValueError(f"history '{k}': row shape {a.shape} differs from {self._shapes[k]}")
        for k, a in arrays.items():
            self._buffer.setdefault(k, []).append(a)
        self._n_buffered += 1
        if state is not None:
            self._pending_state = {k: np.asarray(v) for k, v in state.items()}
        if self._n_buffered >= self.flush_every or _time.monotonic() - self._last_flush >= self.flush_seconds:
            self.flush()

    def put(self, name: str, array: ArrayLike, **attrs: Any) -> None:
        """Store a fixed (not appended) dataset, e.g. ``mesh/nodes`` or ``modes/shapes``; replaces any
        dataset of that name."""
        if name in self._file:
            del self._file[name]
        dset = self._file.create_dataset(name, data=np.asarray(array))
        for k, v in attrs.items():
            dset.attrs[k] = _attr_value(v)

    def flush(self) -> None:
        """Write buffered rows and the latest state, then flush the file to disk."""
        if self._n_buffered:
            for k, chunks in self._buffer.items():
                block = np.stack(chunks)
                dset = self._dsets.get(k)
                if dset is None and k in self._file:
                    dset = self._dsets[k] = self._file[k]
                elif dset is None:
                    per_row = max(1, int(np.prod(block.shape[1:])))
                    chunk_rows = max(1, min(1024, 32768 // per_row))
                    dset = self._file.create_dataset(
                        k,
                        shape=(self._n_rows, *block.shape[1:]),
                        maxshape=(None, *block.shape[1:]),
                        chunks=(chunk_rows, *block.shape[1:]),
                        dtype=block.dtype,
                    )
                    dset.attrs["appended"] = True
                    self._dsets[k] = dset
                dset.resize(self._n_rows + len(block), axis=0)
                if len(block) == 1:
                    dset[self._n_rows] = block[0]
                else:
                    dset[self._n_rows :] = block
                chunks.clear()
            self._n_rows += self._n_buffered
            self._n_buffered = 0
        if self._pending_state is not None:
            group = None
            for k, a in self._pending_state.items():
                dset = self._state_dsets.get(k)
                if dset is not None and dset.shape == a.shape and dset.dtype == a.dtype:
                    dset.write_direct(np.ascontiguousarray(a))
                    continue
                group = group or self._file.require_group("state")
                if k in group:
                    del group[k]
                self._state_dsets[k] = group.create_dataset(k, data=a)
            self._file.attrs["state_row"] = self._n_rows - 1
            self._pending_state = None
        self._file.attrs["n_rows"] = self._n_rows
        self._file.flush()
        self._last_flush = _time.monotonic()

    def last_state(self) -> dict[str, np.ndarray] | None:
        """The state stored with the last flushed row (``None`` when none was stored), with ``"row"``
        (the row it belongs to) added."""
        if "state" not in self._file:
            return None
        out = {k: np.asarray(v[()]) for k, v in self._file["state"].items()}
        out["row"] = np.asarray(int(self._file.attrs.get("state_row", -1)))
        return out

    def read(self) -> dict[str, np.ndarray]:
        """Every appended dataset as an array (flushing first)."""
        self.flush()
        return {name: self._file[name][: self._n_rows] for name in self._appended_names()}

    def close(self) -> None:
        """Flush and close (idempotent)."""
        if self._file.id.valid:
            self.flush()
            self._file.close()


def read_history(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Every appended dataset of a ``history.h5``, truncated to its completed rows, plus its fixed
    datasets (under their paths) and root attributes under ``"attrs"``."""
    out: dict[str, Any] = {}
    with h5py.File(path, "r") as f:
        n = int(f.attrs.get("n_rows", 0))

        def visit(name: str, obj: object) -> None:
            if isinstance(obj, h5py.Dataset) and not name.startswith("state/"):
                out[name] = obj[:n] if obj.attrs.get("appended", False) else obj[()]

        f.visititems(visit)
        out["attrs"] = {k: _from_attr(v) for k, v in f.attrs.items()}
    return out


def _attr_value(value: Any) -> Any:
    if isinstance(value, str | int | float | bool | np.generic | np.ndarray):
        return value
    return json.dumps(to_jsonable(value))


def _from_attr(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    return value


# ------------------------------------------------------------------------------------------- VTU, PVD


def _quoteattr(value: str) -> str:
    """``value`` as a quoted XML attribute value: ``xml.sax.saxutils.quoteattr``'s rules and output,
    without importing that module (it pulls in ``urllib.request``, ``http.client`` and ``ssl``, ~40 ms
    of every run's start)."""
    v = value.replace("&", "&amp;").replace(">", "&gt;").replace("<", "&lt;")
    v = v.replace("\n", "&#10;").replace("\r", "&#13;").replace("\t", "&#9;")
    if '"' in v:
        if "'" in v:
            return '"{}"'.format(v.replace('"', "&quot;"))
        return f"'{v}'"
    return f'"{v}"'


def write_vtu(
    path: str | os.PathLike,
    points: ArrayLike,
    quads: ArrayLike,
    point_data: Mapping[str, ArrayLike] | None = None,
    cell_data: Mapping[str, ArrayLike] | None = None,
) -> Path:
    """Write an unstructured grid of 4-node quads to a VTU file (VTK XML, raw binary appended data).

    ``points`` (n, 3) m (an (n, 2) array gets z = 0); ``quads`` (m, 4) node indices; ``point_data``
    maps names to (n,) or (n, k) arrays, e.g. ``{"displacement": U[:, :3], "rotation": U[:, 3:]}``
    (ParaView: "Warp By Vector" on ``displacement``); ``cell_data`` maps names to (m,) or (m, k) arrays.

    Raw, uncompressed data: a 200-row wake file is written in ~1 ms instead of the ~70 ms that
    zlib-compressed, base64-encoded inline data took (meshio's writer) — the snapshots of a flow run
    were a quarter of its time. ParaView and meshio read it.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ValueError(f"write_vtu: points must have shape (n, 3), got {pts.shape}")
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    cells = np.asarray(quads, dtype=np.int64)
    if cells.ndim != 2 or cells.shape[1] != 4:
        raise ValueError(f"write_vtu: quads must have shape (m, 4), got {cells.shape}")

    def checked(data: Mapping[str, ArrayLike] | None, rows: int, what: str) -> dict[str, NDArray]:
        out = {}
        for k, v in (data or {}).items():
            a = np.ascontiguousarray(v, dtype="<f8")
            if a.shape[0] != rows:
                raise ValueError(f"write_vtu: {what} data '{k}' has {a.shape[0]} rows for {rows} {what}s")
            out[k] = a.reshape(rows, -1) if a.ndim > 1 else a
        return out

    pdata = checked(point_data, len(pts), "point")
    cdata = checked(cell_data, len(cells), "cell")
    blocks: list[bytes] = []
    offset = 0

    def array(a: NDArray, name: str, vtk_type: str) -> str:
        nonlocal offset
        raw = np.ascontiguousarray(a).tobytes()
        blocks.append(np.uint64(len(raw)).tobytes() + raw)
        comps = f' NumberOfComponents="{a.shape[1]}"' if a.ndim > 1 else ""
        tag = (
            f'<DataArray type="{vtk_type}" Name={_quoteattr(name)}{comps} '
            f'format="appended" offset="{offset}"/>'
        )
        offset += len(blocks[-1])
        return tag

    xml = [
        '<?xml version="1.0"?>',
        '<VTKFile type="UnstructuredGrid" version="0.1" byte_order="LittleEndian" header_type="UInt64">',
        "<UnstructuredGrid>",
        f'<Piece NumberOfPoints="{len(pts)}" NumberOfCells="{len(cells)}">',
        "<Points>",
        array(np.ascontiguousarray(pts, dtype="<f8"), "Points", "Float64"),
        "</Points>",
        "<Cells>",
        array(cells.astype("<i8").ravel(), "connectivity", "Int64"),
        array(4 * np.arange(1, len(cells) + 1, dtype="<i8"), "offsets", "Int64"),
        array(np.full(len(cells), 9, dtype=np.uint8), "types", "UInt8"),  # VTK_QUAD
        "</Cells>",
    ]
    for section, data in (("PointData", pdata), ("CellData", cdata)):
        if data:
            xml += [f"<{section}>", *(array(a, k, "Float64") for k, a in data.items()), f"</{section}>"]
    xml += ["</Piece>", "</UnstructuredGrid>", '<AppendedData encoding="raw">', "_"]
    with open(path, "wb") as f:
        f.write("\n".join(xml).encode())
        for b in blocks:
            f.write(b)
        f.write(b"\n</AppendedData>\n</VTKFile>\n")
    return path


def write_pvd(
    path: str | os.PathLike,
    entries: Iterable[tuple[float, str | os.PathLike] | tuple[float, str | os.PathLike, int]],
) -> Path:
    """Write a ParaView collection: ``entries`` are ``(time, file)`` pairs (for mode shapes, use the mode
    number as time), or ``(time, file, part)`` triples: files of one time with different parts are the
    blocks of one multiblock data set (e.g. the plate, its lattice and the wake on one time axis). Files
    are written relative to the PVD's directory where possible."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = [
        '<?xml version="1.0"?>',
        '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
        "  <Collection>",
    ]
    for entry in entries:
        t, f = entry[0], Path(entry[1])
        part = int(entry[2]) if len(entry) > 2 else 0
        if f.is_absolute():
            try:
                f = f.relative_to(path.parent.resolve())
            except ValueError:
                pass
        lines.append(
            f'    <DataSet timestep="{float(t)!r}" group="" part="{part}" file={_quoteattr(f.as_posix())}/>'
        )
    lines += ["  </Collection>", "</VTKFile>", ""]
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def displacement_point_data(displacement: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
    """Point data of a nodal DOF array (n, 6): ``displacement`` (u, v, w) and ``rotation`` (rx, ry, rz)."""
    d = np.asarray(displacement, dtype=float)
    return {"displacement": d[:, :3], "rotation": d[:, 3:6]}
