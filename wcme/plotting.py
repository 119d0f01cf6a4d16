"""Plot chrome and figure output shared by every notebook.

Nothing here changes matplotlib's state on import: call :func:`use_style` once
at the top of a notebook.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib as mpl
import matplotlib.colors as mcolors
import matplotlib.pyplot as plt
import matplotlib.tri as mtri
import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import ArrayLike
from scipy.spatial import Delaunay

from .methods import colors as method_colors
from .paths import figure_path, relative

#: Colours used consistently across the workbook (the paper's Fig. 3/4 colours
#: where it has them: blue for applied/rigid, red for estimated/flexible,
#: green for deformation amplitude). Each estimator's colour comes from the
#: method registry (:data:`wcme.methods.METHODS`); ``huber`` and ``tukey`` are
#: short names of the two IRLS methods' colours.
COLORS = {
    "applied": "tab:blue",
    "estimated": "tab:red",
    "rigid": "tab:blue",
    "flexible": "tab:red",
    "deformation": "tab:green",
    **method_colors(),
    "huber": method_colors(["irls_huber"])["irls_huber"],
    "tukey": method_colors(["irls_tukey"])["irls_tukey"],
}

_STYLE = {
    "figure.figsize": (7.0, 4.0),
    "figure.dpi": 100,
    "savefig.dpi": 120,
    "savefig.bbox": "tight",
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "legend.frameon": False,
    "font.size": 10,
    "image.cmap": "coolwarm",
}


def use_style() -> None:
    """Apply the workbook's plot style (call once at the top of a notebook)."""
    mpl.rcParams.update(_STYLE)


def decorate(
    ax: Axes | None = None,
    *,
    title: str | None = None,
    xlabel: str | None = None,
    ylabel: str | None = None,
    legend: bool | None = None,
    **kwargs,
) -> Axes:
    """Set the labels, title and legend of ``ax`` in one call.

    Parameters
    ----------
    ax : matplotlib Axes, optional
        Defaults to the current axes.
    title, xlabel, ylabel : str, optional
    legend : bool, optional
        Draw a legend; by default one is drawn when any artist has a label.
    **kwargs
        Passed to ``ax.set`` (``xlim``, ``ylim``, ``yscale`` ...).
    """
    ax = plt.gca() if ax is None else ax
    if title is not None:
        ax.set_title(title)
    if xlabel is not None:
        ax.set_xlabel(xlabel)
    if ylabel is not None:
        ax.set_ylabel(ylabel)
    if kwargs:
        ax.set(**kwargs)
    handles, _ = ax.get_legend_handles_labels()
    if legend or (legend is None and handles):
        ax.legend()
    return ax


#: Formats :func:`savefig` writes: a PNG for the notebooks and the book, and an
#: SVG (vector, scales without loss) for papers and slides.
FORMATS = (".png", ".svg")

#: Fixed salt for the ids matplotlib writes into SVG files (by default random),
#: so that regenerating an unchanged figure gives an unchanged file.
SVG_HASH_SALT = "wcme"


def savefig(name: str, fig: Figure | None = None) -> None:
    """Save ``fig`` (default: the current figure) as ``figures/<name>.png`` and ``figures/<name>.svg``.

    Neither file carries a timestamp or a machine path (the SVG's element ids
    use the fixed :data:`SVG_HASH_SALT`), so regenerating an unchanged figure
    gives unchanged files. Prints the files written, relative to the
    repository, and returns None, so a cell ending on this call shows no
    path of this machine.

    Parameters
    ----------
    name : str
        File stem, conventionally the notebook's stem.
    fig : matplotlib Figure, optional
        Defaults to the current figure.
    """
    fig = plt.gcf() if fig is None else fig
    written = []
    for suffix in FORMATS:
        path = figure_path(name, suffix)
        metadata = {"Software": None} if suffix == ".png" else {"Date": None}
        with mpl.rc_context({"svg.hashsalt": SVG_HASH_SALT}):
            fig.savefig(path, metadata=metadata)
        written.append(relative(path))
    print(f"saved {written[0]} (vector: {', '.join(written[1:])})")


