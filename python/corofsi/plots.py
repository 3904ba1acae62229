"""Shared matplotlib helpers for the result plots (PNG, 150 dpi).

Figures are made with :class:`matplotlib.figure.Figure` on the Agg canvas, never through ``pyplot``, so
importing corofsi never changes the user's backend and no window opens on a headless machine. Every helper
applies the same readable defaults (:func:`style`): labelled axes with units, a title, a light grid, tight
layout. Use them from any analysis::

    with style():
        fig, axes = new_figure(1, 2)
        ...
        save(fig, out / "energy.png")
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib as mpl
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure
from matplotlib.tri import Triangulation
from numpy.typing import ArrayLike

__all__ = [
    "DPI",
    "new_figure",
    "plot_histories",
    "plot_mode_grid",
    "plot_plate_field",
    "plate_field",
    "save",
    "style",
]

DPI = 150

_STYLE: dict[str, Any] = {
    "font.size": 10,
    "axes.titlesize": 11,
    "axes.labelsize": 10,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "legend.fontsize": 9,
    "legend.framealpha": 0.8,
    "lines.linewidth": 1.4,
    "figure.dpi": DPI,
    "savefig.dpi": DPI,
    "image.cmap": "viridis",
}


@contextlib.contextmanager
def style() -> Iterator[None]:
    """The corofsi plot defaults as a ``matplotlib.rc_context`` (create and draw figures inside it)."""
    with mpl.rc_context(_STYLE):  # type: ignore[arg-type]  # keys are checked at run time
        yield


def new_figure(
    nrows: int = 1, ncols: int = 1, *, width: float | None = None, height: float | None = None
) -> tuple[Figure, np.ndarray]:
    """A figure on the Agg canvas with an (nrows, ncols) array of axes (always a 2-D array)."""
    width = width if width is not None else 4.2 * ncols + 0.6
    height = height if height is not None else 3.2 * nrows + 0.4
    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def save(fig: Figure, path: str | os.PathLike) -> Path:
    """Tight layout, write a PNG at :data:`DPI`, release the figure; return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    # tight_layout leaves a placeholder layout engine behind, for which savefig draws the whole figure
    # once more before the real draw (a quarter of a small plot's time); no engine, the same pixels
    with mpl.rc_context({"figure.autolayout": False, "figure.constrained_layout.use": False}):
        fig.set_layout_engine(None)
    fig.savefig(path, dpi=DPI)
    fig.clear()
    return path


def _triangulation(nodes: ArrayLike, elements: ArrayLike) -> Triangulation:
    xy = np.asarray(nodes, dtype=float)[:, :2]
    q = np.asarray(elements, dtype=np.int64)
    tris = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    return Triangulation(xy[:, 0], xy[:, 1], tris)


def plate_field(
    ax: Axes,
    nodes: ArrayLike,
    elements: ArrayLike,
    values: ArrayLike,
    *,
    title: str,
    label: str,
    edges: bool = True,
    symmetric: bool = False,
) -> None:
    """Draw a nodal field on the plate's x–y projection (filled, Gouraud-shaded) with a colour bar."""
    tri = _triangulation(nodes, elements)
    v = np.asarray(values, dtype=float)
    kwargs: dict[str, Any] = {"shading": "gouraud"}
    if symmetric:
        vmax = float(np.max(np.abs(v))) or 1.0
        kwargs.update(vmin=-vmax, vmax=vmax, cmap="RdBu_r")
    art = ax.tripcolor(tri, v, **kwargs)
    if edges:
        xy = np.asarray(nodes, dtype=float)[:, :2]
        quads = PolyCollection(
            xy[np.asarray(elements)], facecolors="none", edgecolors="k", linewidths=0.3, alpha=0.4
        )
        ax.add_collection(quads)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title)
    ax.grid(False)
    ax.figure.colorbar(art, ax=ax, label=label, shrink=0.85)


def plot_plate_field(
    path: str | os.PathLike,
    nodes: ArrayLike,
    elements: ArrayLike,
    values: ArrayLike,
    *,
    title: str,
    label: str,
    symmetric: bool = False,
) -> Path:
    """One plate-field figure (e.g. the static deflection w [m]) saved to ``path``."""
    with style():
        fig, axes = new_figure(1, 1, width=5.4, height=4.4)
        plate_field(axes[0, 0], nodes, elements, values, title=title, label=label, symmetric=symmetric)
        return save(fig, path)


def plot_mode_grid(
    path: str | os.PathLike,
    nodes: ArrayLike,
    elements: ArrayLike,
    shapes: ArrayLike,
    frequencies_hz: Sequence[float],
    *,
    component: int = 2,
    title: str = "Mode shapes",
) -> Path:
    """A grid of mode shapes (``shapes`` (k, n_nodes, 6); ``component`` 2 = w), each scaled to a largest
    |value| of 1 and titled with its number and frequency."""
    shapes = np.asarray(shapes, dtype=float)
    k = len(shapes)
    ncols = min(3, max(1, k))
    nrows = max(1, -(-k // ncols))
    tri = _triangulation(nodes, elements)
    levels = np.linspace(-1.0, 1.0, 21)
    with style():
        fig, axes = new_figure(nrows, ncols, width=3.6 * ncols + 1.0, height=3.2 * nrows + 0.6)
        art = None
        for i, ax in enumerate(axes.flat):
            if i >= k:
                ax.set_visible(False)
                continue
            field = shapes[i][:, component]
            field = field / (float(np.max(np.abs(field))) or 1.0)
            art = ax.tricontourf(tri, field, levels=levels, cmap="RdBu_r", extend="neither")
            if field.min() < 0 < field.max():  # nodal lines
                ax.tricontour(tri, field, levels=[0.0], colors="k", linewidths=0.8)
            ax.set_aspect("equal")
            ax.set_xlabel("x [m]")
            ax.set_ylabel("y [m]")
            ax.set_title(f"mode {i + 1}: {frequencies_hz[i]:.3f} Hz")
            ax.grid(False)
        fig.suptitle(title + " (black: nodal lines)")
        fig.tight_layout()
        if art is not None:
            label = "w / max|w| [-]" if component == 2 else "normalised [-]"
            fig.colorbar(art, ax=axes.ravel().tolist(), label=label, shrink=0.8, ticks=[-1, -0.5, 0, 0.5, 1])
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=DPI)
        fig.clear()
        return path


def plot_histories(
    path: str | os.PathLike,
    time: ArrayLike,
    panels: Sequence[Mapping[str, ArrayLike]],
    *,
    ylabels: Sequence[str],
    titles: Sequence[str],
    xlabel: str = "time t [s]",
) -> Path:
    """Stacked time histories: one panel per mapping ``{legend label: values}``, sharing the time axis."""
    t = np.asarray(time, dtype=float)
    with style():
        fig, axes = new_figure(len(panels), 1, width=7.0, height=2.6 * len(panels) + 0.6)
        for ax, series, ylabel, title in zip(axes[:, 0], panels, ylabels, titles, strict=True):
            for label, values in series.items():
                ax.plot(t, np.asarray(values, dtype=float), label=label)
            ax.set_ylabel(ylabel)
            ax.set_title(title)
            if series:
                ax.legend(loc="best")
        axes[-1, 0].set_xlabel(xlabel)
        return save(fig, path)