def draw_mesh(
    ax: Axes,
    vertices: ArrayLike,
    faces: ArrayLike,
    values: ArrayLike | None = None,
    *,
    axes: tuple[int, int] = (0, 1),
    cmap: str = "coolwarm",
    vmin: float | None = None,
    vmax: float | None = None,
    edgecolor: str | None = None,
    color: str = "0.8",
    shading: str = "gouraud",
) -> Artist:
    """Draw a triangle mesh in a 2-D projection, optionally coloured per vertex.

    Parameters
    ----------
    ax : matplotlib Axes (2-D)
    vertices : (N, 3) array, metres
    faces : (M, 3) int array
    values : (N,) array, optional
        Per-vertex values to colour by (e.g. a deformation map); without
        them the mesh is drawn in one ``color``.
    axes : pair of int
        Which coordinates to show (default x, y: a frontal view).
    cmap, vmin, vmax : colour mapping of ``values``
    edgecolor : colour of triangle edges, optional
    shading : "gouraud" (smooth) or "flat"

    Returns
    -------
    The artist (pass it to ``plt.colorbar`` when ``values`` are given).
    """
    vertices = np.asarray(vertices, float)
    faces = np.asarray(faces, int)
    first, second = axes
    triangulation = mtri.Triangulation(vertices[:, first], vertices[:, second], faces)
    if values is None:
        ax.tripcolor(
            triangulation, np.zeros(len(vertices)), cmap=mcolors.ListedColormap([color]), shading="flat"
        )
        artist = ax.triplot(triangulation, color=edgecolor or "0.5", lw=0.4)
    else:
        artist = ax.tripcolor(
            triangulation, np.asarray(values, float), cmap=cmap, vmin=vmin, vmax=vmax, shading=shading
        )
        if edgecolor is not None:
            ax.triplot(triangulation, color=edgecolor, lw=0.3)
    ax.set_aspect("equal")
    return artist


def mark_onsets(
    ax: Axes,
    times: Sequence[float],
    labels: Sequence[str] | None = None,
    *,
    color: str = "0.35",
    label: str = "word onset",
) -> Axes:
    """Dashed vertical lines at ``times`` (e.g. word onsets), optionally labelled at the top.

    Parameters
    ----------
    ax : matplotlib Axes
    times : sequence of float, in the x axis's unit
    labels : sequence of str, optional
        Written just above the axes at each line (e.g. the words).
    color : line colour
    label : str
        Legend entry of the first line (None for none).
    """
    for index, time in enumerate(times):
        ax.axvline(time, color=color, ls="--", lw=0.8, label=label if index == 0 else None)
        if labels is not None:
            ax.text(
                time,
                1.01,
                f" {labels[index]}",
                transform=ax.get_xaxis_transform(),
                fontsize=8,
                color=color,
                ha="left",
                va="bottom",
            )
    return ax


def deformation_axis(
    ax: Axes,
    x: ArrayLike,
    amplitude: ArrayLike,
    *,
    ylabel: str = "deformation amplitude [mm]",
    fill: bool = True,
    alpha: float = 0.2,
    lw: float = 1.5,
) -> Axes:
    """Show a deformation amplitude on a second y axis of ``ax``, in the deformation colour.

    Parameters
    ----------
    ax : matplotlib Axes
        The axes whose x axis the amplitude shares.
    x : (F,) array
        Positions on that x axis (frames or seconds).
    amplitude : (F,) array
        The amplitude, in the unit ``ylabel`` names (e.g. millimetres).
    ylabel : str
        Label of the second axis, coloured like the amplitude.
    fill : bool
        Shade the area under the amplitude (``alpha``); else draw a line (``lw``).
    alpha, lw : float
        Opacity of the shading, width of the line.

    Returns
    -------
    matplotlib Axes
        The second axis (without grid lines, so they do not cross the first's).
    """
    color = COLORS["deformation"]
    twin = ax.twinx()
    if fill:
        twin.fill_between(x, amplitude, color=color, alpha=alpha)
    else:
        twin.plot(x, amplitude, color=color, lw=lw)
    twin.set_ylabel(ylabel, color=color)
    twin.grid(False)
    return twin


def marker_layout_triangles(
    positions: ArrayLike, *, axes: tuple[int, int] = (0, 1), max_edge: float | None = None
) -> np.ndarray:
    """Triangulate a marker layout for drawing: Delaunay on a 2-D projection.

    Parameters
    ----------
    positions : (N, 3) array, metres
        One frame of marker positions (e.g. the reference), no NaN.
    axes : pair of int
        The coordinates of the projection (default x, y: a frontal view of a
        y-up scene).
    max_edge : float, metres, optional
        Drop triangles with a projected edge longer than this (long slivers
        along the hull); by default every Delaunay triangle is kept.

    Returns
    -------
    (M, 3) int array of marker indices.
    """
    positions = np.asarray(positions, float)
    if positions.ndim != 2 or positions.shape[1] != 3 or not np.isfinite(positions).all():
        raise ValueError(f"positions has shape {positions.shape} or holds NaN; pass one finite (N, 3) frame")
    flat = positions[:, list(axes)]
    triangles = Delaunay(flat).simplices
    if max_edge is not None:
        corners = flat[triangles]
        edges = np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).max(axis=1)
        triangles = triangles[edges <= max_edge]
    return np.asarray(triangles, int)
